"""The built FMUs: valid model descriptions, start values, unique modules, same plant."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_support import Slave, built_fmus, design

import control_design as cd
from hpamd_fmu import structure as structure_template
from hpamd_fmu.build import (
    DEFAULT_FORCE_LIMIT,
    build_controller_fmu,
    build_fmus,
    check_structure_plant,
    structure_data,
)
from hpamd_fmu.interface import fmu_interface


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


def test_validate_fmu_reports_no_problem(fmus):
    for path in (fmus.controller, fmus.structure):
        assert validate_fmu(str(path)) == []


def test_fmutool_check_passes(fmus):
    fmutool = Path(sys.executable).with_name("fmutool")
    if not fmutool.exists():
        pytest.skip("fmu-manipulation-toolbox (fmutool) is not installed: pip install '.[hosts]'")
    for path in (fmus.controller, fmus.structure):
        run = subprocess.run([str(fmutool), "-input", str(path), "-check"],
                             capture_output=True, text=True, timeout=120)
        text = run.stdout + run.stderr
        assert run.returncode == 0, text
        assert "No semantic error" in text and "compliant with FMI-2.0" in text


def test_start_values_are_the_design_exactly(fmus):
    g = design().gain.ravel()
    md = read_model_description(str(fmus.controller))
    start = {v.name: v.start for v in md.modelVariables}
    assert float(start["gain_roof_velocity"]) == g[0]
    assert float(start["gain_amd_velocity"]) == g[1]
    assert float(start["dt"]) == design().dt
    # 1.5 t of the MTS 244.11 in N: 1500 kgf x 9.80665 N/kgf.
    assert float(start["force_limit"]) == pytest.approx(1500 * 9.80665, rel=1e-15)


def test_the_api_default_force_limit_is_the_cli_default_no_limit(tmp_path):
    # hpamd fmu build without --force-limit or --limits: force_limit inf (JSON null);
    # build_fmus without force_limit: the same FMU parameter.
    import json

    run = subprocess.run([sys.executable, "-m", "control_design", "fmu", "build", "--json",
                          "--kind", "python", "--out", str(tmp_path / "cli")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["force_limit"] is None
    cli = read_model_description(str(tmp_path / "cli" / "HPAMDController.fmu"))
    built = build_fmus(design(), tmp_path / "api", kind="python")
    api = read_model_description(str(built.controller))
    limit = {md: float(next(v.start for v in md.modelVariables if v.name == "force_limit"))
             for md in (cli, api)}
    assert limit[cli] == limit[api] == DEFAULT_FORCE_LIMIT == built.force_limit == np.inf


def test_units_are_declared(fmus):
    md = read_model_description(str(fmus.controller))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["roof_velocity"] == units["amd_velocity"] == "m/s"
    assert units["actuator_force"] == "N"
    assert units["gain_roof_velocity"] == "N.s/m"
    assert {u.name for u in md.unitDefinitions} >= {"m/s", "N", "N.s/m", "s"}
    md = read_model_description(str(fmus.structure))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["ground_acceleration"] == units["roof_absolute_acceleration"] == "m/s2"
    assert units["roof_displacement"] == units["amd_stroke"] == units["drift_1"] == "m"


def test_model_structure_lists_outputs_and_initial_unknowns(fmus):
    for path in (fmus.controller, fmus.structure):
        md = read_model_description(str(path))
        outputs = {v.name for v in md.modelVariables if v.causality == "output"}
        assert {u.variable.name for u in md.outputs} == outputs
        assert {u.variable.name for u in md.initialUnknowns} == outputs


def _slave_module(path) -> str:
    with zipfile.ZipFile(path) as z:
        return z.read("resources/slavemodule.txt").decode().strip()


def test_module_names_are_unique_to_the_script_and_parameters_come_from_resources(
        fmus, tmp_path):
    ctrl, struct = _slave_module(fmus.controller), _slave_module(fmus.structure)
    assert ctrl.startswith("hpamd_controller_") and struct.startswith("hpamd_structure_")
    before = set(sys.modules)
    other = build_controller_fmu(tmp_path / "other.fmu", [1.0, 2.0], dt=0.01,
                                 kind="python")
    # The script is the same for every design (parameters are in the resource
    # file), so the module name is too; two such FMUs in one process still
    # start from their own parameters.
    assert _slave_module(other) == ctrl
    a, b = Slave(fmus.controller, "a"), Slave(other, "b")
    try:
        assert a.get("gain_roof_velocity")[0] == design().gain.ravel()[0]
        assert b.get("gain_roof_velocity", "gain_amd_velocity").tolist() == [1.0, 2.0]
    finally:
        a.close()
        b.close()
    # The build leaves no script module behind that could shadow an FMU's copy
    # (an FMU instantiated earlier in this process may have imported its own).
    added = {m for m in set(sys.modules) - before if m.startswith("hpamd_")}
    assert not added - {ctrl}


@pytest.mark.parametrize("alpha,mass,coupling", [(1, 400, "paper"), (2, 700, "paper"),
                                                  (4, 400, "momentum"), (3.3, 1000, "momentum")])
def test_structure_fmu_plant_is_the_analysis_model(alpha, mass, coupling):
    model = cd.HPAMDModel(alpha, mass, coupling=coupling)
    Ac, Bc, Ec = structure_template.plant_matrices(structure_data(model), alpha, mass, coupling)
    # Same operations in the same order: identical, not merely close.
    np.testing.assert_array_equal(Ac, model.Ac)
    np.testing.assert_array_equal(Bc, model.Bc)
    np.testing.assert_array_equal(Ec, model.Ec)
    check_structure_plant(model)
    # The outputs that control_design also defines agree.
    si = fmu_interface(model).structure
    Cy, Dy = structure_template.output_matrices(Ac, Bc, Ec, si.output_states,
                                                si.output_accelerations)
    cy, dy = model.output_matrices()
    names = model.output_names
    for name in ["roof_displacement", "roof_velocity", "amd_velocity", "amd_stroke",
                 "roof_absolute_acceleration"]:
        i, k = si.outputs.index(name), names.index(name)
        np.testing.assert_allclose(Cy[i], cy[k], rtol=0, atol=1e-12 * abs(cy[k]).max())
        np.testing.assert_allclose(Dy[i], dy[k], rtol=0, atol=1e-12 * max(abs(dy[k]).max(), 1))


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2, 0.05])
def test_numpy_expm_matches_scipy(h):
    model = cd.HPAMDModel(4, 400)
    aug = np.zeros((14, 14))
    aug[:12, :12] = model.Ac
    aug[:12, 12:13], aug[:12, 13:] = model.Bc, model.Ec
    ours = structure_template.expm(aug * h)
    ref = scipy.linalg.expm(aug * h)
    assert np.max(np.abs(ours - ref)) <= 1e-12 * np.max(np.abs(ref))
