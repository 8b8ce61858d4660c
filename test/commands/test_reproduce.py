"""vessel_control reproduce: an earlier reproduction is kept unless --overwrite says otherwise."""

import json

import pytest

from vessel_control.commands import cli, reproduce

#: A reproduction short enough for a test: the paper's set-up, a fraction of a second.
SHORT = ["--ellipse-duration", "0.2", "--rest-duration", "0.2", "--rates", "50",
         "--integrator", "rk4", "--substeps", "1", "--quiet"]


@pytest.fixture(autouse=True)
def no_figures(monkeypatch):
    """Skip drawing: the folders are under test here, not the figures (test_figures.py)."""
    monkeypatch.setattr(reproduce, "write_figures", lambda out, runs: [])


def _reproduce(out, *extra):
    return cli.main(["reproduce", "--out", str(out), *SHORT, *extra])


def test_a_second_reproduction_goes_to_the_next_numbered_folder(tmp_path, capsys):
    out = tmp_path / "reproduction"
    assert _reproduce(out) == 0
    (out / "notes.txt").write_text("mine")
    first = (out / "metrics.json").read_text()
    capsys.readouterr()
    assert _reproduce(out) == 0
    captured = capsys.readouterr()
    assert f"{out} already holds results; writing {out}.2 instead" in captured.err
    assert f"metrics.md and metrics.json to {out}.2 " in captured.out
    # The first reproduction is untouched, the second is whole.
    assert (out / "metrics.json").read_text() == first
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (tmp_path / "reproduction.2").iterdir()) == [
        "metrics.json", "metrics.md"]
    assert json.loads((tmp_path / "reproduction.2" / "metrics.json").read_text())["runs"]


def test_overwrite_replaces_the_earlier_reproduction(tmp_path, capsys):
    out = tmp_path / "reproduction"
    assert _reproduce(out) == 0
    (out / "notes.txt").write_text("old")
    assert _reproduce(out, "--overwrite") == 0
    assert "--overwrite replaces them" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "metrics.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reproduction"]


def test_a_failed_reproduction_leaves_the_earlier_one_as_it_was(tmp_path, monkeypatch,
                                                                capsys):
    out = tmp_path / "reproduction"
    assert _reproduce(out) == 0
    before = {p.name: p.read_text() for p in out.iterdir()}

    def refuse(folder, runs):
        raise OSError("No space left on device")
    monkeypatch.setattr(reproduce, "write_figures", refuse)
    assert _reproduce(out, "--overwrite") == 1
    assert _reproduce(out) == 1
    err = capsys.readouterr().err
    assert f"error: {out} could not be written (No space left on device)" in err
    assert f"error: {out}.2 could not be written (No space left on device)" in err
    assert {p.name: p.read_text() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reproduction"]


def test_a_file_in_the_way_is_refused_naming_it(tmp_path, capsys):
    (tmp_path / "taken").write_text("x")
    assert _reproduce(tmp_path / "taken") == 1
    assert f"{tmp_path / 'taken'} exists and is not a folder" in capsys.readouterr().err
