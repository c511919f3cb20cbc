"""A linear building and the AMDs on it, in SI: what a structure file describes.

Matrices and per-floor lists run roof first, like Table I: row 0 is the roof,
the last row the first floor above the ground.  An AMD's ``floor`` counts
down from the roof (1 = roof), as in a structure file's ``[amd]`` table.

The helpers build the matrices a structure file may leave implicit: a shear
building's stiffness from its storey springs (:func:`shear_stiffness`),
classical modal damping from one ratio per mode (:func:`classical_damping`)
and Rayleigh damping from two ratios at two modes (:func:`rayleigh_damping`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .constants import COUPLINGS, PAPER_AMD_MASS_KG
from .validation import check_choice, check_nonnegative, check_positive

__all__ = ["AMDSpec", "Building", "shear_stiffness", "undamped_modes", "classical_damping",
           "rayleigh_coefficients", "rayleigh_damping"]


@dataclass(frozen=True)
class AMDSpec:
    """One active mass driver: where it sits and what it is.

    Parameters
    ----------
    floor : int
        Level it stands on, counted down from the roof (1 = roof).
    alpha : float
        Stroke amplification of the pulley block (mass stroke / actuator stroke).
    mass : float
        Mass block m_a (kg).
    stiffness, damping : float
        Centring spring K_a (N/m) and damper C_a (N·s/m) between the mass
        block and its floor.
    coupling : {"paper", "momentum"}
        Where the actuator force acts, see :data:`control_design.constants.COUPLINGS`.
    """

    floor: int = 1
    alpha: float = 4.0
    mass: float = PAPER_AMD_MASS_KG
    stiffness: float = 0.0
    damping: float = 0.0
    coupling: str = "paper"

    def __post_init__(self) -> None:
        if isinstance(self.floor, bool) or int(self.floor) != self.floor or self.floor < 1:
            raise ValueError(f"floor must be a positive integer (1 = roof), got {self.floor!r}")
        object.__setattr__(self, "floor", int(self.floor))
        object.__setattr__(self, "alpha", check_positive("alpha", self.alpha))
        object.__setattr__(self, "mass", check_positive("mass", self.mass))
        object.__setattr__(self, "stiffness", check_nonnegative("stiffness", self.stiffness))
        object.__setattr__(self, "damping", check_nonnegative("damping", self.damping))
        object.__setattr__(self, "coupling", check_choice("coupling", self.coupling, COUPLINGS))


@dataclass(frozen=True, eq=False)
class Building:
    """The structure's (M_s, C_s, K_s) in kg, N·s/m, N/m (roof first) and its AMDs.

    Attributes
    ----------
    mass, damping, stiffness : ndarray, shape (n, n)
    amds : tuple of AMDSpec
        Possibly empty (the bare structure).
    name : str
        A short label for reports.
    source : str or None
        The file it was read from, if any.
    hysteresis : Hysteresis or None
        Hysteretic storeys (:mod:`control_design.hysteresis`); None: linear.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    amds: tuple[AMDSpec, ...] = field(default_factory=tuple)
    name: str = "building"
    source: str | None = None
    hysteresis: object | None = None

    @property
    def n_floors(self) -> int:
        """Number of floors above the ground (storeys)."""
        return int(np.shape(self.mass)[0])

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of ``(M_s, C_s, K_s)``, the order ``HPAMDModel(structure=...)`` takes."""
        return (np.array(self.mass, float), np.array(self.damping, float),
                np.array(self.stiffness, float))


# --- matrices a structure file may leave implicit --------------------------------

def shear_stiffness(storey_stiffness) -> np.ndarray:
    """Stiffness matrix of a shear building from its storey springs, roof first.

    ``storey_stiffness[0]`` is the storey just below the roof, the last entry
    the storey on the ground (N/m).  Floor ``j`` (roof first) is tied to floor
    ``j + 1`` by spring ``j`` and the lowest floor to the ground by the last.

    Parameters
    ----------
    storey_stiffness : array_like, shape (n,)
        Storey springs, roof storey first (N/m).

    Returns
    -------
    ndarray, shape (n, n)
        Stiffness matrix (N/m).
    """
    k = np.array(storey_stiffness, dtype=float)
    if k.ndim != 1 or k.size < 1:
        raise ValueError(f"storey_stiffness must be a list of numbers, got shape {k.shape}")
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ValueError(f"storey_stiffness must be positive and finite, got {k.tolist()}")
    n = k.size
    K = np.zeros((n, n))
    for j in range(n):
        K[j, j] += k[j]
        if j + 1 < n:  # the floor below; for the last spring it is the ground
            K[j + 1, j + 1] += k[j]
            K[j, j + 1] = K[j + 1, j] = -k[j]
    return K


def undamped_modes(mass, stiffness) -> tuple[np.ndarray, np.ndarray]:
    """Circular frequencies ω (rad/s, ascending) and mass-normalised mode shapes.

    Solves ``K φ = ω² M φ``; the columns ``Φ`` satisfy ``Φᵀ M Φ = I``.

    Parameters
    ----------
    mass : array_like, shape (n, n)
        Mass matrix (kg).
    stiffness : array_like, shape (n, n)
        Stiffness matrix (N/m).

    Returns
    -------
    omega : ndarray, shape (n,)
        Circular frequencies (rad/s), ascending.
    shapes : ndarray, shape (n, n)
        Mass-normalised mode shapes, one per column.
    """
    eigenvalues, shapes = scipy.linalg.eigh(np.asarray(stiffness, float),
                                            np.asarray(mass, float))
    if np.any(eigenvalues <= 0):
        raise ValueError("the stiffness matrix must be positive definite (a mode has "
                         f"ω² = {eigenvalues.min():.3g})")
    return np.sqrt(eigenvalues), shapes


def _ratios(name: str, ratios, count: int) -> np.ndarray:
    zeta = np.array(ratios, dtype=float)
    if zeta.shape != (count,):
        raise ValueError(f"{name} must hold {count} ratios, got shape {zeta.shape}")
    if not np.all((zeta >= 0) & (zeta < 1)):
        raise ValueError(f"{name} must lie in [0, 1), got {zeta.tolist()}")
    return zeta


def classical_damping(mass, stiffness, ratios) -> np.ndarray:
    """Classical (modal) damping: mode ``i`` (ascending frequency) gets ratio ``ratios[i]``.

    ``C = M Φ diag(2 ζ_i ω_i) Φᵀ M`` with the mass-normalised undamped modes,
    so that ``Φᵀ C Φ = diag(2 ζ_i ω_i)``.

    Parameters
    ----------
    mass : array_like, shape (n, n)
        Mass matrix (kg).
    stiffness : array_like, shape (n, n)
        Stiffness matrix (N/m).
    ratios : array_like, shape (n,)
        Damping ratio of each mode, ascending frequency (dimensionless).

    Returns
    -------
    ndarray, shape (n, n)
        Damping matrix (N s/m).
    """
    M = np.asarray(mass, float)
    omega, shapes = undamped_modes(M, stiffness)
    zeta = _ratios("damping_ratios", ratios, omega.size)
    MPhi = M @ shapes
    C = MPhi @ np.diag(2.0 * zeta * omega) @ MPhi.T
    return (C + C.T) / 2  # symmetric to the last bit


def rayleigh_coefficients(mass, stiffness, modes, ratios) -> tuple[float, float]:
    """``(a0, a1)`` of ``C = a0 M + a1 K`` with ratio ``ratios[k]`` at mode ``modes[k]``.

    Modes are numbered 1 (lowest frequency) up; ``ζ = a0 / (2 ω) + a1 ω / 2``.

    Parameters
    ----------
    mass : array_like, shape (n, n)
        Mass matrix (kg).
    stiffness : array_like, shape (n, n)
        Stiffness matrix (N/m).
    modes : sequence of int, length 2
        The two modes, numbered from 1.
    ratios : sequence of float, length 2
        Damping ratio at each of them (dimensionless).

    Returns
    -------
    a0 : float
        Mass coefficient (1/s).
    a1 : float
        Stiffness coefficient (s).
    """
    omega, _ = undamped_modes(mass, stiffness)
    if len(modes) != 2 or len(set(modes)) != 2 or not all(
            isinstance(m, (int, np.integer)) and 1 <= m <= omega.size for m in modes):
        raise ValueError(f"Rayleigh damping needs two different modes in 1..{omega.size}, "
                         f"got {list(modes)!r}")
    zeta = _ratios("Rayleigh ratios", ratios, 2)
    w = omega[[modes[0] - 1, modes[1] - 1]]
    a0, a1 = np.linalg.solve(np.column_stack([1.0 / (2.0 * w), w / 2.0]), zeta)
    return float(a0), float(a1)


def rayleigh_damping(mass, stiffness, modes, ratios) -> np.ndarray:
    """Rayleigh damping ``a0 M + a1 K`` with two ratios at two modes.

    Raises ``ValueError`` when the pair gives some other mode a ratio below
    zero (a negative coefficient can): the matrix would not be a damper.

    Parameters
    ----------
    mass : array_like, shape (n, n)
        Mass matrix (kg).
    stiffness : array_like, shape (n, n)
        Stiffness matrix (N/m).
    modes : sequence of int, length 2
        The two modes, numbered from 1.
    ratios : sequence of float, length 2
        Damping ratio at each of them (dimensionless).

    Returns
    -------
    ndarray, shape (n, n)
        Damping matrix (N s/m).
    """
    a0, a1 = rayleigh_coefficients(mass, stiffness, modes, ratios)
    omega, _ = undamped_modes(mass, stiffness)
    zeta = a0 / (2.0 * omega) + a1 * omega / 2.0
    if np.any(zeta < 0):
        mode = int(np.argmin(zeta)) + 1
        raise ValueError(f"Rayleigh damping with ratios {list(ratios)} at modes "
                         f"{list(modes)} (a0 = {a0:.3g}, a1 = {a1:.3g}) gives mode {mode} "
                         f"the ratio {zeta.min():.3g} < 0")
    return a0 * np.asarray(mass, float) + a1 * np.asarray(stiffness, float)
