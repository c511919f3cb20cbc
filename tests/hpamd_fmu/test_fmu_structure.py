"""The structure FMU alone: exact hold per step, state, bad input, a host without numpy."""

from __future__ import annotations

import gc
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Slave, built_fmus, design
from helpers import rss_kib

from control_design.discretize import zoh_matrices
from hpamd_fmu.structure import NUMPY_MISSING, OUTPUTS


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


@pytest.fixture
def struct(fmus):
    s = Slave(fmus.structure, "structure")
    yield s
    s.close()


def forcing(j):
    return 5e3 * math.sin(0.05 * j), 2.0 * math.cos(0.031 * j)  # N, m/s²


def drive(slave, steps, t0=0.0):
    """Step through ``steps`` (list of h), the inputs of ``forcing``; outputs after each."""
    rows, t = [], t0
    for j, h in enumerate(steps):
        u, w = forcing(j)
        slave.set(actuator_force=u, ground_acceleration=w)
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.get(*OUTPUTS))
    return np.array(rows)


def reference(steps, model=None):
    """Independent: scipy's exponential (control_design.zoh_matrices) per step."""
    model = model or design().model
    z = np.zeros(12)
    out = []
    v5 = model.state_index("roof_velocity")
    for j, h in enumerate(steps):
        u, w = forcing(j)
        A, B = zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), h)
        z = A @ z + B @ np.array([u, w])
        x = z[:6]
        acc = model.Ac[v5] @ z + model.Bc[v5, 0] * u + (model.Ec[v5, 0] + 1.0) * w
        out.append({"roof_velocity": z[7], "amd_velocity": z[6], "roof_displacement": x[1],
                    "roof_absolute_acceleration": acc, "amd_displacement": x[0],
                    "amd_stroke": x[0] - x[1], "drift_5": x[1] - x[2], "drift_4": x[2] - x[3],
                    "drift_3": x[3] - x[4], "drift_2": x[4] - x[5], "drift_1": x[5]})
    return np.array([[row[name] for name in OUTPUTS] for row in out])


def assert_close(got, want, rtol=1e-9):
    scale = np.max(np.abs(want), axis=0)
    assert np.all(np.abs(got - want) <= rtol * scale)


def test_outputs_are_the_exact_zero_order_hold(struct):
    struct.init()
    steps = [1e-3] * 300
    assert_close(drive(struct, steps), reference(steps))


def test_variable_steps_use_one_discretisation_per_size(struct):
    struct.init()
    steps = [1e-3, 2.5e-3, 1e-3, 1e-2, 2.5e-3] * 40
    assert_close(drive(struct, steps), reference(steps))


def test_parameters_alpha_mass_coupling(struct):
    import control_design as cd

    struct.init(alpha=2.0, mass=700.0, coupling="momentum")
    steps = [1e-3] * 200
    assert_close(drive(struct, steps), reference(steps, cd.HPAMDModel(2, 700, "momentum")))


def test_state_saved_mid_run_restores_an_identical_continuation(fmus):
    a, b = Slave(fmus.structure, "a"), Slave(fmus.structure, "b")
    try:
        a.init()
        drive(a, [1e-3] * 100)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = drive(a, [1e-3] * 50, t0=0.1)
        a.fmu.setFMUstate(state)
        np.testing.assert_array_equal(drive(a, [1e-3] * 50, t0=0.1), first)
        b.init()
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(drive(b, [1e-3] * 50, t0=0.1), first)
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("name", ["actuator_force", "ground_acceleration"])
def test_non_finite_input_is_refused_with_a_message(struct, name):
    struct.init()
    drive(struct, [1e-3] * 10)
    before = struct.get(*OUTPUTS)
    struct.set(**{name: math.nan})
    with pytest.raises(FMICallException):
        struct.fmu.doStep(0.01, 1e-3)
    assert any("non-finite input" in m for m in struct.log)
    np.testing.assert_array_equal(struct.get(*OUTPUTS), before)


@pytest.mark.parametrize("values,message", [({"alpha": 0.0}, "alpha must be positive"),
                                            ({"mass": -1.0}, "mass must be positive"),
                                            ({"coupling": "other"}, "coupling must be")])
def test_bad_parameters_are_refused_at_initialisation(struct, values, message):
    struct.init(**values)  # logged now, every step discarded (see the controller's test)
    assert any(message in m for m in struct.log), struct.log
    with pytest.raises(FMICallException) as err:
        struct.fmu.doStep(0.0, 1e-3)
    assert err.value.status == 2


def test_a_host_without_numpy_gets_the_documented_message(fmus):
    # A host process whose Python cannot import numpy for the FMU: fmpy needs
    # numpy itself, so the FMU is read and loaded first, then numpy is made
    # unimportable before the instance (and so the FMU's script) is created.
    script = textwrap.dedent(f"""
        import sys
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave
        from hpamd_fmu.hosts.fmpy_master import make_callbacks
        md = read_model_description({str(fmus.structure)!r})
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract({str(fmus.structure)!r}),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
        log = []
        cb = make_callbacks(log)
        sys.modules["numpy"] = None
        s.instantiate(loggingOn=True, callbacks=cb)
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        try:
            s.doStep(0.0, 0.001)
        except FMICallException as exc:
            print("STATUS", exc.status)
        print("LOG", " | ".join(log))
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120)
    assert "STATUS 2" in run.stdout, run.stdout + run.stderr
    assert NUMPY_MISSING in run.stdout


def test_two_instances_with_different_parameters_stay_independent(fmus):
    import control_design as cd

    a, b = Slave(fmus.structure, "a"), Slave(fmus.structure, "b")
    try:
        a.init()
        b.init(alpha=1.0, coupling="momentum")
        ra, rb = [], []
        for j in range(150):  # interleaved
            u, w = forcing(j)
            for s, rows in ((a, ra), (b, rb)):
                s.set(actuator_force=u, ground_acceleration=w)
                s.fmu.doStep(j * 1e-3, 1e-3)
                rows.append(s.get(*OUTPUTS))
        assert_close(np.array(ra), reference([1e-3] * 150))
        assert_close(np.array(rb), reference([1e-3] * 150, cd.HPAMDModel(1, 400, "momentum")))
    finally:
        a.close()
        b.close()


#: Bound on the resident-memory growth over 200 cycles after a warm-up of 20
#: (KiB).  pythonfmu 0.7 executes the slave's module again at each
#: instantiation and keeps it: measured 50-52 KiB per cycle for the structure
#: (its module is larger than the controller's), in this test alone and within
#: the suite.  Twice that fails on a leak of a freed instance's matrices.
STRUCTURE_CYCLE_GROWTH_BOUND_KIB = 200 * 104


def test_200_instantiate_free_cycles_and_reset(fmus):
    steps = [1e-3] * 10
    want = reference(steps)

    def cycle():
        s = Slave(fmus.structure, "cycle")
        s.init()
        out = drive(s, steps)
        s.close()
        return out

    for _ in range(20):
        cycle()
    gc.collect()
    before = rss_kib()
    for _ in range(200):
        assert_close(cycle(), want)
    gc.collect()
    # Exact: no slave outlives its fmi2FreeInstance (pythonfmu runs the slave in
    # this process's interpreter, so the collector sees every one).
    alive = [o for o in gc.get_objects() if type(o).__name__ == "HPAMDStructure"]
    assert alive == []
    assert rss_kib() - before < STRUCTURE_CYCLE_GROWTH_BOUND_KIB
