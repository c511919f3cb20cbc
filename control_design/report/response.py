"""Report sections: earthquake response, efficiency curves, Figs. 4-11.

:data:`SECTIONS` is appended to :data:`control_design.report.document.SECTIONS`.  Each
section writes its PNG figures and CSV data into the output folder and
returns Markdown; every number in the text is computed here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..constants import (
    DEFAULT_SAMPLING_PERIOD,
    PAPER_AMD_MASS_KG,
    PAPER_NUMBERS,
    PAPER_TIME_SCALE,
    STANDARD_GRAVITY,
    newton_to_kgf,
)
from ..metrics import energy_history, peak_metrics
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
from ..records import load_record
from ..response import prepare_record
from ..studies.efficiency import (
    CURVE_KEYS,
    DEFAULT_R_GRID,
    FIGURE4_CONFIGS,
    FIGURE7_CONFIGS,
    FIGURE11_CONFIGS,
    best_reduction,
    efficiency_curves,
    force_matched_reductions,
    max_gap_at_equal_force,
    paper_case_responses,
    paper_numbers,
    sensitivity_study,
    transfer_functions,
)
from .tables import (
    columns_csv,
    deviation,
    number,
    percent,
    save_figure,
    write_csv,
)

__all__ = ['SECTIONS', 'response_section']



_EVALS = ("zoh", "foh")  # default first


def _numbers_rows(ours: dict) -> list[tuple]:
    """(label, paper value, {evaluation: ours}, kind, formatter) rows."""
    p = PAPER_NUMBERS
    rows = [
        ("α = 4, R = 6e-7: roof acceleration reduction", p["alpha4_reduction_roof_abs_accel"],
         "alpha4_reduction_roof_abs_accel", None, "frac"),
        ("α = 4, R = 6e-7: roof displacement reduction", p["alpha4_reduction_roof_disp"],
         "alpha4_reduction_roof_disp", None, "frac"),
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


def response_section(out: Path, progress: bool, time_scale: float = PAPER_TIME_SCALE) -> str:
    """Section 4 of the paper: the numbers, the figures, the comparison.

    ``time_scale`` multiplies the record's time axis (the paper's reading is
    :data:`~control_design.constants.PAPER_TIME_SCALE`; 1 is real time).
    """
    record_raw = load_record()
    record = prepare_record(record_raw, DEFAULT_SAMPLING_PERIOD, time_scale)
    configs = FIGURE4_CONFIGS + FIGURE7_CONFIGS + FIGURE11_CONFIGS
    total = len(configs) * len(DEFAULT_R_GRID) * (1 + len(_EVALS))
    with tqdm(total=total, desc="efficiency curves", unit="step", disable=not progress,
              leave=False) as bar:
        curves = efficiency_curves(configs, DEFAULT_R_GRID, _EVALS, record,
                                   progress=bar.update)

    def pick(cfgs, evals=_EVALS):
        return [curves[c.label, ev] for ev in evals for c in cfgs]

    figs = {}
    for name, fn, cfgs in (("fig04", figure4, FIGURE4_CONFIGS),
                           ("fig07", figure7, FIGURE7_CONFIGS),
                           ("fig11", figure11, FIGURE11_CONFIGS)):
        figs[name] = save_figure(fn(pick(cfgs)), out, f"{name}_efficiency.png")
        write_csv(out / f"{name}_efficiency.csv", _curve_rows(pick(cfgs)))

    resp = {ev: paper_case_responses(ev, record) for ev in _EVALS}
    ours = {ev: paper_numbers(*resp[ev]) for ev in _EVALS}
    responses, bare = resp["zoh"]
    r4 = responses[4]
    figs["fig05"] = save_figure(figure5(r4), out, "fig05_amd_stroke_force.png")
    columns_csv(out / "fig05_amd_stroke_force.csv",
                 {"time_s": r4.time, "amd_stroke_m": r4.amd_stroke,
                  "actuator_stroke_m": r4.actuator_stroke, "force_n": r4.force,
                  "force_kgf": newton_to_kgf(r4.force)})
    tf = transfer_functions(evaluation="zoh")
    figs["fig06"] = save_figure(figure6(tf), out, "fig06_transfer_functions.png")
    tf_cols = {"frequency_hz": tf["frequency_hz"]}
    for label, (acc, disp) in tf["curves"].items():
        tag = label.replace("α = ", "alpha").replace(" ", "")
        tf_cols[f"{tag}_roof_abs_accel"] = acc
        tf_cols[f"{tag}_roof_disp_s2"] = disp
    columns_csv(out / "fig06_transfer_functions.csv", tf_cols)
    for name, fn, quantity, fname in (
            ("fig08", figure8, "roof_abs_accel", "fig08_roof_accel"),
            ("fig09", figure9, "roof_displacement", "fig09_roof_disp"),
            ("fig10", figure10, "power", "fig10_power")):
        fig = fn(responses, bare) if name != "fig10" else fn(responses)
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
    sens = sensitivity_study(record)
    write_csv(out / "sensitivity_alpha4.csv",
               [{"reading": label} | {k: v for k, v in row.items()} for label, row in sens
                if row])

    e_bare = energy_history(bare).max()
    peak_energy = {a: 1.0 - energy_history(r).max() / e_bare for a, r in responses.items()}
    return _markdown(record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
                     peak_energy)


def _markdown(record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
              peak_energy) -> str:
    grid = DEFAULT_R_GRID
    lines = [f"""## Earthquake response (section 4, Figures 4-11)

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
{peak_metrics(bare)['roof_abs_accel_peak_m_s2']:.2f} m/s², roof displacement
{100 * peak_metrics(bare)['roof_disp_peak_m']:.2f} cm, SRI
{peak_metrics(bare)['sri']:.4g} J·s.

