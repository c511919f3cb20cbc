"""Subcommands ``hpamd fmu build`` and ``hpamd cosim``: parsing and messages only."""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_design.cli.common import (
    CLIError,
    add_cosim_loop_arguments,
    add_design_arguments,
    add_structure_arguments,
    add_time_scale_argument,
    building_json,
    check_model_size,
    design_from_args,
    print_json,
    time_scale_from_args,
)
from control_design.cli.hysteretic import structure_hysteresis
from control_design.cli.loop import add_loop_arguments, loop_from_args, loop_json, single_amd
from control_design.constants import ACTUATOR_CAPACITY_N, ACTUATOR_DYNAMIC_STROKE_M
from control_design.files import MANIFEST_NAME, check_can_create
from control_design.progress import note as progress_note
from control_design.records import load_record, resample

from .cli_found_fmus import check_found_fmus
from .cli_system import (
    add_cosim_ssp_argument,
    add_record_arguments,
    cosim_ssp,
    load_ground,
    print_peaks,
    register_crosscheck,
    ssp_name,
    write_build_ssp,
)
from .hosts import HOST_SCHEMES, CosimError, host_unavailable, run_host
from .hosts._common import cosim_metrics
from .hysteretic_reference import hysteretic_comparison
from .native import host_platform
from .opensees_cli import cosim_opensees

__all__ = ["register"]


def register(sub) -> None:
    """Add ``hpamd fmu`` (``build``, ``crosscheck``) and ``hpamd cosim`` to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd`` (``ArgumentParser.add_subparsers()``).
    """
    p = sub.add_parser("fmu", help="FMUs of the controller and the structure")
    fsub = p.add_subparsers(dest="fmu_command", required=True)
    b = fsub.add_parser("build", help="build HPAMDController.fmu and HPAMDStructure.fmu "
                        "with a design's gains as start values",
                        epilog="The limits are start values of the FMUs: without --limits "
                               "or --force-limit the controller's force_limit is inf (no "
                               "saturation), as in 'hpamd simulate'.  For the actuator's "
                               "1.5 t saturation without end stops, the FMUs of "
                               "fmus/README.md, give --force-limit 14709.975; for the end "
                               "stops too, --limits mts244.")
    add_design_arguments(b)
    add_structure_arguments(b)
    _add_fmu_arguments(b, found=False)
    add_record_arguments(b)
    b.add_argument("--ssp", nargs="?", const="HPAMD.ssp", default=None, metavar="FILE",
                   help="also write OUT/FILE (a plain file name; HPAMD.ssp when --ssp is "
                        "given alone): the ground motion, structure and controller FMUs "
                        "as one SSP package (SSP 1.0; 2.0 with --fmi-version 3) that SSP "
                        "tools run as it is")
    b.add_argument("--out", default="fmus",
                   help="output folder (default fmus); other files in it are left alone")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.set_defaults(func=_build)
    register_crosscheck(fsub)

    c = sub.add_parser("cosim", help="co-simulate both FMUs under a ground motion")
    add_design_arguments(c)
    add_structure_arguments(c)
    _add_fmu_arguments(c)
    c.add_argument("--host", choices=("fmpy", "container", "libcosim", "ecos"),
                   default="fmpy",
                   help="fmpy: the project's master (default); container: Renault's "
                        "fmucontainer run by fmpy; libcosim: libcosimpy; ecos: ecospy "
                        "(native C++, from an SSP file; native FMUs)")
    c.add_argument("--record", default="elcentro",
                   help="'elcentro' (bundled) or the path of an .AT2 or two-column file")
    c.add_argument("--units", default=None, metavar="UNITS",
                   help="acceleration units of a record file: g, m/s2, cm/s2 (= gal); "
                        "default: from its header")
    add_time_scale_argument(c, why=" (the record in real time)")
    c.add_argument("--duration", type=float, default=None,
                   help="simulate only the first DURATION seconds of the record")
    c.add_argument("--fmus", default=None, metavar="DIR",
                   help="use the FMUs built in DIR instead of building them for the design")
    add_cosim_ssp_argument(c)
    c.add_argument("--quiet", action="store_true", help="no progress output")
    c.add_argument("--opensees", default=None, metavar="MODEL.py",
                   help="the structure is the openseespy model that MODEL.py's build(ops) "
                        "builds, the controller FMU in the loop (docs/HYSTERESIS.md); "
                        "--structure then gives the gain design its building")
    c.add_argument("--opensees-substeps", type=int, default=2, metavar="N",
                   help="with --opensees: Newmark steps per communication step")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.set_defaults(func=_cosim)


