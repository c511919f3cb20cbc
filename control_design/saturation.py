"""Actuator limits and the saturating response engine.

The MTS 244.11 of the paper (section 2.1) limits three things, all at the
actuator piston (the mass block sees α times the stroke and velocity):

* **force**: ``|u| <= F`` (1.5 t), applied by the controller to its command
  (``u_k = sat(K ξ_k)``; a delayed law keeps the saturated commands in flight);
* **velocity** (servo-valve flow): ``|ẋ_a - ẋ_5| / α <= V``.  When the held
  force would carry the piston past ``V`` by the end of a sample, the valve
  passes no more flow: the actuator delivers, over that sample, the force
  nearest to its command that ends the sample at ``±V`` (never beyond ``±F``);
* **stroke** (end stops): ``|x_a - x_5| / α <= S``.  A mechanical stop, acting
  through the pulley block like the actuator, with no force limit: when a
  sample would end past ``±S`` the stop force over the sample puts it at ``±S``
  and a plastic impact at the end of the sample brings the relative velocity
  to zero.  The mass stays at the stop while the loads push it there.

Limits are enforced at the sample instants (Δt = 10 ms); docs/LIMITS.md
derives the figures and says what happens between samples.

The engine has two paths.  A linear response (:func:`~control_design.metrics.
lifted_recursion`, fast and exact) is computed first; if no limit binds it is
the answer.  Otherwise a step loop (the lifted form cannot saturate) takes
over from the first sample at which a limit binds, starting from the linear
state there, vectorised over a batch of designs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .actuator import MTS244, ActuatorLimits
from .discretize import zoh_matrices
from .gain import GainDesign
from .laws import DelayedLaw, paper_law
from .lifted import UNSTABLE_RADIUS, lifted_recursion
from .loops import DelayedLoop, delayed_loop
from .records import GroundMotion
from .response import Response, prepare_record
from .validation import check_choice, check_finite_array

__all__ = ["OpenLoops", "ENGINES", "LimitedResponse", "saturating_recursion", "simulate_limited",
           "simulate_limited_batch"]


#: ``"auto"``: the linear response unless a limit binds; ``"step"``: always
#: the step loop (for checks: it equals the linear response when nothing binds).
ENGINES = ("auto", "step")


@dataclass(frozen=True)
class _Loop:
    """Open loop ``ξ_k = Φ ξ_{k-1} + Γ u_{k-1} + F1 w_k + F0 w_{k-1}`` of one design."""

    loop: DelayedLoop
    design: GainDesign
    law: DelayedLaw
    Bd: np.ndarray  # (12,): plant zoh input over one sample
    noise_gain: np.ndarray  # (r,): G, on the measured outputs


def _open_loop(design: GainDesign, law: DelayedLaw | None, cache: dict) -> _Loop:
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign")
    if design.gain.shape[0] != 1:
        raise ValueError("responses support one actuator (p = 1)")
    law = paper_law(design, 0.0) if law is None else law
    if not isinstance(law, DelayedLaw):
        raise ValueError("law must be a DelayedLaw (control_design.laws) or None")
    model = design.model
    key = (id(model), design.dt)
    if key not in cache:  # designs of a study share their model: one exponential each
        cache[key] = (model, zoh_matrices(model.Ac, model.Bc, design.dt))
    Bd = cache[key][1][1]
    # The zoh loop (delay 0) with the design's own hold, or the delayed loop.
    loop = delayed_loop(model, design.dt, law, foh=design.foh if law.delay == 0 else None)
    return _Loop(loop=loop, design=design, law=law, Bd=Bd[:, 0],
                 noise_gain=np.asarray(law.output_gain, float)[0])


#: The arrays of a :class:`LimitedResponse` beyond a :class:`Response`'s.
_LIMITED_FIELDS = ("limits", "law", "engine", "xi", "command", "controller_force",
                   "flow_correction", "end_stop_force", "force_saturated", "velocity_limited",
                   "at_end_stop", "velocity_unheld")


class LimitedResponse(Response):
    """A :class:`~control_design.response.Response` of the saturating engine.

    ``force[k]`` is the actuator force at the piston as the sample that
    starts at ``t_k`` begins: the command acting then (``u_k`` without
    delay, a command in flight with one), saturated, less what the flow
    limit takes away over that sample.  The end-stop force is not part of it
    (it is in ``end_stop_force`` and in the roof acceleration).  Arrays have
    one value per sample.

    Attributes
    ----------
    limits : ActuatorLimits or None
    law : DelayedLaw
    engine : str
        ``"linear"`` (no limit bound) or ``"step"``.
    xi : ndarray, shape (T, 2 n_dof + L)
        The loop state, plant states then the L commands in flight.
    command : ndarray, shape (T,)
        The controller's command before saturation, ``K ξ_k`` (+ ``G n_k``).
    controller_force : ndarray, shape (T,)
        The command after saturation (the controller's output).
    flow_correction : ndarray, shape (T,)
        Force given up to the flow limit over the sample (N, <= 0 in effect).
    end_stop_force : ndarray, shape (T,)
        Mean force of the end stop over the sample, the end-of-sample impact
        included (N).
    force_saturated, velocity_limited, at_end_stop, velocity_unheld : ndarray of bool
        Which limit acted in the sample; ``velocity_unheld`` marks samples in
        which even ``±F`` could not hold the flow limit (the velocity then
        exceeds V at the end of the sample).
    """

    def __init__(self, *, limits: ActuatorLimits | None = None,
                 law: DelayedLaw | None = None, engine: str = "linear", **arrays) -> None:
        self.limits, self.law, self.engine = limits, law, engine
        for name in _LIMITED_FIELDS[3:]:
            setattr(self, name, arrays.pop(name, None))
        super().__init__(**arrays)

    @property
    def actuator_velocity(self) -> np.ndarray:
        """Piston velocity (ẋ_a - ẋ_5)/α (m/s)."""
        return self.amd_relative_velocity / self.model.alpha


def _stack(loops: Sequence[_Loop]) -> dict:
    n_xi = {lp.loop.A.shape[0] for lp in loops}
    slots = {(lp.loop.n_in_flight, lp.loop.end_slot) for lp in loops}
    dts = {lp.design.dt for lp in loops}
    if len(n_xi) > 1 or len(slots) > 1 or len(dts) > 1:
        raise ValueError("designs of one batch must share Δt and the delay structure")
    n_in_flight, end_slot = slots.pop()
    n = loops[0].design.model.Ac.shape[0]
    return {
        "Phi": np.stack([lp.loop.Phi for lp in loops]),
        "Gamma": np.stack([lp.loop.Gamma[:, 0] for lp in loops]),
        "K": np.stack([lp.loop.K[0] for lp in loops]),
        "F1": np.stack([lp.loop.F1[:, 0] for lp in loops]),
        "F0": np.stack([lp.loop.F0[:, 0] for lp in loops]),
        "Bd": np.stack([lp.Bd for lp in loops]),
        "impulse": np.stack([lp.design.model.Bc[:, 0] for lp in loops]),
        "alpha": np.array([lp.design.model.alpha for lp in loops]),
        # The command acting as a sample starts: the oldest one in flight.
        "slots": (n + n_in_flight - 1 if n_in_flight else None, end_slot),
        "dt": dts.pop(),
    }


@dataclass(frozen=True)
class OpenLoops:
    """Open loops ``ξ_k = Φ ξ_{k-1} + Γ u_{k-1} + F1 w_k + F0 w_{k-1}``, ``u = sat(K ξ)``.

    The first 12 entries of ξ are the plant's ``[x_a, x_5..x_1, ẋ_a, ẋ_5..ẋ_1]``.

    Attributes
    ----------
    Phi : ndarray, shape (N, m, m)
    Gamma, K, F1, F0 : ndarray, shape (N, m)
    Bd : ndarray, shape (N, 12)
        The plant's zero-order-hold input over one sample (the stop and flow
        forces enter through it).
    impulse : ndarray, shape (N, 12)
        ``[0; M⁻¹B]``: the change of state per unit impulse through the pulley.
    alpha : ndarray, shape (N,)
    slots : (int or None, int or None)
        Indices in ``ξ_{k-1}`` of the commands acting at the start and at the
        end of the sample that follows (None: the new command itself).
    dt : float
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    K: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    Bd: np.ndarray
    impulse: np.ndarray
    alpha: np.ndarray
    slots: tuple
    dt: float


