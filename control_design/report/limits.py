"""Report sections: delay, actuator limits, drift, α, robustness, baselines.

Formatting only: each section receives the results of its studies
(:mod:`control_design.studies.reproduction`, paired in
:data:`control_design.report.document.SECTIONS`); figures and CSV files go
to the output folder.
"""

from __future__ import annotations

from pathlib import Path

from ..actuator import MTS244
from ..constants import (
    PSI,
    SERVO_VALVE_RATED_DROP_PA,
    SERVO_VALVE_RATED_FLOW_M3_S,
    STANDARD_GRAVITY,
)
from ..plotting.limits import (
    alpha_figure,
    baselines_figure,
    delay_figure,
    drift_figure,
    limits_figure,
)
from ..studies.alpha import CURVE_KEYS
from ..studies.baselines import BaselineStudy
from ..studies.delay import DelayStudy
from ..studies.drift import DriftStudy, centring_mode_rows, drift_rows
from ..studies.limits import LimitCases
from ..studies.reproduction import AlphaResults
from ..studies.robustness import NOISE_LEVELS, RobustnessStudy
from .tables import PRINTED as P
from .tables import percent, save_figure, write_csv

__all__ = ["delay_section", "limits_section", "drift_section", "alpha_section",
           "robustness_section", "baselines_section"]

_NAMES = {"roof_absolute_acceleration_peak_m_s2": "roof accel.",
          "roof_displacement_peak_m": "roof disp.", "sri": "SRI"}


def _stable_up_to(sweep) -> str:
    """Largest τ of the grid up to which every delay is stable."""
    last = sweep.stable_until()
    if last is None:
        return f"beyond {1e3 * sweep.delays[-1]:g} ms"
    if last < 0:
        return "never"
    return f"{1e3 * sweep.delays[last]:.1f} ms"


def delay_section(study: DelayStudy, out: Path) -> str:
    """First-mode damping and spectral radius against τ, both laws.

    Parameters
    ----------
    study : DelayStudy
        The delay study.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    sweeps, i_dt = study.sweeps, study.index_dt
    fig = save_figure(delay_figure(sweeps), out, "delay_sweep.png")
    write_csv(out / "delay_sweep.csv", [row for s in sweeps for row in s.rows()])
    lines = ["""## Delay, actuator limits, drift, α, robustness, baselines

What an engineer asks before building the HP-AMD: what a delay does to the
paper's gain, what the MTS 244.11 actually allows, where the mass block goes,
which α helps once the actuator's limits and momentum are respected, how
robust the design is, and what a user would pick instead.  Derivations,
assumptions and the JSON keys of the options: `docs/LIMITS.md` and
`docs/DESIGN.md`.

### Delay: the paper's law and the delay-aware law

The command computed at t_k acts from t_k + τ (zero-order hold until the next
one); the exact sampled-data loop for any τ (`control_design.loops`).  The
delay-aware law feeds back the commands still in flight,
u_k = G (y_k + Σ_j D Λ_j u_(k−j)), with the same eq. (18) gain G
(docs/DESIGN.md, section 4).  Regenerate one point with
`hpamd modal --alpha 4 --r-paper 6e-7 --delay 0.01 --design delay-aware`.
Data: `delay_sweep.csv` (τ from 0 to 2Δt in steps of Δt/20; the first mode is
followed from the zoh modal table by continuity in τ).

""", f"![delay sweep]({fig})\n",
             "| α | R | law | stable up to τ = | first-mode damping at τ = Δt | "
             "least damping at τ = Δt | spectral radius at τ = Δt |",
             "|---|---|---|---|---|---|---|"]
    for s in sweeps:
        lines.append(f"| {s.design.model.alpha:g} | {s.info['r_paper']:.2g} | {s.law} | "
                     f"{_stable_up_to(s)} | {100 * s.first_mode_damping[i_dt]:.1f} % | "
                     f"{100 * s.least_damping[i_dt]:.1f} % | "
                     f"{s.spectral_radius[i_dt]:.3f} |")
    p4, d4 = sweeps[0], sweeps[1]
    lines.append(f"""
