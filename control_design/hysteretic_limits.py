"""The actuator's flow and stroke limits on a hysteretic building's sampled loop.

The limits of :mod:`control_design.saturation`, with the same semantics at
the samples (docs/LIMITS.md), on the building of
:mod:`control_design.hysteretic_response`:

* **flow**: when the held commands would end a sample with the piston past
  ``±V``, the actuator delivers over that sample the force nearest to its
  commands that ends it at ``±V``, within ``±F`` for every command acting
  during the sample;
* **stroke**: when a sample would end past ``±S``, the end stop's force over
  the sample, through the pulley block, puts it at ``±S``, and a plastic
  impact at the end of the sample brings the relative velocity to zero.

On the linear building both forces are one linear solve.  Here the sample's
end is a nonlinear function of a force held over it (storeys may yield or
unload inside the sample), so each force is found by Broyden's method on
the exact sample, run again from its start: from the initial-stiffness
sensitivity, exact in one secant step while no storey changes during the
sample (the sample is then linear in the force), to 1e-12 of the limit.
The impact is a change of velocity at fixed displacements, exact for both
laws; a yielding storey that it turns back starts to unload there.
Written by hand: no library solves for a sampled controller's limit forces
on a hysteretic plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bilinear_storeys import BilinearStoreys
from .histories import LimitedSignals
from .hysteresis import DivergenceError
from .laws import hold_matrices

__all__ = ["SampleLimits", "sample_limits", "PlantSnapshot", "limited_sample",
           "advance_sample", "LimitRecord"]

#: Broyden iterations allowed to hold a limit in one sample, and the tolerance
#: (a fraction of the limit).
_ITERATIONS = 40
_TOLERANCE = 1e-12


@dataclass(frozen=True)
class SampleLimits:
    """The stroke and flow limits of a loop, at the mass blocks, and their sensitivities.

    Attributes
    ----------
    force : ndarray, shape (k,)
        Force limit F per actuator (N; inf: none).
    stroke : ndarray, shape (k,)
        ``α S``: the mass blocks' stroke limit (m; inf: none).
    velocity : ndarray, shape (k,)
        ``α V``: the mass blocks' relative velocity limit (m/s; inf: none).
    stroke_rows, velocity_rows : ndarray, shape (k, 2 n_dof)
        Each mass block's stroke and relative velocity on the plant's states.
    stroke_gain, velocity_gain : ndarray, shape (k, k)
        Their change at the end of a sample per newton held over it, at the
        initial stiffness (the first guess of the solve).
    impulse : ndarray, shape (2 n_dof, k)
        ``[0; M⁻¹ B]``: the change of state per unit impulse through each pulley.
    mass : ndarray, shape (n_dof, n_dof)
        The mass matrix, for the kinetic energy an impact takes away (J).
    """

    force: np.ndarray
    stroke: np.ndarray
    velocity: np.ndarray
    stroke_rows: np.ndarray
    velocity_rows: np.ndarray
    stroke_gain: np.ndarray
    velocity_gain: np.ndarray
    impulse: np.ndarray
    mass: np.ndarray

    def first_over(self, states: np.ndarray) -> int:
        """Index of the first sample end in ``states`` past a stroke or flow limit.

        Parameters
        ----------
        states : ndarray, shape (B, 2 n_dof)
            Plant states at the ends of consecutive samples.

        Returns
        -------
        int
            ``B`` if none is.
        """
        over = (np.abs(states @ self.stroke_rows.T) > self.stroke).any(axis=1) | \
            (np.abs(states @ self.velocity_rows.T) > self.velocity).any(axis=1)
        return int(np.argmax(over)) if over.any() else states.shape[0]


def sample_limits(model, force, stroke, velocity, dt: float) -> SampleLimits | None:
    """The :class:`SampleLimits` of a model (None: no stroke and no flow limit).

    Parameters
    ----------
    model : HPAMDModel
        The building at its initial stiffness and its AMDs.
    force, stroke, velocity : ndarray, shape (k,)
        The limits at the piston: F (N), S (m), V (m/s); inf for none.
    dt : float
        The sampling period (s).

    Returns
    -------
    SampleLimits or None
    """
    if not (np.isfinite(stroke).any() or np.isfinite(velocity).any()):
        return None
    n_dof = model.n_dof
    alpha = np.array([a.alpha for a in model.amds], float)
    S = model.stroke_matrix()
    V = np.zeros_like(S)
    V[:, n_dof:] = S[:, :n_dof]
    _, Bd = hold_matrices(model, dt)
    impulse = np.zeros((2 * n_dof, model.n_amds))
    impulse[n_dof:] = np.linalg.solve(model.M, model.B)
    return SampleLimits(force=np.asarray(force, float), stroke=alpha * stroke,
                        velocity=alpha * velocity, stroke_rows=S, velocity_rows=V,
                        stroke_gain=S @ Bd, velocity_gain=V @ Bd, impulse=impulse,
                        mass=np.asarray(model.M, float))


class PlantSnapshot:
    """The storeys' state of a plant, to run a sample again from its start.

    Parameters
    ----------
    plant : BilinearStoreys or BoucWenStoreys
        The plant (Bouc-Wen keeps its whole state in the integrated vector).
    """

    _NAMES = ("sign", "plastic", "dissipated", "onset", "flow_totals", "yielded")

    def __init__(self, plant) -> None:
        self.arrays = {k: getattr(plant, k).copy() for k in self._NAMES if hasattr(plant, k)}
        self.quiet = getattr(plant, "quiet", None)

    def restore(self, plant) -> None:
        """Put the plant back in the state taken.

        Parameters
        ----------
        plant : BilinearStoreys or BoucWenStoreys
            The plant the snapshot was taken of.
        """
        for k, v in self.arrays.items():
            getattr(plant, k)[...] = v
        if self.quiet is not None:
            plant.quiet = self.quiet
        if hasattr(plant, "invalidate"):
            plant.invalidate()


def _solve(run, rows: np.ndarray, gain: np.ndarray, target: np.ndarray, mask: np.ndarray,
           base: np.ndarray, X: np.ndarray, limit: np.ndarray):
    """Forces ``f`` (zero off ``mask``) with ``rows · run(base + f) = target`` on ``mask``."""
    k = mask.size
    f = np.zeros(k)
    nz = rows.shape[1]
    J = np.where(mask[:, None] & mask[None, :], gain, np.eye(k))
    residual = np.where(mask, rows @ X[:nz] - target, 0.0)
    tolerance = _TOLERANCE * np.where(mask, limit, 1.0)
    for _ in range(_ITERATIONS):
        if np.all(np.abs(residual) <= tolerance):
            return f, X
        step = np.where(mask, -np.linalg.solve(J, residual), 0.0)
        f = f + step
        X = run(base + f)
        new = np.where(mask, rows @ X[:nz] - target, 0.0)
        # Broyden's update: exact in one step while the sample is linear in f.
        J = J + np.outer(new - residual - J @ step, step) / (step @ step)
        residual = new
    raise DivergenceError("the hysteretic response diverged: the actuator's flow or "
                          "stroke limit could not be held within a sample")


def limited_sample(plant, X0: np.ndarray, run, acting: np.ndarray, u_end: np.ndarray,
                   lim: SampleLimits, dt: float):
    """One sample with the flow and stroke limits.

    Parameters
    ----------
    plant : BilinearStoreys or BoucWenStoreys
        The plant, at the sample's start.
    X0 : ndarray
        The plant's integrated state at the sample's start.
    run : callable
        ``run(f)``: the state at the sample's end with the force ``f`` (k,) held
        through the pulleys over the whole sample besides the commands, the plant
        advanced from its state at the start.
    acting, u_end : ndarray, shape (k,)
        The commands acting as the sample starts and as it ends (N).
    lim : SampleLimits
        The limits.
    dt : float
        The sampling period (s).

    Returns
    -------
    X : ndarray
        The state at the sample's end, the impact included.
    flow, stop : ndarray, shape (k,)
        The flow correction and the end stop's mean force over the sample (N).
    limited, hit, unheld : ndarray of bool, shape (k,)
        The flow limit acted, the end stop acted, the flow limit could not be held.
    """
    snap = PlantSnapshot(plant)
    nz = lim.stroke_rows.shape[1]
    k = acting.size
    zero = np.zeros(k)

    def again(f):
        snap.restore(plant)
        return run(f)

    X = run(zero)
    vrel = lim.velocity_rows @ X[:nz]
    over = np.abs(vrel) > lim.velocity
    flow = zero
    unheld = np.zeros(k, bool)
    if over.any():
        wanted, X = _solve(again, lim.velocity_rows, lim.velocity_gain,
                           np.sign(vrel) * lim.velocity, over, zero, X, lim.velocity)
        flow = np.clip(wanted, -lim.force - np.minimum(acting, u_end),
                       lim.force - np.maximum(acting, u_end))
        unheld = over & (flow != wanted)
        if unheld.any():
            X = again(flow)
    s = lim.stroke_rows @ X[:nz]
    hit = np.abs(s) > lim.stroke
    stop = zero
    if hit.any():
        f_stop, X = _solve(again, lim.stroke_rows, lim.stroke_gain, np.sign(s) * lim.stroke,
                           hit, flow, X, lim.stroke)
        X = X.copy()
        n_dof = nz // 2
        v = X[n_dof:nz].copy()
        gain = lim.velocity_rows @ lim.impulse
        J = np.where(hit[:, None] & hit[None, :], gain, np.eye(k))
        impulse = np.where(hit, np.linalg.solve(J, -np.where(
            hit, lim.velocity_rows @ X[:nz], 0.0)), 0.0)
        X[:nz] += lim.impulse @ impulse
        v_after = X[n_dof:nz]
        plant.impact(X, 0.5 * (v_after @ lim.mass @ v_after - v @ lim.mass @ v))
        stop = f_stop + impulse / dt
    return X, flow, stop, over, hit, unheld


def advance_sample(plant, X, segments, g: float, slope: float, extra,
                   copy: bool = False) -> np.ndarray:
    """The plant's state after one sample.

    Parameters
    ----------
    plant : BilinearStoreys or BoucWenStoreys
        The plant, at the sample's start.
    X : ndarray
        Its integrated state at the sample's start.
    segments : sequence of (ndarray, int)
        ``(command (k,), substeps)`` held in turn over the sample.
    g, slope : float
        The ground acceleration at the sample's start (m/s²) and its slope (m/s³).
    extra : ndarray, shape (k,), or None
        A force held through the pulleys over the whole sample besides (N).
    copy : bool
        Leave ``X`` as it is (the bilinear plant writes its inputs into it).

    Returns
    -------
    ndarray
        The state at the sample's end.
    """
    X = X.copy() if copy else X
    bilinear = isinstance(plant, BilinearStoreys)
    for u, count in segments:
        if count == 0:
            continue
        if extra is not None:
            u = u + extra
        if bilinear:
            X[plant.iu] = u
            X[plant.ig] = g
            X[plant.ig + 1] = slope
            X = plant.advance(X, count)
        else:
            X = plant.advance_rk(X, count, u, g, slope)
        g = g + slope * count * plant.h
    return X


class LimitRecord:
    """What the actuator's limits did at each sample: flow and end-stop forces, flags.

    Parameters
    ----------
    T : int
        Samples.
    k : int
        Actuators.
    """

    def __init__(self, T: int, k: int) -> None:
        self.flow, self.stop = np.zeros((T, k)), np.zeros((T, k))
        self.limited, self.hit, self.unheld = (np.zeros((T, k), bool) for _ in range(3))
        self.force_saturated = None

    def record(self, step: int, flow, stop, limited, hit, unheld) -> None:
        """Keep what :func:`limited_sample` returned for the sample ``step``.

        Parameters
        ----------
        step : int
            The sample.
        flow, stop : ndarray, shape (k,)
            Flow correction and mean end-stop force (N).
        limited, hit, unheld : ndarray of bool, shape (k,)
            The flow limit acted, the end stop acted, the flow limit was not held.
        """
        self.flow[step], self.stop[step] = flow, stop
        self.limited[step], self.hit[step], self.unheld[step] = limited, hit, unheld

    def signals(self, limits, engine: str, per_amd, commands, sent) -> LimitedSignals:
        """The :class:`~control_design.histories.LimitedSignals` of the response.

        Parameters
        ----------
        limits : ActuatorLimits or sequence of them
            The limits applied.
        engine : str
            The engine's name.
        per_amd : callable
            Shapes a (T, k) array as the response's (T,) for one actuator.
        commands, sent : ndarray, shape (T, k)
            The commands before and after the force limit (N).

        Returns
        -------
        LimitedSignals
        """
        return LimitedSignals(
            limits=limits, engine=engine, command=per_amd(commands),
            controller_force=per_amd(sent), flow_correction=per_amd(self.flow),
            end_stop_force=per_amd(self.stop), force_saturated=per_amd(self.force_saturated),
            velocity_limited=per_amd(self.limited), at_end_stop=per_amd(self.hit),
            velocity_unheld=per_amd(self.unheld))
