"""The pythonfmu3 controller (FMI 3.0, python kind) against the pythonfmu one (FMI 2.0).

Two scripts for two pythonfmu generations with one law: over El Centro the
forces must agree to 1e-12 N, with the delay-aware law and the force limit
acting, and the refusals must be the same (as fmi3Error).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_support import Slave3, built_fmus, built_fmus3, design

import control_design as cd
from control_design.multirate import cosim_law
from hpamd_fmu.build import DEFAULT_DELAY
from hpamd_fmu.hosts import run_host

pytest.importorskip("pythonfmu3", reason="pythonfmu3: pip install '.[fmi3]'")

H = 0.001
FORCE_ATOL = 1e-12  # N
FMI3_ERROR = 3


@pytest.fixture(scope="module")
def python3(tmp_path_factory):
    return built_fmus3(tmp_path_factory, "python")


def test_the_pythonfmu3_controller_validates_with_the_native_variables(python3,
                                                                       tmp_path_factory):
    assert validate_fmu(str(python3.controller)) == []
    md = read_model_description(str(python3.controller))
    assert md.fmiVersion == "3.0" and md.coSimulation.needsExecutionTool
    native = read_model_description(str(built_fmus3(tmp_path_factory, "native").controller))
    key = ("name", "valueReference", "type", "causality", "variability", "unit", "start")
    assert ([tuple(getattr(v, k) for k in key) for v in md.modelVariables]
            == [tuple(getattr(v, k) for k in key) for v in native.modelVariables])


def test_pythonfmu3_controller_equals_the_pythonfmu_controller_over_el_centro(
        python3, tmp_path_factory):
    # The controllers differ, the structure is the same C core in both runs (the
    # pythonfmu structure differs from it by round-off, 1e-12 relative).
    python2 = built_fmus(tmp_path_factory, "python")
    native2 = built_fmus(tmp_path_factory, "native")
    ground = cd.resample(cd.load_record("elcentro"), H).accel[:-1]
    law = cosim_law(design(), H, DEFAULT_DELAY, "jacobi")
    # The delay-aware law and a limit the record reaches (7 kN < the peak).
    values = {"force_limit": 7000.0, **{f"command_gain_{i}": k
                                        for i, k in enumerate(law.command_gains, 1)}}
    assert any(k != 0 for k in law.command_gains)
    runs = {v: run_host("fmpy", ctrl, struct, ground, H, controller_values=values)
            for v, ctrl, struct in ((3, python3.controller, python3.structure),
                                    (2, python2.controller, native2.structure))}
    assert runs[3].force.size == ground.size + 1
    assert np.max(np.abs(runs[3].force - runs[2].force)) <= FORCE_ATOL
    assert np.max(np.abs(runs[3].force)) == 7000.0  # the limit acted


def test_pythonfmu3_refuses_what_the_native_fmu_refuses_with_fmi3error(python3):
    c = Slave3(python3.controller, "controller")
    try:
        c.init()
        with pytest.raises(FMICallException) as info:
            c.fmu.doStep(0.0, 0.003)
        assert info.value.status == FMI3_ERROR
        assert any("h = 0.003 s does not divide dt 0.01 s" in m for m in c.log)
        c.set(roof_velocity=1e-3, amd_velocity=math.nan)
        with pytest.raises(FMICallException) as info:
            c.fmu.doStep(0.0, H)
        assert info.value.status == FMI3_ERROR
        assert any("non-finite input" in m for m in c.log)
        c.set(amd_velocity=0.0, force_limit=-1.0)  # refused: a logged error, value kept
        assert c.get("force_limit")[0] > 0
        c.fmu.doStep(0.0, H)
        assert c.get("time")[0] == H
    finally:
        c.close()