The paper's gain ignores the delay: at α = 4 its loop is stable only up to
τ = {_stable_up_to(p4)} (at τ = Δt its least-damped pole, at
{p4.least_damped_frequency_hz[i_dt]:.1f} Hz, has {100 * p4.least_damping[i_dt]:.1f} %),
while its first mode hardly moves ({100 * p4.first_mode_damping[0]:.1f} % at τ = 0,
{100 * p4.first_mode_damping[i_dt]:.1f} % at τ = Δt).  The delay-aware law with
the same G is stable up to {_stable_up_to(d4)}, and its first-mode damping
grows with τ ({100 * d4.first_mode_damping[i_dt]:.1f} % at τ = Δt); beyond about
1.5Δt the held free response (docs/DESIGN.md) is no longer a good prediction
and it loses stability too.  R = 4e-7 is the recommended delay-aware design at τ = Δt
(docs/DESIGN.md): every mode above its uncontrolled damping.
""")
    return "\n".join(lines)


def limits_section(study: LimitCases, out: Path) -> str:
    """The MTS 244.11's figures and the paper's designs with saturation.

    Parameters
    ----------
    study : LimitCases
        The limit cases.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    rows, hist = study.rows, study.histories
    write_csv(out / "limits_cases.csv", rows)
    fig = save_figure(limits_figure(hist, MTS244), out, "limits_histories.png")
    q = SERVO_VALVE_RATED_FLOW_M3_S
    v_noload = study.velocity_no_load_m_s
    v_power = study.velocity_max_power_m_s
    lines = [f"""### Actuator limits: the MTS 244.11

Section 2.1 of the paper: {P['capacity']} dynamic load, ±{P['stroke']} dynamic stroke \
(±{P['static_stroke']}
static), {P['area']} effective piston area at {P['pressure']}.  The stall force
p_s·A = {study.stall_force_kgf:.0f} kgf
is just above the rated {P['capacity']}.  The flow limit is the servo-valve's, which the
paper does not name: we assume one rated {q * 60e3:.1f} L/min (10 gpm) at a
{SERVO_VALVE_RATED_DROP_PA / PSI:.0f} psi valve drop (docs/LIMITS.md says
why).  Its load-flow law v = (Q_r/A)·sqrt((p_s − |F|/A)/Δp_r) gives
{v_noload:.2f} m/s without load, {v_power:.2f} m/s at the maximum-power point
(|F|/A = 2p_s/3) and **{MTS244.velocity_m_s:.3f} m/s at the rated {P['capacity']}**,
which we take as the velocity limit so that force and velocity limits hold
together.  At the mass block these are α times the piston's: ±{P['mass_stroke']} and
±{4 * MTS244.velocity_m_s:.2f} m/s at α = 4.  `hpamd simulate --limits mts244`.

The saturating engine clips the controller's command to ±{P['capacity']}, lets the
valve give up force when the piston would exceed the flow limit, and holds
the piston at the ±{P['stroke']} end stops (a plastic stop); it falls back on the
fast linear engine when no limit binds.  The paper's designs under El Centro
(data: `limits_cases.csv`):

| case | engine | force saturated | flow-limited | at end stop | peak command (kgf) \
| peak piston velocity (m/s) | roof accel. red. (linear → limited) | SRI red. \
(linear → limited) |
|---|---|---|---|---|---|---|---|---|"""]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['engine']} | {r['force_saturated_s']:.2f} s "
            f"({r['force_episodes']} ep.) | {r['velocity_limited_s']:.2f} s | "
            f"{r['end_stop_s']:.2f} s | {r['command_peak_kgf']:.0f} | "
            f"{r['actuator_velocity_peak_m_s']:.3f} | "
            f"{percent(r['reduction_roof_absolute_acceleration_peak_m_s2_linear'])} → "
            f"{percent(r['reduction_roof_absolute_acceleration_peak_m_s2_limited'])} | "
            f"{percent(r['reduction_sri_linear'])} → {percent(r['reduction_sri_limited'])} |")
    last = rows[-1]
    inside = "; ".join(r["case"] for r in rows if r["engine"] == "linear") or "none"
    flow_cases = "; ".join(r["case"] for r in rows if r["velocity_limited_s"] > 0) or "none"
    change = 100 * (rows[3]["reduction_roof_absolute_acceleration_peak_m_s2_limited"]
                    - rows[3]["reduction_roof_absolute_acceleration_peak_m_s2_linear"])
    lines.append(f"""
Inside every limit (the fast linear engine sufficed): {inside}.  The flow
limit binds on {flow_cases}: without amplification the piston must move as
fast as the mass.  R = 4e-7 at α = 4 asks for
{rows[3]['command_peak_kgf']:.0f} kgf, saturates {rows[3]['force_saturated_s']:.2f} s
and its roof-acceleration reduction changes by {change:+.1f} pp.  The paper's gain
with a one-sample delay is unstable; the limits turn the divergence into a
limit cycle in which the actuator saturates {last['force_saturated_s']:.1f} s
of the record and the roof acceleration is
{percent(-last['reduction_roof_absolute_acceleration_peak_m_s2_limited'])} *larger* than without
control: the limits bound the damage, they do not make the loop work.

![limits]({fig})
""")
    return "\n".join(lines)


