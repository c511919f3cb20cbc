"""The ``hpamd`` command line: argument parsing and messages only.

Every subcommand translates its arguments, calls the library and prints a
readable table or, with ``--json``, one JSON document.  Bad input ends with a
one-line ``hpamd: error: ...`` on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence

import numpy as np

from .constants import DEFAULT_SAMPLING_PERIOD, PAPER_AMD_MASS_KG, PAPER_CASES
from .gain import FEEDBACKS, GainConvergenceError, GainDesign, design_controller
from .model import COUPLINGS, HPAMDModel

__all__ = ["main", "build_parser", "add_design_arguments", "design_from_args",
           "add_cosim_loop_arguments", "CLIError"]

#: Modules that add subcommands; each has ``register(subparsers)``.
COMMAND_MODULES = ("control_design._cli_core", "control_design._cli_response",
                   "control_design._cli_study", "hpamd_fmu.cli")


class CLIError(Exception):
    """An error to report as one line, without a traceback."""


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """The model and gain-design options shared by every subcommand."""
    g = parser.add_argument_group("design")
    g.add_argument("--alpha", type=float, default=4.0,
                   help="stroke amplification α (default 4)")
    g.add_argument("--mass", type=float, default=PAPER_AMD_MASS_KG,
                   help="AMD mass block m_a in kg (default 400)")
    r = g.add_mutually_exclusive_group()
    r.add_argument("--r-paper", type=float, default=None,
                   help="control weight R as printed in the paper (kgf-based "
                        "units; R_SI = R_paper / 9.80665). Default: the paper's "
                        "R for α = 1, 2, 4 (1e-5, 1e-6, 6e-7)")
    r.add_argument("--r", type=float, default=None, dest="r_si",
                   help="control weight R in SI units (m/N)")
    g.add_argument("--dt", type=float, default=DEFAULT_SAMPLING_PERIOD,
                   help="sampling period Δt in s (default 0.01)")
    g.add_argument("--feedback", choices=FEEDBACKS, default="output",
                   help="output (roof and AMD velocity) or state feedback")
    g.add_argument("--coupling", choices=COUPLINGS, default="paper",
                   help="paper: B = [-1/α; L] as printed; momentum: B = [-1/α; L/α]")
    g.add_argument("--lam", type=float, default=1.0, help="step factor λ (default 1)")
    g.add_argument("--tol", type=float, default=1e-10,
                   help="relative tolerance ε of the gain iteration (default 1e-10)")


def add_cosim_loop_arguments(parser: argparse.ArgumentParser, delay: bool = True) -> None:
    """Options of the co-simulated loop: communication step, delay, coupling scheme.

    ``delay=False`` leaves ``--delay`` to the caller (``hpamd modal`` has one
    for every evaluation, default 0 there and DEFAULT_COSIM_DELAY for cosim).
    """
    from .constants import DEFAULT_COSIM_DELAY

    g = parser.add_argument_group("co-simulation loop")
    g.add_argument("--step", type=float, default=0.001,
                   help="communication step h in s; must divide --dt (default 0.001)")
    if delay:
        g.add_argument("--delay", type=float, default=DEFAULT_COSIM_DELAY,
                       help="controller delay τ in s, >= 0; a host applies it after "
                            f"max(1, ceil(τ/h)) steps (default {DEFAULT_COSIM_DELAY:g})")
    g.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default="jacobi",
                   help="coupling of the FMUs: jacobi (fmpy, libcosim, container "
                        "default) or gauss-seidel (container -sequential)")


def design_from_args(args: argparse.Namespace) -> GainDesign:
    """Build the model and design the gain from :func:`add_design_arguments`.

    A centring device of the issue 5 options (``--centering``, see
    :mod:`control_design._cli_limits`) is part of the model designed for.
    """
    from ._cli_limits import centring_from_args

    model = centring_from_args(args, HPAMDModel(alpha=args.alpha, mass=args.mass,
                                                coupling=args.coupling))
    if args.r_si is not None:
        return design_controller(model, r=args.r_si, dt=args.dt, feedback=args.feedback,
                                 lam=args.lam, tol=args.tol)
    r_paper = args.r_paper
    if r_paper is None:
        if args.alpha not in PAPER_CASES:
            raise CLIError("--r-paper or --r is required for α other than 1, 2, 4")
        r_paper = PAPER_CASES[int(args.alpha)]
    return design_controller(model, r_paper=r_paper, dt=args.dt, feedback=args.feedback,
                             lam=args.lam, tol=args.tol)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hpamd", description="HP-AMD control design, response "
                     "and co-simulation toolbox (Wang, Lee and Chen).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def print_json(doc) -> None:
    """Print one JSON document (numpy values converted)."""
    print(json.dumps(doc, indent=2, default=_jsonable, allow_nan=False))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hpamd`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `| head`): not an error.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0
    except (CLIError, ValueError, GainConvergenceError, OSError) as exc:
        print(f"hpamd: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hpamd: interrupted", file=sys.stderr)
        return 130


def modal_table_text(design: GainDesign, modal) -> str:
    """A readable modal table for the terminal."""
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
        if abs(m.s.imag) < 1e-9 * max(1.0, abs(m.s)):
            lines.append(f" extra real pole: s = {m.s.real:.4g} 1/s")
        else:
            lines.append(f" extra pole: {m.frequency_hz:.3f} Hz, damping "
                         f"{100 * m.damping_ratio:.2f} %")
    lines.append(f" stable: {'yes' if modal.stable else 'NO'}, spectral radius "
                 f"{modal.spectral_radius:.6f}")
    return "\n".join(lines)


