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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .actuator import MTS244, ActuatorLimits
from .deprecation import renamed
from .gain import GainDesign
from .histories import LimitedSignals, ResponseHistory
from .laws import DelayedLaw, hold_matrices, paper_law
from .lifted import UNSTABLE_RADIUS, recursion
from .loops import DelayedLoop, delayed_loop
from .records import GroundMotion
from .response import prepare_record
from .saturation_loop import OpenLoops, first_binding, limit_bounds, saturating_recursion
from .validation import check_choice, check_finite_array

if TYPE_CHECKING:
    from .response_data import Response

__all__ = ["OpenLoops", "ENGINES", "saturating_recursion",
           "simulate_limited", "simulate_limited_batch", "limited_histories",
           "limited_history_chunks", "LIMITED_CHUNK"]

def _response_type():
    from .response_data import Response  # deferred: python-control, a former name

    return Response


__getattr__ = renamed(__name__, {
    "LimitedHistory": (ResponseHistory, "control_design.histories.ResponseHistory"),
}, loaders={"LimitedResponse": (_response_type, "control_design.response_data.Response")})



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
    if loops[0].noise_gain.shape[0] == 1:  # one actuator: a scalar product per sample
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
) -> list[Response]:
    """Sampled-data (zoh) responses of many designs with actuator limits.

    :func:`limited_histories` (same parameters) as
    :class:`~control_design.response_data.Response` objects,
    ``control.TimeResponseData`` with the limits' arrays.

    Parameters
    ----------
    designs : sequence of GainDesign
    record : GroundMotion, str or path-like
    limits : ActuatorLimits, sequence of ActuatorLimits, or None
        As :func:`limited_histories`.
    laws : sequence of DelayedLaw or None, optional
    engine : {"auto", "step"}
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs.

    Returns
    -------
    list of Response
    """
    from .response_data import Response  # deferred: python-control for the user's objects

    return [Response(h)
            for h in limited_histories(designs, record, limits, laws, engine, noise)]


#: Designs whose linear responses :func:`limited_history_chunks` holds at
#: once: the whole batch's would be new memory, and its page faults took a
#: third of the α study's time (272 designs, 81 MB of states; measured
#: here), where 32 at a time reuse the memory.
LIMITED_CHUNK = 32


def limited_histories(
    designs: Sequence[GainDesign],
    record: GroundMotion,
    limits: ActuatorLimits | Sequence[ActuatorLimits] | None = MTS244,
    laws: Sequence[DelayedLaw | None] | None = None,
    engine: str = "auto",
    noise=None,
) -> list[ResponseHistory]:
    """Sampled-data (zoh) histories of many designs with actuator limits, as plain arrays.

    Parameters
    ----------
    designs : sequence of GainDesign
        Sharing one Δt and one building size (floors, AMDs and their floors).
    record : GroundMotion, str or path-like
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
    list of ResponseHistory
        One AMD: per-sample arrays (T,); k AMDs: (T, k); no python-control
        object (:func:`simulate_limited_batch` makes them ``Response``).
    """
    out: list = [None] * len(designs)
    for part, histories in limited_history_chunks(designs, record, limits, laws, engine, noise):
        for i, history in zip(part, histories, strict=True):
            out[i] = history
    return out


def _checked_arguments(designs, limits, laws, engine: str, chunk: int) -> tuple[list, list]:
    """``(designs, laws)`` as lists, after the checks of :func:`limited_history_chunks`."""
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
    if int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    return designs, laws


