"""Studies with an intensity axis (an incremental dynamic analysis), linear and
yielding buildings, against closed forms and the responses called one at a time."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import control_design as cd
from control_design.building_file import load_building
from control_design.constants import STANDARD_GRAVITY
from control_design.hysteretic_response import hysteretic_peak_metrics, simulate_hysteretic
from control_design.laws import law_for
from control_design.metrics import AMD_KEYS, METRIC_KEYS
from control_design.response import response_metrics, simulate
from control_design.sweep import load_study, run_study, validate_study
from control_design.sweep.buildings import drift_keys, hysteretic_keys

REPO = Path(__file__).resolve().parents[3]
FRAME = REPO / "examples" / "buildings" / "paper_frame_hysteretic.toml"
INTENSITIES = (0.5, 1.0, 1.5)
#: Peak metrics scale with the record; the SRI (an energy) and the power (force times
#: velocity) with its square.
QUADRATIC = {"sri", "hydraulic_power_peak_w"}

GRID = """\
[grid]
r_paper = 6e-7
alpha = 4
intensity = [0.5, 1.0, 1.5]
{extra}
[[records]]
kind = "elcentro"
"""


def _run(tmp_path, name, extra="", **kwargs):
    path = tmp_path / f"{name}.toml"
    path.write_text(GRID.format(extra=extra), encoding="utf-8")
    return run_study(load_study(path), tmp_path / f"{name}-out", progress=False, plot=False,
                     **kwargs).table.to_pylist()


def _scaled(record, s):
    return cd.scale_to_pga(record, s * record.pga / STANDARD_GRAVITY)


@pytest.fixture(scope="module")
def linear(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("linear"), "linear")


def test_linear_intensity_axis_is_intensity_times_the_unit_response(linear):
    # The closed form of a linear loop: every response is linear in the record.
    record = cd.load_record("elcentro")
    design = cd.design_controller(cd.HPAMDModel(alpha=4.0), r_paper=6e-7, dt=0.01)
    bare = simulate(None, record, "zoh", model=cd.HPAMDModel(), dt=0.01)
    unit = response_metrics(simulate(design, record, "zoh"), bare)
    assert [row["intensity"] for row in linear] == list(INTENSITIES)
    for row in linear:
        s = row["intensity"]
        assert row["record_pga_m_s2"] == pytest.approx(s * record.pga, rel=1e-15)
        for key in METRIC_KEYS:
            factor = s ** (2 if key in QUADRATIC else 1)
            assert row[key] == pytest.approx(factor * unit["controlled"][key], rel=1e-12), key
            if key not in AMD_KEYS:
                assert row[f"uncontrolled_{key}"] == pytest.approx(
                    factor * unit["uncontrolled"][key], rel=1e-12), key
        for key, value in zip(drift_keys(5), unit["controlled"]["drift_peaks_m"], strict=True):
            assert row[key] == pytest.approx(s * value, rel=1e-12), key
        # Reductions are ratios: the same at every intensity.
        assert row["reduction_sri"] == pytest.approx(linear[1]["reduction_sri"], rel=1e-12)


@pytest.fixture(scope="module")
def yielding(tmp_path_factory):
    folder = tmp_path_factory.mktemp("yielding")
    return _run(folder, "yielding", f'building = "{FRAME}"\ndelay = [0.0, 0.002]\n')


def test_a_yielding_case_equals_the_hysteretic_response_called_directly(yielding):
    b = load_building(FRAME)
    record = cd.load_record("elcentro")
    model = cd.HPAMDModel(building=b)  # the file's AMD: α = 4, 400 kg on the roof
    design = cd.design_controller(model, r_paper=6e-7, dt=0.01)
    assert len(yielding) == 2 * len(INTENSITIES)
    for row in yielding:
        rec = _scaled(record, row["intensity"])
        law = law_for(design, row["delay_s"], "paper")
        ours = hysteretic_peak_metrics(simulate_hysteretic(design, rec, b.hysteresis, law=law))
        # The bare building with its AMD free: the same structure as the study's baseline.
        bare = hysteretic_peak_metrics(simulate_hysteretic(None, rec, b.hysteresis,
                                                           model=model))
        for key in METRIC_KEYS:
            assert row[key] == pytest.approx(ours[key], rel=1e-9), key
        for key in ("roof_displacement_peak_m", "sri"):
            assert row[f"uncontrolled_{key}"] == pytest.approx(bare[key], rel=1e-9), key
        for metrics, prefix in ((ours, ""), (bare, "uncontrolled_")):
            for i in range(5):
                assert row[f"{prefix}ductility_{i + 1}"] == pytest.approx(
                    metrics["ductility"][i], rel=1e-9)
                assert row[f"{prefix}hysteretic_energy_{i + 1}_j"] == pytest.approx(
                    metrics["hysteretic_energy_j"][i], rel=1e-9, abs=1e-9)
                assert row[f"{prefix}residual_drift_{i + 1}_m"] == pytest.approx(
                    metrics["residual_drift_m"][i], rel=1e-9, abs=1e-12)
            assert row[f"{prefix}yielded_storeys"] == metrics["yielded_storeys"]
            assert row[f"{prefix}ductility_peak"] == pytest.approx(max(metrics["ductility"]))
            assert row[f"{prefix}hysteretic_energy_total_j"] == pytest.approx(
                metrics["hysteretic_energy_total_j"], rel=1e-9, abs=1e-9)


def test_the_yielding_frame_yields_as_its_file_says(yielding):
    # The file's comment: elastic at half El Centro, storeys 2 and 3 yield at the
    # full record, storey 1 too at one and a half times it (uncontrolled).
    bare = {row["intensity"]: row["uncontrolled_yielded_storeys"] for row in yielding}
    assert bare == {0.5: 0, 1.0: 2, 1.5: 3}
    assert all(row["stable"] for row in yielding)


def test_the_elastic_limit_of_a_yielding_study_is_the_linear_study(tmp_path):
    text = FRAME.read_text(encoding="utf-8")
    elastic = text.replace("yield_drift = [0.008, 0.008, 0.008, 0.008, 0.008]",
                           "yield_drift = [8e3, 8e3, 8e3, 8e3, 8e3]")
    assert elastic != text
    linear_file = text[:text.index("[hysteresis]")]
    (tmp_path / "elastic.toml").write_text(elastic, encoding="utf-8")
    (tmp_path / "linear.toml").write_text(linear_file, encoding="utf-8")
    a = _run(tmp_path, "a", 'building = "elastic.toml"\n')
    b = _run(tmp_path, "b", 'building = "linear.toml"\n')
    assert "ductility_1" in a[0] and "ductility_1" not in b[0]
    for ours, lin in zip(a, b, strict=True):
        assert ours["yielded_storeys"] == 0 and ours["uncontrolled_yielded_storeys"] == 0
        for key in b[0]:
            if isinstance(lin[key], float) and key.startswith(
                    tuple(METRIC_KEYS) + ("drift_", "uncontrolled_", "reduction_")):
                assert ours[key] == pytest.approx(lin[key], rel=1e-9), key


def _problems(tmp_path, grid_line, study=""):
    path = tmp_path / "s.toml"
    path.write_text(f'{study}[grid]\nr_paper = 6e-7\nalpha = 4\n{grid_line}\n'
                    f'[[records]]\nkind = "elcentro"\n', encoding="utf-8")
    return path, validate_study(path)


@pytest.mark.parametrize("value, message", [
    ("0", "must be positive, got 0"), ("-0.5", "must be positive, got -0.5"),
    ("nan", "must be finite, got nan"), ("inf", "must be finite, got inf"),
    ("[1.0, 0.5, 1.0]", "repeats a value"), ('"high"', "must be a number"),
    ("{linspace = [0, 1.5], num = 4}", "must be positive, got 0")])
def test_bad_intensities_are_one_line_naming_the_key(tmp_path, value, message):
    path, problems = _problems(tmp_path, f"intensity = {value}")
    assert len(problems) == 1 and "\n" not in problems[0], problems
    assert problems[0].startswith(f"{path}:4: [grid] intensity") and message in problems[0]


def test_the_cli_refuses_a_bad_intensity_in_one_line(tmp_path, capsys):
    from helpers import run_main

    from control_design.cli import main

    path, _ = _problems(tmp_path, "intensity = -1")
    code, out, err = run_main(main, ["study", "validate", str(path)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "[grid] intensity: must be positive" in err


def test_a_yielding_building_needs_the_sampled_loop(tmp_path):
    path, problems = _problems(tmp_path, f'building = "{FRAME}"',
                               study='[study]\nevaluation = "foh"\n')
    assert len(problems) == 1 and problems[0].startswith(f"{path}:2: [study] evaluation: ")
    assert "has [hysteresis]" in problems[0] and "'zoh' only" in problems[0]


def test_the_cases_are_counted_with_their_intensities(tmp_path):
    path, _ = _problems(tmp_path, "intensity = [0.5, 1.0, 1.5]")
    problems = validate_study(path, max_cases=2)
    assert len(problems) == 1 and "1 design points x 3 records = 3 cases" in problems[0]


def test_hysteretic_columns_name_every_storey():
    keys = hysteretic_keys(3)
    assert keys[:4] == ("ductility_peak", "hysteretic_energy_total_j",
                        "residual_drift_peak_m", "yielded_storeys")
    assert len(keys) == 4 + 3 * 3 and len(set(keys)) == len(keys)
    assert math.isclose(len(drift_keys(3)), 3)


@pytest.mark.slow
def test_yielding_cases_on_dask_processes_equal_the_in_process_run(yielding, tmp_path):
    pytest.importorskip("distributed")
    procs = _run(tmp_path, "procs", f'building = "{FRAME}"\ndelay = [0.0, 0.002]\n',
                 scheduler="processes", workers=2)
    for a, b in zip(procs, yielding, strict=True):
        assert {k: v for k, v in a.items() if not (isinstance(v, float) and np.isnan(v))} \
            == {k: v for k, v in b.items() if not (isinstance(v, float) and np.isnan(v))}


def test_a_diverging_yielding_case_ends_the_study_in_one_line_naming_it(tmp_path):
    from control_design.exceptions import StudyError

    text = FRAME.read_text(encoding="utf-8").replace(
        "yield_drift = [0.008, 0.008, 0.008, 0.008, 0.008]",
        "yield_drift = [1e-7, 1e-7, 1e-7, 1e-7, 1e-7]").replace(
        "post_yield_ratio = [0.1, 0.1, 0.1, 0.1, 0.1]", "post_yield_ratio = [0, 0, 0, 0, 0]")
    (tmp_path / "weak_frame.toml").write_text(text, encoding="utf-8")
    with pytest.raises(StudyError) as info:
        _run(tmp_path, "weak", 'building = "weak_frame.toml"\n')
    text = str(info.value)
    assert "\n" not in text and "under record 'record'" not in text
    assert "diverged" in text and "under record" in text and "ductility" in text


def test_the_cli_runs_a_yielding_study_with_json(tmp_path, capsys):
    from helpers import run_main

    from control_design.cli import main

    path, _ = _problems(tmp_path, "intensity = [0.5, 1.5]")
    out = tmp_path / "out"
    code, stdout, err = run_main(main, ["study", "run", str(path), "--structure", str(FRAME),
                                        "--out", str(out), "--json", "--no-plot"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    # Two cases, each with the bare frame at its intensity: four hysteretic responses.
    assert doc["cases"] == 2 and doc["computed"] == 4 and doc["reused"] == 0
    assert "1 design points x 2 records = 2 cases" in err
    manifest = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert manifest["substeps"] == 10 and "yielded_storeys" in manifest["columns"]
    code, stdout, _ = run_main(main, ["study", "run", str(path), "--structure", str(FRAME),
                                      "--out", str(out), "--json", "--no-plot", "--quiet"],
                               capsys)
    assert code == 0 and json.loads(stdout)["reused"] == 4  # resumed: nothing computed


def test_an_intensity_past_the_pga_limit_names_it(tmp_path):
    from control_design.exceptions import StudyError

    path, problems = _problems(tmp_path, "intensity = [1, 1e4]")
    assert problems == []  # the record's peak is known once it is loaded
    with pytest.raises(StudyError, match=r"s\.toml:5: \[\[records\]\] #1 \(elcentro\): at "
                                         r"\[grid\] intensity 10000: accel: .* over the limit"):
        load_study(path).load_records()
