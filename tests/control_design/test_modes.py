"""Closed loops (eqs. 19-22) and modal identification."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from helpers import match_poles

from control_design import (
    EVALUATIONS,
    HPAMDModel,
    closed_loop_matrix,
    closed_loop_modes,
    design_controller,
    foh_closed_loop,
    foh_matrices,
    modal_analysis,
)
from control_design.loops import _feedback_closed_loop


@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("feedback", ["output", "state"])
@pytest.mark.parametrize("alpha", [1, 2, 4])
def test_against_python_control_interconnection(alpha, feedback, evaluation):
    # 1e-9 on poles: our A_u / A_z / A_c + B_c G D against
    # control.sample_system + control.feedback (an independent realisation).
    r = {1: 1e-5, 2: 1e-6, 4: 6e-7}[alpha]
    for coupling in ("paper", "momentum"):
        d = design_controller(HPAMDModel(alpha=alpha, coupling=coupling), r_paper=r,
                              feedback=feedback)
        ours = np.linalg.eigvals(closed_loop_matrix(d, evaluation))
        ref = _feedback_closed_loop(d, evaluation).poles()
        assert match_poles(ours, ref) <= 1e-9


def test_eq19_matrices_against_direct_recursion(paper_designs):
    # Eq. (19) against eq. (3) + eq. (12) solved step by step: at each step
    # u[k] solves u = G D (A z[k-1] + B1 u + B0 u[k-1] + Φ E_c w[k] + ...).
    d = paper_designs[4]
    m, f = d.model, d.foh
    Au, E1, E0 = foh_closed_loop(d)
    B1, B0 = f.input_matrices(m.Bc)
    W1, W0 = f.input_matrices(m.Ec)
    rng = np.random.default_rng(0)
    w = rng.normal(size=50)
    z_a = z_b = np.zeros(12)
    u_prev = 0.0
    GD = d.state_gain[0]
    for k in range(1, 50):
        z_a = Au @ z_a + E1[:, 0] * w[k] + E0[:, 0] * w[k - 1]
        s = f.A @ z_b + B0[:, 0] * u_prev + W1[:, 0] * w[k] + W0[:, 0] * w[k - 1]
        u = GD @ s / (1 - GD @ B1[:, 0])  # scalar implicit equation
        z_b = s + B1[:, 0] * u
        u_prev = u
    np.testing.assert_allclose(z_a, z_b, rtol=1e-10, atol=1e-12 * np.max(np.abs(z_b)))


def test_sampled_evaluations_tend_to_continuous():
    # The same gain, re-evaluated with a tiny Δt, approaches the continuous loop.
    d = design_controller(HPAMDModel(alpha=4), r_paper=6e-7)
    cont = closed_loop_modes(d, "continuous")
    small = 1e-5
    d_small = dataclasses.replace(d, dt=small, foh=foh_matrices(d.model.Ac, small))
    for ev in ("foh", "zoh"):
        modal = closed_loop_modes(d_small, ev)
        np.testing.assert_allclose(modal.frequencies_hz, cont.frequencies_hz, rtol=2e-3)
        np.testing.assert_allclose(modal.damping_ratios, cont.damping_ratios, atol=2e-3)


def test_rigid_body_pole_reported_apart(paper_designs):
    for d in paper_designs.values():
        for ev in EVALUATIONS:
            modal = closed_loop_modes(d, ev)
            assert len(modal.modes) == 5
            assert len(modal.rigid_body) == 1
            assert len(modal.extra) == 1  # the AMD velocity's real pole
            assert modal.stable


def _diagonal_system(freqs, zetas, amd_c=50.0, ma=400.0):
    # 6 uncoupled DOFs: an AMD with a damper and no spring, 5 oscillators.
    masses = np.array([ma, 800, 820, 830, 840, 850.0])
    w = 2 * np.pi * np.asarray(freqs)
    k = np.concatenate([[0.0], masses[1:] * w**2])
    c = np.concatenate([[amd_c], 2 * np.asarray(zetas) * masses[1:] * w])
    Ac = np.block([[np.zeros((6, 6)), np.eye(6)],
                   [-np.diag(k / masses), -np.diag(c / masses)]])
    return Ac, masses


def test_modal_identification_closed_form():
    freqs, zetas = [1.5, 7.9, 16.4, 20.2, 26.9], [0.28, 0.21, 0.13, 0.06, 0.06]
    Ac, masses = _diagonal_system(freqs, zetas)
    for dt in (None, 0.01):
        A = Ac if dt is None else scipy.linalg.expm(Ac * dt)
        modal = modal_analysis(A, dt, masses)
        np.testing.assert_allclose(modal.frequencies_hz, freqs, rtol=1e-10)
        np.testing.assert_allclose(modal.damping_ratios, zetas, rtol=1e-10)
        assert len(modal.rigid_body) == 1
        assert len(modal.extra) == 1
        assert modal.extra[0].s.real == pytest.approx(-50.0 / 400.0, rel=1e-9)


def test_negative_real_pole_is_not_a_mode():
    # A real z < 0 has Im(ln z) = π/Δt; it must not displace a structural pair.
    freqs, zetas = [1.5, 7.9, 16.4, 20.2, 26.9], [0.28, 0.21, 0.13, 0.06, 0.06]
    Ac, masses = _diagonal_system(freqs, zetas)
    A = scipy.linalg.expm(Ac * 0.01)
    A[6, :] = 0.0
    A[6, 6] = -0.3
    modal = modal_analysis(A, 0.01, masses)
    np.testing.assert_allclose(modal.frequencies_hz, freqs, rtol=1e-10)
    assert [abs(m.z) for m in modal.extra] == [pytest.approx(0.3)]


def test_aliasing_above_nyquist_is_visible():
    # At Δt = 0.02 s the 27.02 Hz mode is above the 25 Hz Nyquist frequency
    # and its pole s = σ + iω appears at σ + i(ω - 2π/Δt), about 23 Hz,
    # which is how the Δt study shows it.
    freqs, zetas = [2.77, 9.75, 17.82, 20.55, 27.02], [0.0035, 0.0073, 0.018, 0.05, 0.05]
    Ac, masses = _diagonal_system(freqs, zetas)
    modal = modal_analysis(scipy.linalg.expm(Ac * 0.02), 0.02, masses)
    w = 2 * np.pi * 27.02
    sigma, w_alias = -0.05 * w, w * np.sqrt(1 - 0.05**2) - 2 * np.pi / 0.02
    assert modal.frequencies_hz[4] == pytest.approx(np.hypot(sigma, w_alias) / (2 * np.pi),
                                                    rel=1e-9)


def test_unstable_loop_reported():
    d = design_controller(HPAMDModel(alpha=4), r_paper=6e-7)
    bad = dataclasses.replace(d, gain=-d.gain)  # positive velocity feedback
    modal = closed_loop_modes(bad, "zoh")
    assert not modal.stable
    assert modal.spectral_radius > 1.0
    assert modal.as_dict()["stable"] is False


def test_pole_classifier_pairs_real_and_rigid():
    from control_design.modes import classify_poles, rigid_body_poles

    # Built by hand: a pair, a positive and a negative real pole, the rigid
    # pole, and a pole with |z| = 2 whose imaginary part is round-off relative
    # to |z| (1.5e-9 / 2 < 1e-9) and so real.
    poles = np.array([0.5 + 0.5j, 0.5 - 0.5j, 0.9, -0.3, 1.0 + 1e-12, 2.0 + 1.5e-9j])
    rigid = rigid_body_poles(poles, dt=0.01)
    assert rigid.tolist() == [False, False, False, False, True, False]
    upper, real = classify_poles(poles, exclude=rigid)
    assert upper == [0] and real == [2, 3, 5]
    assert rigid_body_poles(np.array([1e-10, -2.0]), dt=None).tolist() == [True, False]


def test_pole_frequency_damping_closed_form():
    from control_design.modes import pole_frequency_damping

    # z = exp(s Δt) with s = -ζω + iω√(1-ζ²): the frequency is ω/2π, the damping ζ.
    dt, f, zeta = 0.01, np.array([1.53, 4.2]), np.array([0.281, 0.05])
    w = 2 * np.pi * f
    z = np.exp((-zeta * w + 1j * w * np.sqrt(1 - zeta**2)) * dt)
    freq, damp = pole_frequency_damping(z, dt)
    np.testing.assert_allclose(freq, f, rtol=1e-12)
    np.testing.assert_allclose(damp, zeta, rtol=1e-12)


def test_locus_poles_equal_one_eigvals_call_each():
    # Exact: each κ's eigenvalues from the batched, kept computation equal a
    # call of np.linalg.eigvals on that κ's matrix alone; κ = 1 gives the
    # final poles passed in.
    from control_design.poles import _LocusPoles

    rng = np.random.default_rng(3)
    phi, gamma, gain = rng.normal(size=(13, 13)), rng.normal(size=(13, 1)), rng.normal(size=(1, 13))

    def path(kappa):
        return phi + gamma @ (kappa * gain)

    final = np.linalg.eig(path(1.0))[0]
    locus = _LocusPoles(path, final)
    for target, start, width in [(1 / 32, 0.0, 1 / 32), (1 / 64, 0.0, 1 / 32),
                                 (3 / 64, 1 / 64, 1 / 32), (1 / 32, 1 / 64, 1 / 64),
                                 (0.9, 0.8, 0.1), (1.0, 0.9, 0.1)]:
        expected = final if target == 1.0 else np.linalg.eigvals(path(target))
        assert np.array_equal(locus(target, start, width), expected)


def _plain_track(path, final_poles, masses, structural, n_modes=5, max_halvings=12):
    # The root locus with the plain step control: one eigvals call per κ, and
    # every pair of poles bounds the step (not only the followed ones).
    from scipy.optimize import linear_sum_assignment

    from control_design.modes import classify_poles, structural_shares

    poles0, vec0 = np.linalg.eig(path(0.0))
    share0 = structural_shares(vec0, np.asarray(masses, float), structural)
    upper0, _ = classify_poles(poles0, np.zeros(len(poles0), bool))
    labels = np.full(len(poles0), -1)
    for k, i in enumerate(sorted(upper0, key=lambda i: -share0[i])[:n_modes]):
        labels[i] = k
        labels[int(np.argmin(np.abs(poles0 - np.conj(poles0[i]))))] = k
    current, kappa, step = poles0, 0.0, 1.0 / 32
    while kappa < 1.0:
        target = min(1.0, kappa + step)
        new = final_poles if target == 1.0 else np.linalg.eigvals(path(target))
        cost = np.abs(current[:, None] - new[None, :])
        rows, cols = linear_sum_assignment(cost)
        gaps = np.abs(new[:, None] - new[None, :])
        gaps = gaps[gaps > 1e-9]
        if gaps.size and cost[rows, cols].max() > gaps.min() / 3 \
                and step > 2.0 ** -max_halvings:
            step /= 2
            continue
        new_labels = np.full(len(new), -1)
        new_labels[cols] = labels[rows]
        labels, current, kappa = new_labels, new, target
        step = min(2 * step, 1.0 / 8)
    return [i for i in range(len(final_poles)) if labels[i] >= 0 and final_poles[i].imag > 0]


def test_track_structural_poles_equals_the_plain_locus():
    # The same poles (indices, exactly) as the continuation whose steps every
    # pair of poles bounds, by the largest move of any pole, and that pairs
    # all poles by an optimal assignment: bounding them only by the pairs with
    # a followed pole, each by its own distance, and taking each followed pole
    # to its nearest new pole, takes fewer steps, not another path through the
    # modes.  Delayed
    # loops of the paper's designs (a command in flight adds a complex pair
    # that meets and leaves the real poles) and of a three-storey frame with
    # two AMDs.
    from control_design.building import AMDSpec
    from control_design.laws import paper_law
    from control_design.loops import delayed_loop
    from control_design.modes import structural_dofs, track_structural_poles

    models = [HPAMDModel(alpha=a) for a in (1.0, 2.0, 4.0)]
    ms = np.diag([3e4, 3e4, 3e4])
    ks = 4e7 * np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]])
    models.append(HPAMDModel(structure=(ms, 2e-3 * ks, ks),
                             amds=(AMDSpec(mass=300.0, floor=1), AMDSpec(mass=300.0, floor=2))))
    checked = 0
    for model in models:
        design = design_controller(model, r_paper=1e-6)
        for fraction in (0.2, 0.5, 0.8):
            loop = delayed_loop(model, design.dt, paper_law(design, fraction * design.dt))
            final = np.linalg.eig(loop.A)[0]

            def path(kappa, loop=loop):
                return loop.Phi + loop.Gamma @ (kappa * loop.K)

            args = (path, final, np.diag(model.M), structural_dofs(model), model.n_floors)
            assert track_structural_poles(*args) == _plain_track(*args)
            checked += 1
    assert checked == 12
