"""The one sampled-data builder against the constructions it replaced.

The delayed loop per sample (``control_design.loops.delayed_loop``) and the
co-simulated loop over its communication steps (``control_design.multirate``)
were built by two pieces of code; both now come from
``control_design.loops.register_loop``.  The previous constructions are
written out here, as they were, as the reference: the loop matrices and the
El Centro histories of the paper's designs (α = 1, 2, 4) and of a 3-storey
frame with two AMDs, both coupling schemes, delays 0, Δt/2 and 2Δt, both laws.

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
from control_design.laws import delay_split, law_for
from control_design.lifted import step_recursion
from control_design.loops import delayed_loop, ground_hold
from control_design.multirate import cosim_law, lifted_matrix, multirate_loop, simulate_multirate
from control_design.records import load_record, resample

H = 0.001
#: Relative bound on the loop matrices (units of round-off of the largest entry).
MATRIX_RTOL = 1e-14
#: Relative bound on whole El Centro histories (round-off through 5000+ steps).
HISTORY_RTOL = 1e-12


def _zoh(Ac, Bc, dt):
    aug = np.zeros((Ac.shape[0] + Bc.shape[1],) * 2)
    aug[:Ac.shape[0], :Ac.shape[0]], aug[:Ac.shape[0], Ac.shape[0]:] = Ac, Bc
    F = scipy.linalg.expm(aug * dt)
    return F[:Ac.shape[0], :Ac.shape[0]], F[:Ac.shape[0], Ac.shape[0]:]


def _hold(model, step):
    if step <= 0:
        return np.eye(model.Ac.shape[0]), np.zeros(model.Bc.shape)
    return _zoh(model.Ac, model.Bc, step)


def previous_delayed_loop(model, dt, law):
    """The delayed loop as it was built per sample: ``(A, Phi, Gamma, K, F1, F0)``."""
    m, frac, L = delay_split(law.delay, dt)
    n, p = model.Bc.shape
    N = n + L * p
    Ad, Ga = _hold(model, dt - frac)
    if frac > 0:
        Ef, Gf = _hold(model, frac)
        Ad, Gb = Ad @ Ef, Ad @ Gf
    else:
        Ad, Gb = _zoh(model.Ac, model.Bc, dt)[0], None
    K = np.zeros((p, N))
    K[:, :n] = np.asarray(law.output_gain) @ law.D
    cg = law.command_gain_blocks()
    for j in range(L):
        K[:, n + j * p:n + (j + 1) * p] = cg[j]
    Phi, Gam = np.zeros((N, N)), np.zeros((N, p))
    Phi[:n, :n] = Ad

    def slot(j):
        return slice(n + (j - 1) * p, n + j * p)

    if m == 0:
        Gam[:n] += Ga
    else:
        Phi[:n, slot(m)] += Ga
    if Gb is not None:
        Phi[:n, slot(m + 1)] += Gb
    if L:
        Gam[slot(1)] = np.eye(p)
        for j in range(2, L + 1):
            Phi[slot(j), slot(j - 1)] = np.eye(p)
    F1, F0 = np.zeros((N, 1)), np.zeros((N, 1))
    F1[:n], F0[:n] = ground_hold(model, dt)
    return Phi + Gam @ K, Phi, Gam, K, F1, F0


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
def test_delayed_loop_is_the_previous_construction(design, elcentro, delay, kind):
    tau = DELAYS[delay] * design.dt
    law = law_for(design, tau, kind)
    ours = delayed_loop(design.model, design.dt, law)
    ref = previous_delayed_loop(design.model, design.dt, law)
    diffs = [rel(a, b) for a, b in zip((ours.A, ours.Phi, ours.Gamma, ours.K, ours.F1,
                                        ours.F0), ref, strict=True)]
    w = resample(elcentro, design.dt).accel
    hist = rel(step_recursion(ours.A, ours.F1[:, 0], ours.F0[:, 0], w),
               step_recursion(ref[0], ref[4][:, 0], ref[5][:, 0], w))
    print(f"delayed {design.model.n_floors}f/{design.model.n_amds}amd tau={delay} {kind}: "
          f"matrices {max(diffs):.1e}, El Centro states {hist:.1e}")
    assert max(diffs) <= MATRIX_RTOL
    assert hist <= HISTORY_RTOL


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