def drift_section(study: DriftStudy, out: Path) -> str:
    """AMD drift and centring: histories and the modal table.

    Parameters
    ----------
    study : DriftStudy
        The drift study.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    fig = save_figure(drift_figure(study, 4 * MTS244.stroke_m), out, "drift.png")
    rows = drift_rows(study)
    write_csv(out / "drift.csv", rows)
    modal_rows = centring_mode_rows(study)
    write_csv(out / "centring_modes.csv", modal_rows)
    a0 = study.offset
    lines = [f"""### AMD drift and centring

With the paper's two velocities fed back, nothing holds the mass block's
position: the closed loop keeps a pole at z = 1.  A constant acceleration
offset a_0 (a record without baseline correction) makes it drift at
v_d = −α m_a a_0 / G_a, the speed at which the force on the AMD velocity
balances the offset's inertial load: {1e3 * study.drift_speed:.2f} mm/s for
a_0 = {a0:.4f} m/s² ({a0 / STANDARD_GRAVITY:g} g) at α = 4, R = 6e-7 (tested against the
simulation, tests/test_drift.py).  A centring spring K_a (and damper C_a)
between mass and roof, `--centring HZ[,ZETA]` (the mass block alone at HZ)
or `--amd-stiffness`/`--amd-damping`, bounds it at −m_a a_0 / K_a; the gain is
designed with it (it is part of K and Q).  Histories with the MTS limits on,
the record followed by 60 s at rest (data: `drift.csv`):

![drift]({fig})

| record | centring | peak AMD stroke | final AMD stroke | at end stop |
|---|---|---|---|---|"""]
    for r in rows:
        lines.append(f"| {r['record']} | {r['centring']} | "
                     f"{100 * r['amd_stroke_peak_m']:.1f} cm | "
                     f"{100 * r['amd_stroke_final_m']:.1f} cm | {r['end_stop_s']:.2f} s |")
    lines.append("""
Effect of centring on the modal table (zoh, α = 4, R = 6e-7; data:
`centring_modes.csv`):

| centring | K_a (N/m) | mode 1 | mode 2 | mode 3 | mode 4 | mode 5 | rigid-body poles \
| slowest pole s (1/s) |
|---|---|---|---|---|---|---|---|---|""")
    for r in modal_rows:
        modes = " | ".join(f"{r[f'mode{j}_frequency_hz']:.3f} Hz, "
                           f"{100 * r[f'mode{j}_damping_ratio']:.2f} %" for j in range(1, 6))
        lines.append(f"| {r['centring']} | {r['amd_stiffness_n_m']:.0f} | {modes} | "
                     f"{r['rigid_body_poles']} | {r['slowest_pole_s']:.3g} |")
    soft = modal_rows[1]
    uncentred = next(r for r in rows if r["record"] != list(study.responses)[0][0]
                     and r["centring"] == "velocity feedback only")  # the offset record
    stops = (f"Without centring the offset record drives the mass onto the "
             f"±{P['mass_stroke']} "
             f"end stops ({uncentred['end_stop_s']:.1f} s against them); with centring "
             f"it settles near the spring's static stroke −m_a a_0 / K_a."
             if uncentred["end_stop_s"] > 0 else
             "Without centring the offset record drifts the mass by "
             f"{100 * abs(uncentred['amd_stroke_final_m']):.0f} cm; with centring it "
             "settles near the spring's static stroke −m_a a_0 / K_a.")
    lines.append(f"""
