"""Subcommand ``simulate``: one design under a ground motion, metrics vs uncontrolled."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..constants import DEFAULT_EVALUATION, RESPONSE_EVALUATIONS, STANDARD_GRAVITY, r_si_to_paper
from ..files import (
    atomic_write_text,
    check_parent_exists,
    check_replaceable_file,
    record_owned,
)
from ..metrics import AMD_KEYS, METRIC_KEYS, amd_metric_key, saturation_metrics
from ..records import load_record, scale_to_pga
from ..validation import check_finite_result
from ..work_limits import check_samples
from .common import (
    CLIError,
    add_design_arguments,
    add_structure_arguments,
    add_time_scale_argument,
    building_json,
    design_from_args,
    print_json,
    time_scale_from_args,
)
from .hysteretic import (
    add_substeps_argument,
    hysteretic_lines,
    hysteretic_run,
    structure_hysteresis,
)
from .loop import add_loop_arguments, applied_text, loop_from_args, loop_json, single_amd

__all__ = ["register", "history_csv"]

_LABELS = {
    "roof_absolute_acceleration_peak_m_s2": "peak roof absolute acceleration (m/s²)",
    "roof_displacement_peak_m": "peak roof displacement (m)",
    "sri": "SRI, ∫ strain + kinetic energy dt (J·s)",
    "amd_stroke_peak_m": "peak AMD stroke on its floor, x_a - x_f (m)",
    "actuator_stroke_peak_m": "peak actuator stroke (m)",
    "actuator_force_peak_n": "peak actuator force (N)",
    "actuator_force_peak_kgf": "peak actuator force (kgf)",
    "hydraulic_power_peak_w": "peak hydraulic power (W)",
}


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("simulate", help="earthquake response of one design: peaks, SRI, "
                                        "stroke, force, power and their reductions")
    add_design_arguments(p)
    add_structure_arguments(p)
    p.add_argument("--evaluation", choices=RESPONSE_EVALUATIONS, default=DEFAULT_EVALUATION,
                   help="zoh: sampled data, command held (default); foh: eq. (19)-(22)")
    p.add_argument("--record", default="elcentro",
                   help="'elcentro' (bundled El Centro 1940 N-S) or a .AT2 / two-column "
                        "(time, acceleration) file")
    p.add_argument("--units", default=None, metavar="UNITS",
                   help="acceleration units of a record file: g, m/s2, cm/s2 (= gal); "
                        "default: from its header")
    p.add_argument("--pga", type=float, default=None, metavar="G",
                   help="scale the record to this peak ground acceleration (in g)")
    add_time_scale_argument(p, why=" (the record in real time; the paper's reading is "
                                   "0.5, see docs/REPRODUCTION.md)")
    p.add_argument("--peak-step", type=float, default=None, metavar="PEAK_STEP",
                   help="take the peaks and the SRI every PEAK_STEP s, which must divide "
                        "--dt: the structure between samples under the held command and "
                        "the record interpolated linearly (zoh only; e.g. 0.001, the "
                        "communication step of 'hpamd cosim'); default: at the samples, every --dt")
    p.add_argument("--history", metavar="CSV", default=None,
                   help="also write the time histories to this CSV file")
    add_loop_arguments(p, simulate=True)
    add_substeps_argument(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_simulate)


def history_csv(resp, uncontrolled) -> str:
    """Time histories of a response and the uncontrolled structure as CSV text.

    Parameters
    ----------
    resp : ResponseHistory
        The controlled response.
    uncontrolled : ResponseHistory
        The uncontrolled structure's response under the same record.

    Returns
    -------
    str
        CSV, SI units named in the column names.
    """
    cols = {
        "time_s": resp.time,
        "ground_acceleration_m_s2": resp.ground_accel,
        "roof_absolute_acceleration_m_s2": resp.roof_abs_accel,
        "roof_displacement_m": resp.roof_displacement,
        "amd_stroke_m": resp.amd_stroke,
        "actuator_stroke_m": resp.actuator_stroke,
        "actuator_force_n": resp.force,
        "hydraulic_power_w": resp.power,
        "uncontrolled_roof_absolute_acceleration_m_s2": uncontrolled.roof_abs_accel,
        "uncontrolled_roof_displacement_m": uncontrolled.roof_displacement,
    }
    for i, name in enumerate(resp.model.state_names):
        cols[name] = resp.state_history[:, i]
    data = np.column_stack(list(cols.values()))
    lines = [",".join(cols)] + [",".join(f"{v:.10g}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


def _cell(value) -> str:
    return f"{value:12.5g}" if value is not None else f"{'-':>12s}"


def _checked_record(args: argparse.Namespace):
    """Parse: the record of the options, refused before any work if it cannot be used."""
    time_scale = time_scale_from_args(args)
    if args.history:  # refused before any work
        check_parent_exists(args.history, "--history")
        check_replaceable_file(args.history, "--history")
    try:
        record = load_record(args.record, units=args.units, time_scale=time_scale)
    except ValueError as exc:
        raise CLIError(f"--record {args.record}: {exc}") from None
    # The work limit before the design: the record's length at the controller's Δt.
    if check_samples(f"--dt {args.dt!r} on record {record.name!r}", record.duration,
                     args.dt) < 2:
        raise CLIError(f"--dt {args.dt!r}: longer than the record {record.name!r} "
                       f"({record.duration:g} s)")
    if args.peak_step is not None:  # the peak grid's samples, before the design too
        check_samples(f"--peak-step {args.peak_step!r} on record {record.name!r}",
                      record.duration, args.peak_step)
    return record


def _simulate(args: argparse.Namespace) -> int:
    # Deferred: the models load to run a command, not to parse its options.
    # Histories, not python-control's TimeResponseData: none is handed out.
    from ..intersample import peak_substeps

    record = _checked_record(args)
    design = design_from_args(args)
    setup = loop_from_args(args, design)
    if args.peak_step is not None:
        if args.evaluation != "zoh":
            raise CLIError("--peak-step needs --evaluation zoh (a held command)")
        try:
            peak_substeps(design.dt, args.peak_step)
        except ValueError as exc:
            raise CLIError(f"--peak-step: {exc}") from None
    if args.pga is not None:
        try:
            record = scale_to_pga(record, args.pga)
        except ValueError as exc:
            raise CLIError(f"--pga {args.pga!r}: {exc}") from None
    resp, bare, metrics, saturation, run = _responses(args, design, setup, record)
    peak_grid = design.dt if args.peak_step is None else args.peak_step
    scaled_by = ", ".join(f"{flag} {value!r}" for flag, value in
                          (("--pga", args.pga), ("--noise", args.noise)) if value is not None)
    check_finite_result(f"the response to {record.name!r}"
                        + (f" with {scaled_by}" if scaled_by else ""), metrics)
    if args.history:
        atomic_write_text(args.history, history_csv(resp, bare))
        record_owned(Path(args.history).parent, [Path(args.history).name])
    doc = {
        "alpha": single_amd(design.model, "alpha"),
        "mass_kg": single_amd(design.model, "mass"),
        "coupling": single_amd(design.model, "coupling"),
        "feedback": design.feedback,
        "r_si": design.r,
        "r_paper": r_si_to_paper(design.r),
        "dt": design.dt,
        "evaluation": args.evaluation,
        **loop_json(setup),
        **building_json(args, design.model),
        "limits": None if setup.limits is None else setup.limits.as_dict(),
        "noise_rms_m_s": args.noise,
        "saturation": saturation,
        "record": {"name": record.name, "dt": record.dt, "n_samples": record.n_samples,
                   "pga_g": record.pga / STANDARD_GRAVITY, "time_scale": record.time_scale,
                   "steps": resp.state_history.shape[0]},
        # Peaks at the controller's samples, or every --peak-step (``hpamd cosim``: every step).
        "peak_step": peak_grid,
        **({} if run is None else run.json),
        **metrics,
    }
    if args.json:
        print_json(doc)
        return 0
    _print_text(args, doc, design, setup, record, resp, run)
    return 0


def _responses(args: argparse.Namespace, design, setup, record) -> tuple:
    """Compute: ``(response, uncontrolled, metrics, saturation counts, hysteretic run)``."""
    from ..perturb import sensor_noise
    from ..response import prepare_record, response_metrics, simulate_history
    from ..saturation import limited_histories

    hysteresis = structure_hysteresis(args)  # None: a linear building
    limited = (setup.law is not None or setup.limits is not None
               or args.noise is not None)
    saturation = run = None
    # The sensor noise of the controller's samples, one draw for either engine.
    noise = None if args.noise is None else sensor_noise(
        prepare_record(record, design.dt).n_samples, args.noise, len(design.outputs),
        0 if args.seed is None else args.seed)
    if hysteresis is not None:
        run = hysteretic_run(args, setup, record, hysteresis, noise)
        resp, bare, metrics = run.response, run.uncontrolled, run.metrics
        if setup.limits is not None:
            saturation = saturation_metrics(resp)
    elif limited:
        if args.evaluation != "zoh":
            raise ValueError("--delay, --design delay-aware, --limits, --force-limit and "
                             "--noise need --evaluation zoh (sampled data)")
        resp = limited_histories([setup.evaluated], record, setup.limits, [setup.law],
                                 noise=noise)[0]
        if setup.limits is not None:
            saturation = saturation_metrics(resp)
    else:
        resp = simulate_history(setup.evaluated, record, args.evaluation)
    if run is None:
        bare = simulate_history(None, resp.record, args.evaluation, model=setup.bare_model,
                                dt=design.dt)
        try:
            metrics = response_metrics(resp, bare, peak_step=args.peak_step)
        except ValueError as exc:  # end stops between samples are not modelled
            raise CLIError(f"--peak-step: {exc}") from None
    return resp, bare, metrics, saturation, run


def _print_text(args: argparse.Namespace, doc: dict, design, setup, record, resp,
                run=None) -> None:
    """The text output of ``hpamd simulate``: what was applied, the table of metrics, and
    a hysteretic building's yielding (``run``, None for a linear one)."""
    metrics, peak_grid = doc, doc["peak_step"]
    print(f"{design.model!r}, R = {doc['r_paper']:.4g} (paper) = {design.r:.4g} (SI), "
          f"Δt = {design.dt:g} s, {design.feedback} feedback, evaluation {args.evaluation}")
    print(f"record: {record.name}, PGA {doc['record']['pga_g']:.4f} g, time scale "
          f"{record.time_scale:g}, {resp.state_history.shape[0]} steps")
    print(applied_text(setup, record.time_scale, args.noise))
    if args.peak_step is None:
        print(f"peaks taken at the controller's samples, every Δt = {design.dt:g} s")
    else:
        print(f"peaks taken every {peak_grid:g} s (--peak-step; Δt = {design.dt:g} s)")
    print()
    print(f" {'':42s} {'controlled':>12s} {'uncontrolled':>12s} {'reduction':>10s}")
    k = design.model.n_amds  # several AMDs: each AMD's rows, its keys suffixed
    rows = [(key, _LABELS[key]) for key in METRIC_KEYS if key not in AMD_KEYS] + [
        (amd_metric_key(key, j, k), _LABELS[key] + (f" #{j}" if k > 1 else ""))
        for j in range(1, k + 1) for key in AMD_KEYS]
    for key, label in rows:
        # (.get: the reductions of several AMDs' keys are absent, those keys have none)
        c, u, r = (metrics[part].get(key) for part in ("controlled", "uncontrolled",
                                                       "reduction"))
        red = f"{100 * r:9.1f}%" if r is not None else f"{'-':>10s}"
        print(f" {label:42s} {_cell(c)} {_cell(u)} {red}")
    drifts = metrics["controlled"]["drift_peaks_m"]
    bare_d = metrics["uncontrolled"]["drift_peaks_m"]
    print(f" peak drifts, storey 1..{len(drifts)} (mm): "
          + ", ".join(f"{1e3 * d:.2f}" for d in drifts)
          + "  (uncontrolled " + ", ".join(f"{1e3 * d:.2f}" for d in bare_d) + ")")
    for line in [] if run is None else hysteretic_lines(run):
        print(line)
