"""Report section: which ground motion the paper used, and what no reading matches.

Formatting only: every number comes from :mod:`control_design.studies.time_scale`,
:mod:`control_design.studies.sri_account` and
:mod:`control_design.studies.table2_readings`; every verdict is computed from
those numbers against the tolerances stated in the text.
"""

from __future__ import annotations

from pathlib import Path

from ..constants import PAPER_NUMBERS, PAPER_TIME_SCALE, STANDARD_GRAVITY, TABLE_II
from ..plotting.time_scale import time_factor_figure
from ..studies.reproduction import TimeScaleEvidence
from ..studies.sri_account import SRI_VARIANTS, variant_deviation
from ..studies.table2_readings import (
    B1_READINGS,
    DAMPING_RTOL,
    FREQUENCY_RTOL,
    best_reading,
)
from ..studies.time_scale import (
    ALTERNATIVE_PGA_G,
    DEMAND_RTOL,
    PAPER_STROKE_TO_FORCE,
    QUANTITIES,
    REDUCTION_ATOL,
    demand_gap,
)
from .tables import percent, save_figure, write_csv

__all__ = ["time_scale_section"]

REGENERATE = "hpamd reproduce --out reproduce-out --update-docs docs/REPRODUCTION.md"
#: The paper's SRI reductions for α = 1, 2, 4, as prose.
_SRI = " / ".join(f"{100 * PAPER_NUMBERS['reduction_sri'][a]:.0f}" for a in (1, 2, 4))


def _value(v: float, kind: str) -> str:
    if kind == "reduction":
        return percent(v)
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def _dev(verdict) -> str:
    unit = "pp" if verdict.kind == "reduction" else "%"
    return f"{100 * verdict.deviation:+.0f} {unit}"


def _readings_table(results) -> str:
    head = "| quantity | paper | " + " | ".join(r.reading.label for r in results) + " |"
    lines = [head, "|" + "---|" * (2 + len(results))]
    verdicts = [r.verdicts() for r in results]
    for i, (_, label, paper, kind) in enumerate(QUANTITIES):
        cells = [f"{_value(v[i].ours, kind)} ({_dev(v[i])}{'' if v[i].reproduced else ' ✗'})"
                 for v in verdicts]
        lines.append(f"| {label} | {_value(paper, kind)} | " + " | ".join(cells) + " |")
    ratio = [f"{1e3 * r.values['stroke_to_force_cm_per_kgf']:.2f}" for r in results]
    lines.append(f"| α = 4: AMD stroke / u_max (10⁻³ cm/kgf) | {1e3 * PAPER_STROKE_TO_FORCE:.2f}"
                 " | " + " | ".join(ratio) + " |")
    p2f = [f"{1e4 * r.values['power_to_force2_4']:.2f}" for r in results]
    paper_p2f = PAPER_NUMBERS["power_w"][4] / PAPER_NUMBERS["u_max_kgf"][4] ** 2
    lines.append(f"| α = 4: power / u_max² (10⁻⁴ W/kgf²) | {1e4 * paper_p2f:.2f} | "
                 + " | ".join(p2f) + " |")
    counts = [f"{sum(x.reproduced for x in v)} of {len(v)}" for v in verdicts]
    lines.append("| **reproduced** | | " + " | ".join(f"**{c}**" for c in counts) + " |")
    return "\n".join(lines) + "\n"


def _gap(verdict, adopted, other) -> str:
    """One number that explains a quantity's gap."""
    if verdict.kind == "demand":
        pga_needed, ratio = demand_gap(verdict, adopted)
        text = f"it would need the record at {pga_needed:.3f} g"
        if ratio is not None:
            text += (f"; power / u_max², which no PGA changes, is {100 * ratio:+.0f} % "
                     "from the paper's")
        return text
    theirs = other.values[verdict.key]
    return (f"{other.reading.label}: {percent(theirs)}; a reduction does not change with the "
            "PGA")


def _verdict_lines(adopted, other) -> list[str]:
    """One line per verdict of the adopted reading, and the count of demands met."""
    lines: list[str] = []
    for v in adopted.verdicts():
        mark = "reproduced" if v.reproduced else "not reproduced"
        line = (f"* **{mark}**: {v.label}: {_value(v.ours, v.kind)} against "
                f"{_value(v.paper, v.kind)} ({_dev(v)})")
        if not v.reproduced:
            line += f"; {_gap(v, adopted, other)}"
        lines.append(line + ".")
    goal = [v for v in adopted.verdicts()
            if v.key in ("amd_stroke_cm", "u_max_kgf_2", "u_max_kgf_4", "power_w_4")]
    met = [v.label for v in goal if v.reproduced]
    lines.append(f"""
Of the paper's stroke, u_max at α = 2 and 4 and power at α = 4,
{len(met)} of {len(goal)} are within {100 * DEMAND_RTOL:g} % under this reading
({', '.join(met) if met else 'none'}).
""")
    return lines


