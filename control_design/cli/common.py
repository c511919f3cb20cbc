"""Options and helpers shared by the ``hpamd`` subcommands: design options, JSON output."""

from __future__ import annotations

import argparse
import contextlib
import json
from typing import TYPE_CHECKING

import numpy as np

from ..constants import (
    COUPLINGS,
    DEFAULT_COSIM_DELAY,
    DEFAULT_DT,
    DEFAULT_STEP,
    FEEDBACKS,
    PAPER_AMD_MASS_KG,
    PAPER_CASES,
)

if TYPE_CHECKING:
    from ..gain import GainDesign
from ..records import check_time_scale
from .loop import centring_from_args

__all__ = ["CLIError", "add_design_arguments", "design_from_args", "add_cosim_loop_arguments",
           "add_time_scale_argument", "time_scale_from_args", "print_json", "dt_named"]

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
    g.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help="sampling period Δt in s (default 0.01)")
    g.add_argument("--feedback", choices=FEEDBACKS, default="output",
                   help="output (roof and AMD velocity) or state feedback")
    g.add_argument("--coupling", choices=COUPLINGS, default="paper",
                   help="paper: B = [-1/α; L] as printed; momentum: B = [-1/α; L/α]")
    g.add_argument("--lam", type=float, default=1.0, help="step factor λ (default 1)")
    g.add_argument("--tol", type=float, default=1e-10,
                   help="relative tolerance ε of the gain iteration (default 1e-10)")
    g.add_argument("--max-iter", type=int, default=10_000, metavar="N",
                   help="iterations of the gain design before it gives up (default 10000)")


def add_cosim_loop_arguments(parser: argparse.ArgumentParser, delay: bool = True) -> None:
    """Options of the co-simulated loop: communication step, delay, coupling scheme.

    ``delay=False`` leaves ``--delay`` to the caller (``hpamd modal`` has one
    for every evaluation, default 0 there and DEFAULT_COSIM_DELAY for cosim).
    """
    g = parser.add_argument_group("co-simulation loop")
    g.add_argument("--step", type=float, default=DEFAULT_STEP,
                   help=f"communication step in s; must divide --dt (default {DEFAULT_STEP:g})")
    if delay:
        g.add_argument("--delay", type=float, default=DEFAULT_COSIM_DELAY, metavar="TAU",
                       help="controller delay τ in s, >= 0; a host applies it after "
                            f"max(1, ceil(τ / step)) steps (default {DEFAULT_COSIM_DELAY:g})")
    g.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default="jacobi",
                   help="coupling of the FMUs: jacobi (fmpy, libcosim, container "
                        "default) or gauss-seidel (container -sequential)")


def add_time_scale_argument(parser: argparse.ArgumentParser, default: float = 1.0,
                            why: str = "") -> None:
    """``--time-scale S``: the record's time axis multiplied by S, accelerations unchanged."""
    parser.add_argument("--time-scale", type=float, default=default, metavar="S",
                        dest="time_scale",
                        help="multiply the record's time axis by S > 0, accelerations "
                             "unchanged (0.5: a 1/4-scale shaking-table model under "
                             f"equal accelerations); default {default:g}{why}")


def time_scale_from_args(args: argparse.Namespace) -> float:
    """The checked ``--time-scale`` (finite, > 0), or a ``ValueError`` naming the option."""
    return check_time_scale(args.time_scale, "--time-scale")


def design_from_args(args: argparse.Namespace) -> GainDesign:
    """Build the model and design the gain from :func:`add_design_arguments`.

    A centring device (``--centring``, see :mod:`control_design.cli.loop`) is
    part of the model designed for.
    """
    from ..gain import design_controller  # deferred: the models load to run, not to parse
    from ..model import HPAMDModel

    model = centring_from_args(args, HPAMDModel(alpha=args.alpha, mass=args.mass,
                                                coupling=args.coupling))
    if args.r_si is not None:
        weight = {"r": args.r_si}
    elif args.r_paper is not None:
        weight = {"r_paper": args.r_paper}
    elif args.alpha in PAPER_CASES:
        weight = {"r_paper": PAPER_CASES[int(args.alpha)]}
    else:
        raise CLIError("--r-paper or --r is required for α other than 1, 2, 4")
    with dt_named(args.dt):
        return design_controller(model, dt=args.dt, feedback=args.feedback, lam=args.lam,
                                 tol=args.tol, max_iter=args.max_iter, **weight)


@contextlib.contextmanager
def dt_named(dt: float):
    """Report the design's "dt = ..." errors (a period the model cannot take) as ``--dt``."""
    try:
        yield
    except ValueError as exc:
        text = str(exc)
        if text.startswith(f"dt = {dt!r} s: "):
            raise CLIError(f"--dt {dt!r}: {text[len(f'dt = {dt!r} s: '):]}") from None
        raise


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
