"""The one sampled-data builder, ``control_design.loops.register_loop``, against references.

The delayed loop per sample (``control_design.loops.delayed_loop``) is checked
against an event-driven simulation of the plant written here: between the
instants at which a command starts to act, the plant and the linearly
interpolated record are stepped exactly by one matrix exponential of an
augmented system (scipy), from the law's gains alone.  The co-simulated loop
over its communication steps (``control_design.multirate``) is checked
against the written-out product of its one-step maps.  The designs: the
paper's (α = 1, 2, 4) and a 3-storey frame with two AMDs; delays 0, Δt/2 and
2Δt; both laws; both coupling schemes.

Tolerance: the same arithmetic in the same order gives the same bits; a
different order of the sums may move the last bit, so the bounds are a few
units of round-off, far below any physical difference.
``pytest -s`` prints the measured differences.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from helpers import shear_structure

import control_design as cd
from control_design.building import AMDSpec
from control_design.laws import law_for
from control_design.lifted import step_recursion
from control_design.loops import delayed_loop
from control_design.multirate import cosim_law, lifted_matrix, multirate_loop, simulate_multirate
from control_design.records import load_record, resample

H = 0.001
#: Relative bound on the loop matrices (units of round-off of the largest entry).
MATRIX_RTOL = 1e-14
#: Relative bound on whole El Centro histories (round-off through 5000+ steps).
HISTORY_RTOL = 1e-12
#: Relative bound of the event-driven reference against the loop: two ways of
#: summing the same exact steps over 3,000 samples (measured up to 1.2e-13).
EVENT_RTOL = 1e-11


def _zoh(Ac, Bc, dt):
    aug = np.zeros((Ac.shape[0] + Bc.shape[1],) * 2)
    aug[:Ac.shape[0], :Ac.shape[0]], aug[:Ac.shape[0], Ac.shape[0]:] = Ac, Bc
    F = scipy.linalg.expm(aug * dt)
    return F[:Ac.shape[0], :Ac.shape[0]], F[:Ac.shape[0], Ac.shape[0]:]


def _hold(model, step):
    if step <= 0:
        return np.eye(model.Ac.shape[0]), np.zeros(model.Bc.shape)
    return _zoh(model.Ac, model.Bc, step)


def event_driven_states(model, law, dt: float, w: np.ndarray) -> np.ndarray:
    """The plant's states at the samples under the delayed law, stepped between events.

    The command ``c_k = G D z_k + Σ_j K_j c_(k-1-j)`` computed at ``t_k`` acts
    from ``t_k + τ`` until the next one does, ``τ = m Δt + f`` (``0 <= f <
    Δt``): over ``[t_k, t_k + f)`` the command ``c_(k-m-1)``, then ``c_(k-m)``.
    The ground is linear between samples.  Each piece is one exponential of
    ``d/dt [z; u; w; ẇ] = [[A_c, B_c, E_c, 0], 0, [0, 0, 0, 1], 0]``.
    """
    n, p = model.Bc.shape
    m = int(np.floor(law.delay / dt + 1e-9))
    f = law.delay - m * dt
    f = 0.0 if f < 1e-12 * dt else f
    M = np.zeros((n + p + 2, n + p + 2))
    M[:n, :n], M[:n, n:n + p], M[:n, n + p] = model.Ac, model.Bc, model.Ec[:, 0]
    M[n + p, n + p + 1] = 1.0
    first, rest = scipy.linalg.expm(M * f), scipy.linalg.expm(M * (dt - f))
    gain = np.asarray(law.output_gain) @ law.D
    blocks = law.command_gain_blocks()
    T = w.size
    z = np.zeros((T, n))
    c = np.zeros((T, p))

    def command(j):
        return c[j] if j >= 0 else np.zeros(p)

    for k in range(T - 1):
        c[k] = gain @ z[k] + sum((blocks[j] @ command(k - 1 - j)
                                  for j in range(blocks.shape[0])), np.zeros(p))
        x = np.concatenate([z[k], command(k - m - 1), [w[k], (w[k + 1] - w[k]) / dt]])
        if f > 0:
            x = first @ x
        x[n:n + p] = command(k - m)
        z[k + 1] = (rest @ x)[:n]
    return z


def previous_step_matrices(model, h):
    """``(A, B, E)`` of the co-simulation as it was: one hold of ``[B_c E_c]``."""
    k = model.Bc.shape[1]
    A, BE = _zoh(model.Ac, np.hstack([model.Bc, model.Ec]), h)
    return A, BE[:, :k], BE[:, k:]


def previous_lifted_matrix(loop):
    """The product of the co-simulation's one-step maps, as it was built."""
    n, p, L = loop.A.shape[0], loop.n_inputs, loop.latency
    m = max(L, 1)
    cg = loop.command_gain_blocks()
    p0 = n + m * p
    size = p0 + cg.shape[0] * p
    eye = np.eye(size)

    def block(start, j):
        return slice(start + j * p, start + (j + 1) * p)

    def step_map(sample):
        v_rows = np.zeros((p, size))
        if sample:
            v_rows[:, :n] = loop.K
            for i in range(cg.shape[0]):
                v_rows[:, block(p0, i)] = cg[i]
        else:
            v_rows[:, block(n, 0)] = np.eye(p)
        u_rows = v_rows if L == 0 else eye[block(n, L - 1)]
        M = np.zeros((size, size))
        M[:n, :n] = loop.A
        M[:n] += loop.B @ u_rows
        M[block(n, 0)] = v_rows
        for i in range(1, m):
            M[block(n, i), block(n, i - 1)] = np.eye(p)
        if cg.shape[0]:
            if sample:
                M[block(p0, 0)] = v_rows
                for i in range(1, cg.shape[0]):
                    M[block(p0, i), block(p0, i - 1)] = np.eye(p)
            else:
                M[p0:, p0:] = np.eye(cg.shape[0] * p)
        return M

    lifted, hold = step_map(True), step_map(False)
    for _ in range(loop.ratio - 1):
        lifted = hold @ lifted
    return lifted


