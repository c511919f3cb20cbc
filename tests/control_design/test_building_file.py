"""Structure files: the paper's file, TOML against JSON, and every bad input named."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from control_design.building import classical_damping, rayleigh_damping, shear_stiffness
from control_design.building_file import (
    building_from_mapping,
    load_building,
    paper_building,
    paper_building_path,
    validate_building_file,
)
from control_design.constants import (
    PAPER_AMD_MASS_KG,
    STANDARD_GRAVITY,
    TABLE_I_STIFFNESS_KGF,
    structure_matrices_si,
)
from control_design.exceptions import BuildingFileError
from control_design.source_lines import json_key_lines

#: A valid two-storey shear building; the cases below change one line of it.
GOOD = """\
name = "two storeys"
units = "SI"
mass = [30000.0, 45000.0]
storey_stiffness = [2.0e7, 3.5e7]
damping_ratios = [0.02, 0.03]

[amd]
floor = 1
alpha = 2.0
mass = 500.0
"""


def write(tmp_path, text: str, name: str = "b.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def marked_line(text: str) -> int:
    """The 1-based line of the text that carries the marker ``# <-``."""
    return next(i for i, line in enumerate(textwrap.dedent(text).splitlines(), 1)
                if "# <-" in line)


def test_paper_file_equals_table_i_bit_for_bit():
    b = paper_building()
    for got, expected in zip(b.matrices(), structure_matrices_si(), strict=True):
        assert np.array_equal(got, expected)
    (amd,) = b.amds
    assert (amd.floor, amd.alpha, amd.mass, amd.coupling) == (1, 4.0, PAPER_AMD_MASS_KG, "paper")
    assert (amd.stiffness, amd.damping) == (0.0, 0.0)
    assert b.n_floors == 5
    assert paper_building_path().name == "paper_frame.toml"
    assert validate_building_file(paper_building_path()) == []


def test_paper_units_multiply_by_standard_gravity(tmp_path):
    path = write(tmp_path, GOOD.replace('units = "SI"', 'units = "paper"'))
    b = load_building(path)
    g = STANDARD_GRAVITY
    assert np.array_equal(b.mass, np.diag([30000.0 * g, 45000.0 * g]))
    assert np.array_equal(b.stiffness, shear_stiffness([2.0e7 * g, 3.5e7 * g]))
    # The AMD stays SI.
    assert b.amds[0].mass == 500.0


def test_shear_building_and_classical_damping_from_a_file(tmp_path):
    b = load_building(write(tmp_path, GOOD))
    M = np.diag([30000.0, 45000.0])
    K = np.array([[2.0e7, -2.0e7], [-2.0e7, 5.5e7]])
    assert np.array_equal(b.stiffness, K)
    assert np.array_equal(b.damping, classical_damping(M, K, [0.02, 0.03]))
    assert b.name == "two storeys" and b.source == str(tmp_path / "b.toml")


def test_rayleigh_and_matrix_forms(tmp_path):
    text = GOOD.replace("damping_ratios = [0.02, 0.03]\n", "") + \
        "\n[rayleigh]\nmodes = [1, 2]\nratios = [0.02, 0.05]\n"
    b = load_building(write(tmp_path, text))
    M, K = np.diag([30000.0, 45000.0]), shear_stiffness([2.0e7, 3.5e7])
    assert np.array_equal(b.damping, rayleigh_damping(M, K, (1, 2), (0.02, 0.05)))
    text = GOOD.replace("mass = [30000.0, 45000.0]", "mass = [[30000.0, 0], [0, 45000.0]]") \
        .replace("storey_stiffness = [2.0e7, 3.5e7]", "stiffness = [[2e7, -2e7], [-2e7, 5.5e7]]")
    b2 = load_building(write(tmp_path, text, "m.toml"))
    assert np.array_equal(b2.mass, M) and np.array_equal(b2.stiffness, K)


