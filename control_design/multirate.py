"""The sampled-data loop of a co-simulation: plant step h, controller period Δt, delay τ.

A co-simulation of the structure and controller FMUs is a multi-rate
discrete system on the grid ``t_j = j·h``:

* the plant holds both inputs over ``[t_j, t_{j+1})``:
  ``z_{j+1} = A_h z_j + B_h u_j + E_h w_j`` (exact zero-order hold);
* the controller samples ``z`` at the steps ``j = kN + o`` (``N = Δt/h``) and
  its command ``c_k = sat(G D z_j + Σ_i K_i c_(k-i))`` acts from step ``j + L``
  on, held until the next command (the command gains ``K_i`` of the
  delay-aware law, :func:`cosim_law`; zero for the paper's law);
* the structure's end stops (optional, ``stroke_limit``) hold the piston at
  ±S at the end of each step, as :mod:`control_design.saturation` does at each
  sample.

The latency ``L`` (in steps) and the sampling offset ``o`` depend on the
delay and on how the master couples the two FMUs (see :data:`SCHEMES`):

* ``"jacobi"`` (fmpy master, FMU container default, libcosim): both FMUs step
  with the other's outputs of the previous communication point: ``o = 0``,
  ``L = d = max(1, ⌈τ/h⌉)``;
* ``"gauss-seidel"`` (container ``sequential`` mode, structure first): the
  controller reads the outputs the structure has just computed, one step
  ahead of its own clock: ``o = 1``, ``L = d - 1``.

:func:`simulate_multirate` runs the loop (with saturation);
:func:`lifted_matrix` is its linear map over one controller period (the
state includes the commands in flight) and :func:`multirate_modes` its
modal analysis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .discretize import zoh_matrices
from .gain import GainDesign
from .laws import law_for
from .modes import ModalAnalysis, Mode, classify_poles, rigid_body_poles, structural_shares
from .validation import (
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
)
from .work_limits import check_count, steps_in

__all__ = [
    "SCHEMES",
    "MAX_COMMAND_GAINS",
    "MultirateLoop",
    "cosim_law",
    "latency_steps",
    "multirate_loop",
    "simulate_multirate",
    "MultirateResponse",
    "lifted_matrix",
    "multirate_modes",
    "response_outputs",
]


SCHEMES = ("jacobi", "gauss-seidel")

#: Command gains the controller FMU carries (delays up to 4 samples).
MAX_COMMAND_GAINS = 4

#: Relative tolerance of "h divides Δt" (the controller FMU uses the same).
_TIME_RTOL = 1e-9


def latency_steps(delay: float, step: float) -> int:
    """``d = max(1, ⌈τ/h⌉)``: steps from a sample to its command in a Jacobi master.

    FMI 2.0 co-simulation has no direct feedthrough: an output computed from
    inputs set at ``t`` is available to the master at ``t + h`` at the
    earliest, so no delay below one communication step can be realised.
    """
    return max(1, math.ceil(delay / step - _TIME_RTOL))


@dataclass(frozen=True)
class MultirateLoop:
    """One sampled-data loop.

    Attributes
    ----------
    A, B, E : ndarray
        Zero-order hold of the plant over one step ``h`` (12x12, 12x1, 12x1).
    K : ndarray
        State gain ``G D`` (1x12).
    step, dt, delay : float
        ``h``, ``Δt = N h`` and the requested ``τ`` (s).
    ratio : int
        ``N``.
    latency : int
        ``L``: a command sampled at step ``j`` acts from step ``j + L``.
    offset : int
        ``o``: samples at ``j = kN + o``.
    scheme : str
    force_limit : float
        Saturation of the command (N); ``inf`` for none.
    command_gains : tuple of float
        ``K_i`` on the controller's previous commands ``c_(k-i)``.
    stroke_limit : float
        End stops at ±S of the piston (mass block ±α S); ``inf`` for none.
    impulse : ndarray
        ``[0; M⁻¹B]``, the state change per unit impulse through the pulley.
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    K: np.ndarray
    step: float
    dt: float
    delay: float
    ratio: int
    latency: int
    offset: int
    scheme: str
    force_limit: float
    command_gains: tuple = ()
    stroke_limit: float = math.inf
    alpha: float = 1.0
    impulse: np.ndarray | None = None

    @property
    def effective_delay(self) -> float:
        """Time from the sample of ``z`` to the command acting on the plant (s)."""
        return self.latency * self.step


