"""``hpamd reproduce``: every table, figure and the report."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..constants import PAPER_TIME_SCALE, REPRODUCE_WORKERS
from ..files import (
    check_can_create,
    check_not_symlink,
    check_replaceable_file,
    check_replaceable_folder,
)
from .common import add_time_scale_argument, time_scale_from_args

__all__ = ["register"]


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("reproduce", help="the main job: every table, figure and the report")
    p.add_argument("--out", default="reproduce-out", help="output folder (replaced atomically)")
    p.add_argument("--update-docs", metavar="PATH", default=None,
                   help="also write the report to PATH (e.g. docs/REPRODUCTION.md)")
    add_time_scale_argument(p, default=PAPER_TIME_SCALE,
                            why=" for the paper's time-domain figures (the reading the "
                                "evidence supports; 1 for the record in real time)")
    p.add_argument("--workers", type=int, default=REPRODUCE_WORKERS,
                   help="processes that run the report's sections side by side (1: one "
                        "after the other in this process; the outputs are the same)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_reproduce)


def _reproduce(args: argparse.Namespace) -> int:
    # Deferred on purpose: the report pulls in matplotlib and every study.
    from ..report import reproduce

    time_scale = time_scale_from_args(args)
    # Named by their options, before the long run (reproduce checks them again).
    check_can_create(Path(args.out).absolute().parent, "--out")
    check_replaceable_folder(args.out, "--out")
    if args.update_docs is not None:
        check_can_create(Path(args.update_docs).absolute().parent, "--update-docs")
        check_replaceable_file(args.update_docs, "--update-docs")
        check_not_symlink(Path(args.update_docs).parent / "figures", "--update-docs figures")
    result = reproduce(args.out, docs_path=args.update_docs, progress=not args.quiet,
                       time_scale=time_scale, workers=args.workers)
    print(f"wrote {result}")
    return 0
