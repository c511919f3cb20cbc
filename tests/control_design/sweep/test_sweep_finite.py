"""A study whose responses overflow stops with the case named, and writes no such chunk."""

from __future__ import annotations

import pytest

from control_design.sweep import StudyError, load_study, run_study

STUDY = """\
[study]
name = "overflow"

[grid]
r_paper = [6e-7]
alpha = 4

[[records]]
kind = "elcentro"
pga = 1e300
"""


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # on the way to inf
def test_non_finite_metrics_of_a_stable_loop_are_an_error_naming_the_case(tmp_path,
                                                                         monkeypatch):
    # The pga limit is lifted so that the run-time check, not the parser, meets 1e300 g.
    monkeypatch.setenv("HPAMD_MAX_PGA_G", "1e301")
    path = tmp_path / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    with pytest.raises(StudyError) as info:
        run_study(load_study(path), out, progress=False, plot=False)
    message = str(info.value)
    assert "is not finite" in message and "El Centro" in message and "1e+300 g" in message
    assert list((out / "chunks").glob("*.parquet")) == []  # nothing with NaN was kept
    assert not (out / "results.parquet").exists()
