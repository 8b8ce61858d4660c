"""Output folders: numbered instead of overwritten, nothing left behind by a failure."""

import pytest

from vessel_control.commands.folders import CreatedFolder, output_folder


def test_an_empty_or_missing_folder_is_used_as_named(tmp_path):
    assert output_folder(str(tmp_path / "new")) == (str(tmp_path / "new"), None)
    (tmp_path / "empty").mkdir()
    assert output_folder(str(tmp_path / "empty"))[0] == str(tmp_path / "empty")


def test_a_folder_with_results_gives_the_next_numbered_one(tmp_path):
    for name in ("run", "run.2"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text("{}")
    folder, note = output_folder(str(tmp_path / "run"))
    assert folder == str(tmp_path / "run.3")
    assert "already holds results" in note and "--overwrite" in note
    assert output_folder(str(tmp_path / "run"), overwrite=True)[0] == str(tmp_path / "run")


def test_a_file_in_the_way_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(NotADirectoryError, match="is not a folder"):
        output_folder(str(tmp_path / "f"))


def test_a_failure_removes_what_it_created(tmp_path):
    target = tmp_path / "runs" / "out"
    with pytest.raises(RuntimeError):
        with CreatedFolder(str(target)):
            (target / "params").mkdir()
            raise RuntimeError("node refused its parameters")
    assert list(tmp_path.iterdir()) == []                 # runs/ too


def test_a_failed_overwrite_restores_the_old_results(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "metrics.json").write_text("old")
    with pytest.raises(RuntimeError):
        with CreatedFolder(str(target), replace=True):
            (target / "metrics.json").write_text("half")
            raise RuntimeError("stalled")
    assert (target / "metrics.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    with CreatedFolder(str(target), replace=True):
        (target / "metrics.json").write_text("new")
    assert (target / "metrics.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
