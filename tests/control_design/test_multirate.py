"""The multi-rate co-simulation loop: simulation, lifted map, poles and stability."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

import control_design as cd
from control_design.cli import main
from control_design.multirate import (
    latency_steps,
    lifted_matrix,
    multirate_loop,
    multirate_modes,
    simulate_multirate,
)

DT = 0.01


def paper_design(alpha):
    return cd.design_controller(cd.HPAMDModel(alpha, 400.0), r_paper=cd.PAPER_CASES[alpha],
                                dt=DT)


def sorted_poles(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((np.round(p.imag, 9), np.round(p.real, 9)))]


@pytest.mark.parametrize("alpha", [1, 2, 4])
def test_one_step_delay_loop_equals_python_control_interconnection(alpha):
    # h = Δt, τ = h: the ZOH plant (control.sample_system) closed through a
    # one-step delay z^-1 and the gain (control.feedback).  13 poles: 12 of
    # the plant, 1 of the delay.
    d = paper_design(alpha)
    lifted = lifted_matrix(multirate_loop(d, DT, DT))
    plant = control.sample_system(control.ss(d.model.Ac, d.model.Bc, d.D, 0), DT, "zoh")
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], DT)
    loop = control.feedback(plant, delay * d.gain, sign=1)
    ours, ref = sorted_poles(np.linalg.eigvals(lifted)), sorted_poles(control.poles(loop))
    assert ours.size == ref.size == 13
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10)


@pytest.mark.parametrize("step", [0.001, 0.0025, 0.005])
def test_gauss_seidel_with_one_step_delay_is_the_zoh_loop(step):
    # Gauss-Seidel with τ <= h has no latency: each command acts from the state
    # it was computed from, held over Δt: the "zoh" evaluation of the core.
    d = paper_design(4)
    lifted = lifted_matrix(multirate_loop(d, step, step, "gauss-seidel"))
    live = np.linalg.eigvals(lifted)
    live = live[np.abs(live) > 1e-12]
    ref = np.linalg.eigvals(cd.closed_loop_matrix(d, "zoh"))
    np.testing.assert_allclose(sorted_poles(live), sorted_poles(ref), rtol=0, atol=1e-9)


def test_coupling_delay_accounted_for_gauss_seidel_tau_2h_is_jacobi_tau_h():
    # The Gauss-Seidel controller reads one step ahead: with τ = 2h its loop
    # latency is one step, as Jacobi's with τ = h.  The lifted maps differ by
    # the sampling phase only (a cyclic shift of the same step product), so
    # their poles are the same.
    d = paper_design(2)
    gs = multirate_loop(d, 0.001, 0.002, "gauss-seidel")
    jac = multirate_loop(d, 0.001, 0.001, "jacobi")
    assert gs.latency == jac.latency == 1 and (gs.offset, jac.offset) == (1, 0)
    a = sorted_poles(np.linalg.eigvals(lifted_matrix(gs)))
    b = sorted_poles(np.linalg.eigvals(lifted_matrix(jac)))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_lifted_map_is_the_simulation_over_one_period():
    # Independent code paths: the step-by-step simulation with its command
    # queue against the product of one-step maps, from a state with commands
    # in flight (after a random history), no ground motion, no saturation.
    d = paper_design(4)
    loop = multirate_loop(d, 0.001, 0.013)
    rng = np.random.default_rng(1)
    w = np.concatenate([rng.normal(size=50), np.zeros(40)])
    resp = simulate_multirate(loop, w)
    L = loop.latency
    j = 50  # a sample instant (N = 10), after the ground motion stopped
    x = np.concatenate([resp.states[j], [_undelayed(resp, loop, j - 1 - i) for i in range(L)]])
    M = lifted_matrix(loop)
    x_next = M @ x
    np.testing.assert_allclose(x_next[:12], resp.states[j + 10], rtol=1e-10,
                               atol=1e-12 * np.abs(resp.states).max())


def _undelayed(resp, loop, j):
    # v_j: the force that acts L steps later.
    return resp.force[j + loop.latency]


def test_latency_rule():
    assert latency_steps(0.0, 0.001) == 1
    assert latency_steps(0.001, 0.001) == 1
    assert latency_steps(0.0025, 0.001) == 3
    assert latency_steps(0.01, 0.001) == 10


@pytest.mark.parametrize("alpha", [1, 2, 4])
def test_one_millisecond_loops_are_stable(alpha):
    m = multirate_modes(paper_design(alpha), 0.001, 0.001)
    assert m.stable
    # Marginal rigid-body pole of the AMD position (velocity feedback) only.
    assert len(m.rigid_body) == 1 and m.spectral_radius == pytest.approx(1.0, abs=1e-9)
    assert all(mode.damping_ratio > 0 for mode in m.modes + m.extra)


@pytest.mark.parametrize("alpha", [2, 4])
def test_ten_millisecond_delay_destabilises_alpha_2_and_4(alpha):
    m = multirate_modes(paper_design(alpha), 0.001, 0.01)
    assert not m.stable and m.spectral_radius > 1.0
    unstable = [x for x in m.modes + m.extra if x.damping_ratio < 0]
    assert len(unstable) == 1
    # Expected: a mode near 20 Hz with negative damping.
    assert 19.0 < unstable[0].frequency_hz < 23.0
    assert abs(unstable[0].z) == pytest.approx(m.spectral_radius, rel=1e-12)


def test_modes_of_the_one_millisecond_loop_stay_near_the_zoh_table():
    # τ = h = 1 ms is 10 % of Δt: the frame's modes move a little from the zoh
    # evaluation (bounds: 10 % in frequency, measured up to 5 %).
    d = paper_design(4)
    ours = multirate_modes(d, 0.001, 0.001)
    zoh = cd.closed_loop_modes(d, "zoh")
    np.testing.assert_allclose(ours.frequencies_hz, zoh.frequencies_hz, rtol=0.1)


def test_modal_cli_cosim_json(capsys):
    argv = ["modal", "--alpha", "4", "--evaluation", "cosim", "--step", "0.001",
            "--delay", "0.01", "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["evaluation"] == "cosim" and doc["stable"] is False
    assert doc["spectral_radius"] > 1.0 and doc["effective_delay"] == pytest.approx(0.01)
    assert main(argv[:-2] + ["0.001", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stable"] is True


def test_bad_loop_parameters():
    d = paper_design(4)
    with pytest.raises(ValueError, match="does not divide"):
        multirate_loop(d, 0.003, 0.001)
    with pytest.raises(ValueError, match="delay must be non-negative"):
        multirate_loop(d, 0.001, -0.001)
    with pytest.raises(ValueError, match="scheme must be one of"):
        multirate_loop(d, 0.001, 0.001, "other")


def test_metric_keys_are_those_of_hpamd_simulate():
    from control_design.metrics import COSIM_METRIC_KEYS, history_peaks
    from control_design.metrics import METRIC_KEYS as SIMULATE_KEYS

    assert len(COSIM_METRIC_KEYS) == 5 and set(COSIM_METRIC_KEYS) <= set(SIMULATE_KEYS)
    peaks = history_peaks([0.0, -2.0], [1.0, 3.0], [0.5, -0.25], [0.0, -9.80665])
    assert tuple(peaks) == COSIM_METRIC_KEYS
    assert peaks == {"roof_absolute_acceleration_peak_m_s2": 3.0, "roof_displacement_peak_m": 2.0,
                     "amd_stroke_peak_m": 0.5, "actuator_force_peak_n": 9.80665,
                     "actuator_force_peak_kgf": pytest.approx(1.0, rel=1e-15)}


def test_simulate_peaks_on_the_cosim_grid_equal_the_multirate_loop_without_latency():
    # Under a constant ground acceleration the record's linear interpolation
    # and the co-simulation's hold per step are the same input, and with the
    # latency set to 0 the multirate loop is the zoh law sampled every Δt and
    # held: the two models coincide, so the peaks on the grid h agree to
    # round-off (1e-9 relative).  The multirate states come from its own
    # step-by-step recursion, not from the intersample code under test.
    import dataclasses

    from control_design.metrics import peak_metrics_on_grid
    from control_design.records import GroundMotion
    from control_design.response import response_metrics

    h, n_dt = 0.001, 300
    d = paper_design(4)
    rec = GroundMotion(name="constant", dt=DT, accel=np.full(n_dt + 1, 1.5))
    resp = cd.simulate(d, rec)
    ours = response_metrics(resp, peak_step=h)["controlled"]
    loop = dataclasses.replace(multirate_loop(d, h, h), latency=0)
    ref = simulate_multirate(loop, np.full(n_dt * round(DT / h), 1.5))
    theirs = peak_metrics_on_grid(ref.states, ref.force, np.full(ref.force.size, 1.5), h,
                                  d.model, controlled=True)
    for key in ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m",
                "amd_stroke_peak_m", "actuator_force_peak_n", "hydraulic_power_peak_w", "sri"):
        assert ours[key] == pytest.approx(theirs[key], rel=1e-9), key
    np.testing.assert_allclose(ours["drift_peaks_m"], theirs["drift_peaks_m"], rtol=1e-9)
    # The sample grid misses the intersample roof acceleration under a held command.
    at_samples = response_metrics(resp)["controlled"]
    key = "roof_absolute_acceleration_peak_m_s2"
    assert at_samples[key] < ours[key]