def rel(new, old) -> float:
    new, old = np.asarray(new), np.asarray(old)
    assert new.shape == old.shape
    scale = np.abs(old).max()
    return float(np.abs(new - old).max() / scale) if scale else float(np.abs(new).max())


def _three_storeys():
    structure = shear_structure([3e4, 3e4, 3.5e4], [4e7, 5e7, 6e7], 0.03)
    return cd.HPAMDModel(structure=structure,
                         amds=[AMDSpec(floor=1, mass=800.0, stiffness=2e4),
                               AMDSpec(floor=3, alpha=2.0, mass=500.0, stiffness=1e4)])


DESIGNS = {
    "alpha1": lambda: cd.design_controller(cd.HPAMDModel(1, 400.0), r_paper=cd.PAPER_CASES[1]),
    "alpha2": lambda: cd.design_controller(cd.HPAMDModel(2, 400.0), r_paper=cd.PAPER_CASES[2]),
    "alpha4": lambda: cd.design_controller(cd.HPAMDModel(4, 400.0), r_paper=cd.PAPER_CASES[4]),
    "3storeys-2amds": lambda: cd.design_controller(_three_storeys(), r=2e-7),
}


@pytest.fixture(scope="module", params=sorted(DESIGNS))
def design(request):
    return DESIGNS[request.param]()


@pytest.fixture(scope="module")
def elcentro():
    return load_record()


DELAYS = {"0": 0.0, "dt/2": 0.5, "2dt": 2.0}


