"""Shear buildings, classical and Rayleigh damping against closed forms and eigen-analysis."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from control_design.building import (
    AMDSpec,
    Building,
    classical_damping,
    rayleigh_coefficients,
    rayleigh_damping,
    shear_stiffness,
    undamped_modes,
)

# A 2-DOF shear building, roof first: roof mass, first-floor mass (kg), the
# roof storey's spring, the ground storey's spring (N/m).
M_ROOF, M_FIRST = 3.0e4, 4.5e4
K_ROOF, K_GROUND = 2.0e7, 3.5e7


def damped_ratios(M, C, K) -> tuple[np.ndarray, np.ndarray]:
    """(|λ|, ζ = -Re λ / |λ|) of the damped system's state matrix, lowest |λ| first."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return np.abs(lam), -lam.real / np.abs(lam)


def five_storey():
    M = np.diag([2.0e4, 2.5e4, 2.5e4, 2.5e4, 3.0e4])
    K = shear_stiffness([1.5e7, 2.5e7, 3.0e7, 3.5e7, 4.0e7])
    return M, K


def test_two_storey_shear_stiffness_in_closed_form():
    K = shear_stiffness([K_ROOF, K_GROUND])
    expected = np.array([[K_ROOF, -K_ROOF], [-K_ROOF, K_ROOF + K_GROUND]])
    assert np.array_equal(K, expected)


def test_two_storey_frequencies_in_closed_form():
    # det(K - ω² M) = 0: m_r m_1 ω⁴ - (k_r m_1 + (k_r + k_g) m_r) ω² + k_r k_g = 0.
    a = M_ROOF * M_FIRST
    b = -(K_ROOF * M_FIRST + (K_ROOF + K_GROUND) * M_ROOF)
    c = K_ROOF * K_GROUND
    disc = np.sqrt(b * b - 4 * a * c)
    expected = np.sqrt(np.array([(-b - disc) / (2 * a), (-b + disc) / (2 * a)]))
    omega, shapes = undamped_modes(np.diag([M_ROOF, M_FIRST]), shear_stiffness([K_ROOF, K_GROUND]))
    np.testing.assert_allclose(omega, expected, rtol=1e-12)
    # Mass-normalised: Φᵀ M Φ = I.
    np.testing.assert_allclose(shapes.T @ np.diag([M_ROOF, M_FIRST]) @ shapes, np.eye(2),
                               atol=1e-12)


def test_shear_stiffness_of_one_storey_and_bad_springs():
    assert np.array_equal(shear_stiffness([5.0]), [[5.0]])
    with pytest.raises(ValueError, match="storey_stiffness must be positive"):
        shear_stiffness([1.0, 0.0])


@pytest.mark.parametrize("ratios", [[0.02, 0.02, 0.02, 0.02, 0.02],
                                    [0.0035, 0.0073, 0.018, 0.05, 0.05],
                                    [0.0, 0.3, 0.01, 0.6, 0.05]])
def test_classical_damping_reproduces_its_ratios(ratios):
    M, K = five_storey()
    C = classical_damping(M, K, ratios)
    assert np.array_equal(C, C.T)
    omega, zeta = damped_ratios(M, C, K)
    np.testing.assert_allclose(zeta, ratios, atol=1e-10)
    # Classical damping keeps the undamped modes: |λ| is the undamped ω.
    w2 = scipy.linalg.eigvalsh(K, M)
    np.testing.assert_allclose(omega, np.sqrt(w2), rtol=1e-10)


def test_classical_damping_refuses_bad_ratios():
    M, K = five_storey()
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\)"):
        classical_damping(M, K, [0.02, 0.02, 1.0, 0.02, 0.02])
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\)"):
        classical_damping(M, K, [0.02, -0.01, 0.02, 0.02, 0.02])
    with pytest.raises(ValueError, match="must hold 5 ratios"):
        classical_damping(M, K, [0.02, 0.02])


@pytest.mark.parametrize(("modes", "ratios"), [((1, 2), (0.02, 0.02)),
                                               ((1, 4), (0.02, 0.05)),
                                               ((3, 1), (0.04, 0.01))])
def test_rayleigh_damping_gives_its_ratios_at_its_modes(modes, ratios):
    M, K = five_storey()
    C = rayleigh_damping(M, K, modes, ratios)
    _, zeta = damped_ratios(M, C, K)
    for mode, ratio in zip(modes, ratios, strict=True):
        assert zeta[mode - 1] == pytest.approx(ratio, abs=1e-10)


def test_rayleigh_coefficients_in_closed_form():
    # Equal ratios ζ at ω_i, ω_j: a0 = 2 ζ ω_i ω_j / (ω_i + ω_j), a1 = 2 ζ / (ω_i + ω_j).
    M, K = five_storey()
    w = np.sqrt(scipy.linalg.eigvalsh(K, M))
    zeta = 0.03
    a0, a1 = rayleigh_coefficients(M, K, (1, 3), (zeta, zeta))
    assert a0 == pytest.approx(2 * zeta * w[0] * w[2] / (w[0] + w[2]), rel=1e-12)
    assert a1 == pytest.approx(2 * zeta / (w[0] + w[2]), rel=1e-12)


def test_rayleigh_damping_refuses_a_negative_mode_ratio():
    M, K = five_storey()
    # Far more damping at mode 1 than mode 2: a1 < 0, and mode 5 goes negative.
    with pytest.raises(ValueError, match=r"gives mode 5 the ratio -"):
        rayleigh_damping(M, K, (1, 2), (0.5, 0.01))
    with pytest.raises(ValueError, match="two different modes in 1..5"):
        rayleigh_damping(M, K, (1, 1), (0.02, 0.02))
    with pytest.raises(ValueError, match="two different modes in 1..5"):
        rayleigh_damping(M, K, (1, 6), (0.02, 0.02))


def test_building_holds_its_matrices_and_amds():
    M, K = five_storey()
    C = classical_damping(M, K, [0.02] * 5)
    b = Building(mass=M, damping=C, stiffness=K, amds=(AMDSpec(floor=2),))
    assert b.n_floors == 5
    m, c, k = b.matrices()
    assert np.array_equal(m, M) and np.array_equal(c, C) and np.array_equal(k, K)
    m[0, 0] = -1.0  # a copy: the building is unchanged
    assert b.mass[0, 0] == M[0, 0]
