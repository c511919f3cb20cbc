"""Stepping rules, parameter checks, bounded force, states: the native FMUs (and pythonfmu's).

Where pythonfmu 0.7 lets the project implement a rule, the pythonfmu kind is
tested too; it differs in status codes only: its ``doStep`` can return
fmi2Discard but not fmi2Error, and its setters always return fmi2OK (the
refusal is a logged error), see docs/FMU.md.
"""

from __future__ import annotations

import math
import resource
import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Slave, built_fmus, design

import control_design as cd

H = 0.001
DT = 0.01
#: fmi2Error; the pythonfmu kind's doStep refusals are fmi2Discard.
ERROR = {"native": 3, "python": 2}
KINDS = ("native", "python")


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    return {kind: built_fmus(tmp_path_factory, kind) for kind in KINDS}


@pytest.fixture(params=KINDS)
def kind(request):
    return request.param


@pytest.fixture
def ctrl(pairs, kind):
    s = Slave(pairs[kind].controller, f"controller_{kind}")
    yield s
    s.close()


@pytest.fixture
def native_ctrl(pairs):
    s = Slave(pairs["native"].controller, "controller")
    yield s
    s.close()


@pytest.fixture
def native_struct(pairs):
    s = Slave(pairs["native"].structure, "structure")
    yield s
    s.close()


def _status(call) -> int:
    try:
        call()
    except FMICallException as exc:
        return exc.status
    return 0


def _inputs(j):
    return 1e-3 * math.sin(0.37 * j + 0.1), 2e-3 * math.cos(0.23 * j)


# --- the communication step comes from doStep ------------------------------------
@pytest.mark.parametrize("delay", [0.0, 0.003, 0.012])
def test_any_step_that_divides_the_period_works_also_a_varying_one(ctrl, delay):
    g = design().gain.ravel()
    limit = 5000.0
    ctrl.init(delay=delay, force_limit=limit)
    # Each period of 10 ms in steps of 2, 2, 1, 5 ms: all divide Δt.
    steps = [0.002, 0.002, 0.001, 0.005] * 6
    t, points, forces, samples = 0.0, [], [], []
    for j, h in enumerate(steps):
        y = _inputs(j)
        if abs(t - DT * round(t / DT)) < 1e-12:
            u = g[0] * y[0] + g[1] * y[1]
            samples.append((t, max(-limit, min(limit, u))))
        ctrl.set(roof_velocity=y[0], amd_velocity=y[1])
        ctrl.fmu.doStep(t, h)
        t += h
        points.append(t)
        forces.append(ctrl.get("actuator_force")[0])
    # Independent: the command of the latest sample t_k with t_k + τ <= t.
    for t, f in zip(points, forces, strict=True):
        done = [u for tk, u in samples if tk + delay <= t + 1e-12 and tk < t - 1e-12]
        assert f == (done[-1] if done else 0.0)
    assert len({f for f in forces}) > 3


def test_a_step_that_does_not_divide_the_period_is_refused_naming_both(ctrl, kind):
    ctrl.init()
    assert _status(lambda: ctrl.fmu.doStep(0.0, 0.003)) == ERROR[kind]
    assert any("h = 0.003 s does not divide dt 0.01 s" in m for m in ctrl.log)
    # Nothing happened: the run goes on from t = 0 with a good step.
    ctrl.fmu.doStep(0.0, 0.002)


def test_a_step_that_passes_a_sample_instant_is_refused(ctrl, kind):
    ctrl.init()
    ctrl.fmu.doStep(0.0, 0.001)
    ctrl.fmu.doStep(0.001, 0.005)  # to 6 ms
    assert _status(lambda: ctrl.fmu.doStep(0.006, 0.005)) == ERROR[kind]
    assert any("passes the sample instant 0.01 s" in m for m in ctrl.log), ctrl.log


@pytest.mark.parametrize("t,h", [(math.nan, H), (0.0, math.nan), (0.0, math.inf),
                                 (0.0, -H), (0.0, 0.0)])
