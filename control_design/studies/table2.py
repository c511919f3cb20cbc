"""Table II side by side with our evaluations, and the study behind Δt.

``hpamd table2`` prints :func:`table2_markdown`; ``hpamd reproduce`` writes
it into the report and ``docs/REPRODUCTION.md``.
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
    "TABLE2_FREQUENCY_RTOL",
    "TABLE2_DAMPING_ATOL",
    "Table2Case",
    "table2_cases",
    "table2_markdown",
    "dt_study",
    "dt_study_markdown",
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
    """One block of Table II: the paper's modes and ours per evaluation."""

    alpha: int | None
    r_paper: float | None
    paper_frequencies_hz: np.ndarray
    paper_damping_ratios: np.ndarray
    ours: dict  # evaluation -> ModalAnalysis


def table2_cases(dt: float = DEFAULT_DT, mass: float = PAPER_AMD_MASS_KG,
                 **design_kwargs) -> list[Table2Case]:
    """Compute every block of Table II with each evaluation."""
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


def _r_label(r: float) -> str:
    mant, exp = f"{r:.0e}".split("e")
    exp = int(exp)
    return f"10^{exp}" if mant == "1" else f"{mant}×10^{exp}"


def table2_markdown(cases: list[Table2Case] | None = None,
                    dt: float = DEFAULT_DT) -> str:
    """Markdown table: paper | foh | zoh | continuous, frequency (Hz) / damping (%)."""
    cases = table2_cases(dt) if cases is None else cases
    lines = [
        f"Δt = {dt:g} s, m_a = {PAPER_AMD_MASS_KG:g} kg. Each cell: frequency (Hz) / "
        "damping (%).",
        "",
        "| case | mode | paper | foh (eq. 20) | zoh (sampled data) | continuous |",
        "|---|---|---|---|---|---|",
    ]
    for case in cases:
        label = ("without control" if case.alpha is None
                 else f"α = {case.alpha}, R = {_r_label(case.r_paper)}")
        for i in range(5):
            cells = [f"{case.paper_frequencies_hz[i]:.2f} / "
                     f"{100 * case.paper_damping_ratios[i]:.2f}"]
            for ev in EVALUATIONS:
                m = case.ours[ev].modes[i]
                cells.append(f"{m.frequency_hz:.2f} / {100 * m.damping_ratio:.2f}")
            lines.append(f"| {label if i == 0 else ''} | {i + 1} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def dt_study(dts=SWEEP_DTS, **design_kwargs) -> list[dict]:
    """Deviation from Table II (α = 1, 2, 4; 15 modes) per Δt and evaluation.

    Returns rows with the largest and RMS relative frequency deviation and
    the largest and RMS damping deviation (ratio).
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


def dt_study_markdown(rows: list[dict] | None = None) -> str:
    """Markdown table of :func:`dt_study`."""
    rows = dt_study() if rows is None else rows
    lines = ["| Δt (s) | evaluation | freq. max dev. (%) | freq. RMS dev. (%) | "
             "damping max dev. (pp) | damping RMS dev. (pp) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dt']:g} | {r['evaluation']} | {100 * r['freq_max_rel']:.2f} | "
                     f"{100 * r['freq_rms_rel']:.2f} | {100 * r['damping_max_abs']:.2f} | "
                     f"{100 * r['damping_rms_abs']:.2f} |")
    return "\n".join(lines) + "\n"


def best_dt(rows: list[dict], evaluation: str = "zoh") -> dict:
    """The row of :func:`dt_study` with the smallest RMS damping deviation."""
    return min((r for r in rows if r["evaluation"] == evaluation),
               key=lambda r: r["damping_rms_abs"])
