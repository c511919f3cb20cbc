"""Report sections: earthquake response, efficiency curves, Figs. 4-11.

The section receives :func:`control_design.studies.reproduction.response_results`
(paired in :data:`control_design.report.document.SECTIONS`), writes its PNG
figures and CSV data into the output folder and returns Markdown; every
number in the text comes from that study.
"""

from __future__ import annotations

from pathlib import Path

from ..constants import (
    PAPER_NUMBERS,
    STANDARD_GRAVITY,
    newton_to_kgf,
)
from ..plotting.paper import (
    figure4,
    figure5,
    figure6,
    figure7,
    figure8,
    figure9,
    figure10,
    figure11,
)
from ..studies.efficiency import (
    FIGURE4_CONFIGS,
    FIGURE7_CONFIGS,
    FIGURE11_CONFIGS,
)
from ..studies.paper_response import RESPONSE_EVALUATIONS, ResponseStudy
from .response_notes import ResponseResults, figure_notes, paper_quotes
from .tables import PRINTED as P
from .tables import (
    columns_csv,
    deviation,
    number,
    percent,
    save_figure,
    write_csv,
)

__all__ = ["response_section"]



_EVALS = RESPONSE_EVALUATIONS


def _numbers_rows(ours: dict) -> list[tuple]:
    """(label, paper value, {evaluation: ours}, kind, formatter) rows."""
    p = PAPER_NUMBERS
    rows = [
        ("α = 4, R = 6e-7: roof acceleration reduction",
         p["alpha4_reduction_roof_absolute_acceleration"],
         "alpha4_reduction_roof_absolute_acceleration", None, "frac"),
        ("α = 4, R = 6e-7: roof displacement reduction", p["alpha4_reduction_roof_displacement"],
         "alpha4_reduction_roof_displacement", None, "frac"),
        ("α = 4, R = 6e-7: SRI reduction", p["alpha4_reduction_sri"],
         "alpha4_reduction_sri", None, "frac"),
        ("α = 4: peak AMD stroke (cm)", 100 * p["alpha4_amd_stroke_m"],
         "alpha4_amd_stroke_m", 100.0, "val"),
        ("α = 4: peak actuator stroke (cm)", 100 * p["alpha4_actuator_stroke_m"],
         "alpha4_actuator_stroke_m", 100.0, "val"),
        ("α = 4: peak actuator force (kgf)", p["alpha4_force_kgf"], "alpha4_force_kgf", 1.0,
         "val"),
    ]
    for a in (1, 2, 4):
        rows.append((f"α = {a}: peak power (W)", p["power_w"][a], ("power_w", a), 1.0, "val"))
    for a in (1, 2, 4):
        rows.append((f"α = {a}: SRI reduction", p["reduction_sri"][a], ("reduction_sri", a),
                     None, "frac"))
    for a in (1, 2, 4):
        rows.append((f"α = {a}: u_max (kgf)", p["u_max_kgf"][a], ("u_max_kgf", a), 1.0, "val"))
    table = []
    for label, paper, key, scale, kind in rows:
        vals = {}
        for ev in _EVALS:
            v = ours[ev][key[0]][key[1]] if isinstance(key, tuple) else ours[ev][key]
            vals[ev] = v if scale is None else v * scale
        table.append((label, paper, vals, kind))
    return table


def _fmt_row_value(v, kind):
    return percent(v) if kind == "frac" else number(v, "{:.3g}" if abs(v) < 100 else "{:.0f}")


def _curve_rows(curves) -> list[dict]:
    return [row for c in curves for row in c.rows()]


