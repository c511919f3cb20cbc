"""The rows of a model's measured signals: ``y = D z`` for named sensors.

A sensor measures a state, an AMD's stroke (``amd_stroke``, mass block less
its floor, or ``actuator_stroke``, the same over α) or a storey drift; the
fed-back outputs ``D`` of a design are these rows
(:meth:`~control_design.model.HPAMDModel.selection_matrix`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .signals import drift_names

if TYPE_CHECKING:
    from .model import HPAMDModel

__all__ = ["sensor_row", "selection_matrix"]


def sensor_row(model: HPAMDModel, name: str) -> np.ndarray:
    """The row ``d`` (2 n_dof) with ``d z`` the signal ``name`` of ``model``.

    Parameters
    ----------
    model : HPAMDModel
    name : str
        A name of :meth:`~control_design.model.HPAMDModel.sensor_names`.

    Returns
    -------
    ndarray, shape (2 n_dof,)

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    strokes, actuators = model.amd_names("amd_stroke"), model.amd_names("actuator_stroke")
    if name in strokes:
        return model.stroke_matrix()[strokes.index(name)]
    if name in actuators:
        j = actuators.index(name)
        return model.stroke_matrix()[j] / model.amds[j].alpha
    drifts = drift_names(model.n_floors)
    if name in drifts:
        return model.drift_matrix()[drifts.index(name)]
    try:
        index = model.state_index(name)
    except ValueError:
        raise ValueError(f"outputs: unknown signal {name!r}; known: "
                         f"{', '.join(model.sensor_names())}") from None
    return np.eye(2 * model.n_dof)[index]


def selection_matrix(model: HPAMDModel, names) -> np.ndarray:
    """Matrix D (r x 2 n_dof) of ``model`` with ``y = D z``, one row per named signal.

    Parameters
    ----------
    model : HPAMDModel
    names : iterable of str
        Names of :meth:`~control_design.model.HPAMDModel.sensor_names`,
        linearly independent.

    Returns
    -------
    ndarray, shape (r, 2 n_dof)

    Raises
    ------
    ValueError
        For no name, an unknown one, or names repeated or linearly dependent.
    """
    names = list(names)
    if not names:
        raise ValueError("outputs must name at least one state")
    D = np.zeros((len(names), 2 * model.n_dof))
    for row, name in enumerate(names):
        D[row] = sensor_row(model, name)
    if np.linalg.matrix_rank(D) < len(names):
        raise ValueError(f"outputs must not repeat a state or be linearly dependent: "
                         f"{names}")
    return D
