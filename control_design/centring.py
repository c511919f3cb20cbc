"""AMD drift under velocity-only feedback, and its centring.

With the paper's outputs (roof and AMD velocities) nothing feeds back the
AMD *position*: the closed loop keeps a pole at z = 1 and the mass block
goes wherever the velocities take it.  A record with a constant acceleration
offset ``a_0`` (a baseline-uncorrected record) makes it drift at a constant
speed: in the steady state the structure is at rest, the mass moves at
``v_d`` and the actuator force ``u = G_a v_d`` balances the inertial load
``-m_a a_0`` on the mass (``-u/α = m_a a_0``), so

    v_d = -α m_a a_0 / G_a                              (drift speed)

with ``G_a`` the gain on the AMD velocity.  A centring spring ``K_a`` (and
damper ``C_a``) between the mass and the roof bounds it: the steady stroke is
``-m_a a_0 / K_a``.  Both are the paper's own ``K_a`` and ``C_a`` of
section 4.1 (zero there), so the gain is redesigned with them in ``K`` and
``Q``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .model import HPAMDModel
from .records import GroundMotion, as_record
from .validation import check_finite_array, check_nonnegative, check_positive

__all__ = [
    "offset_record",
    "centering_parameters",
    "centered_model",
    "parse_centering",
]


def offset_record(record: GroundMotion, offset: float, name: str | None = None,
                  pad_seconds: float = 0.0) -> GroundMotion:
    """The record with a constant acceleration offset (m/s²) added.

    Parameters
    ----------
    record : GroundMotion
    offset : float
        ``a_0`` in m/s² (0.005 g = 0.049 m/s², a baseline-uncorrected record).
    name : str, optional
    pad_seconds : float
        Zeros appended before the offset is added (the ground at rest after
        the record, so that the drift goes on).

    Returns
    -------
    GroundMotion
    """
    record = as_record(record)
    a0 = float(check_finite_array("offset", offset, ndim=0))
    pad = int(round(check_nonnegative("pad_seconds", pad_seconds) / record.dt))
    accel = np.concatenate([record.accel, np.zeros(pad)]) + a0
    label = name or f"{record.name} + {a0:g} m/s² offset"
    return GroundMotion(label, record.dt, accel, time_scale=record.time_scale)


def centering_parameters(mass: float, frequency_hz: float,
                         damping_ratio: float = 0.0) -> tuple[float, float]:
    """``(K_a, C_a)`` of a centring spring and damper for the mass block alone.

    ``K_a = m_a ω²`` and ``C_a = 2 ζ m_a ω`` with ``ω = 2π f``: the mass block
    on its centring device, the roof held, would oscillate at ``f`` with
    damping ratio ``ζ``.  At the actuator piston (through the pulley block)
    the same spring is ``α² K_a``.

    Parameters
    ----------
    mass : float
        Mass block (kg).
    frequency_hz : float
        Frequency of the mass block on its device (Hz).
    damping_ratio : float, default 0.0
        Damping ratio of the device (dimensionless).

    Returns
    -------
    K_a : float
        Centring spring (N/m).
    C_a : float
        Centring damper (N s/m).
    """
    m = check_positive("mass", mass)
    f = check_positive("frequency_hz", frequency_hz)
    zeta = check_nonnegative("damping_ratio", damping_ratio)
    omega = 2 * math.pi * f
    return m * omega**2, 2 * zeta * m * omega


def centered_model(model: HPAMDModel, frequency_hz: float | None = None,
                   damping_ratio: float = 0.0, *, stiffness: float | None = None,
                   damping: float | None = None) -> HPAMDModel:
    """``model`` with a centring device: by frequency and ratio, or ``K_a``/``C_a`` in SI.

    The building (matrices and name) and every AMD, on its floor, are kept;
    every AMD gets the device (by frequency: tuned to its own mass).

    Parameters
    ----------
    model : HPAMDModel
        The building with its AMDs.
    frequency_hz : float, optional
        Frequency each mass block is tuned to (Hz).
    damping_ratio : float, default 0.0
        Damping ratio of the device (dimensionless).
    stiffness : float, optional
        Centring spring ``K_a`` (N/m), instead of ``frequency_hz``.
    damping : float, optional
        Centring damper ``C_a`` (N s/m).

    Returns
    -------
    HPAMDModel
    """
    if not isinstance(model, HPAMDModel):
        raise ValueError("model must be an HPAMDModel")
    if frequency_hz is not None and (stiffness is not None or damping is not None):
        raise ValueError("give frequency_hz (and damping_ratio) or stiffness/damping, "
                         "not both")
    amds = []
    for spec in model.amds:
        if frequency_hz is not None:
            ka, ca = centering_parameters(spec.mass, frequency_hz, damping_ratio)
        else:
            ka = check_nonnegative("stiffness", 0.0 if stiffness is None else stiffness)
            ca = check_nonnegative("damping", 0.0 if damping is None else damping)
        amds.append(dataclasses.replace(spec, stiffness=ka, damping=ca))
    return model.replaced(amds=amds)


def parse_centering(text: str) -> tuple[float, float]:
    """``"0.2"`` or ``"0.2,0.1"`` -> ``(frequency_hz, damping_ratio)`` (for the CLI).

    Parameters
    ----------
    text : str
        ``"f"`` or ``"f,zeta"``: frequency (Hz) and damping ratio.

    Returns
    -------
    frequency_hz, damping_ratio : float
    """
    parts = [p.strip() for p in str(text).split(",")]
    if not 1 <= len(parts) <= 2:
        raise ValueError(f"centering must be HZ or HZ,ZETA, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"centering must be HZ or HZ,ZETA, got {text!r}") from None
    f = check_positive("centering frequency", values[0])
    zeta = check_nonnegative("centering damping ratio", values[1] if len(values) > 1 else 0.0)
    return f, zeta
