"""``hpamd fmu build|cosim --structure FILE --outputs NAMES``: the FMUs of a building file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from test_nstorey_hosts import model_peaks

import control_design as cd
from control_design.building_file import load_building
from control_design.cli import main
from control_design.metrics import AMD_KEYS, amd_metric_key, metric_keys
from control_design.multirate import cosim_law, multirate_loop, response_outputs, simulate_multirate
from control_design.records import load_record, resample

ROOT = Path(__file__).resolve().parents[2]
THREE = ROOT / "examples" / "buildings" / "three_storey.toml"
SENSORS = ["roof_velocity", "amd_velocity", "floor_2_velocity"]
#: The CLI's peaks against the sampled-data model (as for the paper's pair).
PEAK_RTOL = 1e-12
H = 0.001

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


def _two_amd_model(tmp_path):
    two = tmp_path / "two_amds.toml"
    two.write_text(TWO_AMDS)
    return two, cd.HPAMDModel(building=load_building(two))


def _model_reference(model, delay, scheme="jacobi", duration=5.0, law="paper"):
    """The multirate model's histories of the CLI's design and record."""
    design = cd.design_controller(model, r_paper=6e-7)
    ground = resample(load_record("elcentro"), H).accel[:-1][:round(duration / H)]
    gains = () if law == "paper" else cosim_law(design, H, delay, scheme, law).command_gains
    ref = simulate_multirate(multirate_loop(design, H, delay, scheme, command_gains=gains),
                             ground)
    return design, ref, response_outputs(design, ref)


@pytest.mark.parametrize("law", ["paper", "delay-aware"])
def test_cosim_of_two_amds_reports_each_amd_s_peaks(tmp_path, capsys, law):
    two, model = _two_amd_model(tmp_path)
    assert main(["cosim", "--structure", str(two), "--r-paper", "6e-7", "--delay", "0.002",
                 "--design", law, "--duration", "5", "--quiet", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    design, ref, outputs = _model_reference(model, 0.002, law=law)
    expected = model_peaks(design, outputs, ref.force)
    assert set(expected) <= set(metric_keys(2))
    for key, value in expected.items():
        assert doc[key] == pytest.approx(value, rel=PEAK_RTOL), key
        assert doc["multirate_model"][key] == pytest.approx(value, rel=PEAK_RTOL), key
        assert doc["relative_difference"][key] <= PEAK_RTOL, key
    # Straight from the states: AMD 2 (floor 3 counting down) stroke and force.
    z = ref.states
    floor = model.n_amds + model.amd_floor_index(1)
    stroke_key = amd_metric_key(AMD_KEYS[0], 2, 2)
    assert doc[stroke_key] == pytest.approx(np.max(np.abs(z[:, 1] - z[:, floor])),
                                            rel=PEAK_RTOL)
    force_keys = [amd_metric_key(key, 2, 2) for key in AMD_KEYS
                  if amd_metric_key(key, 2, 2) in doc and key.endswith("_n")]
    assert force_keys and doc[force_keys[0]] == pytest.approx(np.max(np.abs(ref.force[:, 1])),
                                                              rel=PEAK_RTOL)
    assert doc["alpha"] is None and [a["alpha"] for a in doc["amds"]] == [4.0, 2.0]


@pytest.mark.parametrize("host", ["libcosim", "ecos"])
def test_cosim_text_of_two_amds_on_other_hosts(tmp_path, capsys, host):
    from hpamd_fmu.hosts import host_unavailable

    if host_unavailable(host):
        pytest.skip(host_unavailable(host))
    two, model = _two_amd_model(tmp_path)
    assert main(["cosim", "--structure", str(two), "--r-paper", "6e-7", "--delay", "0.002",
                 "--duration", "3", "--quiet", "--host", host]) == 0
    text = capsys.readouterr().out
    design, ref, outputs = _model_reference(model, 0.002, duration=3.0)
    lines = {line.split()[0]: line for line in text.splitlines() if line.startswith("  ")}
    for key, value in model_peaks(design, outputs, ref.force).items():
        got = float(lines[key].split()[1])
        assert got == pytest.approx(value, rel=1e-5), key  # printed to 6 significant digits


@pytest.mark.parametrize("host,scheme", [("container", "jacobi"),
                                         ("container", "gauss-seidel")])
def test_cosim_of_chosen_sensors_on_the_container(capsys, host, scheme):
    from hpamd_fmu.hosts import host_unavailable

    if host_unavailable(host):
        pytest.skip(host_unavailable(host))
    assert main(["cosim", "--structure", str(THREE), "--r-paper", "6e-7",
                 "--outputs", ",".join(SENSORS), "--host", host, "--scheme", scheme,
                 "--duration", "3", "--quiet", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["relative_difference"]
    assert max(doc["relative_difference"].values()) <= PEAK_RTOL, doc["relative_difference"]


def _refused(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hpamd: error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_cosim_refuses_fmus_of_another_building(tmp_path, capsys):
    # FMUs of the paper's frame are not the three-storey building's.
    assert main(["fmu", "build", "--kind", "python", "--out", str(tmp_path / "paper")]) == 0
    capsys.readouterr()
    err = _refused(capsys, ["cosim", "--structure", str(THREE), "--r-paper", "6e-7",
                            "--fmus", str(tmp_path / "paper"), "--quiet"])
    assert "was built for another building or other sensors" in err
    # Two AMDs: the second AMD's alpha differs from the one the FMUs were built for.
    two, _ = _two_amd_model(tmp_path)
    assert main(["fmu", "build", "--structure", str(two), "--r-paper", "6e-7",
                 "--out", str(tmp_path / "two")]) == 0
    capsys.readouterr()
    other = tmp_path / "other_alpha.toml"
    other.write_text(TWO_AMDS.replace("alpha = 2.0", "alpha = 3.0"))
    err = _refused(capsys, ["cosim", "--structure", str(other), "--r-paper", "6e-7",
                            "--fmus", str(tmp_path / "two"), "--quiet"])
    assert "was built for alpha_2 = 2, mass_2 = 1500" in err and "(AMD 2)" in err
