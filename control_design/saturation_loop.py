"""The step loop of the actuator-limits engine, vectorised over a batch of designs.

See :mod:`control_design.saturation` for the limits and when this loop runs.
Every array carries the actuators on its last axis (``k`` of them); the
limits apply per actuator, and when several actuators hit a flow or stroke
limit in the same sample their corrections are solved together (each
actuator's correction moves every AMD through the plant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OpenLoops", "saturating_recursion", "first_binding", "limit_bounds"]


@dataclass(frozen=True)
class OpenLoops:
    """Open loops ``ξ_k = Φ ξ_{k-1} + Γ u_{k-1} + F1 w_k + F0 w_{k-1}``, ``u = sat(K ξ)``.

    The first ``2 n_dof`` entries of ξ are the plant's states.

    Attributes
    ----------
    Phi : ndarray, shape (N, m, m)
    Gamma : ndarray, shape (N, m, k)
    K : ndarray, shape (N, k, m)
    F1, F0 : ndarray, shape (N, m)
    Bd : ndarray, shape (N, 2 n_dof, k)
        The plant's zero-order-hold input over one sample (the stop and flow
        forces enter through it).
    impulse : ndarray, shape (N, 2 n_dof, k)
        ``[0; M⁻¹B]``: the change of state per unit impulse through each pulley.
    alpha : ndarray, shape (N, k)
    slots : (int or None, int or None)
        Indices in ``ξ_{k-1}`` of the first of the commands acting at the
        start and at the end of the sample that follows (None: the new
        commands themselves).
    dt : float
    stroke_rows, velocity_rows : (ndarray, ndarray)
        Indices ``(x_a, x_f)`` and ``(ẋ_a, ẋ_f)`` of each AMD and its floor in ξ.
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
    stroke_rows: tuple
    velocity_rows: tuple


#: The quiet samples' additions of zeros made with products taken once (see
#: :func:`saturating_recursion`; False: every product at every sample).
_ZEROS_TAKEN_ONCE = True


