"""The closed loops of a study's cases, reduced to the arrays the batch engine steps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gain import GainDesign
from .loops import loop_matrices, recursion_matrices
from .metrics import OUT_ACC, OUT_DRIFT, OUT_FORCE, OUT_RELVEL, OUT_ROOF, OUT_STROKE
from .model import HPAMDModel
from .signals import floor_signal

__all__ = ["LoopSystem", "loop_system", "stack_systems"]


@dataclass(frozen=True)
class LoopSystem:
    """One closed loop, reduced to what the batch engine needs (picklable arrays).

    Attributes
    ----------
    A : ndarray, shape (N, N)
    F1, F0 : ndarray, shape (N,)
    outputs : ndarray, shape (N, 5 + n_floors)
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

    Parameters
    ----------
    design : GainDesign or None
        The controller; None for the uncontrolled frame of ``model``.
    evaluation : {"zoh", "foh"}
    delay : float
        Loop delay (s), ``"zoh"`` only.
    law : {"paper", "delay-aware"}
        The law for a delay.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None``: the sampling period (s).

    Returns
    -------
    LoopSystem
    """
    if design is None:
        if delay:
            raise ValueError("the uncontrolled structure has no loop delay")
        A, F1, F0, Kout = recursion_matrices(None, evaluation, model=model, dt=dt)
    else:
        model = design.model
        A, F1, F0, Kout = loop_matrices(design, evaluation, delay, law)
    if model.n_amds != 1:
        raise ValueError(f"a study's loop system has one AMD; the model has {model.n_amds}")
    N = A.shape[0]
    n = 2 * model.n_dof
    c_acc, d_force, d_ground = model.roof_acceleration_terms()
    C = np.zeros((N, OUT_DRIFT + model.n_floors))
    k = model.n_amds
    roof = model.state_index(floor_signal("displacement", model.n_floors, model.n_floors))
    stroke = model.stroke_matrix()[0]
    C[roof, OUT_ROOF] = 1.0
    C[:n, OUT_ACC] = c_acc
    C[:, OUT_ACC] += d_force[0] * Kout
    C[:n, OUT_STROKE] = stroke
    C[:, OUT_FORCE] = Kout
    C[n // 2:n, OUT_RELVEL] = stroke[:n // 2]
    C[:n, OUT_DRIFT:OUT_DRIFT + model.n_floors] = model.drift_matrix().T
    energy = np.zeros((N, N))
    xs = np.arange(k, model.n_dof)
    vs = xs + model.n_dof
    energy[np.ix_(xs, xs)] = 0.5 * model.Ks
    energy[np.ix_(vs, vs)] = 0.5 * model.Ms
    return LoopSystem(A=A, F1=F1, F0=F0, outputs=C, accel_ground=d_ground,
                      energy=energy, alpha=float(model.alpha),
                      controlled=design is not None)


def stack_systems(systems: list[LoopSystem]) -> dict:
    """Arrays of systems of one order, stacked along a leading axis (for a chunk).

    Parameters
    ----------
    systems : list of LoopSystem
        Of one order.

    Returns
    -------
    dict of ndarray
        The fields of :class:`LoopSystem`, each with a leading system axis.
    """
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
