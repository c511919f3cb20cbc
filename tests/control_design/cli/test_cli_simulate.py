"""``hpamd simulate``: JSON keys, agreement with the library, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import control_design as cd
from control_design.cli import main
from control_design.constants import STANDARD_GRAVITY
from control_design.metrics import METRIC_KEYS, PEAK_KEYS
from control_design.records import load_record, scale_to_pga
from control_design.response import response_metrics, simulate

#: The documented JSON names (docs/RESPONSE.md); spelled out, not imported.
DOCUMENTED_KEYS = {
    "roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri",
    "amd_stroke_peak_m", "actuator_stroke_peak_m", "actuator_force_peak_n",
    "actuator_force_peak_kgf", "hydraulic_power_peak_w",
    "drift_peaks_m",
}


def run_json(capsys, *argv):
    assert main(["simulate", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_json_keys_and_values(capsys):
    doc = run_json(capsys, "--alpha", "4", "--mass", "400", "--r-paper", "6e-7")
    assert set(PEAK_KEYS) == DOCUMENTED_KEYS and set(METRIC_KEYS) < DOCUMENTED_KEYS
    for part in ("controlled", "uncontrolled", "reduction"):
        assert set(doc[part]) == DOCUMENTED_KEYS
    assert doc["evaluation"] == "zoh" and doc["dt"] == 0.01
    assert doc["record"]["steps"] == 3119
    assert doc["record"]["pga_g"] == pytest.approx(0.3188, abs=5e-5)
    # The same numbers as the library with the same inputs.
    design = cd.design_controller(cd.HPAMDModel(alpha=4, mass=400), r_paper=6e-7)
    lib = response_metrics(simulate(design, load_record()))
    for part in ("controlled", "uncontrolled"):
        for key in METRIC_KEYS:
            if lib[part][key] is None:
                assert doc[part][key] is None
            else:
                assert doc[part][key] == pytest.approx(lib[part][key], rel=1e-12)
    c = doc["controlled"]
    assert c["actuator_force_peak_kgf"] == pytest.approx(
        c["actuator_force_peak_n"] / STANDARD_GRAVITY, rel=1e-12)
    assert c["actuator_stroke_peak_m"] == pytest.approx(c["amd_stroke_peak_m"] / 4, rel=1e-12)


def test_simulate_pga_scales_linearly(capsys):
    # Linear system: peaks scale with the PGA, the SRI with its square,
    # reductions not at all.
    a = run_json(capsys, "--alpha", "2", "--r-paper", "1e-6", "--evaluation", "foh")
    b = run_json(capsys, "--alpha", "2", "--r-paper", "1e-6", "--evaluation", "foh",
                 "--pga", "0.6")
    s = 0.6 / a["record"]["pga_g"]
    assert b["controlled"]["actuator_force_peak_n"] == pytest.approx(
        s * a["controlled"]["actuator_force_peak_n"], rel=1e-9)
    assert b["controlled"]["sri"] == pytest.approx(s ** 2 * a["controlled"]["sri"], rel=1e-9)
    assert b["reduction"]["sri"] == pytest.approx(a["reduction"]["sri"], rel=1e-9)


def test_simulate_record_file_and_history(tmp_path, capsys):
    rec = scale_to_pga(load_record(), 0.25)
    path = tmp_path / "rec.txt"
    np.savetxt(path, np.column_stack([rec.time, rec.accel * 100]), header="t a")
    hist = tmp_path / "hist.csv"
    doc = run_json(capsys, "--alpha", "4", "--r-paper", "6e-7", "--record", str(path),
                   "--units", "cm/s2", "--history", str(hist))
    assert doc["record"]["pga_g"] == pytest.approx(0.25, rel=1e-9)
    data = np.genfromtxt(hist, delimiter=",", names=True)
    assert data.shape == (3119,)
    assert np.max(np.abs(data["actuator_force_n"])) == pytest.approx(
        doc["controlled"]["actuator_force_peak_n"], rel=1e-9)


def test_simulate_text_output(capsys):
    assert main(["simulate", "--alpha", "1"]) == 0
    out = capsys.readouterr().out
    assert "peak hydraulic power (W)" in out and "reduction" in out


@pytest.mark.parametrize("argv, message", [
    (["--record", "missing.csv"], "neither 'elcentro' nor an existing file"),
    (["--pga", "-1"], "--pga: must be positive"),
    (["--alpha", "3"], "--r-paper or --r is required"),
    (["--units", "furlongs"], "units"),
    (["--alpha", "4", "--r-paper", "1e-7"], "unstable"),
])
def test_simulate_bad_input(capsys, argv, message):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hpamd: error:") and message in err
    assert err.count("\n") == 1


def test_simulate_bad_record_file_names_file_and_line(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("t,a_g\n0,0.1\n0.01,oops\n", encoding="utf-8")
    assert main(["simulate", "--record", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "line 3" in err


def test_simulate_peak_step_takes_the_peaks_on_the_finer_grid(capsys):
    # The CLI's peaks on the 1 ms grid are the library's (response_metrics with
    # peak_step), and its roof acceleration is the intersample maximum of the
    # time-scale evidence, computed by its own path.
    from control_design.studies.time_scale import intersample_roof_accel

    doc = run_json(capsys, "--alpha", "4", "--r-paper", "6e-7", "--peak-step", "0.001")
    assert doc["peak_step"] == 0.001
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    resp = simulate(design, load_record())
    lib = response_metrics(resp, peak_step=0.001)
    for key in METRIC_KEYS:
        assert doc["controlled"][key] == pytest.approx(lib["controlled"][key], rel=1e-12), key
    fine = np.max(np.abs(intersample_roof_accel(resp, 10)))
    assert doc["controlled"]["roof_absolute_acceleration_peak_m_s2"] == pytest.approx(
        fine, rel=1e-12)
    coarse = run_json(capsys, "--alpha", "4", "--r-paper", "6e-7")
    assert coarse["peak_step"] == 0.01
    assert main(["simulate", "--alpha", "4", "--r-paper", "6e-7", "--peak-step", "0.001"]) == 0
    assert "peaks taken every 0.001 s" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--peak-step", "0.003"], "must divide"),
    (["--peak-step", "-0.001"], "must be positive"),
    (["--peak-step", "nan"], "--peak-step"),
    (["--peak-step", "0.001", "--evaluation", "foh"], "--evaluation zoh"),
])
def test_simulate_peak_step_bad_values(capsys, argv, message):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpamd: error: ")
    assert "--peak-step" in err[0] and message in err[0]