def limit_bounds(limits, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(F, S, V)`` per actuator, shape (k,): one ``ActuatorLimits`` for all, or one each.

    Parameters
    ----------
    limits : ActuatorLimits or sequence of ActuatorLimits
        One for every actuator, or one per actuator.
    k : int
        Actuators.

    Returns
    -------
    F, S, V : ndarray, shape (k,)
        Force (N), stroke (m) and velocity (m/s) limits; ``inf`` for none.
    """
    items = list(limits) if isinstance(limits, (list, tuple)) else [limits] * k
    if len(items) != k:
        raise ValueError(f"limits must be one ActuatorLimits or one per actuator ({k}), "
                         f"got {len(items)}")
    return tuple(np.array([item.bounds()[i] for item in items]) for i in range(3))


def _times(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``M v`` per batch member: (N, m, k) x (N, k) -> (N, m)."""
    if M.shape[2] == 1:  # one actuator: a scalar product per sample
        return M[:, :, 0] * v
    return np.einsum("nmk,nk->nm", M, v)


def _solve(M: np.ndarray, d: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Corrections ``f`` (zero off ``mask``) with ``(M f)_i = d_i`` where ``mask``."""
    if M.shape[2] == 1:
        return np.where(mask, d / M[:, :, 0], 0.0)
    both = mask[:, :, None] & mask[:, None, :]
    eye = np.eye(M.shape[2], dtype=bool)[None]
    A = np.where(both, M, np.where(eye & ~mask[:, :, None], 1.0, 0.0))
    return np.linalg.solve(A, np.where(mask, d, 0.0)[:, :, None])[:, :, 0]


def _times_by(M: np.ndarray):
    """:func:`_times` with ``M`` fixed: its slice for one actuator taken once."""
    if M.shape[2] == 1:
        column = M[:, :, 0]
        return lambda v: column * v
    return lambda v: np.einsum("nmk,nk->nm", M, v)


def _solve_by(M: np.ndarray):
    """:func:`_solve` with ``M`` fixed (one actuator: its column taken once)."""
    if M.shape[2] == 1:
        column = M[:, :, 0]
        return lambda d, mask: np.where(mask, d / column, 0.0)
    return lambda d, mask: _solve(M, d, mask)


def _pair(M: np.ndarray, rows: tuple) -> np.ndarray:
    """``M[a_i] - M[f_i]`` of each AMD i, per actuator column: (N, k, k)."""
    a, f = rows
    return M[:, a, :] - M[:, f, :]


def _step_maps(loops: OpenLoops) -> tuple:
    """``Φᵀ`` and the products and solves of one sample, their slicing done once.

    ``(PhiT, Γ·, B_d·, impulse·, solve flow, solve stroke, solve impulse)``:
    the same products, sample for sample, as written out in the loop.
    """
    N, m, _ = loops.Phi.shape
    k = loops.K.shape[1]
    b_s, b_v = _pair(loops.Bd, loops.stroke_rows), _pair(loops.Bd, loops.velocity_rows)
    c_imp = _pair(loops.impulse, loops.velocity_rows)
    nz = loops.Bd.shape[1]
    Bd_x = np.zeros((N, m, k))
    Bd_x[:, :nz] = loops.Bd
    imp_x = np.zeros((N, m, k))
    imp_x[:, :nz] = loops.impulse
    return (loops.Phi.transpose(0, 2, 1), _times_by(loops.Gamma), _times_by(Bd_x),
            _times_by(imp_x), _solve_by(b_v), _solve_by(b_s), _solve_by(c_imp))


def _quiet_zeros(N: int, k: int, bd_times, imp_times) -> tuple:
    """``(quiet, zeros, B_d·zeros, impulse·zeros)`` of the samples where no limit binds.

    One actuator: a sample where no velocity or stroke limit binds adds
    exact zeros (the corrections are np.where(False, ..., 0.0)), so those
    additions are made with the zeros' products taken once; their signed
    zeros keep every bit of the full computation.  Most samples bind
    nowhere in the batch (limit cases: 50 of 8908).
    """
    if not (k == 1 and _ZEROS_TAKEN_ONCE):
        return False, None, None, None
    no_force = np.zeros((N, k))
    return True, no_force, bd_times(no_force), imp_times(no_force)


def _limited_outputs(N: int, T: int, m: int, k: int) -> dict:
    """The arrays :func:`saturating_recursion` fills, zero (False) where nothing acts."""
    out = {"xi": np.zeros((N, T, m))}
    for key in ("command", "controller", "force", "flow", "stop"):
        out[key] = np.zeros((N, T, k))
    for key in ("force_sat", "vel_lim", "stop_hit", "unheld"):
        out[key] = np.zeros((N, T, k), bool)
    return out


def saturating_recursion(loops: OpenLoops, w, limits, xi0, start: int,
                         extra_command=None) -> dict:
    """The step loop with force, flow and end-stop limits, for a batch.

    Parameters
    ----------
    loops : OpenLoops
    w : ndarray, shape (T,)
        Ground acceleration at the samples.
    limits : ActuatorLimits or sequence of ActuatorLimits
        One for every actuator, or one per actuator.
    xi0 : ndarray, shape (N, m)
        ``ξ_start``.
    start : int
        Sample of ``xi0``; samples after it are computed.
    extra_command : ndarray, shape (N, T, k), optional
        Added to ``K ξ_k`` (sensor noise through the gain).

    Returns
    -------
    dict of arrays
        ``xi`` (N, T, m) for samples ``start..T-1`` (earlier ones zero), and per sample
        (N, T, k): ``command`` (before saturation), ``controller`` (after), ``force`` (at
        the piston as the sample starts, the flow correction included), ``flow``, ``stop``
        (mean end-stop force over the sample), flags ``force_sat``, ``vel_lim``,
        ``stop_hit``, ``unheld`` (forces in N).
    """
    K, F1, F0 = loops.K, loops.F1, loops.F0
    N, m, _ = loops.Phi.shape
    k = K.shape[1]
    T = w.size
    F, S, V = limit_bounds(limits, k)
    s_lim, v_lim = loops.alpha * S, loops.alpha * V  # at the mass blocks
    (sa, sf), (va, vf) = loops.stroke_rows, loops.velocity_rows
    PhiT, gamma_times, bd_times, imp_times, solve_v, solve_s, solve_imp = _step_maps(loops)
    first_slot, end_slot = loops.slots
    low, high = -F, F
    clip, maximum, minimum, sign, absolute = np.clip, np.maximum, np.minimum, np.sign, np.abs
    dt, out = loops.dt, _limited_outputs(N, T, m, k)
    xi = np.array(xi0, float)
    out["xi"][:, start] = xi
    extra = None if extra_command is None else np.asarray(extra_command, float)
    out_xi, out_cmd, out_ctl, out_force, out_flow, out_stop = (
        out[key] for key in ("xi", "command", "controller", "force", "flow", "stop"))
    out_fsat, out_vlim, out_hit, out_unheld = (
        out[key] for key in ("force_sat", "vel_lim", "stop_hit", "unheld"))
    quiet, no_force, zero_bd, zero_imp = _quiet_zeros(N, k, bd_times, imp_times)
    isfinite = np.isfinite
    # Written as a loop over samples, vectorised over the batch: the lifted
    # engine cannot saturate, and python-control has no saturating stepper.
    for step in range(start + 1, T + 1):
        uc = np.einsum("nkj,nj->nk", K, xi)
        if extra is not None:
            uc = uc + extra[:, step - 1]
        u = clip(uc, low, high)
        acting = u if first_slot is None else xi[:, first_slot:first_slot + k]
        out_cmd[:, step - 1] = uc
        out_ctl[:, step - 1] = u
        out_fsat[:, step - 1] = u != uc
        if step == T:  # the last sample: nothing follows it
            out_force[:, step - 1] = acting
            break
        xn = ((xi[:, None, :] @ PhiT)[:, 0] + gamma_times(u) + F1 * w[step]
              + F0 * w[step - 1])
        u_end = u if end_slot is None else xi[:, end_slot:end_slot + k]
        # Flow: the forces nearest to the commands that end the sample at ±V,
        # within ±F for both commands acting during the sample.
        vrel = xn[:, va] - xn[:, vf]
        over = absolute(vrel) > v_lim
        # The clip below returns the zero only between finite bounds.
        if (quiet and not over.any() and isfinite(acting).all()
                and (u_end is acting or isfinite(u_end).all())):
            flow = no_force  # written as zeros, which out_flow already holds
            xn += zero_bd
        else:
            wanted = solve_v(sign(vrel) * v_lim - vrel, over)
            flow = clip(wanted, low - minimum(acting, u_end), high - maximum(acting, u_end))
            xn += bd_times(flow)
            out_flow[:, step - 1] = flow
            out_vlim[:, step - 1] = over
            out_unheld[:, step - 1] = over & (flow != wanted)
        # End stop: at ±S at the end of the sample, then at rest there (a
        # plastic impact through the pulley block).
        s = xn[:, sa] - xn[:, sf]
        hit = absolute(s) > s_lim
        if quiet and not hit.any():
            xn += zero_bd
            xn += zero_imp
        else:
            f_stop = solve_s(sign(s) * s_lim - s, hit)
            xn += bd_times(f_stop)
            vrel = xn[:, va] - xn[:, vf]
            impulse_j = solve_imp(-vrel, hit)
            xn += imp_times(impulse_j)
            out_stop[:, step - 1] = f_stop + impulse_j / dt
            out_hit[:, step - 1] = hit
        out_force[:, step - 1] = acting + flow
        xi = xn
        out_xi[:, step] = xi
    return out


def first_binding(xi: np.ndarray, command: np.ndarray, loops: OpenLoops,
                  limits) -> np.ndarray:
    """First sample from which the step loop must run, per design (T if none).

    ``xi`` (N, T, m), ``command`` (N, T, k).

    Parameters
    ----------
    xi : ndarray, shape (N, T, m)
        The linear loop states.
    command : ndarray, shape (N, T, k)
        The linear commands (N).
    loops : OpenLoops
    limits : ActuatorLimits or sequence of ActuatorLimits

    Returns
    -------
    ndarray of int, shape (N,)
    """
    N, T, _ = xi.shape
    F, S, V = limit_bounds(limits, command.shape[2])
    (sa, sf), (va, vf) = loops.stroke_rows, loops.velocity_rows
    first = np.full(N, T)
    with np.errstate(over="ignore", invalid="ignore"):
        checks = (
            ((np.abs(command) > F).any(axis=2), 1),  # u_k clipped: the sample after k differs
            ((np.abs(xi[:, :, va] - xi[:, :, vf]) > (loops.alpha * V)[:, None]).any(axis=2), 0),
            ((np.abs(xi[:, :, sa] - xi[:, :, sf]) > (loops.alpha * S)[:, None]).any(axis=2), 0),
        )
    for mask, shift in checks:
        any_ = mask.any(axis=1)
        idx = np.argmax(mask, axis=1) + shift
        first = np.where(any_, np.minimum(first, idx), first)
    return first