def test_non_finite_or_non_positive_step_or_time_is_refused(ctrl, kind, t, h):
    ctrl.init()
    assert _status(lambda: ctrl.fmu.doStep(t, h)) == ERROR[kind]
    assert any("the time must be finite and the step positive" in m for m in ctrl.log)


@pytest.mark.parametrize("h", [math.inf, math.nan])
def test_structure_refuses_a_step_it_cannot_hold(pairs, kind, h):
    s = Slave(pairs[kind].structure, "structure")
    try:
        s.init()
        s.set(actuator_force=100.0)
        assert _status(lambda: s.fmu.doStep(0.0, h)) == ERROR[kind]
        y = s.get("roof_displacement", "roof_absolute_acceleration")
        assert np.all(y == 0.0)  # unchanged and finite
    finally:
        s.close()


# --- bounded finite force --------------------------------------------------------
@pytest.mark.parametrize("y", [(1e306, 1e306), (-1e306, 1e306), (1e308, -1e308)])
def test_huge_finite_inputs_give_the_saturated_force(ctrl, y):
    g = design().gain.ravel()
    ctrl.init()
    ctrl.set(roof_velocity=y[0], amd_velocity=y[1])
    ctrl.fmu.doStep(0.0, H)
    force = ctrl.get("actuator_force")[0]
    # Independent: the sign of G·y in exact arithmetic (Python's integers).
    exact = int(g[0]) * int(y[0]) + int(g[1]) * int(y[1])  # |G| > 1: the sign is exact
    limit = ctrl.get("force_limit")[0]
    assert force == (limit if exact > 0 else -limit)


def test_an_overflowing_command_without_a_limit_is_discarded(ctrl, kind):
    ctrl.init(force_limit=math.inf)
    ctrl.set(roof_velocity=1e306, amd_velocity=-1e306)
    assert _status(lambda: ctrl.fmu.doStep(0.0, H)) in (2, ERROR[kind])
    assert any("overflows" in m for m in ctrl.log)
    assert ctrl.get("actuator_force")[0] == 0.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_refused_and_the_force_kept(ctrl, kind, bad):
    ctrl.init()
    ctrl.set(roof_velocity=1e-3, amd_velocity=0.0)
    ctrl.fmu.doStep(0.0, H)
    before = ctrl.get("actuator_force")[0]
    ctrl.set(amd_velocity=bad)
    assert _status(lambda: ctrl.fmu.doStep(H, H)) == ERROR[kind]
    assert any("non-finite input" in m for m in ctrl.log)
    assert ctrl.get("actuator_force")[0] == before and math.isfinite(before)


# --- parameters ------------------------------------------------------------------
@pytest.mark.parametrize("values,message", [
    ({"step": 0.003}, "does not divide dt"),
    ({"delay": -0.001}, "delay must be non-negative"),
    ({"dt": 0.0}, "dt must be positive"),
    ({"force_limit": -1.0}, "force_limit must be positive"),
    ({"force_limit": math.nan}, "force_limit must be positive"),
    ({"gain_roof_velocity": math.nan}, "gain_roof_velocity must be a finite number"),
    ({"command_gain_3": math.inf}, "command_gain_3 must be a finite number"),
])
def test_native_bad_parameters_are_fmi2error_at_exit_initialization(native_ctrl, values,
                                                                     message):
    c = native_ctrl
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.set(**values)
    assert _status(c.fmu.exitInitializationMode) == 3
    assert any(message in m and "refused at initialisation" in m for m in c.log), c.log


def test_native_structure_bad_parameters_are_fmi2error(native_struct):
    s = native_struct
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(alpha=0.0, coupling="sideways")
    assert _status(s.fmu.exitInitializationMode) == 3
    refusal = [m for m in s.log if "refused at initialisation" in m]
    assert refusal and "alpha must be positive" in refusal[0] and "sideways" in refusal[0]


@pytest.mark.parametrize("name,value", [("dt", 0.02), ("delay", 0.0),
                                        ("step", 0.002)])
