"""Table II side by side with our evaluations, and the study behind Δt.

``hpamd table2`` prints the cases of :func:`table2_cases` with
:func:`control_design.report.table2.table2_markdown`; ``hpamd reproduce``
writes them into the report and ``docs/REPRODUCTION.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import (
    DEFAULT_DT,
    PAPER_AMD_MASS_KG,
    PAPER_CASES,
    TABLE_II,
)
from ..gain import design_controller
from ..loops import EVALUATIONS
from ..model import HPAMDModel
from ..modes import closed_loop_modes, uncontrolled_modes

__all__ = [
    "best_dt",
    "table2_deviations",
    "TABLE2_FREQUENCY_RTOL",
    "TABLE2_DAMPING_ATOL",
    "Table2Case",
    "table2_cases",
    "dt_study",
    "SWEEP_DTS",
]

#: Tolerances of the Table II reproduction (zoh evaluation, Δt = 0.01 s),
#: justified in docs/REPRODUCTION.md: relative on frequency, absolute
#: (ratio, i.e. 0.02 = 2 percentage points) on damping.
TABLE2_FREQUENCY_RTOL = 0.03
TABLE2_DAMPING_ATOL = 0.02

#: The values of Δt (s) of the Δt study.
SWEEP_DTS = (0.002, 0.005, 0.008, 0.009, 0.0095, 0.01, 0.0105, 0.011,
                 0.012, 0.015, 0.02)


@dataclass
class Table2Case:
    """One block of Table II: the paper's modes and ours per evaluation.

    Attributes
    ----------
    alpha : int or None
        Stroke amplification α; None for the uncontrolled frame.
    r_paper : float or None
        Weighting R as printed in the paper; None for the uncontrolled frame.
    paper_frequencies_hz : ndarray, shape (5,)
        Table II's frequencies (Hz).
    paper_damping_ratios : ndarray, shape (5,)
        Table II's damping ratios (dimensionless).
    ours : dict
        ``evaluation -> ModalAnalysis`` (``"foh"``, ``"zoh"``, ``"continuous"``).
    """

    alpha: int | None
    r_paper: float | None
    paper_frequencies_hz: np.ndarray
    paper_damping_ratios: np.ndarray
    ours: dict  # evaluation -> ModalAnalysis


def table2_cases(dt: float = DEFAULT_DT, mass: float = PAPER_AMD_MASS_KG,
                 **design_kwargs) -> list[Table2Case]:
    """Compute every block of Table II with each evaluation.

    Parameters
    ----------
    dt : float, default 0.01
        Sampling interval (s).
    mass : float, default 400.0
        AMD mass (kg).
    **design_kwargs
        Further options of :func:`~control_design.gain.design_controller`.

    Returns
    -------
    list of Table2Case
        The uncontrolled block first, then α = 1, 2, 4.
    """
    model0 = HPAMDModel(alpha=1.0, mass=mass)
    bare = uncontrolled_modes(model0)
    f0, z0 = TABLE_II[None]
    cases = [Table2Case(None, None, f0, z0, {ev: bare for ev in EVALUATIONS})]
    for alpha, r_paper in PAPER_CASES.items():
        design = design_controller(HPAMDModel(alpha=alpha, mass=mass),
                                   r_paper=r_paper, dt=dt, **design_kwargs)
        f, z = TABLE_II[alpha]
        cases.append(Table2Case(alpha, r_paper, f, z,
                                {ev: closed_loop_modes(design, ev) for ev in EVALUATIONS}))
    return cases


def table2_deviations(cases: list[Table2Case], evaluation: str = "zoh",
                      other: str = "foh") -> dict:
    """Where ``evaluation`` is farthest from Table II and from ``other`` (controlled modes).

    Returns ``{"frequency": (alpha, mode, ours_hz, paper_hz)}`` at the largest
    relative frequency deviation, ``"damping": (alpha, mode, ours, paper)`` at
    the largest absolute damping deviation (ratios), and ``"spread": (alpha,
    mode, |ζ_evaluation - ζ_other|)`` at the largest damping difference of the
    two evaluations (modes numbered from 1).

    Parameters
    ----------
    cases : list of Table2Case
        The blocks of :func:`table2_cases`.
    evaluation : str, default "zoh"
        The evaluation judged.
    other : str, default "foh"
        The evaluation it is compared with.

    Returns
    -------
    dict
    """
    rows = [(case.alpha, i + 1, case.ours[evaluation].modes[i], case.ours[other].modes[i],
             case.paper_frequencies_hz[i], case.paper_damping_ratios[i])
            for case in cases if case.alpha is not None for i in range(5)]
    a, i, m, _, f, _ = max(rows, key=lambda r: abs(r[2].frequency_hz / r[4] - 1))
    frequency = (a, i, m.frequency_hz, f)
    a, i, m, _, _, z = max(rows, key=lambda r: abs(r[2].damping_ratio - r[5]))
    damping = (a, i, m.damping_ratio, z)
    a, i, m, o, _, _ = max(rows, key=lambda r: abs(r[2].damping_ratio - r[3].damping_ratio))
    return {"frequency": frequency, "damping": damping,
            "spread": (a, i, abs(m.damping_ratio - o.damping_ratio))}


def dt_study(dts=SWEEP_DTS, **design_kwargs) -> list[dict]:
    """Deviation from Table II (α = 1, 2, 4; 15 modes) per Δt and evaluation.

    Returns rows with the largest and RMS relative frequency deviation and
    the largest and RMS damping deviation (ratio).

    Parameters
    ----------
    dts : sequence of float, optional
        Sampling intervals (s).
    **design_kwargs
        Further options of :func:`~control_design.gain.design_controller`.

    Returns
    -------
    list of dict
        One row per (Δt, evaluation).
    """
    rows = []
    for dt in dts:
        designs = {a: design_controller(HPAMDModel(alpha=a), r_paper=r, dt=dt,
                                        **design_kwargs)
                   for a, r in PAPER_CASES.items()}
        for ev in ("foh", "zoh"):
            df, dz = [], []
            for alpha, design in designs.items():
                modal = closed_loop_modes(design, ev)
                f, z = TABLE_II[alpha]
                df.extend(modal.frequencies_hz / f - 1.0)
                dz.extend(modal.damping_ratios - z)
            df, dz = np.abs(df), np.abs(dz)
            rows.append({"dt": dt, "evaluation": ev,
                         "freq_max_rel": float(df.max()),
                         "freq_rms_rel": float(np.sqrt(np.mean(df ** 2))),
                         "damping_max_abs": float(dz.max()),
                         "damping_rms_abs": float(np.sqrt(np.mean(dz ** 2)))})
    return rows


def best_dt(rows: list[dict], evaluation: str = "zoh") -> dict:
    """The row of :func:`dt_study` with the smallest RMS damping deviation.

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`dt_study`.
    evaluation : str, default "zoh"
        The evaluation whose rows are compared.

    Returns
    -------
    dict
    """
    return min((r for r in rows if r["evaluation"] == evaluation),
               key=lambda r: r["damping_rms_abs"])
