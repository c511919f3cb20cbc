"""The ``hpamd`` command line: argument parsing and messages only.

Every subcommand translates its arguments, calls the library and prints a
readable table or, with ``--json``, one JSON document.  Bad input ends with a
one-line ``hpamd: error: ...`` on stderr and exit status 2, never a traceback.

The toolbox's own subcommands are plain imports below; other packages add
theirs through the ``hpamd.commands`` entry-point group of ``pyproject.toml``
(``hpamd_fmu`` adds ``fmu`` and ``cosim``), so that ``control_design`` never
depends on them.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import sys
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, entry_points, version

import numpy as np

from .. import __version__
from ..exceptions import GainConvergenceError, missing_extra_message
from ..threads import blas_thread_count
from . import evaluate, modal, reproduce, simulate, study, table2
from .arguments import check_arguments, harden_parser
from .common import WARNINGS, CLIError

__all__ = ["main", "build_parser", "COMMANDS", "ENTRY_POINT_GROUP"]

#: The toolbox's subcommand modules, in help order; each has ``register(subparsers)``.
COMMANDS = (modal, table2, reproduce, simulate, evaluate, study)

#: Entry-point group of other packages' subcommands: each entry is a ``register`` function.
ENTRY_POINT_GROUP = "hpamd.commands"


class _DefaultsFormatter(argparse.HelpFormatter):
    """Every option's help ends with its default, unless the help already states it.

    argparse's ``ArgumentDefaultsHelpFormatter`` would repeat the defaults
    that the help texts explain in words ("default: from its header").
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS) \
                or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)" if text else "(default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(2, f"hpamd: error: {self._missing_command(message) or message}\n")

    def _missing_command(self, message: str) -> str | None:
        """'choose a command: ...' for a missing (sub)command, not its ``dest``."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction) and "invalid choice" in message:
                return message.replace(f"argument {action.dest}:", "command:")
            if (isinstance(action, argparse._SubParsersAction) and action.dest in message
                    and "required" in message):
                names = ", ".join(action.choices)
                command = self.prog.partition(" ")[2]
                return (f"{command + ': ' if command else ''}choose a command: {names} "
                        f"('{self.prog} COMMAND --help' for its options)")
        return None


def _version() -> str:
    try:
        return version("hpamd")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree
        return __version__


def build_parser() -> argparse.ArgumentParser:
    """The ``hpamd`` parser with every subcommand."""
    parser = _Parser(prog="hpamd", description="HP-AMD control design, response "
                     "and co-simulation toolbox (Wang, Lee and Chen).")
    parser.add_argument("--version", action="version", version=f"hpamd {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMANDS:
        module.register(sub)
    for entry in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        entry.load()(sub)
    harden_parser(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hpamd`` console script.

    ``argv`` None: the process's own command line, which ends with the
    command; otherwise (a caller's list) the process's BLAS threads and
    garbage collection are as they were after the command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``hpamd``; the process's command line by default.

    Returns
    -------
    int
        The exit status (0 done, 2 bad input, 130 interrupted).
    """
    ends_process = argv is None
    try:
        return _command(argv, restore=not ends_process)
    finally:
        if ends_process:
            # The objects left are freed by the exit; a last collection over
            # every module's objects would only delay it (0.1-0.2 s after
            # ``reproduce``).
            gc.freeze()


def _command(argv: Sequence[str] | None, restore: bool) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2, already printed)
        return exc.code if isinstance(exc.code, int) else 2
    WARNINGS.clear()
    try:
        check_arguments(args)
        # Non-finite results are checked where they are reported; numpy's
        # warnings on the way would only add lines to the one-line error.
        with np.errstate(all="ignore"), _blas_threads(restore):
            return int(args.func(args) or 0)
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `| head`): not an error.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0
    except GainConvergenceError as exc:
        # The options that change the iteration, named as the command line has them.
        print(f"hpamd: error: gain iteration did not converge in {exc.iterations} "
              f"iterations: last relative change {exc.last_change:.3g} (try a smaller "
              f"--lam, a larger --max-iter, a larger --tol or a larger --r-paper)",
              file=sys.stderr)
        return 2
    except (CLIError, ValueError, OSError) as exc:
        print(f"hpamd: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except ImportError as exc:
        # An optional dependency not installed: name the extra, in one line.
        message = missing_extra_message(exc)
        if message is None:
            raise
        print(f"hpamd: error: {args.command}: {message}", file=sys.stderr)
        return 2
    except (OverflowError, FloatingPointError, MemoryError, RecursionError) as exc:
        # A size or a value that slipped past the checks: still one line, naming the command.
        kind = type(exc).__name__
        print(f"hpamd: error: {args.command}: the input is too large to compute ({kind}: "
              f"{_one_line(exc) or 'out of memory'}); see docs/WORK_LIMITS.md", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hpamd: interrupted", file=sys.stderr)
        return 130



@contextlib.contextmanager
def _blas_threads(restore: bool = True):
    """Limit BLAS to ``HPAMD_BLAS_THREADS`` threads (default 1) for the command.

    The toolbox's products are 12 x 12 to 100 x 100: OpenBLAS's threads cost
    more than they give and spin on a busy machine (one thread is 2-3x faster
    here; benchmarks/bench_cli.py).  ``restore=False`` keeps the limit after
    the command: restoring OpenBLAS's threads starts them, only for the exit
    to stop them again (0.1-0.2 s).
    """
    try:
        n = blas_thread_count()
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if n is None:  # "default": the library's own choice
        yield
        return
    # Deferred: only a running command needs them.  threadpoolctl limits the
    # BLAS libraries loaded when it is called: scipy's own OpenBLAS (expm,
    # solve) is loaded here first, or it would keep its threads (and spin:
    # a 12 x 12 expm took 6 ms instead of 40 µs on a busy machine).
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    limits = threadpool_limits(limits=n, user_api="blas")
    try:
        yield
    finally:
        if restore:
            limits.restore_original_limits()


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    if isinstance(exc, OSError) and exc.strerror and exc.filename is not None \
            and text.startswith("[Errno"):
        # The file first, as every other message: "path: Is a directory".
        text = f"{exc.filename}: {exc.strerror}" + (
            f" (and {exc.filename2})" if exc.filename2 is not None else "")
    elif isinstance(exc, ValueError) and ("NaN or Inf" in text or "infs or NaNs" in text):
        # A linear-algebra routine's words: name what the user can change.
        text = (f"the model's matrices are not finite ({text}): check the values of the "
                f"model's options and files (masses, stiffnesses, --perturb, --alpha)")
    return " ".join(text.split())
