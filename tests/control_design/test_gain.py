"""The gain of eq. (18) and the iteration of section 3.3."""

import numpy as np
import pytest

from control_design import (
    GainConvergenceError,
    HPAMDModel,
    design_controller,
    instantaneous_optimal_gain,
)
from control_design.gain import ReducedEq18, SingleInputEq18, TwoOutputEq18, eq18_update


def _trace_h(G, B1, Q, R, D):
    # tr(H) of eq. (16), written out independently of the iteration.
    T = np.linalg.inv(np.eye(B1.shape[0]) - B1 @ G @ D)
    return float(np.trace(T.T @ (Q + D.T @ G.T @ R @ G @ D) @ T))


@pytest.mark.parametrize("lam", [0.5, 1.0, 10.0])
def test_fixed_point_satisfies_eq18(paper_designs, lam):
    for design in paper_designs.values():
        m = design.model
        R = np.array([[design.r]])
        tol = 1e-10
        G, _, _ = instantaneous_optimal_gain(design.B1, m.Q, R, design.D, lam=lam, tol=tol)
        # Literal eq. (18), with explicit n x n inverses, at the returned G.
        # At convergence |Ḡ - G| = (1+λ)/λ |ΔG| ≤ (1+λ)/λ ε, plus one more
        # step of a contraction: bound ((1+λ)/λ + 2) ε.
        resid = np.max(np.abs(eq18_update(G, design.B1, m.Q, R, design.D) - G))
        assert resid <= ((1 + lam) / lam + 2) * tol * np.max(np.abs(G))


def test_gain_is_stationary_point_of_trace_h(paper_designs):
    # Eq. (17): the gain minimises tr(H).  Central differences of tr(H)
    # (independent of eq. 18) vanish and every perturbation increases it.
    d = paper_designs[4]
    m, R = d.model, np.array([[d.r]])
    G = instantaneous_optimal_gain(d.B1, m.Q, R, d.D, tol=1e-13)[0]
    f0 = _trace_h(G, d.B1, m.Q, R, d.D)
    for j in range(G.shape[1]):
        h = 1e-4 * abs(G[0, j])
        e = np.zeros_like(G)
        e[0, j] = h
        fp, fm = _trace_h(G + e, d.B1, m.Q, R, d.D), _trace_h(G - e, d.B1, m.Q, R, d.D)
        assert fp > f0 and fm > f0
        # relative slope |df/dG_j|·|G_j|/f0 against the curvature scale
        slope = abs(fp - fm) / (2 * h) * abs(G[0, j]) / f0
        curv = (fp + fm - 2 * f0) / h**2 * G[0, j] ** 2 / f0
        assert slope <= 1e-6 * curv


@pytest.mark.parametrize("alpha", [1, 2, 4])
def test_state_feedback_closed_form(alpha):
    # With D = I eq. (18) has the fixed point G = -R^-1 B1ᵀ Q (the classical
    # instantaneous optimal law), derived by hand via the push-through identity.
    d = design_controller(HPAMDModel(alpha=alpha), r_paper=1e-6, feedback="state", tol=1e-12)
    expect = -(d.B1.T @ d.model.Q) / d.r
    np.testing.assert_allclose(d.gain, expect, rtol=1e-9, atol=1e-9 * np.max(np.abs(expect)))
    assert d.D.shape == (12, 12)
    np.testing.assert_array_equal(d.D, np.eye(12))


def test_output_and_state_feedback_same_case():
    # Output feedback on all 12 states is state feedback.
    m = HPAMDModel(alpha=4)
    full = design_controller(m, r_paper=6e-7, outputs=m.state_names, tol=1e-12)
    state = design_controller(m, r_paper=6e-7, feedback="state", tol=1e-12)
    np.testing.assert_allclose(full.gain, state.gain, rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(state.gain)))
    # The velocity-output gain is not the state gain restricted to velocities.
    out = design_controller(m, r_paper=6e-7)
    restricted = state.gain[0, [m.state_index("roof_velocity"), m.state_index("amd_velocity")]]
    assert np.max(np.abs(out.gain[0] - restricted)) > 1e-3 * np.max(np.abs(restricted))


