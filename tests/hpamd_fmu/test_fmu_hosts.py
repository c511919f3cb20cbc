"""Every host reproduces the control_design sampled-data model; the cosim CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmu_support import built_fmus, design

from control_design.cli import main
from control_design.metrics import history_peaks as peak_metrics
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from control_design.records import load_record, resample
from hpamd_fmu.hosts import host_unavailable, run_host

H = 0.001
#: El Centro's first 8 s: the peaks (near 2 s) and several periods of every mode.
DURATION = 8.0
#: The agreement bound on peak roof displacement, AMD stroke and force.
PEAK_RTOL = 1e-6
#: Whole histories (measured ~5e-13: round-off of two exponentials).
HISTORY_RTOL = 1e-9

CASES = [("fmpy", "jacobi", 0.001), ("fmpy", "jacobi", 0.0045),
         ("container", "jacobi", 0.001), ("container", "gauss-seidel", 0.001),
         ("container", "gauss-seidel", 0.003), ("libcosim", "jacobi", 0.002)]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


@pytest.fixture(scope="module")
def ground():
    w = resample(load_record("elcentro"), H).accel[:-1]
    return w[:round(DURATION / H)]


def model_response(scheme, delay, ground, fmus):
    loop = multirate_loop(design(), H, delay, scheme, fmus.force_limit)
    resp = simulate_multirate(loop, ground)
    return response_outputs(design(), resp), resp.force


@pytest.mark.parametrize("host,scheme,delay", CASES)
def test_host_reproduces_the_sampled_data_model(fmus, ground, host, scheme, delay):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)
    result = run_host(host, fmus.controller, fmus.structure, ground, H, scheme,
                      {"delay": delay})
    outputs, force = model_response(scheme, delay, ground, fmus)
    ref = peak_metrics(outputs["roof_displacement"], outputs["roof_absolute_acceleration"],
                       outputs["amd_stroke"], force)
    for key in ("roof_displacement_peak_m", "amd_stroke_peak_m", "actuator_force_peak_n",
                "roof_absolute_acceleration_peak_m_s2"):
        assert result.metrics[key] == pytest.approx(ref[key], rel=PEAK_RTOL), key
    for name, hist in outputs.items():
        assert np.max(np.abs(result.outputs[name] - hist)) <= HISTORY_RTOL * np.max(
            np.abs(hist)), name
    assert np.max(np.abs(result.force - force)) <= HISTORY_RTOL * np.max(np.abs(force))
    np.testing.assert_allclose(result.time, H * np.arange(ground.size + 1), rtol=0, atol=1e-12)


def test_jacobi_hosts_agree_with_each_other(fmus, ground):
    runs = {h: run_host(h, fmus.controller, fmus.structure, ground[:3000], H, "jacobi",
                        {"delay": H}) for h in ("fmpy", "container", "libcosim")
            if not host_unavailable(h)}
    base = runs.pop("fmpy")
    for other in runs.values():
        for name, hist in base.outputs.items():
            assert np.max(np.abs(other.outputs[name] - hist)) <= HISTORY_RTOL * np.max(
                np.abs(hist)), name


def test_cosim_cli_json_reports_the_metrics(capsys):
    assert main(["cosim", "--duration", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m",
                "amd_stroke_peak_m", "actuator_force_peak_n", "actuator_force_peak_kgf"):
        assert key in doc and doc["relative_difference"][key] <= PEAK_RTOL
    assert doc["stable"] is True and doc["effective_delay"] == pytest.approx(0.001)


def test_cosim_cli_warns_before_an_unstable_loop(capsys):
    assert main(["cosim", "--duration", "1", "--delay", "0.01", "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning: the co-simulated loop is unstable" in captured.err
    assert json.loads(captured.out)["stable"] is False


@pytest.mark.parametrize("argv,message", [
    (["cosim", "--step", "0.003"], "does not divide"),
    (["cosim", "--delay", "-0.001"], "--delay: must be non-negative"),
    (["cosim", "--dt", "0"], "--dt: must be positive"),
    (["cosim", "--record", "/no/such/file.csv"], "neither 'elcentro' nor an existing file"),
    (["cosim", "--host", "fmpy", "--scheme", "gauss-seidel"], "supports --scheme jacobi"),
])
def test_cosim_cli_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hpamd: error: ") and message in err and err.count("\n") == 1


def test_fmu_build_cli(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path), "--alpha", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (tmp_path / "HPAMDController.fmu").is_file()
    assert (tmp_path / "HPAMDStructure.fmu").is_file()
    assert doc["alpha"] == 2.0 and len(doc["gain"]) == 2


def test_cosim_cli_with_prebuilt_fmus_uses_the_cli_design(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path), "--alpha", "2"]) == 0
    capsys.readouterr()
    # Other gains than the build's: set as parameters, the reference agrees.
    assert main(["cosim", "--fmus", str(tmp_path), "--alpha", "2", "--r-paper", "2e-6",
                 "--duration", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert max(doc["relative_difference"].values()) <= PEAK_RTOL
    # A structure built for another α is refused in one line.
    assert main(["cosim", "--fmus", str(tmp_path), "--alpha", "4", "--duration", "1"]) == 2
    assert "was built for alpha = 2" in capsys.readouterr().err
