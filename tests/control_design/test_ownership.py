"""The toolbox replaces or removes only files it wrote (its manifest lists them).

Each writing command is run with a user's file in its target: a file the
toolbox would have to replace or remove is refused with one line and left as
it was; other files beside the outputs are left untouched.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
from helpers import run_main

from control_design.cli import main
from control_design.files import MANIFEST_NAME, NotOwnedError, atomic_directory, owned_files
from control_design.report import document

REPO = Path(__file__).resolve().parents[2]
STUDY = REPO / "examples" / "study_small.toml"


def _one_line_error(code, err, *words):
    assert code == 2 and err.count("\n") == 1 and err.startswith("hpamd: error: ")
    for word in words:
        assert word in err


def _one_figure(results, out):
    (out / "figures").mkdir(exist_ok=True)
    (out / "figures" / "fig99.png").write_bytes(b"png of the toolbox")
    return "# report\n"


@pytest.fixture
def quick_report(monkeypatch):
    """The report reduced to one section that writes one figure (the rest is not under test)."""
    monkeypatch.setattr(document, "SECTIONS", [document.Section(_one_figure)])


def test_reproduce_refuses_a_folder_holding_a_users_file(tmp_path, capsys, quick_report):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine", encoding="utf-8")
    code, _, err = run_main(main, ["reproduce", "--out", str(out), "--quiet"], capsys)
    _one_line_error(code, err, "keep.txt", "did not write")
    assert (out / "keep.txt").read_text(encoding="utf-8") == "mine"


def test_reproduce_refuses_an_out_that_is_a_file(tmp_path, capsys, quick_report):
    notes = tmp_path / "notes.txt"
    notes.write_text("mine", encoding="utf-8")
    code, _, err = run_main(main, ["reproduce", "--out", str(notes), "--quiet"], capsys)
    _one_line_error(code, err, "notes.txt", "not a folder")
    assert notes.read_text(encoding="utf-8") == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_reproduce_replaces_its_own_folder(tmp_path, capsys, quick_report):
    out = tmp_path / "out"
    for _ in range(2):
        code, _, err = run_main(main, ["reproduce", "--out", str(out), "--quiet"], capsys)
        assert code == 0, err
    assert "figures/fig99.png" in owned_files(out)
    assert (out / "figures" / "fig99.png").read_bytes() == b"png of the toolbox"


def test_update_docs_keeps_a_users_figure_and_refuses_a_users_text(tmp_path, capsys,
                                                                  quick_report):
    some = tmp_path / "some"
    (some / "figures").mkdir(parents=True)
    (some / "figures" / "mine.png").write_bytes(b"the user's figure")
    argv = ["reproduce", "--out", str(tmp_path / "out"), "--quiet",
            "--update-docs", str(some / "notes.md")]
    for _ in range(2):  # the second run replaces what the first wrote
        code, _, err = run_main(main, argv, capsys)
        assert code == 0, err
    assert (some / "figures" / "mine.png").read_bytes() == b"the user's figure"
    assert (some / "figures" / "fig99.png").read_bytes() == b"png of the toolbox"
    assert (some / "notes.md").read_text(encoding="utf-8") == "# report\n"
    # A user's own text of that name is refused before the report runs.
    (tmp_path / "other").mkdir()
    user_notes = tmp_path / "other" / "notes.md"
    user_notes.write_text("my notes", encoding="utf-8")
    code, _, err = run_main(main, argv[:-1] + [str(user_notes)], capsys)
    _one_line_error(code, err, "notes.md", "not written by hpamd")
    assert user_notes.read_text(encoding="utf-8") == "my notes"


def test_update_docs_refuses_a_users_figure_of_the_same_name(tmp_path, capsys, quick_report):
    some = tmp_path / "some"
    (some / "figures").mkdir(parents=True)
    (some / "figures" / "fig99.png").write_bytes(b"the user's figure")
    code, _, err = run_main(main, ["reproduce", "--out", str(tmp_path / "out"), "--quiet",
                                   "--update-docs", str(some / "notes.md")], capsys)
    _one_line_error(code, err, "fig99.png", "not written by hpamd")
    assert (some / "figures" / "fig99.png").read_bytes() == b"the user's figure"
    assert not (some / "notes.md").exists()


def test_study_run_keeps_a_users_file_and_refuses_a_users_result(tmp_path, capsys):
    out = tmp_path / "study"
    out.mkdir()
    (out / "keep.txt").write_text("mine", encoding="utf-8")
    (out / "results.csv").write_text("my results", encoding="utf-8")
    argv = ["study", "run", str(STUDY), "--out", str(out), "--quiet", "--no-plot"]
    code, _, err = run_main(main, argv, capsys)
    _one_line_error(code, err, "results.csv", "not written by hpamd")
    assert (out / "results.csv").read_text(encoding="utf-8") == "my results"
    assert not (out / "chunks").exists()
    (out / "results.csv").unlink()
    code, _, err = run_main(main, argv, capsys)
    assert code == 0, err
    assert (out / "keep.txt").read_text(encoding="utf-8") == "mine"
    assert {"results.csv", "results.parquet", "study.json", "chunks/"} <= owned_files(out)
    code, _, err = run_main(main, argv, capsys)  # a rerun replaces its own outputs
    assert code == 0, err


def test_study_run_refuses_a_users_chunks_folder(tmp_path, capsys):
    out = tmp_path / "study"
    (out / "chunks").mkdir(parents=True)
    code, _, err = run_main(main, ["study", "run", str(STUDY), "--out", str(out),
                                   "--quiet", "--no-plot"], capsys)
    _one_line_error(code, err, "chunks", "not written by hpamd")


def test_history_refuses_a_users_file_and_a_missing_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    user = tmp_path / "h.csv"
    user.write_text("mine", encoding="utf-8")
    code, _, err = run_main(main, ["simulate", "--history", str(user)], capsys)
    _one_line_error(code, err, "--history", "not written by hpamd")
    assert user.read_text(encoding="utf-8") == "mine"
    code, _, err = run_main(main, ["simulate", "--history", "no/such/h.csv"], capsys)
    _one_line_error(code, err, "--history", "does not exist")
    assert not (tmp_path / "no").exists()
    ours = tmp_path / "ours.csv"
    for _ in range(2):  # its own file is replaced
        code, _, err = run_main(main, ["simulate", "--history", str(ours)], capsys)
        assert code == 0, err
    assert ours.read_text(encoding="utf-8").startswith("time_s,")
    assert "ours.csv" in owned_files(tmp_path)


def test_folders_get_the_umasks_mode(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_directory(tmp_path / "out") as tmp:
            (tmp / "a.txt").write_text("x", encoding="utf-8")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755
    assert stat.S_IMODE((tmp_path / "out" / MANIFEST_NAME).stat().st_mode) == 0o644


def test_an_unreadable_manifest_owns_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("x", encoding="utf-8")
    (out / MANIFEST_NAME).write_text("{not json", encoding="utf-8")
    with pytest.raises(NotOwnedError, match="a.txt"), atomic_directory(out):
        pass
    assert (out / "a.txt").exists()