def test_toml_and_json_of_one_building_are_equal(tmp_path):
    toml_path = paper_building_path()
    import tomllib

    doc = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    json_path = tmp_path / "paper.json"
    json_path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    a, b = paper_building(), load_building(json_path)
    for x, y in zip(a.matrices(), b.matrices(), strict=True):
        assert np.array_equal(x, y)
    assert a.amds == b.amds


def test_several_amds_and_none(tmp_path):
    text = GOOD.replace("[amd]", "[[amd]]") + \
        "\n[[amd]]\nfloor = 2\nalpha = 1.0\nmass = 200.0\nstiffness = 1e4\ncoupling = 'momentum'\n"
    b = load_building(write(tmp_path, text))
    assert [(a.floor, a.alpha, a.mass, a.stiffness, a.coupling) for a in b.amds] == \
        [(1, 2.0, 500.0, 0.0, "paper"), (2, 1.0, 200.0, 1e4, "momentum")]
    bare = load_building(write(tmp_path, GOOD.split("[amd]")[0], "bare.toml"))
    assert bare.amds == ()


def test_two_amds_on_one_floor_are_two_devices(tmp_path):
    text = GOOD.replace("[amd]", "[[amd]]") + "\n[[amd]]\nfloor = 1\nalpha = 1.0\nmass = 200.0\n"
    b = load_building(write(tmp_path, text))
    assert [a.floor for a in b.amds] == [1, 1]


# (the replaced text, the new text with the marker, the key as printed, the message)
TOML_CASES = [
    ("storey_stiffness = [2.0e7, 3.5e7]", "stiffness = [[2e7, -2e7], [-1e7, 5e7]]  # <-",
     "stiffness", "must be symmetric: row 1, column 2 is -20000000 but row 2, column 1"),
    ("storey_stiffness = [2.0e7, 3.5e7]", "stiffness = [[1e7, 2e7], [2e7, 1e7]]  # <-",
     "stiffness", "must be positive definite"),
    ("mass = [30000.0, 45000.0]", "mass = [30000.0, -5.0]  # <-", "mass",
     "entry 2 must be positive"),
    ("mass = [30000.0, 45000.0]", "mass = [30000.0, 'heavy']  # <-", "mass",
     "entry 2 must be a finite number, got 'heavy'"),
    ("mass = [30000.0, 45000.0]", "mass = [[3e4, 1e5], [1e5, 4.5e4]]  # <-", "mass",
     "must be positive definite"),
    ("storey_stiffness = [2.0e7, 3.5e7]", "storey_stiffness = [2.0e7]  # <-",
     "storey_stiffness", "has 1 entries, expected 2"),
    ("storey_stiffness = [2.0e7, 3.5e7]", "storey_stiffness = [2.0e7, nan]  # <-",
     "storey_stiffness", "entry 2 must be a finite number, got nan"),
    ("damping_ratios = [0.02, 0.03]", "damping = [[1e4, 0], [0]]  # <-",
     "damping row 2", "has 1 entries, expected 2"),
    ("damping_ratios = [0.02, 0.03]", "damping = [[1e4, 2e4], [2e4, 1e4]]  # <-",
     "damping", "must be positive semidefinite"),
    ("damping_ratios = [0.02, 0.03]", "damping_ratios = [0.02, 1.0]  # <-",
     "damping_ratios", "entry 2 must lie in [0, 1), got 1.0"),
    ("damping_ratios = [0.02, 0.03]", "damping_ratios = [-0.01, 0.03]  # <-",
     "damping_ratios", "entry 1 must lie in [0, 1), got -0.01"),
    ("damping_ratios = [0.02, 0.03]", "damping_ratios = [0.02, 0.03, 0.04]  # <-",
     "damping_ratios", "has 3 entries, expected 2"),
    ("damping_ratios = [0.02, 0.03]", "rayleigh = {modes = [1, 3], ratios = [0.02, 0.02]}  # <-",
     "[rayleigh] modes", "must be two different mode numbers in 1..2"),
    ("damping_ratios = [0.02, 0.03]", "rayleigh = {modes = [1, 2], ratios = [0.02, 1.5]}  # <-",
     "[rayleigh] ratios", "must be two damping ratios in [0, 1)"),
    ('units = "SI"', 'units = "imperial"  # <-', "units", "must be one of 'SI', 'paper'"),
    ('units = "SI"', 'colour = "red"  # <-', "colour", "unknown key 'colour'"),
    ("storey_stiffness = [2.0e7, 3.5e7]",
     "storey_stiffness = [2.0e7, 3.5e7]\nstiffness = [[2e7, -2e7], [-2e7, 5.5e7]]  # <-",
     "stiffness", "give exactly one of stiffness, storey_stiffness"),
    ("floor = 1", "floor = 3  # <-", "[amd] floor", "must be in 1..2 (1 = roof"),
    ("floor = 1", "floor = 0  # <-", "[amd] floor", "must be a positive integer (1 = roof)"),
    ("floor = 1", "floor = 1.5  # <-", "[amd] floor", "must be an integer, got 1.5"),
    ("alpha = 2.0", "alpha = 'four'  # <-", "[amd] alpha", "must be a number, got 'four'"),
    ("alpha = 2.0", "alpha = -2.0  # <-", "[amd] alpha", "must be positive"),
    ("alpha = 2.0", "alpha = 2.0\nspring = 1.0  # <-", "[amd] spring", "unknown key 'spring'"),
    ("alpha = 2.0", "alpha = 2.0\ncoupling = 'glue'  # <-", "[amd] coupling",
     "must be one of 'paper', 'momentum'"),
    ("[amd]", "[amd]  # <-\n", "[amd]", "missing key 'alpha'"),
]


