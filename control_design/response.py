"""Closed-loop earthquake time histories, single and batched.

Every evaluation is a recursion of the form of eq. (19)::

    z[k] = A z[k-1] + F1 w[k] + F0 w[k-1],      z[0] = 0 (at rest),

with ``w`` the ground acceleration sampled at the controller's Δt:

* ``"foh"``: ``(A_u, E_1, E_0)`` of eqs. (20)-(22), the paper's idealised law;
* ``"zoh"``: ``(A_z, F_1, F_0)`` of :func:`~control_design.closed_loop.zoh_closed_loop`,
  the sampled-data law with the command held over each sample (the default:
  it is the reading that matches Table II best);
* uncontrolled (``design=None``): the same first-order hold with ``G = 0``
  (both evaluations coincide).

The control force is ``u[k] = G D z[k]`` and the outputs (roof absolute
acceleration, strokes, drifts, hydraulic power) follow from ``z``, ``u`` and
``w`` at the samples.

The engine is a *block-lifted* form of the recursion (see
:func:`lifted_recursion`): the same arithmetic as the step loop, reorganised
so that numpy does a handful of matrix products instead of 3,000 Python
iterations of a 12 x 12 product.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._validation import check_choice, check_finite_array, check_positive
from .closed_loop import foh_closed_loop, zoh_closed_loop
from .constants import DEFAULT_SAMPLING_PERIOD, N_STOREYS
from .discretize import foh_matrices
from .gain import GainDesign
from .model import HPAMDModel
from .records import GroundMotion, resample

__all__ = [
    "RESPONSE_EVALUATIONS",
    "DEFAULT_EVALUATION",
    "Response",
    "BatchResponse",
    "recursion_matrices",
    "lifted_recursion",
    "simulate",
    "simulate_batch",
    "prepare_record",
    "UNSTABLE_RADIUS",
]

#: Evaluations with a time-domain recursion (``"continuous"`` has none).
RESPONSE_EVALUATIONS = ("foh", "zoh")

#: The default evaluation of responses: it matches Table II best.
DEFAULT_EVALUATION = "zoh"

#: Spectral radius above which a closed loop counts as unstable.  The
#: AMD's rigid-body pole sits at z = 1; 1e-6 of growth a step is a factor
#: 1.003 over El Centro, far from the overflow of a truly unstable loop.
UNSTABLE_RADIUS = 1.0 + 1e-6

#: Steps per block of :func:`lifted_recursion`.  16 keeps each matrix
#: product below the size at which OpenBLAS starts threads: on a busy
#: 2-core machine a threaded 1e6-flop product can take 50x longer.
_BLOCK = 16


def recursion_matrices(
    design: GainDesign | None,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, F1, F0, K)`` of ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]``, ``u = K z``.

    Parameters
    ----------
    design : GainDesign or None
        The controller; ``None`` for the uncontrolled structure (``K = 0``).
    evaluation : {"foh", "zoh"}
    model : HPAMDModel, optional
        Required when ``design`` is None.
    dt : float, optional
        Sampling period for ``design=None`` (default 0.01 s).

    Returns
    -------
    A : ndarray, shape (12, 12)
    F1, F0 : ndarray, shape (12,)
    K : ndarray, shape (12,)
        ``G D`` (zero without control).
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    if design is None:
        if not isinstance(model, HPAMDModel):
            raise ValueError("model is required (an HPAMDModel) when design is None")
        step = check_positive("dt", DEFAULT_SAMPLING_PERIOD if dt is None else dt)
        fohm = foh_matrices(model.Ac, step)
        # G = 0: eq. (19) with A_u = A; the zoh loop is the same recursion.
        A = fohm.A
        F1 = (fohm.P1 + fohm.P2) @ model.Ec
        F0 = -fohm.P2 @ model.Ec
        K = np.zeros(A.shape[0])
    else:
        if not isinstance(design, GainDesign):
            raise ValueError("design must be a GainDesign or None")
        if design.gain.shape[0] != 1:
            raise ValueError("responses support one actuator (p = 1)")
        loop = foh_closed_loop if evaluation == "foh" else zoh_closed_loop
        A, F1, F0 = loop(design)
        K = design.state_gain[0]
    return A, F1[:, 0], F0[:, 0], np.array(K, dtype=float)


def _powers(A: np.ndarray, L: int) -> np.ndarray:
    """``A^0 .. A^L`` for a stack ``A`` (N, n, n) -> (N, L+1, n, n)."""
    N, n, _ = A.shape
    powers = np.empty((N, L + 1, n, n))
    powers[:, 0] = np.eye(n)
    for j in range(1, L + 1):
        powers[:, j] = A @ powers[:, j - 1]
    return powers


def _free_maps(powers: np.ndarray) -> np.ndarray:
    # [n, i, (j, m)] = (A^(j+1))[m, i], so that a row vector x times it gives
    # the free responses (A^(j+1) x)ᵀ of a block, j = 0..L-1, side by side.
    N, L1, n, _ = powers.shape
    return powers[:, 1:].transpose(0, 3, 1, 2).reshape(N, n, (L1 - 1) * n)


#: Below this many steps the block starts are stepped in Python.
_LOOP_STEPS = 24
#: Block of the vector recursion: its Toeplitz matrix is (8·n)², measured
#: fastest for n = 12.
_VECTOR_BLOCK = 8


def _vector_recursion(M: np.ndarray, g: np.ndarray, s0: np.ndarray) -> np.ndarray:
    """``s[k+1] = M s[k] + g[k]``, ``s[0] = s0``: returns ``s[0..K]``, (N, K+1, n).

    Lifted like :func:`lifted_recursion` (with a vector input, so the
    block-Toeplitz matrix is (L·n x L·n)) and applied to its own block starts
    until few enough remain to step in Python.
    """
    N, K, n = g.shape
    s = np.empty((N, K + 1, n))
    s[:, 0] = s0
    if K <= _LOOP_STEPS:
        MT = M.transpose(0, 2, 1)
        x = s0
        for k in range(K):
            x = (x[:, None, :] @ MT)[:, 0] + g[:, k]
            s[:, k + 1] = x
        return s
    L = _VECTOR_BLOCK
    n_blocks = -(-K // L)
    powers = _powers(M, L)
    # toeplitz[n, (c, q), (j, i)] = (M^(j-c))[i, q] for c <= j, else 0.
    lag = np.arange(L)[None, :] - np.arange(L)[:, None]  # [c, j] -> j - c
    blocks = powers[:, np.clip(lag, 0, None)]  # (N, c, j, i, q)
    blocks = np.where((lag >= 0)[None, :, :, None, None], blocks, 0.0)
    toeplitz = blocks.transpose(0, 1, 4, 2, 3).reshape(N, L * n, L * n)
    g_pad = np.zeros((N, n_blocks * L, n))
    g_pad[:, :K] = g
    forced = g_pad.reshape(N, n_blocks, L * n) @ toeplitz  # (N, blocks, L·n)
    starts = _vector_recursion(powers[:, L], forced[:, :-1, (L - 1) * n:], s0)
    exact = K == n_blocks * L
    body = s[:, 1:] if exact else np.empty((N, n_blocks * L, n))
    xi = body.reshape(N, n_blocks, L * n)  # a view: written in place
    np.matmul(starts, _free_maps(powers), out=xi)
    xi += forced
    if not exact:
        s[:, 1:] = body[:, :K]
    return s


def lifted_recursion(A, F1, F0, w, block: int = _BLOCK, z0=None) -> np.ndarray:
    """Solve ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]``, ``z[0] = z0``, for a batch.

    Parameters
    ----------
    A : array_like, shape (N, n, n) or (n, n)
    F1, F0 : array_like, shape (N, n) or (n,)
    w : array_like, shape (T,)
        The input, common to the batch.
    block : int
        Steps per block (see Notes).
    z0 : array_like, shape (N, n) or (n,), optional
        Initial state (default 0: at rest).

    Returns
    -------
    ndarray, shape (N, T, n) (or (T, n) for unbatched ``A``)

    Notes
    -----
    Why hand-written and not a library call: ``control.forced_response`` and
    ``scipy.signal.dlsim`` step through time in Python (about 3 µs a step),
    and a diagonalised ``scipy.signal.lfilter`` per mode fails for a
    defective ``A`` (the free AMD of the uncontrolled structure is a Jordan
    block at z = 1) and loses digits with ill-conditioned eigenvectors.
    Lifting is exact for any ``A``.

    With ``ξ[k] = z[k] - F1 w[k]`` the recursion is causal,
    ``ξ[k] = A ξ[k-1] + b w[k-1]`` with ``b = A F1 + F0`` and
    ``ξ[0] = z0 - F1 w[0]``.  Over a block of ``L`` steps from ``k0``::

        z[k0 + j] = A^j ξ[k0] + Σ_{c<j} A^(j-1-c) b w[k0 + c] + F1 w[k0 + j],

    for ``j = 1..L``: the forced part of every block is one product of the
    (blocks x L+1) matrix of inputs with the (L+1 x L·n) block-Toeplitz matrix
    of Markov parameters, the block starts ``ξ[k0]`` obey the same kind of
    recursion with ``A^L`` (solved by lifting again), and the free parts are
    one more product with ``[A; A²; ...; A^L]``.  The result equals the step
    loop to round-off (tested to 1e-9).
    """
    A = check_finite_array("A", A)
    single = A.ndim == 2
    if single:
        A = A[None]
    F1 = np.atleast_2d(check_finite_array("F1", F1))
    F0 = np.atleast_2d(check_finite_array("F0", F0))
    w = check_finite_array("w", w, ndim=1)
    if A.ndim != 3:
        raise ValueError(f"A must be (n, n) or (N, n, n), got shape {A.shape}")
    N, n, _ = A.shape
    if A.shape[2] != n or F1.shape != (N, n) or F0.shape != (N, n):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    if int(block) != block or block < 1:
        raise ValueError(f"block must be a positive integer, got {block!r}")
    z_init = np.zeros((N, n)) if z0 is None else np.broadcast_to(
        check_finite_array("z0", z0), (N, n))
    L = int(block)
    T = w.size
    n_blocks = max(1, -(-(T - 1) // L))

    b = np.einsum("nij,nj->ni", A, F1) + F0
    powers = _powers(A, L)
    markov = np.einsum("nmij,nj->nmi", powers[:, :L], b)  # (N, L, n): A^m b
    # toeplitz[n, c, (j, :)]: weight of w[k0 + c] (c = 0..L) in z[k0 + j + 1].
    lag = np.arange(L)[None, :] - np.arange(L + 1)[:, None]  # [c, j] -> j - c
    toeplitz = np.where((lag >= 0)[None, :, :, None], markov[:, np.clip(lag, 0, None)], 0.0)
    toeplitz[:, 1:][:, np.arange(L), np.arange(L)] += F1[:, None, :]  # feedthrough F1 w
    toeplitz = toeplitz.reshape(N, L + 1, L * n)

    w_pad = np.zeros(n_blocks * L + 1)
    w_pad[:T] = w
    inputs = np.empty((n_blocks, L + 1))  # row: w[k0 .. k0 + L]
    inputs[:, :L] = w_pad[:-1].reshape(n_blocks, L)
    inputs[:, L] = w_pad[L::L]
    forced = inputs @ toeplitz  # (N, blocks, L·n)

    # Block starts ξ[k0]: z[k0 + L] less its feedthrough F1 w[k0 + L].
    ends = forced[:, :-1, (L - 1) * n:] - w_pad[L:n_blocks * L:L][None, :, None] * F1[:, None]
    starts = _vector_recursion(powers[:, L], ends, z_init - F1 * w[0])

    z = np.empty((N, n_blocks * L + 1, n))
    z[:, 0] = z_init
    body = z[:, 1:].reshape(N, n_blocks, L * n)  # a view: written in place
    np.matmul(starts, _free_maps(powers), out=body)
    body += forced
    z = z[:, :T]
    return z[0] if single else z


def prepare_record(record: GroundMotion, dt: float) -> GroundMotion:
    """The record at the controller's Δt (linear interpolation if needed)."""
    if not isinstance(record, GroundMotion):
        raise ValueError("record must be a GroundMotion (see control_design.records)")
    dt = check_positive("dt", dt)
    if abs(record.dt - dt) <= 1e-9 * dt:
        return record
    return resample(record, dt)


