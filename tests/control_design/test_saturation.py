"""Actuator limits: the derived figures, the saturating engine, its metrics."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import control_design as cd
from control_design.actuator import MTS244, ActuatorLimits, limits_from_name
from control_design.constants import (
    ACTUATOR_PISTON_AREA_M2,
    ACTUATOR_SUPPLY_PRESSURE_PA,
    ACTUATOR_VELOCITY_LIMIT_M_S,
)
from control_design.laws import delay_aware_law
from control_design.metrics import saturation_episodes, saturation_metrics
from control_design.records import load_record, resample
from control_design.saturation import simulate_limited, simulate_limited_batch

G = 9.80665
#: Limits are enforced exactly at the samples; round-off only.
LIMIT_RTOL = 1e-12


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


def test_mts244_figures_from_the_paper():
    # Section 2.1: 1.5 t, ±7.5 cm dynamic, 7.5 cm² at 3000 psi.  Stall force
    # p_s A = 3000 psi x 7.5 cm² = 1582 kgf, just above the rated 1.5 t.
    assert MTS244.force_n == pytest.approx(1500 * G, rel=1e-15)
    assert MTS244.stroke_m == 0.075
    assert ACTUATOR_SUPPLY_PRESSURE_PA * ACTUATOR_PISTON_AREA_M2 / G == pytest.approx(
        1581.9, abs=0.1)
    # 10 gpm at 1000 psi, load 1.5 t: Q = Q_r sqrt((p_s - F/A)/Δp_r), by hand
    # in US units: 10 gpm = 38.5 in³/s; F/A = 3307 lbf / 1.1625 in² = 2845 psi.
    q_in3_s = 10 * 231 / 60 * np.sqrt((3000 - 1500 * 2.20462 / (7.5 / 2.54**2)) / 1000)
    v_by_hand = q_in3_s / (7.5 / 2.54**2) * 0.0254
    assert ACTUATOR_VELOCITY_LIMIT_M_S == pytest.approx(v_by_hand, rel=2e-4)
    assert limits_from_name("mts244") is MTS244 and limits_from_name("none") is None
    with pytest.raises(ValueError, match="limits must be one of"):
        limits_from_name("mts999")
    with pytest.raises(ValueError, match="force_n must be positive"):
        ActuatorLimits(force_n=-1.0)


def test_linear_fast_path_and_step_loop_equal_linear_engine(paper_designs, elcentro):
    # α = 4, R = 6e-7: no MTS limit binds under El Centro, so the auto
    # engine returns the linear response and the step loop reproduces it.
    d = paper_designs[4]
    linear = cd.simulate(d, elcentro, "zoh")
    for engine, expect in (("auto", "linear"), ("step", "step")):
        r = simulate_limited(d, elcentro, MTS244, engine=engine)
        assert r.engine == expect
        scale = np.abs(linear.state_history).max()
        assert np.abs(r.state_history - linear.state_history).max() <= 1e-12 * scale
        assert np.abs(r.force - linear.force).max() <= 1e-12 * np.abs(linear.force).max()
        assert not (r.force_saturated.any() or r.velocity_limited.any() or r.at_end_stop.any())


def _plain_zoh_loop(design, w, F, S, V):
    """An independent reference: the documented limits, one sample at a time.

    The plant matrices come from scipy's matrix exponential here (not the
    toolbox's discretisation); plain Python branches for each limit.
    """
    m = design.model
    n, dt = m.Ac.shape[0], design.dt
    aug = np.zeros((n + 3, n + 3))
    aug[:n, :n], aug[:n, n] = m.Ac, m.Bc[:, 0]
    aug[:n, n + 1] = m.Ec[:, 0]
    aug[n + 1, n + 2] = 1.0 / dt  # the ground input ramps linearly over the sample
    E = scipy.linalg.expm(aug * dt)
    Ad, Bd = E[:n, :n], E[:n, n]
    Gw0, Gw1 = E[:n, n + 1] - E[:n, n + 2], E[:n, n + 2]  # w_{k-1} and w_k weights
    K = (design.gain @ design.D)[0]
    imp = m.Bc[:, 0]
    a = m.alpha
    z = np.zeros(n)
    states, forces = [z.copy()], []
    for k in range(1, w.size):
        u = float(np.clip(K @ z, -F, F))
        zn = Ad @ z + Bd * u + Gw0 * w[k - 1] + Gw1 * w[k]
        vrel = zn[6] - zn[7]
        flow = 0.0
        if abs(vrel) > a * V:
            flow = (np.sign(vrel) * a * V - vrel) / (Bd[6] - Bd[7])
            flow = min(max(flow, -F - u), F - u)
            zn = zn + Bd * flow
        s = zn[0] - zn[1]
        if abs(s) > a * S:
            zn = zn + Bd * (np.sign(s) * a * S - s) / (Bd[0] - Bd[1])
            zn = zn - imp * (zn[6] - zn[7]) / (imp[6] - imp[7])
        forces.append(u + flow)
        z = zn
        states.append(z.copy())
    return np.array(states), np.array(forces)


@pytest.mark.parametrize("alpha, r, limits", [
    (4, 4e-7, ActuatorLimits(force_n=1500 * G, velocity_m_s=0.331, stroke_m=0.075)),
    (1, 1e-5, ActuatorLimits(force_n=1500 * G, velocity_m_s=0.30, stroke_m=0.03)),
    (4, 6e-7, ActuatorLimits(force_n=1200 * G, velocity_m_s=0.14, stroke_m=0.012)),
])
def test_step_loop_equals_plain_loop_and_respects_limits(elcentro, alpha, r, limits):
    d = cd.design_controller(cd.HPAMDModel(alpha=alpha), r_paper=r)
    resp = simulate_limited(d, elcentro, limits)
    assert resp.engine == "step"
    ref_states, ref_force = _plain_zoh_loop(d, elcentro.accel, limits.force_n,
                                            limits.stroke_m, limits.velocity_m_s)
    assert np.abs(resp.state_history - ref_states).max() <= 1e-9 * np.abs(ref_states).max()
    assert np.abs(resp.force[:-1] - ref_force).max() <= 1e-9 * np.abs(ref_force).max()
    # Never beyond a limit at any sample.
    tol = 1 + LIMIT_RTOL
    assert np.abs(resp.force).max() <= limits.force_n * tol
    assert np.abs(resp.controller_force).max() <= limits.force_n * tol
    assert np.abs(resp.actuator_velocity).max() <= limits.velocity_m_s * tol
    assert np.abs(resp.actuator_stroke).max() <= limits.stroke_m * tol
    assert not resp.velocity_unheld.any()
    # ...and each limit did act in at least one of the cases.
    metrics = saturation_metrics(resp)
    assert metrics["engine"] == "step"
    assert sum(metrics[k]["samples"] for k in ("force", "velocity", "stroke")) > 0


def test_flow_limit_beyond_the_force_is_flagged(elcentro):
    # V = 0.12 m/s with α = 4: at a few samples even -F cannot hold the
    # piston at V (the roof drags it); those samples, and only those, exceed V.
    d = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    lim = ActuatorLimits(force_n=1500 * G, velocity_m_s=0.12, stroke_m=0.01)
    resp = simulate_limited(d, elcentro, lim)
    ref_states, _ = _plain_zoh_loop(d, elcentro.accel, lim.force_n, lim.stroke_m,
                                    lim.velocity_m_s)
    assert np.abs(resp.state_history - ref_states).max() <= 1e-9 * np.abs(ref_states).max()
    unheld = np.flatnonzero(resp.velocity_unheld)
    assert unheld.size > 0
    exceeded = np.flatnonzero(np.abs(resp.actuator_velocity) > lim.velocity_m_s * 1.000001)
    # Sample k's flag concerns the velocity at the end of that sample, k + 1.
    assert set(exceeded) <= set(unheld + 1)
    assert np.all(np.abs(resp.force[unheld]) == pytest.approx(lim.force_n, rel=1e-12))


def test_each_limit_acts_where_expected(elcentro):
    # α = 1 at the paper's R: piston velocity 0.48 m/s > 0.33 m/s (the flow
    # limit binds); α = 4, R = 4e-7: 1539 kgf > 1.5 t (the force binds).
    d1 = cd.design_controller(cd.HPAMDModel(alpha=1), r_paper=1e-5)
    d4 = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=4e-7)
    r1, r4 = simulate_limited_batch([d1, d4], elcentro, MTS244, laws=None)
    assert saturation_metrics(r1)["velocity"]["samples"] > 0
    assert saturation_metrics(r4)["force"]["samples"] > 0
    assert saturation_metrics(r4)["velocity"]["samples"] == 0
    # Batched and single runs agree.
    single = simulate_limited(d4, elcentro, MTS244)
    scale = np.abs(r4.state_history).max()
    assert np.abs(single.state_history - r4.state_history).max() <= 1e-12 * scale


def test_delayed_law_limits(elcentro):
    # The delay-aware law at τ = Δt under a force limit below its 980 kgf
    # peak: the controller's saturated commands are the ones in flight.
    d = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=4e-7)
    law = delay_aware_law(d, 0.01)
    lim = ActuatorLimits(force_n=700 * G)
    resp = simulate_limited(d, elcentro, lim, law=law)
    assert resp.engine == "step"
    assert np.abs(resp.force).max() <= lim.force_n * (1 + LIMIT_RTOL)
    # The command in flight is the previous saturated command.
    scale = np.abs(resp.controller_force).max()
    np.testing.assert_allclose(resp.xi[1:, 12], resp.controller_force[:-1], rtol=0,
                               atol=1e-12 * scale)
    # Without the limit: the linear delayed loop, whose force is u_{k-1}.
    free = simulate_limited(d, elcentro, None, law=law)
    np.testing.assert_allclose(free.force[1:], free.command[:-1], rtol=0, atol=1e-9)


def test_quiet_samples_keep_every_bit_of_the_full_step(elcentro, monkeypatch):
    # Exact: where no velocity or stroke limit binds, the step loop adds zeros
    # whose products it took once; every output, signed zeros included (as
    # bytes), equals the loop that takes every product at every sample.  A
    # batch with binding and quiet members, a delayed law (the acting
    # command from the state), noise on the sensors, an unstable loop held
    # by its limits, and the engine run from the first sample.
    import control_design.saturation_loop as loop
    from control_design.laws import paper_law
    from control_design.saturation import limited_histories

    m = cd.HPAMDModel(alpha=4)
    designs = [cd.design_controller(m, r_paper=r) for r in (4e-7, 6e-7, 1e-5)]
    tight = ActuatorLimits(force_n=1200 * G, velocity_m_s=0.14, stroke_m=0.012)
    noise = np.random.default_rng(2).normal(scale=1e-3, size=(elcentro.accel.size, 2))
    cases = [
        dict(designs=designs, limits=MTS244),
        dict(designs=designs, limits=tight, engine="step"),
        dict(designs=designs[:2], limits=tight, laws=[delay_aware_law(d, 0.01)
                                                       for d in designs[:2]]),
        dict(designs=designs[1:2], limits=MTS244, laws=[paper_law(designs[1], 0.01)]),
        dict(designs=designs, limits=tight, noise=noise),
    ]
    runs = {}
    for taken_once in (True, False):
        monkeypatch.setattr(loop, "_ZEROS_TAKEN_ONCE", taken_once)
        runs[taken_once] = [limited_histories(record=elcentro, **case) for case in cases]
    fields = ("xi", "command", "controller_force", "force", "flow_correction", "end_stop_force",
              "force_saturated", "velocity_limited", "at_end_stop", "velocity_unheld")
    compared = 0
    for fast, full in zip(runs[True], runs[False], strict=True):
        for a, b in zip(fast, full, strict=True):
            assert a.engine == b.engine
            for name in fields:
                x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
                assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
                compared += 1
    assert compared == 12 * len(fields)
    # Both paths ran: samples where a velocity or stroke limit binds, and quiet ones.
    stepped = [h for run in runs[True] for h in run if h.engine == "step"]
    binding = sum(int(np.count_nonzero(h.velocity_limited | h.at_end_stop)) for h in stepped)
    assert len(stepped) >= 9 and 0 < binding < sum(h.force.size for h in stepped) // 2


def test_chunks_of_designs_give_every_bit_of_one_batch(elcentro, monkeypatch):
    # Exact: limited_history_chunks with small chunks yields, for each design,
    # the arrays (as bytes) of the whole batch at once; every design once,
    # the linear ones first.  Cases: an unstable loop held by its limits (the
    # step loop from the first sample), late first bindings only (the step
    # loop from a later sample: the linear states before it computed again),
    # the step engine throughout, sensor noise, and no limits.
    import control_design.saturation as saturation
    from control_design.laws import paper_law
    from control_design.saturation import limited_history_chunks

    starts = []
    step_loop = saturation.saturating_recursion

    def recorded(loops, w, limits, xi0, start, extra=None):
        starts.append(start)
        return step_loop(loops, w, limits, xi0, start, extra)

    monkeypatch.setattr(saturation, "saturating_recursion", recorded)
    m = cd.HPAMDModel(alpha=4)
    designs = [cd.design_controller(m, r_paper=r) for r in (1e-7, 4e-7, 6e-7, 1e-5, 1e-4)]
    late = ActuatorLimits(force_n=1400 * G)
    noise = np.random.default_rng(4).normal(scale=1e-3, size=(elcentro.accel.size, 2))
    cases = [
        dict(limits=MTS244, laws=[paper_law(d, 0.01) for d in designs]),
        dict(limits=late),
        dict(limits=MTS244, engine="step"),
        dict(limits=late, noise=noise),
        dict(limits=None),
    ]
    fields = ("xi", "command", "controller_force", "force", "flow_correction", "end_stop_force",
              "force_saturated", "velocity_limited", "at_end_stop", "velocity_unheld")
    step_counts, case_starts = [], []
    all_designs = designs
    for k, case in enumerate(cases):
        # r = 1e-7 is unstable on its own: held by the limits from the first
        # sample in the first and the step-engine cases only.
        designs = all_designs if k in (0, 2) else all_designs[1:]
        starts.clear()
        whole = {i: h for part, hs in limited_history_chunks(designs, elcentro,
                                                             chunk=len(designs), **case)
                 for i, h in zip(part, hs, strict=True)}
        case_starts.append(list(starts))
        step_counts.append(sum(h.engine == "step" for h in whole.values()))
        for chunk in (1, 2):
            seen, engines = [], []
            for part, histories in limited_history_chunks(designs, elcentro, chunk=chunk,
                                                          **case):
                seen.extend(part)
                for i, h in zip(part, histories, strict=True):
                    assert h.engine == whole[i].engine
                    engines.append(h.engine)
                    for name in fields:
                        a, b = np.asarray(getattr(h, name)), np.asarray(getattr(whole[i], name))
                        assert a.tobytes() == b.tobytes(), (case, chunk, i, name)
            assert sorted(seen) == list(range(len(designs)))
            assert engines == sorted(engines)  # "linear" before "step"
    assert case_starts[0] == [0] and case_starts[1][0] > 0 and case_starts[2] == [0]
    assert step_counts[0] >= 1 and 0 < step_counts[1] < len(all_designs) - 1
    assert step_counts[2] == len(all_designs) and step_counts[4] == 0 and case_starts[4] == []


def test_saturation_episodes_by_hand():
    mask = [0, 1, 1, 0, 0, 1, 1, 1, 0, 1]
    assert saturation_episodes(mask) == (3, 3)
    assert saturation_episodes([0, 0]) == (0, 0)
    assert saturation_episodes([1, 1, 1]) == (1, 3)


def test_saturation_metrics_counts(elcentro):
    d = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=4e-7)
    resp = simulate_limited(d, elcentro, MTS244)
    m = saturation_metrics(resp)
    n = int(np.count_nonzero(np.abs(resp.command) > MTS244.force_n))
    assert m["force"]["samples"] == n > 0
    assert m["force"]["time_s"] == pytest.approx(n * 0.01, rel=1e-12)
    assert m["force"]["longest_s"] <= m["force"]["time_s"]
    assert m["limits"]["name"] == "mts244"


def test_unstable_loop_needs_a_limit(elcentro):
    # The paper's gain at τ = Δt is unstable (tests/test_delay.py): linear
    # responses refuse it, while limits keep the response bounded.
    from control_design.laws import paper_law

    d = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    with pytest.raises(ValueError, match="unstable"):
        simulate_limited(d, elcentro, None, law=paper_law(d, 0.01))
    resp = simulate_limited(d, elcentro, MTS244, law=paper_law(d, 0.01))
    assert resp.engine == "step" and np.all(np.isfinite(resp.state_history))
    assert np.abs(resp.force).max() <= MTS244.force_n * (1 + LIMIT_RTOL)


def test_bad_input(paper_designs, elcentro):
    d = paper_designs[4]
    with pytest.raises(ValueError, match="engine must be one of"):
        simulate_limited(d, elcentro, MTS244, engine="fast")
    with pytest.raises(ValueError, match="noise must have shape"):
        simulate_limited(d, elcentro, MTS244, noise=np.zeros((10, 2)))
    with pytest.raises(ValueError, match="limits must be an ActuatorLimits"):
        simulate_limited(d, elcentro, "mts244")
