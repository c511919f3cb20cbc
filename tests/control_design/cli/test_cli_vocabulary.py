"""One name per quantity in every help text and JSON output of the command line.

Δt is ``dt``, the communication step ``step``, centring is British, and the
signal names and metric keys are those of :mod:`control_design.signals`.  The
forbidden alternatives below are the names the toolbox used before; they are
written out here (not derived from the code) so that a regression shows.
"""

from __future__ import annotations

import json
import re

import pytest
from helpers import run_main, subcommand_parsers

from control_design.cli import build_parser, main

#: Former names of one quantity (a pattern each); none may appear.
FORBIDDEN = {
    "Δt as sample/sampling period": r"\bsampl(e|ing)_period\b",
    "the communication step as communication_step": r"\bcommunication_step\b",
    "the communication step as h": r"(\bstep h\b|/\s*h\b|\bh = |\bH\b)",
    "American centering": r"\bcenter(ing|ed)\b",
    "old roof acceleration name": r"\broof_abs_accel",
    "old roof displacement name": r"\broof_disp(_|\b)",
    "old ground input name": r"\bground_accel(_|\b)",
    "old force and power keys": r"(?<![a-z_])(force|power)_peak_",
    "old drift columns": r"\bdrift_peak_\d",
    "old peak grid key": r"\bpeak_time_grid",
}


def _violations(text: str) -> list[str]:
    return [f"{what}: {m.group(0)!r}" for what, pattern in FORBIDDEN.items()
            for m in re.finditer(pattern, text)]


def test_the_forbidden_patterns_catch_the_former_names():
    # The scan itself: each former name is caught, the current names are not.
    former = ("sample_period sampling_period communication_step 'step h' τ/h "
              "h = 0.001 --peak-step H centering roof_abs_accel_peak_m_s2 roof_disp_peak_m "
              "ground_accel force_peak_n power_peak_w drift_peak_1_m peak_time_grid_s")
    assert len(_violations(former)) == 15
    current = ("dt step --peak-step PEAK_STEP centring roof_absolute_acceleration_peak_m_s2 "
               "roof_displacement_peak_m ground_acceleration actuator_force_peak_n "
               "controller_force_peak_n end_stop_force_peak_n hydraulic_power_peak_w "
               "drift_1_peak_m peak_step Δt = 0.01 s")
    assert _violations(current) == []


@pytest.mark.parametrize("path", [p for p, _ in subcommand_parsers(build_parser())], ids=" ".join)
def test_every_help_uses_one_name_per_quantity(path, capsys):
    code, out, _ = run_main(main, [*path, "--help"], capsys)
    assert code == 0
    assert _violations(out) == [], f"hpamd {' '.join(path)} --help"


def _keys(doc) -> list[str]:
    if isinstance(doc, dict):
        return [k for key, value in doc.items() for k in (str(key), *_keys(value))]
    if isinstance(doc, list):
        return [k for item in doc for k in _keys(item)]
    return []


def _json(capsys, *argv) -> dict:
    code, out, err = run_main(main, [*argv, "--json"], capsys)
    assert code == 0, err
    return json.loads(out)


def test_simulate_json_and_history_columns_use_one_name_per_quantity(tmp_path, capsys):
    history = tmp_path / "history.csv"
    doc = _json(capsys, "simulate", "--alpha", "4", "--peak-step", "0.005",
                "--history", str(history))
    assert _violations(" ".join(_keys(doc))) == []
    assert doc["dt"] == 0.01 and doc["peak_step"] == 0.005
    assert doc["controlled"]["roof_absolute_acceleration_peak_m_s2"] > 0
    header = history.read_text().splitlines()[0]
    assert _violations(header) == []
    for column in ("ground_acceleration_m_s2", "roof_absolute_acceleration_m_s2",
                   "roof_displacement_m", "actuator_force_n", "hydraulic_power_w"):
        assert column in header.split(","), column


@pytest.mark.parametrize("argv", [("modal",), ("modal", "--evaluation", "cosim"),
                                  ("modal", "--centring", "0.2"), ("table2",)],
                         ids=" ".join)
def test_modal_and_table2_json_use_one_name_per_quantity(argv, capsys):
    doc = _json(capsys, *argv)
    assert _violations(" ".join(_keys(doc))) == []
    if argv[0] == "modal":
        assert doc["dt"] == 0.01
    if "cosim" in argv:
        assert doc["step"] == 0.001