def _add_fmu_arguments(p: argparse.ArgumentParser, found: bool = True) -> None:
    """The FMU options of ``fmu build`` and ``cosim`` (``found``: cosim's ``--fmus``)."""
    add_cosim_loop_arguments(p)
    kind_found = "; with --fmus, the kind of the FMUs found" if found else ""
    version_found = "; with --fmus, the version of the FMUs found" if found else ""
    p.add_argument("--kind", choices=("native", "python"), default=None,
                   help=f"native: C FMUs that run in any FMI tool (default{kind_found}); "
                        "python: pythonfmu FMUs, which need Python in the host")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=None,
                   help=f"FMI 2.0 (default{version_found}) or 3.0 (--kind python with 3: "
                        "the pythonfmu3 controller and the native structure)")
    add_loop_arguments(p, delay=False, fmu=True)


@dataclass
class _FMUSetup:
    """What the delay-aware law and limit options mean for a pair of FMUs."""

    loop: object  # control_design.cli.loop.LoopSetup
    command_gains: tuple
    force_limit: float
    end_stops: bool
    stroke_limit: float


def _fmu_setup(args, design) -> _FMUSetup:
    from control_design.multirate import cosim_law

    if getattr(args, "opensees", None) is None and structure_hysteresis(args) is not None:
        python = args.kind == "python" and args.fmi_version != 3  # FMI 3.0's is native
        why = ("the structure with yielding storeys is a native FMU only (the pythonfmu "
               "structure is linear); leave out --kind python" if python else "whose FMU "
               "models the force limit only; give --force-limit, not --limits mts244"
               if args.limits == "mts244" else None)
        if why:
            raise CLIError(f"--structure {args.structure}: has [hysteresis], {why}")
    setup = loop_from_args(args, design)
    # The delay-aware law of a co-simulation is made for its effective delay.
    law = cosim_law(design, args.step, args.delay, args.scheme, args.law)
    setup.law = law
    force = args.force_limit
    if force is None:
        force = ACTUATOR_CAPACITY_N if args.limits == "mts244" else math.inf
    # One force: d numbers; several: d blocks k x k (the build's and the model's form).
    blocks = [np.asarray(b, dtype=float) for b in law.command_gains]
    command_gains = (tuple(blocks) if design.model.n_amds > 1
                     else tuple(float(b) for b in blocks))
    return _FMUSetup(loop=setup, command_gains=command_gains,
                     force_limit=float(force), end_stops=args.limits == "mts244",
                     stroke_limit=ACTUATOR_DYNAMIC_STROKE_M)


def _build_for(args, design, out, fs: _FMUSetup, platforms=None, stop_time=None):
    from .build import BuildError, build_fmus

    hysteresis = None if getattr(args, "opensees", None) else structure_hysteresis(args)
    try:
        built = build_fmus(design, out, delay=args.delay, step=args.step,
                           force_limit=fs.force_limit, command_gains=fs.command_gains,
                           end_stops=fs.end_stops, stroke_limit=fs.stroke_limit,
                           structure_model=fs.loop.evaluated.model, kind=args.kind or "native",
                           platforms=platforms, fmi_version=args.fmi_version or 2,
                           stop_time=stop_time, hysteresis=hysteresis)
    except BuildError as exc:
        raise CLIError(str(exc)) from None
    for note in built.notes:
        print(f"hpamd: note: {note}", file=sys.stderr)
    return built