def time_scale_section(evidence: TimeScaleEvidence, out: Path) -> str:
    """The evidence on the paper's ground motion and what no reading matches.

    Parameters
    ----------
    evidence : TimeScaleEvidence
        The readings of the record, the time-factor sweep, the SRI variants and
        Table II under each reading (:mod:`control_design.studies.time_scale`).
    out : Path
        The report's folder: the section's CSV files and figure are written there.

    Returns
    -------
    str
        The section's Markdown.
    """
    results = evidence.results
    real, scaled = results[0], results[1]
    adopted, other = ((scaled, real) if evidence.time_scale == PAPER_TIME_SCALE
                      else (real, scaled))
    sweep = evidence.sweep
    fig = _write_readings(evidence, out)
    keys = evidence.keys
    s_cross = sweep.paper_force_crossing()
    ratio_low, ratio_high = sweep.ratio_range(0.6)
    lines = [f"""## Which ground motion the paper used: the shaking-table time scale

Regenerate with `{REGENERATE}` (this section; `--time-scale 1` makes the
figures below use the record in real time); one reading at a time with
`hpamd simulate --alpha 4 --r-paper 6e-7 --time-scale {PAPER_TIME_SCALE:g}` (or
`--time-scale 1`, `--pga {ALTERNATIVE_PGA_G:g}`).  Data: `readings.csv`,
`time_factor_sweep.csv`, `sri_variants.csv`, `table2_readings.csv`.

The paper does not say how it applied El Centro.  Its structure is "a
five-storey model structure to be tested on a shaking table" with a 1.5 t
"baby" actuator, and a reduced-scale model is driven by a record whose time
axis is compressed by the similitude law: with equal accelerations and a
length scale λ, time scales by √λ, so a 1/4-scale model halves the time axis.
`--time-scale S` (`time_scale=` in the API and in study files) multiplies the
record's time axis by S and leaves its accelerations unchanged; at S = 0.5
the 0.02 s samples are fed at Δt = 0.01 s, exactly, without interpolation.
Four readings of the record (m_a = 400 kg, the paper's three designs, zoh,
Δt = 0.01 s), each of the paper's time-domain numbers with our deviation
(✗: outside the tolerance, ±{100 * DEMAND_RTOL:g} % for forces, strokes and powers,
±{100 * REDUCTION_ATOL:g} points for reductions):

{_readings_table(results)}
The best PGA-only scaling is the factor on the accelerations that fits the
eight demands best (least squares in log; forces and strokes scale with it,
powers with its square); it moves no reduction and no ratio in the last two
rows.  The stroke-to-force ratio is a property of the design and of the
record's frequency content, not of its level: the paper's is
{1e3 * PAPER_STROKE_TO_FORCE:.2f}·10⁻³ cm/kgf; the real-time record gives
{1e3 * real.values['stroke_to_force_cm_per_kgf']:.2f}·10⁻³ at R = 6e-7 and at
least {1e3 * keys[1.0]['stroke_to_force_min']:.2f}·10⁻³ at any R of the Fig. 4
grid, so no scaling of the real-time record can give the paper's stroke and
force together; at time scale {PAPER_TIME_SCALE:g} it is
{1e3 * scaled.values['stroke_to_force_cm_per_kgf']:.2f}·10⁻³.

![time factor]({fig})

Against the time scale (α = 4, R = 6e-7, the record as bundled; a scaled
step other than Δt is interpolated to Δt): the ratio stays within
{1e3 * ratio_low:.2f}-{1e3 * ratio_high:.2f}·10⁻³ cm/kgf for
S = 0.3-0.6 and grows to {1e3 * sweep.stroke_to_force_cm_per_kgf[-1]:.2f}·10⁻³ at
S = {sweep.time_scale[-1]:g}; the peak force crosses the paper's {sweep.paper_force_kgf:.0f} kgf at
S = {s_cross:.2f}.  Fig. 4's α = 4 optimum (best roof-acceleration reduction)
sits at u_max = {keys[PAPER_TIME_SCALE]['fig04_force']:.0f} kgf at time scale
{PAPER_TIME_SCALE:g}, as the paper says ("until u_max ≈ 800 kg"), and at
{keys[1.0]['fig04_force']:.0f} kgf in real time.

{_adopted_reading(evidence, scaled, adopted)}"""]
    lines.extend(_verdict_lines(adopted, other))
    lines.append(_figures_side_by_side(keys, adopted.reading.time_scale))
    lines.append(_sri_section(out, evidence))
    lines.append(_grid_section(evidence))
    lines.append(_table2_section(out, evidence.table2_rows))
    return "\n".join(lines)


