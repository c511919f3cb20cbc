"""Run every benchmark in this folder (``make bench``); each prints its figures.

Each script runs in its own interpreter, so that one's ``sys.exit`` (or its
BLAS threads and imports) does not stop or skew the next; the exit status is
that of the first failing script, after all have run.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    failed = []
    for script in sorted(here.glob("bench_*.py")):
        print(f"== {script.name}", flush=True)
        code = subprocess.run([sys.executable, str(script)], check=False).returncode
        if code:
            print(f"== {script.name}: exit status {code}", flush=True)
            failed.append((script.name, code))
    print(f"== {len(failed)} of {len(sorted(here.glob('bench_*.py')))} benchmarks failed"
          if failed else "== every benchmark ran", flush=True)
    sys.exit(failed[0][1] if failed else 0)