def response_section(study: ResponseStudy, out: Path) -> str:
    """Section 4 of the paper: the numbers, the figures, the comparison.

    ``study``: :func:`control_design.studies.reproduction.response_results`
    (its record's time scale is the paper's reading or real time).

    Parameters
    ----------
    study : ResponseStudy
        The response study.
    out : pathlib.Path
        The report's folder; the figures and CSV files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    curves = study.curves

    def pick(cfgs, evals=_EVALS):
        return [curves[c.label, ev] for ev in evals for c in cfgs]

    figs = {}
    for name, fn, cfgs in (("fig04", figure4, FIGURE4_CONFIGS),
                           ("fig07", figure7, FIGURE7_CONFIGS),
                           ("fig11", figure11, FIGURE11_CONFIGS)):
        figs[name] = save_figure(fn(pick(cfgs)), out, f"{name}_efficiency.png")
        write_csv(out / f"{name}_efficiency.csv", _curve_rows(pick(cfgs)))

    ours, responses, bare = study.ours, study.responses, study.bare
    r4 = responses[4]
    figs["fig05"] = save_figure(figure5(r4, study.history_peaks), out, "fig05_amd_stroke_force.png")
    columns_csv(out / "fig05_amd_stroke_force.csv",
                 {"time_s": r4.time, "amd_stroke_m": r4.amd_stroke,
                  "actuator_stroke_m": r4.actuator_stroke, "actuator_force_n": r4.force,
                  "actuator_force_kgf": newton_to_kgf(r4.force)})
    tf = study.transfer
    figs["fig06"] = save_figure(figure6(tf), out, "fig06_transfer_functions.png")
    tf_cols = {"frequency_hz": tf["frequency_hz"]}
    for label, (acc, disp) in tf["curves"].items():
        tag = label.replace("α = ", "alpha").replace(" ", "")
        tf_cols[f"{tag}_roof_absolute_acceleration"] = acc
        tf_cols[f"{tag}_roof_displacement_s2"] = disp
    columns_csv(out / "fig06_transfer_functions.csv", tf_cols)
    for name, fn, quantity, fname in (
            ("fig08", figure8, "roof_abs_accel", "fig08_roof_accel"),
            ("fig09", figure9, "roof_displacement", "fig09_roof_disp"),
            ("fig10", figure10, "power", "fig10_power")):
        peaks = study.history_peaks[quantity]
        fig = fn(responses, bare, peaks) if name != "fig10" else fn(responses, peaks)
        figs[name] = save_figure(fig, out, f"{fname}.png")
        cols = {"time_s": bare.time}
        if name != "fig10":
            cols["uncontrolled"] = getattr(bare, quantity)
        for a, r in responses.items():
            cols[f"alpha{a}"] = getattr(r, quantity)
        columns_csv(out / f"{fname}.csv", cols)

    numbers = _numbers_rows(ours)
    write_csv(out / "paper_numbers.csv",
               [{"quantity": label, "paper": paper, "ours_zoh": vals["zoh"],
                 "ours_foh": vals["foh"]} for label, paper, vals, _ in numbers])
    sens = study.sensitivity
    write_csv(out / "sensitivity_alpha4.csv",
               [{"reading": label} | {k: v for k, v in row.items()} for label, row in sens
                if row])
    return _markdown(ResponseResults(study.record_raw, study.record, curves, ours, numbers,
                                     sens, figs, tf, responses, bare, study.peak_energy,
                                     study))


def _markdown(res: ResponseResults) -> str:
    lines: list[str] = []
    for part in (_md_numbers, _md_force_matched, _md_tried, figure_notes):
        part(res, lines)
    return "\n".join(lines)


def _md_numbers(res: ResponseResults, lines: list[str]) -> None:
    """The paper's numbers beside ours."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    lines.append(f"""## Earthquake response (section 4, Figures 4-11)

