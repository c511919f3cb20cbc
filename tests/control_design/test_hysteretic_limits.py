"""The actuator's force, flow and stroke limits on a yielding building, against the
linear limited engine in the elastic limit, the unlimited response, the limits
themselves and the energy balance."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import control_design as cd
from control_design.actuator import MTS244, ActuatorLimits
from control_design.building_file import load_building
from control_design.hysteretic_response import simulate_hysteretic
from control_design.laws import law_for
from control_design.records import GroundMotion
from control_design.saturation import limited_histories

FRAME = Path(__file__).resolve().parents[2] / "examples" / "buildings" / \
    "paper_frame_hysteretic.toml"
#: Every limit binds under the frame's design: force, flow and the end stops.
TIGHT = ActuatorLimits(force_n=1e4, stroke_m=0.01, velocity_m_s=0.12, name="tight")


@pytest.fixture(scope="module")
def frame():
    b = load_building(FRAME)
    model = cd.HPAMDModel(building=b)
    design = cd.design_controller(model, r_paper=6e-7, dt=0.01)
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    short = GroundMotion(name="first 8 s", dt=rec.dt, accel=rec.accel[:800])
    return b, model, design, short


def _relative(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b)))


def _balance(e):
    return (e["input"] + e["actuator"] - e["damped"] - e["hysteretic"] - e["kinetic"]
            - e["strain"]) / e["input"]


@pytest.mark.parametrize("delay, kind, limits", [
    (0.0, "paper", TIGHT), (0.005, "delay-aware", TIGHT),
    (0.0, "paper", ActuatorLimits(stroke_m=0.01, name="stroke"))])
def test_elastic_limit_equals_the_linear_limited_engine(frame, delay, kind, limits):
    b, model, design, rec = frame
    law = law_for(design, delay, kind)
    lin = limited_histories([design], rec, limits, [law])[0]
    hy = simulate_hysteretic(design, rec, b.hysteresis.elastic(), law=law, limits=limits)
    assert lin.at_end_stop.any()  # the end stops act: the case tests them
    if limits.velocity_m_s is not None:
        assert lin.velocity_limited.any() and lin.force_saturated.any()
    for name in ("force_saturated", "velocity_limited", "at_end_stop"):
        assert np.array_equal(getattr(hy, name), getattr(lin, name)), name
    assert _relative(hy.state_history, lin.state_history) < 1e-9
    assert _relative(hy.force, lin.force) < 1e-9
    assert _relative(hy.controller_force, lin.controller_force) < 1e-9
    assert _relative(hy.end_stop_force, lin.end_stop_force) < 1e-9
    assert _relative(hy.roof_abs_accel, lin.roof_abs_accel) < 1e-9


def test_flow_limit_of_the_mts244_in_the_elastic_limit(frame):
    # α = 1: the paper's actuator is flow-limited (docs/LIMITS.md).
    b, model, _, rec = frame
    one = model.replaced(amds=[dataclasses.replace(model.amds[0], alpha=1.0)])
    design = cd.design_controller(one, r_paper=6e-7, dt=0.01)
    lin = limited_histories([design], rec, MTS244, [law_for(design, 0.0)])[0]
    hy = simulate_hysteretic(design, rec, b.hysteresis.elastic(), limits=MTS244)
    assert lin.velocity_limited.sum() > 100
    assert _relative(hy.state_history, lin.state_history) < 1e-9
    assert _relative(hy.force, lin.force) < 1e-9


def test_limits_above_every_peak_leave_the_response_as_it_is(frame):
    b, _, design, rec = frame
    free = simulate_hysteretic(design, rec, b.hysteresis)
    assert free.yielded.any()
    wide = ActuatorLimits(force_n=1e9, stroke_m=1e3, velocity_m_s=1e3)
    limited = simulate_hysteretic(design, rec, b.hysteresis, limits=wide)
    assert np.array_equal(limited.state_history, free.state_history)
    assert np.array_equal(limited.force, free.force)
    assert not (limited.force_saturated.any() or limited.at_end_stop.any()
                or limited.velocity_limited.any())


def test_a_yielding_building_keeps_the_limits_and_its_energy_balance(frame):
    b, _, design, rec = frame
    hy = simulate_hysteretic(design, rec, b.hysteresis, limits=TIGHT, energy=True)
    assert hy.yielded.any() and hy.at_end_stop.any() and hy.velocity_limited.any()
    # The controller's output within ±F; the piston within ±S at every sample; the
    # piston velocity within ±V after every sample the flow limit held.
    assert np.max(np.abs(hy.controller_force)) == pytest.approx(TIGHT.force_n, rel=1e-12)
    assert np.max(np.abs(hy.amd_stroke)) / 4.0 <= TIGHT.stroke_m * (1 + 1e-9)
    held = np.concatenate([[True], ~hy.velocity_unheld[:-1]])
    assert np.max(np.abs(hy.actuator_velocity[held])) <= TIGHT.velocity_m_s * (1 + 1e-9)
    assert abs(_balance(hy.energy)) < 1e-6
    # The sample-by-sample loop gives the same numbers as the stretches.
    slow = simulate_hysteretic(design, rec, b.hysteresis, limits=TIGHT, stretches=False)
    assert _relative(hy.state_history, slow.state_history) < 1e-12


def test_bouc_wen_keeps_the_limits_and_its_energy_balance(frame):
    from control_design.hysteresis import Hysteresis

    b, _, design, rec = frame
    law = Hysteresis("bouc-wen", b.hysteresis.yield_drift, b.hysteresis.post_yield_ratio)
    short = GroundMotion(name="first 2.5 s", dt=rec.dt, accel=rec.accel[:250])
    hy = simulate_hysteretic(design, short, law, limits=TIGHT, energy=True)
    assert hy.at_end_stop.any()
    assert np.max(np.abs(hy.amd_stroke)) / 4.0 <= TIGHT.stroke_m * (1 + 1e-9)
    assert abs(_balance(hy.energy)) < 1e-6


def test_cli_simulate_takes_the_mts244_on_a_yielding_building(capsys):
    from helpers import run_main

    from control_design.cli import main

    code, out, err = run_main(main, ["simulate", "--structure", str(FRAME), "--alpha", "1",
                                     "--r-paper", "6e-7", "--limits", "mts244", "--json"],
                              capsys)
    assert code == 0, err
    doc = json.loads(out)
    sat = doc["saturation"]
    assert doc["limits"]["name"] == "mts244" and sat["engine"] == "hysteretic-bilinear"
    assert sat["velocity"]["samples"] > 0 and sat["controller_force_peak_n"] <= 14709.975 + 1e-6
    assert doc["controlled"]["actuator_force_peak_n"] <= 14709.975 + 1e-6
