"""Delayed sampled-data loops and the delay-aware law."""

import control
import numpy as np
import pytest
from helpers import match_poles

from control_design import (
    HPAMDModel,
    closed_loop_modes,
    design_controller,
    zoh_closed_loop,
    zoh_matrices,
)
from control_design.constants import TABLE_I_DAMPING_RATIOS
from control_design.laws import delay_aware_law, delay_split, in_flight_effect, paper_law
from control_design.loops import delayed_loop
from control_design.modes import delayed_modes


def test_delay_split():
    assert delay_split(0.0, 0.01) == (0, 0.0, 0)
    assert delay_split(0.01, 0.01) == (1, 0.0, 1)
    m, frac, L = delay_split(0.0235, 0.01)
    assert (m, L) == (2, 3) and frac == pytest.approx(0.0035, abs=1e-15)
    with pytest.raises(ValueError, match="delay must be non-negative"):
        delay_split(-1e-3, 0.01)


def test_zero_delay_is_the_core_loop_and_gain(paper_designs):
    # τ = 0: the same criterion and the same gain as the core (eq. 18), and
    # the loop is the core's zoh evaluation.
    for d in paper_designs.values():
        law = delay_aware_law(d, 0.0)
        np.testing.assert_array_equal(law.output_gain, d.gain)
        assert law.command_gains.size == 0
        loop = delayed_loop(d.model, d.dt, law)
        Az, F1, F0 = zoh_closed_loop(d)
        np.testing.assert_allclose(loop.A, Az, rtol=0, atol=1e-14 * np.abs(Az).max())
        np.testing.assert_allclose(loop.F1, F1, rtol=0, atol=1e-16)
        np.testing.assert_allclose(loop.F0, F0, rtol=0, atol=1e-16)


def test_full_sample_in_flight_effect_is_zoh_input_matrix():
    # τ = Δt: u_{k-1} acts over the whole [t_k, t_k + Δt]: Λ_1 = Γ(Δt).
    m = HPAMDModel()
    (lam,) = in_flight_effect(m, 0.01, 0.01)
    np.testing.assert_allclose(lam, zoh_matrices(m.Ac, m.Bc, 0.01)[1], rtol=1e-12)


@pytest.mark.parametrize("substeps", [7, 27])
def test_fractional_delay_against_fine_grid(substeps):
    # An independent construction: the plant on a 20x finer grid, commands
    # sampled every 20 steps and applied `substeps` fine steps later.
    m = HPAMDModel(alpha=4)
    d = design_controller(m, r_paper=6e-7)
    N, h = 20, d.dt / 20
    tau = substeps * h
    law = delay_aware_law(d, tau)
    loop = delayed_loop(m, d.dt, law)
    Ah, Bh = zoh_matrices(m.Ac, m.Bc, h)
    rng = np.random.default_rng(3)
    z0 = rng.normal(scale=1e-3, size=12)
    # coarse recursion
    xi = np.concatenate([z0, np.zeros(loop.n_in_flight)])
    coarse = [xi[:12].copy()]
    for _ in range(30):
        xi = loop.A @ xi
        coarse.append(xi[:12].copy())
    # fine simulation with an explicit command queue
    z, applied, history = z0.copy(), 0.0, []
    pending = []  # (fine step at which it acts, value)
    fine = [z.copy()]
    for j in range(30 * N):
        if j % N == 0:
            y = d.D @ z
            past = history[::-1][:loop.n_in_flight]
            past += [0.0] * (loop.n_in_flight - len(past))
            u = float((law.output_gain @ y)[0]) + float(np.dot(law.command_gains, past))
            history.append(u)
            pending.append((j + substeps, u))
        while pending and pending[0][0] <= j:
            applied = pending.pop(0)[1]
        z = Ah @ z + Bh[:, 0] * applied
        if (j + 1) % N == 0:
            fine.append(z.copy())
    coarse, fine = np.array(coarse), np.array(fine)
    assert np.max(np.abs(coarse - fine)) <= 1e-10 * np.max(np.abs(fine))


def test_one_sample_delay_against_python_control_interconnection():
    m = HPAMDModel(alpha=4)
    d = design_controller(m, r_paper=6e-7)
    Ad, Bd = zoh_matrices(m.Ac, m.Bc, d.dt)
    plant = control.ss(Ad, Bd, d.D, 0, d.dt)
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], d.dt)
    for law in (paper_law(d, d.dt), delay_aware_law(d, d.dt)):
        (k1,) = law.command_gains
        ctrl = control.ss([[k1]], law.output_gain, [[k1]], law.output_gain, d.dt)
        cl = control.feedback(control.series(delay, plant), ctrl, sign=1)
        # The controller's state and the delay's both hold u_{k-1}: their
        # difference is a pole at z = 0 that our minimal loop does not have.
        ours = np.append(np.linalg.eigvals(delayed_loop(m, d.dt, law).A), 0.0)
        assert match_poles(ours, cl.poles()) <= 1e-9


