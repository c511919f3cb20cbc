"""Studies, figures and the report: independent checks and completeness."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

import control_design as cd
from control_design.files import MANIFEST_NAME, record_owned
from control_design.plotting.paper import figure4, figure5, figure6, figure8, figure10
from control_design.records import GroundMotion, load_record, resample
from control_design.report import document
from control_design.report.html import markdown_to_html
from control_design.response import response_metrics, simulate
from control_design.studies.efficiency import (
    FIGURE4_CONFIGS,
    Configuration,
    EfficiencyCurve,
    efficiency_curves,
    force_matched_reductions,
)
from control_design.studies.frequency_response import (
    closed_loop_frequency_system,
    transfer_functions,
)
from control_design.studies.paper_cases import paper_case_responses
from control_design.studies.paper_response import history_peaks


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


@pytest.fixture(scope="module")
def small_curves(elcentro):
    configs = FIGURE4_CONFIGS + (Configuration("same as output", alpha=4.0),)
    return efficiency_curves(configs, [1e-5, 2e-6, 6e-7], ("zoh", "foh"), elcentro)


def test_efficiency_curve_points_equal_direct_simulation(small_curves, elcentro):
    curve = small_curves["output feedback", "zoh"]
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=2e-6)
    direct = response_metrics(simulate(design, elcentro))
    assert curve.actuator_force_peak_kgf[1] == pytest.approx(
        direct["controlled"]["actuator_force_peak_kgf"], rel=1e-12)
    assert curve.reductions_of("sri")[1] == pytest.approx(direct["reduction"]["sri"], rel=1e-12)


def test_force_grows_as_r_falls(small_curves):
    # Physics, not code: a cheaper control weight buys a larger force.
    for curve in small_curves.values():
        assert np.all(np.diff(curve.actuator_force_peak_kgf) > 0)


def test_duplicate_configuration_shares_results(small_curves):
    a = small_curves["output feedback", "foh"]
    b = small_curves["same as output", "foh"]
    np.testing.assert_array_equal(a.actuator_force_peak_kgf, b.actuator_force_peak_kgf)
    assert b.config.label == "same as output"


def test_force_matched_reductions_interpolates_in_log_r():
    r = np.array([1e-5, 1e-6])
    metrics = [{"actuator_force_peak_kgf": 100.0, "roof_absolute_acceleration_peak_m_s2": 8.0,
                "roof_displacement_peak_m": 0.04, "sri": 50.0, "stable": True},
               {"actuator_force_peak_kgf": 300.0, "roof_absolute_acceleration_peak_m_s2": 4.0,
                "roof_displacement_peak_m": 0.02, "sri": 10.0, "stable": True}]
    bare = {"roof_absolute_acceleration_peak_m_s2": 10.0, "roof_displacement_peak_m": 0.05,
            "sri": 100.0}
    curve = EfficiencyCurve(Configuration("x"), "zoh", r, metrics, bare)
    fm = force_matched_reductions(curve, 200.0)
    assert fm["r_paper"] == pytest.approx(np.sqrt(1e-5 * 1e-6), rel=1e-12)
    # (0.2 + 0.6) / 2
    assert fm["roof_absolute_acceleration_peak_m_s2"] == pytest.approx(0.4, rel=1e-12)
    assert fm["sri"] == pytest.approx(0.7, rel=1e-12)  # (0.5+0.9)/2
    assert np.isnan(force_matched_reductions(curve, 1000.0)["sri"])


def test_transfer_function_static_limits():
    # At f -> 0 the roof moves with the ground (absolute acceleration ratio
    # 1) and the frame deflects statically.  Bare frame: K_s x = -M_s 1 a_g.
    # Controlled: the mass block must follow the ground, so the actuator
    # pushes it with u = -α m_a a_g (eq. 1 with ẍ_a = 0), and the paper's
    # B = [-1/α; L] puts all of u on the roof: K_s x = -(M_s 1 + α m_a e_5) a_g.
    tf = transfer_functions([1e-4])
    model = cd.HPAMDModel()
    load = model.Ms @ np.ones(5)
    expected = {"uncontrolled": np.linalg.solve(model.Ks, load)[0]}
    for a in (1, 2, 4):
        roof = np.zeros(5)
        roof[0] = a * model.mass
        expected[f"α = {a}"] = np.linalg.solve(model.Ks, load + roof)[0]
    for label, (acc, disp) in tf["curves"].items():
        assert acc[0] == pytest.approx(1.0, rel=1e-4), label
        assert disp[0] == pytest.approx(expected[label], rel=1e-4), label


def test_transfer_function_matches_a_steady_state_simulation(elcentro):
    # Second method: drive the time-domain engine with a sine and compare the
    # steady-state amplitude with control.frequency_response of the same loop.
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    f = 2.0
    t = 0.01 * np.arange(3000)
    rec = GroundMotion("sine", 0.01, np.sin(2 * np.pi * f * t))
    resp = simulate(design, rec)
    tail = t > 20.0  # modes decay with >= 5 % damping: transient gone
    # Amplitude by projection on sin/cos over whole periods in the tail.
    basis = np.column_stack([np.sin(2 * np.pi * f * t[tail]), np.cos(2 * np.pi * f * t[tail])])
    coef = np.linalg.lstsq(basis, resp.roof_abs_accel[tail], rcond=None)[0]
    amp = np.hypot(*coef)
    sys = closed_loop_frequency_system(design, "zoh")
    import control

    mag = abs(control.frequency_response(sys, [2 * np.pi * f]).complex[0, 0, 0])
    assert amp == pytest.approx(mag, rel=1e-6)


def test_figures_have_labels_and_legends(small_curves, tmp_path):
    responses, bare = paper_case_responses("zoh")
    peaks = history_peaks(responses)
    figs = [figure4(list(small_curves.values())[:2]), figure5(responses[4], peaks),
            figure6(transfer_functions(np.linspace(0.1, 30, 50))),
            figure8(responses, bare, peaks["roof_abs_accel"]),
            figure10(responses, peaks["power"])]
    for i, fig in enumerate(figs):
        assert isinstance(fig, Figure)
        assert all(ax.get_ylabel() for ax in fig.axes)
        assert any(ax.get_legend() is not None for ax in fig.axes)
        assert fig.axes[-1].get_xlabel()
        fig.savefig(tmp_path / f"f{i}.png")
        assert (tmp_path / f"f{i}.png").stat().st_size > 10_000


def test_markdown_to_html():
    text = ("# Title\n\nSome `code` and **bold**.\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
            "* item one\n  continued\n* item two\n\n![Fig](figures/x.png)\n")
    out = markdown_to_html(text)
    assert "<h1>Title</h1>" in out
    assert "<code>code</code>" in out and "<strong>bold</strong>" in out
    assert "<th>a</th>" in out and "<td>2</td>" in out
    assert "<li>item one continued</li>" in out
    assert '<img alt="Fig" src="figures/x.png">' in out


@pytest.mark.slow
def test_reproduce_writes_everything(tmp_path):
    out = tmp_path / "rep"
    docs = tmp_path / "docs" / "REPRODUCTION.md"
    document.reproduce(out, docs_path=docs, progress=False)
    names = {p.name for p in out.iterdir()}
    for stem in ("fig04_efficiency", "fig07_efficiency", "fig11_efficiency",
                 "fig05_amd_stroke_force", "fig06_transfer_functions", "fig08_roof_accel",
                 "fig09_roof_disp", "fig10_power"):
        assert f"{stem}.csv" in names
        assert (out / "figures" / f"{stem}.png").stat().st_size > 10_000
    assert {"REPRODUCTION.md", "REPRODUCTION.html", "paper_numbers.csv"} <= names
    # The delay, limits, drift, α, robustness and baselines sections: figures and data.
    for png in ("delay_sweep", "limits_histories", "drift", "alpha_study",
                "baselines_efficiency"):
        assert (out / "figures" / f"{png}.png").stat().st_size > 10_000
    assert {"delay_sweep.csv", "limits_cases.csv", "drift.csv", "centring_modes.csv",
            "alpha_study.csv", "robustness.csv", "baselines_efficiency.csv",
            "baselines_elcentro.csv"} <= names
    # The time-scale evidence: readings, the time-factor figure, SRI and Table II data.
    assert {"readings.csv", "time_factor_sweep.csv", "sri_variants.csv",
            "table2_readings.csv"} <= names
    assert (out / "figures" / "time_factor.png").stat().st_size > 10_000
    text = (out / "REPRODUCTION.md").read_text(encoding="utf-8")
    assert "**Conclusion.**" in text and "](figures/alpha_study.png)" in text
    # Each verdict of the list follows from readings.csv and its tolerance.
    import csv
    rows = [r for r in csv.DictReader((out / "readings.csv").open(encoding="utf-8"))
            if r["reading"] == "time scale 0.5"]
    assert len(rows) == 14
    for r in rows:
        ok = abs(float(r["deviation"])) <= float(r["tolerance"])
        assert r["reproduced"] == str(ok)
    listed = [line for line in text.splitlines()
              if line.startswith(("* **reproduced**: α", "* **not reproduced**: α"))]
    assert [line.startswith("* **reproduced**") for line in listed] == [
        r["reproduced"] == "True" for r in rows]
    for paper_value in ("70 %", "73 %", "89 %", "2.59", "799", "808", "410", "20 %", "60 %"):
        assert paper_value in text
    doc = docs.read_text(encoding="utf-8")
    assert "](figures/fig04_efficiency.png)" in doc
    # the docs copy carries its figures, byte for byte the output's
    for png in (out / "figures").glob("*.png"):
        assert (docs.parent / "figures" / png.name).read_bytes() == png.read_bytes()
    assert "<img" in (out / "REPRODUCTION.html").read_text(encoding="utf-8")


def _broken_results(progress):
    raise RuntimeError("section failed")


def _half_written(results, out_dir):
    (out_dir / "partial.csv").write_text("half", encoding="utf-8")
    raise RuntimeError("section failed")


def _letter(progress, name="a"):
    return name


def _letter_section(results, out_dir):
    (out_dir / f"{results}.csv").write_text(results, encoding="utf-8")
    return f"section {results}"


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("broken", [document.Section(_half_written),
                                    document.Section(_letter_section, _broken_results)],
                         ids=["in the formatter", "in the study"])
def test_reproduce_is_complete_or_nothing(tmp_path, monkeypatch, workers, broken):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "old.txt").write_text("old", encoding="utf-8")
    record_owned(out, ["old.txt"])  # an earlier report's file

    monkeypatch.setattr(document, "SECTIONS", document.SECTIONS[:1] + [broken])
    with pytest.raises(RuntimeError, match="section failed"):
        document.reproduce(out, progress=False, workers=workers)
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "old.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


@pytest.mark.slow
def test_example_script_runs(tmp_path):
    # The python-control example, as a user runs it (fast grid, Agg).
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[3] / "examples" / "analysis_python_control.py"
    done = subprocess.run([sys.executable, str(script), "--fast", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert "El Centro 1940 N-S (3119 steps" in done.stdout
    assert (tmp_path / "analysis_python_control.png").stat().st_size > 10_000


def test_sections_run_side_by_side_keep_their_order_and_files(tmp_path, monkeypatch):
    # Two workers take the sections longest first; the text comes back in the
    # report's order and every section's files land in the one output folder.
    import functools

    names = list("abcde")
    parts = [document.Section(_letter_section, functools.partial(_letter, name=n))
             for n in names]
    import gc

    texts = document._run_sections(parts, tmp_path, False, workers=2)
    assert texts == [f"section {n}" for n in names]
    assert gc.get_freeze_count() == 0  # the objects frozen for the workers are collected again
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{n}.csv" for n in names]
    with pytest.raises(ValueError, match="workers must be a positive integer, got 0"):
        document.reproduce(tmp_path / "out", progress=False, workers=0)
    # A caller's own frozen objects stay frozen: nothing is unfrozen or frozen
    # again (their count alone could fall: frozen objects still die by reference
    # counting, as other tests' objects may while the workers run).
    calls = []
    gc.freeze()
    try:
        assert gc.get_freeze_count() > 0
        monkeypatch.setattr(gc, "unfreeze", lambda: calls.append("unfreeze"))
        monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
        (tmp_path / "again").mkdir()
        document._run_sections(parts, tmp_path / "again", False, workers=2)
        assert calls == []
    finally:
        monkeypatch.undo()
        gc.unfreeze()


def test_the_marked_peak_is_the_largest_sample():
    # Independent of peak_index: the largest |value| found by sorting.
    from control_design.studies.paper_response import peak_index

    values = np.array([0.5, -3.0, np.nan, 2.9, -1.0])
    order = sorted((abs(v), i) for i, v in enumerate(values) if np.isfinite(v))
    assert peak_index(values) == order[-1][1] == 1
