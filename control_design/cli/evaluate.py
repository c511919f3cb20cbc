"""``hpamd evaluate``: the benchmark criteria of a design on a building (docs/HYSTERESIS.md)."""

from __future__ import annotations

import argparse

from ..records import load_record
from .common import (
    CLIError,
    add_design_arguments,
    add_structure_arguments,
    building_json,
    design_from_args,
    print_json,
)
from .hysteretic import add_substeps_argument, structure_hysteresis
from .loop import add_loop_arguments, loop_from_args, loop_json

__all__ = ["register"]

FORMATS = ("text", "markdown", "csv")


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("evaluate", help="the benchmark evaluation criteria (J1-J17, "
                                        "normalised by the uncontrolled building) over "
                                        "records and intensities")
    add_design_arguments(p)
    add_structure_arguments(p)
    p.add_argument("--record", action="append", default=None,
                   help="'elcentro' or a .AT2 / two-column file; repeat for several "
                        "(default: elcentro)")
    p.add_argument("--units", default=None, metavar="UNITS",
                   help="acceleration units of the record files: g, m/s2, cm/s2")
    p.add_argument("--intensity", default="0.5,1.0,1.5", metavar="S[,S...]",
                   help="intensities as fractions of each record's own peak")
    p.add_argument("--format", choices=FORMATS, default="text", dest="table_format",
                   help="table format (text, markdown, csv)")
    add_loop_arguments(p, simulate=False, fmu=True)
    for action in p._actions:  # the loop options' --delay speaks of cosim, which is not here
        if "--delay" in action.option_strings:
            action.help = ("computation/actuation delay τ in s (>= 0; default 0): the command "
                           "computed at t_k acts from t_k + τ")
    add_substeps_argument(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_evaluate)


def _intensities(text: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",")]
    except ValueError:
        raise CLIError(f"--intensity {text!r}: give numbers separated by commas") from None
    if not values or not all(v > 0 and v == v and v != float("inf") for v in values):
        raise CLIError(f"--intensity {text!r}: intensities must be positive and finite")
    return values


def _evaluate(args: argparse.Namespace) -> int:
    from ..evaluation import evaluate
    from ..hysteretic_response import DivergenceError

    scales = _intensities(args.intensity)
    records = []
    for spec in args.record or ["elcentro"]:
        try:
            records.append(load_record(spec, units=args.units))
        except ValueError as exc:
            raise CLIError(f"--record {spec}: {exc}") from None
    design = design_from_args(args)
    setup = loop_from_args(args, design)
    hysteresis = structure_hysteresis(args)
    try:
        result = evaluate(setup.evaluated, records, scales, hysteresis=hysteresis,
                          law=setup.law, limits=setup.limits, bare_model=setup.bare_model,
                          substeps=args.substeps)
    except DivergenceError as exc:
        raise CLIError(str(exc)) from None
    except ValueError as exc:
        if str(exc).startswith("limits:"):
            raise CLIError(f"--limits: {str(exc).removeprefix('limits:').strip()}") from None
        raise
    if args.json:
        print_json({**building_json(args, design.model), **loop_json(setup),
                    "r_si": design.r, "dt": design.dt,
                    "gain_model": "initial stiffness" if hysteresis is not None else None,
                    "hysteresis": None if hysteresis is None else hysteresis.as_dict(),
                    **result.as_dict()})
        return 0
    text = {"text": result.to_text, "markdown": result.to_markdown,
            "csv": result.to_csv}[args.table_format]()
    print(text, end="")
    return 0