Regenerate one case with `hpamd simulate --alpha 4 --mass 400 --r-paper 6e-7
--time-scale {record.time_scale:g}` (add `--evaluation foh`, `--json`).  Ground motion:
**{record_raw.name}**, {record_raw.n_samples} samples at {record_raw.dt:g} s, peak
{record_raw.pga / STANDARD_GRAVITY:.4f} g at {record_raw.pga_time:.2f} s (as
bundled; the paper does not state a scaling, so none is applied), its time
axis multiplied by **{record.time_scale:g}** ({_time_axis_note(record_raw, record)}), {"fed" if
record.n_samples == record_raw.n_samples else "linearly interpolated"} at Δt = {record.dt:g} s
({record.n_samples} steps), the structure at rest at t = 0.  The uncontrolled
structure is the bare frame (Table I).
Responses use the **zoh** evaluation by default (it matches Table II best,
above); the **foh** evaluation (eq. 19-22) is shown beside it wherever the
paper's numbers are compared.  Metric definitions and JSON names:
`docs/RESPONSE.md` (SRI = ∫ (½ x_sᵀK_s x_s + ½ ẋ_sᵀM_s ẋ_s) dt, the AMD
excluded; reductions are 1 − controlled/uncontrolled).

Uncontrolled peaks: roof absolute acceleration
{res.study.bare_metrics['roof_absolute_acceleration_peak_m_s2']:.2f} m/s², roof displacement
{100 * res.study.bare_metrics['roof_displacement_peak_m']:.2f} cm, SRI
{res.study.bare_metrics['sri']:.4g} J·s.

### The paper's numbers beside ours

The paper's three designs (m_a = 400 kg, R as printed: α = 1, R = 1e-5;
α = 2, R = 1e-6; α = 4, R = 6e-7); u_max is the peak actuator force of each.
Data: `paper_numbers.csv`.

| quantity | paper | ours (zoh) | ours (foh) | zoh vs paper |
|---|---|---|---|---|""")
    for label, paper, vals, kind in numbers:
        lines.append(f"| {label} | {_fmt_row_value(paper, kind)} | "
                     f"{_fmt_row_value(vals['zoh'], kind)} | {_fmt_row_value(vals['foh'], kind)}"
                     f" | {deviation(vals['zoh'], paper, kind)} |")
    lines.append("")
    lines.append("pp: percentage points; % : relative deviation.\n")


def _md_force_matched(res: ResponseResults, lines: list[str]) -> None:
    """The comparison at the paper's peak force."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    # Force-matched reading.
    lines.append("""### The same comparison at the paper's peak force

The paper's designs may sit elsewhere on the curve than ours at the same
printed R (its units, Δt and sampling of the law are not all stated).  Read at
the paper's u_max instead, by interpolating our efficiency curves (Fig. 7) in
log R (the paper's value in brackets where it quotes one):

| α | paper's u_max (kgf) | evaluation | R giving it | roof accel. red. | roof disp. red. \
| SRI red. |
|---|---|---|---|---|---|---|""")
    quoted = {4: (p["alpha4_reduction_roof_absolute_acceleration"],
                  p["alpha4_reduction_roof_displacement"])}
    for a in (1, 2, 4):
        for ev in _EVALS:
            fm = res.study.force_matched[f"α = {a}", ev]
            acc = percent(fm["roof_absolute_acceleration_peak_m_s2"])
            disp = percent(fm["roof_displacement_peak_m"])
            if a in quoted:
                acc += f" ({percent(quoted[a][0])})"
                disp += f" ({percent(quoted[a][1])})"
            lines.append(f"| {a} | {p['u_max_kgf'][a]:.0f} | {ev} | {number(fm['r_paper'])} | "
                         f"{acc} | {disp} | {percent(fm['sri'])} "
                         f"({percent(p['reduction_sri'][a])}) |")
    lines.append("")


def _md_tried(res: ResponseResults, lines: list[str]) -> None:
    """Where ours differ, and what we tried."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    # What we tried.
    lines.append("""### Where ours differ, and what we tried

α = 4, R = 6e-7 under other readings of the paper (data:
`sensitivity_alpha4.csv`):

