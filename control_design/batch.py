"""Batched closed-loop responses and metrics of many design × record cases.

:mod:`control_design.response` simulates many designs under *one* record
(:func:`~control_design.response.lifted_recursion` takes one input
sequence).  A parameter study needs any list of (design, record) cases, so
this module runs the same block-lifted recursion with one input per case
(:func:`lifted_recursion_cases`): the lifted maps are computed once per
system (:func:`lifted_operators`), each batch of cases gathers them, and
the forced parts, the block starts and the free parts are batched matrix
products over the cases.  Nothing loops over cases in Python; a case's
numbers do not depend on the other cases of its batch.

Loops with a delay come from :func:`control_design.delay.delayed_loop`
(:func:`loop_matrices`); without delay they are exactly
:func:`control_design.response.recursion_matrices`.

The metrics are those of :mod:`control_design.metrics` (same names and
definitions), evaluated vectorised over the batch by :func:`case_metrics`
from one projection of the states.  The results equal
:func:`control_design.response.simulate` with
:func:`control_design.metrics.peak_metrics`, one case at a time, to
round-off (tested to 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_choice, check_finite_array
from .constants import N_STOREYS, newton_to_kgf
from .gain import GainDesign
from .metrics import METRIC_KEYS
from .model import HPAMDModel
from .response import RESPONSE_EVALUATIONS, recursion_matrices

__all__ = [
    "GRID_METRIC_KEYS",
    "DRIFT_KEYS",
    "STRUCTURE_KEYS",
    "LAWS",
    "LoopSystem",
    "loop_matrices",
    "loop_system",
    "stack_systems",
    "lifted_operators",
    "lifted_recursion_cases",
    "case_metrics",
]

#: Per-storey drift peaks as scalar columns (storey 1 = ground to 1f).
DRIFT_KEYS = tuple(f"drift_peak_{i}_m" for i in range(1, N_STOREYS + 1))

#: Every scalar metric computed here: :data:`control_design.metrics.METRIC_KEYS`
#: and the drift peaks, one column per storey.
GRID_METRIC_KEYS = tuple(METRIC_KEYS) + DRIFT_KEYS

#: Metrics that the uncontrolled structure has too (reductions exist for them).
STRUCTURE_KEYS = ("roof_abs_accel_peak_m_s2", "roof_disp_peak_m", "sri") + DRIFT_KEYS

#: Steps per lifted block, as in :mod:`control_design.response`.
_BLOCK = 16
#: Cases simulated at once by :func:`case_metrics`: about 10 MB of states
#: for El Centro, which stays in cache (measured: 16 cases run about 1.8x
#: faster per case than 128).
_BATCH = 16

# Output columns of the projection in _metrics_of_batch.
_OUT_ROOF, _OUT_ACC, _OUT_STROKE, _OUT_FORCE, _OUT_RELVEL = range(5)
_OUT_DRIFT = 5
_N_OUT = 5 + N_STOREYS


#: Control laws under a loop delay (:mod:`control_design.delay`): the eq. (18)
#: gain applied as designed, or the delay-aware law.
LAWS = ("paper", "delay-aware")


def loop_matrices(
    design: GainDesign,
    evaluation: str,
    delay: float = 0.0,
    law: str = "paper",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, F1, F0, K_act)`` of a closed loop, ``K_act s[k]`` the force acting at sample k.

    ``delay = 0``: :func:`control_design.response.recursion_matrices`.
    ``delay > 0`` (``evaluation="zoh"`` only): the sampled-data loop of
    :func:`control_design.delay.delayed_loop` with ``law``, whose state
    ``s = [z; u_{k-1}; ...; u_{k-L}]`` carries the ``L`` commands in flight;
    at the sample instant ``t_k`` the actuator applies ``u_{k-L}`` (for
    ``τ = mΔt + τ_f``: ``L = m`` if ``τ_f = 0``, else ``m + 1``), the last
    slot.

    Notes
    -----
    The gain is the same for every delay (eq. 18 does not see it); the
    ``"delay-aware"`` law adds the effect of the commands in flight.
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    check_choice("law", law, LAWS)
    from .delay import delay_aware_law, delay_split, delayed_loop, paper_law

    if delay < 0:
        raise ValueError(f"delay must be non-negative, got {delay!r}")
    if delay_split(delay, design.dt)[2] == 0:
        return recursion_matrices(design, evaluation)
    if evaluation != "zoh":
        raise ValueError("a loop delay needs the sampled-data evaluation 'zoh' (eq. 20, "
                         "'foh', is an instantaneous law)")
    make = paper_law if law == "paper" else delay_aware_law
    loop = delayed_loop(design.model, design.dt, make(design, delay))
    K_act = np.zeros(loop.A.shape[0])
    K_act[-1] = 1.0  # u_{k-L}
    return loop.A, loop.F1[:, 0], loop.F0[:, 0], K_act


@dataclass(frozen=True)
class LoopSystem:
    """One closed loop, reduced to what the batch engine needs (picklable arrays).

    Attributes
    ----------
    A : ndarray, shape (N, N)
    F1, F0 : ndarray, shape (N,)
    outputs : ndarray, shape (N, 10)
        Columns: roof displacement, roof absolute acceleration (without the
        ground term), AMD stroke, force, AMD relative velocity, drifts 1-5.
    accel_ground : float
        Coefficient of ``w`` in the roof absolute acceleration.
    energy : ndarray, shape (N, N)
        ``½ blockdiag(K_s, M_s)`` on the frame's states, zero elsewhere:
        ``sᵀ energy s`` is the frame's strain plus kinetic energy.
    alpha : float
    controlled : bool
    """

    A: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    outputs: np.ndarray
    accel_ground: float
    energy: np.ndarray
    alpha: float
    controlled: bool

    @property
    def order(self) -> int:
        return self.A.shape[0]


def loop_system(
    design: GainDesign | None,
    evaluation: str,
    delay: float = 0.0,
    law: str = "paper",
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> LoopSystem:
    """The :class:`LoopSystem` of a design (``None``: the uncontrolled frame of ``model``).

    See :func:`loop_matrices` for ``delay`` and ``law``.
    """
    if design is None:
        if delay:
            raise ValueError("the uncontrolled structure has no loop delay")
        A, F1, F0, Kout = recursion_matrices(None, evaluation, model=model, dt=dt)
    else:
        model = design.model
        A, F1, F0, Kout = loop_matrices(design, evaluation, delay, law)
    N = A.shape[0]
    n = 2 * model.n_dof
    cy, dy = model.output_matrices()
    row = model.output_names.index("roof_abs_accel")
    C = np.zeros((N, _N_OUT))
    i_a, i_5 = model.state_index("x_a"), model.state_index("x_5")
    v_a, v_5 = model.state_index("v_a"), model.state_index("v_5")
    C[i_5, _OUT_ROOF] = 1.0
    C[:n, _OUT_ACC] = cy[row]
    C[:, _OUT_ACC] += dy[row, 0] * Kout
    C[i_a, _OUT_STROKE], C[i_5, _OUT_STROKE] = 1.0, -1.0
    C[:, _OUT_FORCE] = Kout
    C[v_a, _OUT_RELVEL], C[v_5, _OUT_RELVEL] = 1.0, -1.0
    for storey in range(1, N_STOREYS + 1):
        C[model.state_index(f"x_{storey}"), _OUT_DRIFT + storey - 1] = 1.0
        if storey > 1:
            C[model.state_index(f"x_{storey - 1}"), _OUT_DRIFT + storey - 1] = -1.0
    energy = np.zeros((N, N))
    xs = [model.state_index(f"x_{i}") for i in range(N_STOREYS, 0, -1)]
    vs = [model.state_index(f"v_{i}") for i in range(N_STOREYS, 0, -1)]
    energy[np.ix_(xs, xs)] = 0.5 * model.Ks
    energy[np.ix_(vs, vs)] = 0.5 * model.Ms
    return LoopSystem(A=A, F1=F1, F0=F0, outputs=C, accel_ground=float(dy[row, 1]),
                      energy=energy, alpha=float(model.alpha),
                      controlled=design is not None)


def stack_systems(systems: list[LoopSystem]) -> dict:
    """Arrays of systems of one order, stacked along a leading axis (for a chunk)."""
    orders = {s.order for s in systems}
    if len(orders) != 1:
        raise ValueError(f"systems of one chunk must share their order, got {sorted(orders)}")
    return {
        "A": np.stack([s.A for s in systems]),
        "F1": np.stack([s.F1 for s in systems]),
        "F0": np.stack([s.F0 for s in systems]),
        "outputs": np.stack([s.outputs for s in systems]),
        "accel_ground": np.array([s.accel_ground for s in systems]),
        "energy": np.stack([s.energy for s in systems]),
        "alpha": np.array([s.alpha for s in systems]),
        "controlled": np.array([s.controlled for s in systems]),
    }


def lifted_operators(A, F1, F0, block: int = _BLOCK) -> dict:
    """The block-lifted maps of ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]`` per system.

    Parameters
    ----------
    A : array_like, shape (S, n, n)
    F1, F0 : array_like, shape (S, n)
    block : int
        Steps per block ``L``.

    Returns
    -------
    dict
        ``toeplitz`` (S, L, L·n): input block -> forced part of the next
        ``L`` states; ``A_LT`` (S, n, n): ``(A^L)ᵀ``; ``free_maps``
        (S, n, L·n): block start -> free part of the next ``L`` states;
        ``F1`` (S, n); ``block``.  See
        :func:`control_design.response.lifted_recursion` for the algebra.
    """
    A = check_finite_array("A", A, ndim=3)
    F1 = check_finite_array("F1", F1, ndim=2)
    F0 = check_finite_array("F0", F0, ndim=2)
    S, n, _ = A.shape
    if A.shape[2] != n or F1.shape != (S, n) or F0.shape != (S, n):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    L = int(block)
    if L < 1:
        raise ValueError(f"block must be a positive integer, got {block!r}")
    b = np.einsum("pij,pj->pi", A, F1) + F0
    powers = np.empty((S, L + 1, n, n))
    powers[:, 0] = np.eye(n)
    for j in range(1, L + 1):
        powers[:, j] = A @ powers[:, j - 1]
    markov = np.einsum("pmij,pj->pmi", powers[:, :L], b)  # A^m b
    lag = np.arange(L)[None, :] - np.arange(L)[:, None]  # [c, j-1] -> (j-1) - c
    toeplitz = np.where((lag >= 0)[None, :, :, None], markov[:, np.clip(lag, 0, None)], 0.0)
    return {
        "toeplitz": toeplitz.reshape(S, L, L * n),
        "A_LT": np.ascontiguousarray(powers[:, L].transpose(0, 2, 1)),
        "free_maps": powers[:, 1:].transpose(0, 3, 1, 2).reshape(S, n, L * n),
        "F1": F1,
        "block": L,
    }


def lifted_recursion_cases(ops: dict, index, W) -> np.ndarray:
    """States of a batch of cases, each a system of ``ops`` under its own input.

    Parameters
    ----------
    ops : dict
        :func:`lifted_operators` of ``S`` systems.
    index : array_like of int, shape (K,)
        System of each case.
    W : array_like, shape (K, T)
        Input of each case (T >= 2).

    Returns
    -------
    ndarray, shape (K, R, n) with ``R = L·ceil((T-1)/L) >= T - 1``
        ``z[1] .. z[R]`` (C-contiguous; rows past ``z[T-1]`` continue with
        ``w = 0``).  ``z[0]`` is exactly zero (``ξ[0] + F1 w[0] = 0``) and not
        stored.

    Notes
    -----
    :func:`control_design.response.lifted_recursion` with one input per
    batch member instead of one input for all: case ``k``'s forced part is
    ``(blocks x L) @ (L x L·n)``, a separate product per case in numpy's
    batched ``matmul``, so a case's result does not depend on the other
    cases of its batch.
    """
    index = np.asarray(index, dtype=int)
    W = check_finite_array("W", W, ndim=2)
    K, T = W.shape
    if index.shape != (K,):
        raise ValueError(f"index must have {K} entries, got shape {index.shape}")
    if T < 2:
        raise ValueError("inputs must have at least 2 samples")
    L = ops["block"]
    n = ops["A_LT"].shape[1]
    nb = -(-(T - 1) // L)
    # Row (k, blk) of the inputs is w[k, k0 .. k0+L-1], k0 = blk·L, zero from
    # T-1 on: w[k0 + c], c < L, drives the block from k0 to k0 + L.
    w_in = np.zeros((K, nb * L))
    w_in[:, :T - 1] = W[:, :T - 1]
    xi = np.matmul(w_in.reshape(K, nb, L), ops["toeplitz"][index])  # (K, nb, L·n)
    A_LT = ops["A_LT"][index]
    F1 = ops["F1"][index]
    starts = np.empty((K, nb, n))
    x = -F1 * W[:, :1]
    last = xi[:, :, (L - 1) * n:]
    for blk in range(nb):
        starts[:, blk] = x
        x = (x[:, None, :] @ A_LT)[:, 0] + last[:, blk]
    xi += np.matmul(starts, ops["free_maps"][index])
    z = xi.reshape(K, nb * L, n)
    w_next = np.zeros((K, nb * L))
    w_next[:, :T - 1] = W[:, 1:]
    z += w_next[:, :, None] * F1[:, None, :]
    return z


def case_metrics(systems: dict, index, W, dt: float, ops: dict | None = None,
                 batch: int = _BATCH) -> dict:
    """Every metric (keys :data:`GRID_METRIC_KEYS`) of a list of cases.

    Parameters
    ----------
    systems : dict
        :func:`stack_systems` of ``S`` systems of one order.
    index : array_like of int, shape (K,)
        The system of each case.
    W : array_like, shape (K, T)
        The ground acceleration (m/s²) of each case at the controller's Δt;
        all cases of a call have the same number of samples ``T``.
    dt : float
        Sampling period (s).
    ops : dict, optional
        :func:`lifted_operators` of ``systems`` (computed if omitted).
    batch : int
        Cases simulated at once (memory and cache: about ``batch x T x 34``
        floats); the results do not depend on it.

    Returns
    -------
    dict
        ``key -> ndarray (K,)``; the device metrics are NaN for uncontrolled
        systems.

    Notes
    -----
    Same definitions as :func:`control_design.metrics.peak_metrics`: peaks
    of absolute values over the samples, SRI by the trapezoidal rule.
    """
    index = np.asarray(index, dtype=int)
    W = check_finite_array("W", W, ndim=2)
    K = W.shape[0]
    if index.shape != (K,):
        raise ValueError(f"index must have {K} entries, got shape {index.shape}")
    if ops is None:
        ops = lifted_operators(systems["A"], systems["F1"], systems["F0"])
    out = {key: np.empty(K) for key in GRID_METRIC_KEYS}
    for start in range(0, K, int(batch)):
        part = slice(start, min(K, start + int(batch)))
        for key, value in _metrics_of_batch(systems, ops, index[part], W[part], dt).items():
            out[key][part] = value
    return out


def _metrics_of_batch(systems, ops, index, W, dt) -> dict:
    K, T = W.shape
    z = lifted_recursion_cases(ops, index, W)
    R, n = z.shape[1:]
    z = z[:, :T - 1]  # z[1] .. z[T-1]
    proj = np.concatenate([systems["outputs"], systems["energy"]], axis=2)[index]
    Y = np.matmul(z, proj)  # (K, T-1, outputs + n)
    energy = np.einsum("ktj,ktj->kt", Y[..., _N_OUT:], z)
    Y = Y[..., :_N_OUT]
    ground = systems["accel_ground"][index]
    Y[..., _OUT_ACC] += ground[:, None] * W[:, 1:]
    power = np.abs(Y[..., _OUT_FORCE] * Y[..., _OUT_RELVEL]).max(axis=1)
    peaks = np.abs(Y).max(axis=1)  # (K, outputs)

    out = {}
    # Sample 0 is at rest (z = 0): only the ground term of the acceleration.
    out["roof_abs_accel_peak_m_s2"] = np.maximum(peaks[:, _OUT_ACC], np.abs(ground * W[:, 0]))
    out["roof_disp_peak_m"] = peaks[:, _OUT_ROOF]
    # Trapezoid over samples 0 .. T-1 with E[0] = 0: dt (Σ E - E[T-1]/2).
    out["sri"] = dt * (energy.sum(axis=1) - 0.5 * energy[:, -1])
    stroke, force = peaks[:, _OUT_STROKE], peaks[:, _OUT_FORCE]
    alpha = systems["alpha"][index]
    device = {
        "amd_stroke_peak_m": stroke,
        "actuator_stroke_peak_m": stroke / alpha,
        "force_peak_n": force,
        "force_peak_kgf": newton_to_kgf(force),
        "power_peak_w": power / alpha,
    }
    unc = ~systems["controlled"][index]
    for key, value in device.items():
        value = np.array(value, dtype=float)
        value[unc] = np.nan
        out[key] = value
    for i, key in enumerate(DRIFT_KEYS):
        out[key] = peaks[:, _OUT_DRIFT + i]
    return out
