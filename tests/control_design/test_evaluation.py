"""The benchmark criteria: each measure against an independent formula, the tables, the CLI."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_main

import control_design as cd
from control_design.building_file import load_building
from control_design.cli import main
from control_design.constants import STANDARD_GRAVITY
from control_design.evaluation import CRITERIA, evaluate, response_measures
from control_design.hysteretic_response import simulate_hysteretic
from control_design.opensees_model import rayleigh_of

FRAME = "examples/buildings/paper_frame_hysteretic.toml"
FRAME_PATH = Path(FRAME).resolve()


@pytest.fixture(scope="module")
def frame():
    b = load_building(FRAME)
    model = cd.HPAMDModel(building=b)
    return b, model, cd.design_controller(model, r_paper=6e-7, dt=0.01)


def test_base_shear_is_the_ground_storey_equilibrium(frame):
    # Σ m ẍ_abs = -(f_1 + a1 k_1 ḋ_1 + a0 Σ m ẋ) + Σ_j (B u)_j for a shear building
    # with Rayleigh damping: the inertial sum against the forces at the ground.
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    h = simulate_hysteretic(design, rec, b.hysteresis)
    a0, a1 = rayleigh_of(model)
    k1 = 3660600.0  # the ground storey's spring, the file's last entry
    masses = np.diag(model.M)
    v = h.state_history[:, model.n_dof:]
    drift_rate = v[:, -1]  # storey 1: the first floor against the ground
    ground = (-(h.storey_force[:, 0] + a1 * k1 * drift_rate + a0 * v[:, model.n_amds:]
                @ masses[model.n_amds:]) + h.forces @ model.B.sum(axis=0))
    assert response_measures(h)["base_shear_peak"] == pytest.approx(
        np.max(np.abs(ground)), rel=1e-9)


def test_criteria_against_their_definitions(frame):
    b, model, design = frame
    rec = cd.load_record("elcentro")
    result = evaluate(design, [rec], [1.0, 1.5], hysteresis=b.hysteresis)
    ours = simulate_hysteretic(design, cd.scale_to_pga(rec, 1.5 * rec.pga / STANDARD_GRAVITY),
                               b.hysteresis)
    bare = simulate_hysteretic(None, ours.record, b.hysteresis, model=model)
    peak = lambda a: np.max(np.abs(a))  # noqa: E731
    assert result.values["J1"][1] == pytest.approx(peak(ours.drifts) / peak(bare.drifts))
    weight = STANDARD_GRAVITY * np.sum(np.diag(model.Ms))
    assert result.values["J11"][1] == pytest.approx(peak(ours.force) / weight)
    assert result.values["J7"][1] == pytest.approx(max(ours.ductility) / max(bare.ductility))
    assert result.values["J9"][1] == pytest.approx(ours.yielded.sum() / bare.yielded.sum())
    assert result.values["J12"][1] == pytest.approx(
        peak(ours.amd_stroke) / peak(bare.structure_displacements))
    assert (result.values["J15"][0], result.values["J16"][0]) == (1.0, 2.0)
    assert result.worst("J1") == max(result.values["J1"])


def test_linear_building_gets_the_criteria_that_apply():
    design = cd.design_controller(cd.HPAMDModel(), r_paper=6e-7)
    result = evaluate(design, [cd.load_record("elcentro")], [1.0])
    for key, (_, needs_yield) in CRITERIA.items():
        assert (result.values[key][0] is None) == needs_yield, key
    # The linear response scales with the record: every ratio is the same at any intensity.
    twice = evaluate(design, [cd.load_record("elcentro")], [2.0])
    assert twice.values["J1"][0] == pytest.approx(result.values["J1"][0], rel=1e-12)


def test_tables_carry_the_same_numbers():
    design = cd.design_controller(cd.HPAMDModel(), r_paper=6e-7)
    result = evaluate(design, [cd.load_record("elcentro")], [0.5, 1.0])
    rows = list(csv.reader(io.StringIO(result.to_csv())))
    assert rows[0] == ["criterion", "name", "El Centro 1940 N-S x0.5", "El Centro 1940 N-S x1",
                       "max"]
    j1 = rows[1]
    assert [float(x) for x in j1[2:]] == result.values["J1"] + [result.worst("J1")]
    assert rows[7][2] == ""  # J7 of a linear building
    md = result.to_markdown().splitlines()
    assert md[0].startswith("| criterion | name |") and len(md) == 2 + len(CRITERIA)
    assert result.to_text().splitlines()[1].split()[0] == "J1"


def test_cli_evaluate_json_and_errors(capsys):
    code, out, _ = run_main(main, ["evaluate", "--structure", FRAME, "--r-paper", "6e-7",
                                   "--intensity", "0.5,1.5", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert [c["intensity"] for c in doc["cases"]] == [0.5, 1.5]
    assert doc["hysteretic"] and doc["gain_model"] == "initial stiffness"
    assert doc["criteria"]["J9"]["values"][0] is None  # the bare frame stays elastic at 0.5
    code, _, err = run_main(main, ["evaluate", "--intensity", "-1"], capsys)
    assert code == 2 and err.startswith("hpamd: error: --intensity") and err.count("\n") == 1
    # The actuator's limits act on the yielding building too: J11 is the peak force / W.
    code, out, err = run_main(main, ["evaluate", "--structure", FRAME, "--r-paper", "6e-7",
                                     "--alpha", "1", "--intensity", "1", "--limits", "mts244",
                                     "--json"], capsys)
    assert code == 0, err
    weight = STANDARD_GRAVITY * float(np.sum(load_building(FRAME).matrices()[0]))
    assert 0 < json.loads(out)["criteria"]["J11"]["values"][0] <= 14709.975 / weight + 1e-12


def test_intensity_study_first_yield_is_the_elastic_closed_form(frame):
    # Below the first yield the building is linear, so its peak drifts scale with
    # the intensity: the first storey yields at s* = min_i d_y,i / d_i(1) of the
    # linear peaks d_i(1) at the record's own intensity.
    from control_design.evaluation import intensity_study
    from control_design.response import simulate_history

    b, model, design = frame
    rec = cd.load_record("elcentro")
    linear = np.max(np.abs(simulate_history(None, rec, model=model, dt=0.01).drifts), axis=0)
    dy, _ = b.hysteresis.per_storey()
    first = float(np.min(dy / linear))
    rows = intensity_study(None, rec, [0.5 * first, 0.999 * first, 1.001 * first, 1.5],
                           b.hysteresis, model=model)
    assert [r["yielded_storeys"] for r in rows[:3]] == [0, 0, 1]
    np.testing.assert_allclose(rows[0]["drift_peaks_m"], 0.5 * first * linear, rtol=1e-9)
    assert max(rows[1]["ductility"]) == pytest.approx(0.999, rel=1e-9)
    assert rows[3]["hysteretic_energy_total_j"] > rows[2]["hysteretic_energy_total_j"] > 0


def test_a_study_takes_a_yielding_building(tmp_path):
    # Its cases run through the hysteretic response (tests/control_design/sweep).
    from control_design.sweep import validate_study

    study = tmp_path / "s.toml"
    study.write_text(f'[grid]\nr_paper = 6e-7\nalpha = 4\nbuilding = "{FRAME_PATH}"\n'
                     '[[records]]\nkind = "elcentro"\n', encoding="utf-8")
    assert validate_study(study) == []