def _check_fmu_size(args) -> None:
    """The FMUs' fixed maxima, before the design (which would take long for a tall building)."""
    from .interface import MAX_AMDS, MAX_DOF

    check_model_size(args, MAX_DOF, MAX_AMDS, "the FMUs' C core: HPAMD_MAX_DOF and "
                     "HPAMD_MAX_AMDS in hpamd_fmu/c/hpamd_core.h")


def _build(args: argparse.Namespace) -> int:
    from .ground_motion import GROUND_MODEL

    check_can_create(args.out, "--out")
    if args.ssp is not None:
        ssp_name(args)
    _check_fmu_size(args)
    design = design_from_args(args)
    fs = _fmu_setup(args, design)
    record, samples = load_ground(args, args.step)
    built = _build_for(args, design, args.out, fs, stop_time=record.duration)
    package = write_build_ssp(args, built, record, samples) if args.ssp is not None else None
    doc = {"controller": str(built.controller), "structure": str(built.structure),
           "kind": built.kind, "fmi_version": built.fmi_version, "gain": list(built.gain),
           "sensors": list(built.sensors),
           "dt": built.dt,
           "delay": built.delay, "step": built.step,
           # JSON has no inf: null is "no force limit".
           "force_limit": built.force_limit if math.isfinite(built.force_limit) else None,
           # One AMD: its values; several: null (each AMD's are in "amds").
           "alpha": single_amd(design.model, "alpha"), "mass": single_amd(design.model, "mass"),
           "coupling": single_amd(design.model, "coupling"),
           **building_json(args, design.model), **loop_json(fs.loop),
           "end_stops": built.end_stops, "stroke_limit": built.stroke_limit,
           # "structure" is the structure file, as in every command; the FMUs by role:
           "structure_fmu": str(built.structure),
           "record": record.name, "stop_time": record.duration,
           "ssp": None if package is None else str(package),
           "files": {"controller_fmu": str(built.controller),
                     "structure_fmu": str(built.structure),
                     **({} if package is None else {
                         "ground_motion_fmu": str(Path(args.out) / f"{GROUND_MODEL}.fmu"),
                         "ssp_package": str(package)}),
                     "manifest": str(Path(built.controller).parent / MANIFEST_NAME)}}
    if args.json:
        print_json(doc)
    else:
        print(f"wrote {built.controller} and {built.structure} ({built.kind}), "
              f"FMI {built.fmi_version}.0\n"
              f"gain G = [{', '.join(f'{g:.6g}' for g in built.gain)}] on "
              f"{', '.join(built.sensors)}, "
              f"Δt = {built.dt:g} s, τ = {built.delay:g} s, "
              f"step = {built.step:g} s, limit {built.force_limit:g} N")
        if package is not None:
            print(f"wrote {package}: the ground motion ({record.name}, {record.duration:g} s), "
                  f"structure and controller for SSP tools")
    return 0


def _warn_if_unstable(design, args, command_gains=()) -> dict:
    from control_design.multirate import multirate_modes

    from .stability import stability_table, warning_text

    modal = multirate_modes(design, args.step, args.delay, args.scheme,
                            command_gains=command_gains)
    if not modal.stable:
        # The controller FMU's own warning (its table, its words).
        rows = stability_table(design, args.delay, args.step, command_gains)
        text = warning_text(rows, args.step, args.delay, design.dt, args.scheme, model=None)
        if text is None:  # a step outside the table
            text = (f"the co-simulated loop is unstable with the communication step "
                    f"h = {args.step:g} s: spectral radius {modal.spectral_radius:.6g} per "
                    f"dt = {design.dt:g} s; the response will grow")
        print(f"hpamd: warning: {text}", file=sys.stderr)
    return {"stable": modal.stable, "spectral_radius": modal.spectral_radius,
            "effective_delay": modal.info["effective_delay"]}