def test_a_fixed_parameter_after_initialisation_is_refused(ctrl, kind, name, value):
    ctrl.init()
    before = ctrl.get(name)[0]
    status = _status(lambda: ctrl.set(**{name: value}))
    assert status == (3 if kind == "native" else 0)  # pythonfmu: a logged error only
    assert any(f"{name} is a fixed parameter" in m for m in ctrl.log)
    assert ctrl.get(name)[0] == before


@pytest.mark.parametrize("name,value", [("force_limit", -100.0), ("force_limit", math.nan),
                                        ("force_limit", 0.0),
                                        ("gain_roof_velocity", math.nan),
                                        ("gain_amd_velocity", math.inf),
                                        ("command_gain_1", -math.inf)])
def test_a_bad_tunable_value_is_refused_and_the_last_good_kept(ctrl, kind, name, value):
    ctrl.init()
    ctrl.set(force_limit=5000.0)  # a good tunable value after initialisation is taken
    assert ctrl.get("force_limit")[0] == 5000.0
    before = ctrl.get(name)[0]
    assert _status(lambda: ctrl.set(**{name: value})) == (3 if kind == "native" else 0)
    assert ctrl.get(name)[0] == before
    # The law still saturates at the kept limit with a finite force.
    ctrl.set(roof_velocity=1.0, amd_velocity=0.0)
    ctrl.fmu.doStep(0.0, H)
    force = ctrl.get("actuator_force")[0]
    assert math.isfinite(force) and abs(force) <= 5000.0


def test_the_structure_refuses_fixed_parameters_after_initialisation(native_struct):
    s = native_struct
    s.init()
    assert _status(lambda: s.set(alpha=2.0)) == 3
    assert _status(lambda: s.fmu.setString([s.vr["coupling"]], ["momentum"])) == 3
    assert _status(lambda: s.fmu.setBoolean([s.vr["end_stops"]], [True])) == 3
    assert s.get("alpha")[0] == design().model.alpha


@pytest.mark.parametrize("call", ["getReal", "setReal", "getBoolean", "getString",
                                  "getInteger"])
def test_unknown_value_references_are_fmi2error(native_ctrl, call):
    c = native_ctrl
    c.init()
    fn = getattr(c.fmu, call)
    args = ([999],) if call.startswith("get") else ([999], [1.0])
    assert _status(lambda: fn(*args)) == 3
    assert any("unknown" in m and "value reference 999" in m for m in c.log)


def test_other_alpha_mass_and_coupling_are_assembled_in_c(pairs):
    # The resource's plant is for α = 4, 400 kg, paper; others are assembled
    # and discretised by the C code.  Independent: scipy's exponential.
    model = cd.HPAMDModel(2.0, 700.0, coupling="momentum")
    s = Slave(pairs["native"].structure, "structure")
    try:
        s.init(alpha=2.0, mass=700.0, coupling="momentum")
        A, B = cd.zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), H)
        z = np.zeros(12)
        for j in range(200):
            u, w = 1000.0 * math.sin(0.1 * j), 0.5
            s.set(actuator_force=u, ground_acceleration=w)
            s.fmu.doStep(j * H, H)
            z = A @ z + B @ [u, w]
        got = s.get("roof_displacement", "amd_displacement")
        want = z[[model.state_index("roof_displacement"), model.state_index("amd_displacement")]]
        np.testing.assert_allclose(got, want, rtol=1e-11)
    finally:
        s.close()


def test_varying_structure_steps_are_exact_and_memory_is_bounded(pairs, kind):
    # 3000 distinct step sizes: every one is discretised anew (the cache keeps
    # 8); the resident memory must not grow with the number of step sizes.
    model = design().model
    s = Slave(pairs[kind].structure, "structure")
    try:
        s.init()
        rng = np.random.default_rng(7)
        steps = rng.uniform(0.5e-3, 2e-3, 3000)
        t, z = 0.0, np.zeros(12)
        rss0 = None
        for j, h in enumerate(steps):
            s.set(actuator_force=500.0, ground_acceleration=0.1)
            s.fmu.doStep(t, float(h))
            t += float(h)
            if j < 30:  # independent check of the first steps: scipy's exponential
                A, B = cd.zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), float(h))
                z = A @ z + B @ [500.0, 0.1]
                assert s.get("roof_displacement")[0] == pytest.approx(
                    z[model.state_index("roof_displacement")], rel=1e-11)
            if j == 500:
                rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        growth_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0
        assert growth_kib < 1024, f"{growth_kib} KiB over 2500 new step sizes"
    finally:
        s.close()


