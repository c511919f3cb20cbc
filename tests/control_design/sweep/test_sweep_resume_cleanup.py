"""A resumed study removes what a killed run left, and says how many cases it has."""

from __future__ import annotations

from helpers import killed_writer

from control_design.cli import main
from control_design.sweep import load_study, read_results, run_study

STUDY = """\
[study]
name = "cleanup"

[grid]
r_paper = [6e-7, 1e-6]
alpha = 4

[[records]]
kind = "elcentro"
"""


def test_a_rerun_removes_stale_temporaries_and_keeps_the_results(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    first = run_study(load_study(path), out, progress=False, plot=False)
    # What kill -9 leaves: listed temporaries of a chunk and of the outputs.
    stale = killed_writer(out / "chunks", "chunk-0123456789abcdef.parquet") + killed_writer(
        out, "results.csv", "study.json")
    # A user's files, one of them of a temporary's own pattern: never removed.
    users = [out / "my-notes.tmp", out / ".results.csv.mine.tmp"]
    for user in users:
        user.write_text("mine", encoding="utf-8")
    again = run_study(load_study(path), out, progress=False, plot=False)
    assert not any(p.exists() for p in stale)
    assert all(user.read_text(encoding="utf-8") == "mine" for user in users)
    assert again.n_computed == 0 and again.n_reused == first.n_computed
    assert read_results(out).equals(first.table)
    assert not (tmp_path / ".out.lock").exists()


def test_study_run_prints_its_case_count(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    assert main(["study", "run", str(path), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    err = capsys.readouterr().err
    # 2 R values x 1 alpha, times one record: counted by hand from STUDY.
    assert "cleanup: 2 design points x 1 records = 2 cases" in err