def saturating_recursion(loops: OpenLoops, w, limits, xi0, start: int,
                         extra_command=None) -> dict:
    """The step loop with force, flow and end-stop limits, for a batch.

    Parameters
    ----------
    loops : OpenLoops
    w : ndarray, shape (T,)
        Ground acceleration at the samples.
    limits : ActuatorLimits
    xi0 : ndarray, shape (N, m)
        ``ξ_start``.
    start : int
        Sample of ``xi0``; samples after it are computed.
    extra_command : ndarray, shape (N, T), optional
        Added to ``K ξ_k`` (sensor noise through the gain).

    Returns
    -------
    dict of arrays
        ``xi`` (N, T, m) for samples ``start..T-1`` (earlier ones zero), and
        per sample (N, T): ``command`` (before saturation), ``controller``
        (after), ``force`` (at the piston as the sample starts, the flow
        correction included), ``flow``, ``stop`` (mean end-stop force over
        the sample) and the flags ``force_sat``, ``vel_lim``, ``stop_hit``,
        ``unheld``.
    """
    Phi, Gamma, K, F1, F0 = loops.Phi, loops.Gamma, loops.K, loops.F1, loops.F0
    Bd, impulse, alpha, slots, dt = loops.Bd, loops.impulse, loops.alpha, loops.slots, loops.dt
    N, m, _ = Phi.shape
    T = w.size
    F, S, V = limits.bounds()
    s_lim, v_lim = alpha * S, alpha * V  # at the mass block
    # Indices of x_a, x_5, ẋ_a, ẋ_5 in ξ.
    ia, i5, iva, iv5 = 0, 1, 6, 7
    b_s = Bd[:, ia] - Bd[:, i5]
    b_v = Bd[:, iva] - Bd[:, iv5]
    c_imp = impulse[:, iva] - impulse[:, iv5]
    Bd_x = np.zeros((N, m))
    Bd_x[:, :12] = Bd
    imp_x = np.zeros((N, m))
    imp_x[:, :12] = impulse
    PhiT = Phi.transpose(0, 2, 1)
    first_slot, end_slot = slots
    out = {"xi": np.zeros((N, T, m))}
    for key in ("command", "controller", "force", "flow", "stop"):
        out[key] = np.zeros((N, T))
    for key in ("force_sat", "vel_lim", "stop_hit", "unheld"):
        out[key] = np.zeros((N, T), bool)
    xi = np.array(xi0, float)
    out["xi"][:, start] = xi
    extra = None if extra_command is None else np.asarray(extra_command, float)
    # Written as a loop over samples, vectorised over the batch: the lifted
    # engine cannot saturate, and python-control has no saturating stepper.
    for k in range(start + 1, T + 1):
        uc = np.einsum("nj,nj->n", K, xi)
        if extra is not None:
            uc = uc + extra[:, k - 1]
        u = np.clip(uc, -F, F)
        acting = u if first_slot is None else xi[:, first_slot]
        out["command"][:, k - 1] = uc
        out["controller"][:, k - 1] = u
        out["force_sat"][:, k - 1] = u != uc
        if k == T:  # the last sample: nothing follows it
            out["force"][:, k - 1] = acting
            break
        xn = (xi[:, None, :] @ PhiT)[:, 0] + Gamma * u[:, None] + F1 * w[k] + F0 * w[k - 1]
        u_end = u if end_slot is None else xi[:, end_slot]
        # Flow: the force nearest to the command that ends the sample at ±V,
        # within ±F for both commands acting during the sample.
        vrel = xn[:, iva] - xn[:, iv5]
        over = np.abs(vrel) > v_lim
        wanted = np.where(over, (np.sign(vrel) * v_lim - vrel) / b_v, 0.0)
        flow = np.clip(wanted, -F - np.minimum(acting, u_end), F - np.maximum(acting, u_end))
        xn += Bd_x * flow[:, None]
        # End stop: at ±S at the end of the sample, then at rest there (a
        # plastic impact through the pulley block).
        s = xn[:, ia] - xn[:, i5]
        hit = np.abs(s) > s_lim
        f_stop = np.where(hit, (np.sign(s) * s_lim - s) / b_s, 0.0)
        xn += Bd_x * f_stop[:, None]
        vrel = xn[:, iva] - xn[:, iv5]
        impulse_j = np.where(hit, -vrel / c_imp, 0.0)
        xn += imp_x * impulse_j[:, None]
        out["force"][:, k - 1] = acting + flow
        out["flow"][:, k - 1] = flow
        out["stop"][:, k - 1] = f_stop + impulse_j / dt
        out["vel_lim"][:, k - 1] = over
        out["unheld"][:, k - 1] = over & (flow != wanted)
        out["stop_hit"][:, k - 1] = hit
        xi = xn
        out["xi"][:, k] = xi
    return out