# --- FMU states ------------------------------------------------------------------
def test_a_serialized_state_continues_identically_in_a_fresh_instance(pairs):
    fmus = pairs["native"]
    a = Slave(fmus.controller, "a")
    b = Slave(fmus.controller, "b")
    try:
        a.init(delay=0.025)
        b.init(delay=0.025)
        for j in range(137):
            y = _inputs(j)
            a.set(roof_velocity=y[0], amd_velocity=y[1])
            a.fmu.doStep(j * H, H)
        blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
        state = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(state)
        b.fmu.freeFMUstate(state)
        for j in range(137, 300):
            y = _inputs(j)
            for s in (a, b):
                s.set(roof_velocity=y[0], amd_velocity=y[1])
                s.fmu.doStep(j * H, H)
            assert a.get("actuator_force")[0] == b.get("actuator_force")[0]
    finally:
        a.close()
        b.close()


def _state_blob(fmu_path, name):
    s = Slave(fmu_path, name)
    try:
        s.init()
        state = s.fmu.getFMUstate()
        blob = s.fmu.serializeFMUstate(state)
        s.fmu.freeFMUstate(state)
        return blob
    finally:
        s.close()


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped", "padded", "empty",
                                    "foreign"])
def test_a_bad_serialized_state_is_fmi2error(pairs, damage):
    fmus = pairs["native"]
    good = _state_blob(fmus.controller, "source")
    blob = {"garbage": bytes(range(256)) * 8, "truncated": good[:len(good) // 2],
            "flipped": good[:40] + bytes([good[40] ^ 0x5A]) + good[41:],
            "padded": good + b"\0", "empty": b"",
            "foreign": _state_blob(fmus.structure, "other")}[damage]
    c = Slave(fmus.controller, "target")
    try:
        c.init()
        assert _status(lambda: c.fmu.deSerializeFMUstate(blob)) == 3
        assert any("serialized state" in m for m in c.log), c.log
        c.fmu.doStep(0.0, H)  # the instance is unharmed
    finally:
        c.close()


def test_model_description_and_gains_of_both_kinds_agree(pairs):
    from fmpy import read_model_description

    for model in ("controller", "structure"):
        native = read_model_description(str(getattr(pairs["native"], model)))
        python = read_model_description(str(getattr(pairs["python"], model)))
        keys = [(v.name, v.valueReference, v.causality, v.variability, v.type, v.unit,
                 v.start) for v in native.modelVariables]
        assert keys == [(v.name, v.valueReference, v.causality, v.variability, v.type,
                         v.unit, v.start) for v in python.modelVariables]
        assert native.coSimulation.needsExecutionTool is False
        assert python.coSimulation.needsExecutionTool is True


def test_resource_file_is_the_only_difference_between_designs(tmp_path):
    # The binary is the same for every design; the parameters are resources.
    from hpamd_fmu.build import build_controller_fmu

    a = build_controller_fmu(tmp_path / "a.fmu", [1.0, 2.0], dt=DT,
                             platforms=["linux64"])
    b = build_controller_fmu(tmp_path / "b.fmu", [3.0, 2.0], dt=DT,
                             platforms=["linux64"])
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        differ = {n for n in za.namelist() if za.read(n) != zb.read(n)}
    assert differ == {"resources/hpamd_parameters.txt", "modelDescription.xml",
                      "documentation/index.html"}


@pytest.mark.parametrize("model", ["controller", "structure"])
def test_both_kinds_declare_empty_dependencies_and_the_build_step(pairs, kind, model):
    from xml.etree import ElementTree as ET

    fmu = getattr(pairs[kind], model)
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    unknowns = list(root.iter("Unknown"))
    assert unknowns and all(u.get("dependencies") == "" for u in unknowns)
    assert float(root.find("DefaultExperiment").get("stepSize")) == H
