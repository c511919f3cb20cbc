"""Actuator limits and the saturating response engine.

The MTS 244.11 of the paper (section 2.1) limits three things, all at the
actuator piston (the mass block sees α times the stroke and velocity):

* **force**: ``|u| <= F`` (1.5 t), applied by the controller to its command
  (``u_k = sat(K ξ_k)``; a delayed law keeps the saturated commands in flight);
* **velocity** (servo-valve flow): ``|ẋ_a - ẋ_f| / α <= V`` (``f`` the AMD's floor).  When the held
  force would carry the piston past ``V`` by the end of a sample, the valve
  passes no more flow: the actuator delivers, over that sample, the force
  nearest to its command that ends the sample at ``±V`` (never beyond ``±F``);
* **stroke** (end stops): ``|x_a - x_f| / α <= S``.  A mechanical stop, acting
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

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .actuator import MTS244, ActuatorLimits
from .gain import GainDesign
from .histories import LimitedHistory
from .laws import DelayedLaw, hold_matrices, paper_law
from .lifted import UNSTABLE_RADIUS, recursion
from .loops import DelayedLoop, delayed_loop
from .records import GroundMotion
from .response import prepare_record
from .saturation_loop import OpenLoops, first_binding, limit_bounds, saturating_recursion
from .validation import check_choice, check_finite_array

if TYPE_CHECKING:
    from .response_data import LimitedResponse

__all__ = ["OpenLoops", "ENGINES", "LimitedResponse", "LimitedHistory", "saturating_recursion",
           "simulate_limited", "simulate_limited_batch", "limited_histories"]


def __getattr__(name: str):
    # ``LimitedResponse`` is a ``control.TimeResponseData``: python-control
    # loads with it, not with this module (the studies use ``limited_histories``).
    if name == "LimitedResponse":
        from .response_data import LimitedResponse

        return LimitedResponse
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")



#: ``"auto"``: the linear response unless a limit binds; ``"step"``: always
#: the step loop (for checks: it equals the linear response when nothing binds).
ENGINES = ("auto", "step")


@dataclass(frozen=True)
class _Loop:
    """Open loop ``ξ_k = Φ ξ_{k-1} + Γ u_{k-1} + F1 w_k + F0 w_{k-1}`` of one design."""

    loop: DelayedLoop
    design: GainDesign
    law: DelayedLaw
    Bd: np.ndarray  # (2 n_dof, k): plant zoh input over one sample
    noise_gain: np.ndarray  # (k, r): G, on the measured outputs


def _open_loop(design: GainDesign, law: DelayedLaw | None) -> _Loop:
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign")
    law = paper_law(design, 0.0) if law is None else law
    if not isinstance(law, DelayedLaw):
        raise ValueError("law must be a DelayedLaw (control_design.laws) or None")
    model = design.model
    Bd = hold_matrices(model, design.dt)[1]
    # The zoh loop (delay 0) with the design's own hold, or the delayed loop.
    loop = delayed_loop(model, design.dt, law, foh=design.foh if law.delay == 0 else None)
    return _Loop(loop=loop, design=design, law=law, Bd=Bd,
                 noise_gain=np.asarray(law.output_gain, float))


def _rows(model) -> tuple[tuple, tuple]:
    """``((x_a, x_f), (ẋ_a, ẋ_f))`` state indices of each AMD and its floor."""
    k, n_dof = model.n_amds, model.n_dof
    a = np.arange(k)
    f = k + np.array([model.amd_floor_index(j) for j in range(k)])
    return (a, f), (a + n_dof, f + n_dof)


def _stack(loops: Sequence[_Loop]) -> OpenLoops:
    n_xi = {lp.loop.A.shape[0] for lp in loops}
    slots = {(lp.loop.n_in_flight, lp.loop.end_slot) for lp in loops}
    dts = {lp.design.dt for lp in loops}
    sizes = {(lp.design.model.n_floors, lp.design.model.n_amds,
              tuple(spec.floor for spec in lp.design.model.amds)) for lp in loops}
    if len(n_xi) > 1 or len(slots) > 1 or len(dts) > 1 or len(sizes) > 1:
        raise ValueError("designs of one batch must share Δt, the delay structure and the "
                         "building's size and AMD floors")
    stroke_rows, velocity_rows = _rows(loops[0].design.model)
    return OpenLoops(
        Phi=np.stack([lp.loop.Phi for lp in loops]),
        Gamma=np.stack([lp.loop.Gamma for lp in loops]),
        K=np.stack([lp.loop.K for lp in loops]),
        F1=np.stack([lp.loop.F1[:, 0] for lp in loops]),
        F0=np.stack([lp.loop.F0[:, 0] for lp in loops]),
        Bd=np.stack([lp.Bd for lp in loops]),
        impulse=np.stack([lp.design.model.Bc for lp in loops]),
        alpha=np.stack([lp.design.model.alphas for lp in loops]),
        # The command acting as a sample starts: the oldest one in flight.
        slots=(loops[0].loop.first_slot, slots.pop()[1]),
        dt=dts.pop(), stroke_rows=stroke_rows, velocity_rows=velocity_rows)


def _noise_command(loops: Sequence[_Loop], noise, T: int):
    """``G n_k`` per design (N, T, k), or None."""
    if noise is None:
        return None
    noise = check_finite_array("noise", noise, ndim=2)
    r = loops[0].noise_gain.shape[1]
    if noise.shape != (T, r):
        raise ValueError(f"noise must have shape ({T}, {r}) (samples, outputs), "
                         f"got {noise.shape}")
    if loops[0].noise_gain.shape[0] == 1:  # one actuator: the historical product
        return np.stack([noise @ lp.noise_gain[0] for lp in loops])[:, :, None]
    return np.stack([noise @ lp.noise_gain.T for lp in loops])


def _commands(xi: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``K ξ`` per sample: (N, T, m) x (N, k, m) -> (N, T, k)."""
    if K.shape[1] == 1:
        return np.einsum("ntj,nj->nt", xi, K[:, 0])[:, :, None]
    return np.einsum("ntj,nkj->ntk", xi, K)