@pytest.mark.parametrize(("old", "new", "key", "message"), TOML_CASES,
                         ids=[f"{c[2]}: {c[3][:30]}" for c in TOML_CASES])
def test_bad_toml_names_file_key_and_line(tmp_path, old, new, key, message):
    text = GOOD.replace(old, new) if old != "[amd]" else GOOD.replace("alpha = 2.0\n", "")
    if old == "[amd]":
        text = text.replace("[amd]", new.rstrip("\n"))
    path = write(tmp_path, text)
    problems = validate_building_file(path)
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{path}:{marked_line(text)}: {key}: "), problems[0]
    assert message in problems[0]
    with pytest.raises(BuildingFileError) as info:
        load_building(path)
    assert info.value.problems == problems


def test_every_problem_is_listed(tmp_path):
    text = GOOD.replace("units = \"SI\"", "units = 'kgf'") \
        .replace("damping_ratios = [0.02, 0.03]", "damping_ratios = [0.02, 1.2]") \
        .replace("floor = 1", "floor = 7")
    problems = validate_building_file(write(tmp_path, text))
    assert [p.split(": ")[1] for p in problems] == ["units", "damping_ratios", "[amd] floor"]


def test_array_of_amds_is_named_by_position(tmp_path):
    text = GOOD.replace("[amd]", "[[amd]]") + \
        "\n[[amd]]\nfloor = 9  # <-\nalpha = 1.0\nmass = 1.0\n"
    problems = validate_building_file(write(tmp_path, text))
    assert problems == [f"{tmp_path / 'b.toml'}:{marked_line(text)}: [[amd]] #2 floor: must be "
                        "in 1..2 (1 = roof, counting down to 2 = the first floor), got 9"]


def test_toml_syntax_error_names_its_line(tmp_path):
    text = GOOD.replace("alpha = 2.0", "alpha = = 2.0  # <-")
    path = write(tmp_path, text)
    (problem,) = validate_building_file(path)
    assert problem.startswith(f"{path}:{marked_line(text)}: TOML syntax: ")


