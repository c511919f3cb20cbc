"""Time scaling of ground motions: exactness, similitude, bad values refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import control_design as cd
from control_design.cli import main
from control_design.discretize import foh_matrices
from control_design.lifted import lifted_recursion
from control_design.records import (
    GroundMotion,
    load_record,
    resample,
    scale_time,
    scale_to_pga,
)
from control_design.response import prepare_record
from control_design.sweep.load import validate_study

BAD_SCALES = [0.0, -0.5, math.nan, math.inf, -math.inf]


def test_scaled_samples_are_the_records_own():
    rec = load_record()
    fast = scale_time(rec, 0.5)
    # Same samples, time axis halved: sample k at 0.5 * 0.02 * k.
    assert np.array_equal(fast.accel, rec.accel)
    assert fast.dt == pytest.approx(0.01, rel=1e-12)
    assert np.allclose(fast.time, 0.5 * rec.time, rtol=0, atol=1e-12)
    assert fast.duration == pytest.approx(rec.duration / 2, rel=1e-12)
    assert fast.time_scale == 0.5 and rec.time_scale == 1.0
    assert fast.pga == rec.pga


def test_no_interpolation_when_the_scaled_step_is_the_controller_step():
    rec = load_record()
    # 0.5 x 0.02 s = Δt: the controller sees exactly the 1,560 recorded samples ...
    at_dt = prepare_record(rec, 0.01, time_scale=0.5)
    assert at_dt.n_samples == rec.n_samples
    assert np.array_equal(at_dt.accel, rec.accel)
    # ... and a response sees them too.
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    resp = cd.simulate(design, rec, time_scale=0.5)
    assert np.array_equal(resp.ground_accel, rec.accel)
    assert resp.record.time_scale == 0.5
    # The real-time record at Δt = 0.01 s is interpolated: every other sample
    # is a midpoint, so it has 2n - 1 samples.
    assert prepare_record(rec, 0.01).n_samples == 2 * rec.n_samples - 1


def test_time_scale_travels_with_the_record():
    rec = load_record(time_scale=0.5)
    assert np.array_equal(rec.accel, load_record().accel) and rec.time_scale == 0.5
    assert resample(rec, 0.005).time_scale == 0.5
    assert scale_to_pga(rec, 0.348).time_scale == 0.5
    # Scaling twice multiplies the factors; S = 1 returns the record itself.
    twice = scale_time(scale_time(load_record(), 0.5), 0.4)
    assert twice.time_scale == pytest.approx(0.2, rel=1e-15)
    assert twice.dt == pytest.approx(0.004, rel=1e-12)
    assert scale_time(rec, 1.0) is rec
    assert "time_scale=0.5" in repr(rec)


def _sdof_peaks(omega, zeta, record, dt):
    """Peak absolute acceleration and displacement of ẍ + 2ζωẋ + ω²x = -ẍ_g."""
    Ac = np.array([[0.0, 1.0], [-omega ** 2, -2 * zeta * omega]])
    Ec = np.array([[0.0], [-1.0]])
    f = foh_matrices(Ac, dt)
    w = prepare_record(record, dt).accel
    z = lifted_recursion(f.A, ((f.P1 + f.P2) @ Ec)[:, 0], (-f.P2 @ Ec)[:, 0], w)
    absolute = -(omega ** 2 * z[:, 0] + 2 * zeta * omega * z[:, 1])
    return np.max(np.abs(absolute)), np.max(np.abs(z[:, 0]))


@pytest.mark.parametrize("S", [0.5, 0.25, 2.0])
def test_sdof_similitude(S):
    # A model with frequencies × 1/S under the record compressed by S, sampled
    # at S·Δt, has the same accelerations and S² the displacements.
    rec = load_record()
    omega, zeta, dt = 2 * np.pi * 2.77, 0.0035, 0.01
    acc, disp = _sdof_peaks(omega, zeta, rec, dt)
    acc_s, disp_s = _sdof_peaks(omega / S, zeta, scale_time(rec, S), S * dt)
    assert acc_s == pytest.approx(acc, rel=1e-9)
    assert disp_s == pytest.approx(S ** 2 * disp, rel=1e-9)


def test_frame_similitude_through_simulate():
    # The same law for the bare five-storey frame, through the public API:
    # K_s / S², C_s / S scale every frequency by 1/S and keep the damping ratios.
    S, dt = 0.5, 0.01
    model = cd.HPAMDModel()
    scaled = cd.HPAMDModel(structure=(model.Ms, model.Cs / S, model.Ks / S ** 2))
    rec = load_record()
    ref = cd.peak_metrics(cd.simulate(None, rec, model=model, dt=dt))
    sim = cd.peak_metrics(cd.simulate(None, rec, model=scaled, dt=S * dt, time_scale=S))
    acc, disp = "roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m"
    assert sim[acc] == pytest.approx(ref[acc], rel=1e-9)
    assert sim[disp] == pytest.approx(S ** 2 * ref[disp], rel=1e-9)


@pytest.mark.parametrize("bad", BAD_SCALES + ["fast", None])
def test_bad_time_scales_are_refused_by_the_api(bad):
    rec = load_record()
    with pytest.raises(ValueError, match="time_scale"):
        scale_time(rec, bad)
    with pytest.raises(ValueError, match="time_scale"):
        load_record(time_scale=bad)
    with pytest.raises(ValueError, match="time_scale"):
        GroundMotion("x", 0.01, np.zeros(3), time_scale=bad)


def test_bad_time_scale_refused_by_simulate():
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    with pytest.raises(ValueError, match="time_scale must be positive"):
        cd.simulate(design, load_record(), time_scale=-1.0)


@pytest.mark.parametrize("command", [["simulate"], ["reproduce", "--out", "never-written"],
                                     ["cosim", "--host", "fmpy"]])
@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf"])
def test_bad_time_scales_are_refused_by_the_cli(command, bad, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*command, "--time-scale", bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpamd: error: argument --time-scale: must be")
    assert not (tmp_path / "never-written").exists()


@pytest.mark.parametrize("value, fragment", [
    ("0", "time_scale: must be positive"),
    ("-0.5", "time_scale: must be positive"),
    ("nan", "time_scale: must be finite"),
    ("'fast'", "time_scale: must be a number"),
])
def test_bad_time_scale_in_a_study_file_names_the_key_and_line(tmp_path, value, fragment):
    path = tmp_path / "study.toml"
    path.write_text('[study]\nname = "s"\n\n[grid]\nr_paper = [6e-7]\nalpha = [4]\n\n'
                    f'[[records]]\nkind = "elcentro"\ntime_scale = {value}\n', encoding="utf-8")
    problems = validate_study(path)
    assert any(fragment in p and ":10:" in p for p in problems), problems