def multirate_loop(design: GainDesign, step: float, delay: float,
                   scheme: str = "jacobi", force_limit: float = math.inf,
                   command_gains=(), stroke_limit: float = math.inf) -> MultirateLoop:
    """The loop of ``design`` co-simulated with step ``step`` and delay ``delay``.

    Parameters
    ----------
    design : GainDesign
        Gain ``G`` and sampling period ``Δt = design.dt``.
    step : float
        Communication step ``h`` (s); must divide ``Δt``.
    delay : float
        The controller's delay parameter ``τ`` (s), >= 0.
    scheme : {"jacobi", "gauss-seidel"}
        How the master couples the FMUs (module docs).
    force_limit : float
        Saturation (N), > 0; ``inf`` (default) for none.
    command_gains : sequence of float
        ``K_i`` on the previous commands (at most :data:`MAX_COMMAND_GAINS`).
    stroke_limit : float
        End stops of the piston (m), > 0; ``inf`` (default) for none.
    """
    h = check_positive("step", step)
    cg = tuple(float(k) for k in check_finite_array("command_gains",
                                                    list(np.ravel(command_gains))))
    if len(cg) > MAX_COMMAND_GAINS:
        raise ValueError(f"command_gains: at most {MAX_COMMAND_GAINS}, got {len(cg)}")
    if not (stroke_limit > 0):
        raise ValueError(f"stroke_limit must be positive, got {stroke_limit!r}")
    tau = check_nonnegative("delay", delay)
    check_choice("scheme", scheme, SCHEMES)
    if not (force_limit > 0):
        raise ValueError(f"force_limit must be positive, got {force_limit!r}")
    ratio = design.dt / h
    check_count("substeps", ratio, f"communication steps per dt = {design.dt:g} s",
                f"step = {h:g} s")
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _TIME_RTOL * max(1.0, ratio):
        raise ValueError(f"step {h:g} s does not divide the sampling period {design.dt:g} s")
    check_count("delay_samples", steps_in(tau, h, _TIME_RTOL),
                f"communication steps of {h:g} s", f"delay = {tau:g} s")
    d = latency_steps(tau, h)
    latency, offset = (d, 0) if scheme == "jacobi" else (d - 1, 1)
    model = design.model
    A, BE = zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), h)
    return MultirateLoop(A=A, B=BE[:, :1], E=BE[:, 1:], K=design.state_gain, step=h,
                         dt=design.dt, delay=tau, ratio=n, latency=latency,
                         offset=offset, scheme=scheme, force_limit=float(force_limit),
                         command_gains=cg, stroke_limit=float(stroke_limit),
                         alpha=float(model.alpha), impulse=model.Bc[:, 0].copy())


def cosim_law(design: GainDesign, step: float, delay: float, scheme: str = "jacobi",
              kind: str = "delay-aware"):
    """The delayed law of ``kind`` for the delay the co-simulated loop really has.

    A co-simulation applies a command ``L`` steps after the state it was
    computed from (:func:`multirate_loop`), so the delay-aware law is made
    for ``τ_eff = L h``, not for the requested ``τ``; its command gains are
    the controller FMU's ``command_gain_i``.
    """

    loop = multirate_loop(design, step, delay, scheme)
    law = law_for(design, loop.effective_delay, kind)
    if law.command_gains.size > MAX_COMMAND_GAINS:
        raise ValueError(f"delay: the co-simulated delay {loop.effective_delay:g} s needs "
                         f"{law.command_gains.size} command gains, the controller FMU has "
                         f"{MAX_COMMAND_GAINS}")
    return law


@dataclass
class MultirateResponse:
    """Time histories of :func:`simulate_multirate` on the grid ``t_j = j h``.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
    states : ndarray, shape (n + 1, 12)
        ``z_j``.
    force : ndarray, shape (n + 1,)
        ``u_j``, the force held over ``[t_j, t_{j+1})`` (last entry: the
        force in effect at the end).
    ground : ndarray, shape (n,)
        ``w_j`` held over each step.
    stop_force : ndarray, shape (n + 1,)
        Mean end-stop force over each step (its impact included), 0 without
        end stops.
    """

    time: np.ndarray
    states: np.ndarray
    force: np.ndarray
    ground: np.ndarray
    stop_force: np.ndarray | None = None


