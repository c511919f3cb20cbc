"""The time-scale evidence: the roof acceleration between samples, the fits, the SRI bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

import control_design as cd
from control_design.constants import TABLE_II
from control_design.metrics import structural_response_index
from control_design.modes import uncontrolled_modes
from control_design.records import load_record
from control_design.response import prepare_record
from control_design.studies.sri_account import modal_frame, sri_variants
from control_design.studies.table2 import dt_study
from control_design.studies.table2_readings import design_with_b1, table2_readings
from control_design.studies.time_scale import (
    QUANTITIES,
    best_pga_factor,
    intersample_roof_accel,
    paper_quantities,
)


@pytest.fixture(scope="module")
def fast_record():
    return prepare_record(load_record(), 0.01, time_scale=0.5)


@pytest.fixture(scope="module")
def alpha4(fast_record):
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    return cd.simulate(design, fast_record)


def test_intersample_acceleration_of_the_bare_frame_equals_a_1ms_simulation(fast_record):
    # Without control nothing is held: the 1 ms grid must equal the bare frame
    # simulated directly at Δt = 1 ms (the record is piecewise linear, so its
    # interpolation to 1 ms is exact).
    model = cd.HPAMDModel()
    bare = cd.simulate(None, fast_record, model=model, dt=0.01)
    fine = intersample_roof_accel(bare, 10)
    direct = cd.simulate(None, fast_record, model=model, dt=0.001).roof_abs_accel
    assert fine.shape == direct.shape
    assert np.max(np.abs(fine - direct)) <= 1e-8 * np.max(np.abs(direct))


def test_intersample_acceleration_matches_an_ode_solver(alpha4):
    # Independent: integrate ż = A_c z + B_c u_k + E_c w(t) over the first
    # 0.5 s with an adaptive solver, the command held and the record linear.
    resp, m = alpha4, alpha4.model
    fine = intersample_roof_accel(resp, 10)
    cy, dy = m.output_matrices()
    row = m.output_names.index(m.roof_acceleration_name)
    z = np.zeros(m.Ac.shape[0])
    worst = 0.0
    for k in range(50):
        t0, u = resp.time[k], resp.force[k]
        w0, w1 = resp.ground_accel[k], resp.ground_accel[k + 1]

        def rhs(t, z, t0=t0, u=u, w0=w0, w1=w1):
            w = w0 + (w1 - w0) * (t - t0) / resp.dt
            return m.Ac @ z + m.Bc[:, 0] * u + m.Ec[:, 0] * w

        ts = t0 + resp.dt * np.arange(11) / 10
        sol = scipy.integrate.solve_ivp(rhs, (t0, ts[-1]), z, t_eval=ts, rtol=1e-11,
                                        atol=1e-14, method="DOP853")
        w = w0 + (w1 - w0) * np.arange(11) / 10
        acc = sol.y.T @ cy[row] + dy[row, 0] * u + dy[row, 1] * w
        worst = max(worst, np.max(np.abs(acc[:-1] - fine[10 * k:10 * k + 10])))
        z = resp.state_history[k + 1]
    assert worst <= 1e-6 * np.max(np.abs(fine))


def test_intersample_needs_a_held_command(fast_record):
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    with pytest.raises(ValueError, match="zoh"):
        intersample_roof_accel(cd.simulate(design, fast_record, "foh"))


def test_best_pga_factor_minimises_the_log_misfit(fast_record):
    values, _, _ = paper_quantities(fast_record)
    c = best_pga_factor(values)

    def misfit(f):
        total = 0.0
        for key, _, paper, kind in QUANTITIES:
            if kind == "demand":
                power = 2 if key.startswith("power") else 1
                total += math.log(values[key] * f ** power / paper) ** 2
        return total

    assert misfit(c) < misfit(c * 1.01) and misfit(c) < misfit(c / 1.01)


def test_stroke_to_force_ratio_does_not_depend_on_the_pga(fast_record):
    from control_design.records import scale_to_pga
    a, _, _ = paper_quantities(fast_record)
    b, _, _ = paper_quantities(scale_to_pga(fast_record, 0.348))
    assert b["stroke_to_force_cm_per_kgf"] == pytest.approx(a["stroke_to_force_cm_per_kgf"],
                                                            rel=1e-9)
    assert b["power_to_force2_4"] == pytest.approx(a["power_to_force2_4"], rel=1e-9)
    assert b["u_max_kgf_4"] / a["u_max_kgf_4"] == pytest.approx(
        0.348 * cd.STANDARD_GRAVITY / fast_record.pga, rel=1e-9)


def test_modal_frame_keeps_the_modes_it_should():
    bare = cd.HPAMDModel()
    f0, z0 = TABLE_II[None]
    damped = uncontrolled_modes(modal_frame(bare, added_first_mode_damping=0.002))
    assert np.allclose(damped.frequencies_hz, f0, rtol=2e-3)
    assert damped.damping_ratios[0] == pytest.approx(z0[0] + 0.002, abs=2e-5)
    assert np.allclose(damped.damping_ratios[1:], z0[1:], atol=2e-5)
    f1, z1 = TABLE_II[1]
    table = uncontrolled_modes(modal_frame(bare, f1, z1))
    assert np.allclose(table.frequencies_hz, f1, rtol=1e-9)
    assert np.allclose(table.damping_ratios, z1, rtol=1e-9)


def test_the_integral_variant_is_the_metrics_sri(fast_record):
    _, responses, bare = paper_quantities(fast_record)
    variants = sri_variants(responses, bare)
    for a, r in responses.items():
        ours = 1 - structural_response_index(r) / structural_response_index(bare)
        assert variants["integral"][a] == pytest.approx(ours, rel=1e-12)


def test_table2_readings_agree_with_the_sampling_period_study():
    row = table2_readings(dts=(0.01,), fractions=(0.0,), b1_readings=("paper",))[0]
    ref = next(r for r in dt_study(dts=(0.01,)) if r["evaluation"] == "zoh")
    assert row["freq_max_rel"] == pytest.approx(ref["freq_max_rel"], rel=1e-9)
    # Another B1 gives another gain.
    model = cd.HPAMDModel(alpha=4)
    assert not np.allclose(design_with_b1(model, 6e-7, 0.01, "zoh").gain,
                           cd.design_controller(model, r_paper=6e-7).gain, rtol=1e-3)


def test_figure_key_numbers_from_a_reading_equal_them_computed_anew():
    # Exact: handing figure_key_numbers the reading of the same record (the
    # readings study's time scale 0.5) gives the numbers it computes itself.
    from control_design.studies.time_factor import figure_key_numbers
    from control_design.studies.time_scale import readings_study

    scaled = readings_study(time_scale=0.5)[1]
    assert scaled.reading.time_scale == 0.5 and scaled.reading.pga_g is None
    assert figure_key_numbers(0.5, reading=scaled) == figure_key_numbers(0.5)
