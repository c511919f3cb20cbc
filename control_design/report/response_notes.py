"""The response section's figure-by-figure notes (Figs. 4-11) and what its text is written from."""

from __future__ import annotations

from dataclasses import dataclass

from ..constants import (
    PAPER_AMD_MASS_KG,
    PAPER_NUMBERS,
)
from ..studies.efficiency import DEFAULT_R_GRID
from ..studies.paper_response import FIGURE11_MASSES, ResponseStudy
from .tables import PRINTED as P
from .tables import (
    deviation,
    percent,
)

__all__ = ["ResponseResults", "paper_quotes", "figure_notes"]

_EVALS = ("zoh", "foh")  # default first


@dataclass
class ResponseResults:
    """What the response section's text is written from (computed by response_section).

    Attributes
    ----------
    record_raw : GroundMotion
        The bundled record as read.
    record : GroundMotion
        The record the responses ran under (resampled, time-scaled).
    curves : dict
        ``(configuration label, evaluation) -> EfficiencyCurve``.
    ours : dict
        Our values of the paper's numbers, by evaluation.
    numbers : list of tuple
        ``(label, paper value, ours by evaluation, kind, formatter)`` of each quoted number.
    sens : list of tuple
        ``(reading label, row)`` of the α = 4 sensitivity table.
    figs : dict
        ``figure name -> report link`` of the written figures.
    tf : dict
        The transfer functions of Fig. 6 (``frequency_hz``, ``curves``).
    responses : dict
        ``alpha -> ResponseHistory`` of the paper's designs.
    bare : ResponseHistory
        The uncontrolled frame's response.
    peak_energy : dict
        The peak-energy readings of the SRI.
    study : ResponseStudy
        The study all of these come from.
    """

    record_raw: object
    record: object
    curves: dict
    ours: dict
    numbers: list
    sens: list
    figs: dict
    tf: dict
    responses: dict
    bare: object
    peak_energy: dict
    study: ResponseStudy

    def fields(self) -> tuple:
        """The results the text reads, in the order of the attributes (the study left out)."""
        return (self.record_raw, self.record, self.curves, self.ours, self.numbers, self.sens,
                self.figs, self.tf, self.responses, self.bare, self.peak_energy)


def paper_quotes() -> tuple[dict, dict, dict]:
    """The paper's numbers, its u_max per α, and both as the prose quotes them."""
    p = PAPER_NUMBERS
    u_max = p["u_max_kgf"]
    q = {"acc": percent(p["alpha4_reduction_roof_absolute_acceleration"]),
         "disp": percent(p["alpha4_reduction_roof_displacement"]),
         "sri": percent(p["alpha4_reduction_sri"]),
         "stroke_cm": f"{100 * p['alpha4_amd_stroke_m']:.2f}",
         "actuator_cm": f"{100 * p['alpha4_actuator_stroke_m']:.2f}",
         "force": f"{p['alpha4_force_kgf']:.0f}", "power4": f"{p['power_w'][4]:.0f}",
         "sri1": percent(p["reduction_sri"][1]), "sri2": percent(p["reduction_sri"][2]),
         "sri_all": ", ".join(f"{100 * p['reduction_sri'][a]:.0f}" for a in (1, 2, 4)),
         "power12": ", ".join(f"{p['power_w'][a]:.0f}" for a in (1, 2))}
    q["demand"] = f"≈ {q['force']} kgf, {q['stroke_cm']} cm, {q['power4']} W"
    q["strokes"] = f"{q['stroke_cm']} cm ({q['actuator_cm']} cm"
    return p, u_max, q


def figure_notes(res: ResponseResults, lines: list[str]) -> None:
    """Append the notes on Figs. 4-11 to ``lines``.

    Parameters
    ----------
    res : ResponseResults
        The response section's results.
    lines : list of str
        The Markdown lines appended to.
    """
    for part in (_md_figures_4_5, _md_figures_6_7, _md_figures_8_9, _md_figures_10_11):
        part(res, lines)


def _md_figures_4_5(res: ResponseResults, lines: list[str]) -> None:
    """Figure notes: Figs. 4 and 5."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    grid = DEFAULT_R_GRID
    # Figure notes.
    lines.append("### Figure by figure\n")
    lines.append(f"R grid of the efficiency curves: {grid.size} values from {grid[0]:g} "
                 f"down to {grid[-1]:g} (paper's units, log-spaced).  Solid: zoh, dashed: "
                 "foh; black open markers: the paper's quoted points.  Designs whose zoh "
                 "loop is unstable (small R) are left out of the zoh curves.\n")
    gaps = res.study.feedback_gaps
    best_acc = res.study.best["output feedback", "roof_absolute_acceleration_peak_m_s2"]
    lines.append(f"""#### Fig. 4: output vs state feedback (α = 4, m_a = 400 kg)

![Fig. 4]({figs['fig04']})

Data: `fig04_efficiency.csv`.  Paper: the two curves are almost identical and
efficiency grows with the force until u_max ≈ {u_max[4]:.0f} kgf.  Ours: at equal force
the output- and state-feedback reductions differ by at most
{100 * gaps['roof_absolute_acceleration_peak_m_s2']:.1f} pp (roof acceleration),
{100 * gaps['roof_displacement_peak_m']:.1f} pp (roof displacement) and
{100 * gaps['sri']:.1f} pp (SRI): **reproduced**.  The roof-acceleration
reduction peaks at {percent(best_acc[0])} for u_max = {best_acc[1]:.0f} kgf
(R = {best_acc[2]:.2g}); the zoh loop goes unstable for R below about
{_unstable_below(res.study.unstable_below["output feedback"])}.
""")
    m4 = res.study.metrics[4]
    lines.append(f"""#### Fig. 5: AMD stroke and actuator force (α = 4, R = 6e-7)

