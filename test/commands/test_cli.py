"""The vessel_control command line: plain-text help for every subcommand."""

from pathlib import Path
import re

import pytest

from vessel_control.commands import cli
from vessel_control.commands.arguments import plain_text

#: reStructuredText a help text must not show: literals, roles, interpreted text.
MARKUP = re.compile(r"``|:[a-z]+:`|`[^`']+`")


@pytest.mark.parametrize("command", [[]] + [[name] for name, _, _ in cli.COMMANDS],
                         ids=["vessel_control"] + [name for name, _, _ in cli.COMMANDS])
def test_every_help_is_plain_text(command, capsys):
    with pytest.raises(SystemExit) as stopped:
        cli.main([*command, "--help"])
    assert stopped.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: vessel_control")
    assert "``" not in text
    assert not MARKUP.search(text), MARKUP.search(text).group(0)


@pytest.mark.parametrize("markup, plain", [
    ("a bag (``vessel_control recover``).", "a bag ('vessel_control recover')."),
    ("see :func:`~vessel_control.commands.scenario.run_scenario`", "see run_scenario"),
    ("see :class:`vessel_control.bags.run_record.RunRecord`",
     "see vessel_control.bags.run_record.RunRecord"),
    (":mod:`the recorder <vessel_control.nodes.recorder>` and `x`", "the recorder and x"),
    ("no markup: 'run --vessels N', 95 %", "no markup: 'run --vessels N', 95 %"),
])
def test_plain_text_rewrites_restructured_text(markup, plain):
    assert plain_text(markup) == plain


#: docs/running.md, whose exit-status tables the command line must agree with.
RUNNING = Path(__file__).resolve().parents[2] / "docs" / "running.md"


def _documented_status(heading, words):
    """Return the status of the row of ``heading``'s table whose meaning has ``words``."""
    text = RUNNING.read_text(encoding="utf-8")
    assert f"\n{heading}\n" in text, f"{RUNNING.name} has no {heading!r} section"
    section = text.split(f"\n{heading}\n", 1)[1]
    rows = [line.split("|", 2)[1:] for line in section.split("\n\n## ")[0].splitlines()
            if re.match(r"\| \d+ \|", line)]
    found = [int(status) for status, rest in rows if words in rest]
    assert len(found) == 1, f"{RUNNING.name}, {heading}: no single row saying {words!r}"
    return found[0]


@pytest.mark.parametrize("argv, line", [
    (["reproduce", "--bogus"], "vessel_control: error: unrecognized arguments: --bogus"),
    (["run", "ellipse", "--mode", "fast"],
     "vessel_control run: error: argument --mode: invalid choice: 'fast'"),
    (["run", "ellipse", "--duration", "soon"],
     "vessel_control run: error: argument --duration: invalid float value: 'soon'"),
    (["reproduce", "--rates", "0"],
     "vessel_control reproduce: error: argument --rates: must be a finite number > 0, got 0"),
    (["sweep", "robustness"], "vessel_control sweep: error: the following arguments are "
                              "required: --out"),
    (["analyze"], "vessel_control analyze: error: the following arguments are required: "
                  "RUN_OR_BAG"),
    (["analyze", "RUN", "--labels"], "vessel_control analyze: error: argument --labels: "
                                     "expected at least one argument"),
], ids=["unknown option", "bad choice", "bad number", "bad value", "missing option",
        "missing argument", "missing value"])
def test_a_usage_error_exits_with_the_documented_status_naming_the_option(argv, line, capsys):
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("usage: vessel_control")
    assert err[-1].startswith(line), err[-1]
    assert stopped.value.code == 2
    assert _documented_status("## Exit statuses", "usage error") == 2
    assert _documented_status("### Exit status", "usage error") == 2
