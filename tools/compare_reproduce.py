"""Compare ``hpamd reproduce`` at a git commit with the working tree, byte for byte.

    python tools/compare_reproduce.py [--base COMMIT] [--rtol 1e-12] [--keep DIR]

The base commit is checked out with ``git worktree add`` in a temporary folder
and run with this interpreter (its installed dependencies) and ``PYTHONPATH``
set to that tree, so each side runs its own ``control_design``.  Every CSV
and Markdown file must be byte-identical; a differing line is printed with
both versions.  Figures (PNG) and the HTML page are compared too and listed,
but only CSV and Markdown decide the exit status (0: identical, 1: differ).
With ``--rtol``, CSV numbers within that relative tolerance plus one unit of
their last printed digit count as equal (the report prints 10 significant
digits: round-off can flip the last one).
With ``--renames``, the base's former signal names and metric keys (before
the signal vocabulary of ``control_design.signals``) are renamed in its CSV
and Markdown first: then only the names may have changed, not a number.
A base that stops where scipy refuses an LQR design is mended first
(:data:`BASE_MENDS`), and the run says so.
"""

from __future__ import annotations

import argparse
import csv
import decimal
import difflib
import io
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = (".csv", ".md")

#: Former names -> names (patterns): the metric keys, then the CSV columns.
RENAMES = (
    (r"roof_abs_accel_peak_m_s2", "roof_absolute_acceleration_peak_m_s2"),
    (r"roof_disp_peak_m", "roof_displacement_peak_m"),
    (r"(?<![A-Za-z0-9])power_peak_w", "hydraulic_power_peak_w"),
    (r"(?<![A-Za-z0-9_])force_peak_(n|kgf)(?![A-Za-z0-9])", r"actuator_force_peak_\1"),
    (r"drift_peak_(\d+)_m", r"drift_\1_peak_m"),
    (r"(?<![A-Za-z0-9_])force_(n|kgf)(?=,|$)", r"actuator_force_\1"),
    (r"_roof_abs_accel(?=,|$)", "_roof_absolute_acceleration"),
    (r"_roof_disp_s2(?=,|$)", "_roof_displacement_s2"),
)


#: Mends applied to a base's checkout before it runs: (file, old text, new
#: text).  Those bases solved the LQR baseline's full DARE, which an
#: uncentred AMD's stroke makes ill-posed: scipy refuses R = 5.6e-7 of the
#: report's grid on rounding (with two OpenBLAS threads on an AMD EPYC) and
#: the base's ``reproduce`` ends there.  The mend skips a refused design as
#: the base skips one whose gain iteration fails: one LQR design of 29 fewer,
#: so the base does a little less work than it would have done.  Where scipy
#: refuses nothing (a tree with the well-posed LQR), the mend changes nothing.
BASE_MENDS = tuple(
    (path, "            except GainConvergenceError:\n                continue\n"
           "        metrics = batch_metrics(designs, record, \"zoh\")",
     "            except (GainConvergenceError, np.linalg.LinAlgError):\n"
     "                continue\n        metrics = batch_metrics(designs, record, \"zoh\")")
    for path in ("control_design/limit_studies.py", "control_design/studies/baselines.py"))


def mend_base(tree: Path, label: str) -> None:
    """Apply :data:`BASE_MENDS` where the checkout of ``label`` has their text, and say so."""
    for name, old, new in BASE_MENDS:
        path = tree / name
        if path.is_file() and old in (text := path.read_text()):
            path.write_text(text.replace(old, new, 1))
            print(f"{label}: {name} skips an LQR design if scipy refuses it "
                  "(see BASE_MENDS)", flush=True)


def renamed(text: str) -> str:
    """``text`` with the former names of :data:`RENAMES` replaced (line by line)."""
    for old, new in RENAMES:
        text = re.sub(old, new, text, flags=re.MULTILINE)
    return text


def run_reproduce(tree: Path, out: Path, extra=()) -> float:
    """Run ``python -m control_design reproduce`` (and ``extra`` options) from ``tree``; seconds."""
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "control_design", "reproduce", "--quiet",
                    "--out", str(out), *extra], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def _last_digit(text: str) -> float:
    """One unit of the last digit printed in ``text`` (``"0.0285"``: 1e-4)."""
    exponent = decimal.Decimal(text).as_tuple().exponent
    return 10.0 ** exponent if isinstance(exponent, int) else 0.0


