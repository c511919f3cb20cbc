"""Concurrent writers of one output: outcomes counted over many trials (run on demand).

Two checks, each started as separate processes at the same moment:

* ``hpamd fmu build --out SAME`` with different designs (``--alpha 2`` and
  ``--alpha 4``), ``--trials`` times: each trial must end with one complete,
  matching pair (the structure FMU's ``alpha`` and the controller FMU's gain
  from the same design), every process either exit 0 or exit 2 with the
  one-line "another hpamd process is writing it", and no temporary file left;
* ``control_design.files.atomic_directory`` on one folder by two processes
  that finish at the same moment, ``--dir-trials`` times: the folder always
  holds one writer's complete content, the other writer either succeeded
  before or after it or was refused, and no ``.tmp``/``.old`` folder is left.

Prints the counts of each outcome and the mean wall time of a trial.

Usage: ``python tools/stress_concurrent_outputs.py [--trials N] [--dir-trials N]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import control_design as cd

HPAMD = [sys.executable, "-m", "control_design"]


def _starts(fmu: Path) -> dict[str, str]:
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for var in root.iter("ScalarVariable"):
        for child in var:
            if "start" in child.attrib:
                out[var.attrib["name"]] = child.attrib["start"]
    return out


def fmu_trials(n: int) -> None:
    gains = {a: float(cd.design_controller(cd.HPAMDModel(alpha=a), r_paper=cd.PAPER_CASES[int(a)]
                                           ).gain.ravel()[0])
             for a in (2.0, 4.0)}
    outcomes: dict[str, int] = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hpamd_pair_") as tmp:
        out = Path(tmp) / "fmus"
        for _ in range(n):
            procs = [subprocess.Popen(HPAMD + ["fmu", "build", "--out", str(out), "--alpha",
                                               str(a)], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True) for a in (2, 4)]
            results = [(p.wait(), p.stderr.read()) for p in procs]
            codes = tuple(sorted(c for c, _ in results))
            busy = all(c == 0 or (c == 2 and "another hpamd process" in e
                                  and e.count("\n") == 1) for c, e in results)
            alpha = float(_starts(out / "HPAMDStructure.fmu")["alpha"])
            gain = float(_starts(out / "HPAMDController.fmu")["gain_roof_velocity"])
            matched = abs(gain - gains[alpha]) <= 1e-9 * abs(gains[alpha])
            left = [p.name for p in Path(tmp).rglob(".*")]
            key = (f"exits {codes}, {'clean' if busy else 'UNEXPECTED ERROR'}, "
                   f"{'matched pair' if matched else 'MIXED PAIR'}, "
                   f"{'no temporaries' if not left else 'LEFT ' + ','.join(left)}")
            outcomes[key] = outcomes.get(key, 0) + 1
    wall = (time.perf_counter() - t0) / max(n, 1)
    print(f"fmu build --out SAME, {n} trials of two processes ({wall:.1f} s per trial):")
    for key, count in sorted(outcomes.items()):
        print(f"  {count:4d}  {key}")


def _writer(out: str, tag: str, start, queue) -> None:
    from control_design.files import OutputBusyError, atomic_directory

    start.wait()
    try:
        with atomic_directory(out) as tmp:
            for name in ("a.txt", "b.txt", "c.txt"):
                (tmp / name).write_text(tag, encoding="utf-8")
        queue.put((tag, "ok"))
    except OutputBusyError:
        queue.put((tag, "busy"))
    except Exception as exc:  # noqa: BLE001 - counted, not hidden
        queue.put((tag, f"ERROR {type(exc).__name__}: {exc}"))


def dir_trials(n: int) -> None:
    ctx = mp.get_context("fork")
    outcomes: dict[str, int] = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hpamd_dir_") as tmp:
        out = Path(tmp) / "out"
        for _ in range(n):
            start, queue = ctx.Event(), ctx.Queue()
            procs = [ctx.Process(target=_writer, args=(str(out), tag, start, queue))
                     for tag in ("A", "B")]
            for p in procs:
                p.start()
            start.set()
            for p in procs:
                p.join(30)
            results = sorted(queue.get(timeout=5) for _ in procs)
            contents = {(out / f).read_text(encoding="utf-8") for f in ("a.txt", "b.txt",
                                                                         "c.txt")}
            left = [p.name for p in Path(tmp).iterdir() if p.name.startswith(".")]
            key = (f"{'/'.join(r for _, r in results)}, "
                   f"{'one writer complete' if len(contents) == 1 else 'MIXED'}, "
                   f"{'no temporaries' if not left else 'LEFT ' + ','.join(left)}")
            outcomes[key] = outcomes.get(key, 0) + 1
    wall = (time.perf_counter() - t0) / max(n, 1)
    print(f"atomic_directory, {n} trials of two processes finishing together "
          f"({1e3 * wall:.0f} ms per trial):")
    for key, count in sorted(outcomes.items()):
        print(f"  {count:4d}  {key}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--dir-trials", type=int, default=200)
    opts = ap.parse_args()
    dir_trials(opts.dir_trials)
    fmu_trials(opts.trials)
    return 0


if __name__ == "__main__":
    sys.exit(main())