@dataclass
class Response:
    """One earthquake time history.

    Attributes
    ----------
    model : HPAMDModel
    design : GainDesign or None
        None for the uncontrolled structure.
    evaluation : str
        ``"foh"`` or ``"zoh"``.
    record : GroundMotion
        The ground motion at the sampling period used.
    states : ndarray, shape (T, 12)
        ``z = [x_a, x_5..x_1, v_a, v_5..v_1]`` (m, m/s; relative to the ground).
    force : ndarray, shape (T,)
        Actuator force ``u[k] = G D z[k]`` (N); held over the sample for zoh.
    """

    model: HPAMDModel
    design: GainDesign | None
    evaluation: str
    record: GroundMotion
    states: np.ndarray
    force: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def controlled(self) -> bool:
        return self.design is not None

    @property
    def dt(self) -> float:
        return self.record.dt

    @property
    def time(self) -> np.ndarray:
        """Sample times (s)."""
        return self.record.time

    @property
    def ground_accel(self) -> np.ndarray:
        """ẍ_g (m/s²)."""
        return self.record.accel

    def state(self, name: str) -> np.ndarray:
        """One state by name (``"x_5"``) or alias (``"roof_velocity"``)."""
        return self.states[:, self.model.state_index(name)]

    @property
    def structure_displacements(self) -> np.ndarray:
        """x_5 .. x_1 (m), shape (T, 5)."""
        return self.states[:, 1:1 + N_STOREYS]

    @property
    def structure_velocities(self) -> np.ndarray:
        """ẋ_5 .. ẋ_1 (m/s), shape (T, 5)."""
        n = self.model.n_dof
        return self.states[:, n + 1:n + 1 + N_STOREYS]

    @property
    def roof_displacement(self) -> np.ndarray:
        """x_5 relative to the ground (m)."""
        return self.states[:, 1]

    @cached_property
    def roof_abs_accel(self) -> np.ndarray:
        """ẍ_5 + ẍ_g (m/s²) from eq. (2) at the samples."""
        cy, dy = self.model.output_matrices()
        row = self.model.output_names.index("roof_abs_accel")
        return self.states @ cy[row] + dy[row, 0] * self.force + dy[row, 1] * self.ground_accel

    @property
    def amd_stroke(self) -> np.ndarray:
        """Mass-block stroke x_a - x_5 (m)."""
        return self.states[:, 0] - self.states[:, 1]

    @property
    def actuator_stroke(self) -> np.ndarray:
        """Actuator stroke (x_a - x_5)/α (m)."""
        return self.amd_stroke / self.model.alpha

    @property
    def amd_relative_velocity(self) -> np.ndarray:
        """ẋ_a - ẋ_5 (m/s)."""
        n = self.model.n_dof
        return self.states[:, n] - self.states[:, n + 1]

    @property
    def power(self) -> np.ndarray:
        """Hydraulic power u (ẋ_a - ẋ_5)/α (W), the paper's section 4.3."""
        return self.force * self.amd_relative_velocity / self.model.alpha

    @property
    def drifts(self) -> np.ndarray:
        """Inter-storey drifts (m), shape (T, 5), storey 1 (ground-1f) to 5 (4f-roof)."""
        x = self.structure_displacements[:, ::-1]  # x_1 .. x_5
        return np.diff(x, axis=1, prepend=0.0)

    def label(self) -> str:
        if self.design is None:
            return "uncontrolled"
        from .constants import r_si_to_paper

        return (f"α = {self.model.alpha:g}, m_a = {self.model.mass:g} kg, "
                f"R = {r_si_to_paper(self.design.r):.3g}, {self.design.feedback} feedback, "
                f"{self.evaluation}")