def _linear_states(st: OpenLoops, loops, A, w, noise, extra) -> tuple[np.ndarray, np.ndarray]:
    """The linear (lifted) response of the stacked loops and its commands, noise included."""
    with np.errstate(over="ignore", invalid="ignore"):  # unstable loops blow up
        xi = recursion(A, st.F1, st.F0, w)
        command = _commands(xi, st.K)
        if extra is not None:
            # Superposition: the noise enters like a command, ξ_k += Γ G n_{k-1}.
            zero = np.zeros_like(st.F1)
            gains = np.stack([lp.noise_gain for lp in loops])  # (N, k, r)
            for j in range(gains.shape[2]):
                if gains.shape[1] == 1:
                    drive = st.Gamma[:, :, 0] * gains[:, 0, j][:, None]
                else:
                    drive = np.einsum("nmk,nk->nm", st.Gamma, gains[:, :, j])
                part = recursion(A, zero, drive, np.asarray(noise, float)[:, j])
                xi += part
                command += _commands(part, st.K)
            command += extra
    return xi, command


def _closed(st: OpenLoops) -> np.ndarray:
    """``Φ + Γ K`` of each design."""
    if st.K.shape[1] == 1:
        return st.Phi + st.Gamma[:, :, 0][:, :, None] * st.K[:, 0][:, None, :]
    return st.Phi + st.Gamma @ st.K


def simulate_limited_batch(
    designs: Sequence[GainDesign],
    record: GroundMotion,
    limits: ActuatorLimits | Sequence[ActuatorLimits] | None = MTS244,
    laws: Sequence[DelayedLaw | None] | None = None,
    engine: str = "auto",
    noise=None,
) -> list[LimitedResponse]:
    """Sampled-data (zoh) responses of many designs with actuator limits.

    :func:`limited_histories` (same parameters) as ``LimitedResponse``
    objects, ``control.TimeResponseData`` with the limits' arrays.
    """
    return [h.to_time_response()
            for h in limited_histories(designs, record, limits, laws, engine, noise)]


