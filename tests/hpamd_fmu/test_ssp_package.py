"""The SSP package: valid against the standard's schemas, the design's values, named errors.

The schemas are the Modelica Association's SSP 1.0 and 2.0 XSDs
(tests/data/ssp_schema, BSD-2).  The expected values come from the design
(``control_design``) and from the loop's definition (which output feeds
which input), not from the FMUs or the package's own reader.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest
from lxml import etree
from test_nstorey_pair import DESIGNS

import control_design as cd
from control_design.files import NotOwnedError
from hpamd_fmu.build import build_fmus
from hpamd_fmu.native import host_platform
from hpamd_fmu.ssp import SSPError
from hpamd_fmu.ssp_build import write_hpamd_ssp
from hpamd_fmu.ssp_read import read_ssp, ssp_problems

SCHEMAS = Path(__file__).resolve().parents[1] / "data" / "ssp_schema"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
H, DELAY = 0.001, 0.001
#: El Centro's duration on the communication grid (1559 samples of 0.02 s).
STOP_TIME = 31.18
VERSIONS = {"1.0": 2, "2.0": 3}


@pytest.fixture(scope="module")
def design():
    return cd.design_controller(cd.HPAMDModel(4, 400.0), r_paper=6e-7, dt=0.01)


@pytest.fixture(scope="module")
def packages(design, tmp_path_factory):
    out = {}
    for version, fmi in VERSIONS.items():
        folder = tmp_path_factory.mktemp(f"ssp{fmi}")
        built = build_fmus(design, folder, delay=DELAY, step=H, fmi_version=fmi,
                           platforms=[host_platform(fmi)])
        out[version] = write_hpamd_ssp(folder / "HPAMD.ssp", built, stop_time=STOP_TIME)
    return out


def _members(path) -> dict:
    with zipfile.ZipFile(path) as z:
        return {name: z.read(name) for name in z.namelist()}


@pytest.mark.parametrize("version", list(VERSIONS))
def test_every_file_of_the_package_validates_against_the_ssp_schemas(packages, version):
    members = _members(packages[version])
    checked = 0
    for name, schema in (("SystemStructure.ssd", "SystemStructureDescription.xsd"),
                         ("resources/controller.ssv", "SystemStructureParameterValues.xsd"),
                         ("resources/structure.ssv", "SystemStructureParameterValues.xsd")):
        xsd = etree.XMLSchema(file=str(SCHEMAS / version / schema))
        doc = etree.fromstring(members[name])
        assert xsd.validate(doc), (name, str(xsd.error_log))
        assert doc.get("version") == version
        checked += 1
    assert checked == 3


def test_the_schemas_refuse_a_broken_description(packages):
    # The check can fail: a connector without its required kind is refused.
    text = _members(packages["1.0"])["SystemStructure.ssd"].replace(b' kind="input"', b"", 1)
    xsd = etree.XMLSchema(file=str(SCHEMAS / "1.0" / "SystemStructureDescription.xsd"))
    assert not xsd.validate(etree.fromstring(text))


def _parameters(xml: bytes) -> dict:
    root = etree.fromstring(xml)
    assert root.get("name") == "design"
    return {p.get("name"): (etree.QName(p[0]).localname, p[0].get("value"))
            for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS)}


@pytest.mark.parametrize("version", list(VERSIONS))
def test_the_parameter_sets_are_the_design(packages, design, version):
    real = "Real" if version == "1.0" else "Float64"
    members = _members(packages[version])
    ctrl = _parameters(members["resources/controller.ssv"])
    g = design.gain.ravel()
    assert ctrl["gain_roof_velocity"] == (real, repr(float(g[0])))
    assert ctrl["gain_amd_velocity"] == (real, repr(float(g[1])))
    assert float(ctrl["dt"][1]) == design.dt == 0.01
    assert float(ctrl["delay"][1]) == DELAY and float(ctrl["step"][1]) == H
    assert [float(ctrl[f"command_gain_{i}"][1]) for i in range(1, 5)] == [0.0] * 4
    # No force limit: inf is the FMU's own start value, left out for libcosim.
    assert "force_limit" not in ctrl
    struct = _parameters(members["resources/structure.ssv"])
    assert struct["alpha"] == (real, "4.0") and struct["mass"] == (real, "400.0")
    assert struct["coupling"] == ("String", "paper")
    assert struct["end_stops"] == ("Boolean", "false")
    assert float(struct["stroke_limit"][1]) == 0.075


def _connections(xml: bytes) -> set:
    root = etree.fromstring(xml)
    return {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
             c.get("endConnector"))
            for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)}


def test_the_connections_close_the_loop(packages):
    # The loop of docs/FMU.md: the sensed velocities to the controller, the force back;
    # without a ground-motion FMU the ground acceleration is the host's.
    assert _connections(_members(packages["1.0"])["SystemStructure.ssd"]) == {
        ("structure", "roof_velocity", "controller", "roof_velocity"),
        ("structure", "amd_velocity", "controller", "amd_velocity"),
        ("controller", "actuator_force", "structure", "actuator_force")}


def test_units_and_the_default_experiment(packages):
    root = etree.fromstring(_members(packages["1.0"])["SystemStructure.ssd"])
    units = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib)
             for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    assert units["m/s2"] == {"m": "1", "s": "-2"}
    assert units["N"] == {"kg": "1", "m": "1", "s": "-2"}
    units_used = {c.get("unit") for c in root.iterfind(".//ssd:Connector/ssc:Real", NS)}
    assert units_used == {"m", "m/s", "m/s2", "N"} and units_used <= set(units)
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert float(experiment.get("startTime")) == 0.0
    assert float(experiment.get("stopTime")) == STOP_TIME
    step = experiment.find(".//osp:FixedStepAlgorithm", NS)
    assert float(step.get("baseStepSize")) == H


def test_any_building_with_several_amds(tmp_path):
    design = DESIGNS["10-storey"]()
    built = build_fmus(design, tmp_path, step=H, platforms=[host_platform(2)])
    path = write_hpamd_ssp(tmp_path / "HPAMD.ssp", built, stop_time=2.0)
    xml = _members(path)["SystemStructure.ssd"]
    xsd = etree.XMLSchema(file=str(SCHEMAS / "1.0" / "SystemStructureDescription.xsd"))
    assert xsd.validate(etree.fromstring(xml)), str(xsd.error_log)
    sensors = [s for s in design.outputs]
    assert len(sensors) == 4 and design.model.n_amds == 2
    assert _connections(xml) == (
        {("structure", s, "controller", s) for s in sensors}
        | {("controller", f"actuator_force_{j}", "structure", f"actuator_force_{j}")
           for j in (1, 2)})
    ctrl = _parameters(_members(path)["resources/controller.ssv"])
    g = design.gain
    assert float(ctrl[f"gain_2_{sensors[3]}"][1]) == float(g[1, 3])
    assert ssp_problems(path) == []


def test_a_good_package_has_no_problems_and_reads_back(packages, tmp_path):
    assert ssp_problems(packages["1.0"]) == []
    system = read_ssp(packages["1.0"], tmp_path)
    assert system.step == H and system.stop_time == STOP_TIME
    assert system.unconnected_inputs() == [("structure", "ground_acceleration")]


def _damaged(src: Path, out: Path, member: str, edit) -> Path:
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(out, "w") as w:
        for name in z.namelist():
            data = edit(z.read(name)) if name == member else z.read(name)
            if data is not None:
                w.writestr(name, data)
    return out


DAMAGES = {
    "missing FMU": ("resources/HPAMDController.fmu", lambda b: None,
                    r"HPAMD-bad\.ssp: SystemStructure\.ssd line \d+: ssd:Component 'controller': "
                    r"its FMU resources/HPAMDController\.fmu is not in the package"),
    "unknown variable": ("SystemStructure.ssd",
                         lambda b: b.replace(b'endConnector="amd_velocity"',
                                             b'endConnector="amd_speed"'),
                         r"HPAMD-bad\.ssp: SystemStructure\.ssd line \d+: ssd:Connection "
                         r"structure\.amd_velocity -> controller\.amd_speed: controller has no "
                         r"input connector 'amd_speed'"),
    "wrong type": ("resources/controller.ssv",
                   lambda b: re.sub(rb'(name="dt">\s*<ssv:)Real( value="[^"]*") unit="s"',
                                    rb"\1String\2", b),
                   r"HPAMD-bad\.ssp: resources/controller\.ssv line \d+: ssv:Parameter 'dt' is "
                   r"ssv:String, but dt of HPAMDController\.fmu is a Real"),
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_package_is_one_line_naming_file_and_element(packages, tmp_path, damage):
    member, edit, message = DAMAGES[damage]
    bad = _damaged(packages["1.0"], tmp_path / "HPAMD-bad.ssp", member, edit)
    problems = ssp_problems(bad)
    assert len(problems) == 1 and "\n" not in problems[0]
    assert re.fullmatch(".*" + message, problems[0]), problems[0]
    with pytest.raises(SSPError, match=message):
        read_ssp(bad, tmp_path / "x")


def test_a_connector_the_fmu_lacks_is_named(packages, tmp_path):
    bad = _damaged(packages["1.0"], tmp_path / "HPAMD-bad.ssp", "SystemStructure.ssd",
                   lambda b: b.replace(b'Connector name="drift_1"', b'Connector name="drift_0"'))
    (problem,) = ssp_problems(bad)
    assert re.search(r"ssd:Connector structure\.drift_0: HPAMDStructure\.fmu has no variable",
                     problem)


def test_not_a_package(tmp_path):
    path = tmp_path / "HPAMD.ssp"
    path.write_text("not a zip")
    (problem,) = ssp_problems(path)
    assert problem.startswith(f"{path}: not an SSP package")


def test_a_file_the_toolbox_did_not_write_is_not_replaced(packages, design, tmp_path):
    foreign = tmp_path / "HPAMD.ssp"
    foreign.write_text("mine")
    built = build_fmus(design, tmp_path / "fmus", step=H, platforms=[host_platform(2)])
    with pytest.raises(NotOwnedError):
        write_hpamd_ssp(foreign, built, stop_time=STOP_TIME)
    assert foreign.read_text() == "mine"