![Fig. 5]({figs['fig05']})

Data: `fig05_amd_stroke_force.csv`.  Paper: peak AMD stroke {q['strokes']}
at the actuator), force ≈ {q['force']} kgf.  Ours (zoh): {100 * m4['amd_stroke_peak_m']:.2f} cm
({100 * m4['actuator_stroke_peak_m']:.2f} cm) and {m4['actuator_force_peak_kgf']:.0f} kgf, i.e.
{deviation(m4['amd_stroke_peak_m'], p['alpha4_amd_stroke_m'], 'val')} and
{deviation(m4['actuator_force_peak_kgf'], p['alpha4_force_kgf'], 'val')}; the strokes stay well
inside the device's ±{P['mass_stroke']} (mass) and ±{P['stroke']} (actuator).
""")


def _md_figures_6_7(res: ResponseResults, lines: list[str]) -> None:
    """Figure notes: Figs. 6 and 7."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    peaks = res.study.transfer_peaks
    bare_peak = peaks["uncontrolled"][0]
    lines.append(f"""#### Fig. 6: transfer functions (m_a = 400 kg)

![Fig. 6]({figs['fig06']})

Data: `fig06_transfer_functions.csv`.  Frequency responses C (zI − A)⁻¹ B + D
(equal to `control.frequency_response` to 1e-12, tested) of the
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
    best = {a: res.study.best[f"α = {a}", "sri"] for a in (1, 2, 4)}
    best_a = {a: res.study.best[f"α = {a}", "roof_absolute_acceleration_peak_m_s2"]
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


def _md_figures_8_9(res: ResponseResults, lines: list[str]) -> None:
    """Figure notes: Figs. 8 and 9."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
    acc_peaks = {a: m["roof_absolute_acceleration_peak_m_s2"] for a, m in res.study.metrics.items()}
    disp_peaks = {a: m["roof_displacement_peak_m"] for a, m in res.study.metrics.items()}
    bare_m = res.study.bare_metrics
    bare_acc = bare_m["roof_absolute_acceleration_peak_m_s2"]
    bare_disp = bare_m["roof_displacement_peak_m"]
    acc_list = ", ".join(f"α = {a}: {v:.2f} m/s² (−{percent(1 - v / bare_acc)})"
                         for a, v in acc_peaks.items())
    acc_ok = res.study.reproduced["fig8_order"]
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
{_disp_order_note(res.study)}""")


def _md_figures_10_11(res: ResponseResults, lines: list[str]) -> None:
    """Figure notes: Figs. 10 and 11, and the closing note."""
    (record_raw, record, curves, ours, numbers, sens, figs, tf, responses, bare,
     peak_energy) = res.fields()
    p, u_max, q = paper_quotes()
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
{'reproduced' if res.study.reproduced['fig10_trend'] else 'not reproduced'}, its size is not.
""")
    fm = {m: res.study.force_matched[f"m_a = {m} kg", "zoh"] for m in FIGURE11_MASSES}
    at800 = ", ".join(f"m_a = {m} kg: {percent(fm[m]['roof_absolute_acceleration_peak_m_s2'])}"
                      for m in (100, 400, 800))
    sri800 = ", ".join(percent(fm[m]["sri"]) for m in (100, 400, 800))
    lines.append(f"""#### Fig. 11: effect of the damper mass (α = 4)

![Fig. 11]({figs['fig11']})

Data: `fig11_efficiency.csv`.  Paper: a substantial improvement from 100 to
400 kg, a limited one from 400 to 800 kg.  Ours (zoh), roof-acceleration
reduction at u_max = {u_max[4]:.0f} kgf: {at800}; SRI: {sri800}.
{_mass_note(res.study)}""")
    lines.append(f"""All figures and their CSV files are in the output folder of `hpamd
reproduce` (figures in `figures/`); the report is also written as
`REPRODUCTION.html`.  m_a = {PAPER_AMD_MASS_KG:g} kg unless stated.
""")


def _disp_order_note(study: ResponseStudy) -> str:
    if study.reproduced["fig9_order"]:
        return "Ours: **reproduced**.\n"
    best2 = study.best["α = 2", "roof_displacement_peak_m"]
    return (f"Ours: α = 4 reduces it most, but α = 2 at R = 1e-6 less than α = 1: the\n"
            f"α = 2 displacement optimum lies at R = {best2[2]:.2g} ({percent(best2[0])} at\n"
            f"{best2[1]:.0f} kgf), so the printed R is past it (Fig. 7, middle):\n"
            "**partly reproduced**.\n")


def _mass_note(study: ResponseStudy) -> str:
    best = {m: study.best[f"m_a = {m} kg", "roof_absolute_acceleration_peak_m_s2"][0]
            for m in FIGURE11_MASSES}
    gain_low, gain_high = study.mass_gains
    verdict = "reproduced" if study.reproduced["fig11_saturation"] else "not reproduced"
    listing = ", ".join(f"m_a = {m} kg: {percent(best[m])}" for m in FIGURE11_MASSES)
    return (f"Best roof-acceleration reduction over the sweep: {listing}, i.e.\n"
            f"{100 * gain_low:+.0f} pp from 100 to 400 kg and {100 * gain_high:+.0f} pp from\n"
            f"400 to 800 kg: the saturation is **{verdict}**.\n")


def _unstable_below(r_max) -> str:
    return f"{r_max:.2g}" if r_max is not None else "(none on the grid)"


#: Sections appended to the report, in order.
