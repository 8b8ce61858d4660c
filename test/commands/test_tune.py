"""vessel_control tune: the file it writes, what it refuses, and config/real_vessel.yaml."""

import subprocess
import sys

import pytest

from vessel_control.commands import cli
from vessel_control.params.files import resolve_config
from vessel_control.params.tuning_file import tune_vessel, tuning_document
from vessel_control.params.vessels import load_vessel

#: The command that wrote config/real_vessel.yaml's controller section.
REAL_VESSEL = ["--vessel", "supply", "--rate", "10", "--delay", "0.1", "--lag", "1"]


def test_tune_writes_the_rules_file_and_never_overwrites(tmp_path, capsys):
    out = tmp_path / "tuned.yaml"
    assert cli.main(["tune", *REAL_VESSEL, "--out", str(out)]) == 0
    assert "delay margin" in capsys.readouterr().out
    expected = tuning_document(tune_vessel(load_vessel("supply"), 10.0, 0.1, 1.0))
    assert out.read_text(encoding="utf-8").split("\n", 1)[1] == expected.split("\n", 1)[1]
    out.write_text("mine", encoding="utf-8")
    assert cli.main(["tune", *REAL_VESSEL, "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert out.read_text(encoding="utf-8") == "mine"


@pytest.mark.parametrize("arguments, message", [
    (["--vessel", "tanker"], "neither a preset"),
    (["--rate", "0"], "rate_hz"),
    (["--lag", "-1"], "lag"),
    (["--vessel", "paper", "--scaling", "bis"], "scaling bis needs a vessel in SI"),
    (["--vessel", "supply", "--braking-share", "1.5"], "braking_share must be in (0, 1]"),
    (["--vessel", "supply", "--braking-share", "nan"], "braking_share"),
    (["--vessel", "supply", "--delay", "0.1", "--observer-ratio", "-1"],
     "observer_ratio must be"),
])
def test_tune_refuses_bad_input_in_one_line(arguments, message, capsys):
    assert cli.main(["tune", *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert message in error and len(error.splitlines()) == 1 and "Traceback" not in error


def test_the_real_vessel_template_is_the_rules_output():
    # Its controller section, comments and all, is what the command prints.
    printed = subprocess.run([sys.executable, "-m", "vessel_control.commands.cli", "tune",
                              *REAL_VESSEL], capture_output=True, text=True, check=True).stdout
    with open(resolve_config("real_vessel"), encoding="utf-8") as stream:
        shipped = stream.read()
    body = printed.split("\n", 1)[1]         # the first line names the command
    assert body in shipped
