"""``hpamd fmu build|cosim --structure FILE --outputs NAMES``: the FMUs of a building file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fmpy import read_model_description

import control_design as cd
from control_design.building_file import load_building
from control_design.cli import main

ROOT = Path(__file__).resolve().parents[2]
THREE = ROOT / "examples" / "buildings" / "three_storey.toml"
SENSORS = ["roof_velocity", "amd_velocity", "floor_2_velocity"]
#: The CLI's peaks against the sampled-data model (as for the paper's pair).
PEAK_RTOL = 1e-12

TWO_AMDS = """
mass = [2.0e5, 2.0e5, 2.0e5, 2.0e5]
storey_stiffness = [2.5e8, 2.5e8, 2.5e8, 2.5e8]
damping_ratios = [0.02, 0.02, 0.02, 0.02]

[[amd]]
floor = 1
alpha = 4.0
mass = 2000.0

[[amd]]
floor = 3
alpha = 2.0
mass = 1500.0
"""


def test_fmu_build_takes_a_structure_file_and_sensors(tmp_path, capsys):
    assert main(["fmu", "build", "--structure", str(THREE), "--r-paper", "6e-7",
                 "--outputs", ",".join(SENSORS), "--kind", "python", "--out", str(tmp_path),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # Independent: the same design through the API from the same file.
    design = cd.design_controller(cd.HPAMDModel(building=load_building(THREE)),
                                  r_paper=6e-7, outputs=SENSORS)
    assert doc["sensors"] == SENSORS
    assert doc["gain"] == design.gain.ravel().tolist()
    controller = read_model_description(str(tmp_path / "HPAMDController.fmu"))
    assert [v.name for v in controller.modelVariables if v.causality == "input"] == SENSORS
    structure = read_model_description(str(tmp_path / "HPAMDStructure.fmu"))
    outputs = {v.name for v in structure.modelVariables if v.causality == "output"}
    assert {"drift_1", "drift_2", "drift_3", "floor_2_velocity"} <= outputs
    assert "drift_4" not in outputs
    start = {v.name: v.start for v in structure.modelVariables}
    assert float(start["mass"]) == load_building(THREE).amds[0].mass


@pytest.mark.parametrize("fmi_version", ["2", "3"])
def test_cosim_of_a_structure_file_equals_the_multirate_model(capsys, fmi_version):
    assert main(["cosim", "--structure", str(THREE), "--r-paper", "6e-7",
                 "--outputs", ",".join(SENSORS), "--duration", "5", "--quiet", "--json",
                 "--fmi-version", fmi_version]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["relative_difference"]
    assert max(doc["relative_difference"].values()) <= PEAK_RTOL, doc["relative_difference"]


def _refused(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hpamd: error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_cosim_refuses_what_it_cannot_compare_or_wire(tmp_path, capsys):
    two = tmp_path / "two_amds.toml"
    two.write_text(TWO_AMDS)
    err = _refused(capsys, ["cosim", "--structure", str(two), "--r-paper", "6e-7", "--quiet"])
    assert "the peaks of one AMD and the building has 2" in err
    err = _refused(capsys, ["cosim", "--structure", str(THREE), "--r-paper", "6e-7",
                            "--outputs", ",".join(SENSORS), "--host", "container", "--quiet"])
    assert "--host container wires the sensors roof_velocity, amd_velocity" in err
    # FMUs of the paper's frame are not the three-storey building's.
    assert main(["fmu", "build", "--kind", "python", "--out", str(tmp_path / "paper")]) == 0
    capsys.readouterr()
    err = _refused(capsys, ["cosim", "--structure", str(THREE), "--r-paper", "6e-7",
                            "--fmus", str(tmp_path / "paper"), "--quiet"])
    assert "was built for another building or other sensors" in err
