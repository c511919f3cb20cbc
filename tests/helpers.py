"""Shared test utilities (independent of the code under test)."""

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
