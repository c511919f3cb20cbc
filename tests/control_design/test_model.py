"""The model against Table I, the paper's section 4.1 and conservation laws."""

import control
import numpy as np
import pytest
import scipy.linalg

from control_design import STANDARD_GRAVITY, HPAMDModel, uncontrolled_modes
from control_design.constants import (
    TABLE_I_DAMPING_RATIOS,
    TABLE_I_FREQUENCIES_HZ,
    TABLE_I_MASS_KGF,
    r_paper_to_si,
)

# Table I's mode shapes as printed (rows 5f..1f, columns modes 1..5).
TABLE_I_MODE_SHAPES = np.array([
    [0.574, -0.583, 0.517, -0.244, 0.154],
    [0.561, -0.160, -0.425, 0.544, -0.423],
    [0.481, 0.347, -0.457, -0.300, 0.588],
    [0.324, 0.589, 0.303, -0.363, -0.566],
    [0.141, 0.408, 0.501, 0.650, 0.364],
])


def test_uncontrolled_modes_equal_table_i():
    # Tolerance 0.5 % relative; Table I prints 3-4 digits.
    modal = uncontrolled_modes(HPAMDModel())
    np.testing.assert_allclose(modal.frequencies_hz, TABLE_I_FREQUENCIES_HZ, rtol=5e-3)
    np.testing.assert_allclose(modal.damping_ratios, TABLE_I_DAMPING_RATIOS, rtol=5e-3)


def test_mode_shapes_match_table_i():
    # Independent check of the roof-first ordering and the unit conversion:
    # eigenvectors of (K_s, M_s) against Table I's printed shapes (3 digits).
    m = HPAMDModel()
    _, vecs = scipy.linalg.eigh(m.Ks, m.Ms)
    for j in range(5):
        v = vecs[:, j] / np.linalg.norm(vecs[:, j])
        ref = TABLE_I_MODE_SHAPES[:, j] / np.linalg.norm(TABLE_I_MODE_SHAPES[:, j])
        v = v * np.sign(v @ ref)
        np.testing.assert_allclose(v, ref, atol=2e-3)


def test_si_conversion_and_mass_ratio():
    m = HPAMDModel(mass=400)
    assert m.Ms[0, 0] == pytest.approx(82.02 * 9.80665, rel=1e-12)
    # The paper: 100, 400, 800 kg are 2.5, 10 and 20 % of the structure's weight.
    total = np.trace(TABLE_I_MASS_KGF) * STANDARD_GRAVITY
    for ma, pct in [(100, 2.5), (400, 10), (800, 20)]:
        assert 100 * ma / total == pytest.approx(pct, abs=0.6)
    assert r_paper_to_si(6e-7) == pytest.approx(6e-7 / 9.80665, rel=1e-15)


def test_augmented_matrices_follow_section_4_1():
    ca, ka = 120.0, 3.0e4
    m = HPAMDModel(alpha=2, mass=300, amd_damping=ca, amd_stiffness=ka)
    L = np.zeros((5, 1))
    L[0] = 1
    np.testing.assert_array_equal(m.M, scipy.linalg.block_diag([[300.0]], m.Ms))
    expect_k = np.block([[np.array([[ka]]), -ka * L.T], [-ka * L, m.Ks + ka * L @ L.T]])
    expect_c = np.block([[np.array([[ca]]), -ca * L.T], [-ca * L, m.Cs + ca * L @ L.T]])
    np.testing.assert_array_equal(m.K, expect_k)
    np.testing.assert_array_equal(m.C, expect_c)
    np.testing.assert_array_equal(m.E[:, 0], -np.concatenate([[300.0], np.diag(m.Ms)]))
    np.testing.assert_array_equal(m.B[:, 0], [-0.5, 1, 0, 0, 0, 0])
    assert HPAMDModel(alpha=2, coupling="momentum").B[:, 0].tolist() == [-0.5, 0.5, 0, 0, 0, 0]


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0, 4.0, 7.3])
def test_momentum_coupling_conserves_total_momentum(alpha):
    # A free-floating frame (no stiffness, no damping, no ground): the actuator
    # is internal, so total momentum Σ m_i v_i stays zero for any u(t).
    zero = np.zeros((5, 5))
    ms = HPAMDModel().Ms
    for coupling, rate in [("momentum", 0.0), ("paper", 1.0 - 1.0 / alpha)]:
        m = HPAMDModel(alpha=alpha, coupling=coupling, structure=(ms, zero, zero))
        t = np.linspace(0, 2, 2001)
        u = 1e3 * np.sin(7 * t) + 500 * np.cos(23 * t)
        sys = control.ss(m.Ac, m.Bc, np.eye(12), 0)
        z = control.forced_response(sys, t, u).states
        momentum = np.diag(m.M) @ z[6:, :]
        # d/dt Σ m v = 1ᵀB u: zero for momentum, (1 - 1/α) u for the paper.
        impulse = rate * np.concatenate(
            [[0], np.cumsum((u[1:] + u[:-1]) / 2 * np.diff(t))])
        scale = np.max(np.abs(np.diag(m.M)[:, None] * z[6:, :]))
        assert np.max(np.abs(momentum - impulse)) <= 1e-6 * scale
        assert float(np.sum(m.B)) == pytest.approx(rate, abs=1e-15)


def test_plant_outputs_and_names():
    m = HPAMDModel(alpha=4)
    plant = m.plant()
    assert isinstance(plant, control.StateSpace)
    assert plant.input_labels == ["actuator_force", "ground_acceleration"]
    for name in ["roof_displacement", "roof_velocity", "amd_displacement", "amd_velocity",
                 "roof_absolute_acceleration", "amd_stroke", "actuator_stroke"]:
        assert name in plant.output_labels
    # Roof absolute acceleration = d(v_5)/dt + ẍ_g, against a numerical
    # derivative of the simulated roof velocity (2nd-order differences).
    t = np.linspace(0, 1, 20001)
    inputs = np.vstack([200 * np.sin(9 * t), 0.5 * np.sin(13 * t)])
    resp = control.forced_response(plant, t, inputs)
    out = dict(zip(plant.output_labels, resp.outputs, strict=True))
    acc = np.gradient(out["roof_velocity"], t) + inputs[1]
    inner = slice(10, -10)
    err = np.max(np.abs(acc[inner] - out["roof_absolute_acceleration"][inner]))
    assert err <= 1e-4 * np.max(np.abs(acc))
    np.testing.assert_allclose(out["amd_stroke"],
                               out["amd_displacement"] - out["roof_displacement"], atol=1e-15)
    np.testing.assert_allclose(out["actuator_stroke"], out["amd_stroke"] / 4, atol=1e-15)


def test_ground_acceleration_is_the_inertial_load():
    # A rigid (very stiff) AMD-less response: a constant ground acceleration
    # a_g gives the static displacement K_s x = -M_s 1 a_g.
    m = HPAMDModel(amd_stiffness=1e7)
    sys = control.ss(m.Ac, m.Ec, np.eye(12), 0)
    x_static = -np.linalg.solve(m.K, m.M @ np.ones(6)) * 1.0
    np.testing.assert_allclose(control.dcgain(sys)[:6].ravel(), x_static, rtol=1e-9)
