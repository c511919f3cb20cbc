"""Actuator limits: force, velocity and stroke of the MTS 244.11 of section 2.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import (
    ACTUATOR_CAPACITY_N,
    ACTUATOR_DYNAMIC_STROKE_M,
    ACTUATOR_VELOCITY_LIMIT_M_S,
)
from .validation import check_choice, check_positive

__all__ = ['ActuatorLimits', 'MTS244', 'LIMIT_PRESETS', 'limits_from_name']




@dataclass(frozen=True)
class ActuatorLimits:
    """Limits of the actuator, at the piston; ``None`` means unlimited.

    Attributes
    ----------
    force_n : float or None
        Force capacity F (N).
    stroke_m : float or None
        Piston stroke S (m, ±); the mass block moves ``α S``.
    velocity_m_s : float or None
        Piston velocity V (m/s, ±); the mass block moves at ``α V``.
    name : str
    """

    force_n: float | None = None
    stroke_m: float | None = None
    velocity_m_s: float | None = None
    name: str = "custom"

    def __post_init__(self) -> None:
        for key in ("force_n", "stroke_m", "velocity_m_s"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, check_positive(key, value))

    @classmethod
    def mts244(cls) -> ActuatorLimits:
        """The MTS 244.11 of the paper: 1.5 t, ±7.5 cm, 0.33 m/s (docs/LIMITS.md)."""
        return cls(force_n=ACTUATOR_CAPACITY_N,
                   stroke_m=ACTUATOR_DYNAMIC_STROKE_M,
                   velocity_m_s=ACTUATOR_VELOCITY_LIMIT_M_S, name="mts244")

    def as_dict(self) -> dict:
        """The limits as a JSON-ready ``dict`` (name, N, m, m/s)."""
        return {"name": self.name, "force_n": self.force_n, "stroke_m": self.stroke_m,
                "velocity_m_s": self.velocity_m_s}

    def bounds(self) -> tuple[float, float, float]:
        """``(F, S, V)`` with ``inf`` for an unlimited quantity."""
        inf = np.inf
        return (inf if self.force_n is None else self.force_n,
                inf if self.stroke_m is None else self.stroke_m,
                inf if self.velocity_m_s is None else self.velocity_m_s)


#: The paper's actuator.
MTS244 = ActuatorLimits.mts244()

#: Names accepted by ``--limits``.
LIMIT_PRESETS: dict[str, ActuatorLimits | None] = {"none": None, "mts244": MTS244}


def limits_from_name(name: str) -> ActuatorLimits | None:
    """The preset ``name`` of :data:`LIMIT_PRESETS`.

    Parameters
    ----------
    name : str
        A key of :data:`LIMIT_PRESETS` (``"none"``, ``"mts244"``).

    Returns
    -------
    ActuatorLimits or None
        The limits; None for an unlimited actuator.
    """
    check_choice("limits", name, tuple(LIMIT_PRESETS))
    return LIMIT_PRESETS[name]