@dataclass
class BatchResponse:
    """Time histories of many designs under one ground motion.

    Attributes
    ----------
    designs : list of GainDesign or None
    evaluation : str
    record : GroundMotion
    states : ndarray, shape (N, T, 12)
        NaN for an unstable closed loop.
    force : ndarray, shape (N, T)
    models : list of HPAMDModel
    stable : ndarray of bool, shape (N,)
        Spectral radius of the recursion at most :data:`UNSTABLE_RADIUS`.
    spectral_radius : ndarray, shape (N,)
    """

    designs: list
    models: list
    evaluation: str
    record: GroundMotion
    states: np.ndarray
    force: np.ndarray
    stable: np.ndarray
    spectral_radius: np.ndarray

    def __len__(self) -> int:
        return len(self.designs)

    def __getitem__(self, i: int) -> Response:
        return Response(model=self.models[i], design=self.designs[i],
                        evaluation=self.evaluation, record=self.record,
                        states=self.states[i], force=self.force[i],
                        extra={"stable": bool(self.stable[i]),
                               "spectral_radius": float(self.spectral_radius[i])})

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def _check_record(record: GroundMotion, dt: float) -> GroundMotion:
    return prepare_record(record, dt)


def simulate(
    design: GainDesign | None,
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> Response:
    """Earthquake response of one design (or of the uncontrolled structure).

    Parameters
    ----------
    design : GainDesign or None
        None: the uncontrolled structure of ``model``.
    record : GroundMotion
        Resampled to the design's Δt (or ``dt``) by linear interpolation if
        its own sampling period differs.
    evaluation : {"foh", "zoh"}
        Default ``"zoh"``.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None``; default 0.01 s.

    Returns
    -------
    Response

    Raises
    ------
    ValueError
        If the closed loop is unstable (spectral radius above
        :data:`UNSTABLE_RADIUS`): for instance the zoh evaluation of a small R.
    """
    batch = simulate_batch([design], record, evaluation, model=model, dt=dt)
    if not batch.stable[0]:
        raise ValueError(f"the {evaluation} closed loop is unstable (spectral radius "
                         f"{batch.spectral_radius[0]:.6f} > 1): increase R or reduce dt")
    return batch[0]


def simulate_batch(
    designs: Sequence[GainDesign | None],
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> BatchResponse:
    """Earthquake responses of many designs at once.

    All designs share one sampling period (the record is resampled once).
    ``None`` entries are the uncontrolled structure of ``model``.  Unstable
    closed loops are not an error here: their histories are NaN and
    ``stable`` is False.  Memory is ``N x T x 12`` floats (300 MB for 1,000
    El Centro responses); :func:`control_design.metrics.batch_metrics` works
    in chunks instead.

    Returns
    -------
    BatchResponse
    """
    designs = list(designs)
    if not designs:
        raise ValueError("designs must not be empty")
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    periods = {d.dt for d in designs if d is not None}
    if dt is not None:
        periods.add(check_positive("dt", dt))
    if len(periods) > 1:
        raise ValueError(f"designs must share one sampling period, got {sorted(periods)}")
    step = periods.pop() if periods else DEFAULT_SAMPLING_PERIOD
    rec = _check_record(record, step)
    mats = [recursion_matrices(d, evaluation, model=model, dt=step) for d in designs]
    A = np.stack([m[0] for m in mats])
    F1 = np.stack([m[1] for m in mats])
    F0 = np.stack([m[2] for m in mats])
    K = np.stack([m[3] for m in mats])
    # The uncontrolled frame is stable by Table I; its free AMD is a Jordan
    # block at z = 1, whose computed eigenvalues are only √ε accurate.
    radius = np.array([1.0 if d is None else float(np.max(np.abs(np.linalg.eigvals(a))))
                       for d, a in zip(designs, A, strict=True)])
    stable = radius <= UNSTABLE_RADIUS
    with np.errstate(over="ignore", invalid="ignore"):  # unstable loops blow up
        states = lifted_recursion(A, F1, F0, rec.accel)
        states[~stable] = np.nan
        force = np.einsum("ntj,nj->nt", states, K)
    models = [d.model if d is not None else model for d in designs]
    return BatchResponse(designs=designs, models=models, evaluation=evaluation,
                         record=rec, states=states, force=force, stable=stable,
                         spectral_radius=radius)