def test_fast_updates_equal_literal_eq18():
    m = HPAMDModel(alpha=2)
    d = design_controller(m, r_paper=1e-6)
    rng = np.random.default_rng(1)
    for D in (d.D, m.selection_matrix(["roof_displacement", "roof_velocity",
                                             "amd_velocity", "floor_3_velocity"])):
        G = rng.normal(scale=1e4, size=(1, D.shape[0]))
        R = np.array([[d.r]])
        lit = eq18_update(G, d.B1, m.Q, R, D)
        np.testing.assert_allclose(ReducedEq18(d.B1, m.Q, R, D)(G), lit, rtol=1e-9,
                                   atol=1e-9 * np.max(np.abs(lit)))
        floats = SingleInputEq18(d.B1, m.Q, R, D)(G[0].tolist())
        np.testing.assert_allclose(floats, lit[0], rtol=1e-9, atol=1e-9 * np.max(np.abs(lit)))


def test_two_output_update_is_the_general_update_bit_for_bit():
    # Exact: the unrolled r = 2 path does the general path's operations in
    # its order, so every update and every iterate are the same floats (the
    # first iterate starts from zeros, where signed zeros could differ).
    from control_design.gain import _iterate_floats

    rng = np.random.default_rng(7)
    checked = 0
    for alpha in (1.0, 2.0, 4.0, 8.0):
        m = HPAMDModel(alpha=alpha)
        for r_paper in (1e-7, 1e-6, 1e-4):
            d = design_controller(m, r_paper=r_paper)
            R = np.array([[d.r]])
            general, unrolled = SingleInputEq18(d.B1, m.Q, R, d.D), TwoOutputEq18(d.B1, m.Q, R, d.D)
            for g in ([0.0, 0.0], [-0.0, 0.0], *rng.normal(scale=1e4, size=(20, 2)).tolist()):
                assert unrolled(list(g)) == general(list(g))
            for lam in (0.5, 1.0, 3.0):
                a = _iterate_floats(general, 2, lam, 1e-12, 10_000)
                b = _iterate_floats(unrolled, 2, lam, 1e-12, 10_000)
                assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]
                checked += 1
    assert checked == 36


def test_step_factor_changes_speed_not_result():
    m = HPAMDModel(alpha=4)
    a = design_controller(m, r_paper=6e-7, lam=0.5, tol=1e-12)
    b = design_controller(m, r_paper=6e-7, lam=5.0, tol=1e-12)
    assert a.iterations > b.iterations
    np.testing.assert_allclose(a.gain, b.gain, rtol=1e-9)


def test_non_convergence_raises_with_count_and_change():
    m = HPAMDModel(alpha=4)
    with pytest.raises(GainConvergenceError) as info:
        design_controller(m, r_paper=6e-7, max_iter=5)
    err = info.value
    assert err.iterations == 5
    assert err.last_change > 1e-10
    assert "5 iterations" in str(err) and "last relative change" in str(err)


def test_r_units_paper_and_si_agree():
    m = HPAMDModel(alpha=4)
    a = design_controller(m, r_paper=6e-7)
    b = design_controller(m, r=6e-7 / 9.80665)
    np.testing.assert_array_equal(a.gain, b.gain)


def test_a_kept_design_is_the_design_made_anew():
    # Exact: design_controller keeps the designs it made (by the model's
    # matrices, the outputs, R and the options); asked again on an equal model
    # built anew, it returns the same gain as the iteration run on that model,
    # on the caller's model, as arrays of its own.
    from control_design.discretize import foh_matrices
    from control_design.gain import _DESIGNS

    first = design_controller(HPAMDModel(alpha=2.0), r_paper=1e-6)
    assert _DESIGNS  # kept
    model = HPAMDModel(alpha=2.0)
    again = design_controller(model, r_paper=1e-6)
    fohm = foh_matrices(model.Ac, 0.01)
    B1, _ = fohm.input_matrices(model.Bc)
    G, iterations, change = instantaneous_optimal_gain(B1, model.Q, np.array([[again.r]]),
                                                       again.D)
    assert np.array_equal(again.gain, G) and again.iterations == iterations
    assert again.last_change == change
    assert np.array_equal(again.foh.Phi, fohm.Phi) and np.array_equal(again.foh.P1, fohm.P1)
    assert again.model is model and first.model is not model
    again.gain[0, 0] = 0.0  # the caller's copy: the kept design does not change
    assert design_controller(HPAMDModel(alpha=2.0), r_paper=1e-6).gain[0, 0] == G[0, 0]
    # Anything that defines the design is in the key: another R, Δt or coupling
    # is designed anew (gains differ).
    for other in (design_controller(model, r_paper=2e-6),
                  design_controller(model, r_paper=1e-6, dt=0.005),
                  design_controller(HPAMDModel(alpha=2.0, coupling="momentum"), r_paper=1e-6)):
        assert not np.array_equal(other.gain, G)
