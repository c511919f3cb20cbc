"""Shared test utilities (independent of the code under test)."""

import argparse
import resource

import numpy as np
from scipy.optimize import linear_sum_assignment


def match_poles(p, q) -> float:
    """Largest distance between two pole sets after optimal pairing."""
    p, q = np.asarray(p, complex), np.asarray(q, complex)
    assert p.shape == q.shape
    cost = np.abs(p[:, None] - q[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def run_main(main, argv, capsys) -> tuple[int, str, str]:
    """``(exit status, stdout, stderr)`` of ``main(argv)`` run in this process.

    argparse's own errors leave through ``SystemExit``; any other exception
    propagates, so a test that expects a one-line error also fails on a
    traceback.
    """
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err



def rss_kib() -> int:
    """Resident memory of this process (KiB, from /proc/self/statm)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() // 1024


def shear_structure(masses, storey_stiffness, damping_ratio=None):
    """(M_s, C_s, K_s) of a shear building written out by hand, lists roof first.

    ``storey_stiffness[0]`` is the storey below the roof, the last the storey on
    the ground.  ``damping_ratio``: Rayleigh damping with that ratio at the
    first two modes (C = a M + b K), else no damping.
    """
    n = len(masses)
    k = np.asarray(storey_stiffness, float)
    K = np.zeros((n, n))
    for i in range(n):  # storey i lies below row i (floor n - i)
        K[i, i] += k[i]
        if i + 1 < n:
            K[i + 1, i + 1] += k[i]
            K[i, i + 1] = K[i + 1, i] = -k[i]
    M = np.diag(np.asarray(masses, float))
    if damping_ratio is None:
        return M, np.zeros((n, n)), K
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)[:2])
    a, b = np.linalg.solve([[1 / (2 * w[0]), w[0] / 2], [1 / (2 * w[1]), w[1] / 2]],
                           [damping_ratio, damping_ratio])
    return M, a * M + b * K, K


def subcommand_parsers(parser, path=()):
    """``(path, parser)`` of every subcommand of a parser, e.g. ``(("fmu", "build"), p)``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from subcommand_parsers(sub, (*path, name))
    if path:
        yield path, parser


def killed_writer(folder, *names):
    """The temporaries a writer killed mid-write (``kill -9``) leaves in ``folder``.

    Each name is an output's (``results.csv``: a ``.results.csv.<random>.tmp``
    file) or ends in ``.old`` (a ``.<name>.<random>.old`` folder): created and
    listed in the folder's manifest as the toolbox does, never renamed or removed.
    """
    from pathlib import Path

    from control_design.files import _new_temporary

    made = []
    for name in names:
        path, suffix = (name[:-4], ".old") if name.endswith(".old") else (name, ".tmp")
        made.append(_new_temporary(Path(folder) / path, suffix=suffix,
                                   folder=suffix == ".old"))
    return made
