"""LQR and TMD baselines against closed forms and python-control."""

import control
import numpy as np
import pytest
import scipy.linalg

from control_design import HPAMDModel, closed_loop_modes, zoh_closed_loop, zoh_matrices
from control_design.baselines import den_hartog, den_hartog_tmd, lqr_design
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