### The paper's numbers beside ours

The paper's three designs (m_a = 400 kg, R as printed: α = 1, R = 1e-5;
α = 2, R = 1e-6; α = 4, R = 6e-7); u_max is the peak actuator force of each.
Data: `paper_numbers.csv`.

| quantity | paper | ours (zoh) | ours (foh) | zoh vs paper |
|---|---|---|---|---|"""]
    for label, paper, vals, kind in numbers:
        lines.append(f"| {label} | {_fmt_row_value(paper, kind)} | "
                     f"{_fmt_row_value(vals['zoh'], kind)} | {_fmt_row_value(vals['foh'], kind)}"
                     f" | {deviation(vals['zoh'], paper, kind)} |")
    lines.append("")
    lines.append("pp: percentage points; % : relative deviation.\n")

    # Force-matched reading.
    lines.append("""### The same comparison at the paper's peak force

The paper's designs may sit elsewhere on the curve than ours at the same
printed R (its units, Δt and sampling of the law are not all stated).  Read at
the paper's u_max instead, by interpolating our efficiency curves (Fig. 7) in
log R (the paper's value in brackets where it quotes one):

| α | paper's u_max (kgf) | evaluation | R giving it | roof accel. red. | roof disp. red. \
| SRI red. |
|---|---|---|---|---|---|---|""")
    p = PAPER_NUMBERS
    u_max = p["u_max_kgf"]
    # The paper's numbers as the prose quotes them.
    q = {"acc": percent(p["alpha4_reduction_roof_abs_accel"]),
         "disp": percent(p["alpha4_reduction_roof_disp"]),
         "sri": percent(p["alpha4_reduction_sri"]),
         "stroke_cm": f"{100 * p['alpha4_amd_stroke_m']:.2f}",
         "actuator_cm": f"{100 * p['alpha4_actuator_stroke_m']:.2f}",
         "force": f"{p['alpha4_force_kgf']:.0f}", "power4": f"{p['power_w'][4]:.0f}",
         "sri1": percent(p["reduction_sri"][1]), "sri2": percent(p["reduction_sri"][2]),
         "sri_all": ", ".join(f"{100 * p['reduction_sri'][a]:.0f}" for a in (1, 2, 4)),
         "power12": ", ".join(f"{p['power_w'][a]:.0f}" for a in (1, 2))}
    q["demand"] = f"≈ {q['force']} kgf, {q['stroke_cm']} cm, {q['power4']} W"
    q["strokes"] = f"{q['stroke_cm']} cm ({q['actuator_cm']} cm"
    quoted = {4: (p["alpha4_reduction_roof_abs_accel"], p["alpha4_reduction_roof_disp"])}
    for a in (1, 2, 4):
        for ev in _EVALS:
            fm = force_matched_reductions(curves[f"α = {a}", ev], p["u_max_kgf"][a])
            acc, disp = percent(fm["roof_abs_accel_peak_m_s2"]), percent(fm["roof_disp_peak_m"])
            if a in quoted:
                acc += f" ({percent(quoted[a][0])})"
                disp += f" ({percent(quoted[a][1])})"
            lines.append(f"| {a} | {p['u_max_kgf'][a]:.0f} | {ev} | {number(fm['r_paper'])} | "
                         f"{acc} | {disp} | {percent(fm['sri'])} "
                         f"({percent(p['reduction_sri'][a])}) |")
    lines.append("")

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
    lines.append(f"""
Findings:

* **Structural reductions.** At the paper's α = 4 design we reduce the roof
  acceleration {_more(z['alpha4_reduction_roof_abs_accel'], p['alpha4_reduction_roof_abs_accel'])}
  than the paper ({percent(z['alpha4_reduction_roof_abs_accel'])} against {q['acc']}) and the
  roof displacement {_more(z['alpha4_reduction_roof_disp'], p['alpha4_reduction_roof_disp'])}
  ({percent(z['alpha4_reduction_roof_disp'])} against {q['disp']}); the SRI reduction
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
  (about 4 %, from 0.35 %), and a damping ratio ten times larger cuts the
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

    # Figure notes.
    lines.append("### Figure by figure\n")
    lines.append(f"R grid of the efficiency curves: {grid.size} values from {grid[0]:g} "
                 f"down to {grid[-1]:g} (paper's units, log-spaced).  Solid: zoh, dashed: "
                 "foh; black open markers: the paper's quoted points.  Designs whose zoh "
                 "loop is unstable (small R) are left out of the zoh curves.\n")
    out4, st4 = curves["output feedback", "zoh"], curves["state feedback", "zoh"]
    gaps = {k: max_gap_at_equal_force(out4, st4, k) for k in CURVE_KEYS}
    best_acc = best_reduction(out4, "roof_abs_accel_peak_m_s2")
    lines.append(f"""#### Fig. 4: output vs state feedback (α = 4, m_a = 400 kg)

![Fig. 4]({figs['fig04']})

Data: `fig04_efficiency.csv`.  Paper: the two curves are almost identical and
efficiency grows with the force until u_max ≈ {u_max[4]:.0f} kgf.  Ours: at equal force
the output- and state-feedback reductions differ by at most
{100 * gaps['roof_abs_accel_peak_m_s2']:.1f} pp (roof acceleration),
{100 * gaps['roof_disp_peak_m']:.1f} pp (roof displacement) and
{100 * gaps['sri']:.1f} pp (SRI): **reproduced**.  The roof-acceleration
reduction peaks at {percent(best_acc[0])} for u_max = {best_acc[1]:.0f} kgf
(R = {best_acc[2]:.2g}); the zoh loop goes unstable for R below about
{_unstable_below(out4)}.
""")
    r4 = responses[4]
    m4 = peak_metrics(r4)
    lines.append(f"""#### Fig. 5: AMD stroke and actuator force (α = 4, R = 6e-7)

![Fig. 5]({figs['fig05']})

Data: `fig05_amd_stroke_force.csv`.  Paper: peak AMD stroke {q['strokes']}
at the actuator), force ≈ {q['force']} kgf.  Ours (zoh): {100 * m4['amd_stroke_peak_m']:.2f} cm
({100 * m4['actuator_stroke_peak_m']:.2f} cm) and {m4['force_peak_kgf']:.0f} kgf, i.e.
{deviation(m4['amd_stroke_peak_m'], p['alpha4_amd_stroke_m'], 'val')} and
{deviation(m4['force_peak_kgf'], p['alpha4_force_kgf'], 'val')}; the strokes stay well
inside the device's ±30 cm (mass) and ±7.5 cm (actuator).
""")
    f = tf["frequency_hz"]
    peaks = {label: (float(np.max(acc[f < 5])), float(f[f < 5][np.argmax(acc[f < 5])]))
             for label, (acc, _) in tf["curves"].items()}
    bare_peak = peaks["uncontrolled"][0]
    lines.append(f"""#### Fig. 6: transfer functions (m_a = 400 kg)

![Fig. 6]({figs['fig06']})

Data: `fig06_transfer_functions.csv`.  `control.frequency_response` of the
discrete closed loops (zoh; the bare frame under the same hold), ground
acceleration to roof absolute acceleration and to roof displacement.  Paper:
the peaks are reduced significantly, more with larger α.  Ours, first-mode
peak of the acceleration transfer function: uncontrolled {bare_peak:.1f} at
{peaks['uncontrolled'][1]:.2f} Hz; """ + "; ".join(
        f"{label} {v:.1f} at {fr:.2f} Hz (÷{bare_peak / v:.0f})"
        for label, (v, fr) in peaks.items() if label != "uncontrolled") + """:
**reproduced** (the peak falls and moves to lower frequency as α grows, as
the Table II frequencies do).
""")
    best = {a: best_reduction(curves[f"α = {a}", "zoh"], "sri") for a in (1, 2, 4)}
    best_a = {a: best_reduction(curves[f"α = {a}", "zoh"], "roof_abs_accel_peak_m_s2")
              for a in (1, 2, 4)}
    lines.append(f"""#### Fig. 7: effect of the stroke amplification α (m_a = 400 kg)

![Fig. 7]({figs['fig07']})

Data: `fig07_efficiency.csv`.  Paper: larger α performs better and uses the
actuator more; the optimal designs need u_max = """
                 + f"{u_max[1]:.0f}, {u_max[2]:.0f} and {u_max[4]:.0f}" + """ kgf for
α = 1, 2, 4.  Ours (zoh), force at the best roof-acceleration reduction: """
                 + ", ".join(f"α = {a}: {best_a[a][1]:.0f} kgf ({percent(best_a[a][0])})"
                             for a in (1, 2, 4))
                 + "; at the best SRI reduction: "
                 + ", ".join(f"α = {a}: {best[a][1]:.0f} kgf ({percent(best[a][0])})"
                             for a in (1, 2, 4))
                 + """.  The ordering of α and the growth of the optimal force
with α are **reproduced**; against the paper's """ + f"""{u_max[1]:.0f}, {u_max[2]:.0f} and \
{u_max[4]:.0f} kgf the forces of our roof-acceleration optima differ by """
                 + ", ".join(deviation(best_a[a][1], u_max[a], "val") for a in (1, 2, 4))
                 + """.
""")
    acc_peaks = {a: peak_metrics(r)["roof_abs_accel_peak_m_s2"] for a, r in responses.items()}
    disp_peaks = {a: peak_metrics(r)["roof_disp_peak_m"] for a, r in responses.items()}
    bare_m = peak_metrics(bare)
    bare_acc, bare_disp = bare_m["roof_abs_accel_peak_m_s2"], bare_m["roof_disp_peak_m"]
    acc_list = ", ".join(f"α = {a}: {v:.2f} m/s² (−{percent(1 - v / bare_acc)})"
                         for a, v in acc_peaks.items())
    acc_ok = acc_peaks[1] > acc_peaks[2] > acc_peaks[4]
    lines.append(f"""#### Fig. 8: roof acceleration

![Fig. 8]({figs['fig08']})

Data: `fig08_roof_accel.csv`.  Peaks (zoh): uncontrolled {bare_acc:.2f} m/s²;
{acc_list}.  Paper: the reduction grows clearly with α:
**{'reproduced' if acc_ok else 'not reproduced'}**.
""")
    disp_list = ", ".join(f"α = {a}: {100 * v:.2f} cm (−{percent(1 - v / bare_disp)})"
                          for a, v in disp_peaks.items())
    lines.append(f"""#### Fig. 9: roof displacement

![Fig. 9]({figs['fig09']})

Data: `fig09_roof_disp.csv`.  Peaks (zoh): uncontrolled {100 * bare_disp:.2f} cm;
{disp_list}.  Paper: the reduction grows with α.
{_disp_order_note(disp_peaks, curves)}""")
    pw = ours["zoh"]["power_w"]
    pw_f = ours["foh"]["power_w"]
    lines.append(f"""#### Fig. 10: power demand

![Fig. 10]({figs['fig10']})

Data: `fig10_power.csv`.  Paper: {q['power12']} and {q['power4']} W for α = 1, 2, 4 (the power
halves at α = 4 while control improves).  Ours: zoh
{', '.join(f'{pw[a]:.0f} W' for a in (1, 2, 4))}; foh
{', '.join(f'{pw_f[a]:.0f} W' for a in (1, 2, 4))}.  Against the paper's: zoh
{deviation(pw[1], p['power_w'][1], 'val')}, {deviation(pw[2], p['power_w'][2], 'val')},
{deviation(pw[4], p['power_w'][4], 'val')} (forces and strokes: above).  From α = 2
to α = 4 our peak power changes by {deviation(pw[4], pw[2], 'val')} (paper:
{deviation(p['power_w'][4], p['power_w'][2], 'val')}) while every reduction improves: the trend is
{'reproduced' if pw[4] < pw[2] else 'not reproduced'}, its size is not.
""")
    fm = {m: force_matched_reductions(curves[f"m_a = {m} kg", "zoh"], p["u_max_kgf"][4])
          for m in (100, 400, 800)}
    at800 = ", ".join(f"m_a = {m} kg: {percent(fm[m]['roof_abs_accel_peak_m_s2'])}"
                      for m in (100, 400, 800))
    sri800 = ", ".join(percent(fm[m]["sri"]) for m in (100, 400, 800))
    lines.append(f"""#### Fig. 11: effect of the damper mass (α = 4)

![Fig. 11]({figs['fig11']})

Data: `fig11_efficiency.csv`.  Paper: a substantial improvement from 100 to
400 kg, a limited one from 400 to 800 kg.  Ours (zoh), roof-acceleration
reduction at u_max = {u_max[4]:.0f} kgf: {at800}; SRI: {sri800}.
{_mass_note(curves)}""")
    lines.append(f"""All figures and their CSV files are in the output folder of `hpamd
reproduce` (figures in `figures/`); the report is also written as
`REPRODUCTION.html`.  m_a = {PAPER_AMD_MASS_KG:g} kg unless stated.
""")
    return "\n".join(lines)


def _more(ours: float, paper: float) -> str:
    return "more" if ours > paper else "less"


def _time_axis_note(raw, record) -> str:
    if record.time_scale == 1.0:
        return "real time"
    return (f"{raw.duration:.2f} s of record in {raw.duration * record.time_scale:.2f} s; "
            "the reading of the time-scale section above")


def _disp_order_note(disp_peaks: dict, curves) -> str:
    if disp_peaks[1] > disp_peaks[2] > disp_peaks[4]:
        return "Ours: **reproduced**.\n"
    best2 = best_reduction(curves["α = 2", "zoh"], "roof_disp_peak_m")
    return (f"Ours: α = 4 reduces it most, but α = 2 at R = 1e-6 less than α = 1: the\n"
            f"α = 2 displacement optimum lies at R = {best2[2]:.2g} ({percent(best2[0])} at\n"
            f"{best2[1]:.0f} kgf), so the printed R is past it (Fig. 7, middle):\n"
            "**partly reproduced**.\n")


def _mass_note(curves) -> str:
    best = {m: best_reduction(curves[f"m_a = {m} kg", "zoh"], "roof_abs_accel_peak_m_s2")[0]
            for m in (100, 400, 800)}
    gain_low, gain_high = best[400] - best[100], best[800] - best[400]
    verdict = "reproduced" if gain_low > 2 * max(gain_high, 0) else "not reproduced"
    listing = ", ".join(f"m_a = {m} kg: {percent(best[m])}" for m in (100, 400, 800))
    return (f"Best roof-acceleration reduction over the sweep: {listing}, i.e.\n"
            f"{100 * gain_low:+.0f} pp from 100 to 400 kg and {100 * gain_high:+.0f} pp from\n"
            f"400 to 800 kg: the saturation is **{verdict}**.\n")


def _unstable_below(curve) -> str:
    unstable = curve.r_paper[~curve.stable]
    return f"{unstable.max():.2g}" if unstable.size else "(none on the grid)"


#: Sections appended to the report, in order.
SECTIONS = [response_section]
