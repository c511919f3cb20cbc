"""LQR and TMD baselines against closed forms and python-control."""

import control
import numpy as np
import pytest
import scipy.linalg
from helpers import shear_structure

from control_design import HPAMDModel, closed_loop_modes, zoh_closed_loop, zoh_matrices
from control_design.baselines import den_hartog, den_hartog_tmd, lqr_design
from control_design.building import AMDSpec
from control_design.modes import modal_analysis


def test_lqr_gain_solves_the_riccati_equation():
    # The DARE and the gain formula written out here (the toolbox's own
    # computation is compared with python-control's dlqr in
    # test_deferred_control_import.py); the closed loop's poles below.
    m = HPAMDModel(alpha=4)
    d = lqr_design(m, r_paper=6e-7)
    Ad, Bd = zoh_matrices(m.Ac, m.Bc, d.dt)
    R = np.array([[d.r]])
    P = scipy.linalg.solve_discrete_are(Ad, Bd, m.Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    np.testing.assert_allclose(-d.gain, K, rtol=1e-6, atol=1e-8 * np.abs(K).max())
    # The closed loop is the LQR's: every pole inside the unit circle but the
    # AMD position's (unweighted by Q, it stays at z = 1).
    modal = closed_loop_modes(d, "zoh")
    assert modal.stable and len(modal.rigid_body) == 1
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(zoh_closed_loop(d)[0]))),
                               np.sort(np.abs(np.linalg.eigvals(Ad - Bd @ K))), atol=1e-9)


def test_den_hartog_equal_peaks_on_sdof():
    # Undamped SDOF primary (m = 1, ω = 1) with a Den Hartog TMD: the two
    # peaks of |X/X_st| are equal to sqrt(1 + 2/μ) (Den Hartog's fixed points).
    mu = 0.05
    f, zeta = den_hartog(mu)
    M = np.diag([1.0, mu])
    K = np.array([[1 + mu * f**2, -mu * f**2], [-mu * f**2, mu * f**2]])
    C = 2 * zeta * mu * f * np.array([[1, -1], [-1, 1.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    B = np.vstack([np.zeros((2, 1)), np.linalg.solve(M, [[1.0], [0.0]])])
    sys = control.ss(A, B, [[1.0, 0, 0, 0]], 0)
    w = np.linspace(0.7, 1.3, 20001)
    mag = np.abs(control.frequency_response(sys, w).complex.ravel())
    inner = (mag[1:-1] > mag[:-2]) & (mag[1:-1] > mag[2:])
    peaks = mag[1:-1][inner]
    assert len(peaks) == 2
    # Den Hartog's ζ is the average of two optima, so the peaks are equal to
    # within a few per cent, and both near the fixed-point height.
    assert peaks.max() / peaks.min() == pytest.approx(1.0, abs=0.03)
    assert peaks.mean() == pytest.approx(np.sqrt(1 + 2 / mu), rel=0.03)


def test_tmd_on_frame_damps_first_mode():
    tmd = den_hartog_tmd(400.0)
    assert 0.05 < tmd.mass_ratio < 0.3
    A = tmd.model.Ac
    modal = modal_analysis(A, None, np.diag(tmd.model.M), n_modes=6)
    # The first mode splits into two of nearly equal damping (equal-peak
    # tuning: about ζ_opt/2 each), against 0.35 % without the TMD.
    low = modal.damping_ratios[:2]
    assert low[0] == pytest.approx(low[1], rel=0.1)
    assert np.all((low > 0.35 * tmd.damping_ratio) & (low < 0.65 * tmd.damping_ratio))
    assert len(modal.rigid_body) == 0 and modal.stable


def _policy_fixed_point_error(model, design):
    # A second method: for the gain K, the cost matrix of the closed loop is
    # the Lyapunov solution P = AₖᵀPAₖ + Q + KᵀRK (Aₖ = A - BK); K is the
    # LQR's when it is the fixed point of policy iteration, K = (R + BᵀPB)⁻¹BᵀPA.
    # On the states that something depends on or Q weighs (the stroke of an
    # uncentred AMD stays at z = 1 and would make P unbounded).
    keep = np.any(model.Ac, axis=0) | np.any(model.Q, axis=0)
    Ad, Bd = zoh_matrices(model.Ac, model.Bc, design.dt)
    A, B, Q = Ad[np.ix_(keep, keep)], Bd[keep], model.Q[np.ix_(keep, keep)]
    K = -design.gain[:, keep]
    R = design.r * np.eye(B.shape[1])
    Ak = A - B @ K
    P = scipy.linalg.solve_discrete_lyapunov(Ak.T, Q + K.T @ R @ K)
    fixed = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return np.max(np.abs(fixed - K)) / np.max(np.abs(K)), Ak


@pytest.mark.parametrize("blas_threads", [1, 2])
def test_lqr_over_the_report_grid_whatever_the_blas_threads(blas_threads):
    # The uncentred AMD's stroke makes the full DARE not detectable: scipy
    # refused R = 5.6e-7 with two OpenBLAS threads (AMD EPYC) and accepted it
    # with one.  Solved without that state, every R of the report's grid works.
    from threadpoolctl import threadpool_limits

    from control_design.studies.baselines import LQR_R_GRID

    model = HPAMDModel(alpha=4)
    with threadpool_limits(blas_threads):
        for r_paper in LQR_R_GRID:
            d = lqr_design(model, r_paper=float(r_paper))
            assert d.gain[0, model.state_names.index("amd_displacement")] == 0.0
            error, Ak = _policy_fixed_point_error(model, d)
            assert error <= 1e-7, r_paper
            assert np.max(np.abs(np.linalg.eigvals(Ak))) < 1.0


def test_lqr_with_two_uncentred_amds():
    # Two AMDs without centring springs: two strokes nothing depends on, two
    # poles at z = 1 and a zero gain on each; the rest is the LQR's.
    model = HPAMDModel(structure=shear_structure([2.0e4] * 10, [3.0e7] * 10, damping_ratio=0.02),
                       amds=[AMDSpec(floor=1, mass=2000.0), AMDSpec(floor=6, mass=1500.0,
                                                                     alpha=2.0)])
    d = lqr_design(model, r=1e-7)
    strokes = [model.state_names.index(n) for n in model.state_names
               if n.startswith("amd_displacement")]
    assert len(strokes) == 2 and d.gain.shape == (2, len(model.state_names))
    assert np.all(d.gain[:, strokes] == 0.0)
    error, Ak = _policy_fixed_point_error(model, d)
    assert error <= 1e-7
    assert np.max(np.abs(np.linalg.eigvals(Ak))) < 1.0
    modal = closed_loop_modes(d, "zoh")
    assert modal.stable and len(modal.rigid_body) == 2
