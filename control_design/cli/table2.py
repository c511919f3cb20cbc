"""``hpamd table2``: Table II side by side with the foh, zoh and continuous modes."""

from __future__ import annotations

import argparse

from ..constants import DEFAULT_DT, EVALUATIONS
from .common import dt_named, print_json

__all__ = ["register"]


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("table2", help="Table II side by side: paper | foh | zoh | continuous")
    p.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help="sampling period Δt in s of every design of the table")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_table2)


def _table2(args: argparse.Namespace) -> int:
    # Deferred: see cli/__init__.
    from ..report.table2 import table2_markdown
    from ..studies.table2 import table2_cases

    with dt_named(args.dt):
        cases = table2_cases(dt=args.dt)
    if args.json:
        print_json([{"alpha": c.alpha, "r_paper": c.r_paper,
                     "paper": [{"frequency_hz": f, "damping_ratio": z}
                               for f, z in zip(c.paper_frequencies_hz, c.paper_damping_ratios,
                                               strict=True)],
                     **{ev: c.ours[ev].as_dict()["modes"] for ev in EVALUATIONS}}
                    for c in cases])
    else:
        print(table2_markdown(cases, dt=args.dt), end="")
    return 0
