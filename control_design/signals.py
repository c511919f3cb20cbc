"""The one vocabulary of signal names: plant, designs, responses, JSON, CSV, FMUs.

Floors are numbered as in the paper, ``1`` (first floor above the ground) to
``n`` (the roof); the roof is always called ``roof``.  Storey ``i`` lies
between floor ``i - 1`` (the ground for ``i = 1``) and floor ``i``, and its
drift is ``drift_i = x_i - x_(i-1)``.

AMD signals carry no suffix when the building has one AMD (the paper's case)
and ``_1`` .. ``_k`` (in the order the AMDs are given) when it has several.

============================  ==========================================  =====
name                          meaning                                     unit
============================  ==========================================  =====
``ground_acceleration``       ẍ_g                                          m/s²
``roof_displacement``         x_n, relative to the ground                  m
``floor_<i>_displacement``    x_i (i < n)                                  m
``roof_velocity``             ẋ_n, relative to the ground                  m/s
``floor_<i>_velocity``        ẋ_i (i < n)                                  m/s
``roof_absolute_acceleration``ẍ_n + ẍ_g                                    m/s²
``drift_<i>``                 x_i - x_(i-1)                                m
``amd_displacement[_j]``      x_a of AMD j, relative to the ground         m
``amd_velocity[_j]``          ẋ_a of AMD j                                 m/s
``amd_stroke[_j]``            x_a - x_f, the mass block on its floor f     m
``actuator_stroke[_j]``       (x_a - x_f) / α                              m
``actuator_force[_j]``        u of AMD j                                   N
``hydraulic_power[_j]``       u (ẋ_a - ẋ_f) / α                            W
============================  ==========================================  =====

A peak metric is named ``<signal>_peak_<unit>`` (``roof_displacement_peak_m``,
``actuator_force_peak_n``); per-storey drift peaks are the list
``drift_peaks_m`` (storey 1 first) or the columns ``drift_<i>_peak_m``.
"""

from __future__ import annotations

__all__ = ["GROUND_ACCELERATION", "floor_prefix", "floor_signal", "amd_signal",
           "state_names", "drift_names", "amd_suffix", "legacy_state_name"]

#: The ground input of every plant, loop and structure FMU.
GROUND_ACCELERATION = "ground_acceleration"


def _check_counts(n_floors: int, n_amds: int = 1) -> None:
    if int(n_floors) != n_floors or n_floors < 1:
        raise ValueError(f"n_floors must be a positive integer, got {n_floors!r}")
    if int(n_amds) != n_amds or n_amds < 0:
        raise ValueError(f"n_amds must be a non-negative integer, got {n_amds!r}")


def floor_prefix(floor: int, n_floors: int) -> str:
    """``"roof"`` for floor ``n_floors``, else ``"floor_<floor>"`` (1 = first floor).

    Parameters
    ----------
    floor : int
        Floor number, 1 the first floor.
    n_floors : int
        Number of floors.

    Returns
    -------
    str
    """
    _check_counts(n_floors)
    if not 1 <= floor <= n_floors:
        raise ValueError(f"floor must be in 1..{n_floors}, got {floor!r}")
    return "roof" if floor == n_floors else f"floor_{floor}"


def floor_signal(quantity: str, floor: int, n_floors: int) -> str:
    """``floor_signal("velocity", 5, 5) == "roof_velocity"``.

    Parameters
    ----------
    quantity : str
        The signal's quantity, e.g. ``"velocity"``.
    floor : int
        Floor number, 1 the first floor.
    n_floors : int
        Number of floors.

    Returns
    -------
    str
    """
    return f"{floor_prefix(floor, n_floors)}_{quantity}"


def amd_suffix(j: int, n_amds: int) -> str:
    """``""`` for a single AMD, ``"_<j>"`` (1-based) when there are several.

    Parameters
    ----------
    j : int
        AMD number, from 1.
    n_amds : int
        Number of AMDs.

    Returns
    -------
    str
    """
    _check_counts(1, n_amds)
    if not 1 <= j <= n_amds:
        raise ValueError(f"AMD index must be in 1..{n_amds}, got {j!r}")
    return "" if n_amds == 1 else f"_{j}"


def amd_signal(quantity: str, j: int, n_amds: int) -> str:
    """``amd_signal("actuator_force", 2, 3) == "actuator_force_2"``.

    Parameters
    ----------
    quantity : str
        The signal's quantity, e.g. ``"actuator_force"``.
    j : int
        AMD number, from 1.
    n_amds : int
        Number of AMDs.

    Returns
    -------
    str
    """
    return f"{quantity}{amd_suffix(j, n_amds)}"


def drift_names(n_floors: int) -> list[str]:
    """``drift_1`` (ground storey) .. ``drift_<n>`` (top storey).

    Parameters
    ----------
    n_floors : int
        Number of floors.

    Returns
    -------
    list of str
    """
    _check_counts(n_floors)
    return [f"drift_{i}" for i in range(1, n_floors + 1)]


def state_names(n_floors: int, n_amds: int = 1) -> list[str]:
    """Names of the state ``z = [x; ẋ]``: AMD masses first, then the floors roof first.

    ``state_names(5)`` is ``amd_displacement, roof_displacement,
    floor_4_displacement .. floor_1_displacement, amd_velocity, roof_velocity,
    floor_4_velocity .. floor_1_velocity``.

    Parameters
    ----------
    n_floors : int
        Number of floors.
    n_amds : int, default 1
        Number of AMDs.

    Returns
    -------
    list of str
    """
    _check_counts(n_floors, n_amds)
    names = []
    for quantity in ("displacement", "velocity"):
        names += [amd_signal(f"amd_{quantity}", j, n_amds) for j in range(1, n_amds + 1)]
        names += [floor_signal(quantity, f, n_floors) for f in range(n_floors, 0, -1)]
    return names


def legacy_state_name(name: str, n_floors: int, n_amds: int) -> str | None:
    """The vocabulary's name for an old state name (``x_5``, ``v_a``), or None.

    Old names: ``x_a``/``v_a`` (the single AMD), ``x_i``/``v_i`` (floor i,
    1 = first floor, n = roof).

    Parameters
    ----------
    name : str
        An old state name.
    n_floors : int
        Number of floors.
    n_amds : int
        Number of AMDs.

    Returns
    -------
    str or None
    """
    prefix, sep, rest = name.partition("_")
    if not sep or prefix not in ("x", "v"):
        return None
    quantity = "displacement" if prefix == "x" else "velocity"
    if rest == "a":
        return f"amd_{quantity}" if n_amds == 1 else None
    if rest.isdigit() and 1 <= int(rest) <= n_floors:
        return floor_signal(quantity, int(rest), n_floors)
    return None
