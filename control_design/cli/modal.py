"""``hpamd modal``: the closed-loop modal table of one design."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from ..constants import DEFAULT_COSIM_DELAY, DEFAULT_EVALUATION, EVALUATIONS

if TYPE_CHECKING:
    from ..gain import GainDesign
from .common import (
    add_cosim_loop_arguments,
    add_design_arguments,
    add_structure_arguments,
    building_json,
    design_from_args,
    print_json,
    warn,
)
from .loop import add_loop_arguments, loop_from_args, loop_json, single_amd

__all__ = ["register", "modal_table_text"]


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("modal", help="closed-loop modal table of one design")
    add_design_arguments(p)
    add_structure_arguments(p)
    p.add_argument("--evaluation", choices=EVALUATIONS + ("cosim",),
                   default=DEFAULT_EVALUATION,
                   help="foh: eq. (20), the paper's idealised law; zoh: sampled "
                        "data (default); continuous: the gain in continuous time; "
                        "cosim: the co-simulated loop (--step, --delay, --scheme)")
    add_cosim_loop_arguments(p, delay=False)  # --delay is add_loop_arguments'
    add_loop_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_modal)


def _modal(args: argparse.Namespace) -> int:
    from ..modes import closed_loop_modes, delayed_modes  # deferred: see cli/__init__
    from ..multirate import cosim_law, multirate_modes

    design = design_from_args(args)
    if args.evaluation == "cosim":
        if args.delay is None:
            args.delay = DEFAULT_COSIM_DELAY
        setup = loop_from_args(args, design)
        # The delay-aware law of a co-simulation is made for its effective delay.
        setup.law = cosim_law(design, args.step, setup.delay, args.scheme, args.law)
        modal = multirate_modes(setup.evaluated, args.step, setup.delay, args.scheme,
                                command_gains=setup.law.command_gains)
    else:
        setup = loop_from_args(args, design)
        if setup.law is not None:
            if args.evaluation != "zoh":
                raise ValueError("--delay and --design delay-aware need --evaluation zoh "
                                 "or cosim (a delayed command is sampled data)")
            modal = delayed_modes(setup.evaluated, setup.law)
            modal.evaluation = "zoh"
        else:
            modal = closed_loop_modes(setup.evaluated, args.evaluation)
    if not modal.stable:
        warn(f"the closed loop is unstable (spectral radius {modal.spectral_radius:.6g} > 1): "
             f"increase R or reduce --dt")
    if args.json:
        doc = modal.as_dict()
        if args.evaluation == "cosim":
            doc.update({k: modal.info[k] for k in ("step", "delay", "effective_delay",
                                                   "scheme", "latency_steps")})
        doc.update(gain=design.gain.ravel().tolist(), outputs=design.outputs,
                   iterations=design.iterations, r_si=design.r,
                   alpha=single_amd(design.model, "alpha"),
                   mass=single_amd(design.model, "mass"),
                   coupling=single_amd(design.model, "coupling"), feedback=design.feedback)
        doc.update(loop_json(setup))
        doc.update(building_json(args, design.model))
        print_json(doc)
    else:
        print(modal_table_text(design, modal))
        if setup.law is not None:
            print(f" delay τ = {setup.delay:g} s, {setup.law_kind} law, command gains "
                  f"{np.round(np.asarray(setup.law.command_gains, float), 6).tolist()}")
        if not setup.perturbation.is_nominal:
            print(f" evaluated on the perturbed frame: {setup.perturbation.label()}")
    return 0


def modal_table_text(design: GainDesign, modal) -> str:
    """A readable modal table for the terminal.

    Parameters
    ----------
    design : GainDesign
        The design.
    modal : ModalAnalysis
        Its closed-loop modes.

    Returns
    -------
    str
    """
    lines = [f"{design.model!r}, R = {design.r:.4g} (SI), Δt = {design.dt:g} s, "
             f"evaluation = {modal.evaluation}",
             f"gain G = {np.array2string(design.gain.ravel(), precision=6)} "
             f"on {', '.join(design.outputs) if design.feedback == 'output' else 'all states'}"
             f" ({design.iterations} iterations)",
             "", " mode  frequency (Hz)  damping (%)"]
    for i, m in enumerate(modal.modes, 1):
        lines.append(f" {i:4d}  {m.frequency_hz:14.3f}  {100 * m.damping_ratio:11.2f}")
    if modal.rigid_body:
        lines.append(f" rigid-body poles (AMD position): {len(modal.rigid_body)}")
    for m in modal.extra:
        if not m.is_oscillatory:
            lines.append(f" extra real pole: s = {m.s.real:.4g} 1/s")
        else:
            lines.append(f" extra pole: {m.frequency_hz:.3f} Hz, damping "
                         f"{100 * m.damping_ratio:.2f} %")
    lines.append(f" stable: {'yes' if modal.stable else 'NO'}, spectral radius "
                 f"{modal.spectral_radius:.6f}")
    return "\n".join(lines)