def test_files_that_are_not_structure_files(tmp_path):
    assert validate_building_file(tmp_path / "absent.toml") == \
        [f"{tmp_path / 'absent.toml'}: no such file"]
    (tmp_path / "b.yaml").write_text("mass: 1\n")
    assert validate_building_file(tmp_path / "b.yaml") == \
        [f"{tmp_path / 'b.yaml'}: a structure file must be .toml or .json"]
    (tmp_path / "b.json").write_bytes(b'{"mass": "\xff"}')
    assert "not UTF-8" in validate_building_file(tmp_path / "b.json")[0]


JSON_GOOD = """\
{
  "name": "two storeys",
  "mass": [30000.0, 45000.0],
  "stiffness": [
    [2e7, -2e7],
    [-2e7, 5.5e7]
  ],
  "damping_ratios": [0.02, 0.03],
  "amd": [
    {"floor": 1, "alpha": 2.0, "mass": 500.0},
    {"floor": 2, "alpha": 1.0, "mass": 200.0}
  ]
}
"""

JSON_CASES = [
    # The pair is named by its upper entry, row 1 (line 5).
    ('    [-2e7, 5.5e7]', '    [-1e7, 5.5e7]', "stiffness", "must be symmetric", 5),
    ('{"floor": 2,', '{"floor": 5,', "[[amd]] #2 floor", "must be in 1..2", 11),
    ('"name": "two storeys",', '"name": "two storeys", "colour": 1,', "colour",
     "unknown key 'colour'", 2),
    ('"damping_ratios": [0.02, 0.03]', '"damping_ratios": [0.02, true]', "damping_ratios",
     "entry 2 must be a finite number, got True", 8),
]


@pytest.mark.parametrize(("old", "new", "key", "message", "line"), JSON_CASES,
                         ids=[c[2] for c in JSON_CASES])
def test_bad_json_names_file_key_and_line(tmp_path, old, new, key, message, line):
    text = JSON_GOOD.replace(old, new)
    assert text != JSON_GOOD
    path = write(tmp_path, text, "b.json")
    (problem,) = validate_building_file(path)
    assert problem.startswith(f"{path}:{line}: {key}: "), problem
    assert message in problem


def test_json_asymmetry_points_at_the_row(tmp_path):
    doc = {"mass": [1.0, 1.0, 1.0], "damping_ratios": [0.01, 0.01, 0.01],
           "stiffness": [[3.0, -1.0, 0.0], [-1.0, 3.0, -1.0], [0.0, -1.5, 2.0]]}
    text = json.dumps(doc, indent=1)  # one number per line
    path = write(tmp_path, text, "b.json")
    # The pair (row 2, column 3) / (row 3, column 2) is named by row 2: the line of its
    # "[" (the second row opened inside "stiffness"; "mass" and the ratios are before).
    row2 = [i for i, line in enumerate(text.splitlines(), 1) if line == "  ["][1]
    assert row2 > 1
    (problem,) = validate_building_file(path)
    assert problem.startswith(f"{path}:{row2}: stiffness: must be symmetric: row 2, column 3 "
                              "is -1 but row 3, column 2 is -1.5"), problem


def test_json_syntax_error_and_duplicate_key(tmp_path):
    path = write(tmp_path, JSON_GOOD.replace('"mass": [30000.0, 45000.0],', '"mass": [30000.0,'),
                 "b.json")
    (problem,) = validate_building_file(path)
    assert problem.startswith(f"{path}:4: JSON syntax: ")
    path = write(tmp_path, JSON_GOOD.replace('"name": "two storeys",',
                                             '"name": "a",\n  "name": "b",'), "d.json")
    assert validate_building_file(path) == [f"{path}:2: name: appears twice in one object"]


def test_json_key_lines_against_a_hand_count():
    text = '{\n "a": 1,\n "b": [\n  [1, 2],\n  {"c": "x,]}"}\n ],\n "d": {"e": null}\n}'
    lines = json_key_lines(text)
    assert lines[("a",)] == 2 and lines[("b",)] == 3 and lines[("b", 0)] == 4
    assert lines[("b", 1)] == 5 and lines[("b", 1, "c")] == 5
    assert lines[("d",)] == 7 and lines[("d", "e")] == 7