def _adopted_reading(evidence: TimeScaleEvidence, scaled, adopted) -> str:
    """The paragraphs on the reading the reproduction adopts, and why."""
    n_ok, n_dem, holds = evidence.demands
    return f"""**The reading adopted.**  Time scale {PAPER_TIME_SCALE:g} reproduces
{n_ok[1]} of the {n_dem} demands, the real-time record {n_ok[0]} and the best
PGA-only scaling {n_ok[3]}: the evidence
{'supports' if holds else 'does not support'} the time-scaled record.  The
paper does not state it; we make it the default of the reproduction (Figs.
4-11 below, `hpamd reproduce --time-scale {PAPER_TIME_SCALE:g}`) because it is
the similitude of the shaking-table model the paper describes and the only
reading that gives the paper's stroke-to-force ratio.  The real-time record is
one option away (`--time-scale 1`); `hpamd simulate` and `hpamd cosim` keep
real time as their default, since a user's record is not a model's.  We keep
the record at its bundled peak ({scaled.record.pga / STANDARD_GRAVITY:.4f} g):
versions at {ALTERNATIVE_PGA_G:g} g exist, and with it the α = 4 power is
{scaled.values['power_w_4'] * (ALTERNATIVE_PGA_G * STANDARD_GRAVITY / scaled.record.pga) ** 2:.0f} W
(column 3), but the paper does not name its version either.  This section
always compares time scale {PAPER_TIME_SCALE:g} with real time; the figures below
use time scale {evidence.time_scale:g}.  **Table II is modal** (eigenvalues of the closed
loop): no record enters it, so it is the same under every reading.  The
engineering studies of the last section (delay, limits, drift, α, robustness,
baselines) still use the record in real time.

### Reproduced and not reproduced ({adopted.reading.label})

Each line follows from the table above and the stated tolerances; after a
miss, the number that explains the gap.
"""


def _write_readings(evidence: TimeScaleEvidence, out: Path) -> str:
    """Write the readings' CSV, the time-factor sweep's CSV and figure; the figure's name."""
    write_csv(out / "readings.csv", [
        {"reading": r.reading.label, "time_scale": r.reading.time_scale,
         "pga_g": r.record.pga / STANDARD_GRAVITY, "quantity": x.key, "paper": x.paper,
         "ours": x.ours, "deviation": x.deviation, "tolerance": x.tolerance,
         "reproduced": x.reproduced} for r in evidence.results for x in r.verdicts()])
    write_csv(out / "time_factor_sweep.csv", evidence.sweep.rows())
    return save_figure(time_factor_figure(evidence.sweep, PAPER_TIME_SCALE), out,
                       "time_factor.png")