def _first_binding(xi: np.ndarray, command: np.ndarray, alpha: np.ndarray,
                   limits: ActuatorLimits) -> np.ndarray:
    """First sample from which the step loop must run, per design (T if none)."""
    N, T, _ = xi.shape
    F, S, V = limits.bounds()
    first = np.full(N, T)
    with np.errstate(over="ignore", invalid="ignore"):
        checks = (
            (np.abs(command) > F, 1),  # u_k clipped: the sample after k differs
            (np.abs(xi[:, :, 6] - xi[:, :, 7]) > (alpha * V)[:, None], 0),
            (np.abs(xi[:, :, 0] - xi[:, :, 1]) > (alpha * S)[:, None], 0),
        )
    for mask, shift in checks:
        any_ = mask.any(axis=1)
        idx = np.argmax(mask, axis=1) + shift
        first = np.where(any_, np.minimum(first, idx), first)
    return first


def _noise_command(loops: Sequence[_Loop], noise, T: int):
    """``G n_k`` per design (N, T), or None."""
    if noise is None:
        return None
    noise = check_finite_array("noise", noise, ndim=2)
    r = loops[0].noise_gain.size
    if noise.shape != (T, r):
        raise ValueError(f"noise must have shape ({T}, {r}) (samples, outputs), "
                         f"got {noise.shape}")
    return np.stack([noise @ lp.noise_gain for lp in loops])


