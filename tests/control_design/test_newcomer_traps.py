"""What a python-control user meets first: no traps, and the small things a newcomer hit."""

from __future__ import annotations

import argparse
import inspect
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import run_main

import control_design as cd
from control_design.centring import offset_record
from control_design.cli import build_parser, main
from control_design.constants import STANDARD_GRAVITY
from control_design.histories import ResponseHistory
from control_design.records import load_record, resample, scale_to_pga
from control_design.response import batch_metrics, simulate_batch
from control_design.saturation import simulate_limited

ROOT = Path(__file__).resolve().parents[2]
MODEL = cd.HPAMDModel(alpha=4)
DESIGN = cd.design_controller(MODEL, r_paper=6e-7)
THREE = ROOT / "examples" / "buildings" / "three_storey.toml"


# --- R only by keyword, in its units --------------------------------------------------------


def test_r_by_position_is_refused_naming_both_keywords():
    with pytest.raises(TypeError, match=r"r=6e-07 \(SI\) or r_paper=6e-07"):
        cd.design_controller(MODEL, 6e-7)
    # The two keywords differ by g (README): R_SI = R_paper / 9.80665.
    si = cd.design_controller(MODEL, r=6e-7 / STANDARD_GRAVITY)
    np.testing.assert_allclose(si.gain, DESIGN.gain, rtol=1e-9)


# --- records by name -----------------------------------------------------------------------


def test_every_api_that_takes_a_record_takes_its_name():
    record = load_record("elcentro")
    np.testing.assert_array_equal(cd.simulate(DESIGN, "elcentro").outputs,
                                  cd.simulate(DESIGN, record).outputs)
    np.testing.assert_array_equal(simulate_batch([DESIGN], "elcentro").states,
                                  simulate_batch([DESIGN], record).states)
    assert batch_metrics([DESIGN], "elcentro") == batch_metrics([DESIGN], record)
    np.testing.assert_array_equal(simulate_limited(DESIGN, "elcentro").force,
                                  simulate_limited(DESIGN, record).force)
    np.testing.assert_array_equal(resample("elcentro", 0.01).accel,
                                  resample(record, 0.01).accel)
    np.testing.assert_array_equal(scale_to_pga("elcentro", 0.4).accel,
                                  scale_to_pga(record, 0.4).accel)
    np.testing.assert_array_equal(offset_record("elcentro", 0.05).accel,
                                  offset_record(record, 0.05).accel)


def test_a_record_of_another_type_is_refused_naming_the_parameter():
    with pytest.raises(ValueError, match="record must be a GroundMotion.*got list"):
        cd.simulate(DESIGN, [0.0, 1.0])


# --- units in names or docstrings ----------------------------------------------------------


def test_the_peak_ground_acceleration_in_both_units():
    record = load_record("elcentro")
    peak = float(np.max(np.abs(record.accel)))  # m/s², from the samples
    assert record.pga_m_s2 == record.pga == peak
    assert record.pga_g == pytest.approx(peak / 9.80665, rel=1e-15)
    assert "m/s²" in type(record).pga.__doc__ and "g" in type(record).pga_g.__doc__


_UNIT = re.compile(r"\((m|m/s|m/s²|N|W|s|J·s|N, [^)]*|m, m/s[^)]*|m or m/s)\)|\bin (m|N|g|m/s²)\b")


@pytest.mark.parametrize("name", [n for n, v in vars(ResponseHistory).items()
                                  if isinstance(v, property | type(ResponseHistory.roof_abs_accel))
                                  and not n.startswith("_") and n not in ("states", "controlled")])
def test_every_signal_of_a_response_states_its_unit(name):
    doc = inspect.getdoc(getattr(ResponseHistory, name)) or ""
    assert _UNIT.search(doc), f"{name}: {doc!r}"


# --- optional extras named in one line -----------------------------------------------------


def test_to_pandas_without_pandas_names_the_extra(monkeypatch):
    resp = cd.simulate(DESIGN, "elcentro")
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"'pandas' extra"):
        resp.to_pandas()


def test_a_command_without_its_extra_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "pythonfmu3", None)
    code, _, err = run_main(main, ["fmu", "build", "--kind", "python", "--fmi-version", "3",
                                   "--out", str(tmp_path / "fmus")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "'fmi3' extra" in err and "Traceback" not in err
    assert not (tmp_path / "fmus").exists() or not any((tmp_path / "fmus").iterdir())


# --- the command line a newcomer meets -----------------------------------------------------


@pytest.mark.parametrize(("argv", "listed"), [([], ["modal", "simulate", "fmu"]),
                                               (["fmu"], ["build"])])
def test_a_missing_command_lists_the_commands(argv, listed, capsys):
    code, out, err = run_main(main, argv, capsys)
    assert code == 2 and err.count("\n") == 1
    assert "choose a command" in err and "_command" not in err
    assert all(name in err for name in listed)


def _options():
    parser = build_parser()
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:  # noqa: SLF001 - argparse offers no public walk
            if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
                stack.extend(action.choices.values())
            elif action.option_strings and action.help not in (None, argparse.SUPPRESS):
                yield p, action


def test_every_help_ends_as_a_sentence_and_shows_its_default():
    dangling = {"a", "an", "and", "or", "of", "the", "to", "with", "without", "on", "for"}
    for parser, action in _options():
        text = parser._get_formatter()._expand_help(action)  # noqa: SLF001
        last = re.findall(r"[A-Za-z]+", text)[-1:] or [""]
        assert last[0].lower() not in dangling, f"{parser.prog} {action.option_strings}: {text}"
        if action.default not in (None, False, argparse.SUPPRESS) and not isinstance(
                action, argparse._HelpAction | argparse._VersionAction):  # noqa: SLF001
            assert "default" in text, f"{parser.prog} {action.option_strings}: {text}"
    coupling = [a for p, a in _options() if "--coupling" in a.option_strings]
    assert coupling and all("default" in (a.help or "") for a in coupling)


def test_the_json_lists_the_perturbation_per_storey_of_the_building(capsys):
    code, out, _ = run_main(main, ["simulate", "--structure", str(THREE), "--r", "1e-8",
                                   "--perturb", "k=0.1", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert doc["perturbation"] == {"stiffness": [0.1] * 3, "damping": [0.0] * 3}


def test_the_buildings_page_matches_the_commands_that_take_a_structure():
    text = (ROOT / "docs" / "BUILDINGS.md").read_text(encoding="utf-8")
    parser = build_parser()
    for argv in (["cosim"], ["fmu", "build"]):
        args = parser.parse_args([*argv, "--structure", str(THREE)])
        assert args.structure == str(THREE)
        assert f"`hpamd {' '.join(argv)}` do not take `--structure`" not in text
    assert "do not take `--structure`" not in text


def test_the_readme_gives_the_simulate_figures_in_real_time_and_at_the_reports_scale():
    text = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    for scale, (accel, force) in ((1.0, ("2.44", "1,291")), (0.5, ("1.71", "784"))):
        m = cd.response_metrics(cd.simulate(DESIGN, "elcentro", time_scale=scale))
        ours = m["controlled"]
        assert f"{ours['roof_absolute_acceleration_peak_m_s2']:.2f}" == accel
        assert f"{ours['actuator_force_peak_kgf']:,.0f}" == force
        assert f"{accel} m/s²" in text and f"{force} kgf" in text
    assert "time scale 0.5" in text