def simulate_multirate(loop: MultirateLoop, ground) -> MultirateResponse:
    """Run the loop from rest under ground accelerations ``w_j`` held over each step.

    Parameters
    ----------
    loop : MultirateLoop
    ground : array_like, shape (n,)
        ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.
    """
    w = check_finite_array("ground", ground, ndim=1)
    n = w.size
    A, B, E, K = loop.A, loop.B[:, 0], loop.E[:, 0], loop.K[0]
    lim = loop.force_limit
    N, L, o = loop.ratio, loop.latency, loop.offset
    cg = loop.command_gains
    history = [0.0] * len(cg)  # c_(k-1), c_(k-2), ...
    stops = math.isfinite(loop.stroke_limit)
    if stops:
        s_lim = loop.alpha * loop.stroke_limit
        imp = loop.impulse
        b_s, c_imp = B[0] - B[1], imp[6] - imp[7]
    z = np.zeros((n + 1, A.shape[0]))
    u = np.zeros(n + 1)
    stop = np.zeros(n + 1)
    pending: list[tuple[int, float]] = []
    held = 0.0
    for j in range(n + 1):
        if j >= o and (j - o) % N == 0:
            c = float(K @ z[j]) + sum(k * p for k, p in zip(cg, history, strict=True))
            c = float(np.clip(c, -lim, lim))
            if cg:
                history = [c] + history[:-1]
            pending.append((j + L, c))
        while pending and pending[0][0] <= j:
            held = pending.pop(0)[1]
        u[j] = held
        if j < n:
            zn = A @ z[j] + B * held + E * w[j]
            if stops:
                # The end stop of control_design.saturation, at each step h.
                s = zn[0] - zn[1]
                if abs(s) > s_lim:
                    f = (math.copysign(s_lim, s) - s) / b_s
                    zn = zn + B * f
                    impulse = -(zn[6] - zn[7]) / c_imp
                    zn = zn + imp * impulse
                    stop[j] = f + impulse / loop.step
            z[j + 1] = zn
    return MultirateResponse(time=loop.step * np.arange(n + 1), states=z, force=u, ground=w,
                             stop_force=stop)


def lifted_matrix(loop: MultirateLoop) -> np.ndarray:
    """The loop's linear map (no saturation, no ground motion) over one period Δt.

    The state is ``X = [z_j; v_{j-1}, ..., v_{j-m}]`` at a sample step
    ``j = kN + o``, with ``v`` the controller's undelayed output (the latest
    command, held between samples) and ``m = max(L, 1)``: ``v_{j-L}`` is the
    force acting at step ``j``, so the commands in flight are part of the
    state.  The product of the ``N`` one-step maps is returned, size
    ``12 + m``.
    """
    n = loop.A.shape[0]
    L = loop.latency
    m = max(L, 1)
    cg = np.asarray(loop.command_gains, float)
    p0 = n + m  # the controller's previous commands c_(k-1).. follow the register
    size = p0 + cg.size

    def step_map(sample: bool) -> np.ndarray:
        # v_j = K z_j + Σ K_i c_(k-i) (sample) or v_{j-1} (hold); u_j = v_{j-L};
        # z_{j+1} = A z_j + B u_j; register <- [v_j, v_{j-1}, ..., v_{j-m+1}];
        # at a sample the previous commands shift in v_j, else they are held.
        v_row = np.zeros(size)
        if sample:
            v_row[:n] = loop.K[0]
            v_row[p0:] = cg
        else:
            v_row[n] = 1.0
        u_row = v_row if L == 0 else np.eye(size)[n + L - 1]
        M = np.zeros((size, size))
        M[:n, :n] = loop.A
        M[:n] += np.outer(loop.B[:, 0], u_row)
        M[n] = v_row
        for i in range(1, m):
            M[n + i, n + i - 1] = 1.0
        if cg.size:
            if sample:
                M[p0] = v_row
                for i in range(1, cg.size):
                    M[p0 + i, p0 + i - 1] = 1.0
            else:
                M[p0:, p0:] = np.eye(cg.size)
        return M

    lifted = step_map(True)
    hold = step_map(False)
    for _ in range(loop.ratio - 1):
        lifted = hold @ lifted
    return lifted