def _controller_values(design, delay: float, fs: _FMUSetup) -> dict:
    """The controller's parameters for the design, by the names of its FMU interface."""
    from .build import design_sensors
    from .interface import fmu_interface

    ci = fmu_interface(design.model, design_sensors(design)).controller
    values = {"delay": delay, "dt": design.dt}
    values.update(zip((n for row in ci.gains for n in row), map(float, design.gain.ravel()),
                      strict=True))
    values.update({name: fs.force_limit for name in ci.force_limits})
    commands = [n for d in ci.command_gains for row in d for n in row]
    values.update({name: 0.0 for name in commands})
    values.update(zip(commands, map(float, np.ravel(fs.command_gains)), strict=False))
    return values


def _cosim(args: argparse.Namespace) -> int:
    if args.opensees is not None:  # a user's OpenSees model, or a package, as the system
        if args.ssp is not None:
            raise CLIError("give --opensees or --ssp, not both")
        return cosim_opensees(args, _fmu_setup, _build_for, _controller_values)
    if args.ssp is not None:  # the package's own FMUs, step and stop time
        return cosim_ssp(args)
    design, fs, record, ground = _cosim_inputs(args)
    doc, result, reference, rel = _cosim_run(args, design, fs, record, ground)
    if args.json:
        print_json(doc)
    else:
        _print_cosim(args, doc, design, record, result, reference, rel)
    return 0


def _cosim_inputs(args: argparse.Namespace) -> tuple:
    """Parse: ``(design, FMU setup, record, ground)`` of ``hpamd cosim``'s options, checked."""
    time_scale = time_scale_from_args(args)
    if args.scheme not in HOST_SCHEMES[args.host]:
        raise CLIError(f"--host {args.host} supports --scheme "
                       f"{' or '.join(HOST_SCHEMES[args.host])}")
    reason = host_unavailable(args.host)
    if reason:
        raise CLIError(f"host {args.host} cannot run here: {reason}")
    _check_fmu_size(args)
    design = design_from_args(args)
    fs = _fmu_setup(args, design)
    record = load_record(args.record, units=args.units, time_scale=time_scale)
    ground = resample(record, args.step).accel[:-1]
    if args.duration is not None:
        if not args.duration > 0:
            raise CLIError(f"--duration must be positive, got {args.duration:g}")
        ground = ground[:max(1, round(args.duration / args.step))]
    return design, fs, record, ground


def _cosim_fmus(args: argparse.Namespace, design, fs, tmp: str) -> tuple[Path, Path]:
    """The controller and structure FMUs: built here for this machine, or ``--fmus`` checked."""
    if args.fmus is None:
        # Only this machine's binary is needed to run here.
        host = host_platform(args.fmi_version or 2)
        progress_note("cosim: building the FMUs for this machine", not args.quiet)
        built = _build_for(args, design, tmp, fs, None if host is None else [host])
        return built.controller, built.structure
    ctrl = Path(args.fmus) / "HPAMDController.fmu"
    struct = Path(args.fmus) / "HPAMDStructure.fmu"
    for path in (ctrl, struct):
        if not path.is_file():
            raise CLIError(f"{path} not found (build it with 'hpamd fmu build "
                           f"--out {args.fmus}')")
    args.fmi_version, args.kind = check_found_fmus(ctrl, struct, design, args,
                                                   fs.end_stops, fs.stroke_limit)
    return ctrl, struct


