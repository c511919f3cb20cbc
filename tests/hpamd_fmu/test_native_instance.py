"""The shared C instance layer: the variable table, the state masks, warnings as errors."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Slave, built_fmus

from hpamd_fmu import native, variable_table
from hpamd_fmu.native import C_DIR
from hpamd_fmu.variables import PAPER_INTERFACE


def test_c_variable_files_are_those_of_the_table():
    """hpamd_variables.[ch] in the repository are what the Python table writes."""
    for name, text in variable_table.c_files().items():
        assert (C_DIR / name).read_text(encoding="utf-8") == text, (
            f"{name} is stale: run python -m hpamd_fmu.variable_table")


def test_interface_numbers_the_variables_by_the_table():
    """The paper's value references (independent: the numbers of earlier versions)."""
    ctrl = {v.name: v.value_reference for v in PAPER_INTERFACE.controller.variables}
    assert ctrl == {"roof_velocity": 0, "amd_velocity": 1, "actuator_force": 2,
                    "gain_roof_velocity": 3, "gain_amd_velocity": 4, "force_limit": 5,
                    "command_gain_1": 6, "command_gain_2": 7, "command_gain_3": 8,
                    "command_gain_4": 9, "dt": 10, "delay": 11, "step": 12}
    struct = {v.name: (v.value_reference, v.type) for v in PAPER_INTERFACE.structure.variables}
    assert struct["alpha"] == (13, "Real") and struct["coupling"] == (15, "String")
    assert struct["end_stops"] == (16, "Boolean") and struct["stroke_limit"] == (17, "Real")
    with pytest.raises(ValueError, match="group SENSOR has 2 variables"):
        variable_table.numbered("HPAMDController", {"sensors": 2, "forces": 1},
                                {"SENSOR": [("a", "", None)]})


@pytest.mark.parametrize("model", ["HPAMDController", "HPAMDStructure"])
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_c_sources_compile_without_a_warning(tmp_path, model, fmi_version):
    """-Wall -Wextra -Werror -pedantic with the system compiler (zig's clang in the build)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    files = native.c_sources(model, fmi_version)
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    run = subprocess.run([cc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra",
                          "-Werror", "-pedantic", "-I", str(tmp_path)]
                         + [str(tmp_path / n) for n in files if n.endswith(".c")]
                         + ["-o", str(tmp_path / "out.so"), "-lm"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory, "native")


def test_calls_outside_their_states_are_refused(fmus):
    """FMI 2.0's state machine: getters before initialisation mode, terminate before
    step mode, a step after terminate, setup after initialisation: fmi2Error, logged."""
    s = Slave(fmus.controller)
    try:
        with pytest.raises(FMICallException):
            s.get("actuator_force")
        assert any("fmi2GetReal is not allowed when the instance is instantiated" in m
                   for m in s.log)
        with pytest.raises(FMICallException):
            s.fmu.terminate()
        s.init()
        assert s.get("actuator_force")[0] == 0.0
        with pytest.raises(FMICallException):
            s.fmu.setupExperiment(startTime=0.0)
        s.fmu.doStep(0.0, 0.001)
        s.fmu.terminate()
        assert s.get("actuator_force").shape == (1,)
        with pytest.raises(FMICallException):
            s.fmu.doStep(0.001, 0.001)
        assert any("fmi2DoStep is not allowed when the instance is terminated" in m
                   for m in s.log)
        with pytest.raises(FMICallException):
            s.set(roof_velocity=1.0)
        s.fmu.reset()
        s.init()
        s.fmu.doStep(0.0, 0.001)
    finally:
        s.fmu.freeInstance()


def test_a_freed_or_foreign_pointer_is_not_an_instance(fmus):
    """A call on another library's instance returns fmi2Error and touches nothing."""
    a = Slave(fmus.controller, "a")
    b = Slave(fmus.structure, "b")
    try:
        a.init()
        with pytest.raises(FMICallException, match="status 3"):
            a.fmu.fmi2DoStep(b.fmu.component, 0.0, 0.001, 0)  # the structure's instance
        a.fmu.doStep(0.0, 0.001)
    finally:
        a.close()
        b.close()