def multirate_modes(design: GainDesign, step: float, delay: float,
                    scheme: str = "jacobi", n_modes: int = 5,
                    command_gains=()) -> ModalAnalysis:
    """Closed-loop modes of the co-simulated loop, from :func:`lifted_matrix`.

    Poles ``z`` of the lifted map are per controller period; ``s = ln z / Δt``.
    Each of the frame's ``n_modes`` modes is the pole whose eigenvector's
    floor displacements best match the frame's undamped mode shape (modal
    assurance criterion); every other pole (delay-induced pairs, real poles)
    is in ``extra``, the register's zero poles are left out and the AMD's
    rigid-body pole (z = 1) is marginal and kept apart.

    Returns
    -------
    ModalAnalysis
        ``evaluation="cosim"``; ``info`` holds ``step``, ``delay``,
        ``effective_delay``, ``scheme``, ``latency_steps``.
    """
    loop = multirate_loop(design, step, delay, scheme, command_gains=command_gains)
    A = lifted_matrix(loop)
    dt = loop.dt
    model = design.model
    nz = loop.A.shape[0]
    poles, vectors = np.linalg.eig(A)
    masses = np.diag(model.M)
    share = structural_shares(vectors[:nz], masses, np.arange(masses.size) > 0)
    with np.errstate(divide="ignore", invalid="ignore"):  # register poles at z = 0
        s = np.log(poles.astype(complex)) / dt
    rigid = rigid_body_poles(poles, dt)
    # Eigenvalues at 0 come from the delay register and the hold; they carry
    # no dynamics and are left out of the tables.
    null = np.abs(poles) < 1e-12
    radius = float(np.max(np.abs(poles)))
    stable = bool(np.all(np.abs(poles[~rigid]) < 1.0))

    def to_mode(i: int) -> Mode:
        return Mode.from_pole(s[i], poles[i], share[i])

    upper, others = classify_poles(poles, exclude=rigid | null)
    # The delay adds poles whose eigenvectors move the frame too, so the
    # energy share of modal_analysis can rank one above the AMD-heavy first
    # mode.  Instead each of the frame's modes (Table I's shapes) takes the
    # pole whose floor displacements match its shape best (modal assurance
    # criterion), the best matches first, each pole once.
    _, shapes = scipy.linalg.eigh(model.Ks, model.Ms)
    floors = slice(1, 1 + shapes.shape[0])
    phi = vectors[floors][:, upper]
    norms = np.sum(np.abs(phi) ** 2, axis=0)
    mac = np.abs(shapes.T @ phi) ** 2 / (np.sum(shapes ** 2, axis=0)[:, None]
                                         * np.where(norms > 0, norms, 1.0)[None, :])
    chosen: list[int] = []
    taken_modes: set[int] = set()
    for flat in np.argsort(-mac, axis=None):
        mode, col = divmod(int(flat), len(upper))
        if len(chosen) == min(n_modes, shapes.shape[1], len(upper)):
            break
        if mode in taken_modes or upper[col] in chosen:
            continue
        taken_modes.add(mode)
        chosen.append(upper[col])
    chosen.sort(key=lambda i: abs(s[i]))
    rest = [i for i in upper if i not in chosen] + others
    extra = [to_mode(i) for i in sorted(rest, key=lambda i: abs(s[i]))]
    result = ModalAnalysis(modes=[to_mode(i) for i in chosen],
                           rigid_body=[complex(p) for p in poles[rigid]], extra=extra,
                           poles=poles, spectral_radius=radius, stable=stable,
                           evaluation="cosim", dt=dt)
    result.info.update(step=loop.step, delay=loop.delay, effective_delay=loop.effective_delay,
                       scheme=scheme, latency_steps=loop.latency, ratio=loop.ratio,
                       gain=design.gain.tolist(), command_gains=list(loop.command_gains))
    return result


def response_outputs(design: GainDesign, response: MultirateResponse) -> dict:
    """The structure FMU's outputs computed from a :class:`MultirateResponse`.

    Same names and definitions as the FMU: displacements and velocities at
    ``t_j``; the roof absolute acceleration at ``t_j`` with the inputs held
    over the step that ended there (0 at ``t_0``).
    """
    model = design.model
    z = response.states
    i_a, i_5 = model.state_index("amd_displacement"), model.state_index("roof_displacement")
    v_a, v_5 = model.state_index("amd_velocity"), model.state_index("roof_velocity")
    acc = np.zeros(z.shape[0])
    through_pulley = response.force[:-1]
    if response.stop_force is not None:
        through_pulley = through_pulley + response.stop_force[:-1]
    acc[1:] = (z[1:] @ model.Ac[v_5] + model.Bc[v_5, 0] * through_pulley
               + (model.Ec[v_5, 0] + 1.0) * response.ground)
    return {"roof_velocity": z[:, v_5], "amd_velocity": z[:, v_a],
            "roof_displacement": z[:, i_5], "roof_absolute_acceleration": acc,
            "amd_displacement": z[:, i_a], "amd_stroke": z[:, i_a] - z[:, i_5]}
