"""The whole-system commands: ``fmu build --ssp``, ``cosim --ssp`` and ``fmu crosscheck``.

Parsing and messages only; the work is in :mod:`hpamd_fmu.ssp_build`,
:mod:`hpamd_fmu.hosts.ssp_master` and :mod:`hpamd_fmu.crosscheck`.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from control_design.actuator import ActuatorLimits
from control_design.cli.common import (
    CLIError,
    add_cosim_loop_arguments,
    add_design_arguments,
    add_structure_arguments,
    add_time_scale_argument,
    design_from_args,
    print_json,
    time_scale_from_args,
)
from control_design.cli.hysteretic import structure_hysteresis
from control_design.progress import note as progress_note
from control_design.records import load_record, resample, scale_to_pga

from .hosts import CosimError
from .hosts._common import cosim_metrics
from .hosts.ssp_master import SSP_HOSTS, run_ssp, ssp_roles
from .hysteretic_reference import hysteretic_comparison

__all__ = ["add_record_arguments", "add_cosim_ssp_argument", "register_crosscheck",
           "cosim_ssp", "load_ground", "write_build_ssp", "crosscheck", "print_peaks"]


def add_record_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ground motion's options of ``fmu build --ssp`` and ``fmu crosscheck``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser (``--record``, ``--units``, ``--pga`` in g,
        ``--time-scale``).
    """
    g = p.add_argument_group("ground motion")
    g.add_argument("--record", default="elcentro",
                   help="'elcentro' (bundled, default) or the path of an .AT2 or two-column "
                        "file: the record the ground-motion FMU plays")
    g.add_argument("--units", default=None, metavar="UNITS",
                   help="acceleration units of a record file: g, m/s2, cm/s2 (= gal); "
                        "default: from its header")
    g.add_argument("--pga", type=float, default=None, metavar="G",
                   help="scale the record to this peak ground acceleration (in g)")
    add_time_scale_argument(g, why=" (the record in real time)")


def load_ground(args, step: float):
    """The record of :func:`add_record_arguments`'s options and its samples, as ``hpamd cosim``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    step : float
        The communication step (s).

    Returns
    -------
    record : GroundMotion
        Loaded, time-scaled and scaled as asked.
    accel : ndarray
        ``w_j`` (m/s²) on the grid ``t_j = j·step``.

    Raises
    ------
    CLIError
        Naming ``--record`` for a file that cannot be read.
    """
    try:
        record = load_record(args.record, units=args.units,
                             time_scale=time_scale_from_args(args))
        if args.pga is not None:
            record = scale_to_pga(record, args.pga)
        return record, resample(record, step).accel
    except (OSError, ValueError) as exc:
        raise CLIError(f"--record {args.record}: {exc}") from None


def add_cosim_ssp_argument(c: argparse.ArgumentParser) -> None:
    """Add ``hpamd cosim --ssp FILE``.

    Parameters
    ----------
    c : argparse.ArgumentParser
        The ``cosim`` parser.
    """
    c.add_argument("--ssp", default=None, metavar="FILE",
                   help="run the SSP package FILE (from 'hpamd fmu build --ssp') as it is: "
                        "its FMUs, connections, parameters, step and stop time; with "
                        "--host fmpy, ecos or libcosim; the design options say which "
                        "design it must hold")


def _package_values(system, design) -> dict:
    """The controller's parameters of the package, checked against ``design``'s gains."""
    roles = ssp_roles(system)
    comp = system.component(roles.controller)
    values = {v.name: float(v.start) for v in comp.model_description.modelVariables
              if v.causality == "parameter" and v.type in ("Real", "Float64")}
    values.update(comp.parameters)
    gains = [n for n in values if n.startswith("gain_")]
    have = np.array([values[n] for n in gains])
    if have.shape != design.gain.ravel().shape or not np.array_equal(have, design.gain.ravel()):
        raise CLIError(f"{system.path} holds another design (gains {have.tolist()}, the "
                       f"options give {design.gain.ravel().tolist()}); give the options it "
                       "was built with")
    return values