The spring removes the z = 1 pole: the AMD position returns with the slow
real pole in the last column (the velocity feedback over-damps the spring).
A soft spring barely touches the structural modes (first-mode damping
{100 * modal_rows[0]['mode1_damping_ratio']:.1f} % → {100 * soft['mode1_damping_ratio']:.1f} %
at 0.2 Hz); a stiffer one returns the mass faster and costs more first-mode
damping ({100 * modal_rows[-1]['mode1_damping_ratio']:.1f} % at
{list(study.modal)[-1].split()[-2]} Hz).  {stops}
El Centro as bundled is baseline-corrected: its own drift is negligible.
""")
    return "\n".join(lines)


def alpha_section(results: AlphaResults, out: Path) -> str:
    """Reductions against α at the actuator's limits, both couplings.

    Parameters
    ----------
    results : AlphaResults
        The α study's results.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    study, binding = results.study, results.binding
    fig = save_figure(alpha_figure(study), out, "alpha_study.png")
    write_csv(out / "alpha_study.csv", study.rows)
    acc = "roof_absolute_acceleration_peak_m_s2"
    mom, pap = study.best["momentum"], study.best["paper"]
    lines = [f"""### Which α really helps

The momentum-consistent coupling (`--coupling momentum`, B = [−1/α; L/α]: the
roof receives the reaction of the force on the mass) makes the pulley block
an ideal transmission: the structure and the mass see the force f = u/α, so
the design at α with R_1/α² *is* the α = 1 design at R_1, with the same
motion and u = α f (tested, tests/test_alpha_study.py).  Without limits α
changes nothing; with them it only trades the force the actuator can put on
the structure ({P['capacity']}/α) against the mass block's stroke and velocity \
(α·{P['stroke']},
α·{MTS244.velocity_m_s:.2f} m/s).  The paper's coupling (B = [−1/α; L]) gives the roof the full
actuator force while the mass receives u/α, a free force amplifier.

Study: α = 1…8, R = R_1/α² with R_1 from 1e-3 to 1e-7 (17 values, paper's
units), El Centro, zoh, MTS 244.11 limits on; the best reduction over R
(solid) and the best among designs whose response stays inside every limit
(dashed).  Data: `alpha_study.csv`.

""", f"![alpha study]({fig})\n",
             "| α | " + " | ".join(f"{_NAMES[k]} (paper / momentum)" for k in CURVE_KEYS) + " |",
             "|---|---|---|---|"]
    for i, alpha in enumerate(study.alphas):
        lines.append(f"| {alpha} | " + " | ".join(
            f"{percent(pap[k][i])} / {percent(mom[k][i])}" for k in CURVE_KEYS) + " |")
    i_pap, flow, force, free = (binding.best_paper_index, binding.flow, binding.force,
                                binding.free)

    def span(key):
        low, high = binding.momentum_span[key]
        return f"{percent(low)}-{percent(high)}"

    def listing(alphas):
        return ", ".join(map(str, alphas)) if alphas else "none"

    tmd = results.tmd
    lines.append(f"""
**Conclusion.** With the momentum-consistent coupling and the actuator's
limits, **α does not improve the achievable reductions**.  Over α = 1…8 the
best reductions span only {span(acc)} (roof acceleration),
{span('roof_displacement_peak_m')} (roof displacement) and {span('sri')} (SRI); for the
α whose best design touches no limit (α = {listing(free)}) they are the same
design (R_1/α², scaled).  The limits only decide which one the best design
touches: the flow limit at α = {listing(flow)} (the piston moves with the
mass), the force on the structure, {P['capacity']}/α, at α = {listing(force)}.  What α
buys is a smaller piston velocity and stroke for the same effect (a smaller
servo-valve), not a larger effect; and the effect is modest: the passive Den
Hartog TMD of the same 400 kg reduces the roof acceleration by
{percent(tmd[acc])}, the displacement by {percent(tmd['roof_displacement_peak_m'])} and the
SRI by {percent(tmd['sri'])} (baselines, below).  With the paper's coupling the
reductions grow with α (roof acceleration {percent(pap[acc][0])} at α = 1 to
{percent(pap[acc][i_pap])} at α = {study.alphas[i_pap]}), but that growth comes from
the roof receiving α times the force the mass reacts, which no pulley block
delivers: the paper's "more α, more efficiency" is an artefact of its B matrix.
""")
    return "\n".join(lines)


