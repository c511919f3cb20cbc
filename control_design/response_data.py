"""The public response types: one earthquake time history as a ``control.TimeResponseData``.

A :class:`Response` is python-control's ``TimeResponseData`` with the
toolbox's named signals: input ``ground_acceleration``, outputs
:func:`~control_design.loops.closed_loop_output_names` (``roof_displacement``,
``roof_absolute_acceleration``, each AMD's ``amd_stroke``,
``actuator_stroke`` and ``actuator_force``, the storey drifts), states the
model's :attr:`~control_design.model.HPAMDModel.state_names`, in
python-control's layout (``outputs`` (outputs, T), ``states`` (states, T)).
The physical histories are also attributes, samples first (``force``,
``amd_stroke``, ``drifts``, ..., and ``state_history`` (T, states)),
computed by :class:`~control_design.histories.ResponseSignals`, which the
light :class:`~control_design.histories.ResponseHistory` shares.

This module imports python-control; :mod:`control_design.histories` does not.
"""

from __future__ import annotations

import control
import numpy as np

from .gain import GainDesign
from .histories import (
    BatchResponse,
    LimitedSignals,
    ResponseSignals,
    response_output_names,
)
from .model import HPAMDModel
from .records import GroundMotion
from .signals import GROUND_ACCELERATION

__all__ = ["Response", "LimitedResponse", "BatchResponse", "response_output_names"]


class Response(ResponseSignals, control.TimeResponseData):
    """One earthquake time history, a ``control.TimeResponseData``.

    Parameters
    ----------
    model : HPAMDModel
    design : GainDesign or None
        None for the uncontrolled structure.
    evaluation : str
        ``"foh"`` or ``"zoh"``.
    record : GroundMotion
        The ground motion at the sampling period used.
    states : ndarray, shape (T, 2 n_dof)
        ``z`` at the samples, samples first (m, m/s; relative to the ground);
        :attr:`state_history` afterwards (``states`` is python-control's
        (2 n_dof, T) layout).
    force : ndarray, shape (T,) or (T, k)
        Actuator forces ``u[k] = G D z[k]`` (N); held over the sample for zoh.
        One AMD: (T,); k AMDs: (T, k).
    extra : dict, optional
    """

    def __init__(self, model: HPAMDModel, design: GainDesign | None, evaluation: str,
                 record: GroundMotion, states: np.ndarray, force: np.ndarray,
                 extra: dict | None = None) -> None:
        ResponseSignals.__init__(self, model, design, evaluation, record, states, force, extra)
        control.TimeResponseData.__init__(
            self, record.time, self.output_history(), states=states.T,
            inputs=record.accel[None], output_labels=response_output_names(model),
            state_labels=model.state_names, input_labels=[GROUND_ACCELERATION],
            title=f"{self.label()} under {record.name}", sysname="hpamd")

    def to_time_response(self) -> Response:
        """The response itself (it is a ``control.TimeResponseData``); kept for callers."""
        return self


class LimitedResponse(LimitedSignals, Response):
    """A :class:`Response` of the saturating engine (:mod:`control_design.saturation`).

    The attributes of :class:`~control_design.histories.LimitedSignals`
    (which limit acted at each sample, the commands, the end-stop force)
    besides a :class:`Response`'s.
    """

    to_time_response = Response.to_time_response
