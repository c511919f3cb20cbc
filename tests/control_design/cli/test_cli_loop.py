"""Delay, limits, centring and model-error options: JSON keys, values, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg

import control_design as cd
from control_design.cli import main
from control_design.constants import STANDARD_GRAVITY

#: docs/LIMITS.md: keys both commands add (spelled out, not imported).
LOOP_KEYS = {"delay_s", "design_law", "command_gains", "centring", "perturbation"}
SIMULATE_KEYS = LOOP_KEYS | {"limits", "noise_rms_m_s", "saturation"}
SATURATION_KEYS = {"engine", "limits", "actuator_velocity_peak_m_s", "controller_force_peak_n",
                   "end_stop_force_peak_n", "force", "velocity", "stroke"}
EPISODE_KEYS = {"samples", "time_s", "episodes", "longest_s"}


def run(capsys, command, *argv):
    code = main([command, *argv, "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def test_modal_delay_aware_json(capsys):
    doc = run(capsys, "modal", "--alpha", "4", "--r-paper", "4e-7", "--delay", "0.01",
              "--design", "delay-aware")
    assert LOOP_KEYS <= set(doc)
    assert doc["delay_s"] == 0.01 and doc["design_law"] == "delay-aware"
    # τ = Δt: one command in flight, K_1 = G D Γ(Δt), Γ from scipy here.
    m = cd.HPAMDModel(alpha=4)
    aug = np.zeros((13, 13))
    aug[:12, :12], aug[:12, 12] = m.Ac, m.Bc[:, 0]
    gamma = scipy.linalg.expm(aug * 0.01)[:12, 12]
    d = cd.design_controller(m, r_paper=4e-7)
    (k1,) = doc["command_gains"]
    assert k1 == pytest.approx(float((d.gain @ d.D @ gamma)[0]), rel=1e-9)
    # docs/DESIGN.md's goal at τ = Δt.
    damping = [mode["damping_ratio"] for mode in doc["modes"]]
    assert doc["stable"] and damping[0] >= 0.25
    assert all(z >= z0 for z, z0 in zip(damping, cd.TABLE_II[None][1], strict=True))


def test_modal_paper_law_with_delay_is_unstable(capsys):
    doc = run(capsys, "modal", "--alpha", "4", "--r-paper", "6e-7", "--delay", "0.01")
    assert doc["design_law"] == "paper" and doc["command_gains"] == [0.0]
    assert doc["stable"] is False and doc["spectral_radius"] > 1


def test_modal_centering_and_perturb(capsys):
    doc = run(capsys, "modal", "--alpha", "4", "--r-paper", "6e-7", "--centring", "0.2,0.1")
    ka = 400 * (2 * np.pi * 0.2) ** 2
    assert doc["centring"]["amd_stiffness_n_m"] == pytest.approx(ka, rel=1e-12)
    assert doc["centring"]["amd_damping_n_s_m"] == pytest.approx(
        2 * 0.1 * 400 * 2 * np.pi * 0.2, rel=1e-12)
    assert doc["rigid_body_poles"] == 0 and doc["spectral_radius"] < 1
    nominal = run(capsys, "modal", "--alpha", "4", "--r-paper", "6e-7")
    stiff = run(capsys, "modal", "--alpha", "4", "--r-paper", "6e-7", "--perturb", "k=0.2")
    assert stiff["perturbation"]["stiffness"] == [0.2] * 5
    assert stiff["gain"] == nominal["gain"]  # designed on the nominal frame
    f0 = nominal["modes"][-1]["frequency_hz"]
    # The 27 Hz mode is almost a pure frame mode: it moves with sqrt(1.2).
    assert stiff["modes"][-1]["frequency_hz"] == pytest.approx(np.sqrt(1.2) * f0, rel=0.01)


def test_simulate_default_keys(capsys):
    doc = run(capsys, "simulate", "--alpha", "4", "--r-paper", "6e-7")
    assert SIMULATE_KEYS <= set(doc)
    assert doc["limits"] is None and doc["saturation"] is None and doc["delay_s"] == 0.0


def test_simulate_limits_json(capsys):
    doc = run(capsys, "simulate", "--alpha", "4", "--r-paper", "4e-7", "--limits", "mts244")
    assert doc["limits"] == {"name": "mts244", "force_n": 1500 * STANDARD_GRAVITY,
                             "stroke_m": 0.075, "velocity_m_s": doc["limits"]["velocity_m_s"]}
    sat = doc["saturation"]
    assert set(sat) == SATURATION_KEYS
    for key in ("force", "velocity", "stroke"):
        assert EPISODE_KEYS <= set(sat[key])
    assert sat["engine"] == "step" and sat["force"]["samples"] > 0
    assert doc["controlled"]["actuator_force_peak_kgf"] <= 1500 * (1 + 1e-12)
    # Without limits the same design asks for more than 1.5 t.
    free = run(capsys, "simulate", "--alpha", "4", "--r-paper", "4e-7")
    assert free["controlled"]["actuator_force_peak_kgf"] > 1500


def test_simulate_noise_is_reproducible(capsys):
    a = run(capsys, "simulate", "--alpha", "2", "--noise", "0.002", "--seed", "3")
    b = run(capsys, "simulate", "--alpha", "2", "--noise", "0.002", "--seed", "3")
    c = run(capsys, "simulate", "--alpha", "2")
    assert a["noise_rms_m_s"] == 0.002 and a["controlled"] == b["controlled"]
    assert a["controlled"]["actuator_force_peak_n"] != c["controlled"]["actuator_force_peak_n"]


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--delay", "0.01", "--evaluation", "foh"], "need --evaluation zoh"),
    (["modal", "--delay", "0.01", "--evaluation", "continuous"], "need --evaluation zoh"),
    (["modal", "--delay", "-0.01"], "--delay: must be non-negative"),
    (["simulate", "--perturb", "q=1"], "perturb must be"),
    (["modal", "--perturb", "k=-1.5"], "stiffness must be > -1"),
    (["modal", "--centring", "abc"], "centering must be"),
    (["modal", "--centring", "0.2", "--amd-stiffness", "10"], "not both"),
    (["simulate", "--limits", "mts999"], "invalid choice"),
])
def test_bad_input(capsys, argv, message):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors exit, also with status 2
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
