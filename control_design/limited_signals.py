"""What a response of the saturating engine carries besides its histories.

:class:`LimitedSignals`, held by a :class:`~control_design.histories.ResponseHistory`
(its ``limited``) and re-exported by :mod:`control_design.histories`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LimitedSignals", "LIMITED_FIELDS"]


#: The arrays of a :class:`LimitedSignals` (after ``limits``, ``law``, ``engine``).
LIMITED_FIELDS = ("limits", "law", "engine", "xi", "command", "controller_force",
                  "flow_correction", "end_stop_force", "force_saturated", "velocity_limited",
                  "at_end_stop", "velocity_unheld")


@dataclass
class LimitedSignals:
    """What a response of the saturating engine carries besides its histories.

    ``force[k]`` of the response is the actuator force at the piston as the
    sample that starts at ``t_k`` begins: the command acting then (``u_k``
    without delay, a command in flight with one), saturated, less what the
    flow limit takes away over that sample.  The end-stop force is not part
    of it (it is in ``end_stop_force`` and in the roof acceleration).  Arrays
    have one value per sample; for several AMDs one column each.

    Attributes
    ----------
    limits : ActuatorLimits or None
        The limits applied (None: linear).
    law : DelayedLaw
        The control law, delay included.
    engine : str
        ``"linear"`` (no limit bound) or ``"step"``.
    xi : ndarray, shape (T, 2 n_dof + L)
        The loop state, plant states then the L commands in flight.
    command : ndarray, shape (T,)
        The controller's command before saturation, ``K ξ_k`` (+ ``G n_k``) (N).
    controller_force : ndarray, shape (T,)
        The command after saturation, the controller's output (N).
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

    limits: object = None
    law: object = None
    engine: str = "linear"
    xi: np.ndarray | None = None
    command: np.ndarray | None = None
    controller_force: np.ndarray | None = None
    flow_correction: np.ndarray | None = None
    end_stop_force: np.ndarray | None = None
    force_saturated: np.ndarray | None = None
    velocity_limited: np.ndarray | None = None
    at_end_stop: np.ndarray | None = None
    velocity_unheld: np.ndarray | None = None
