"""The FMI 2.0 rules through the FMI 3.0 layer, with FMI 3.0's status codes.

Refused steps, validated parameters, a finite bounded force, safe states,
unknown value references; and what is FMI 3.0's own: the independent
variable ``time``, the value counts of the getters and setters, no event mode.
fmi3OK 0, fmi3Warning 1, fmi3Discard 2, fmi3Error 3 (FMI 3.0, 2.2.3).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Slave3, built_fmus3, design

H = 0.001
FMI3_ERROR = 3
FMI3_DISCARD = 2


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus3(tmp_path_factory, "native")


@pytest.fixture
def ctrl(fmus):
    s = Slave3(fmus.controller, "controller")
    yield s
    s.close()


@pytest.fixture
def struct(fmus):
    s = Slave3(fmus.structure, "structure")
    yield s
    s.close()


def _status(call) -> int:
    try:
        call()
    except FMICallException as exc:
        return exc.status
    return 0


def test_a_step_that_does_not_divide_the_period_is_fmi3error_naming_both(ctrl):
    ctrl.init()
    assert _status(lambda: ctrl.fmu.doStep(0.0, 0.003)) == FMI3_ERROR
    assert any("h = 0.003 s does not divide dt 0.01 s" in m for m in ctrl.errors)
    # Nothing happened: time is still 0, and the run goes on with a good step.
    assert ctrl.get("time")[0] == 0.0
    ctrl.fmu.doStep(0.0, 0.002)
    assert ctrl.get("time")[0] == 0.002


@pytest.mark.parametrize("t,h", [(math.nan, H), (0.0, math.inf), (0.0, -H)])
def test_non_finite_or_non_positive_step_is_fmi3error(ctrl, t, h):
    ctrl.init()
    assert _status(lambda: ctrl.fmu.doStep(t, h)) == FMI3_ERROR
    assert any("the time must be finite and the step positive" in m for m in ctrl.errors)


def test_the_structure_refuses_an_infinite_step_and_keeps_finite_outputs(struct):
    struct.init()
    struct.set(actuator_force=100.0)
    assert _status(lambda: struct.fmu.doStep(0.0, math.inf)) == FMI3_ERROR
    assert np.all(struct.get("roof_displacement", "roof_absolute_acceleration") == 0.0)


@pytest.mark.parametrize("values,message", [
    ({"step": 0.003}, "does not divide dt"),
    ({"force_limit": -1.0}, "force_limit must be positive"),
    ({"command_gain_3": math.inf}, "command_gain_3 must be a finite number"),
])
def test_bad_parameters_are_fmi3error_at_exit_initialization(ctrl, values, message):
    ctrl.fmu.enterInitializationMode(startTime=0.0)
    ctrl.set(**values)
    assert _status(ctrl.fmu.exitInitializationMode) == FMI3_ERROR
    assert any(message in m and "refused at initialisation" in m for m in ctrl.errors)


def test_a_fixed_parameter_after_initialisation_is_fmi3error(ctrl):
    ctrl.init()
    assert _status(lambda: ctrl.set(dt=0.02)) == FMI3_ERROR
    assert any("dt is a fixed parameter" in m for m in ctrl.errors)
    assert ctrl.get("dt")[0] == design().dt


@pytest.mark.parametrize("value", [-100.0, math.nan, 0.0])
def test_a_bad_force_limit_is_refused_the_last_good_kept_and_the_force_bounded(ctrl, value):
    ctrl.init()
    ctrl.set(force_limit=5000.0)
    assert _status(lambda: ctrl.set(force_limit=value)) == FMI3_ERROR
    assert ctrl.get("force_limit")[0] == 5000.0
    ctrl.set(roof_velocity=1.0, amd_velocity=0.0)
    ctrl.fmu.doStep(0.0, H)
    force = ctrl.get("actuator_force")[0]
    # |G y| = |G_1| x 1 m/s exceeds 5 kN: the kept limit saturates it.
    assert abs(design().gain.ravel()[0]) > 5000.0 and abs(force) == 5000.0


def test_huge_finite_inputs_give_the_saturated_force(ctrl):
    g = design().gain.ravel()
    ctrl.init()
    ctrl.set(roof_velocity=1e306, amd_velocity=-1e306)
    ctrl.fmu.doStep(0.0, H)
    exact = int(g[0]) * 10**306 - int(g[1]) * 10**306  # exact sign of G y
    limit = ctrl.get("force_limit")[0]
    assert ctrl.get("actuator_force")[0] == (limit if exact > 0 else -limit)


def test_an_overflowing_command_without_a_limit_is_not_ok(ctrl):
    ctrl.init(force_limit=math.inf)
    ctrl.set(roof_velocity=1e306, amd_velocity=-1e306)
    assert _status(lambda: ctrl.fmu.doStep(0.0, H)) in (FMI3_DISCARD, FMI3_ERROR)
    assert any("overflows" in m for m in ctrl.log)
    assert ctrl.get("actuator_force")[0] == 0.0


def test_a_non_finite_input_is_fmi3error_and_the_force_kept(ctrl):
    ctrl.init()
    ctrl.set(roof_velocity=1e-3, amd_velocity=0.0)
    ctrl.fmu.doStep(0.0, H)
    before = ctrl.get("actuator_force")[0]
    ctrl.set(amd_velocity=math.nan)
    assert _status(lambda: ctrl.fmu.doStep(H, H)) == FMI3_ERROR
    assert any("non-finite input" in m for m in ctrl.errors)
    assert ctrl.get("actuator_force")[0] == before and math.isfinite(before)


@pytest.mark.parametrize("call", ["getFloat64", "setFloat64", "getBoolean", "getInt32",
                                  "getFloat32"])
def test_unknown_value_references_are_fmi3error(ctrl, call):
    ctrl.init()
    fn = getattr(ctrl.fmu, call)
    args = ([999],) if call.startswith("get") else ([999], [1.0])
    assert _status(lambda: fn(*args)) == FMI3_ERROR
    assert any("value reference 999" in m for m in ctrl.errors)


def test_time_is_read_only_and_value_counts_must_match(ctrl):
    ctrl.init()
    assert _status(lambda: ctrl.set(time=1.0)) == FMI3_ERROR
    assert any("time is the independent variable" in m for m in ctrl.errors)
    # Two values for one scalar's value reference.
    vr = (ctypes.c_uint32 * 1)(ctrl.vr["delay"])
    values = (ctypes.c_double * 2)(0.0, 0.0)
    assert _status(lambda: ctrl.fmu.fmi3SetFloat64(ctrl.fmu.component, vr, 1, values,
                                                   2)) == FMI3_ERROR
    assert any("2 values for 1 value references" in m for m in ctrl.errors)


def test_event_mode_is_refused_at_instantiation(fmus):
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(fmus.controller, "with_events", eventModeUsed=True)


def test_a_state_restored_from_bytes_continues_identically(fmus):
    a = Slave3(fmus.controller, "a")
    b = Slave3(fmus.controller, "b")
    try:
        a.init(delay=0.025)
        b.init(delay=0.025)
        for j in range(137):
            a.set(roof_velocity=1e-3 * math.sin(0.37 * j), amd_velocity=2e-3 * math.cos(j))
            a.fmu.doStep(j * H, H)
        state = a.fmu.getFMUState()
        blob = a.fmu.serializeFMUState(state)
        a.fmu.freeFMUState(state)
        restored = b.fmu.deserializeFMUState(blob)
        b.fmu.setFMUState(restored)
        b.fmu.freeFMUState(restored)
        for j in range(137, 300):
            for s in (a, b):
                s.set(roof_velocity=1e-3 * math.sin(0.37 * j), amd_velocity=2e-3 * math.cos(j))
                s.fmu.doStep(j * H, H)
            assert a.get("actuator_force")[0] == b.get("actuator_force")[0]
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped", "foreign"])
def test_a_bad_serialized_state_is_fmi3error_and_freeing_is_safe(fmus, damage):
    source = Slave3(fmus.controller, "source")
    other = Slave3(fmus.structure, "other")
    try:
        source.init()
        other.init()
        good = source.fmu.serializeFMUState(state := source.fmu.getFMUState())
        source.fmu.freeFMUState(state)
        foreign = other.fmu.serializeFMUState(ostate := other.fmu.getFMUState())
        other.fmu.freeFMUState(ostate)
    finally:
        source.close()
        other.close()
    blob = {"garbage": bytes(range(256)) * 8, "truncated": good[:len(good) // 2],
            "flipped": good[:40] + bytes([good[40] ^ 0x5A]) + good[41:],
            "foreign": foreign}[damage]
    c = Slave3(fmus.controller, "target")
    try:
        c.init()
        assert _status(lambda: c.fmu.deserializeFMUState(blob)) == FMI3_ERROR
        assert any("serialized state" in m for m in c.errors), c.log
        c.fmu.doStep(0.0, H)  # the instance is unharmed
    finally:
        c.close()
