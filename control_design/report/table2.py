"""Report section: Table II beside our evaluations, and the choice of Δt.

Formatting only: the cases and the Δt study come from
:func:`control_design.studies.reproduction.table2_results` (``hpamd table2``
prints :func:`table2_markdown` of :func:`~control_design.studies.table2.table2_cases`).
"""

from __future__ import annotations

from pathlib import Path

from ..constants import EVALUATIONS, PAPER_AMD_MASS_KG
from ..studies.reproduction import Table2Results
from ..studies.table2 import TABLE2_DAMPING_ATOL, TABLE2_FREQUENCY_RTOL, Table2Case

__all__ = ["table2_markdown", "dt_study_markdown", "table2_section"]


def _r_label(r: float) -> str:
    mant, exp = f"{r:.0e}".split("e")
    exp = int(exp)
    return f"10^{exp}" if mant == "1" else f"{mant}×10^{exp}"


def table2_markdown(cases: list[Table2Case], dt: float) -> str:
    """Markdown table of :func:`~control_design.studies.table2.table2_cases` at ``dt``.

    Columns: paper | foh | zoh | continuous, each cell frequency (Hz) / damping (%).

    Parameters
    ----------
    cases : list of Table2Case
        The blocks of Table II.
    dt : float
        Sampling interval (s).

    Returns
    -------
    str
        Markdown.
    """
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




def dt_study_markdown(rows: list[dict]) -> str:
    """Markdown table of the rows of :func:`~control_design.studies.table2.dt_study`.

    Parameters
    ----------
    rows : list of dict
        The rows of the Δt study.

    Returns
    -------
    str
        Markdown.
    """
    lines = ["| Δt (s) | evaluation | freq. max dev. (%) | freq. RMS dev. (%) | "
             "damping max dev. (pp) | damping RMS dev. (pp) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dt']:g} | {r['evaluation']} | {100 * r['freq_max_rel']:.2f} | "
                     f"{100 * r['freq_rms_rel']:.2f} | {100 * r['damping_max_abs']:.2f} | "
                     f"{100 * r['damping_rms_abs']:.2f} |")
    return "\n".join(lines) + "\n"


def table2_section(results: Table2Results, out: Path) -> str:
    """Table II beside our evaluations, its tolerances, and the choice of Δt.

    Parameters
    ----------
    results : Table2Results
        Table II's results.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    cases, rows, best = results.cases, results.dt_rows, results.best
    freq, damp, spread = (results.deviations[k] for k in ("frequency", "damping", "spread"))
    spread_text = f"{100 * spread[2]:.1f} percentage points (α = {spread[0]}, mode {spread[1]})"
    freq_text = f"α = {freq[0]}, mode {freq[1]}"
    damp_text = (f"α = {damp[0]} mode {damp[1]} damping, {100 * damp[2]:.1f} against "
                 f"{100 * damp[3]:.1f} %")
    (out / "table2.md").write_text(table2_markdown(cases, results.dt), encoding="utf-8")
    return f"""## Table II: closed-loop modes (m_a = 400 kg)

Regenerate with `hpamd table2` (or `hpamd table2 --json`).

{table2_markdown(cases, results.dt)}
Evaluations of the same eq. (18) gain:

* **foh (eq. 20)**: the paper's idealised law, `u[k] = G D z[k]` inside the
  first-order-hold model with the same `z[k]` (an implicit law);
* **zoh (sampled data)**: the command computed at each sample and held over
  the sample, `z[k+1] = (e^(A_c Δt) + Γ G D) z[k]`;
* **continuous**: the same gain in continuous time, `A_c + B_c G D`.

The uncontrolled structure is the same in every column (Table I's matrices,
continuous-time eigenvalues).  With velocity feedback the AMD position has a
closed-loop pole at z = 1 (s = 0) and the AMD velocity one real pole; both are
reported apart (`hpamd modal`), not mixed into the table.

### Tolerances of the reproduction

The test suite checks the **zoh** column at Δt = 0.01 s against the paper for
all 15 controlled modes: frequency within ±{100 * TABLE2_FREQUENCY_RTOL:g} %
(relative) and damping within ±{100 * TABLE2_DAMPING_ATOL:g} percentage points.
Why these and not the paper's rounding (±0.005 Hz, ±0.005 %): the paper does
not state Δt nor how the law was sampled, and Table II is sensitive to both.
The foh and zoh columns, two readings of the same paper, differ by up to
{spread_text}; moving Δt by ±0.5 ms within the best
band below changes the zoh damping by up to about 1 point.  The tolerances sit
just above the deviation left at the best reading (largest: {freq_text}
frequency, {freq[2]:.2f} against {freq[3]:.2f} Hz; {damp_text}):
they were set from this reading, not before it.  They are well inside the
spread of the unstated choices, and tight enough to reject the other
readings (tested in `tests/test_table2.py`): the foh evaluation (eq. 20), the
momentum coupling, R used without the kgf conversion, and a Δt outside about
9.5-11 ms all fail them; Δt = 10.5 and 11 ms pass, as the sweep below shows.

## Choice of the sampling period

The paper does not state Δt.  Deviation of our closed-loop modes from
Table II (α = 1, 2, 4, all 15 controlled modes; pp = percentage points of
damping):

{dt_study_markdown(rows)}
The zoh evaluation is closest over a flat band Δt ≈ 9.5-11 ms (smallest RMS
damping deviation at Δt = {best['dt']:g} s: {100 * best['damping_rms_abs']:.2f} pp);
below it the modes are too heavily damped, above it the 27 Hz mode nears the
Nyquist frequency (at 20 ms it aliases to 23 Hz).  We take **Δt = 0.01 s**, a
round value inside the band, as the default (`--dt` changes it everywhere).
The foh evaluation (eq. 20) never gets closer than about 4 pp in damping at
any Δt: the paper's eigenvalues are better explained by a sampled-data
(held) implementation of its eq. (18) gain than by eq. (20) itself.
"""