def robustness_section(study: RobustnessStudy, out: Path) -> str:
    """A nominal design on perturbed frames and with sensor noise.

    Parameters
    ----------
    study : RobustnessStudy
        The robustness study.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    rows = []
    for name in study.groups:
        w = study.worst(name)
        rows.append({"group": name, **w})
    write_csv(out / "robustness.csv",
               [{k: v for k, v in r.items() if k != "perturbation"}
                for g in study.groups.values() for r in g])
    lines = ["""### Robustness: storey stiffness and damping errors, sensor noise

The α = 4, R = 6e-7 design (zoh), made on the nominal frame, evaluated on
frames with ±20 % on each storey's stiffness and damping and with white noise
on both measured velocities.  Table I's matrices are full, so storey i's part
is scaled in drift coordinates, K' = Tᵀ S T⁻ᵀ K T⁻¹ S T with
S = diag(sqrt(1 + ε_i)) (exact for a shear building; docs/LIMITS.md).
Reductions are against the same perturbed frame without control.  Every
vertex of the ±20 % box (2^10) is checked for stability; 32 of them, drawn at
random, also get an El Centro response.  Worst case of each group (data:
`robustness.csv`, one row per case):

| group | cases | unstable | first-mode damping (min) | least damping (min) \
| roof accel. red. (min) | roof disp. red. (min) | SRI red. (min) | peak force (max) |
|---|---|---|---|---|---|---|---|---|"""]
    for r in rows:
        lines.append(f"| {r['group']} | {r['cases']} | {r['unstable']} | "
                     f"{100 * r['first_mode_damping']:.1f} % | {100 * r['least_damping']:.1f} % | "
                     f"{percent(r['reduction_roof_absolute_acceleration_peak_m_s2'])} | "
                     f"{percent(r['reduction_roof_displacement_peak_m'])} | "
                     f"{percent(r['reduction_sri'])} | "
                     f"{r['actuator_force_peak_kgf']:.0f} kgf |")
    corners = study.worst("every corner (2^10)")
    nom = rows[0]
    disp = "reduction_roof_displacement_peak_m"
    noise = rows[-1]
    unstable = sum(r["unstable"] for r in rows)
    noise_cost = 100 * (nom["reduction_roof_absolute_acceleration_peak_m_s2"]
                        - noise["reduction_roof_absolute_acceleration_peak_m_s2"])
    verdict = ("No perturbation destabilises the loop" if unstable == 0 else
               f"{unstable} perturbed cases are unstable")
    lines.append(f"""
{verdict}; the worst vertex keeps
{100 * corners['first_mode_damping']:.1f} % first-mode damping against
{100 * nom['first_mode_damping']:.1f} % nominal, and the reductions drop by at most
{100 * (nom[disp] - corners[disp]):.0f} pp
(roof displacement).  Sensor noise feeds straight through the gain into the
force: at {1e3 * NOISE_LEVELS[-1]:g} mm/s RMS it costs {noise_cost:.0f} pp
of roof-acceleration reduction (the roof's absolute acceleration contains the
actuator force at once), and little of the displacement or SRI.
`hpamd simulate --perturb k=0.2,c=-0.2`, `--noise 0.005`.
""")
    return "\n".join(lines)


def baselines_section(study: BaselineStudy, out: Path) -> str:
    """HP-AMD beside a discrete LQR, a Den Hartog TMD and the bare frame.

    Parameters
    ----------
    study : BaselineStudy
        The baseline study.
    out : pathlib.Path
        The report's folder; the section's files are written into it.

    Returns
    -------
    str
        Markdown.
    """
    fig = save_figure(baselines_figure(study), out, "baselines_efficiency.png")
    curve_rows = []
    for label, c in study.curves.items():
        for i, r in enumerate(c["r_paper"]):
            curve_rows.append({"design": label, "r_paper": float(r),
                               "actuator_force_peak_kgf": float(c["actuator_force_peak_kgf"][i]),
                               **{f"reduction_{k}": float(c[f"reduction_{k}"][i])
                                  for k in CURVE_KEYS}})
    write_csv(out / "baselines_efficiency.csv", curve_rows)
    write_csv(out / "baselines_elcentro.csv", study.table)
    lines = [f"""### Baselines a user would pick instead

