"""Studies over structure files and AMD floors, against one case at a time."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from control_design.building_file import load_building, paper_building
from control_design.gain import design_controller
from control_design.metrics import AMD_KEYS, METRIC_KEYS
from control_design.model import HPAMDModel
from control_design.records import load_record
from control_design.response import response_metrics, simulate
from control_design.sweep import load_study, validate_study
from control_design.sweep.buildings import drift_keys
from control_design.sweep.run import run_study
from control_design.sweep.spec import RESULTS_VERSION, DesignPoint, Study

REPO = Path(__file__).resolve().parents[3]
BUILDINGS = REPO / "examples" / "buildings"
RTOL = 1e-12  # batched engine against one case at a time (round-off of sums)

STUDY = f"""\
[study]
name = "placements"
dt = 0.01

[grid]
building = ["paper", "{BUILDINGS / 'three_storey.toml'}", "{BUILDINGS / 'twenty_storey.toml'}"]
amd_floor = [1, 2]
r = [1e-7, 1e-8]
alpha = 4

[[records]]
kind = "elcentro"
"""


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    path = folder / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    return run_study(load_study(path), folder / "out", progress=False).table.to_pylist()


def _reference(building, floor, mass, r):
    record = load_record("elcentro")
    model = HPAMDModel(building=building, floor=floor, alpha=4.0, mass=mass)
    design = design_controller(model, r=r, dt=0.01)
    bare = simulate(None, record, "zoh", model=HPAMDModel(structure=building.matrices()),
                    dt=0.01)
    return response_metrics(simulate(design, record, "zoh"), bare)


def test_every_case_equals_one_at_a_time(table):
    names = {"paper": paper_building(), "three": load_building(BUILDINGS / "three_storey.toml"),
             "twenty": load_building(BUILDINGS / "twenty_storey.toml")}
    assert len(table) == 3 * 2 * 2
    # The paper's frame is unstable at R = 1e-8 (its R is 6e-8), the others are not.
    assert sum(not row["stable"] for row in table) == 2
    columns = drift_keys(20)
    for row in table:
        key = "paper" if row["building"] == "paper" else Path(row["building"]).stem.split("_")[0]
        b = names[key]
        # Without [grid] mass, each file's AMD mass: 400 kg (paper), 3 t, 100 t.
        assert row["mass_kg"] == b.amds[0].mass
        if not row["stable"]:  # not run: the API refuses the same loop as unstable
            with pytest.raises(ValueError, match="closed loop is unstable"):
                _reference(b, row["amd_floor"], row["mass_kg"], row["r_si"])
            assert math.isnan(row[METRIC_KEYS[0]])
            continue
        ref = _reference(b, row["amd_floor"], row["mass_kg"], row["r_si"])
        for k in METRIC_KEYS:
            assert row[k] == pytest.approx(ref["controlled"][k], rel=RTOL), k
            if k not in AMD_KEYS:
                assert row[f"uncontrolled_{k}"] == pytest.approx(ref["uncontrolled"][k],
                                                                 rel=RTOL)
        n = b.n_floors
        drifts = [row[c] for c in columns]
        assert drifts[:n] == pytest.approx(ref["controlled"]["drift_peaks_m"], rel=RTOL)
        assert all(math.isnan(d) for d in drifts[n:])  # storeys the building lacks


def test_paper_case_keys_are_those_of_earlier_runs():
    # The key of a paper-frame point, written out as before buildings and floors existed.
    study = Study.from_dict({"grid": {"r_paper": 6e-7, "alpha": 4},
                             "records": [{"kind": "elcentro"}]})
    (record,) = study.load_records()
    point = DesignPoint(r_si=6e-7 / 9.80665, r_paper=6e-7, alpha=4.0, mass=400.0, delay=0.0,
                        coupling="paper")
    doc = {"v": RESULTS_VERSION, "evaluation": "zoh", "dt": 0.01, "feedback": "output",
           "lam": 1.0, "tol": 1e-10, "record": record.record_id,
           "design": [point.r_si, 4.0, 400.0, 0.0, "paper", "paper"]}
    expected = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:24]
    assert study.case_key(point, record) == expected
    assert study.design_points() == [point]
    base = {"v": RESULTS_VERSION, "evaluation": "zoh", "dt": 0.01, "uncontrolled": True,
            "record": record.record_id}
    assert study.case_key(None, record) == \
        hashlib.sha256(json.dumps(base, sort_keys=True).encode()).hexdigest()[:24]


def marked(text: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if "# <-" in line)


def test_bad_buildings_and_floors_name_the_study_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("mass = [1.0, 2.0]\nstorey_stiffness = [1.0, -1.0]\n"
                   "damping_ratios = [0.02, 0.02]\n", encoding="utf-8")
    two = tmp_path / "two.toml"
    two.write_text((BUILDINGS / "three_storey.toml").read_text(encoding="utf-8")
                   .replace("[amd]", "[[amd]]") + "\n[[amd]]\nfloor = 2\nalpha = 1.0\n"
                   "mass = 10.0\n", encoding="utf-8")
    text = STUDY.replace(f'building = ["paper", "{BUILDINGS / "three_storey.toml"}", '
                         f'"{BUILDINGS / "twenty_storey.toml"}"]',
                         'building = ["bad.toml", "two.toml", "absent.toml"]  # <-')
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    problems = validate_study(path)
    line = marked(text)
    assert len(problems) == 3, problems
    assert problems[0] == (f"{path}:{line}: [grid] building: structure file 'bad.toml': "
                           f"{tmp_path / 'bad.toml'}:2: storey_stiffness: entry 2 must be "
                           f"positive, got -1.0")
    assert problems[1].startswith(f"{path}:{line}: [grid] building: structure file "
                                  f"'two.toml' has 2 AMDs")
    assert problems[2] == (f"{path}:{line}: [grid] building: structure file 'absent.toml': "
                           f"{tmp_path / 'absent.toml'}: no such file")


@pytest.mark.parametrize(("floors", "message"), [
    ("[1, 4]", "amd_floor = 4 is not a floor of building"),
    ("[1, 1.5]", "must be an integer, got 1.5"),
    ("[0]", "must be positive, got 0"),
    ("[1, 1]", "repeats a value"),
])
def test_bad_amd_floors(tmp_path, floors, message):
    text = STUDY.replace("amd_floor = [1, 2]", f"amd_floor = {floors}  # <-").replace(
        'building = ["paper", ', 'building = [')
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    (problem,) = validate_study(path)
    assert problem.startswith(f"{path}:{marked(text)}: [grid] amd_floor: ") and message in problem


def test_amd_floor_on_the_paper_frame_alone(tmp_path):
    # Without [grid] building: the paper's frame; floor 6 is not one of its five.
    text = STUDY.replace(STUDY.splitlines()[5] + "\n", "").replace("amd_floor = [1, 2]",
                                                                   "amd_floor = [6]  # <-")
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    (problem,) = validate_study(path)
    assert problem.startswith(f"{path}:{marked(text)}: [grid] amd_floor: amd_floor = 6 is "
                              "not a floor of building 'paper' (5 floors")
    ok = Study.from_dict({"grid": {"r_paper": 6e-7, "alpha": 4, "amd_floor": [1, 3]},
                          "records": [{"kind": "elcentro"}]})
    assert [(p.building, p.amd_floor, p.mass) for p in ok.design_points()] == \
        [("paper", 1, 400.0), ("paper", 3, 400.0)]
    assert np.array_equal(ok.building("paper").stiffness, paper_building().stiffness)


def _tall_building(path: Path, n: int) -> Path:
    """A uniform shear building of ``n`` storeys, Rayleigh 2 % at modes 1 and 2."""
    path.write_text(f"""\
