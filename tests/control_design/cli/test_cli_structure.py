"""``--structure``, ``--amd-floor`` and ``--outputs``: any building through the commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from helpers import run_main

from control_design.building_file import paper_building, paper_building_path
from control_design.cli import main
from control_design.gain import design_controller
from control_design.metrics import METRIC_KEYS
from control_design.model import HPAMDModel

#: The key of the roof displacement peak, whatever its spelling.
ROOF_DISPLACEMENT_PEAK = METRIC_KEYS[1]
REPO = Path(__file__).resolve().parents[3]
THREE = str(REPO / "examples" / "buildings" / "three_storey.toml")
DT = 0.01


def run_json(capsys, argv) -> dict:
    code, out, err = run_main(main, argv + ["--json"], capsys)
    assert code == 0, err
    return json.loads(out)


def test_paper_building_gives_the_default_model_bit_for_bit():
    default, from_file = HPAMDModel(), HPAMDModel(building=paper_building())
    for name in ("M", "C", "K", "B", "E", "Ac", "Bc", "Ec", "Q"):
        assert np.array_equal(getattr(default, name), getattr(from_file, name)), name
    assert default.state_names == from_file.state_names
    a = design_controller(default, r_paper=6e-7)
    b = design_controller(from_file, r_paper=6e-7)
    assert np.array_equal(a.gain, b.gain) and a.outputs == b.outputs


def test_modal_of_the_paper_file_equals_the_default(capsys):
    default = run_json(capsys, ["modal"])
    named = run_json(capsys, ["modal", "--structure", str(paper_building_path())])
    assert named.pop("structure") == str(paper_building_path())
    assert default.pop("structure") is None
    assert named == default
    assert default["outputs"] == ["roof_velocity", "amd_velocity"]
    assert default["amds"] == [{"floor": 1, "alpha": 4.0, "mass_kg": 400.0,
                                "stiffness_n_m": 0.0, "damping_n_s_m": 0.0,
                                "coupling": "paper"}]


def zoh_first_mode(model: HPAMDModel, design) -> tuple[float, float]:
    """(Hz, ζ) of the lowest closed-loop structural mode, from a hand-made zoh loop.

    z_(k+1) = A_d z_k + B_d u_k, u_k = G D z_k (held), with A_d, B_d from one
    augmented matrix exponential; s = ln z / Δt.
    """
    n, p = model.Ac.shape[0], design.gain.shape[0]
    aug = np.zeros((n + p, n + p))
    aug[:n, :n], aug[:n, n:] = model.Ac, model.Bc[:, :p]
    big = scipy.linalg.expm(aug * DT)
    Ad, Bd = big[:n, :n], big[:n, n:]
    D = model.selection_matrix(design.outputs)
    z = np.linalg.eigvals(Ad + Bd @ design.gain @ D)
    s = np.log(z.astype(complex)) / DT
    s = s[(s.imag > 0) & (np.abs(s) / (2 * np.pi) < 0.5 / DT)]
    first = s[np.argmin(np.abs(s))]
    return abs(first) / (2 * np.pi), -first.real / abs(first)


@pytest.mark.parametrize("floor", [1, 2])
def test_modal_of_a_three_storey_file_against_a_hand_made_loop(capsys, floor):
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8",
                            "--amd-floor", str(floor)])
    assert len(doc["modes"]) == 3 and doc["n_floors"] == 3
    # floor 1 (roof) -> roof_velocity; floor 2 (one down) -> floor_2 in the paper's numbering.
    assert doc["outputs"] == [["roof_velocity", "floor_2_velocity"][floor - 1], "amd_velocity"]
    from control_design.building_file import load_building

    model = HPAMDModel(building=load_building(THREE), floor=floor)
    design = design_controller(model, r=1e-8, dt=DT)
    assert doc["gain"] == pytest.approx(design.gain.ravel().tolist(), rel=1e-12)
    hz, zeta = zoh_first_mode(model, design)
    assert doc["modes"][0]["frequency_hz"] == pytest.approx(hz, rel=1e-9)
    assert doc["modes"][0]["damping_ratio"] == pytest.approx(zeta, rel=1e-9)


def test_options_override_the_files_amd(capsys):
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8", "--alpha", "2"])
    assert [(a["floor"], a["alpha"], a["mass_kg"]) for a in doc["amds"]] == [(1, 2.0, 3000.0)]
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8", "--mass", "500",
                            "--amd-stiffness", "1e4", "--coupling", "momentum"])
    (amd,) = doc["amds"]
    assert (amd["alpha"], amd["mass_kg"], amd["stiffness_n_m"], amd["coupling"]) == \
        (4.0, 500.0, 1e4, "momentum")


def test_options_place_the_amd_of_a_file_without_one(capsys, tmp_path):
    text = Path(THREE).read_text(encoding="utf-8").split("[amd]")[0]
    bare = tmp_path / "bare.toml"
    bare.write_text(text, encoding="utf-8")
    doc = run_json(capsys, ["modal", "--structure", str(bare), "--r", "1e-8"])
    assert [(a["floor"], a["alpha"], a["mass_kg"]) for a in doc["amds"]] == [(1, 4.0, 400.0)]
    doc = run_json(capsys, ["modal", "--structure", str(bare), "--r", "1e-8", "--alpha", "1",
                            "--mass", "2000", "--amd-floor", "3"])
    assert [(a["floor"], a["alpha"], a["mass_kg"]) for a in doc["amds"]] == [(3, 1.0, 2000.0)]
    assert doc["outputs"] == ["floor_1_velocity", "amd_velocity"]


def test_outputs_choose_the_sensors(capsys):
    names = ["roof_velocity", "floor_2_velocity", "amd_velocity"]
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8",
                            "--outputs", ",".join(names)])
    assert doc["outputs"] == names and len(doc["gain"]) == 3
    # The paper's frame with the default sensors named explicitly: the same gain.
    explicit = run_json(capsys, ["modal", "--outputs", "roof_velocity,amd_velocity"])
    assert explicit["gain"] == run_json(capsys, ["modal"])["gain"]


@pytest.mark.parametrize(("argv", "needle"), [
    (["--structure", THREE, "--r", "1e-8", "--outputs", "roof_velocity,floor_9_velocity"],
     "--outputs roof_velocity,floor_9_velocity: outputs: unknown signal 'floor_9_velocity'"),
    (["--structure", THREE, "--r", "1e-8", "--outputs", "roof_velocity", "--feedback",
      "state"], "--outputs applies only with --feedback output"),
    (["--structure", THREE, "--r", "1e-8", "--amd-floor", "4"],
     "--amd-floor 4: floor must be in 1..3 (1 = roof)"),
    (["--structure", THREE], "--r-paper or --r is required for α other than 1, 2, 4 and for "
                             "a building other than the paper's"),
    (["--structure", "absent.toml"], "invalid structure file: absent.toml: no such file"),
    (["--outputs", "roof_velocity,roof_velocity"], "--outputs: repeats 'roof_velocity'"),
    (["--amd-floor", "0"], "--amd-floor: must be positive"),
])
def test_bad_building_options_are_one_line_errors(capsys, argv, needle):
    code, out, err = run_main(main, ["modal"] + argv, capsys)
    assert code == 2 and out == ""
    assert err.startswith("hpamd: error: ") and err.count("\n") == 1, err
    assert needle in err


def test_a_bad_structure_file_names_file_key_and_line(capsys, tmp_path):
    text = Path(THREE).read_text(encoding="utf-8").replace(
        "damping_ratios = [0.02, 0.02, 0.02]", "damping_ratios = [0.02, 1.5, 0.02]")
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("damping_ratios"))
    code, _, err = run_main(main, ["simulate", "--structure", str(path), "--r", "1e-8"], capsys)
    assert code == 2
    assert err == (f"hpamd: error: invalid structure file: {path}:{line}: damping_ratios: "
                   f"entry 2 must lie in [0, 1), got 1.5\n")


def test_single_amd_options_refused_on_a_file_of_several(capsys, tmp_path):
    text = Path(THREE).read_text(encoding="utf-8").replace("[amd]", "[[amd]]") + \
        "\n[[amd]]\nfloor = 2\nalpha = 2.0\nmass = 1500.0\n"
    path = tmp_path / "two.toml"
    path.write_text(text, encoding="utf-8")
    code, _, err = run_main(main, ["modal", "--structure", str(path), "--r", "1e-8",
                                   "--alpha", "3"], capsys)
    assert code == 2 and f"--alpha: the structure file {path} has 2 AMDs" in err


def test_simulate_a_three_storey_file_against_python_control(capsys):
    # The uncontrolled roof displacement from python-control's forced_response (the
    # record interpolated linearly on the controller's grid, its own assumption).
    import control

    from control_design.building_file import load_building
    from control_design.records import load_record

    doc = run_json(capsys, ["simulate", "--structure", THREE, "--r", "1e-8"])
    M, C, K = load_building(THREE).matrices()
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
    record = load_record("elcentro")
    t = np.arange(0.0, record.duration + 1e-9, DT)
    w = np.interp(t, np.arange(record.n_samples) * record.dt, record.accel)
    out = np.asarray(control.forced_response(control.ss(A, B, np.eye(2 * n)[:n], 0), t, w).outputs)
    un = doc["uncontrolled"]
    assert un[ROOF_DISPLACEMENT_PEAK] == pytest.approx(np.max(np.abs(out[0])), rel=1e-9)
    # Drifts, storey 1 (ground) first: x_1 is the last row (roof first).
    drifts = [np.max(np.abs(out[n - 1]))] + [np.max(np.abs(out[n - 1 - i] - out[n - i]))
                                             for i in range(1, n)]
    assert un["drift_peaks_m"] == pytest.approx(drifts, rel=1e-9)
    assert doc["n_floors"] == 3 and doc["amds"][0]["mass_kg"] == 3000.0


@pytest.mark.parametrize(("second", "outputs"), [
    (2, ["roof_velocity", "amd_velocity_1", "floor_2_velocity", "amd_velocity_2"]),
    # Two AMDs on one floor are two devices; the floor's velocity is sensed once.
    (1, ["roof_velocity", "amd_velocity_1", "amd_velocity_2"]),
])
def test_two_amds_from_a_file(capsys, tmp_path, second, outputs):
    text = Path(THREE).read_text(encoding="utf-8").replace("[amd]", "[[amd]]") + \
        f"\n[[amd]]\nfloor = {second}\nalpha = 2.0\nmass = 1500.0\n"
    path = tmp_path / "two.toml"
    path.write_text(text, encoding="utf-8")
    doc = run_json(capsys, ["modal", "--structure", str(path), "--r", "1e-8"])
    assert doc["outputs"] == outputs
    assert doc["alpha"] is None and [a["floor"] for a in doc["amds"]] == [1, second]
    from control_design.building_file import load_building

    model = HPAMDModel(building=load_building(path))
    design = design_controller(model, r=1e-8, dt=DT)
    assert np.shape(design.gain) == (2, len(outputs))
    hz, zeta = zoh_first_mode(model, design)
    assert doc["modes"][0]["frequency_hz"] == pytest.approx(hz, rel=1e-9)
    assert doc["modes"][0]["damping_ratio"] == pytest.approx(zeta, rel=1e-9)
    sim = run_json(capsys, ["simulate", "--structure", str(path), "--r", "1e-8"])
    assert sim["alpha"] is None and sim["centring"]["amd_stiffness_n_m"] is None
    # Each AMD's peaks under its own suffix; the uncontrolled building has none.
    assert sim["controlled"]["amd_stroke_2_peak_m"] > 0
    assert sim["uncontrolled"]["amd_stroke_2_peak_m"] is None
    code, out, _ = run_main(main, ["simulate", "--structure", str(path), "--r", "1e-8"],
                            capsys)
    assert code == 0 and "peak drifts, storey 1..3 (mm)" in out


def test_study_of_a_structure_file(capsys, tmp_path):
    from control_design.building_file import load_building
    from control_design.records import load_record
    from control_design.response import response_metrics, simulate
    from control_design.sweep import read_results

    study = tmp_path / "s.toml"
    study.write_text('[grid]\nr = [1e-8]\nalpha = 4\namd_floor = [1, 3]\n\n'
                     '[[records]]\nkind = "elcentro"\n', encoding="utf-8")
    code, _, err = run_main(main, ["study", "validate", str(study), "--structure", THREE],
                            capsys)
    assert code == 0, err
    doc = run_json(capsys, ["study", "run", str(study), "--structure", THREE, "--out",
                            str(tmp_path / "out"), "--quiet", "--no-plot"])
    assert doc["cases"] == 2
    rows = read_results(tmp_path / "out").to_pylist()
    assert [(r["building"], r["amd_floor"], r["mass_kg"]) for r in rows] == \
        [(str(Path(THREE).resolve()), 1, 3000.0), (str(Path(THREE).resolve()), 3, 3000.0)]
    building = load_building(THREE)
    for row in rows:
        design = design_controller(HPAMDModel(building=building, floor=row["amd_floor"]),
                                   r=1e-8, dt=DT)
        record = load_record("elcentro")
        ref = response_metrics(simulate(design, record, "zoh"),
                               simulate(None, record, "zoh", model=design.model, dt=DT))
        for key in METRIC_KEYS:
            assert row[key] == pytest.approx(ref["controlled"][key], rel=1e-12), key
    # A study that names its buildings keeps them: --structure is refused, one line.
    named = tmp_path / "named.toml"
    named.write_text(study.read_text(encoding="utf-8").replace(
        "alpha = 4\n", 'alpha = 4\nbuilding = "paper"\n'), encoding="utf-8")
    code, _, err = run_main(main, ["study", "validate", str(named), "--structure", THREE],
                            capsys)
    assert code == 2 and err.count("\n") == 1
    assert "the study's [grid] names its buildings already" in err


def test_centring_keeps_the_amd_on_its_floor(capsys):
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8", "--amd-floor", "2",
                            "--centring", "0.2,0.1"])
    (amd,) = doc["amds"]
    # The mass block alone at 0.2 Hz with ratio 0.1: K_a = (2π f)² m, C_a = 2 ζ (2π f) m.
    w = 2 * np.pi * 0.2
    assert amd["floor"] == 2 and doc["outputs"][0] == "floor_2_velocity"
    assert amd["stiffness_n_m"] == pytest.approx(w * w * 3000.0, rel=1e-12)
    assert amd["damping_n_s_m"] == pytest.approx(2 * 0.1 * w * 3000.0, rel=1e-12)
    assert doc["centring"] == {"amd_stiffness_n_m": amd["stiffness_n_m"],
                               "amd_damping_n_s_m": amd["damping_n_s_m"]}
    code, _, err = run_main(main, ["modal", "--centring", "0.2", "--amd-stiffness", "5"],
                            capsys)
    assert code == 2 and "give --centring or --amd-stiffness/--amd-damping, not both" in err


def test_the_default_path_gives_the_constants_numbers_bit_for_bit(capsys):
    # modal and simulate read the paper's frame from its file; HPAMDModel() takes
    # Table I from control_design.constants: every number equal, not merely close.
    from control_design.modes import closed_loop_modes
    from control_design.records import load_record
    from control_design.response import response_metrics, simulate

    design = design_controller(HPAMDModel(), r_paper=6e-7)
    modal = run_json(capsys, ["modal", "--alpha", "4", "--r-paper", "6e-7"])
    ref = closed_loop_modes(design, "zoh")
    assert [m["frequency_hz"] for m in modal["modes"]] == ref.frequencies_hz.tolist()
    assert [m["damping_ratio"] for m in modal["modes"]] == ref.damping_ratios.tolist()
    assert modal["gain"] == design.gain.ravel().tolist()
    sim = run_json(capsys, ["simulate", "--alpha", "4", "--r-paper", "6e-7"])
    record = load_record("elcentro")
    metrics = response_metrics(simulate(design, record, "zoh"),
                               simulate(None, record, "zoh", model=HPAMDModel(), dt=DT))
    assert sim["controlled"] == metrics["controlled"]
    assert sim["uncontrolled"] == metrics["uncontrolled"]


def test_delay_aware_law_of_two_amds(capsys, tmp_path):
    from control_design.building_file import load_building
    from control_design.laws import law_for

    text = Path(THREE).read_text(encoding="utf-8").replace("[amd]", "[[amd]]") + \
        "\n[[amd]]\nfloor = 2\nalpha = 2.0\nmass = 1500.0\n"
    path = tmp_path / "two.toml"
    path.write_text(text, encoding="utf-8")
    argv = ["modal", "--structure", str(path), "--r", "1e-8", "--delay", "0.01",
            "--design", "delay-aware"]
    doc = run_json(capsys, argv)
    design = design_controller(HPAMDModel(building=load_building(path)), r=1e-8, dt=DT)
    law = law_for(design, 0.01, "delay-aware")
    # One 2 x 2 matrix per command in flight, as the law holds them.
    assert np.array_equal(np.array(doc["command_gains"]), np.asarray(law.command_gains))
    code, out, err = run_main(main, argv, capsys)
    assert code == 0 and "delay-aware law, command gains [[[" in out, err


def test_per_storey_model_errors_of_a_shear_building(capsys):
    from control_design.building_file import building_from_mapping

    # Roof first, like storey_stiffness: the roof's storey +30 %, storey 2 +20 %,
    # the ground storey +10 %: on a shear building each storey's spring times
    # (1 + ε), k (1.3, 1.2, 1.1) roof first.
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8",
                            "--perturb", "k=0.3/0.2/0.1"])
    assert doc["perturbation"]["stiffness"] == [0.3, 0.2, 0.1]
    k = 1.79391e8
    stiff = building_from_mapping({"mass": [1e5] * 3, "storey_stiffness": [1.3 * k, 1.2 * k,
                                                                           1.1 * k],
                                   "damping_ratios": [0.02] * 3})
    from control_design.building_file import load_building

    nominal = HPAMDModel(building=load_building(THREE))
    design = design_controller(nominal, r=1e-8, dt=DT)
    # The nominal gain on the stiffer frame (the nominal damping matrix kept).
    frame = HPAMDModel(structure=(nominal.Ms, nominal.Cs, stiff.stiffness), alpha=4.0,
                       mass=3000.0)
    hz, zeta = zoh_first_mode(frame, design)
    assert doc["modes"][0]["frequency_hz"] == pytest.approx(hz, rel=1e-9)
    assert doc["modes"][0]["damping_ratio"] == pytest.approx(zeta, rel=1e-9)
    code, _, err = run_main(main, ["modal", "--structure", THREE, "--r", "1e-8", "--perturb",
                                   "k=0.1/0.2/0.3/0.4/0.5"], capsys)
    assert code == 2 and err.startswith("hpamd: error: --perturb: ") and "or 3 (roof first" in err


def test_outputs_beyond_the_states(capsys):
    # A stroke and a drift as sensors: D holds their rows (x_a - x_roof, x_1 - ground).
    from control_design.building_file import load_building

    names = ["roof_velocity", "amd_stroke", "drift_1"]
    doc = run_json(capsys, ["modal", "--structure", THREE, "--r", "1e-8", "--outputs",
                            ",".join(names)])
    assert doc["outputs"] == names
    model = HPAMDModel(building=load_building(THREE))
    D = model.selection_matrix(names)
    index = model.state_names.index
    stroke = np.zeros(D.shape[1])
    stroke[index("amd_displacement")], stroke[index("roof_displacement")] = 1.0, -1.0
    assert np.array_equal(D[1], stroke)
    assert D[2, index("floor_1_displacement")] == 1.0 and np.count_nonzero(D[2]) == 1
    design = design_controller(model, r=1e-8, dt=DT, outputs=names)
    assert doc["gain"] == pytest.approx(design.gain.ravel().tolist(), rel=1e-12)
    # Each reported mode is a pole of the hand-made sampled loop (s = -ζω ± jω√(1-ζ²)).
    n, p = model.Ac.shape[0], 1
    aug = np.zeros((n + p, n + p))
    aug[:n, :n], aug[:n, n:] = model.Ac, model.Bc[:, :p]
    big = scipy.linalg.expm(aug * DT)
    z = np.linalg.eigvals(big[:n, :n] + big[:n, n:] @ design.gain @ D)
    s = np.log(z.astype(complex)) / DT
    for mode in doc["modes"]:
        w, zeta = 2 * np.pi * mode["frequency_hz"], mode["damping_ratio"]
        pole = complex(-zeta * w, w * np.sqrt(1 - zeta * zeta))
        assert np.min(np.abs(s - pole)) < 1e-9 * w


def test_simulate_labels_speak_of_any_building(capsys):
    # The AMD on floor 2 of three: its stroke is relative to that floor, not to
    # the paper's x_5 (which a three-storey building does not have).
    code, out, err = run_main(main, ["simulate", "--structure", THREE, "--r", "1e-8",
                                     "--amd-floor", "2"], capsys)
    assert code == 0, err
    assert "x_5" not in out and "peak AMD stroke on its floor, x_a - x_f (m)" in out
