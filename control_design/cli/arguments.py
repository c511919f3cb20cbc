"""Argument types and the checks made before a command does any work.

Every number option of every subcommand (also those other packages add) is
parsed by a type from :data:`OPTION_TYPES`: NaN is refused everywhere, ±inf
except where it means "none", and the sign where it matters, each error
naming the option.  :func:`check_arguments` then checks the amounts of work
the options ask for (delay samples, communication steps per sample) against
:mod:`control_design.work_limits`, and the options that the other options
would silently ignore, before a command designs or simulates anything.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from pathlib import Path

from ..constants import SCHEDULERS, STANDARD_GRAVITY
from ..plausibility import pga_warning
from ..records import ELCENTRO_ALIASES, units_factor
from ..work_limits import check_count, check_magnitude, steps_in
from .common import warn

__all__ = ["OPTION_TYPES", "harden_parser", "check_arguments", "number"]

#: A number as typed, negative and in scientific notation included (argparse
#: would take "-6e-7" for an option).
_NUMBER = re.compile(r"^-((\d+\.?\d*|\.\d+)(e[-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


def number(kind: str = "any", integer: bool = False,
           allow_inf: bool = False) -> Callable[[str], float | int]:
    """An argparse type: a finite number that is ``kind`` ("positive", "nonnegative", "any").

    Parameters
    ----------
    kind : {"any", "positive", "nonnegative"}, default "any"
        The sign required.
    integer : bool, default False
        Whether the number must be an integer.
    allow_inf : bool, default False
        Whether ``inf`` is accepted.

    Returns
    -------
    callable
        ``str -> float`` (or ``int``), raising ``argparse.ArgumentTypeError``.
    """

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            what = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if "_" in text:  # int() and float() take "1_0" for ten
            what = "an integer" if integer else "a plain decimal number"
            raise argparse.ArgumentTypeError(f"must be {what} (no '_'), got {text!r}")
        if not integer and math.isnan(value):
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}")
        if not integer and math.isinf(value) and not (allow_inf and value > 0):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if kind == "positive" and not value > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        if kind == "nonnegative" and not value >= 0:
            raise argparse.ArgumentTypeError(f"must be non-negative, got {text!r}")
        return value

    parse.__name__ = "number"
    return parse


def _validated(check: Callable[[str], object]) -> Callable[[str], str]:
    """A type that checks the text with ``check`` (a parser raising ValueError) and keeps it."""

    def parse(text: str) -> str:
        try:
            check(text)
        except ValueError as exc:
            message = str(exc)
            raise argparse.ArgumentTypeError(
                message if text in message else f"{message} (got {text!r})") from None
        return text

    parse.__name__ = "text"
    return parse


def _path(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a path, got an empty string")
    return text


def _units(text: str) -> str:
    return _validated(units_factor)(text)


def _centring(text: str) -> str:
    from ..centring import parse_centering  # deferred: loads the model

    def check(t):
        f, zeta = parse_centering(t)
        if not (math.isfinite(f) and math.isfinite(zeta)):
            raise ValueError(f"must be finite, got {t!r}")
    return _validated(check)(text)


def _perturbation(text: str) -> str:
    from ..perturb import parse_perturbation  # deferred: loads the model

    # The syntax only: a per-storey list's length is checked against the building
    # (--structure) when the command runs.
    lengths = [len(part.split("/")) for part in str(text).split(",")]
    storeys = next((n for n in lengths if n > 1), None)
    return _validated(lambda t: parse_perturbation(t, storeys) if storeys
                      else parse_perturbation(t))(text)


def _signal_names(text: str) -> str:
    """NAME[,NAME...]: non-empty, none repeated (the model checks the names themselves)."""
    names = [name.strip() for name in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(f"must be signal names separated by commas, got "
                                         f"{text!r}")
    repeated = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if repeated is not None:
        raise argparse.ArgumentTypeError(f"repeats {repeated!r}")
    return ",".join(names)


def _scheduler(text: str) -> str:
    s = text.strip()
    if s in SCHEDULERS:
        return s
    # An address needs its port: Dask has no default for tcp://host.
    if not re.match(r"^(?:(tcp|tls|ws|wss|ucx)://)?[^\s:/]+:\d{1,5}$", s):
        raise argparse.ArgumentTypeError(
            f"must be local, processes or a scheduler address host:port (e.g. "
            f"tcp://127.0.0.1:8786), got {text!r}")
    return s


POSITIVE = number("positive")
NONNEGATIVE = number("nonnegative")

#: Types of the options, by flag, for every subcommand that has them.
OPTION_TYPES: dict[str, Callable[[str], object]] = {
    "--alpha": POSITIVE, "--mass": POSITIVE, "--r-paper": POSITIVE, "--r": POSITIVE,
    "--dt": POSITIVE, "--lam": POSITIVE, "--tol": POSITIVE, "--step": POSITIVE,
    "--pga": POSITIVE, "--duration": POSITIVE, "--timeout": POSITIVE,
    "--time-scale": POSITIVE, "--peak-step": POSITIVE,
    "--force-limit": number("positive", allow_inf=True),  # inf: no force limit
    "--delay": NONNEGATIVE, "--noise": NONNEGATIVE, "--amd-stiffness": NONNEGATIVE,
    "--amd-damping": NONNEGATIVE,
    "--seed": number("nonnegative", integer=True),
    "--workers": number("positive", integer=True),
    "--max-cases": number("positive", integer=True),
    "--max-iter": number("positive", integer=True),
    "--units": _units, "--centring": _centring, "--centering": _centring,
    "--perturb": _perturbation,
    "--scheduler": _scheduler,
    "--out": _path, "--history": _path, "--update-docs": _path, "--fmus": _path,
    "--record": _path,
    "--structure": _path, "--outputs": _signal_names,
    "--amd-floor": number("positive", integer=True),
}


def harden_parser(parser: argparse.ArgumentParser) -> None:
    """Give every option of ``parser`` and its subcommands its type from :data:`OPTION_TYPES`.

    Any other ``float`` option still refuses NaN and ±inf.  Negative numbers
    in scientific notation become values, not options.  argparse has no
    public way to walk a parser's actions, hence ``_actions``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    parser._negative_number_matcher = _NUMBER
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                harden_parser(sub)
            continue
        flags = [f for f in action.option_strings if f.startswith("--")]
        typed = next((OPTION_TYPES[f] for f in flags if f in OPTION_TYPES), None)
        if typed is not None and action.nargs in (None, "?"):
            action.type = typed
        elif action.type is float:
            action.type = number()


