"""The ground-motion type and its time scaling.

A :class:`GroundMotion` is a uniformly sampled ground acceleration in m/s²,
starting at t = 0; :func:`scale_time` compresses or stretches its time axis
with the accelerations unchanged.  Readers, resampling and PGA scaling are in
:mod:`control_design.records`, which re-exports these names.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .constants import STANDARD_GRAVITY
from .validation import check_finite_array, check_positive
from .work_limits import check_magnitude

__all__ = ["GroundMotion", "check_time_scale", "scale_time"]


@dataclass(frozen=True, eq=False)  # arrays: identity, not element-wise, equality
class GroundMotion:
    """A uniformly sampled ground acceleration.

    Parameters
    ----------
    name : str
        Label for reports and figures.
    dt : float
        Sampling period (s), > 0.
    accel : array_like, shape (n,)
        Ground acceleration ẍ_g in m/s², finite, n >= 2; sample k is at
        t = k·dt.  Stored as a read-only float array.
    time_scale : float
        The factor its time axis was scaled by (default 1: real time;
        :func:`scale_time`).

    Raises
    ------
    ValueError
        A non-finite or non-positive ``dt``, a non-finite sample, fewer than
        two samples, a duration ``dt·(n-1)`` that overflows, or a sample over
        the ``pga_g`` work limit (docs/WORK_LIMITS.md).
    """

    name: str
    dt: float
    accel: np.ndarray
    time_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", check_positive("dt", self.dt))
        object.__setattr__(self, "time_scale", check_time_scale(self.time_scale))
        accel = check_finite_array("accel", self.accel, ndim=1).copy()
        if accel.size < 2:
            raise ValueError(f"accel must have at least 2 samples, got {accel.size}")
        if not math.isfinite(self.dt * (accel.size - 1)):
            raise ValueError(f"dt = {self.dt:g} s over {accel.size} samples: the duration "
                             f"is not finite")
        check_magnitude("accel", float(np.max(np.abs(accel))))
        accel.setflags(write=False)
        object.__setattr__(self, "accel", accel)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.accel.size)

    @functools.cached_property
    def time(self) -> np.ndarray:
        """Sample times ``k·dt`` (s), read-only (made once: every response holds it)."""
        time = self.dt * np.arange(self.accel.size)
        time.setflags(write=False)
        return time

    @property
    def duration(self) -> float:
        """Time of the last sample (s)."""
        return self.dt * (self.accel.size - 1)

    @property
    def pga(self) -> float:
        """Peak ground acceleration max|ẍ_g| in m/s² (:attr:`pga_g` in g, as ``--pga``)."""
        return float(np.max(np.abs(self.accel)))

    @property
    def pga_m_s2(self) -> float:
        """Peak ground acceleration max|ẍ_g| (m/s²), the same as :attr:`pga`."""
        return self.pga

    @property
    def pga_g(self) -> float:
        """Peak ground acceleration in g (9.80665 m/s²), the unit of ``--pga``."""
        return self.pga / STANDARD_GRAVITY

    @property
    def pga_time(self) -> float:
        """Time of the first sample at the peak (s)."""
        return float(self.dt * np.argmax(np.abs(self.accel)))

    def __repr__(self) -> str:
        scale = "" if self.time_scale == 1.0 else f", time_scale={self.time_scale:g}"
        return (f"GroundMotion(name={self.name!r}, dt={self.dt:g}, "
                f"n_samples={self.n_samples}, pga={self.pga / STANDARD_GRAVITY:.4g} g{scale})")


def check_time_scale(value, name: str = "time_scale") -> float:
    """``value`` as a float if it is a finite number > 0, else ``ValueError`` naming ``name``.

    Parameters
    ----------
    value : float
        The factor on a record's time axis.
    name : str
        The parameter's name in the message.

    Returns
    -------
    float
    """
    return check_positive(name, value)


def scale_time(record: GroundMotion, factor: float) -> GroundMotion:
    """The record with its time axis multiplied by ``factor``, accelerations unchanged.

    The samples are the record's own (no interpolation): sample k moves from
    ``k·dt`` to ``k·factor·dt``.  When ``factor·dt`` equals the controller's
    Δt the controller sees exactly the record's samples.  ``factor = 1``
    returns the record itself.

    Parameters
    ----------
    record : GroundMotion
    factor : float
        Finite and > 0; 0.5 halves the duration (a 1/4-scale shaking-table
        model under equal accelerations).

    Returns
    -------
    GroundMotion
        ``time_scale`` is the record's times ``factor``.
    """
    if not isinstance(record, GroundMotion):
        raise ValueError("record must be a GroundMotion")
    factor = check_time_scale(factor)
    if factor == 1.0:
        return record
    return GroundMotion(name=record.name, dt=record.dt * factor, accel=record.accel,
                        time_scale=record.time_scale * factor)