def _figures_side_by_side(keys: dict, adopted_scale: float) -> str:
    a, b = keys[PAPER_TIME_SCALE], keys[1.0]
    pn = PAPER_NUMBERS
    force = f"≈ {pn['alpha4_force_kgf']:.0f}"
    rows = [("Fig. 4", "α = 4 optimum: force at the best roof-acceleration reduction (kgf)",
             force, "fig04_force", "{:.0f}"),
            ("Fig. 4", "α = 4: best roof-acceleration reduction",
             percent(pn["alpha4_reduction_roof_absolute_acceleration"]), "fig04_accel", "%"),
            ("Fig. 5", "peak AMD stroke (cm)", f"{100 * pn['alpha4_amd_stroke_m']:.2f}",
             "fig05_stroke_cm", "{:.2f}"),
            ("Fig. 5", "peak actuator force (kgf)", force, "fig05_force", "{:.0f}")]
    for al, p in ((a_, f"{pn['u_max_kgf'][a_]:.0f}") for a_ in (1, 2, 4)):
        rows.append(("Fig. 7", f"α = {al}: force at the best roof-acceleration reduction (kgf)",
                     p, f"fig07_force_{al}", "{:.0f}"))
    for al in (1, 2, 4):
        rows.append(("Fig. 8", f"α = {al}: roof acceleration reduction", "grows with α",
                     f"fig08_accel_{al}", "%"))
    for al in (1, 2, 4):
        rows.append(("Fig. 9", f"α = {al}: roof displacement reduction",
                     percent(pn["alpha4_reduction_roof_displacement"]) if al == 4
                     else "grows with α",
                     f"fig09_disp_{al}", "%"))
    for al, p in ((a_, f"{pn['power_w'][a_]:.0f}") for a_ in (1, 2, 4)):
        rows.append(("Fig. 10", f"α = {al}: peak power (W)", p, f"fig10_power_{al}", "{:.0f}"))
    for m in (100, 400, 800):
        rows.append(("Fig. 11", f"m_a = {m} kg: best roof-acceleration reduction",
                     "saturates at 400 kg", f"fig11_accel_{m}", "%"))
    lines = [f"""### Figs. 4-11 under both readings

Key numbers of each figure (zoh, the paper's R where a design is named); the
figures themselves, further down, use time scale {adopted_scale:g}.

| figure | quantity | paper | time scale {PAPER_TIME_SCALE:g} | real time |
|---|---|---|---|---|"""]
    for fig, label, paper, key, fmt in rows:
        def cell(x, fmt=fmt):
            return percent(x) if fmt == "%" else fmt.format(x)
        lines.append(f"| {fig} | {label} | {paper} | {cell(a[key])} | {cell(b[key])} |")
    return "\n".join(lines) + "\n"


def _sri_section(out: Path, evidence: TimeScaleEvidence) -> str:
    scaled = evidence.results[1]
    bounds = evidence.bounds
    b = bounds[scaled.reading.label]
    need = b.damping_for_paper_alpha1()
    variants = evidence.sri
    write_csv(out / "sri_variants.csv", [
        {"reading": label, "variant": k, **{f"alpha{a}": v[a] for a in (1, 2, 4)},
         "rms_deviation": variant_deviation(v)}
        for label, vs in variants.items() for k, v in vs.items()])
    t2_zeta = {a: TABLE_II[a][1][0] for a in (1, 2, 4)}
    lines = [f"""### What no reading matches: the SRI reductions

The paper's SRI reductions, {_SRI} % for α = 1 / 2 / 4, cannot be an
energy integral of the controlled frame given Table II's damping.  A bound
that needs no controller at all: add damping to the first mode of the bare
frame only (mode shapes, frequencies and the other modes unchanged) and
integrate its strain plus kinetic energy under the same record:

| added first-mode damping | """ + " | ".join(bounds) + " |",
             "|---|" + "---|" * len(bounds)]
    for i, dz in enumerate(b.added_damping):
        lines.append(f"| +{100 * dz:.1f} % | " + " | ".join(
            percent(x.sri_reduction[i]) for x in bounds.values()) + " |")
    lines.append(f"| +{100 * b.table2_added:.2f} % (Table II, α = 1) | " + " | ".join(
        percent(x.table2_reduction) for x in bounds.values()) + " |")
    for a in (1, 2, 4):
        lines.append(f"| frame with Table II's α = {a} modes (ζ₁ = {100 * t2_zeta[a]:.2f} %) | "
                     + " | ".join(percent(x.table2_modes_reduction[a])
                                  for x in bounds.values()) + " |")
    lines.append(f"""
A {percent(b.paper_reduction_alpha1)} reduction of the integral is reached by adding only
{100 * need:.2f} % to the first mode ({scaled.reading.label}); Table II's α = 1
loop adds {100 * b.table2_added:.2f} %, and a frame that merely has Table II's
α = 1 modes, with no actuator force on it, already loses
{percent(b.table2_modes_reduction[1])} of the integral.  Our α = 1 design, with
those modes, gives {percent(scaled.values['sri_reduction_1'])}.  Whatever the
paper's SRI is, it is not this integral.  Other readings of its one-sentence
definition, ordered by RMS deviation from {_SRI} % ({scaled.reading.label}):

| SRI variant | """ + " | ".join(f"α = 1 / 2 / 4, {k}" for k in variants)
                 + " | RMS dev. |\n|---|" + "---|" * (len(variants) + 1))
    vs = variants[scaled.reading.label]
    for key in sorted(vs, key=lambda k: variant_deviation(vs[k])):
        cells = [" / ".join(percent(variants[r][key][a]) for a in (1, 2, 4)) for r in variants]
        lines.append(f"| {SRI_VARIANTS[key]} | " + " | ".join(cells)
                     + f" | {100 * variant_deviation(vs[key]):.0f} pp |")
    best = min(vs, key=lambda k: variant_deviation(vs[k]))
    lines.append(f"""
The closest, {SRI_VARIANTS[best].split(' (')[0]}, is still
{100 * variant_deviation(vs[best]):.0f} points RMS away, and every variant
puts α = 1 far above {percent(b.paper_reduction_alpha1)}: a
{percent(min(v[1] for v in vs.values()))} reduction at least.
SRI reductions are therefore compared for their ordering only
(α = 1 < 2 < 4, reproduced by every variant at this reading:
{'yes' if all(v[1] < v[2] < v[4] for v in vs.values()) else 'no'}).
""")
    return "\n".join(lines)