def _cosim_run(args: argparse.Namespace, design, fs, record, ground) -> tuple:
    """Compute: the host's co-simulation and the multirate model's; ``(doc, result, ref, rel)``."""
    from control_design.multirate import multirate_loop, response_outputs, simulate_multirate

    plant = fs.loop.evaluated  # the nominal gains on the (perturbed) frame
    loop_info = _warn_if_unstable(plant, args, fs.command_gains)
    # The design's gains are set as parameters, so that FMUs built earlier
    # (--fmus) run the loop that the reference model computes.
    values = _controller_values(design, args.delay, fs)
    with tempfile.TemporaryDirectory(prefix="hpamd_cosim_") as tmp:
        ctrl, struct = _cosim_fmus(args, design, fs, tmp)
        progress_note(f"cosim: running host {args.host} ({ground.size} steps of {args.step:g} s)",
             not args.quiet)
        t0 = time.perf_counter()
        try:
            result = run_host(args.host, ctrl, struct, ground, args.step, args.scheme, values)
        except CosimError as exc:
            raise CLIError(str(exc)) from None
        progress_note(f"cosim: host {args.host} done in {time.perf_counter() - t0:.1f} s; checking "
             f"against the {'hysteretic' if structure_hysteresis(args) else 'multirate'} model",
             not args.quiet)
    hysteresis, extra = structure_hysteresis(args), {}
    if hysteresis is None:
        loop = multirate_loop(plant, args.step, args.delay, args.scheme, fs.force_limit,
                              command_gains=fs.command_gains,
                              stroke_limit=fs.stroke_limit if fs.end_stops else math.inf)
        ref = simulate_multirate(loop, ground)
        reference = cosim_metrics(response_outputs(plant, ref), ref.force, design.model.n_amds)
    else:
        try:
            reference, extra["sample_peaks"], more = hysteretic_comparison(
                plant, hysteresis, result, ground, args.step, args.delay, args.scheme, args.law,
                fs.loop.limits)
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        extra.update(more)
    ours = extra.get("sample_peaks", result.metrics)
    rel = {k: abs(ours[k] - v) / abs(v) if v else abs(ours[k]) for k, v in reference.items()}
    args.kind = args.kind or "native"
    args.fmi_version = args.fmi_version or 2
    doc = {"host": args.host, "kind": args.kind, "fmi_version": args.fmi_version,
           "scheme": args.scheme,
           "record": record.name, "record_time_scale": record.time_scale,
           "duration_s": float(ground.size * args.step), "step": args.step,
           "dt": design.dt, "delay": args.delay, **loop_info,
           "gain": design.gain.ravel().tolist(), "alpha": single_amd(design.model, "alpha"),
           "mass": single_amd(design.model, "mass"), **building_json(args, design.model),
           **loop_json(fs.loop),
           "force_limit": fs.force_limit if math.isfinite(fs.force_limit) else None,
           "end_stops": fs.end_stops,
           # Peaks at every communication step (the key of ``hpamd simulate``).
           "peak_step": args.step, **result.metrics,
           "multirate_model": reference, "relative_difference": rel, **extra,
           "us_per_step": result.info.get("us_per_step")}
    return doc, result, reference, rel


def _print_cosim(args: argparse.Namespace, doc: dict, design, record, result, reference: dict,
                 rel: dict) -> None:
    """Print: ``hpamd cosim``'s text output."""
    print(f"{args.host} ({args.scheme}, {args.kind} FMI {args.fmi_version}.0 FMUs), "
          f"{record.name} (time scale {record.time_scale:g}), {doc['duration_s']:g} s, "
          f"step = {args.step:g} s, Δt = {design.dt:g} s, τ = {args.delay:g} s "
          f"(effective {doc['effective_delay']:g} s)")
    hysteretic = "hysteretic_model_agreement" in doc
    if not hysteretic:
        print_peaks(result.metrics, reference, rel, args.step)
    else:  # the toolbox's response is at the samples: both peaks there
        print_peaks(doc["sample_peaks"], reference, rel, design.dt, "hysteretic model",
                    at="at the samples")
        print(f"  storeys ({doc['hysteresis']['model']}): ductility "
              f"{', '.join(f'{d:.3g}' for d in doc['ductility'])} (storey 1 first); the "
              f"histories at the samples equal the toolbox's hysteretic response to "
              f"{doc['hysteretic_model_agreement_max']:.2g} of their peaks")
    initial = " (at the initial stiffness)" if hysteretic else ""
    print(f"  loop stable: {'yes' if doc['stable'] else 'NO'}, spectral radius "
          f"{doc['spectral_radius']:.6f}{initial}")