def _given(args, name):
    return getattr(args, name, None)


def check_arguments(args: argparse.Namespace) -> None:
    """Refuse work over the limits and options that would be ignored (before any work).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Raises
    ------
    ValueError
        Naming the option.
    """
    dt, step, delay = _given(args, "dt"), _given(args, "step"), _given(args, "delay")
    cosim = step is not None and getattr(args, "evaluation", "cosim") == "cosim"
    if cosim and dt is not None:
        check_count("substeps", steps_in(dt, step),
                    f"communication steps per --dt {dt:g} s", f"--step {step:g}")
    if delay:
        if dt is not None:
            check_count("delay_samples", steps_in(delay, dt),
                        f"samples of --dt {dt:g} s", f"--delay {delay:g}")
        if cosim:
            check_count("delay_samples", steps_in(delay, step),
                        f"communication steps of --step {step:g} s", f"--delay {delay:g}")
    if _given(args, "pga") is not None:
        check_magnitude(f"--pga {args.pga:g}", args.pga * STANDARD_GRAVITY)
        warn(pga_warning(args.pga))
    record = _given(args, "record")
    if record is not None and record.strip().lower() not in ELCENTRO_ALIASES \
            and not Path(record).is_file():
        raise ValueError(f"--record {record!r}: neither 'elcentro' nor an existing file")
    if _given(args, "seed") is not None and hasattr(args, "noise") and args.noise is None:
        raise ValueError("--seed applies only with --noise (it seeds the sensor noise)")
    scheduler = _given(args, "scheduler")
    if scheduler is not None:
        if _given(args, "workers") is not None and scheduler != "processes":
            raise ValueError(f"--workers applies only with --scheduler processes (got "
                             f"--scheduler {scheduler})")
        if _given(args, "timeout") is not None and scheduler in ("local", "processes"):
            raise ValueError(f"--timeout applies only with --scheduler ADDRESS (got "
                             f"--scheduler {scheduler})")
