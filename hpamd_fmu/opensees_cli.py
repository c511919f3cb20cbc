"""``hpamd cosim --opensees MODEL.py``: the controller FMU in the loop with a user's OpenSees model.

Parsing and messages only; the coupling is :mod:`hpamd_fmu.opensees_host`.
With a ``--structure`` that has ``[hysteresis]``, the toolbox's own
hysteretic response of that building under the same loop (the co-simulation's
effective delay) is computed too, and the relative differences of the peaks
at the controller's samples are reported.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from control_design.cli.common import (
    CLIError,
    building_json,
    design_from_args,
    print_json,
    time_scale_from_args,
)
from control_design.cli.hysteretic import structure_hysteresis
from control_design.cli.loop import loop_json
from control_design.metrics import history_peaks
from control_design.records import GroundMotion, load_record

from .hosts import CosimError
from .native import host_platform

__all__ = ["cosim_opensees"]


def _peaks(roof_x, roof_a, stroke, force) -> dict:
    return history_peaks(roof_x, roof_a, np.asarray(stroke)[:, 0], np.asarray(force)[:, 0])


def cosim_opensees(args: argparse.Namespace, fmu_setup, build_for, controller_values) -> int:
    """Run ``hpamd cosim --opensees``; the FMU helpers are ``hpamd_fmu.cli``'s.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    fmu_setup : callable
        ``(args, design)`` -> the FMU build's settings.
    build_for : callable
        ``(args, design, folder, setup, platforms)`` -> the built FMUs.
    controller_values : callable
        ``(design, delay, setup)`` -> the controller's parameter values.

    Returns
    -------
    int
        The exit status (0).
    """
    from control_design.multirate import multirate_loop
    from control_design.opensees_model import opensees_unavailable

    from .opensees_host import OpenSeesLoop, model_script

    try:  # the script's own errors first, before OpenSees loads
        model_script(args.opensees)
    except CosimError as exc:
        raise CLIError(str(exc)) from None
    reason = opensees_unavailable()
    if reason:
        raise CLIError(f"--opensees: {reason}")
    if args.scheme != "jacobi":
        raise CLIError("--opensees couples the controller by the Jacobi scheme only")
    if args.opensees_substeps < 1:
        raise CLIError(f"--opensees-substeps must be a positive integer, got "
                       f"{args.opensees_substeps}")
    design = design_from_args(args)
    if design.model.n_amds != 1:
        raise CLIError("--opensees: one AMD (its controller has one output)")
    fs = fmu_setup(args, design)
    record = load_record(args.record, units=args.units, time_scale=time_scale_from_args(args))
    if args.duration is not None:
        if not args.duration > 0:
            raise CLIError(f"--duration must be positive, got {args.duration:g}")
        keep = min(record.n_samples, int(round(args.duration / record.dt)) + 1)
        record = GroundMotion(name=record.name, dt=record.dt, accel=record.accel[:keep],
                              time_scale=record.time_scale)
    values = controller_values(design, args.delay, fs)
    with tempfile.TemporaryDirectory(prefix="hpamd_opensees_") as tmp:
        if args.fmus is None:
            host = host_platform(args.fmi_version or 2)
            built = build_for(args, design, tmp, fs, None if host is None else [host])
            controller = built.controller
        else:
            controller = Path(args.fmus) / "HPAMDController.fmu"
            if not controller.is_file():
                raise CLIError(f"{controller} not found (build it with 'hpamd fmu build "
                               f"--out {args.fmus}')")
        try:
            result = OpenSeesLoop(controller, values, args.opensees, args.step,
                                  args.opensees_substeps).run(record)
        except CosimError as exc:
            raise CLIError(str(exc)) from None
    every = _peaks(result["roof_displacement"], result["roof_absolute_acceleration"],
                   result["amd_stroke"], result["actuator_force"])
    tau = multirate_loop(design, args.step, args.delay, args.scheme).effective_delay
    doc = {"host": "opensees", "model": str(args.opensees), "step": args.step,
           "opensees_substeps": args.opensees_substeps, "dt": design.dt,
           "delay": args.delay, "effective_delay": tau,
           **building_json(args, design.model), **loop_json(fs.loop),
           "peak_step": args.step, **every}
    hysteresis = structure_hysteresis(args)
    if hysteresis is not None:
        doc.update(_against_toolbox(args, design, fs, record, hysteresis, tau, result))
    if args.json:
        print_json(doc)
        return 0
    print(f"OpenSees model {args.opensees} with the controller FMU, {record.name}, step "
          f"{args.step:g} s ({args.opensees_substeps} Newmark steps), Δt = {design.dt:g} s, "
          f"effective delay {tau:g} s")
    for key, value in every.items():
        line = f"  {key:40s} {value:14.6g}"
        if "toolbox_model" in doc:
            line += (f"   (toolbox at the samples {doc['toolbox_model'][key]:.6g}, rel. diff "
                     f"{doc['relative_difference'][key]:.2g})")
        print(line)
    return 0


def _against_toolbox(args, design, fs, record, hysteresis, tau, result) -> dict:
    """The toolbox's hysteretic response of ``--structure`` under the same loop."""
    from control_design.hysteretic_response import simulate_hysteretic
    from control_design.laws import law_for

    law = law_for(design, tau, args.law)
    substeps = max(1, int(round(design.dt / args.step)))
    ours = simulate_hysteretic(fs.loop.evaluated, record, hysteresis, law=law,
                               limits=fs.loop.limits, substeps=substeps)
    every = int(round(design.dt / args.step))
    n = min(ours.time.size, result["time"][::every].size)
    sampled = _peaks(result["roof_displacement"][::every][:n],
                     result["roof_absolute_acceleration"][::every][:n],
                     result["amd_stroke"][::every][:n], result["actuator_force"][::every][:n])
    model = _peaks(ours.roof_displacement[:n], ours.roof_abs_accel[:n],
                   np.reshape(ours.amd_stroke, (ours.time.size, -1))[:n],
                   np.reshape(ours.force, (ours.time.size, -1))[:n])
    return {"toolbox_model": model,
            "relative_difference": {k: abs(sampled[k] - v) / abs(v) if v else abs(sampled[k])
                                    for k, v in model.items()}}
