"""The checked inputs of a model: the structure's matrices and its AMDs.

:class:`~control_design.model.HPAMDModel` takes the structure as arrays, a
:class:`~control_design.building.Building` or Table I's default, and its AMDs
as ``amds=``, the building's or the single-AMD keywords; this module resolves
and checks them, naming the parameter at fault.
"""

from __future__ import annotations

import numpy as np

from .building import AMDSpec, Building
from .constants import COUPLINGS, PAPER_AMD_MASS_KG, structure_matrices_si
from .validation import (
    check_choice,
    check_definite,
    check_nonnegative,
    check_positive,
    check_square,
)
from .work_limits import floor_count_problem

__all__ = ["AMD_KEYWORDS", "AMD_SPEC_FIELD", "checked_structure", "amd_specs"]

#: The single AMD's keyword arguments and the paper's values for them.
AMD_KEYWORDS = {"alpha": 4.0, "mass": PAPER_AMD_MASS_KG, "coupling": "paper",
                 "amd_damping": 0.0, "amd_stiffness": 0.0, "floor": 1}
#: AMDSpec field of each keyword.
AMD_SPEC_FIELD = {key: key.removeprefix("amd_") for key in AMD_KEYWORDS}


def checked_structure(structure, building) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M_s, C_s, K_s)`` in SI from ``structure=`` or ``building=`` (default: Table I), checked.

    The floors are counted against the ``floors`` work limit (and the
    ``matrix_mb`` of the three matrices), the same limits as a structure
    file's (:func:`~control_design.work_limits.floor_count_problem`), before
    any check that costs the cube of their number.

    Parameters
    ----------
    structure : tuple of arrays or None
        ``(M_s, C_s, K_s)``: square, symmetric, ``M_s`` positive definite,
        ``C_s`` and ``K_s`` positive semidefinite.
    building : Building or None
        A building whose matrices to use instead.

    Returns
    -------
    M_s, C_s, K_s : ndarray, shape (n, n)

    Raises
    ------
    ValueError
        Naming the parameter: both given, a wrong type, shape or
        definiteness, or more floors than the limit.
    """
    if structure is not None and building is not None:
        raise ValueError("give structure or building, not both")
    if building is not None:
        if not isinstance(building, Building):
            raise ValueError("building must be a control_design.building.Building")
        structure = building.matrices()
    if structure is None:
        return structure_matrices_si()
    if len(structure) != 3:
        raise ValueError("structure must be a tuple (M_s, C_s, K_s)")
    ms = check_square("M_s", structure[0])
    n = ms.shape[0]
    too_many = floor_count_problem(n)
    if too_many:
        raise ValueError(f"structure: {too_many}")
    cs, ks = (check_square(name, arr, n)
              for name, arr in zip(("C_s", "K_s"), structure[1:], strict=True))
    check_definite("M_s", ms)
    check_definite("C_s", cs, semi=True)
    check_definite("K_s", ks, semi=True)
    return ms, cs, ks


def amd_specs(given: dict, amds, building) -> tuple[AMDSpec, ...]:
    """The AMDs from ``amds=``, ``building=`` and the single-AMD keywords, checked.

    Parameters
    ----------
    given : dict
        The single-AMD keywords of :data:`AMD_KEYWORDS` as given (None: not
        given).
    amds : sequence of AMDSpec or None
        Several AMDs; the keywords given must then repeat their defaults.
    building : Building or None
        A building whose AMDs apply when ``amds`` is None.

    Returns
    -------
    tuple of AMDSpec

    Raises
    ------
    ValueError
        Naming the keyword or ``amds[j]`` at fault.
    """
    explicit = {key: value for key, value in given.items() if value is not None}
    for key, value in explicit.items():  # errors name the keyword, not the AMDSpec field
        if key in ("alpha", "mass"):
            explicit[key] = check_positive(key, value)
        elif key in ("amd_damping", "amd_stiffness"):
            explicit[key] = check_nonnegative(key, value)
        elif key == "coupling":
            check_choice(key, value, COUPLINGS)
    # With several AMDs the single-AMD keywords may only repeat their defaults.
    conflicting = sorted(key for key, value in explicit.items()
                         if value != AMD_KEYWORDS[key])
    if amds is not None:
        if conflicting:
            raise ValueError(f"amds: leave {', '.join(conflicting)} at their defaults "
                             f"when the AMDs are given as a sequence of AMDSpec")
        specs = tuple(amds)
        if not specs:
            raise ValueError("amds must hold at least one AMDSpec")
        for j, spec in enumerate(specs):
            if not isinstance(spec, AMDSpec):
                raise ValueError(f"amds[{j}] must be an AMDSpec, got {type(spec).__name__}")
        return specs
    base = building.amds if building is not None else ()
    if len(base) > 1:
        if conflicting:
            raise ValueError(f"building has {len(base)} AMDs: {', '.join(conflicting)} "
                             f"apply to a single AMD")
        return tuple(base)
    values = {key: getattr(base[0], AMD_SPEC_FIELD[key]) if base else default
              for key, default in AMD_KEYWORDS.items()}
    values.update(explicit)
    return (AMDSpec(**{AMD_SPEC_FIELD[key]: value for key, value in values.items()}),)