def cosim_ssp(args: argparse.Namespace) -> int:
    """``hpamd cosim --ssp FILE``: run the package, compare with the multirate model (or,
    for a structure file with ``[hysteresis]``, the toolbox's hysteretic response).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (0).
    """
    from control_design.multirate import multirate_loop, response_outputs, simulate_multirate

    from .ssp import SSPError
    from .ssp_read import read_ssp

    if args.host not in SSP_HOSTS:
        raise CLIError(f"--ssp runs in --host {', '.join(SSP_HOSTS)}; not {args.host}")
    if args.fmus is not None:
        raise CLIError("give --ssp or --fmus, not both")
    design = design_from_args(args)
    try:
        with tempfile.TemporaryDirectory(prefix="hpamd_cosim_ssp_") as tmp:
            system = read_ssp(args.ssp, tmp)
            values = _package_values(system, design)
        progress_note(f"cosim: running {args.ssp} in {args.host}", not args.quiet)
        result = run_ssp(args.host, args.ssp, duration=args.duration)
    except (SSPError, CosimError) as exc:
        raise CLIError(str(exc)) from None
    except ValueError as exc:
        raise CLIError(f"--ssp {args.ssp}: {exc}") from None
    k = design.model.n_amds
    limits = [values.get(n, math.inf) for n in
              (["force_limit"] if k == 1 else [f"force_limit_{j}" for j in range(1, k + 1)])]
    command = [values[n] for n in values if n.startswith("command_gain_")]
    structure = system.component(ssp_roles(system).structure).parameters
    stops = bool(structure.get("end_stops", False))
    hysteresis = structure_hysteresis(args)
    extra, label = {}, "multirate model"
    if hysteresis is None:
        loop = multirate_loop(design, system.step, values["delay"], "jacobi",
                              limits[0] if k == 1 else limits, command_gains=command,
                              stroke_limit=structure.get("stroke_limit", math.inf) if stops
                              else math.inf)
        # The model runs under the ground acceleration the package played.
        ref = simulate_multirate(loop, result.info["ground"])
        reference = cosim_metrics(response_outputs(design, ref), ref.force, k)
        ours = result.metrics
    else:  # the toolbox's hysteretic response at the samples, under the package's ground
        bounded = [ActuatorLimits(force_n=f) for f in limits] if any(
            math.isfinite(f) for f in limits) else None
        try:
            reference, ours, extra = hysteretic_comparison(
                design, hysteresis, result, result.info["ground"], system.step,
                values["delay"], "jacobi", "delay-aware" if any(command) else "paper", bounded)
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        label = "hysteretic model"
    rel = {key: abs(ours[key] - v) / abs(v) if v else abs(ours[key])
           for key, v in reference.items()}
    doc = {"host": args.host, "ssp": str(args.ssp), "ssp_version": system.version,
           "fmi_version": 3 if system.version == "2.0" else 2, "scheme": "jacobi",
           "components": [c.name for c in system.components],
           "duration_s": float(len(result.info["ground"]) * system.step),
           "step": system.step, "dt": design.dt, "delay": values["delay"],
           "peak_step": system.step, **result.metrics, "multirate_model": reference,
           "relative_difference": rel, **extra, "us_per_step": result.info.get("us_per_step")}
    if args.json:
        print_json(doc)
        return 0
    print(f"{args.host} ({args.ssp}, SSP {system.version}: {', '.join(doc['components'])}), "
          f"{doc['duration_s']:g} s, step = {system.step:g} s, Δt = {design.dt:g} s, "
          f"τ = {values['delay']:g} s")
    if hysteresis is None:
        print_peaks(result.metrics, reference, rel, system.step)
    else:
        print_peaks(ours, reference, rel, design.dt, label, at="at the samples")
        print(f"  the histories at the samples equal the toolbox's hysteretic response to "
              f"{extra['hysteretic_model_agreement_max']:.2g} of their peaks")
    return 0


def print_peaks(metrics: dict, reference: dict, rel: dict, step: float,
                label: str = "multirate model", at: str = "at every communication step"
                ) -> None:
    """Print a co-simulation's peaks beside the reference model's, one line each.

    Parameters
    ----------
    metrics : dict
        Metric key -> the co-simulation's peak (SI units).
    reference : dict
        Keys -> the reference model's peak (a key it lacks is printed alone).
    rel : dict
        The same keys -> their relative difference.
    step : float
        The step the peaks were taken at (s).
    label : str
        The reference model's name.
    at : str
        Where the peaks were taken, for the heading.
    """
    print(f"peaks taken {at}, every {step:g} s")
    width = max(map(len, metrics), default=0)
    for key, v in metrics.items():
        if key not in reference:
            print(f"  {key:{width}s} {v:14.6g}")
            continue
        print(f"  {key:{width}s} {v:14.6g}   ({label} {reference[key]:.6g}, "
              f"rel. diff {rel[key]:.2g})")