def _grid_section(evidence: TimeScaleEvidence) -> str:
    results = evidence.results
    lines = ["""### Roof acceleration at the samples and between them

The actuator force acts on the roof directly, so the roof's absolute
acceleration jumps with every new command and varies between the samples; a
peak read at the 10 ms samples misses the largest values.  Reductions of the
peak roof acceleration at the sample instants and on a 1 ms grid (the held
command and the linear record stepped exactly between samples):

| reading | α | at the samples | 1 ms grid | difference |
|---|---|---|---|---|"""]
    for r in results[:2]:
        for a, (s, f) in evidence.grid[r.reading.label].items():
            lines.append(f"| {r.reading.label} | {a} | {percent(s)} | {percent(f)} | "
                         f"{100 * (f - s):+.0f} pp |")
    fine = {r.reading.label: evidence.grid[r.reading.label][4] for r in results[:2]}
    paper = QUANTITIES[[q[0] for q in QUANTITIES].index("accel_reduction_4")][2]
    nearer = all(abs(f - paper) < abs(s - paper) for s, f in fine.values())
    return "\n".join(lines) + (f"\n\nThe paper's {percent(paper)} (α = 4) is nearer the "
                               f"{'1 ms' if nearer else 'sample'} values under both readings.\n"
                               if nearer or not any(abs(f - paper) < abs(s - paper)
                                                    for s, f in fine.values()) else "\n")


def _table2_section(out: Path, rows: list[dict]) -> str:
    write_csv(out / "table2_readings.csv", rows)
    best = best_reading(rows)
    lines = [f"""### Table II once more: a fraction of a sample of delay, other readings of B1

Every combination of Δt (9.5-11 ms), the paper's gain applied with a
computation delay of 0-0.5 Δt in the sampled loop, and four readings of the
control input matrix B1 of eq. (11) in the gain design, scored against all 15
controlled modes of Table II (within {100 * FREQUENCY_RTOL:g} % in frequency
and {100 * DAMPING_RTOL:g} % relative in damping).  Best Δt of each reading:

| B1 | delay / Δt | best Δt (ms) | modes within both | largest freq. dev. \
| largest damping dev. (relative) |
|---|---|---|---|---|---|"""]
    for b1 in B1_READINGS:
        for frac in sorted({r["fraction"] for r in rows}):
            cands = [r for r in rows if r["b1"] == b1 and r["fraction"] == frac]
            ok = [r for r in cands if r["stable"]]
            if not ok:
                lines.append(f"| {b1} | {frac:g} | – | unstable | – | – |")
                continue
            r = best_reading(ok)
            lines.append(f"| {b1} | {frac:g} | {1e3 * r['dt']:g} | {r['within']} of 15 | "
                         f"{100 * r['freq_max_rel']:.1f} % | {100 * r['damping_max_rel']:.0f} % |")
    all_ok = best["within"] == 15
    lines.append("""
B1 readings: """ + "; ".join(f"{k}: {v}" for k, v in B1_READINGS.items()) + f""".
Best reading found: B1 {best['b1']}, delay {best['fraction']:g} Δt, Δt =
{1e3 * best['dt']:g} ms, with {best['within']} of the 15 modes within both
tolerances (largest deviations {100 * best['freq_max_rel']:.1f} % in frequency,
{100 * best['damping_max_rel']:.0f} % in damping): {'all' if all_ok else 'no'} reading
brings every mode within them{'; the best has no delay' if best['fraction'] == 0
                                 else ''}.  The
reproduction keeps Δt = 0.01 s, the paper's B1 and no delay.
""")
    return "\n".join(lines)
