"""How long the CLI takes to refuse bad or oversized input (run on demand).

Each example runs as its own ``hpamd`` process (the user's view: start-up
included), under a wall-clock timeout and an address-space limit so that an
input that slips through cannot take the shared machine down.  For each it
prints the wall time, the exit status and the last line of stderr, and a
verdict:

* ``refused``: exit 2 and one line ``hpamd: error: ...``, no traceback;
* ``TRACEBACK``, ``TIMEOUT``, ``exit N``: not a clean refusal;
* ``ok`` for the examples expected to succeed (marked ``expect=0``).

The comparison figure is ``hpamd --help`` (interpreter start-up and imports
only): a refusal that costs about the same did no work.  ``--in-process``
then times each refusal again as a call of ``control_design.cli.main`` in
this process (imports done once): the time the checks take, without the
interpreter's start-up, against the same call of ``main(["--help"])``.

Usage: ``python tools/stress_refusals.py [--timeout S] [--mem-gb G] [--only TEXT]
[--big] [--in-process]`` (``--big`` adds the 200 MB record).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HPAMD = [sys.executable, "-m", "control_design"]

STUDY_HEAD = '[study]\nname = "s"\n'
ELCENTRO = '[[records]]\nkind = "elcentro"\n'


def _study(grid: str, records: str = ELCENTRO, head: str = STUDY_HEAD) -> str:
    return f"{head}\n[grid]\n{grid}\n\n{records}"


def _kt(extra: str) -> str:
    return f'[[records]]\nkind = "kanai-tajimi"\nseed = 1\ns0 = 0.01\n{extra}\n'


def _files(tmp: Path, big: bool) -> dict[str, Path]:
    files = {
        "grid1e9.toml": _study('r_paper = {geomspace = [1e-7, 1e-5], num = 1000000000}\n'
                               'alpha = 4'),
        "grid1e9cube.toml": _study('r_paper = {geomspace = [1e-7, 1e-5], num = 1000}\n'
                                   'alpha = {linspace = [1, 4], num = 1000}\n'
                                   'mass = {linspace = [100, 400], num = 1000}'),
        "grid1e6.toml": _study('r_paper = {geomspace = [1e-7, 1e-5], num = 1000}\n'
                               'alpha = {linspace = [1, 4], num = 1000}'),
        "ktcount.toml": _study("r_paper = 1e-6\nalpha = 4", _kt("count = 1000000000")),
        "ktduration.toml": _study("r_paper = 1e-6\nalpha = 4",
                                  _kt("count = 1\nduration = 1e9")),
        "ktdt.toml": _study("r_paper = 1e-6\nalpha = 4", _kt("count = 1\ndt = 1e-9")),
        "pga1e300.toml": _study("r_paper = 1e-6\nalpha = 4",
                                '[[records]]\nkind = "elcentro"\npga = 1e300\n'),
        "deep.toml": "a = " + "[" * 50_000 + "]" * 50_000 + "\n",
        "bomb.yaml": "\n".join(
            ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
            + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
            + ["grid: *a8"]) + "\n",
        "steps.csv": "time_s,accel_g\n0,0.1\n1e6,0.2\n2e6,0.1\n",
        "huge.csv": "time_s,accel_g\n0,0.1\n1e308,0.2\n",
        "g1e307.csv": "time_s,accel_g\n0,1e307\n0.02,-1e307\n0.04,0.5\n",
        "dt1e308.AT2": "PEER\nevent\nACCELERATION TIME SERIES IN UNITS OF G\n"
                       "NPTS=    3, DT= 1e308 SEC\n0.1 0.2 0.1\n",
        "one.AT2": "PEER\nevent\nACCELERATION TIME SERIES IN UNITS OF G\n"
                   "NPTS=    1, DT= .01 SEC\n0.1\n",
    }
    for n in (500, 3000, 100_000):  # uniform shear buildings, SI, with their AMD
        files[f"floors{n}.toml"] = (
            f"mass = [{', '.join(['1000.0'] * n)}]\n"
            f"storey_stiffness = [{', '.join(['2e6'] * n)}]\n"
            f"damping_ratios = [{', '.join(['0.02'] * n)}]\n"
            "[amd]\nalpha = 4.0\nmass = 40.0\n")
    files["huge_rec.toml"] = _study("r_paper = 1e-6\nalpha = 4",
                                    '[[records]]\nkind = "file"\npath = "huge.csv"\n')
    files["at2_rec.toml"] = _study("r_paper = 1e-6\nalpha = 4",
                                   '[[records]]\nkind = "file"\npath = "dt1e308.AT2"\n')
    out = {}
    for name, text in files.items():
        (tmp / name).write_text(text, encoding="utf-8")
        out[name] = tmp / name
    if big:
        path = tmp / "big.csv"
        with path.open("w", encoding="utf-8") as f:
            f.write("time_s,accel_g\n")
            row = "".join(f"{k * 0.001:.3f},0.1\n" for k in range(100_000))
            for _ in range(200 * 1024 * 1024 // len(row) + 1):
                f.write(row)  # times repeat: the reader should refuse on size first
        out["big.csv"] = path
    return out


def examples(f: dict[str, Path], big: bool) -> list[tuple[str, list[str], int]]:
    ex = [
        ("--help (start-up only)", ["--help"], 0),
        ("simulate --dt 1e-9", ["simulate", "--dt", "1e-9"], 2),
        ("cosim --step 1e-9", ["cosim", "--step", "1e-9"], 2),
        ("modal --delay 1000", ["modal", "--delay", "1000"], 2),
        ("modal --delay 10", ["modal", "--delay", "10"], 2),
        ("modal --evaluation cosim --step 1e-7",
         ["modal", "--evaluation", "cosim", "--step", "1e-7"], 2),
        ("study validate: KT count 1e9", ["study", "validate", str(f["ktcount.toml"])], 2),
        ("study validate: KT duration 1e9",
         ["study", "validate", str(f["ktduration.toml"])], 2),
        ("study validate: KT dt 1e-9", ["study", "validate", str(f["ktdt.toml"])], 2),
        ("study validate: grid num 1e9", ["study", "validate", str(f["grid1e9.toml"])], 2),
        ("study validate: 1000^3 grid", ["study", "validate", str(f["grid1e9cube.toml"])], 2),
        ("study run: 1e6-case grid", ["study", "run", str(f["grid1e6.toml"]), "--quiet",
                                      "--out", str(f["grid1e6.toml"].parent / "o6")], 2),
        ("study validate: YAML alias bomb", ["study", "validate", str(f["bomb.yaml"])], 2),
        ("study validate: TOML 50,000 deep", ["study", "validate", str(f["deep.toml"])], 2),
        ("simulate: record 1e6 s step", ["simulate", "--record", str(f["steps.csv"])], 2),
        ("simulate: record 0 / 1e308", ["simulate", "--record", str(f["huge.csv"])], 2),
        ("study validate: record 0 / 1e308",
         ["study", "validate", str(f["huge_rec.toml"])], 2),
        ("simulate: AT2 DT=1e308", ["simulate", "--record", str(f["dt1e308.AT2"])], 2),
        ("study validate: AT2 DT=1e308", ["study", "validate", str(f["at2_rec.toml"])], 2),
        ("modal --delay nan", ["modal", "--delay", "nan"], 2),
        ("modal --delay nan --json", ["modal", "--delay", "nan", "--json"], 2),
        ("study run --timeout nan", ["study", "run", str(f["pga1e300.toml"]), "--timeout",
                                     "nan", "--scheduler", "tcp://127.0.0.1:1"], 2),
        ("study run --timeout -1", ["study", "run", str(f["pga1e300.toml"]), "--timeout",
                                    "-1", "--scheduler", "tcp://127.0.0.1:1"], 2),
        ("simulate --pga 1e300", ["simulate", "--pga", "1e300"], 2),
        ("simulate --noise 1e300", ["simulate", "--noise", "1e300"], 2),
        ("simulate: record of 1e307 g", ["simulate", "--record", str(f["g1e307.csv"])], 2),
        ("study run: pga = 1e300", ["study", "run", str(f["pga1e300.toml"]), "--quiet",
                                    "--no-plot", "--out",
                                    str(f["pga1e300.toml"].parent / "o300")], 2),
        ("simulate --dt 1e300", ["simulate", "--dt", "1e300"], 2),
        ("simulate --noise -0.01", ["simulate", "--noise", "-0.01"], 2),
        ("simulate --noise 0.01 --seed -1",
         ["simulate", "--noise", "0.01", "--seed", "-1"], 2),
        ("modal --delay 1e300", ["modal", "--delay", "1e300"], 2),
        ("study run --scheduler bogus", ["study", "run", str(f["pga1e300.toml"]),
                                         "--scheduler", "bogus", "--timeout", "0.5"], 2),
        ("modal --r-paper -6e-7", ["modal", "--r-paper", "-6e-7"], 2),
        ("simulate: one-sample AT2", ["simulate", "--record", str(f["one.AT2"])], 2),
        ("simulate --history ''", ["simulate", "--history", ""], 2),
        ("study run --workers 3 (local)", ["study", "run", str(f["pga1e300.toml"]),
                                           "--workers", "3", "--scheduler", "local",
                                           "--out", str(f["pga1e300.toml"].parent / "ow")],
         2),
    ]
    ex += [
        ("simulate --peak-step 1e-6", ["simulate", "--peak-step", "1e-6"], 2),
        ("simulate --peak-step 1e-9", ["simulate", "--peak-step", "1e-9"], 2),
        *[(f"{' '.join(cmd)}: {n} floors", [*cmd, "--structure", str(f[f"floors{n}.toml"]),
                                             "--r-paper", "6e-7"], 2)
          for n, cmds in ((3000, (["modal"], ["simulate"], ["fmu", "build"], ["cosim"])),
                          (100_000, (["modal"],)), (500, (["fmu", "build"], ["cosim"])))
          for cmd in cmds],
    ]
    if big:
        ex.append(("simulate: 200 MB record", ["simulate", "--record", str(f["big.csv"])], 2))
    return ex


def _limit(mem_bytes: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
    return apply


def run_one(argv: list[str], timeout: float, mem_bytes: int) -> tuple[float, int | None, str]:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(HPAMD + argv, capture_output=True, text=True, timeout=timeout,
                              preexec_fn=_limit(mem_bytes), env=env)
    except subprocess.TimeoutExpired:
        return time.perf_counter() - t0, None, ""
    return time.perf_counter() - t0, proc.returncode, proc.stdout + "\n" + proc.stderr


def verdict(code: int | None, output: str, expect: int) -> str:
    if code is None:
        return "TIMEOUT"
    if "Traceback" in output:
        return "TRACEBACK"
    if expect == 0:
        return "ok" if code == 0 else f"exit {code}"
    errors = [ln for ln in output.splitlines() if ln.startswith("hpamd: error:")]
    if code == 2 and len(errors) == 1:
        return "refused"
    return f"exit {code}"


def in_process(files: dict[str, Path], big: bool, labels: set[str]) -> None:
    """Time the refused examples as ``main(argv)`` calls, after one warm-up."""
    import contextlib
    import io

    from control_design.cli import main as hpamd

    def call(argv):
        sink = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            code = hpamd(argv)
        return time.perf_counter() - t0, code

    call(["--help"])  # imports, entry points
    base, _ = call(["--help"])
    print(f"\nin process: main(['--help']) {1e3 * base:.0f} ms")
    worst = (0.0, "")
    for label, argv, _ in examples(files, big):
        if label not in labels:
            continue
        t, code = call(argv)
        worst = max(worst, (t, label))
        print(f"  {label:40s} {1e3 * t:8.0f} ms  exit {code}")
    print(f"slowest in-process refusal: {1e3 * worst[0]:.0f} ms ({worst[1]})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--mem-gb", type=float, default=3.0)
    ap.add_argument("--only", default=None, help="run the examples whose label has TEXT")
    ap.add_argument("--big", action="store_true", help="also the 200 MB record")
    ap.add_argument("--in-process", action="store_true",
                    help="also time each refused example as a main() call in this process")
    opts = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hpamd_refusals_"))
    try:
        files = _files(tmp, opts.big)
        rows = []
        for label, argv, expect in examples(files, opts.big):
            if opts.only and opts.only not in label:
                continue
            t, code, output = run_one(argv, opts.timeout, int(opts.mem_gb * 2 ** 30))
            last = next((ln for ln in reversed(output.splitlines()) if ln.strip()), "")
            rows.append((label, t, code, verdict(code, output, expect), last))
            print(f"{label:40s} {t:7.2f} s  {str(code):>4s}  {rows[-1][3]:9s}  {last[:150]}",
                  flush=True)
        base = rows[0][1] if rows and rows[0][0].startswith("--help") else None
        refused = [r for r in rows[1:] if r[3] == "refused"]
        if base and refused:
            worst = max(refused, key=lambda r: r[1])
            print(f"\n{len(refused)}/{len(rows) - 1} refused cleanly; slowest refusal "
                  f"{worst[1]:.2f} s ({worst[0]}), start-up alone {base:.2f} s "
                  f"(ratio {worst[1] / base:.2f})")
        if opts.in_process and refused:
            in_process(files, opts.big, {r[0] for r in refused})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
