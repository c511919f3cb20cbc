"""A user's OpenSees model as the structure, the controller FMU in the loop.

The example frame (examples/opensees_three_storey.py) under El Centro with
the native controller FMU equals the toolbox's own hysteretic response of
the same building (examples/buildings/three_storey_hysteretic.toml, the
co-simulation's effective delay) within 1 %, while its storeys yield.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import opensees_support as opensees
import pytest
from helpers import run_main

import control_design as cd
from control_design.building_file import load_building
from control_design.cli import main
from control_design.hysteretic_response import simulate_hysteretic
from control_design.laws import law_for
from control_design.records import GroundMotion
from hpamd_fmu.build import build_fmus

REASON = opensees.unavailable()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenSees: {REASON}")


@pytest.fixture(scope="module", autouse=True)
def _opensees_worker():
    yield
    opensees.shutdown()

EXAMPLE = "examples/opensees_three_storey.py"
BUILDING = "examples/buildings/three_storey_hysteretic.toml"
STEP, DELAY, R = 0.001, 0.001, 1e-9


@pytest.mark.slow
def test_example_frame_equals_the_toolbox_hysteretic_response(tmp_path):
    b = load_building(BUILDING)
    model = cd.HPAMDModel(building=b)
    design = cd.design_controller(model, r=R, dt=0.01)
    built = build_fmus(design, tmp_path, delay=DELAY, step=STEP, kind="native")
    rec = cd.load_record("elcentro")
    rec = GroundMotion(name="first 10 s", dt=rec.dt, accel=rec.accel[:501])
    got = opensees.opensees_loop(built.controller, {}, EXAMPLE, STEP, 4, rec)
    # Jacobi: the command computed from the state at t_k acts one step later.
    ours = simulate_hysteretic(design, rec, b.hysteresis, law=law_for(design, STEP))
    assert ours.yielded.any()
    every = int(round(0.01 / STEP))
    for theirs, mine in ((got["roof_displacement"][::every], ours.roof_displacement),
                         (got["amd_stroke"][::every, 0], ours.amd_stroke),
                         (got["actuator_force"][::every, 0], ours.force)):
        assert np.max(np.abs(theirs)) == pytest.approx(np.max(np.abs(mine)), rel=0.01)
    sensed_roof = got["sensors"][::every, 0]
    assert np.max(np.abs(sensed_roof - ours.state("roof_velocity"))) < \
        0.01 * np.max(np.abs(ours.state("roof_velocity")))


def test_cli_opensees_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "model.py"
    bad.write_text("x = 1\n", encoding="utf-8")
    code, _, err = run_main(main, ["cosim", "--opensees", str(bad), "--duration", "0.1",
                                   "--json"], capsys)
    assert code == 2 and err == f"hpamd: error: {bad}: defines no build(ops) function\n"
    code, _, err = run_main(main, ["cosim", "--opensees", str(tmp_path / "none.py")], capsys)
    assert code == 2 and "no such model script" in err and err.count("\n") == 1


@pytest.mark.slow
def test_cli_reports_the_toolbox_model_beside_opensees():
    # In a process of its own, as every OpenSees run of the tests (opensees_support).
    done = subprocess.run([sys.executable, "-m", "control_design", "cosim", "--opensees",
                           EXAMPLE, "--structure", BUILDING, "--r", str(R), "--duration", "3",
                           "--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["host"] == "opensees" and doc["effective_delay"] == pytest.approx(STEP)
    assert max(doc["relative_difference"].values()) < 0.01


@pytest.mark.parametrize("argv", [["fmu", "build", "--out", "unused"], ["cosim"]])
def test_the_python_structure_fmu_refuses_a_yielding_building(argv, capsys):
    code, _, err = run_main(main, [*argv, "--structure", BUILDING, "--r", str(R), "--kind",
                                   "python"], capsys)
    assert code == 2 and "has [hysteresis], the structure with yielding storeys is a " \
        "native FMU only" in err
    assert err.count("\n") == 1