name = "{n} storeys"
mass = {[1.0e5] * n}
storey_stiffness = {[2.0e8] * n}
rayleigh = {{modes = [1, 2], ratios = [0.02, 0.02]}}

[amd]
alpha = 4.0
mass = {0.02 * 1.0e5 * n}
""", encoding="utf-8")
    return path


def test_a_building_above_the_lifted_size_steps_and_equals_one_at_a_time(tmp_path,
                                                                         monkeypatch):
    # 70 storeys and one AMD: 142 states, above size limits of 100, so both the
    # study and simulate() step; each case equals simulate().
    import control_design.lifted as lifted_module
    import control_design.response as response_module
    import control_design.sweep.engine as engine
    from control_design.sweep.engine import lifts

    for module in (lifted_module, response_module):
        monkeypatch.setattr(module, "LIFTED_MAX_STATES", 100)
    monkeypatch.setattr(engine, "LIFTED_MAX_STATES_CASES", 100)

    file = _tall_building(tmp_path / "tall.toml", 70)
    study = tmp_path / "s.toml"
    study.write_text(f"""\
[study]
name = "tall"
dt = 0.01

[grid]
building = ["{file}"]
r = [3e-9]
alpha = 4

[[records]]
kind = "elcentro"
""", encoding="utf-8")
    res = run_study(load_study(study), tmp_path / "out", progress=False)
    (row,) = res.table.to_pylist()
    assert not lifts({"A": np.zeros((1, 142, 142))})
    b = load_building(file)
    ref = _reference(b, 1, b.amds[0].mass, 3e-9)
    assert row["stable"]
    for k in METRIC_KEYS:
        assert row[k] == pytest.approx(ref["controlled"][k], rel=1e-9), k
    for i, k in enumerate(drift_keys(70)):
        assert row[k] == pytest.approx(ref["controlled"]["drift_peaks_m"][i], rel=1e-9), k


def test_the_step_engine_of_a_study_equals_the_lifted_one(monkeypatch, table, tmp_path):
    # The same study with every system stepped (the size limit set to 0): the
    # two engines of the core agree to round-off.
    import control_design.sweep.engine as engine

    monkeypatch.setattr(engine, "LIFTED_MAX_STATES_CASES", 0)
    path = tmp_path / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    stepped = run_study(load_study(path), tmp_path / "out", progress=False).table.to_pylist()
    assert len(stepped) == len(table)
    for a, b in zip(table, stepped, strict=True):
        for k in METRIC_KEYS:
            if isinstance(a[k], float) and not math.isnan(a[k]):
                assert b[k] == pytest.approx(a[k], rel=1e-9), k


def test_a_building_file_with_several_amds_is_refused_at_its_key_and_line(tmp_path):
    # A study's grid sets one AMD (alpha, mass, coupling, amd_floor), so a file
    # with two is refused where the grid names it.
    file = tmp_path / "two.toml"
    three = (BUILDINGS / "three_storey.toml").read_text(encoding="utf-8")
    file.write_text(three.replace("[amd]\n", "[[amd]]\n", 1)
                    + "\n[[amd]]\nfloor = 3\nalpha = 4.0\nmass = 1000.0\n", encoding="utf-8")
    text = f'''[study]
name = "two"

[grid]
building = ["{file}"]  # <-
r = [1e-8]
alpha = 4

[[records]]
kind = "elcentro"
'''
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    (problem,) = validate_study(path)
    assert problem.startswith(f"{path}:{marked(text)}: [grid] building: ") and \
        "has 2 AMDs" in problem, problem