def limited_histories(
    designs: Sequence[GainDesign],
    record: GroundMotion,
    limits: ActuatorLimits | Sequence[ActuatorLimits] | None = MTS244,
    laws: Sequence[DelayedLaw | None] | None = None,
    engine: str = "auto",
    noise=None,
) -> list[LimitedHistory]:
    """Sampled-data (zoh) histories of many designs with actuator limits, as plain arrays.

    Parameters
    ----------
    designs : sequence of GainDesign
        Sharing one Δt and one building size (floors, AMDs and their floors).
    record : GroundMotion
        Resampled to Δt if needed.
    limits : ActuatorLimits, sequence of ActuatorLimits, or None
        One for every actuator, one per actuator, or None: the linear
        response (``engine`` is then ignored).
    laws : sequence of DelayedLaw or None, optional
        One per design (default: the paper's law without delay); all of one
        delay structure.
    engine : {"auto", "step"}
        See :data:`ENGINES`.
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs at the samples (same for all).

    Returns
    -------
    list of LimitedHistory
        One AMD: per-sample arrays (T,); k AMDs: (T, k); no python-control
        object (:func:`simulate_limited_batch` makes them ``LimitedResponse``).
    """
    designs = list(designs)
    if not designs:
        raise ValueError("designs must not be empty")
    check_choice("engine", engine, ENGINES)
    items = limits if isinstance(limits, (list, tuple)) else [limits]
    if limits is not None and not all(isinstance(x, ActuatorLimits) for x in items):
        raise ValueError("limits must be an ActuatorLimits, one per actuator, or None")
    laws = [None] * len(designs) if laws is None else list(laws)
    if len(laws) != len(designs):
        raise ValueError(f"laws must have one entry per design ({len(designs)}), "
                         f"got {len(laws)}")
    loops = [_open_loop(d, law) for d, law in zip(designs, laws, strict=True)]
    st = _stack(loops)
    rec = prepare_record(record, st.dt)
    w = rec.accel
    N, T, k = len(loops), rec.accel.size, st.K.shape[1]
    if limits is not None:
        limit_bounds(limits, k)  # one per actuator, or one for all
    extra = _noise_command(loops, noise, T)
    A = _closed(st)
    radius = np.array([float(np.max(np.abs(np.linalg.eigvals(a)))) for a in A])
    unstable = radius > UNSTABLE_RADIUS
    if np.any(unstable) and limits is None:
        bad = int(np.argmax(radius))
        raise ValueError(f"the closed loop of design {bad} is unstable (spectral radius "
                         f"{radius[bad]:.6f} > 1) and no limit bounds it")
    xi, command = _linear_states(st, loops, A, w, noise, extra)
    first_slot = st.slots[0]
    res = {"xi": xi, "command": command, "controller": command.copy(),
           "force": (command.copy() if first_slot is None
                     else xi[:, :, first_slot:first_slot + k].copy())}
    for key in ("flow", "stop"):
        res[key] = np.zeros((N, T, k))
    for key in ("force_sat", "vel_lim", "stop_hit", "unheld"):
        res[key] = np.zeros((N, T, k), bool)
    engines = ["linear"] * N
    if limits is not None:
        finite = np.all(np.isfinite(xi), axis=(1, 2)) & ~unstable
        first = (np.zeros(N, int) if engine == "step" else
                 np.where(finite, first_binding(xi, command, st, limits), 0))
        idx = np.flatnonzero(first < T)
        if idx.size:
            # Identical to the linear response up to the first binding sample.
            start = max(int(first[idx].min()) - 1, 0)
            xi0 = xi[idx, start] if start > 0 else np.zeros((idx.size, xi.shape[2]))
            sub = dataclasses.replace(st, **{f.name: getattr(st, f.name)[idx]
                                             for f in dataclasses.fields(st)
                                             if isinstance(getattr(st, f.name), np.ndarray)})
            loop_out = saturating_recursion(sub, w, limits, xi0, start,
                                            None if extra is None else extra[idx])
            for key in res:
                res[key][idx, start:] = loop_out[key][:, start:]
            for i in idx:
                engines[i] = "step"
    return [_limited_history(lp, i, res, rec, limits, engines[i], unstable, radius)
            for i, lp in enumerate(loops)]


def _limited_history(lp: _Loop, i: int, res: dict, rec, limits, engine: str, unstable,
                      radius) -> LimitedHistory:
    model = lp.design.model
    k = model.n_amds

    def per_amd(key: str) -> np.ndarray:
        return res[key][i, :, 0] if k == 1 else res[key][i]

    return LimitedHistory(
        model=model, design=lp.design, evaluation="zoh", record=rec,
        states=res["xi"][i, :, :2 * model.n_dof], force=per_amd("force"),
        extra={"stable": bool(not unstable[i]), "spectral_radius": float(radius[i]),
               "delay": lp.law.delay, "contact_force_n": per_amd("stop")},
        limits=limits, law=lp.law, engine=engine, xi=res["xi"][i],
        command=per_amd("command"), controller_force=per_amd("controller"),
        flow_correction=per_amd("flow"), end_stop_force=per_amd("stop"),
        force_saturated=per_amd("force_sat"), velocity_limited=per_amd("vel_lim"),
        at_end_stop=per_amd("stop_hit"), velocity_unheld=per_amd("unheld"))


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