def test_paper_gain_unstable_with_full_sample_delay(paper_designs):
    # Measured: with τ = Δt = 10 ms the α = 2 and α = 4 loops
    # are unstable with the paper's gain; α = 1 stays stable.
    for alpha, stable in [(1, True), (2, False), (4, False)]:
        modal = delayed_modes(paper_designs[alpha], paper_law(paper_designs[alpha], 0.01))
        assert modal.stable is stable
        assert (modal.spectral_radius > 1.0) is (not stable)


def test_delay_aware_alpha4_full_sample_delay_meets_goal():
    # The delay-aware law's goal at τ = Δt: first-mode damping >= 25 %, no structural mode
    # below its uncontrolled damping ratio.  R = 4e-7 (paper units) instead of
    # 6e-7: at 6e-7 the 27 Hz mode ends at 4.3 % < 5 % (docs/DESIGN.md).
    d = design_controller(HPAMDModel(alpha=4), r_paper=4e-7)
    modal = delayed_modes(d, delay_aware_law(d, 0.01))
    assert modal.stable
    assert modal.damping_ratios[0] >= 0.25
    assert np.all(modal.damping_ratios >= TABLE_I_DAMPING_RATIOS)
    paper = delayed_modes(d, paper_law(d, 0.01))
    assert not paper.stable


def test_delay_aware_alpha4_el_centro_force_within_actuator():
    # A plain step loop over the packaged El Centro record (read here with
    # numpy, independently of the toolbox's readers) at Δt = 10 ms.
    from pathlib import Path

    import control_design
    from control_design.constants import STANDARD_GRAVITY

    csv = Path(control_design.__file__).parent / "data" / "elcentro_1940_ns.csv"
    rec = np.genfromtxt(csv, delimiter=",", comments="#", skip_header=5)
    t = np.arange(0.0, rec[-1, 0] + 1e-9, 0.01)
    w = np.interp(t, rec[:, 0], rec[:, 1]) * STANDARD_GRAVITY
    d = design_controller(HPAMDModel(alpha=4), r_paper=4e-7)
    loop = delayed_loop(d.model, d.dt, delay_aware_law(d, 0.01))
    xi, peak = np.zeros(loop.A.shape[0]), 0.0
    for k in range(1, t.size):
        xi = loop.A @ xi + loop.F1[:, 0] * w[k] + loop.F0[:, 0] * w[k - 1]
        peak = max(peak, abs(float((loop.K @ xi)[0])))
    assert peak <= 1500 * STANDARD_GRAVITY  # MTS 244.11: 1.5 t


@pytest.mark.parametrize("evaluation", ["foh", "zoh"])
def test_centring_spring_moves_rigid_body_pole_inside(evaluation):
    # Velocity-only feedback leaves the AMD position at z = 1; a soft
    # centring spring (0.2 Hz for the mass block alone) moves it inside.
    ma = 400.0
    for ka, rigid in [(0.0, 1), (ma * (2 * np.pi * 0.2) ** 2, 0)]:
        d = design_controller(HPAMDModel(alpha=4, mass=ma, amd_stiffness=ka), r_paper=6e-7)
        modal = closed_loop_modes(d, evaluation)
        assert len(modal.rigid_body) == rigid
        if ka:
            assert modal.spectral_radius < 1.0 and modal.stable
            # the centring changes the modal table only slightly
            ref = closed_loop_modes(design_controller(HPAMDModel(alpha=4), r_paper=6e-7),
                                    evaluation)
            np.testing.assert_allclose(modal.frequencies_hz, ref.frequencies_hz, rtol=0.05)


