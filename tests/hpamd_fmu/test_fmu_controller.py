"""The controller FMU alone: the sampled, delayed, saturated law; state; bad input."""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Slave, built_fmus
from helpers import rss_kib

from hpamd_fmu.controller_law import latency_steps, timing_problems

H = 0.001


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


@pytest.fixture
def ctrl(fmus):
    s = Slave(fmus.controller, "controller")
    yield s
    s.close()


def inputs(j):
    # A deterministic input sequence (m/s): distinct at every step.
    return 1e-3 * math.sin(0.37 * j + 0.1), 2e-3 * math.cos(0.23 * j)


def expected_force(j_end, g, ratio, latency, limit, start=0):
    """Closed form of the law: the command of the last sample k·N with k·N + d <= j."""
    out = []
    for j in range(start + 1, j_end + 1):
        last = [k for k in range(0, j - latency + 1) if k % ratio == 0]
        if not last:
            out.append(0.0)
            continue
        y = inputs(last[-1])
        u = g[0] * y[0] + g[1] * y[1]
        out.append(max(-limit, min(limit, u)))
    return np.array(out)


def run(slave, j_from, j_to, t0=0.0):
    forces = []
    for j in range(j_from, j_to):
        y = inputs(j)
        slave.set(roof_velocity=y[0], amd_velocity=y[1])
        slave.fmu.doStep(currentCommunicationPoint=j * H, communicationStepSize=H)
        forces.append(slave.get("actuator_force")[0])
    return np.array(forces)


@pytest.mark.parametrize("delay,latency", [(0.0, 1), (0.001, 1), (0.0025, 3), (0.01, 10),
                                           (0.013, 13)])
def test_law_samples_every_period_and_applies_after_the_delay(ctrl, fmus, delay, latency):
    assert latency_steps(delay, H) == latency
    g = (3.0e5, -2.0e5)
    ctrl.init(step=H, delay=delay, gain_roof_velocity=g[0],
              gain_amd_velocity=g[1], force_limit=1e9)
    got = run(ctrl, 0, 60)
    np.testing.assert_array_equal(got, expected_force(60, g, 10, latency, 1e9))


def test_saturation_at_the_force_limit(ctrl):
    g = (5.0e7, 0.0)  # |G y| up to 5e4 N > limit
    ctrl.init(step=H, delay=0.001, gain_roof_velocity=g[0],
              gain_amd_velocity=g[1], force_limit=1000.0)
    got = run(ctrl, 0, 50)
    want = expected_force(50, g, 10, 1, 1000.0)
    np.testing.assert_array_equal(got, want)
    assert np.max(np.abs(got)) == 1000.0


def test_design_gains_are_used_by_default(ctrl, fmus):
    ctrl.init()  # start values of the build: h = 1 ms, τ = 1 ms, 1.5 t
    got = run(ctrl, 0, 40)
    want = expected_force(40, fmus.gain, 10, 1, fmus.force_limit)
    np.testing.assert_array_equal(got, want)


def test_state_saved_mid_run_restores_an_identical_continuation(fmus):
    # delay 25 ms > Δt: two commands are in flight when the state is saved.
    a = Slave(fmus.controller, "a")
    b = Slave(fmus.controller, "b")
    try:
        a.init(step=H, delay=0.025)
        run(a, 0, 37)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = run(a, 37, 120)
        a.fmu.setFMUstate(state)
        again = run(a, 37, 120)
        np.testing.assert_array_equal(again, first)
        # Serialised, into another (fresh, initialised) instance.
        b.init(step=H, delay=0.025)
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(run(b, 37, 120), first)
        np.testing.assert_array_equal(first, expected_force(120, fmus.gain, 10, 25,
                                                            fmus.force_limit, start=37))
        a.fmu.freeFMUstate(state)
    finally:
        a.close()
        b.close()


def test_two_instances_in_one_process_are_independent(fmus):
    a = Slave(fmus.controller, "a")
    b = Slave(fmus.controller, "b")
    try:
        a.init(step=H, delay=0.001, gain_roof_velocity=1e5, gain_amd_velocity=0)
        b.init(step=H, delay=0.004, gain_roof_velocity=-3e5,
               gain_amd_velocity=7e4)
        fa, fb = [], []
        for j in range(50):  # interleaved, b gets other inputs
            y = inputs(j)
            a.set(roof_velocity=y[0], amd_velocity=y[1])
            b.set(roof_velocity=y[0], amd_velocity=y[1])
            a.fmu.doStep(j * H, H)
            b.fmu.doStep(j * H, H)
            fa.append(a.get("actuator_force")[0])
            fb.append(b.get("actuator_force")[0])
        lim = fmus.force_limit
        np.testing.assert_array_equal(fa, expected_force(50, (1e5, 0), 10, 1, lim))
        np.testing.assert_array_equal(fb, expected_force(50, (-3e5, 7e4), 10, 4, lim))
    finally:
        a.close()
        b.close()


