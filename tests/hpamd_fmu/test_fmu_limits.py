"""Delay and limits in the FMUs: the delay-aware command gains and the structure's end stops."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy import read_model_description
from helpers import match_poles

import control_design as cd
from control_design.cli import main
from control_design.loops import delayed_loop
from control_design.multirate import (
    cosim_law,
    lifted_matrix,
    multirate_loop,
    response_outputs,
    simulate_multirate,
)
from control_design.records import load_record, resample
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts import run_host

H = 0.001
#: Whole histories of two implementations of one loop (round-off only).
HISTORY_RTOL = 1e-9
#: A piston stroke the El Centro response of α = 4 exceeds (6.3 cm of mass
#: stroke against 4 x 1 cm), so that the end stops act.
STROKE = 0.01


@pytest.fixture(scope="module")
def design():
    return cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=4e-7)


@pytest.mark.parametrize("delay", [0.001, 0.01, 0.015])
def test_multirate_delay_aware_loop_equals_the_delayed_loop(design, delay):
    # The delay-aware loop built two ways: one step over Δt for the
    # co-simulation's effective delay L·h (gains on the register's slots), and
    # the product of the N steps h with the controller's previous commands in
    # a register of their own.  Register poles at z = 0 are
    # spread by round-off (see test_delay.py): compare |z| > 0.1.
    law = cosim_law(design, H, delay, "jacobi")
    assert law.command_gains.size == (2 if delay > design.dt else 1)
    ours = np.linalg.eigvals(delayed_loop(design.model, design.dt, law).A)
    loop = multirate_loop(design, H, delay, "jacobi", command_gains=law.command_gains)
    theirs = np.linalg.eigvals(lifted_matrix(loop))
    ours, theirs = ours[np.abs(ours) > 0.1], theirs[np.abs(theirs) > 0.1]
    assert match_poles(ours, theirs) <= 1e-9


@pytest.fixture(scope="module")
def limited_fmus(design, tmp_path_factory):
    law = cosim_law(design, H, 0.01, "jacobi")
    return build_fmus(design, tmp_path_factory.mktemp("fmus_limits"), delay=0.01,
                      step=H, command_gains=law.command_gains,
                      end_stops=True, stroke_limit=STROKE), law


def test_fmus_with_command_gains_and_end_stops_reproduce_the_model(design, limited_fmus):
    fmus, law = limited_fmus
    ground = resample(load_record(), H).accel[:-1][:6000]
    result = run_host("fmpy", fmus.controller, fmus.structure, ground, H, "jacobi")
    loop = multirate_loop(design, H, 0.01, "jacobi", fmus.force_limit,
                          command_gains=law.command_gains, stroke_limit=STROKE)
    ref = simulate_multirate(loop, ground)
    outputs = response_outputs(design, ref)
    for name, hist in outputs.items():
        assert np.max(np.abs(result.outputs[name] - hist)) <= HISTORY_RTOL * np.max(
            np.abs(hist)), name
    assert np.max(np.abs(result.force - ref.force)) <= HISTORY_RTOL * np.max(
        np.abs(ref.force))
    # The stops held the mass block within ±α S, and they did act.
    stroke = result.outputs["amd_stroke"]
    assert np.max(np.abs(stroke)) <= 4 * STROKE * (1 + 1e-12)
    assert np.count_nonzero(np.abs(ref.stop_force) > 0) > 0


def test_build_writes_the_command_gains_and_end_stops(limited_fmus):
    fmus, law = limited_fmus
    start = {v.name: v.start for v in read_model_description(str(fmus.controller))
             .modelVariables}
    assert float(start["command_gain_1"]) == float(law.command_gains[0])
    assert float(start["command_gain_2"]) == 0.0
    start = {v.name: v.start for v in read_model_description(str(fmus.structure))
             .modelVariables}
    assert str(start["end_stops"]).lower() in ("true", "1")
    assert float(start["stroke_limit"]) == STROKE


def test_cosim_cli_delay_aware_is_stable_where_the_paper_law_is_not(capsys):
    argv = ["cosim", "--alpha", "4", "--r-paper", "4e-7", "--delay", "0.01",
            "--duration", "2", "--json"]
    assert main(argv + ["--design", "delay-aware", "--limits", "mts244"]) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["design_law"] == "delay-aware" and doc["stable"] is True
    assert doc["end_stops"] is True and len(doc["command_gains"]) == 1
    assert max(doc["relative_difference"].values()) <= 1e-6
    assert "unstable" not in out.err
    assert main(argv) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["stable"] is False and "unstable" in out.err


def test_modal_cosim_delay_aware(capsys):
    assert main(["modal", "--alpha", "4", "--r-paper", "4e-7", "--evaluation", "cosim",
                 "--delay", "0.01", "--design", "delay-aware", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stable"] is True and doc["effective_delay"] == pytest.approx(0.01)
    assert doc["modes"][0]["damping_ratio"] >= 0.25
    # Without --delay the co-simulation's default 1 ms applies.
    assert main(["modal", "--alpha", "4", "--evaluation", "cosim", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["delay_s"] == 0.001


def test_unlimited_force_builds_a_valid_fmu(design, tmp_path, capsys):
    # --limits none: force_limit inf, written as xs:double's INF; JSON null.
    from fmpy.validation import validate_fmu

    assert main(["fmu", "build", "--out", str(tmp_path), "--limits", "none", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["force_limit"] is None and doc["end_stops"] is False
    ctrl = tmp_path / "HPAMDController.fmu"
    assert validate_fmu(str(ctrl)) == []
    start = {v.name: v.start for v in read_model_description(str(ctrl)).modelVariables}
    assert float(start["force_limit"]) == float("inf")


def test_the_default_build_has_no_limit_and_force_limit_gives_the_actuator_s(tmp_path, capsys):
    # Like ``hpamd simulate``: no limit unless asked for; --force-limit
    # 14709.975 builds the 1.5 t saturation (1500 kgf · g) without end stops.
    for extra, force, stops in (([], float("inf"), False),
                                (["--force-limit", "14709.975"], 1500 * 9.80665, False),
                                (["--limits", "mts244"], 1500 * 9.80665, True)):
        out = tmp_path / ("x".join(extra) or "default")
        assert main(["fmu", "build", "--out", str(out), *extra, "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["end_stops"] is stops
        start = {v.name: v.start for v in
                 read_model_description(str(out / "HPAMDController.fmu")).modelVariables}
        assert float(start["force_limit"]) == pytest.approx(force, rel=1e-12)
