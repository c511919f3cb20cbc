"""Plausibility of input values: plain decimal numbers, and the ranges past which a value
is probably a mistake (docs/WORK_LIMITS.md).

A number in a record file or on the command line is plain decimal
(``-1.5e-3``): Python's ``float`` also takes ``1_0`` (ten), which in a data
file is a typo, not a number.  Values outside the documented physical ranges
below, a sampling period that aliases the building's modes, a PGA above 3 g
or a period above 0.1 s are *warned* about, not refused: a researcher may
mean them, and the computation is well defined.  Each check returns the
warning's text (or None) and costs no more than the model's own size.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

__all__ = ["PLAIN_DECIMAL", "plain_decimal_problem", "PhysicalRange", "RANGES",
           "range_warning", "nyquist_warning", "model_warnings", "pga_warning", "dt_warning"]

#: A plain decimal number: digits with an optional point and exponent (no ``_``,
#: no ``inf``/``nan``, no hexadecimal).
PLAIN_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def plain_decimal_problem(text: str) -> str | None:
    """Why ``text`` is not a plain decimal number (None if it is).

    Parameters
    ----------
    text : str
        The number as typed.

    Returns
    -------
    str or None
    """
    if PLAIN_DECIMAL.fullmatch(text.strip()):
        return None
    return f"not a plain decimal number (digits, '.', an exponent; no '_'): {text!r}"


@dataclass(frozen=True)
class PhysicalRange:
    """The range of a quantity in buildings and AMDs that exist, and why.

    Attributes
    ----------
    what : str
        The quantity, in words.
    low, high : float
        The range, in ``unit``.
    unit : str
        The unit (SI), empty for a ratio.
    why : str
        Where the range comes from.
    """

    what: str
    low: float
    high: float
    unit: str
    why: str

    def warning(self, value: float, where: str) -> str | None:
        """The warning for ``value`` outside the range, or None within it.

        Parameters
        ----------
        value : float
            The value, in the range's unit.
        where : str
            What gave it (an option or a file's key), for the message.

        Returns
        -------
        str or None
        """
        if self.low <= value <= self.high:
            return None
        unit = f" {self.unit}" if self.unit else ""
        side = f"above {self.high:g}" if value > self.high else f"below {self.low:g}"
        return (f"{where} = {value:g}{unit}: {self.what} {side}{unit} ({self.why}); "
                f"computed as given, but probably not what was meant")


#: The documented ranges (docs/WORK_LIMITS.md, "Plausibility").
RANGES = {
    "alpha": PhysicalRange("stroke amplification α", 0.1, 100.0, "",
                           "a pulley block multiplies the stroke a few times; the paper "
                           "uses 1 to 4"),
    "amd_mass": PhysicalRange("an AMD mass", 1.0, 1e7, "kg",
                              "laboratory AMDs weigh kilograms, the largest tuned masses "
                              "of towers hundreds of tonnes"),
    "floor_mass": PhysicalRange("a floor mass", 1.0, 1e8, "kg",
                                "from a laboratory model's floor to a tower's"),
    "storey_stiffness": PhysicalRange("a storey stiffness (diagonal of K)", 1e2, 1e12, "N/m",
                                      "from a laboratory model's storey to a tower's core"),
    "pga_g": PhysicalRange("a peak ground acceleration", 0.0, 3.0, "g",
                           "the largest recorded are about 3 g"),
    "dt": PhysicalRange("a controller sampling period", 0.0, 0.1, "s",
                        "an active control loop samples at 10 Hz or faster; the loop is "
                        "probably unstable"),
}


def range_warning(key: str, value: float, where: str) -> str | None:
    """The warning for ``value`` of quantity ``key`` of :data:`RANGES` (None within it).

    Parameters
    ----------
    key : str
        A key of :data:`RANGES`.
    value : float
        The value, in the range's unit (SI).
    where : str
        What gave it (an option or a file's key), for the message.

    Returns
    -------
    str or None
    """
    return RANGES[key].warning(float(value), where)


def pga_warning(pga_g: float, where: str = "--pga") -> str | None:
    """A PGA above 3 g.

    Parameters
    ----------
    pga_g : float
        Peak ground acceleration (g).
    where : str, default "--pga"
        What gave it, for the message.

    Returns
    -------
    str or None
    """
    return range_warning("pga_g", pga_g, where)


def dt_warning(dt: float, where: str = "--dt") -> str | None:
    """A sampling period above 0.1 s.

    Parameters
    ----------
    dt : float
        Sampling interval (s).
    where : str, default "--dt"
        What gave it, for the message.

    Returns
    -------
    str or None
    """
    return range_warning("dt", dt, where)


def nyquist_warning(Ms: np.ndarray, Ks: np.ndarray, dt: float, where: str = "the building",
                    dt_name: str = "--dt") -> str | None:
    """The building's highest undamped mode above the Nyquist frequency 1/(2Δt).

    Parameters
    ----------
    Ms : ndarray, shape (n, n)
        Mass matrix (kg).
    Ks : ndarray, shape (n, n)
        Stiffness matrix (N/m).
    dt : float
        Sampling interval (s).
    where : str, default "the building"
        What the building is, for the message.
    dt_name : str, default "--dt"
        What gave ``dt``, for the message.

    Returns
    -------
    str or None
    """
    import scipy.linalg  # deferred: the model has loaded it already

    try:
        lam = scipy.linalg.eigh(Ks, Ms, eigvals_only=True)
    except (ValueError, np.linalg.LinAlgError):
        return None  # not definite: the model's own checks say so
    lam = lam[np.isfinite(lam) & (lam > 0)]
    if not lam.size:
        return None
    f_top, nyquist = math.sqrt(float(lam.max())) / (2 * math.pi), 0.5 / dt
    if f_top <= nyquist:
        return None
    above = int(np.sum(np.sqrt(lam) / (2 * math.pi) > nyquist))
    return (f"{where}: {above} of its {lam.size} modes lie above the Nyquist frequency "
            f"{nyquist:g} Hz of {dt_name} {dt:g} s (highest {f_top:.4g} Hz): the sampled "
            f"loop aliases them, so the modal table shows other frequencies; check the "
            f"file's units (mass in kg, stiffness in N/m) or use a smaller {dt_name}")


def model_warnings(model, dt: float, dt_name: str = "--dt") -> list[str]:
    """Every plausibility warning of a model (its AMDs, floors, storeys) at period ``dt``.

    Parameters
    ----------
    model : HPAMDModel
        The building with its AMDs.
    dt : float
        Sampling interval (s).
    dt_name : str, default "--dt"
        What gave ``dt``, for the message.

    Returns
    -------
    list of str
    """
    out = []
    for j, amd in enumerate(model.amds, 1):
        label = "AMD" if model.n_amds == 1 else f"AMD #{j}"
        out.append(range_warning("alpha", amd.alpha, f"{label} alpha"))
        out.append(range_warning("amd_mass", amd.mass, f"{label} mass"))
    masses, springs = np.diag(model.Ms), np.diag(model.Ks)
    for key, values, label in (("floor_mass", masses, "floor mass"),
                               ("storey_stiffness", springs, "stiffness")):
        rng = RANGES[key]
        bad = np.flatnonzero(~((values >= rng.low) & (values <= rng.high)))
        if bad.size:
            out.append(rng.warning(float(values[bad[0]]), f"{model.building_name} {label} "
                                   f"#{bad[0] + 1} (roof first)"))
    out.append(dt_warning(dt, dt_name))
    out.append(nyquist_warning(model.Ms, model.Ks, dt, f"{model.building_name}", dt_name))
    return [w for w in out if w]
