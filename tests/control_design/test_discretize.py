"""Eq. (3)-(8) against closed forms, the matrix exponential and python-control."""

import control
import numpy as np
import pytest
from helpers import match_poles

from control_design import HPAMDModel, foh_matrices, foh_statespace, zoh_matrices
from control_design.discretize import nested_series_terms


@pytest.mark.parametrize("a", [-3.0, 0.0, 2.5])
@pytest.mark.parametrize("method", ["expm", "series"])
def test_scalar_closed_form(a, method):
    # ẋ = a x: A = e^{aΔt}, P1 = (e^{aΔt} - 1)/a, Φ = (e^{aΔt} - 1 - aΔt)/(a²Δt);
    # a = 0 is the singular case the nested series is built for.
    dt = 0.1
    f = foh_matrices([[a]], dt, method=method)
    if a == 0:
        A, P1, Phi = 1.0, dt, dt / 2
    else:
        e = np.exp(a * dt)
        A, P1, Phi = e, (e - 1) / a, (e - 1 - a * dt) / (a * a * dt)
    assert f.A[0, 0] == pytest.approx(A, rel=1e-13)
    assert f.P1[0, 0] == pytest.approx(P1, rel=1e-13)
    assert f.Phi[0, 0] == pytest.approx(Phi, rel=1e-13)
    assert f.P2[0, 0] == pytest.approx(Phi - P1, rel=1e-12, abs=1e-16)


@pytest.mark.parametrize("dt", [0.001, 0.005, 0.01, 0.02, 0.05])
@pytest.mark.parametrize("alpha", [1, 4])
def test_nested_series_equals_matrix_exponential(dt, alpha):
    # 1e-12, relative to each matrix's largest entry.
    Ac = HPAMDModel(alpha=alpha).Ac  # singular: the AMD has no stiffness
    s, e = foh_matrices(Ac, dt, "series"), foh_matrices(Ac, dt, "expm")
    for name in ("A", "P1", "P2", "Phi"):
        x, y = getattr(s, name), getattr(e, name)
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(y)), name


def test_series_with_few_terms_is_a_truncation():
    # With only 3 terms the series is visibly wrong: the comparison is sharp.
    Ac = HPAMDModel().Ac
    few = foh_matrices(Ac, 0.01, "series", terms=3)
    exact = foh_matrices(Ac, 0.01, "expm")
    assert np.max(np.abs(few.A - exact.A)) > 1e-4
    assert nested_series_terms(Ac, 0.01) >= 20


def _plant(alpha=4):
    m = HPAMDModel(alpha=alpha)
    cy = m.selection_matrix(["roof_velocity", "amd_velocity", "roof_displacement"])
    return m, cy


@pytest.mark.parametrize("dt", [0.005, 0.01])
def test_foh_against_python_control_sample_system(dt):
    # python-control's foh realisation differs from eq. (3); compare poles
    # and frequency responses (relative 1e-9 over 0.1-45 Hz).
    m, cy = _plant()
    ours = foh_statespace(foh_matrices(m.Ac, dt), m.Bc, cy)
    ref = control.sample_system(control.ss(m.Ac, m.Bc, cy, 0), dt, method="foh")
    assert match_poles(ours.poles(), ref.poles()) <= 1e-9
    omega = 2 * np.pi * np.linspace(0.1, 0.45 / dt, 400)
    h1 = control.frequency_response(ours, omega).complex
    h2 = control.frequency_response(ref, omega).complex
    assert np.max(np.abs(h1 - h2)) <= 1e-9 * np.max(np.abs(h2))


def test_zoh_against_python_control_sample_system():
    m, cy = _plant()
    Ad, Bd = zoh_matrices(m.Ac, m.Bc, 0.01)
    ref = control.sample_system(control.ss(m.Ac, m.Bc, cy, 0), 0.01, method="zoh")
    np.testing.assert_allclose(Ad, ref.A, atol=1e-12 * np.max(np.abs(Ad)))
    np.testing.assert_allclose(Bd, ref.B, atol=1e-12 * np.max(np.abs(Bd)))


def test_foh_and_zoh_relation():
    # Γ_zoh = P1 B_c, and e^{A_cΔt} is shared.
    m = HPAMDModel()
    f = foh_matrices(m.Ac, 0.01)
    Ad, Bd = zoh_matrices(m.Ac, m.Bc, 0.01)
    np.testing.assert_allclose(f.A, Ad, rtol=0, atol=1e-13 * np.max(np.abs(Ad)))
    np.testing.assert_allclose(f.P1 @ m.Bc, Bd, rtol=0, atol=1e-13 * np.max(np.abs(Bd)))