def _linear_states(st: dict, loops, A, w, noise, extra) -> tuple[np.ndarray, np.ndarray]:
    """The linear (lifted) response of the stacked loops and its commands, noise included."""
    with np.errstate(over="ignore", invalid="ignore"):  # unstable loops blow up
        xi = lifted_recursion(A, st["F1"], st["F0"], w)
        command = np.einsum("ntj,nj->nt", xi, st["K"])
        if extra is not None:
            # Superposition: the noise enters like a command, ξ_k += Γ G n_{k-1}.
            zero = np.zeros_like(st["F1"])
            for j in range(loops[0].noise_gain.size):
                gain = np.array([lp.noise_gain[j] for lp in loops])
                part = lifted_recursion(A, zero, st["Gamma"] * gain[:, None],
                                        np.asarray(noise, float)[:, j])
                xi += part
                command += np.einsum("ntj,nj->nt", part, st["K"])
            command += extra
    return xi, command


def simulate_limited_batch(
    designs: Sequence[GainDesign],
    record: GroundMotion,
    limits: ActuatorLimits | None = MTS244,
    laws: Sequence[DelayedLaw | None] | None = None,
    engine: str = "auto",
    noise=None,
) -> list[LimitedResponse]:
    """Sampled-data (zoh) responses of many designs with actuator limits.

    Parameters
    ----------
    designs : sequence of GainDesign
        Sharing one Δt.
    record : GroundMotion
        Resampled to Δt if needed.
    limits : ActuatorLimits or None
        None: the linear response (``engine`` is then ignored).
    laws : sequence of DelayedLaw or None, optional
        One per design (default: the paper's law without delay); all of one
        delay structure.
    engine : {"auto", "step"}
        See :data:`ENGINES`.
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs at the samples (same for all).

    Returns
    -------
    list of LimitedResponse
    """
    designs = list(designs)
    if not designs:
        raise ValueError("designs must not be empty")
    check_choice("engine", engine, ENGINES)
    if limits is not None and not isinstance(limits, ActuatorLimits):
        raise ValueError("limits must be an ActuatorLimits or None")
    laws = [None] * len(designs) if laws is None else list(laws)
    if len(laws) != len(designs):
        raise ValueError(f"laws must have one entry per design ({len(designs)}), "
                         f"got {len(laws)}")
    cache: dict = {}
    loops = [_open_loop(d, law, cache) for d, law in zip(designs, laws, strict=True)]
    st = _stack(loops)
    rec = prepare_record(record, st["dt"])
    w = rec.accel
    N, T = len(loops), rec.accel.size
    extra = _noise_command(loops, noise, T)
    A = st["Phi"] + st["Gamma"][:, :, None] * st["K"][:, None, :]
    radius = np.array([float(np.max(np.abs(np.linalg.eigvals(a)))) for a in A])
    unstable = radius > UNSTABLE_RADIUS
    if np.any(unstable) and limits is None:
        bad = int(np.argmax(radius))
        raise ValueError(f"the closed loop of design {bad} is unstable (spectral radius "
                         f"{radius[bad]:.6f} > 1) and no limit bounds it")
    xi, command = _linear_states(st, loops, A, w, noise, extra)
    first_slot = st["slots"][0]
    res = {"xi": xi, "command": command, "controller": command.copy(),
           "force": command.copy() if first_slot is None else xi[:, :, first_slot].copy()}
    for key in ("flow", "stop"):
        res[key] = np.zeros((N, T))
    for key in ("force_sat", "vel_lim", "stop_hit", "unheld"):
        res[key] = np.zeros((N, T), bool)
    engines = ["linear"] * N
    if limits is not None:
        finite = np.all(np.isfinite(xi), axis=(1, 2)) & ~unstable
        first = (np.zeros(N, int) if engine == "step" else
                 np.where(finite, _first_binding(xi, command, st["alpha"], limits), 0))
        idx = np.flatnonzero(first < T)
        if idx.size:
            # Identical to the linear response up to the first binding sample.
            start = max(int(first[idx].min()) - 1, 0)
            sub = {key: val[idx] for key, val in st.items() if isinstance(val, np.ndarray)}
            xi0 = xi[idx, start] if start > 0 else np.zeros((idx.size, xi.shape[2]))
            open_loops = OpenLoops(
                Phi=sub["Phi"], Gamma=sub["Gamma"], K=sub["K"], F1=sub["F1"], F0=sub["F0"],
                Bd=sub["Bd"], impulse=sub["impulse"], alpha=sub["alpha"], slots=st["slots"],
                dt=st["dt"])
            loop_out = saturating_recursion(open_loops, w, limits, xi0, start,
                                            None if extra is None else extra[idx])
            for key in res:
                res[key][idx, start:] = loop_out[key][:, start:]
            for i in idx:
                engines[i] = "step"
    out = []
    for i, lp in enumerate(loops):
        out.append(LimitedResponse(
            model=lp.design.model, design=lp.design, evaluation="zoh", record=rec,
            states=res["xi"][i, :, :12], force=res["force"][i],
            extra={"stable": bool(not unstable[i]), "spectral_radius": float(radius[i]),
                   "delay": lp.law.delay, "contact_force_n": res["stop"][i]},
            limits=limits, law=lp.law, engine=engines[i], xi=res["xi"][i],
            command=res["command"][i], controller_force=res["controller"][i],
            flow_correction=res["flow"][i], end_stop_force=res["stop"][i],
            force_saturated=res["force_sat"][i], velocity_limited=res["vel_lim"][i],
            at_end_stop=res["stop_hit"][i], velocity_unheld=res["unheld"][i]))
    return out


def simulate_limited(
    design: GainDesign,
    record: GroundMotion,
    limits: ActuatorLimits | None = MTS244,
    law: DelayedLaw | None = None,
    engine: str = "auto",
    noise=None,
) -> LimitedResponse:
    """Sampled-data response of one design with actuator limits (see module docs).

    Parameters
    ----------
    design : GainDesign
    record : GroundMotion
    limits : ActuatorLimits or None
        Default the MTS 244.11 (:data:`MTS244`); None: linear.
    law : DelayedLaw, optional
        A delayed law (:func:`~control_design.laws.paper_law`,
        :func:`~control_design.laws.delay_aware_law`); default the paper's
        law without delay, i.e. the ``"zoh"`` evaluation.
    engine : {"auto", "step"}
        See :data:`ENGINES`.
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs (m/s for the velocities).

    Returns
    -------
    LimitedResponse

    Raises
    ------
    ValueError
        If the loop is unstable and nothing limits it (``limits`` None).
    """
    return simulate_limited_batch([design], record, limits, [law], engine, noise)[0]