def _cell_close(a: str, b: str, rtol: float) -> bool:
    """Equal text, or numbers within ``rtol`` relative plus one unit of the last printed digit.

    The report prints 10 significant digits: two values that differ by
    round-off (1e-16 relative) can round to neighbouring last digits, a
    difference of 1e-10 relative in the text.
    """
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    if math.isnan(x) and math.isnan(y):
        return True
    printed = max(_last_digit(a), _last_digit(b))
    return abs(x - y) <= rtol * max(abs(x), abs(y)) + printed


def csv_close(old: str, new: str, rtol: float) -> bool:
    """Whether two CSV texts have the same cells, numbers equal to ``rtol`` relative."""
    a, b = list(csv.reader(io.StringIO(old))), list(csv.reader(io.StringIO(new)))
    return len(a) == len(b) and all(
        len(r) == len(q) and all(_cell_close(x, y, rtol) for x, y in zip(r, q, strict=True))
        for r, q in zip(a, b, strict=True))


def compare(base: Path, new: Path, renames: bool = False,
            rtol: float = 0.0) -> tuple[list[str], list[str]]:
    """(text differences, other differences) between two output folders.

    With ``rtol`` > 0 a CSV whose numbers agree to ``rtol`` (relative) counts as equal.
    """
    text, other = [], []
    names = sorted({p.relative_to(base) for p in base.rglob("*") if p.is_file()}
                   | {p.relative_to(new) for p in new.rglob("*") if p.is_file()})
    for name in names:
        a, b = base / name, new / name
        bucket = text if name.suffix in TEXT_SUFFIXES else other
        if not a.exists() or not b.exists():
            bucket.append(f"{name}: only in {'working tree' if b.exists() else 'base'}")
            continue
        if a.read_bytes() == b.read_bytes():
            continue
        if name.suffix in TEXT_SUFFIXES:
            old = renamed(a.read_text()) if renames else a.read_text()
            if old == b.read_text() or (rtol > 0 and name.suffix == ".csv"
                                         and csv_close(old, b.read_text(), rtol)):
                continue
            diff = difflib.unified_diff(old.splitlines(), b.read_text().splitlines(),
                                        f"base/{name}", f"new/{name}", n=0, lineterm="")
            bucket.append("\n".join(diff))
        else:
            bucket.append(f"{name}: differs")
    return text, other


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="HEAD", help="commit to compare with (default HEAD)")
    parser.add_argument("--renames", action="store_true",
                        help="rename the base's former signal names and metric keys first")
    parser.add_argument("--rtol", type=float, default=0.0,
                        help="CSV numbers equal to this relative tolerance, plus one unit of "
                             "their last printed digit, count as equal (default 0: "
                             "byte-identical)")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="keep both outputs in DIR/base and DIR/new")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="compare-reproduce-") as tmp:
        tmp = Path(tmp)
        outs = Path(args.keep) if args.keep else tmp
        tree = tmp / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(tree), args.base],
                       cwd=ROOT, check=True)
        mend_base(tree, args.base)
        try:
            t_base = run_reproduce(tree, outs / "base")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT,
                           check=False)
        t_new = run_reproduce(ROOT, outs / "new")
        text, other = compare(outs / "base", outs / "new", args.renames, args.rtol)
    print(f"base {args.base}: {t_base:.1f} s; working tree: {t_new:.1f} s")
    for item in other:
        print(f"(not CSV/Markdown) {item}")
    if text:
        print("CSV/Markdown differences:")
        for item in text:
            print(item)
        return 1
    within = (f" (CSV numbers to {args.rtol:g} relative and one unit of their last printed "
              f"digit)" if args.rtol else "")
    verdict = "equal" if args.rtol else "byte-identical"
    print(f"CSV and Markdown: {verdict}" + (" after the renames" if args.renames else "") + within)
    return 0


if __name__ == "__main__":
    sys.exit(main())