def limited_history_chunks(designs, record, limits=MTS244, laws=None, engine: str = "auto",
                           noise=None, chunk: int = LIMITED_CHUNK
                           ) -> Iterator[tuple[list[int], list[ResponseHistory]]]:
    """:func:`limited_histories` (same parameters) ``chunk`` designs at a time.

    Yields ``(indices, histories)``: the designs (indices into ``designs``)
    whose response stays linear, in chunks, then those the step loop takes
    over, in one batch; each history is the one :func:`limited_histories`
    returns, to the bit.  A caller that keeps only what it needs of each
    chunk holds the arrays of ``chunk`` linear designs at a time.

    Parameters
    ----------
    designs, record, limits, laws, engine, noise
        As :func:`limited_histories`.
    chunk : int
        Linear designs held at once (default :data:`LIMITED_CHUNK`).

    Yields
    ------
    indices : list of int
        The designs (positions in ``designs``) of this part, in order.
    histories : list of ResponseHistory
        Their responses.

    Notes
    -----
    Each design's linear response, commands and first binding sample are its
    own (the lifted engine's numbers do not depend on the batch).  The step
    loop starts, for every design it takes over, from the sample before the
    earliest binding of them all; when that sample is not the first, their
    linear states before it are computed again rather than kept.
    """
    designs, laws = _checked_arguments(designs, limits, laws, engine, chunk)
    loops = [_open_loop(d, law) for d, law in zip(designs, laws, strict=True)]
    st = _stack(loops)
    rec = prepare_record(record, st.dt)
    w = rec.accel
    N, T, k = len(loops), rec.accel.size, st.K.shape[1]
    if limits is not None:
        limit_bounds(limits, k)  # one per actuator, or one for all
    _noise_command(loops[:1], noise, T)  # the noise's shape, checked before any work
    A = _closed(st)
    radius, unstable = _spectral_radii(A, limits)

    def linear(part: np.ndarray) -> tuple[OpenLoops, dict, np.ndarray | None]:
        sub = _take(st, part)
        extra = _noise_command([loops[i] for i in part], noise, T)
        xi, command = _linear_states(sub, [loops[i] for i in part], A[part], w, noise, extra)
        return sub, _linear_result(xi, command, sub.slots[0], k), extra

    def histories(part: np.ndarray, res: dict, engine_name: str) -> list[ResponseHistory]:
        return [_limited_history(loops[i], j, res, rec, limits, engine_name, unstable[i],
                                 radius[i]) for j, i in enumerate(part)]

    first = np.full(N, T)
    every = np.arange(N)
    if limits is None or engine != "step":
        for lo in range(0, N, int(chunk)):
            part = every[lo:lo + int(chunk)]
            sub, res, _ = linear(part)
            if limits is not None:
                finite = np.all(np.isfinite(res["xi"]), axis=(1, 2)) & ~unstable[part]
                first[part] = np.where(finite, first_binding(res["xi"], res["command"], sub,
                                                             limits), 0)
            done = first[part] >= T
            if done.all():
                yield part.tolist(), histories(part, res, "linear")
            elif done.any():
                keep = np.flatnonzero(done)
                yield part[keep].tolist(), histories(part[keep], _pick(res, keep), "linear")
    else:
        first[:] = 0
    taken = np.flatnonzero(first < T)
    if not taken.size:
        return
    # Identical to the linear response up to the first binding sample.
    start = max(int(first[taken].min()) - 1, 0)
    # One batch: each sample of the step loop costs some 30 µs of Python
    # whatever the batch, more than the new memory of its arrays.
    if start > 0:
        sub, res, extra = linear(taken)
        xi0 = res["xi"][:, start]
    else:
        sub = _take(st, taken)
        extra = _noise_command([loops[i] for i in taken], noise, T)
        xi0 = np.zeros((taken.size, st.Phi.shape[1]))
    loop_out = saturating_recursion(sub, w, limits, xi0, start, extra)
    if start > 0:
        for key in res:
            res[key][:, start:] = loop_out[key][:, start:]
    else:
        res = loop_out
    yield taken.tolist(), histories(taken, res, "step")


def _linear_result(xi: np.ndarray, command: np.ndarray, first_slot, k: int) -> dict:
    """The arrays of linear responses ``xi`` (N, T, ...): no limit acted anywhere."""
    shape = (*command.shape[:2], k)
    res = {"xi": xi, "command": command, "controller": command.copy(),
           "force": (command.copy() if first_slot is None
                     else xi[:, :, first_slot:first_slot + k].copy())}
    for key in ("flow", "stop"):
        res[key] = np.zeros(shape)
    for key in ("force_sat", "vel_lim", "stop_hit", "unheld"):
        res[key] = np.zeros(shape, bool)
    return res


def _spectral_radii(A: np.ndarray, limits) -> tuple[np.ndarray, np.ndarray]:
    """Each closed loop's spectral radius and whether it is unstable; refused unbounded."""
    radius = np.array([float(np.max(np.abs(np.linalg.eigvals(a)))) for a in A])
    unstable = radius > UNSTABLE_RADIUS
    if np.any(unstable) and limits is None:
        bad = int(np.argmax(radius))
        raise ValueError(f"the closed loop of design {bad} is unstable (spectral radius "
                         f"{radius[bad]:.6f} > 1) and no limit bounds it")
    return radius, unstable


def _take(st: OpenLoops, part: np.ndarray) -> OpenLoops:
    """The loops of designs ``part`` of a stack."""
    return dataclasses.replace(st, **{f.name: getattr(st, f.name)[part]
                                      for f in dataclasses.fields(st)
                                      if isinstance(getattr(st, f.name), np.ndarray)})


def _pick(res: dict, keep: np.ndarray) -> dict:
    return {key: value[keep] for key, value in res.items()}


def _limited_history(lp: _Loop, j: int, res: dict, rec, limits, engine: str, unstable: bool,
                     radius: float) -> ResponseHistory:
    model = lp.design.model
    k = model.n_amds

    def per_amd(key: str) -> np.ndarray:
        return res[key][j, :, 0] if k == 1 else res[key][j]

    limited = LimitedSignals(
        limits=limits, law=lp.law, engine=engine, xi=res["xi"][j],
        command=per_amd("command"), controller_force=per_amd("controller"),
        flow_correction=per_amd("flow"), end_stop_force=per_amd("stop"),
        force_saturated=per_amd("force_sat"), velocity_limited=per_amd("vel_lim"),
        at_end_stop=per_amd("stop_hit"), velocity_unheld=per_amd("unheld"))
    return ResponseHistory(
        model=model, design=lp.design, evaluation="zoh", record=rec,
        states=res["xi"][j, :, :2 * model.n_dof], force=per_amd("force"),
        extra={"stable": bool(not unstable), "spectral_radius": float(radius),
               "delay": lp.law.delay, "contact_force_n": per_amd("stop")},
        limited=limited)


def simulate_limited(
    design: GainDesign,
    record: GroundMotion,
    limits: ActuatorLimits | None = MTS244,
    law: DelayedLaw | None = None,
    engine: str = "auto",
    noise=None,
) -> Response:
    """Sampled-data response of one design with actuator limits (see module docs).

    Parameters
    ----------
    design : GainDesign
    record : GroundMotion, str or path-like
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
    Response

    Raises
    ------
    ValueError
        If the loop is unstable and nothing limits it (``limits`` None).
    """
    return simulate_limited_batch([design], record, limits, [law], engine, noise)[0]