#: Bound on the resident-memory growth over 200 instantiate/free cycles after a
#: warm-up of 20 (KiB).  pythonfmu 0.7 keeps the slave class of every
#: instantiation alive (its module is executed again each time): measured
#: 24-27 KiB per cycle for the controller, 29-34 KiB for the structure, i.e.
#: 4.7-6.7 MiB per 200 cycles (a toy pythonfmu FMU: 7.5 KiB per cycle).  The
#: bound, 50 KiB per cycle, allows that and fails on any further leak of that
#: order (e.g. a freed instance's state or caches kept).
CYCLE_GROWTH_BOUND_KIB = 10 * 1024


def test_200_instantiate_free_cycles_and_reset_do_not_grow(fmus):
    def cycle():
        s = Slave(fmus.controller, "cycle")
        s.init(step=H)
        out = run(s, 0, 12)
        s.close()
        return out

    want = expected_force(12, fmus.gain, 10, 1, fmus.force_limit)
    for _ in range(20):
        cycle()
    gc.collect()
    before = rss_kib()
    for _ in range(200):
        np.testing.assert_array_equal(cycle(), want)  # reset gives a fresh run
    gc.collect()
    assert rss_kib() - before < CYCLE_GROWTH_BOUND_KIB


@pytest.mark.parametrize("bad,at", [(math.nan, 30), (math.inf, 30), (-math.inf, 30),
                                    (math.nan, 33)])
def test_non_finite_input_is_an_error_with_a_message_never_a_nan_force(ctrl, bad, at):
    ctrl.init(step=H)
    run(ctrl, 0, at)  # a finite command is in effect
    before = ctrl.get("actuator_force")[0]
    assert before != 0.0
    ctrl.set(roof_velocity=0.0, amd_velocity=bad)
    with pytest.raises(FMICallException) as err:
        ctrl.fmu.doStep(at * H, H)  # 30: a sample instant, 33: between samples
    assert err.value.status == 2  # fmi2Discard: pythonfmu 0.7's non-OK, non-fatal status
    assert any("non-finite input" in m for m in ctrl.log), ctrl.log
    force = ctrl.get("actuator_force")[0]
    assert math.isfinite(force) and force == before


@pytest.mark.parametrize("values,message", [
    ({"step": 0.003}, "does not divide dt"),
    ({"delay": -0.001}, "delay must be non-negative"),
    ({"dt": 0.0}, "dt must be positive"),
    ({"force_limit": -1.0}, "force_limit must be positive"),
])
def test_bad_parameters_are_refused_at_initialisation(ctrl, values, message):
    # The reason is logged at fmi2ExitInitializationMode (pythonfmu 0.7 can
    # only return OK there without turning the refusal into fmi2Fatal), and
    # every step is then discarded with it.
    ctrl.init(**values)
    assert any(message in m for m in ctrl.log), ctrl.log
    with pytest.raises(FMICallException) as err:
        ctrl.fmu.doStep(0.0, 0.001)
    assert err.value.status == 2
    assert any("refused at initialisation" in m and message in m for m in ctrl.log)


def test_the_master_stops_at_a_refused_initialisation(fmus):
    from hpamd_fmu.hosts import CosimError, run_host

    with pytest.raises(CosimError, match="refused at initialisation: delay must be non-neg"):
        run_host("fmpy", fmus.controller, fmus.structure, np.zeros(10), H,
                 controller_values={"delay": -0.001})


def test_a_step_that_does_not_divide_the_period_is_refused_at_the_step(ctrl):
    ctrl.init(step=H)
    ctrl.fmu.doStep(0.0, 2 * H)  # 2 ms divides Δt = 10 ms: accepted
    with pytest.raises(FMICallException) as err:
        ctrl.fmu.doStep(2 * H, 3 * H)
    assert err.value.status == 2  # pythonfmu 0.7's only non-OK, non-fatal status
    assert any("h = 0.003 s does not divide dt 0.01 s" in m for m in ctrl.log)


def test_timing_problems_lists_every_problem():
    problems = timing_problems(0.0, -1.0, 0.0, -5.0)
    assert len(problems) == 4
    assert timing_problems(0.01, 0.0, 0.001) == []
    assert "does not divide" in timing_problems(0.01, 0.0, 0.004)[0]
