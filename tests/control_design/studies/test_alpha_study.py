"""The α study: the momentum coupling as an ideal transmission, and the study's bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

import control_design as cd
from control_design.actuator import MTS244
from control_design.metrics import peak_metrics, reductions
from control_design.records import load_record, resample
from control_design.studies.alpha import alpha_study


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


@pytest.mark.parametrize("alpha", [2.0, 4.0, 8.0])
def test_momentum_coupling_is_the_alpha1_design_scaled(elcentro, alpha):
    # B = [-1/α; L/α]: the structure and the mass see f = u/α, and
    # u² R = f² (α² R), so α at R_1/α² is α = 1 at R_1 with u = α f: the same
    # motion, the gain and the force α times larger.
    r1 = 1e-5
    one = cd.design_controller(cd.HPAMDModel(alpha=1.0, coupling="momentum"), r_paper=r1)
    many = cd.design_controller(cd.HPAMDModel(alpha=alpha, coupling="momentum"),
                                r_paper=r1 / alpha**2)
    np.testing.assert_allclose(many.gain, alpha * one.gain, rtol=1e-8)
    a, b = cd.simulate(one, elcentro), cd.simulate(many, elcentro)
    assert np.abs(a.state_history - b.state_history).max() <= 1e-7 * np.abs(a.state_history).max()
    assert np.abs(b.force - alpha * a.force).max() <= 1e-7 * np.abs(b.force).max()


@pytest.fixture(scope="module")
def small_study(elcentro):
    return alpha_study(elcentro, MTS244, alphas=(1, 2, 4), r1_grid=[1e-4, 1e-5, 1e-6])


def test_study_rows_and_best(small_study, elcentro):
    study = small_study
    assert len(study.rows) == 2 * 3 * 3
    bare = peak_metrics(cd.simulate(None, elcentro, model=cd.HPAMDModel()))
    # Rows inside every limit: a linear response (the plain engine) that
    # respects the limits and gives the row's reductions.
    inside = [r for r in study.rows if r["within_limits"]]
    assert inside
    for row in inside[:4]:
        d = cd.design_controller(cd.HPAMDModel(alpha=row["alpha"], coupling=row["coupling"]),
                                 r_paper=row["r_paper"])
        resp = cd.simulate(d, elcentro)
        m = peak_metrics(resp)
        assert m["actuator_force_peak_n"] <= MTS244.force_n
        assert m["actuator_stroke_peak_m"] <= MTS244.stroke_m
        assert np.abs(resp.amd_relative_velocity).max() / row["alpha"] <= MTS244.velocity_m_s
        red = reductions(m, bare)
        for key in ("roof_absolute_acceleration_peak_m_s2", "sri"):
            assert row[f"reduction_{key}"] == pytest.approx(red[key], rel=1e-9)


def test_couplings_coincide_at_alpha1_and_momentum_is_flat(small_study):
    # At α = 1 the two couplings are one model.  With the momentum coupling
    # and no limit binding, α = 2 and 4 on the R_1/α² grid are the α = 1
    # designs, so their best reductions are equal wherever the best design
    # touches no limit.
    study = small_study
    for key in study.best["paper"]:
        assert study.best["paper"][key][0] == pytest.approx(study.best["momentum"][key][0],
                                                            rel=1e-12)
    mom = [r for r in study.rows if r["coupling"] == "momentum"]
    compared = 0
    for r1_index in range(3):
        same = [r for r in mom if np.isclose(r["r_paper"] * r["alpha"] ** 2,
                                             [1e-4, 1e-5, 1e-6][r1_index], rtol=1e-12)]
        free = [r for r in same if r["within_limits"] and r["alpha"] > 1]
        if len(free) == 2:
            assert free[0]["reduction_sri"] == pytest.approx(free[1]["reduction_sri"],
                                                             rel=1e-7)
            compared += 1
    assert compared >= 1