def test_mapping_without_a_file():
    doc = {"mass": [1.0], "storey_stiffness": [100.0], "damping_ratios": [0.05]}
    b = building_from_mapping(doc)
    assert b.n_floors == 1 and b.source is None
    assert b.stiffness[0, 0] == 100.0
    with pytest.raises(BuildingFileError,
                       match=r"^invalid structure: damping_ratios: entry 1 must lie"):
        building_from_mapping(doc | {"damping_ratios": [2.0]})


def test_table_i_stiffness_is_symmetric_as_printed():
    # The paper's file is checked like any other: Table I passes the symmetry test exactly.
    assert np.array_equal(TABLE_I_STIFFNESS_KGF, TABLE_I_STIFFNESS_KGF.T)


@pytest.mark.parametrize(("name", "n", "f1", "ratio"), [("three_storey", 3, 3.0, 0.02),
                                                        ("twenty_storey", 20, 0.5, 0.02)])
def test_example_buildings_have_their_stated_first_mode(name, n, f1, ratio):
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "buildings" / f"{name}.toml"
    b = load_building(path)
    assert b.n_floors == n and [a.floor for a in b.amds] == [1]
    # The comment's closed form for a uniform shear building: f1 = sqrt(k/m) sin(π/(2(2n+1)))/π.
    m, k = b.mass[0, 0], -b.stiffness[0, 1]
    assert np.sqrt(k / m) * np.sin(np.pi / (2 * (2 * n + 1))) / np.pi == \
        pytest.approx(f1, rel=1e-5)
    w2, shapes = np.linalg.eigh(np.linalg.solve(np.sqrt(b.mass), np.linalg.solve(
        np.sqrt(b.mass), b.stiffness).T))
    assert np.sqrt(w2[0]) / (2 * np.pi) == pytest.approx(f1, rel=1e-5)
    # First-mode damping ratio as stated (classical 2 %, Rayleigh 2 % at mode 1).
    zeta1 = shapes[:, 0] @ np.linalg.solve(np.sqrt(b.mass), np.linalg.solve(
        np.sqrt(b.mass), b.damping).T) @ shapes[:, 0] / (2 * np.sqrt(w2[0]))
    assert zeta1 == pytest.approx(ratio, rel=1e-9)


def test_the_documented_example_loads_the_same_from_toml_and_json(tmp_path):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "BUILDINGS.md").read_text("utf-8")
    doc = doc[doc.index("## A complete example"):]
    toml_text = re.search(r"```toml\n(.*?)```", doc, re.DOTALL).group(1)
    json_text = re.search(r"```json\n(.*?)```", doc, re.DOTALL).group(1)
    a = load_building(write(tmp_path, toml_text, "doc.toml"))
    b = load_building(write(tmp_path, json_text, "doc.json"))
    for x, y in zip(a.matrices(), b.matrices(), strict=True):
        assert np.array_equal(x, y)
    assert a.amds[1].floor == 2 and a.amds[1].mass == 1500.0
    assert a.amds[0] == b.amds[0]
    assert a.amds[1] == b.amds[1]


def test_a_structure_file_over_its_size_limit_is_refused_unread(tmp_path, monkeypatch):
    path = write(tmp_path, GOOD)
    size = path.stat().st_size
    monkeypatch.setenv("HPAMD_MAX_STRUCTURE_KB", str((size - 1) / 1024))
    (problem,) = validate_building_file(path)
    assert problem.startswith(f"{path}: ") and "over the limit of" in problem
    assert "HPAMD_MAX_STRUCTURE_KB" in problem
    monkeypatch.setenv("HPAMD_MAX_STRUCTURE_KB", str((size + 1) / 1024))
    assert validate_building_file(path) == []
