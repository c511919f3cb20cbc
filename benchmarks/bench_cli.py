"""Everyday commands: start-up against ``import numpy``, BLAS threads 1 against the default.

    python benchmarks/bench_cli.py [--repeat 5]

1. ``hpamd --help`` and an argument error (``hpamd modal --alpha x``), each as
   a process, against ``python -c "import numpy"`` (medians, ratio);
2. ``hpamd simulate`` and ``hpamd modal`` as processes with
   ``HPAMD_BLAS_THREADS=1`` (the default) against ``HPAMD_BLAS_THREADS=default``
   (the BLAS library's own threads), ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HPAMD = [sys.executable, "-m", "control_design"]


def median_seconds(argv, repeat: int, env=None, ok=(0,)) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        code = subprocess.run(argv, capture_output=True, env=env, check=False).returncode
        times.append(time.perf_counter() - t0)
        assert code in ok, (argv, code)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    numpy = median_seconds([sys.executable, "-c", "import numpy"], args.repeat, env)
    print(f"python -c 'import numpy': {numpy:.3f} s")
    for label, argv, ok in (("hpamd --help", ["--help"], (0,)),
                            ("hpamd modal --alpha x (argument error)",
                             ["modal", "--alpha", "x"], (2,))):
        t = median_seconds(HPAMD + argv, args.repeat, env, ok)
        print(f"{label}: {t:.3f} s = {t / numpy:.1f}x import numpy (goal <= 3x)")
    for label, argv in (("hpamd simulate", ["simulate"]), ("hpamd modal", ["modal"])):
        one = median_seconds(HPAMD + argv, args.repeat, dict(env, HPAMD_BLAS_THREADS="1"))
        many = median_seconds(HPAMD + argv, args.repeat,
                              dict(env, HPAMD_BLAS_THREADS="default"))
        print(f"{label}: {one:.3f} s with one BLAS thread, {many:.3f} s with the "
              f"library's default ({many / one:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
