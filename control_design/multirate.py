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

from .deprecation import renamed
from .gain import GainDesign
from .histories import TimeHistory
from .laws import law_for
from .loops import register_loop, step_hold
from .modes import (
    ModalAnalysis,
    Mode,
    classify_poles,
    match_mode_shapes,
    rigid_body_poles,
    structural_dofs,
    structural_shares,
)
from .signals import floor_signal
from .validation import check_choice, check_finite_array, check_nonnegative, check_positive
from .work_limits import check_count, steps_in

__all__ = [
    "SCHEMES",
    "MAX_COMMAND_GAINS",
    "MultirateLoop",
    "cosim_law",
    "latency_steps",
    "multirate_loop",
    "simulate_multirate",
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

    Parameters
    ----------
    delay : float
        τ (s).
    step : float
        h (s).

    Returns
    -------
    int
    """
    return max(1, math.ceil(delay / step - _TIME_RTOL))


@dataclass(frozen=True)
class MultirateLoop:
    """One sampled-data loop (k actuators; the paper: k = 1).

    Attributes
    ----------
    A, B, E : ndarray
        Zero-order hold of the plant over one step ``h`` (2 n_dof square,
        2 n_dof x k, 2 n_dof x 1).
    K : ndarray
        State gain ``G D`` (k x 2 n_dof).
    step, dt, delay : float
        ``h``, ``Δt = N h`` and the requested ``τ`` (s).
    ratio : int
        ``N``.
    latency : int
        ``L``: a command sampled at step ``j`` acts from step ``j + L``.
    offset : int
        ``o``: samples at ``j = kN + o``.
    scheme : str
    force_limit : float or ndarray
        Saturation of each command (N); ``inf`` for none.
    command_gains : tuple
        ``K_i`` on the controller's previous commands ``c_(k-i)``: floats for
        one actuator, k x k arrays for several.
    stroke_limit : float or ndarray
        End stops at ±S of each piston (mass block ±α S); ``inf`` for none.
    alpha : float or ndarray
    impulse : ndarray
        ``[0; M⁻¹B]``, the state change per unit impulse through each pulley
        (2 n_dof,) for one actuator, (2 n_dof, k) for several.
    stroke_rows, velocity_rows : tuple of ndarray
        ``(x_a, x_f)`` and ``(ẋ_a, ẋ_f)`` state indices of each AMD and its floor.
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
    stroke_rows: tuple = ((0,), (1,))
    velocity_rows: tuple = ((6,), (7,))

    @property
    def effective_delay(self) -> float:
        """Time from the sample of ``z`` to the command acting on the plant (s)."""
        return self.latency * self.step

    @property
    def n_inputs(self) -> int:
        return int(self.K.shape[0])

    def command_gain_blocks(self) -> np.ndarray:
        """``K_i`` as (L, k, k) blocks."""
        k = self.n_inputs
        return np.asarray(self.command_gains, float).reshape(-1, k, k)


def _per_actuator(name: str, value, k: int):
    items = [float(value)] if k == 1 else np.broadcast_to(np.asarray(value, float),
                                                          (k,)).tolist()
    if not all(x > 0 for x in items):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return items[0] if k == 1 else np.array(items)


def _command_gain_tuple(command_gains, k: int) -> tuple:
    cg = check_finite_array("command_gains", np.asarray(command_gains, float).ravel())
    if cg.size % (k * k):
        raise ValueError(f"command_gains: {k}x{k} blocks for {k} actuators, got {cg.size} "
                         f"numbers")
    blocks = cg.reshape(-1, k, k)
    if blocks.shape[0] > MAX_COMMAND_GAINS:
        raise ValueError(f"command_gains: at most {MAX_COMMAND_GAINS}, got {blocks.shape[0]}")
    return tuple(float(b[0, 0]) for b in blocks) if k == 1 else tuple(blocks)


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
    force_limit : float or sequence of float
        Saturation (N), > 0, for every actuator or one each; ``inf``
        (default) for none.
    command_gains : sequence
        ``K_i`` on the previous commands (at most :data:`MAX_COMMAND_GAINS`):
        floats for one actuator, k x k blocks for several.
    stroke_limit : float or sequence of float
        End stops of the pistons (m), > 0; ``inf`` (default) for none.

    Returns
    -------
    MultirateLoop
    """
    h = check_positive("step", step)
    model = design.model
    k = model.n_amds
    cg = _command_gain_tuple(command_gains, k)
    stroke_limit = _per_actuator("stroke_limit", stroke_limit, k)
    tau = check_nonnegative("delay", delay)
    check_choice("scheme", scheme, SCHEMES)
    force_limit = _per_actuator("force_limit", force_limit, k)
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
    A, B, E = step_hold(model, h)
    a = np.arange(k)
    f = k + np.array([model.amd_floor_index(j) for j in range(k)])
    return MultirateLoop(A=A, B=B, E=E, K=design.state_gain, step=h,
                         dt=design.dt, delay=tau, ratio=n, latency=latency,
                         offset=offset, scheme=scheme, force_limit=force_limit,
                         command_gains=cg, stroke_limit=stroke_limit,
                         alpha=float(model.alpha) if k == 1 else model.alphas.copy(),
                         impulse=model.Bc[:, 0].copy() if k == 1 else model.Bc.copy(),
                         stroke_rows=(a, f), velocity_rows=(a + model.n_dof, f + model.n_dof))


def cosim_law(design: GainDesign, step: float, delay: float, scheme: str = "jacobi",
              kind: str = "delay-aware"):
    """The delayed law of ``kind`` for the delay the co-simulated loop really has.

    A co-simulation applies a command ``L`` steps after the state it was
    computed from (:func:`multirate_loop`), so the delay-aware law is made
    for ``τ_eff = L h``, not for the requested ``τ``; its command gains are
    the controller FMU's ``command_gain_i``.

    Parameters
    ----------
    design : GainDesign
    step : float
        Communication step h (s).
    delay : float
        The requested delay τ (s).
    scheme : {"jacobi", "gauss-seidel"}
    kind : {"delay-aware", "paper"}

    Returns
    -------
    DelayedLaw
    """

    loop = multirate_loop(design, step, delay, scheme)
    law = law_for(design, loop.effective_delay, kind)
    if law.command_gain_blocks().shape[0] > MAX_COMMAND_GAINS:
        raise ValueError(f"delay: the co-simulated delay {loop.effective_delay:g} s needs "
                         f"{law.command_gain_blocks().shape[0]} command gains, the "
                         f"controller FMU has {MAX_COMMAND_GAINS}")
    return law


def _end_stops(loop: MultirateLoop, zn: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """The end stops of :mod:`control_design.saturation` at the end of one step ``h``.

    Several AMDs' stops are applied in turn (the step is short).
    """
    B = loop.B.reshape(loop.B.shape[0], -1)
    imp = loop.impulse.reshape(B.shape)
    s_lim = np.atleast_1d(loop.alpha * np.asarray(loop.stroke_limit))
    (sa, sf), (va, vf) = loop.stroke_rows, loop.velocity_rows
    for j in range(B.shape[1]):
        s = zn[sa[j]] - zn[sf[j]]
        if abs(s) > s_lim[j]:
            b_s = B[sa[j], j] - B[sf[j], j]
            f = (math.copysign(s_lim[j], s) - s) / b_s
            zn = zn + B[:, j] * f
            impulse = -(zn[va[j]] - zn[vf[j]]) / (imp[va[j], j] - imp[vf[j], j])
            zn = zn + imp[:, j] * impulse
            stop[j] = f + impulse / loop.step
    return zn


def simulate_multirate(loop: MultirateLoop, ground) -> TimeHistory:
    """Run the loop from rest under ground accelerations ``w_j`` held over each step.

    Parameters
    ----------
    loop : MultirateLoop
        The co-simulated loop (:func:`multirate_loop`).
    ground : array_like, shape (n,)
        ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.

    Returns
    -------
    TimeHistory
        On the grid ``t_j = j h``: ``states`` (n + 1, 2 n_dof) ``z_j``;
        ``force`` (n + 1,), or (n + 1, k) for k actuators, ``u_j`` the force
        held over ``[t_j, t_{j+1})`` (last entry: the force in effect at the
        end, N); ``ground`` (n,) ``w_j`` held over each step; ``stop_force``
        (its :attr:`~control_design.histories.TimeHistory.contact_force`)
        the mean end-stop force over each step, its impact included (N, 0
        without end stops).
    """
    w = check_finite_array("ground", ground, ndim=1)
    n = w.size
    p = loop.n_inputs
    A, E, K = loop.A, loop.E[:, 0], loop.K
    B = loop.B[:, 0] if p == 1 else loop.B
    lim = np.asarray(loop.force_limit, float)
    N, L, o = loop.ratio, loop.latency, loop.offset
    cg = loop.command_gain_blocks()
    history = [np.zeros(p)] * cg.shape[0]  # c_(k-1), c_(k-2), ...
    stops = bool(np.all(np.isfinite(np.atleast_1d(loop.stroke_limit))))
    z = np.zeros((n + 1, A.shape[0]))
    u = np.zeros((n + 1, p))
    stop = np.zeros((n + 1, p))
    pending: list[tuple[int, np.ndarray]] = []
    held = np.zeros(p)
    for j in range(n + 1):
        if j >= o and (j - o) % N == 0:
            # Row by row: each actuator's command is one dot product.
            c = np.array([float(Ki @ z[j]) for Ki in K])
            c = c + sum((Kc @ past for Kc, past in zip(cg, history, strict=True)), 0)
            c = np.clip(c, -lim, lim)
            if cg.shape[0]:
                history = [c] + history[:-1]
            pending.append((j + L, c))
        while pending and pending[0][0] <= j:
            held = pending.pop(0)[1]
        u[j] = held
        if j < n:
            zn = A @ z[j] + (B * held[0] if p == 1 else B @ held) + E * w[j]
            if stops:
                zn = _end_stops(loop, zn, stop[j])
            z[j + 1] = zn
    if p == 1:
        u, stop = u[:, 0], stop[:, 0]
    return TimeHistory(time=loop.step * np.arange(n + 1), state_history=z, force=u, ground=w,
                       contact_force=stop)


def lifted_matrix(loop: MultirateLoop) -> np.ndarray:
    """The loop's linear map (no saturation, no ground motion) over one period Δt.

    The state is ``X = [z_j; v_{j-1}, ..., v_{j-m}; c_{k-1}, ...]`` at a sample
    step ``j = kN + o``, with ``v`` the controller's undelayed output (the
    latest commands, held between samples), ``m = max(L, 1)`` and ``c`` the
    controller's previous commands (one per command gain): ``v_{j-L}`` is the
    force acting at step ``j``, so the commands in flight are part of the
    state.  The product of the ``N`` one-step maps of
    :func:`~control_design.loops.register_loop` is returned, size
    ``2 n_dof + (m + len(command_gains)) k``.

    Parameters
    ----------
    loop : MultirateLoop

    Returns
    -------
    ndarray
    """
    cg = loop.command_gain_blocks()
    return register_loop((loop.A, loop.B, None), loop.K, cg, whole=loop.latency,
                         ratio=loop.ratio, slots=max(loop.latency, 1),
                         history=cg.shape[0])[0]


def multirate_modes(design: GainDesign, step: float, delay: float,
                    scheme: str = "jacobi", n_modes: int | None = None,
                    command_gains=()) -> ModalAnalysis:
    """Closed-loop modes of the co-simulated loop, from :func:`lifted_matrix`.

    Poles ``z`` of the lifted map are per controller period; ``s = ln z / Δt``.
    Each of the frame's ``n_modes`` modes is the pole whose eigenvector's
    floor displacements best match the frame's undamped mode shape (modal
    assurance criterion); every other pole (delay-induced pairs, real poles)
    is in ``extra``, the register's zero poles are left out and the AMD's
    rigid-body pole (z = 1) is marginal and kept apart.

    Parameters
    ----------
    design : GainDesign
    step : float
        Communication step h (s).
    delay : float
        τ (s).
    scheme : {"jacobi", "gauss-seidel"}
    n_modes : int, optional
        The frame's modes to match (default: its storeys).
    command_gains : sequence, optional
        ``K_i`` of the delay-aware law (default none).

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
    share = structural_shares(vectors[:nz], masses, structural_dofs(model))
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
    # mode: each of the frame's modes takes its best shape match instead.
    chosen = match_mode_shapes(vectors, upper, model, n_modes)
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


