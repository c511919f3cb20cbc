"""Table II once more: a fraction of a sample of delay, other readings of B1.

The zoh evaluation at Δt ≈ 10 ms matches Table II to a few per cent
(:mod:`control_design.studies.table2`).  Two further readings could close the
rest: a computation delay of a fraction of a sample in the sampled loop (the
command of sample k applied from ``t_k + f·Δt``, the paper's gain unchanged,
:func:`control_design.laws.paper_law`), and another discretisation of the
control input in the gain design (``B1`` of eq. 11).  :func:`table2_readings`
scores every combination against all 15 controlled modes of Table II.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..constants import PAPER_CASES, TABLE_II
from ..gain import GainDesign, design_controller, instantaneous_optimal_gain
from ..laws import paper_law
from ..model import HPAMDModel
from ..modes import closed_loop_modes, delayed_modes

__all__ = ["B1_READINGS", "FREQUENCY_RTOL", "DAMPING_RTOL", "design_with_b1", "table2_readings",
           "best_reading"]

#: Readings of the control input matrix B1 of eq. (11) in the gain design.
B1_READINGS = {
    "paper": "(P1 + P2) B_c = Φ B_c, eq. (11) as printed",
    "zoh": "P1 B_c = ∫₀^Δt e^(A_c s) ds B_c, the held command's effect",
    "euler": "Δt B_c",
    "mean": "(P1 + Φ) B_c / 2",
}
#: A controlled mode matches Table II within 1 % in frequency ...
FREQUENCY_RTOL = 0.01
#: ... and 5 % (relative) in damping.
DAMPING_RTOL = 0.05


def design_with_b1(model: HPAMDModel, r_paper: float, dt: float, reading: str) -> GainDesign:
    """The eq. (18) gain designed with ``B1`` of one of :data:`B1_READINGS`.

    Parameters
    ----------
    model : HPAMDModel
        The building with its AMD.
    r_paper : float
        Weighting R as printed in the paper.
    dt : float
        Sampling interval (s).
    reading : str
        A key of :data:`B1_READINGS`.

    Returns
    -------
    GainDesign
    """
    if reading not in B1_READINGS:
        raise ValueError(f"reading must be one of {', '.join(B1_READINGS)}, got {reading!r}")
    base = design_controller(model, r_paper=r_paper, dt=dt)
    if reading == "paper":
        return base
    f, bc = base.foh, model.Bc
    b1 = {"zoh": f.P1 @ bc, "euler": dt * bc, "mean": 0.5 * (f.P1 + f.Phi) @ bc}[reading]
    gain, iterations, change = instantaneous_optimal_gain(
        b1, model.Q, np.array([[base.r]]), base.D, lam=base.lam, tol=base.tol)
    return dataclasses.replace(base, gain=gain, iterations=iterations, last_change=change,
                               extra={"b1": reading})


def table2_readings(dts=(0.0095, 0.01, 0.0105, 0.011),
                    fractions=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
                    b1_readings=tuple(B1_READINGS)) -> list[dict]:
    """Every (Δt, B1, delay fraction) against Table II's 15 controlled modes (zoh).

    Rows: ``dt``, ``b1``, ``fraction`` (delay / Δt), ``stable`` (all three
    loops), ``within`` (modes inside both tolerances, of 15),
    ``freq_max_rel`` and ``damping_max_rel`` (largest relative deviations).

    Parameters
    ----------
    dts : sequence of float, default (0.0095, 0.01, 0.0105, 0.011)
        Sampling intervals (s).
    fractions : sequence of float, default (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
        Loop delays, as fractions of Δt.
    b1_readings : sequence of str, default ("paper", "zoh", "euler", "mean")
        Keys of :data:`B1_READINGS`.

    Returns
    -------
    list of dict
    """
    rows = []
    for dt in dts:
        for b1 in b1_readings:
            designs = {a: design_with_b1(HPAMDModel(alpha=a), r, dt, b1)
                       for a, r in PAPER_CASES.items()}
            for frac in fractions:
                df, dz, stable = [], [], True
                for a, d in designs.items():
                    modal = (closed_loop_modes(d, "zoh") if frac == 0
                             else delayed_modes(d, paper_law(d, frac * dt)))
                    if not modal.stable or len(modal.modes) != 5:
                        stable = False
                        break
                    f, z = TABLE_II[a]
                    df.extend(np.abs(modal.frequencies_hz / f - 1))
                    dz.extend(np.abs(modal.damping_ratios / z - 1))
                row = {"dt": float(dt), "b1": b1, "fraction": float(frac), "stable": stable,
                       "within": 0, "freq_max_rel": np.nan, "damping_max_rel": np.nan}
                if stable:
                    df, dz = np.array(df), np.array(dz)
                    row.update(within=int(np.sum((df <= FREQUENCY_RTOL) & (dz <= DAMPING_RTOL))),
                               freq_max_rel=float(df.max()), damping_max_rel=float(dz.max()))
                rows.append(row)
    return rows


def best_reading(rows: list[dict]) -> dict:
    """The row with most modes within tolerance (ties: smallest sum of largest deviations).

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`table2_readings`.

    Returns
    -------
    dict
    """
    stable = [r for r in rows if r["stable"]]
    return min(stable, key=lambda r: (-r["within"], r["freq_max_rel"] + r["damping_max_rel"]))