@pytest.mark.parametrize("kind", ["paper", "delay-aware"])
def test_delay_sweep_consistent_with_zoh_table_and_root_locus(paper_designs, kind):
    # The continuation in τ against two independent identifications: at
    # τ = 0 the zoh modal table, at τ = Δt the root locus in the gain
    # (delayed_modes), for the first mode, the least-damped pole and stability.
    from control_design.laws import law_for
    from control_design.studies.delay import delay_sweep

    d = paper_designs[4]
    taus = np.linspace(0.0, 2 * d.dt, 41)
    sweep = delay_sweep(d, taus, kind)
    zoh = closed_loop_modes(d, "zoh")
    assert sweep.first_mode_damping[0] == zoh.damping_ratios[0]
    assert sweep.first_mode_frequency_hz[0] == zoh.frequencies_hz[0]
    assert sweep.least_damping[0] == pytest.approx(zoh.damping_ratios.min(), abs=1e-12)
    assert sweep.spectral_radius[0] < 1.0 and sweep.stable[0]
    i = int(np.argmin(np.abs(taus - d.dt)))
    ref = delayed_modes(d, law_for(d, d.dt, kind))
    assert sweep.first_mode_damping[i] == pytest.approx(ref.damping_ratios[0], abs=1e-9)
    assert sweep.least_damping[i] == pytest.approx(ref.damping_ratios.min(), abs=1e-9)
    assert sweep.stable[i] == ref.stable
    if not ref.stable:
        assert sweep.spectral_radius[i] == pytest.approx(ref.spectral_radius, rel=1e-12)
    with pytest.raises(ValueError, match="delays must increase strictly from 0"):
        delay_sweep(d, [0.001, 0.002])


@pytest.mark.parametrize("step, delay", [(0.01, 0.01), (0.001, 0.001), (0.001, 0.003),
                                         (0.002, 0.006), (0.001, 0.01)])
def test_delayed_loop_equals_cosimulated_multirate_loop(step, delay):
    # The same sampled-data loop built two ways: one step over Δt with the
    # delay split exactly (the holds e^{A(Δt-τ_f)} and e^{A τ_f}), and the
    # product of N plant steps h with a command register of one slot per step
    # (control_design.multirate, Jacobi coupling); the register code itself is
    # checked against its previous construction in test_loop_builder.py.
    # Their state vectors differ by register entries, i.e. poles at z = 0;
    # a nilpotent block spreads those by round-off (up to eps^(1/k)), so we
    # compare the poles of magnitude above 0.1.
    from control_design.multirate import lifted_matrix, multirate_loop

    d = design_controller(HPAMDModel(alpha=4), r_paper=6e-7)
    ours = np.linalg.eigvals(delayed_loop(d.model, d.dt, paper_law(d, delay)).A)
    theirs = np.linalg.eigvals(lifted_matrix(multirate_loop(d, step=step, delay=delay)))
    ours, theirs = ours[np.abs(ours) > 0.1], theirs[np.abs(theirs) > 0.1]
    assert match_poles(ours, theirs) <= 1e-9


def test_kept_discretization_equals_the_exponentials(monkeypatch):
    # Exact: the kept holds are zoh_matrices / foh_matrices of the same
    # matrices and step, returned as copies; the oldest are dropped past the
    # byte budget.
    import control_design.kept as store
    from control_design.discretize import foh_matrices, zoh_matrices
    from control_design.kept import KeptResults

    monkeypatch.setattr(store, "_KEPT", KeptResults(10_000_000))
    model = HPAMDModel(alpha=2.0)
    for step in (0.01, 0.0037):
        Ad, Gd = zoh_matrices(model.Ac, model.Bc, step)
        for _ in range(2):
            kept = store.kept_discretization("zoh", model.Ac, model.Bc, step)
            assert np.array_equal(kept[0], Ad) and np.array_equal(kept[1], Gd)
            kept[0][0, 0] = np.nan  # a copy: the next call is not affected
        f = foh_matrices(model.Ac, step)
        for _ in range(2):
            g = store.kept_discretization("foh", model.Ac, None, step)
            assert all(np.array_equal(getattr(g, k), getattr(f, k)) for k in ("A", "P1", "P2",
                                                                              "Phi"))
            assert g.dt == f.dt
            g.Phi[:] = 0.0
    assert len(store._KEPT) == 4
    # One zoh entry: A_c, B_c (key) and e^{A_c Δt}, Γ (value), 8 bytes a number.
    n, k = model.Bc.shape
    one = 8 * 2 * (n * n + n * k)
    monkeypatch.setattr(store, "_KEPT", KeptResults(2 * one))
    for step in (0.01, 0.02, 0.03):
        store.kept_discretization("zoh", model.Ac, model.Bc, step)
    assert len(store._KEPT) == 2 and store._KEPT.nbytes == 2 * one  # the oldest dropped
    assert store._KEPT.get(("zoh", 0.01, *store.arrays_key(model.Ac, model.Bc))) is None
    tiny = KeptResults(one - 1)  # a result larger than the whole budget is not kept
    tiny.put(("zoh", 0.01, *store.arrays_key(model.Ac, model.Bc)), (model.Ac, model.Bc))
    assert len(tiny) == 0 and tiny.nbytes == 0