@pytest.mark.parametrize("kind", ["paper", "delay-aware"])
@pytest.mark.parametrize("delay", sorted(DELAYS))
def test_delayed_loop_matches_an_event_driven_simulation(design, elcentro, delay, kind):
    tau = DELAYS[delay] * design.dt
    law = law_for(design, tau, kind)
    ours = delayed_loop(design.model, design.dt, law)
    w = resample(elcentro, design.dt).accel
    n = 2 * design.model.n_dof
    states = step_recursion(ours.A, ours.F1[:, 0], ours.F0[:, 0], w)[:, :n]
    ref = event_driven_states(design.model, law, design.dt, w)
    hist = rel(states, ref)
    print(f"delayed {design.model.n_floors}f/{design.model.n_amds}amd tau={delay} {kind}: "
          f"El Centro states {hist:.1e} against the event-driven reference")
    assert hist <= EVENT_RTOL


def test_the_event_driven_reference_can_fail(design, elcentro):
    # Half a sample more delay moves the histories far above the bound.
    law = law_for(design, 0.5 * design.dt, "paper")
    ours = delayed_loop(design.model, design.dt, law_for(design, design.dt, "paper"))
    w = resample(elcentro, design.dt).accel[:1000]
    states = step_recursion(ours.A, ours.F1[:, 0], ours.F0[:, 0], w)[:, :2 * design.model.n_dof]
    assert rel(states, event_driven_states(design.model, law, design.dt, w)) > 1e3 * EVENT_RTOL


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["paper", "delay-aware"])
@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("delay", sorted(DELAYS))
def test_cosimulated_loop_is_the_previous_construction(design, elcentro, delay, scheme, kind):
    tau = DELAYS[delay] * design.dt
    gains = cosim_law(design, H, tau, scheme).command_gains if kind != "paper" else ()
    loop = multirate_loop(design, H, tau, scheme, cd.kgf_to_newton(1500.0),
                          command_gains=gains)
    A, B, E = previous_step_matrices(design.model, H)
    old = dataclasses.replace(loop, A=A, B=B, E=E)
    steps = max(rel(loop.A, A), rel(loop.B, B), rel(loop.E, E))
    lifted = rel(lifted_matrix(loop), previous_lifted_matrix(old))
    w = resample(elcentro, H).accel[:-1]
    ours, ref = simulate_multirate(loop, w), simulate_multirate(old, w)
    hist = max(rel(ours.states, ref.states), rel(ours.force, ref.force))
    print(f"cosim {design.model.n_floors}f/{design.model.n_amds}amd tau={delay} {scheme} "
          f"{kind}: step matrices {steps:.1e}, lifted {lifted:.1e}, El Centro {hist:.1e}")
    assert steps <= MATRIX_RTOL and lifted <= MATRIX_RTOL
    assert hist <= HISTORY_RTOL


def test_the_comparisons_can_fail(design, elcentro):
    # A gain changed in its 12th digit moves the lifted map above MATRIX_RTOL;
    # one more step of latency moves the El Centro histories above HISTORY_RTOL.
    loop = multirate_loop(design, H, design.dt)
    nudged = dataclasses.replace(loop, K=loop.K * (1 + 1e-12))
    assert rel(lifted_matrix(loop), previous_lifted_matrix(nudged)) > 10 * MATRIX_RTOL
    w = resample(elcentro, H).accel[:2000]
    later = dataclasses.replace(loop, latency=loop.latency + 1)
    assert rel(simulate_multirate(loop, w).states,
               simulate_multirate(later, w).states) > 1e6 * HISTORY_RTOL


def test_register_errors_name_the_parameter():
    from control_design.loops import register_loop

    A, B = np.eye(2), np.ones((2, 1))
    with pytest.raises(ValueError, match="slots: 1 cannot hold"):
        register_loop((A, B, B), np.ones((1, 2)), [], whole=1, slots=1)
    with pytest.raises(ValueError, match="command_gains: 2 gains"):
        register_loop((A, B, None), np.ones((1, 2)), [0.1, 0.2], whole=1)
    with pytest.raises(ValueError, match="command_gains: 1 gains"):
        register_loop((A, B, None), np.ones((1, 2)), [0.1], whole=1, ratio=2)