def response_outputs(design: GainDesign, response: TimeHistory) -> dict:
    """The structure FMU's outputs computed from :func:`simulate_multirate`'s histories.

    Parameters
    ----------
    design : GainDesign
        The design of the co-simulated loop.
    response : TimeHistory
        :func:`simulate_multirate` of it.

    Returns
    -------
    dict of str -> ndarray
        Same names and definitions as the FMU: displacements (m) and
        velocities (m/s) at ``t_j``; the roof absolute acceleration (m/s²) at
        ``t_j`` with the inputs held over the step that ended there (0 at
        ``t_0``); each AMD's velocity, displacement and stroke (suffixed
        ``_j`` for several AMDs).
    """
    model = design.model
    z = response.states
    k, n = model.n_amds, model.n_floors
    i_r = model.state_index(floor_signal("displacement", n, n))
    v_r = model.state_index(floor_signal("velocity", n, n))
    acc = np.zeros(z.shape[0])
    through_pulley = response.force[:-1]
    if response.stop_force is not None:
        through_pulley = through_pulley + response.stop_force[:-1]
    forcing = (model.Bc[v_r, 0] * through_pulley if k == 1
               else through_pulley @ model.Bc[v_r])
    acc[1:] = z[1:] @ model.Ac[v_r] + forcing + (model.Ec[v_r, 0] + 1.0) * response.ground
    floors = k + np.array([model.amd_floor_index(j) for j in range(k)])
    amd = range(k)
    return {"roof_velocity": z[:, v_r],
            **dict(zip(model.amd_names("amd_velocity"), z[:, model.n_dof:][:, amd].T,
                       strict=True)),
            "roof_displacement": z[:, i_r], "roof_absolute_acceleration": acc,
            **dict(zip(model.amd_names("amd_displacement"), z[:, amd].T, strict=True)),
            **dict(zip(model.amd_names("amd_stroke"), (z[:, amd] - z[:, floors]).T,
                       strict=True))}


__getattr__ = renamed(__name__, {
    "MultirateResponse": (TimeHistory, "control_design.histories.TimeHistory"),
})
