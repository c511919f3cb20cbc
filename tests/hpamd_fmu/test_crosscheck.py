"""``hpamd fmu crosscheck``: the FMI cross-check layout, validated and run as an importer does.

fmpy's own validation (``fmpy.cross_check``) checks the layout; each FMU is
then run with ``fmpy.simulate_fmu`` on its ``_in.csv`` over its
``_ref.opt`` experiment and compared with its ``_ref.csv`` by the rules'
epsilon band (fmpy.cross_check.validate_result: at most 10 % of the samples
outside a band of 10 % of the signal's range) and by the project's own
1e-12 of each signal's peak.  The references themselves are checked against
a fresh run of ``control_design.multirate`` and ``control_design.records``
in the test, so neither side is the file compared with itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.util import read_csv

import control_design as cd
from control_design.cli import main
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.crosscheck import STOP_TIME, crosscheck_problems
from hpamd_fmu.model_description import toolbox_version

H, DELAY = 0.001, 0.001
N = round(STOP_TIME / H)
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
MODELS = ("HPAMDGroundMotion", "HPAMDController", "HPAMDStructure")
#: Each history relative to its peak: the FMUs equal the model to round-off.
RTOL = 1e-12
#: fmpy 0.3's band check imports from scipy.ndimage.filters (deprecated, not ours).
pytestmark = pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")


@pytest.fixture(scope="module")
def vendor(tmp_path_factory):
    out = tmp_path_factory.mktemp("xc") / "vendor"
    code = main(["fmu", "crosscheck", "--out", str(out), "--step", str(H),
                 "--delay", str(DELAY), "--json"])
    assert code == 0
    return out


def folder(vendor, fmi_version, model):
    return (vendor / "fmus" / f"{fmi_version}.0" / "cs" / PLATFORM[fmi_version] / "hpamd"
            / toolbox_version() / model)


@pytest.fixture(scope="module")
def loop_reference():
    design = cd.design_controller(cd.HPAMDModel(4, 400.0), r_paper=6e-7, dt=0.01)
    ground = cd.resample(cd.load_record("elcentro"), H).accel[:N]
    response = simulate_multirate(multirate_loop(design, H, DELAY), ground)
    return ground, response, response_outputs(design, response)


def test_fmpy_finds_no_problem(vendor):
    assert crosscheck_problems(vendor) == []


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_each_model_folder_has_the_rules_files(vendor, fmi_version, model):
    files = sorted(p.name for p in folder(vendor, fmi_version, model).iterdir())
    inputs = [] if model == "HPAMDGroundMotion" else [f"{model}_in.csv"]  # it has none
    assert files == sorted([f"{model}.fmu", f"{model}_ref.csv", *inputs,
                            f"{model}_ref.opt", "ReadMe.md", f"{model}_cc.sh"])
    opt = (folder(vendor, fmi_version, model) / f"{model}_ref.opt").read_text()
    assert opt.split() == ["StepSize,0.001", "StartTime,0.0", f"StopTime,{STOP_TIME!r}",
                           "RelTol,1e-06"]


def test_the_references_are_the_loop_model(vendor, loop_reference):
    ground, response, outputs = loop_reference
    force = read_csv(str(folder(vendor, 2, "HPAMDController") / "HPAMDController_ref.csv"))
    np.testing.assert_array_equal(force["actuator_force"], response.force)
    np.testing.assert_array_equal(force["time"], H * np.arange(N + 1))
    ref = read_csv(str(folder(vendor, 2, "HPAMDStructure") / "HPAMDStructure_ref.csv"))
    for name in ("roof_displacement", "roof_absolute_acceleration", "amd_stroke"):
        np.testing.assert_array_equal(ref[name], outputs[name])
    z = response.states
    np.testing.assert_array_equal(ref["drift_2"], z[:, 4] - z[:, 5])  # floor 2 over floor 1
    np.testing.assert_array_equal(ref["drift_5"], z[:, 1] - z[:, 2])  # roof over floor 4
    assert len(ref.dtype.names) - 1 == 10  # the rules' recommended most
    played = read_csv(str(folder(vendor, 2, "HPAMDGroundMotion") / "HPAMDGroundMotion_ref.csv"))
    np.testing.assert_array_equal(played["ground_acceleration"][:N], ground)
    inputs = read_csv(str(folder(vendor, 2, "HPAMDStructure") / "HPAMDStructure_in.csv"))
    # Held over each step: every time twice, the value before and after it.
    np.testing.assert_array_equal(inputs["ground_acceleration"][0::2], ground)
    np.testing.assert_array_equal(inputs["ground_acceleration"][1::2], ground)


def _run(vendor, fmi_version, model):
    path = folder(vendor, fmi_version, model)
    inputs = path / f"{model}_in.csv"
    return simulate_fmu(str(path / f"{model}.fmu"), output_interval=H, stop_time=STOP_TIME,
                        input=read_csv(str(inputs)) if inputs.exists() else None), \
        read_csv(str(path / f"{model}_ref.csv"))


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_each_fmu_on_its_inputs_gives_its_reference(vendor, fmi_version, model):
    result, reference = _run(vendor, fmi_version, model)
    assert validate_result(result, reference, 0.0, STOP_TIME) is None
    np.testing.assert_array_equal(result["time"], reference["time"])
    for name in reference.dtype.names[1:]:
        peak = np.max(np.abs(reference[name]))
        assert peak > 0, name
        assert np.max(np.abs(result[name] - reference[name])) <= RTOL * peak, name


def test_the_band_rule_fails_a_wrong_result(vendor):
    # The check can fail: a force of the wrong sign (positive feedback read as
    # negative) leaves the band.
    result, reference = _run(vendor, 2, "HPAMDController")
    result["actuator_force"] *= -1.0
    assert "outside epsilon band" in validate_result(result, reference, 0.0, STOP_TIME)