def register_crosscheck(fsub) -> None:
    """Register ``hpamd fmu crosscheck --out DIR``.

    Parameters
    ----------
    fsub : argparse._SubParsersAction
        The ``hpamd fmu`` subcommands.
    """
    x = fsub.add_parser("crosscheck", help="the FMI cross-check layout of the FMUs (FMI 2.0 "
                        "and 3.0; submits nothing)",
                        epilog="Writes DIR/fmus/<2.0|3.0>/cs/<platform>/hpamd/<version>/"
                               "<Model>/ for the controller, the structure and the ground "
                               "motion, each with its reference from the toolbox's loop "
                               "model, ready for a pull request to the cross-check "
                               "repository; validated with fmpy.cross_check.")
    add_design_arguments(x)
    add_structure_arguments(x, centring=False)
    add_cosim_loop_arguments(x)
    add_record_arguments(x)
    x.add_argument("--out", required=True,
                   help="the vendor folder to write (replaced as a whole; only a folder "
                        "hpamd wrote)")
    x.add_argument("--json", action="store_true", help="print JSON")
    x.set_defaults(func=crosscheck)


def crosscheck(args: argparse.Namespace) -> int:
    """Build both FMI versions' FMUs, compute the references, write and validate the layout.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0, or 1 if fmpy's cross-check validation found problems.
    """
    from control_design.multirate import multirate_loop, simulate_multirate

    from .build import BuildError, build_fmus
    from .crosscheck import STOP_TIME, crosscheck_problems, loop_models, write_crosscheck
    from .ground_motion import build_ground_motion_fmu
    from .model_description import toolbox_version

    design = design_from_args(args)
    record, accel = load_ground(args, args.step)
    n = round(STOP_TIME / args.step)
    if accel.size < n + 1:
        raise CLIError(f"--record {args.record}: shorter than the {STOP_TIME:g} s the "
                       "cross-check runs")
    ground = accel[:n]
    loop = multirate_loop(design, args.step, args.delay)
    response = simulate_multirate(loop, ground)
    sets = {}
    with tempfile.TemporaryDirectory(prefix="hpamd_crosscheck_") as tmp:
        for fmi_version in (2, 3):
            try:
                built = build_fmus(design, Path(tmp) / f"fmi{fmi_version}", delay=args.delay,
                                   step=args.step, fmi_version=fmi_version,
                                   stop_time=record.duration)
                ground_fmu = build_ground_motion_fmu(Path(tmp) / f"fmi{fmi_version}", accel,
                                                     step=args.step, stop_time=record.duration,
                                                     fmi_version=fmi_version)
            except BuildError as exc:
                raise CLIError(str(exc)) from None
            for note in built.notes:
                print(f"hpamd: note: {note}", file=sys.stderr)
            sets[fmi_version] = loop_models(design, built, response, ground, ground_fmu,
                                            accel[:n + 1])
        folders = write_crosscheck(args.out, sets, step=args.step, version=toolbox_version())
    problems = crosscheck_problems(args.out)
    doc = {"out": str(args.out), "record": record.name, "stop_time": STOP_TIME,
           "step": args.step, "models": [str(f) for f in folders], "problems": problems}
    if args.json:
        print_json(doc)
    else:
        print(f"wrote {len(folders)} model folders under {args.out}/fmus ({record.name}, "
              f"0 .. {STOP_TIME:g} s, step {args.step:g} s); fmpy.cross_check: "
              f"{len(problems)} problems")
        for problem in problems:
            print(f"  {problem}")
    return 1 if problems else 0


def ssp_name(args) -> Path:
    """``fmu build --ssp FILE``: a plain ``.ssp`` file name, written inside ``--out``."""
    name = Path(args.ssp)
    if name.name != args.ssp or name.suffix != ".ssp":
        raise CLIError(f"--ssp: {args.ssp!r} is not a plain file name ending in .ssp "
                       f"(the package is written inside --out)")
    return name


def write_build_ssp(args, built, record, samples) -> Path:
    """``fmu build --ssp``: the ground-motion FMU beside the pair, then ``OUT/HPAMD.ssp``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    built : BuiltFMUs
        The pair (:func:`hpamd_fmu.build.build_fmus`).
    record : GroundMotion
        The record the ground-motion FMU plays.
    samples : ndarray
        Its ``w_j`` (m/s²) on the build's grid.

    Returns
    -------
    Path
        The package written.
    """
    from .build import BuildError
    from .ground_motion import build_ground_motion_fmu
    from .ssp_build import write_hpamd_ssp

    out = Path(args.out)
    name = ssp_name(args)
    try:
        ground = build_ground_motion_fmu(out, samples, step=args.step,
                                         stop_time=record.duration,
                                         fmi_version=built.fmi_version)
    except BuildError as exc:
        raise CLIError(str(exc)) from None
    return write_hpamd_ssp(out / name, built, stop_time=record.duration, ground_fmu=ground,
                           description=f"HP-AMD controlled building under {record.name}")
