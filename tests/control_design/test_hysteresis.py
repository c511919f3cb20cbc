"""Hysteretic storeys: the file's [hysteresis] table, the laws against closed forms and a
tight ODE solver, the energy balance, the elastic limit, convergence and divergence."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import control_design as cd
from control_design.actuator import ActuatorLimits
from control_design.building_file import (
    building_from_mapping,
    load_building,
    validate_building_file,
)
from control_design.hysteresis import Hysteresis
from control_design.hysteretic_response import (
    DivergenceError,
    hysteretic_response_metrics,
    simulate_hysteretic,
)
from control_design.laws import law_for
from control_design.perturb import sensor_noise
from control_design.records import GroundMotion
from control_design.response import simulate_history
from control_design.saturation import limited_histories

FRAME = "examples/buildings/paper_frame_hysteretic.toml"

THREE = """\
name = "three"
mass = [1000.0, 1000.0, 1000.0]
storey_stiffness = [1e6, 1.5e6, 2e6]
damping_ratios = [0.02, 0.02, 0.02]

[amd]
alpha = 4.0
mass = 30.0

[hysteresis]
model = "bouc-wen"
yield_drift = [0.006, 0.006, 0.006]
post_yield_ratio = [0.1, 0.1, 0.1]
exponent = 2.0
beta = 0.5
gamma = 0.5
"""


def _write(tmp_path, text):
    path = tmp_path / "b.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _line_of(text, key):
    return next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith(key))


# --- the structure file -----------------------------------------------------------

def test_file_reads_the_table_roof_first(tmp_path):
    b = load_building(_write(tmp_path, THREE))
    h = b.hysteresis
    assert (h.model, h.exponent, h.beta, h.gamma) == ("bouc-wen", 2.0, 0.5, 0.5)
    dy, a = h.per_storey()  # storey 1 (ground) first: the roof-first list reversed
    assert dy.tolist() == [0.006] * 3 and a.tolist() == [0.1] * 3
    assert load_building(_write(tmp_path, THREE.split("[hysteresis]")[0])).hysteresis is None


@pytest.mark.parametrize("key, bad, message", [
    ("yield_drift", "yield_drift = [0.006, 0.0, 0.006]", "entry 2 must be positive"),
    ("post_yield_ratio", "post_yield_ratio = [0.1, 1.0, 0.1]", "entry 2 must lie in [0, 1)"),
    ("post_yield_ratio", "post_yield_ratio = [0.1, -0.1, 0.1]", "must lie in [0, 1)"),
    ("post_yield_ratio", "post_yield_ratio = [0.1, 0.1]", "has 2 entries, expected 3"),
    ("exponent", "exponent = 0.5", "must be >= 1"),
    ("beta", "beta = -0.5", "beta + gamma must be positive"),
    ("model", 'model = "plastic"', "must be one of 'bilinear', 'bouc-wen'"),
])
def test_bad_values_name_file_line_and_key(tmp_path, key, bad, message):
    text = "\n".join(bad if line.startswith(key + " ") else line
                     for line in THREE.splitlines()) + "\n"
    path = _write(tmp_path, text)
    problems = validate_building_file(path)
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{path}:{_line_of(text, key)}: [hysteresis] {key}: ")
    assert message in problems[0]


def test_hysteresis_needs_storey_springs(tmp_path):
    text = THREE.replace("storey_stiffness = [1e6, 1.5e6, 2e6]",
                         "stiffness = [[1e6, -1e6, 0], [-1e6, 2.5e6, -1.5e6], "
                         "[0, -1.5e6, 3.5e6]]")
    problems = validate_building_file(_write(tmp_path, text))
    assert any("[hysteresis]: needs a shear building" in p for p in problems)


def test_bilinear_refuses_bouc_wen_keys(tmp_path):
    text = THREE.replace('model = "bouc-wen"', 'model = "bilinear"')
    problems = validate_building_file(_write(tmp_path, text))
    assert problems == [f"{tmp_path / 'b.toml'}:{_line_of(text, 'exponent')}: [hysteresis] "
                        "exponent: applies to model 'bouc-wen' only"]


def test_api_errors_name_the_parameter():
    with pytest.raises(ValueError, match="yield_drift must be positive"):
        Hysteresis("bilinear", (0.01, -1.0), (0.1, 0.1))
    with pytest.raises(ValueError, match=r"post_yield_ratio must lie in \[0, 1\)"):
        Hysteresis("bilinear", (0.01,), (1.0,))
    with pytest.raises(ValueError, match="post_yield_ratio has 1 entries, expected 2"):
        Hysteresis("bilinear", (0.01, 0.01), (0.1,))
    with pytest.raises(ValueError, match="beta \\+ gamma must be positive"):
        Hysteresis("bouc-wen", (0.01,), (0.1,), beta=-1.0, gamma=0.5)


# --- single storey under a slow sine: the laws' closed forms -----------------------

K1, M1, DY, A1 = 1.0e6, 1000.0, 0.01, 0.1  # N/m, kg, m, post-yield ratio


def _sdof(model="bilinear", ratio=0.02, **law):
    b = building_from_mapping({"mass": [M1], "storey_stiffness": [K1],
                               "damping_ratios": [ratio], "amd": {"alpha": 1.0, "mass": 1.0},
                               "hysteresis": {"model": model, "yield_drift": [DY],
                                              "post_yield_ratio": [A1], **law}})
    return b, cd.HPAMDModel(building=b)


def _slow_sine(amplitude, period=20.0, cycles=3, dt=0.01):
    t = np.arange(0.0, cycles * period + dt / 2, dt)
    return GroundMotion(name="slow sine", dt=dt, accel=amplitude * np.sin(2 * np.pi * t / period))


def test_bilinear_loop_is_the_closed_form_kinematic_loop():
    b, model = _sdof(ratio=0.05)
    # Quasi-static drift amplitude D = 3 d_y: peak storey force a k D + (1 - a) k d_y.
    D = 3 * DY
    force_peak = A1 * K1 * D + (1 - A1) * K1 * DY
    h = simulate_hysteretic(None, _slow_sine(force_peak / M1, dt=0.002), b.hysteresis,
                            model=model, dt=0.002)
    d, f = h.drifts[:, 0], h.storey_force[:, 0]
    # The closed form of the loop, branch by branch: elastic at k from the last
    # reversal, bounded by the two hardening lines a k d ± (1 - a) k d_y.
    q_y = (1 - A1) * K1 * DY
    expected = np.empty_like(d)
    q = 0.0
    for i in range(d.size):
        if i:
            q = min(max(q + (1 - A1) * K1 * (d[i] - d[i - 1]), -q_y), q_y)
        expected[i] = A1 * K1 * d[i] + q
    # A reversal between two samples shifts the branch that follows by (1 - a) k
    # times the drift's overshoot of the last sample (below 1e-8 m here).
    assert np.max(np.abs(f - expected)) < 1e-6 * force_peak
    # First yield at d_y with the force k d_y, then the hardening slope a k.
    first = int(np.argmax(np.abs(d) > DY))
    assert abs(f[first - 1]) < K1 * DY < abs(f[first]) + 1e-9
    rising = (d > 1.2 * DY) & (np.gradient(d) > 0) & (np.arange(d.size) < d.size // 3)
    slope = np.polyfit(d[rising], f[rising], 1)[0]
    assert slope == pytest.approx(A1 * K1, rel=1e-6)
    assert bool(h.yielded[0])
    assert np.max(np.abs(d)) == pytest.approx(D, rel=0.02)  # quasi-static amplitude


def test_bouc_wen_energy_per_cycle_matches_a_tight_ode_solution():
    law = {"exponent": 2.0, "beta": 0.6, "gamma": 0.4}
    b, model = _sdof("bouc-wen", **law)
    amplitude, period, dt = 12.0, 4.0, 0.01

    def storey_work(cycles):
        # ∫ f dd to the end: the dissipated energy plus what the storey stores.
        h = simulate_hysteretic(None, _slow_sine(amplitude, period, cycles, dt),
                                b.hysteresis, model=model, dt=dt)
        d, z = h.drifts[-1, 0], h.hysteretic_variable[-1, 0]
        return (h.dissipated_energy[0] + 0.5 * (1 - A1) * K1 * (DY * z) ** 2
                + 0.5 * A1 * K1 * d ** 2)

    ours = storey_work(3) - storey_work(2)

    c = model.Cs[0, 0]
    n_exp, beta, gamma = law["exponent"], law["beta"], law["gamma"]

    samples = _slow_sine(amplitude, period, 3, dt).accel.tolist()  # interpolated linearly

    def rhs(time, y):  # x, v, z, ∫ f dx (the storey's work)
        x, v, z, _ = y
        i = min(int(time / dt), len(samples) - 2)
        ag = samples[i] + (samples[i + 1] - samples[i]) * (time / dt - i)
        force = A1 * K1 * x + (1 - A1) * K1 * DY * z
        zdot = (v - beta * abs(v) * abs(z) ** (n_exp - 1) * z - gamma * v * abs(z) ** n_exp) / DY
        return [v, (-c * v - force) / M1 - ag, zdot, force * v]

    sol = solve_ivp(rhs, (0.0, 3 * period), [0, 0, 0, 0], method="DOP853", rtol=1e-10,
                    atol=1e-12, t_eval=[2 * period, 3 * period], max_step=dt)
    reference = sol.y[3, 1] - sol.y[3, 0]
    assert reference > 2 * (1 - A1) * K1 * DY ** 2  # a loop that dissipates
    assert ours == pytest.approx(reference, rel=1e-6)


# --- energy balance, elastic limit, convergence ---------------------------------

@pytest.fixture(scope="module")
def frame():
    b = load_building(FRAME)
    model = cd.HPAMDModel(building=b)
    design = cd.design_controller(model, r_paper=6e-7, dt=0.01)
    return b, model, design


def _balance(e):
    return (e["input"] + e["actuator"] - e["damped"] - e["hysteretic"] - e["kinetic"]
            - e["strain"]) / e["input"]


@pytest.mark.parametrize("controlled", [False, True])
def test_energy_balance_over_el_centro(frame, controlled):
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    h = simulate_hysteretic(design if controlled else None, rec, b.hysteresis, model=model,
                            energy=True)
    assert h.yielded.any()
    assert abs(_balance(h.energy)) < 1e-6
    assert h.energy["hysteretic"] == pytest.approx(float(h.dissipated_energy.sum()))
    if controlled:
        assert h.energy["actuator"] != 0.0


def test_energy_balance_bouc_wen(frame):
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    short = GroundMotion(name="first 6 s", dt=rec.dt, accel=rec.accel[:300])
    law = Hysteresis("bouc-wen", b.hysteresis.yield_drift, b.hysteresis.post_yield_ratio)
    h = simulate_hysteretic(design, short, law, energy=True)
    assert max(h.ductility) > 1
    assert abs(_balance(h.energy)) < 1e-6


def _relative(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b)))


def test_elastic_limit_is_the_linear_response(frame):
    b, model, design = frame
    rec = cd.load_record("elcentro")
    elastic = b.hysteresis.elastic()
    lin = simulate_history(design, rec)
    hy = simulate_hysteretic(design, rec, elastic)
    assert _relative(hy.state_history, lin.state_history) < 1e-9
    assert _relative(hy.force, lin.force) < 1e-9
    assert _relative(hy.roof_abs_accel, lin.roof_abs_accel) < 1e-9
    bare = simulate_history(None, rec, model=model, dt=0.01)
    hb = simulate_hysteretic(None, rec, elastic, model=model)
    assert _relative(hb.state_history, bare.state_history) < 1e-9
    assert not hy.yielded.any() and np.max(np.abs(hy.residual_drift)) < 1e-12


@pytest.mark.parametrize("delay, kind, force", [(0.002, "paper", None),
                                                 (0.005, "delay-aware", None),
                                                 (0.0, "paper", 6000.0)])
def test_elastic_limit_keeps_the_controller_semantics(frame, delay, kind, force):
    b, model, design = frame
    rec = cd.load_record("elcentro")
    law = law_for(design, delay, kind)
    limits = None if force is None else ActuatorLimits(force_n=force, name="force")
    noise = sensor_noise(rec.n_samples * 2 - 1, 0.002, 2, 3)
    lin = limited_histories([design], rec, limits, [law], noise=noise)[0]
    hy = simulate_hysteretic(design, rec, b.hysteresis.elastic(), law=law, limits=limits,
                             noise=noise)
    assert _relative(hy.state_history, lin.state_history) < 1e-9
    assert _relative(hy.force, lin.force) < 1e-9
    assert _relative(hy.controller_force, lin.controller_force) < 1e-9
    if force is not None:
        assert np.max(np.abs(hy.controller_force)) == pytest.approx(force)


@pytest.mark.parametrize("controlled", [False, True])
def test_peaks_converge_when_the_substep_halves(frame, controlled):
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    runs = [hysteretic_response_metrics(
        simulate_hysteretic(design, rec, b.hysteresis, substeps=m),
        simulate_hysteretic(None, rec, b.hysteresis, model=model, substeps=m))
        for m in (5, 10, 20)]
    part = "controlled" if controlled else "uncontrolled"
    for coarse, fine in zip(runs, runs[1:], strict=False):
        for key in ("roof_displacement_peak_m", "roof_absolute_acceleration_peak_m_s2"):
            assert fine[part][key] == pytest.approx(coarse[part][key], rel=1e-3)
        assert _relative(coarse[part]["drift_peaks_m"], fine[part]["drift_peaks_m"]) < 1e-3
        assert _relative(coarse[part]["residual_drift_m"], fine[part]["residual_drift_m"]) < 1e-3


def test_linear_stretches_equal_the_sample_by_sample_loop(frame):
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    law = law_for(design, 0.005, "delay-aware")
    fast = simulate_hysteretic(design, rec, b.hysteresis, law=law)
    slow = simulate_hysteretic(design, rec, b.hysteresis, law=law, stretches=False)
    assert fast.yielded.any()
    assert _relative(fast.state_history, slow.state_history) < 1e-12
    assert np.allclose(fast.dissipated_energy, slow.dissipated_energy, rtol=1e-9, atol=1e-9)


def test_bouc_wen_converges_when_the_substep_halves(frame):
    b, model, design = frame
    rec = cd.scale_to_pga(cd.load_record("elcentro"), 0.48)
    short = GroundMotion(name="first 6 s", dt=rec.dt, accel=rec.accel[:300])
    law = Hysteresis("bouc-wen", b.hysteresis.yield_drift, b.hysteresis.post_yield_ratio)
    a, c = (simulate_hysteretic(design, short, law, substeps=m) for m in (5, 10))
    assert _relative(np.max(np.abs(a.drifts), axis=0), np.max(np.abs(c.drifts), axis=0)) < 1e-3


def test_a_diverging_run_ends_with_one_line_naming_it():
    b, model = _sdof(ratio=0.0)
    weak = Hysteresis("bilinear", (1e-7,), (0.0,))
    rec = _slow_sine(50.0, period=1.0, cycles=2)
    with pytest.raises(DivergenceError, match=r"storey 1 \(1 = ground storey\) reached a "
                                              r"ductility of .* at t = .* s") as info:
        simulate_hysteretic(None, rec, weak, model=model)
    assert "\n" not in str(info.value)


def test_cli_simulate_reports_the_yielding_building(tmp_path, capsys):
    import json

    from helpers import run_main

    from control_design.cli import main

    history = tmp_path / "h.csv"
    code, out, err = run_main(main, ["simulate", "--structure", FRAME, "--r-paper", "6e-7",
                                     "--pga", "0.48", "--history", str(history), "--json"],
                              capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["gain_model"] == "initial stiffness" and doc["substeps"] == 10
    assert doc["hysteresis"]["yield_drift_m"] == [0.008] * 5
    bare, ours = doc["uncontrolled"], doc["controlled"]
    assert bare["yielded_storeys"] == 3 and len(ours["ductility"]) == 5
    assert max(bare["ductility"]) == pytest.approx(max(bare["drift_peaks_m"]) / 0.008)
    assert doc["reduction"]["ductility"] == pytest.approx(
        1 - max(ours["ductility"]) / max(bare["ductility"]))
    assert history.read_text().startswith("time_s,")
    for extra, flag in ((["--peak-step", "0.001"], "--peak-step"),
                        (["--evaluation", "foh"], "--evaluation"),
                        (["--delay", "0.0015"], "--substeps")):
        code, _, err = run_main(main, ["simulate", "--structure", FRAME, "--r-paper", "6e-7",
                                       *extra], capsys)
        assert code == 2 and err.startswith(f"hpamd: error: {flag}") and err.count("\n") == 1