| reading | roof accel. red. | roof disp. red. | SRI red. | AMD stroke (cm) \
| u_max (kgf) | power (W) |
|---|---|---|---|---|---|---|""")
    lines.append(f"| paper | {q['acc']} | "
                 f"{q['disp']} | {q['sri']} "
                 f"| {q['stroke_cm']} | ≈ {q['force']} | "
                 f"{q['power4']} |")
    for label, row in sens:
        if not row:
            lines.append(f"| {label} | – | – | – | – | – | – |")
            continue
        lines.append(f"| {label} | {percent(row['acc'])} | {percent(row['disp'])} | "
                     f"{percent(row['sri'])} | {row['stroke_cm']:.2f} | {row['force_kgf']:.0f} | "
                     f"{row['power_w']:.0f} |")
    z = ours["zoh"]
    acc, disp = "alpha4_reduction_roof_absolute_acceleration", "alpha4_reduction_roof_displacement"
    lines.append(f"""
Findings:

* **Structural reductions.** At the paper's α = 4 design we reduce the roof
  acceleration {_more(z[acc], p[acc])}
  than the paper ({percent(z[acc])} against {q['acc']}) and the
  roof displacement {_more(z[disp], p[disp])}
  ({percent(z[disp])} against {q['disp']}); the SRI reduction
  is {percent(z['alpha4_reduction_sri'])} against {q['sri']}.  No reading above brings
  all three to the paper's values at once.
* **Device demand.** Our peak force ({z['alpha4_force_kgf']:.0f} kgf,
  {deviation(z['alpha4_force_kgf'], p['alpha4_force_kgf'], 'val')}), AMD stroke
  ({100 * z['alpha4_amd_stroke_m']:.2f} cm,
  {deviation(z['alpha4_amd_stroke_m'], p['alpha4_amd_stroke_m'], 'val')}) and power
  ({z['power_w'][4]:.0f} W, {deviation(z['power_w'][4], p['power_w'][4], 'val')}) against the
  paper's {q['demand']}.  The system is linear, so scaling the record changes
  every demand by the same factor (power by its square) and no reduction (last
  row: the PGA that brings u_max to {q['force']} kgf).  The ratio of stroke to
  force is a property of the design and of the record's time axis, not of its
  level: ours is
  {1e3 * z['alpha4_amd_stroke_m'] * 100 / z['alpha4_force_kgf']:.2f}·10⁻³ cm/kgf against the
  paper's {1e5 * p['alpha4_amd_stroke_m'] / p['alpha4_force_kgf']:.2f}·10⁻³ (the time-scale
  section above).
* **SRI at α = 1 and 2.** The paper reports {q['sri1']} and {q['sri2']} SRI reduction; our
  curves give {percent(z['reduction_sri'][1])} and {percent(z['reduction_sri'][2])}
  at the printed R.  Our α = 1 design moves mode 1 to the Table II damping
  (about 4 %, from {P['bare_damping']}), and a damping ratio ten times larger cuts the
  resonant energy of an El Centro response by far more than {q['sri1']}; the
  paper's SRI must be defined or normalised differently from the integral
  we use (its definition is one sentence), so SRI reductions are compared
  for their trend only.  Tried: the peak of the energy instead of its
  integral gives {', '.join(percent(peak_energy[a]) for a in (1, 2, 4))} for
  α = 1, 2, 4, still far from {q['sri_all']} % (the bound and every other
  variant: the time-scale section above).
* **The shape of the curves is reproduced** (figures below): efficiency rises
  with force to an optimum and falls beyond it, the optimum force grows with
  α, output and state feedback nearly coincide, and the mass effect
  saturates.  The forces of the optima are compared in the Fig. 7 notes.
* **Tried and not adopted:** the `momentum` coupling (it makes α = 4 behave
  like α = 1 at 16 times the R, far from Table II), Δt = 5 and 20 ms (Table II
  rules them out, section above), the foh evaluation (its Table II damping is
  4 pp off).
""")


def _more(ours: float, paper: float) -> str:
    return "more" if ours > paper else "less"


def _time_axis_note(raw, record) -> str:
    if record.time_scale == 1.0:
        return "real time"
    return (f"{raw.duration:.2f} s of record in {raw.duration * record.time_scale:.2f} s; "
            "the reading of the time-scale section above")
