"""Options and helpers shared by the ``hpamd`` subcommands: design options, JSON output."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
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
from ..plausibility import model_warnings
from ..records import check_time_scale
from ..work_limits import check_maximum
from .loop import centring_from_args

__all__ = ["CLIError", "add_design_arguments", "design_from_args", "add_cosim_loop_arguments",
           "add_time_scale_argument", "time_scale_from_args", "print_json", "dt_named",
           "add_structure_arguments", "model_from_args", "building_json", "check_model_size",
           "warn", "WARNINGS"]

class CLIError(Exception):
    """An error to report as one line, without a traceback."""


#: The warnings of the command running (docs/WORK_LIMITS.md, "Plausibility"):
#: printed on stderr as they arise and listed under "warnings" by --json.
WARNINGS: list[str] = []


def warn(text: str | None) -> None:
    """Print ``hpamd: warning: text`` on stderr and keep it for the JSON (None: nothing).

    Parameters
    ----------
    text : str or None
        The warning.
    """
    if text and text not in WARNINGS:
        WARNINGS.append(text)
        print(f"hpamd: warning: {text}", file=sys.stderr, flush=True)


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """The model and gain-design options shared by every subcommand.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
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
                   help="paper: B = [-1/α; L] as printed; momentum: B = [-1/α; L/α] "
                        "(default: paper, or a structure file's AMD coupling)")
    g.add_argument("--lam", type=float, default=1.0, help="step factor λ (default 1)")
    g.add_argument("--tol", type=float, default=1e-10,
                   help="relative tolerance ε of the gain iteration (default 1e-10)")
    g.add_argument("--max-iter", type=int, default=10_000, metavar="N",
                   help="iterations of the gain design before it gives up (default 10000)")


def add_structure_arguments(parser: argparse.ArgumentParser, centring: bool = True) -> None:
    """``--structure FILE``, ``--amd-floor N`` and ``--outputs NAMES``: any building and sensors.

    The single-AMD options of :func:`add_design_arguments` (``--alpha``,
    ``--mass``, ``--coupling``) then default to "not given", so that a
    structure file's AMD values stand unless an option overrides them.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    centring : bool, default True
        Whether the command has ``--centring`` (its help names it only then).
    """
    g = parser.add_argument_group("building and sensors")
    amd_options = "--alpha, --mass, --coupling, --amd-floor" + (", --centring" if centring
                                                                 else "")
    g.add_argument("--structure", metavar="FILE", default=None,
                   help="structure file, .toml or .json (docs/BUILDINGS.md); default: the "
                        f"paper's frame (Table I) with its AMD.  The AMD options ({amd_options}"
                        ") override the file's single AMD, or place one on a file that has "
                        "none")
    g.add_argument("--amd-floor", type=int, default=None, metavar="N", dest="amd_floor",
                   help="floor of the AMD counted down from the roof (1 = roof); default: "
                        "the structure file's, else 1")
    g.add_argument("--outputs", metavar="NAME[,NAME...]", default=None,
                   help="sensors of the output feedback, by signal name (roof_velocity, "
                        "floor_3_velocity, amd_velocity, ...); default: each AMD's floor "
                        "velocity and its own velocity (roof_velocity,amd_velocity for the "
                        "paper)")
    parser.set_defaults(alpha=None, mass=None, coupling=None)


def model_from_args(args: argparse.Namespace):
    """The :class:`~control_design.model.HPAMDModel` of the building and AMD options.

    Without ``--structure`` the paper's frame is read from its packaged file
    (:func:`~control_design.building_file.paper_building`), like any other.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    HPAMDModel
    """
    from ..building_file import load_building, paper_building  # deferred: loads scipy

    path = getattr(args, "structure", None)
    building = paper_building() if path is None else load_building(path)
    centring = getattr(args, "centring", None)
    given = {"alpha": args.alpha, "mass": args.mass, "coupling": args.coupling,
             "floor": getattr(args, "amd_floor", None),
             "amd_stiffness": getattr(args, "amd_stiffness", None),
             "amd_damping": getattr(args, "amd_damping", None), "centring": centring}
    flags = {"alpha": "--alpha", "mass": "--mass", "coupling": "--coupling",
             "floor": "--amd-floor", "amd_stiffness": "--amd-stiffness",
             "amd_damping": "--amd-damping", "centring": "--centring"}
    given = {k: v for k, v in given.items() if v is not None}
    if len(building.amds) > 1 and given:
        raise CLIError(f"{', '.join(flags[k] for k in given)}: the structure file "
                       f"{path} has {len(building.amds)} AMDs; these options set a single "
                       f"AMD (edit its [[amd]] tables instead)")
    if centring is not None:
        # The spring and damper of --centring, for the AMD's mass, on its floor.
        from ..centring import centering_parameters, parse_centering

        if "amd_stiffness" in given or "amd_damping" in given:
            raise ValueError("give --centring or --amd-stiffness/--amd-damping, not both")
        del given["centring"]
        mass = _model(building, given, flags).mass
        given["amd_stiffness"], given["amd_damping"] = centering_parameters(
            mass, *parse_centering(centring))
    return _model(building, given, flags)