A discrete LQR (python-control's `dlqr` gain, to 1e-10, on the zoh plant,
full state feedback, the same Q = diag(K, M) and R; the AMD's stroke, which
nothing depends on and Q does not weigh, gets a zero gain and is left out of
the Riccati equation, which it would make ill-posed), a passive tuned mass
damper of the same 400 kg tuned by Den Hartog's rules to the first mode
(f = {study.tmd.frequency_ratio:.3f}·f_1, ζ = {study.tmd.damping_ratio:.3f},
μ = {study.tmd.mass_ratio:.3f} of the first modal mass), and the bare frame
(data: `baselines_efficiency.csv`, `baselines_elcentro.csv`):

![baselines]({fig})

| design | peak roof accel. (m/s²) | peak roof disp. (cm) | SRI (J·s) | \
roof accel. red. | roof disp. red. | SRI red. | peak force (kgf) | peak AMD stroke (cm) |
|---|---|---|---|---|---|---|---|---|"""]
    for r in study.table:
        force = ("–" if r["actuator_force_peak_kgf"] is None
                 else f"{r['actuator_force_peak_kgf']:.0f}")
        stroke = "–" if r["amd_stroke_peak_m"] is None else f"{100 * r['amd_stroke_peak_m']:.1f}"
        lines.append(f"| {r['label']} | {r['roof_absolute_acceleration_peak_m_s2']:.2f} | "
                     f"{100 * r['roof_displacement_peak_m']:.2f} | {r['sri']:.4g} | "
                     f"{percent(r['reduction_roof_absolute_acceleration_peak_m_s2'])} | "
                     f"{percent(r['reduction_roof_displacement_peak_m'])} | "
                     f"{percent(r['reduction_sri'])} | "
                     f"{force} | {stroke} |")
    tmd, hp, lqr = study.table[1], study.table[2], study.table[3]
    acc_red = "reduction_roof_absolute_acceleration_peak_m_s2"
    lines.append(f"""
The passive TMD already removes {percent(tmd['reduction_sri'])} of the SRI (the
bare frame has {P['bare_damping']} first-mode damping) but only
{percent(tmd['reduction_roof_absolute_acceleration_peak_m_s2'])} of the peak roof
acceleration; the HP-AMD with two velocity sensors reaches
{percent(hp[acc_red])} at {hp['actuator_force_peak_kgf']:.0f} kgf.
The LQR, with all twelve states measured, does better on displacement and
SRI ({percent(lqr['reduction_roof_displacement_peak_m'])}, {percent(lqr['reduction_sri'])})
with less force ({lqr['actuator_force_peak_kgf']:.0f} kgf at the same R) — the price of
the HP-AMD's two sensors and no observer; at equal force the curves above
compare them directly.  All of these use the paper's coupling; with the
momentum-consistent one the HP-AMD's best roof-acceleration reduction under
the limits is that of the α study above, for this law (two velocities,
Q = diag(K, M)).
""")
    return "\n".join(lines)
