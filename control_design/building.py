"""A linear building and the AMDs on it, in SI: what a structure file describes.

Matrices and per-floor lists run roof first, like Table I: row 0 is the roof,
the last row the first floor above the ground.  An AMD's ``floor`` counts
down from the roof (1 = roof), as in a structure file's ``[amd]`` table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .constants import COUPLINGS, PAPER_AMD_MASS_KG
from .validation import check_choice, check_nonnegative, check_positive

__all__ = ["AMDSpec", "Building"]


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
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    amds: tuple[AMDSpec, ...] = field(default_factory=tuple)
    name: str = "building"
    source: str | None = None

    @property
    def n_floors(self) -> int:
        """Number of floors above the ground (storeys)."""
        return int(np.shape(self.mass)[0])

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of ``(M_s, C_s, K_s)``, the order ``HPAMDModel(structure=...)`` takes."""
        return (np.array(self.mass, float), np.array(self.damping, float),
                np.array(self.stiffness, float))