def check_model_size(args: argparse.Namespace, max_dof: int, max_amds: int, why: str) -> None:
    """Refuse, before any design, a model of more floors plus AMDs than ``max_dof``.

    ``why`` names what sets the maxima (the FMUs' C core); the model is built
    from the structure and AMD options alone, which costs milliseconds.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    max_dof : int
        Most floors plus AMDs.
    max_amds : int
        Most AMDs.
    why : str
        What sets the maxima, for the message.

    Raises
    ------
    ValueError
        Naming the options and the maxima.
    """
    model = model_from_args(args)
    path = getattr(args, "structure", None)
    subject = f"--structure {path}" if path is not None else "the model"
    amds = f"{model.n_amds} AMD" + ("s" if model.n_amds != 1 else "")
    check_maximum(subject, model.n_floors + model.n_amds, f"degrees of freedom "
                  f"({model.n_floors} floors plus {amds})", max_dof, why)
    check_maximum(subject, model.n_amds, "AMDs", max_amds, why)


def _model(building, given: dict, flags: dict):
    """``HPAMDModel(building=..., **given)``, its errors named by the option."""
    from ..model import HPAMDModel

    try:
        return HPAMDModel(building=building, **given)
    except ValueError as exc:
        text = str(exc)
        key = next((k for k in given if text.startswith(k + " ")), None)
        if key is None:
            raise
        raise CLIError(f"{flags[key]} {given[key]}: {text}") from None


def building_json(args: argparse.Namespace, model) -> dict:
    """The JSON keys of the building a command ran on (docs/BUILDINGS.md).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    model : HPAMDModel
        The model the command ran on.

    Returns
    -------
    dict
    """
    return {"structure": getattr(args, "structure", None), "building": model.building_name,
            "n_floors": model.n_floors,
            "amds": [{"floor": a.floor, "alpha": a.alpha, "mass_kg": a.mass,
                      "stiffness_n_m": a.stiffness, "damping_n_s_m": a.damping,
                      "coupling": a.coupling} for a in model.amds]}


def add_cosim_loop_arguments(parser: argparse.ArgumentParser, delay: bool = True) -> None:
    """Options of the co-simulated loop: communication step, delay, coupling scheme.

    ``delay=False`` leaves ``--delay`` to the caller (``hpamd modal`` has one
    for every evaluation, default 0 there and DEFAULT_COSIM_DELAY for cosim).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    delay : bool, default True
        Whether to add ``--delay``.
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
    """``--time-scale S``: the record's time axis multiplied by S, accelerations unchanged.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    default : float, default 1.0
        The option's default (dimensionless).
    why : str, optional
        Text appended to the help, e.g. why the default.
    """
    parser.add_argument("--time-scale", type=float, default=default, metavar="S",
                        dest="time_scale",
                        help="multiply the record's time axis by S > 0, accelerations "
                             "unchanged (0.5: a 1/4-scale shaking-table model under "
                             f"equal accelerations); default {default:g}{why}")


def time_scale_from_args(args: argparse.Namespace) -> float:
    """The checked ``--time-scale`` (finite, > 0), or a ``ValueError`` naming the option.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    float
        The time scale (dimensionless).
    """
    return check_time_scale(args.time_scale, "--time-scale")


def design_from_args(args: argparse.Namespace) -> GainDesign:
    """Build the model and design the gain from :func:`add_design_arguments`.

    A centring device (``--centring``, see :mod:`control_design.cli.loop`) is
    part of the model designed for.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    GainDesign
    """
    from ..gain import design_controller  # deferred: the models load to run, not to parse
    from ..model import HPAMDModel

    if hasattr(args, "structure"):  # add_structure_arguments: any building, chosen sensors
        model = model_from_args(args)
    else:
        model = centring_from_args(args, HPAMDModel(alpha=args.alpha, mass=args.mass,
                                                    coupling=args.coupling))
    if args.r_si is not None:
        weight = {"r": args.r_si}
    elif args.r_paper is not None:
        weight = {"r_paper": args.r_paper}
    elif _paper_alpha(model) in PAPER_CASES:
        weight = {"r_paper": PAPER_CASES[int(model.alpha)]}
    else:
        raise CLIError("--r-paper or --r is required for α other than 1, 2, 4"
                       + (" and for a building other than the paper's"
                          if getattr(args, "structure", None) is not None else ""))
    for text in model_warnings(model, args.dt):  # before the design: it may take long
        warn(text)
    outputs = getattr(args, "outputs", None)
    if outputs is not None:
        if args.feedback != "output":
            raise CLIError("--outputs applies only with --feedback output")
        outputs = [name.strip() for name in outputs.split(",")]
    with dt_named(args.dt):
        try:
            return design_controller(model, dt=args.dt, feedback=args.feedback, lam=args.lam,
                                     tol=args.tol, max_iter=args.max_iter, outputs=outputs,
                                     **weight)
        except ValueError as exc:
            if outputs is None or not str(exc).startswith("outputs"):
                raise
            raise CLIError(f"--outputs {args.outputs}: {exc}") from None


def _paper_alpha(model) -> float | None:
    """α when the paper's R applies (its frame, one AMD): the paper gives R for α = 1, 2, 4."""
    from ..building_file import paper_building

    if model.n_amds != 1:
        return None
    paper = paper_building()
    same = all(np.array_equal(a, b) for a, b in
               zip((model.Ms, model.Cs, model.Ks), paper.matrices(), strict=True))
    return model.alpha if same else None


@contextlib.contextmanager
def dt_named(dt: float):
    """Report the design's "dt = ..." errors (a period the model cannot take) as ``--dt``.

    Parameters
    ----------
    dt : float
        The sampling interval given with ``--dt`` (s).

    Raises
    ------
    CLIError
        Naming ``--dt``.
    """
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
    """Print one JSON document (numpy values converted), with the command's ``warnings``.

    Parameters
    ----------
    doc : dict
        The document.
    """
    if isinstance(doc, dict):
        doc = doc | {"warnings": list(WARNINGS)}
    print(json.dumps(doc, indent=2, default=_jsonable, allow_nan=False))
