"""The response engine against a plain step loop, python-control and closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest

import control_design as cd
from control_design.constants import TABLE_I_DAMPING_RATIOS, TABLE_I_FREQUENCIES_HZ
from control_design.discretize import foh_matrices
from control_design.lifted import lifted_recursion
from control_design.loops import foh_closed_loop, recursion_matrices
from control_design.modes import closed_loop_modes
from control_design.records import GroundMotion, load_record, resample
from control_design.response import simulate, simulate_batch

# The engine reorganises the step loop's arithmetic: round-off only, far below this bound.
ENGINE_RTOL = 1e-9


def step_loop(A, F1, F0, w, z0=None):
    """The reference: eq. (19) stepped literally."""
    z = np.zeros((w.size, A.shape[0]))
    if z0 is not None:
        z[0] = z0
    for k in range(1, w.size):
        z[k] = A @ z[k - 1] + F1 * w[k] + F0 * w[k - 1]
    return z


def rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


@pytest.fixture(scope="module")
def designs():
    out = {}
    for alpha, r in cd.PAPER_CASES.items():
        model = cd.HPAMDModel(alpha=alpha)
        out[alpha, "output"] = cd.design_controller(model, r_paper=r)
    out[4, "state"] = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7,
                                           feedback="state")
    return out


@pytest.mark.parametrize("key", [(1, "output"), (2, "output"), (4, "output"), (4, "state")])
@pytest.mark.parametrize("evaluation", ["foh", "zoh"])
def test_engine_equals_step_loop_on_elcentro(designs, elcentro, key, evaluation):
    design = designs[key]
    A, F1, F0, K = recursion_matrices(design, evaluation)
    reference = step_loop(A, F1, F0, elcentro.accel)
    resp = simulate(design, elcentro, evaluation)
    assert resp.state_history.shape == (3119, 12)
    assert rel_err(resp.state_history, reference) < ENGINE_RTOL
    assert rel_err(resp.force, reference @ design.state_gain[0]) < ENGINE_RTOL


def test_engine_equals_step_loop_uncontrolled(elcentro):
    # The free AMD makes A defective (Jordan block at z = 1): no
    # diagonalisation, the lifted form must still be exact.
    model = cd.HPAMDModel(alpha=4)
    A, F1, F0, K = recursion_matrices(None, "foh", model=model, dt=0.01)
    eig = np.linalg.eigvals(A)
    assert np.sum(np.abs(eig - 1) < 1e-8) == 2
    reference = step_loop(A, F1, F0, elcentro.accel)
    resp = simulate(None, elcentro, model=model)
    assert rel_err(resp.state_history, reference) < ENGINE_RTOL
    assert np.all(resp.force == 0)


@pytest.mark.parametrize("T", [1, 2, 3, 16, 17, 18, 129, 130, 400, 529, 2049])
@pytest.mark.parametrize("block", [1, 5, 16])
def test_engine_any_length_and_block(T, block):
    rng = np.random.default_rng(T + 1000 * block)
    N, n = 3, 6
    A = rng.normal(size=(N, n, n))
    A /= 1.02 * np.max(np.abs(np.linalg.eigvals(A)), axis=1)[:, None, None]
    F1, F0, z0 = rng.normal(size=(N, n)), rng.normal(size=(N, n)), rng.normal(size=(N, n))
    w = rng.normal(size=T)
    z = lifted_recursion(A, F1, F0, w, block=block, z0=z0)
    assert z.shape == (N, T, n)
    for i in range(N):
        ref = step_loop(A[i], F1[i], F0[i], w, z0[i])
        np.testing.assert_allclose(z[i], ref, rtol=0, atol=ENGINE_RTOL * np.max(np.abs(ref)))


@pytest.mark.parametrize("controlled", [True, False])
def test_engine_round_off_against_a_long_double_step_loop(designs, elcentro, controlled):
    # The step loop in 80-bit long double is the exact recursion to ~1e-18;
    # the engine's blocks and its prefix scan over the block starts may lose
    # no more than a double step loop does (measured 7.5e-15 controlled,
    # 2.4e-14 for the free AMD's Jordan block).  1e-13: about 450 ε.
    model = cd.HPAMDModel(alpha=4)
    design = designs[4, "output"] if controlled else None
    A, F1, F0, _ = recursion_matrices(design, "zoh", model=model, dt=0.01)
    w = elcentro.accel
    Al, F1l, F0l, wl = (np.asarray(x, dtype=np.longdouble) for x in (A, F1, F0, w))
    exact = np.zeros((w.size, A.shape[0]), dtype=np.longdouble)
    for k in range(1, w.size):
        exact[k] = Al @ exact[k - 1] + F1l * wl[k] + F0l * wl[k - 1]
    exact = exact.astype(float)
    error = np.abs(lifted_recursion(A, F1, F0, w) - exact) / np.abs(exact).max(axis=0)
    assert error.max() < 1e-13


def test_engine_equals_control_forced_response(designs, elcentro):
    # Second method: python-control on the same discrete system, written
    # causally with ξ = z - F1 w (x0 = ξ[0] = -F1 w[0] for z[0] = 0).
    A, F1, F0, _ = recursion_matrices(designs[4, "output"], "zoh")
    w = elcentro.accel
    sys = control.ss(A, (A @ F1 + F0)[:, None], np.eye(12), F1[:, None], 0.01)
    ref = control.forced_response(sys, T=elcentro.time, U=w, X0=-F1 * w[0]).outputs.T
    assert rel_err(lifted_recursion(A, F1, F0, w), ref) < ENGINE_RTOL


def test_sdof_step_response_closed_form():
    # SDOF ẍ + 2ζω ẋ + ω² x = -a0 (a constant ground acceleration from t = 0,
    # at rest): x(t) = -(a0/ω²)[1 - e^(-ζωt)(cos ω_d t + ζ/√(1-ζ²) sin ω_d t)].
    # The first-order hold is exact for a constant (piecewise-linear) input.
    omega, zeta, a0, dt = 2 * np.pi * 2.77, 0.05, 1.5, 0.01
    Ac = np.array([[0.0, 1.0], [-omega ** 2, -2 * zeta * omega]])
    Ec = np.array([0.0, -1.0])
    fohm = foh_matrices(Ac, dt)
    F1, F0 = (fohm.P1 + fohm.P2) @ Ec, -fohm.P2 @ Ec
    t = dt * np.arange(600)
    z = lifted_recursion(fohm.A, F1, F0, np.full(t.size, a0))
    wd = omega * np.sqrt(1 - zeta ** 2)
    decay = np.exp(-zeta * omega * t)
    x = -(a0 / omega ** 2) * (1 - decay * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2)
                                           * np.sin(wd * t)))
    v = -(a0 / omega ** 2) * decay * (omega ** 2 / wd) * np.sin(wd * t)
    assert rel_err(z[:, 0], x) < 1e-9
    assert rel_err(z[:, 1], v) < 1e-9


def _fit_decay(signal, dt):
    # A single damped mode obeys x[k+1] = 2 r cos θ x[k] - r² x[k-1]; the
    # least-squares fit of that recurrence gives r and θ, hence the
    # frequency |s|/2π and damping -Re s/|s| with s = (ln r + iθ)/Δt.
    X = np.column_stack([signal[1:-1], signal[:-2]])
    c1, c2 = np.linalg.lstsq(X, signal[2:], rcond=None)[0]
    r = np.sqrt(-c2)
    theta = np.arccos(c1 / (2 * r))
    s = complex(np.log(r), theta) / dt
    return abs(s) / (2 * np.pi), -s.real / abs(s)


@pytest.mark.parametrize("mode", [0, 1, 2, 3, 4])
def test_foh_free_decay_matches_modal_table(designs, mode):
    # Free decay of one closed-loop mode (initial state: the real part of
    # its eigenvector, no ground motion), from the time history alone, at the
    # frequency and damping of the modal table of the foh evaluation.
    design = designs[4, "output"]
    modal = closed_loop_modes(design, "foh")
    target = modal.modes[mode]
    Au, E1, E0 = foh_closed_loop(design)
    lam, vec = np.linalg.eig(Au)
    i = int(np.argmin(np.abs(lam - target.z)))
    z = lifted_recursion(Au, E1[:, 0], E0[:, 0], np.zeros(400), z0=vec[:, i].real)
    roof = z[:, 1]
    freq, damping = _fit_decay(roof, design.dt)
    assert freq == pytest.approx(target.frequency_hz, rel=1e-6)
    assert damping == pytest.approx(target.damping_ratio, rel=1e-6)


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_uncontrolled_free_decay_matches_table_I(mode):
    # The bare frame's free decay in a mode of its own (mass-normalised
    # eigenvector of the continuous frame), at Table I's frequency and damping
    # within the table's rounding (2 decimals of Hz and of %).
    model = cd.HPAMDModel()
    frame = model.uncontrolled_structure()
    lam, vec = np.linalg.eig(frame.A)
    upper = [j for j in np.argsort(np.abs(lam)) if lam[j].imag > 0]
    j = upper[mode]
    z0 = np.zeros(12)
    z0[1:6], z0[7:12] = vec[:5, j].real, vec[5:, j].real
    A, F1, F0, _ = recursion_matrices(None, "foh", model=model, dt=0.01)
    z = lifted_recursion(A, F1, F0, np.zeros(600), z0=z0)
    freq, damping = _fit_decay(z[:, 1], 0.01)
    assert freq == pytest.approx(TABLE_I_FREQUENCIES_HZ[mode], abs=0.0051)
    assert damping == pytest.approx(TABLE_I_DAMPING_RATIOS[mode], abs=0.000051)


def test_uncontrolled_outputs_match_python_control(elcentro):
    # Independent path: python-control's own FOH discretisation of the plant
    # (its realisation, its output matrices incl. the roof absolute
    # acceleration), driven by [u = 0, ẍ_g].  A leading zero sample makes
    # "at rest" mean the same in both realisations.
    model = cd.HPAMDModel(alpha=2)
    accel = np.concatenate([[0.0], elcentro.accel])
    rec = GroundMotion("elcentro+0", 0.01, accel)
    resp = simulate(None, rec, model=model)
    plant = control.sample_system(model.plant(), 0.01, method="foh")
    out = control.forced_response(plant, T=rec.time, U=np.vstack([0 * accel, accel]))
    names = model.output_names
    acc = out.outputs[names.index("roof_absolute_acceleration")]
    assert rel_err(resp.roof_abs_accel, acc) < 1e-9
    assert rel_err(resp.roof_displacement, out.outputs[names.index("roof_displacement")]) < 1e-9


def test_zoh_and_foh_coincide_without_control(elcentro):
    model = cd.HPAMDModel()
    a = simulate(None, elcentro, "foh", model=model)
    b = simulate(None, elcentro, "zoh", model=model)
    assert rel_err(a.state_history, b.state_history) < 1e-12


def test_batch_equals_single(designs, elcentro):
    ds = [designs[1, "output"], None, designs[4, "state"], designs[2, "output"]]
    batch = simulate_batch(ds, elcentro, model=cd.HPAMDModel(alpha=4))
    assert len(batch) == 4
    for d, resp in zip(ds, batch, strict=True):
        single = simulate(d, elcentro, model=cd.HPAMDModel(alpha=4))
        assert rel_err(resp.state_history, single.state_history) < 1e-12


def test_a_system_lifted_in_a_batch_is_the_system_lifted_alone(elcentro):
    # The engine lifts a batch a chunk of systems at a time; every system's
    # states must be the bits it gets alone, in any chunk and at any place.
    from control_design.lifted import RECURSION_CHUNK

    rs = np.geomspace(6e-7, 1e-4, 2 * RECURSION_CHUNK + 3)  # stable; a last, partial chunk
    mats = [recursion_matrices(cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=r), "zoh")
            for r in rs]
    A, F1, F0 = (np.stack([m[i] for m in mats]) for i in range(3))
    batch = lifted_recursion(A, F1, F0, elcentro.accel)
    for i in (0, RECURSION_CHUNK - 1, RECURSION_CHUNK, len(rs) - 1):
        alone = lifted_recursion(A[i], F1[i], F0[i], elcentro.accel)
        assert np.array_equal(batch[i], alone)
    # ... and the step loop agrees to round-off (an independent value).
    assert rel_err(batch[-1], step_loop(A[-1], F1[-1], F0[-1], elcentro.accel)) < 1e-9


def test_record_is_resampled_to_the_design_period(designs):
    raw = load_record()  # 0.02 s
    resp = simulate(designs[4, "output"], raw)
    assert resp.dt == pytest.approx(0.01)
    assert resp.state_history.shape[0] == 3119


def test_bad_arguments(designs, elcentro):
    with pytest.raises(ValueError, match="evaluation"):
        simulate(designs[4, "output"], elcentro, "continuous")
    with pytest.raises(ValueError, match="model is required"):
        simulate(None, elcentro)
    slow = cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, dt=0.005)
    with pytest.raises(ValueError, match="one sampling period"):
        simulate_batch([designs[4, "output"], slow], elcentro)
    with pytest.raises(ValueError, match="record must be a GroundMotion"):
        simulate(designs[4, "output"], np.zeros(10))
    with pytest.raises(ValueError, match="designs must not be empty"):
        simulate_batch([], elcentro)
    with pytest.raises(ValueError, match="shapes do not match"):
        lifted_recursion(np.eye(3), np.zeros(2), np.zeros(3), np.zeros(5))


def test_unstable_loop_is_an_error_alone_and_nan_in_a_batch(designs, elcentro):
    # R = 1e-7 is below the zoh stability limit of α = 4 (its spectral
    # radius exceeds 1; the foh loop of the same gain is stable).
    strong = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=1e-7)
    A, *_ = recursion_matrices(strong, "zoh")
    assert np.max(np.abs(np.linalg.eigvals(A))) > 1.0
    with pytest.raises(ValueError, match="unstable"):
        simulate(strong, elcentro, "zoh")
    batch = simulate_batch([designs[4, "output"], strong], elcentro, "zoh")
    assert batch.stable.tolist() == [True, False]
    assert np.all(np.isnan(batch.states[1]))
    assert np.all(np.isfinite(batch.states[0]))
    assert simulate(strong, elcentro, "foh").state_history.shape == (3119, 12)
