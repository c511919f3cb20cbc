"""Run the native FMU pair's aarch64 and win64 binaries under emulation against linux64.

    python tests/hpamd_fmu/emulated_platforms.py [--duration S]      (make crosscheck)

The pair (FMI 2.0, the paper's design, the shipped binaries) is unzipped into a
folder with a non-ASCII name, and the project's C host (examples/c_host) runs
the coupled loop over El Centro at h = 1 ms on each platform: natively
(linux64), under Debian's qemu-user-static with libc6-arm64-cross
(aarch64-linux) and under wine64 (win64; the host built with zig for
x86_64-windows-gnu, the folder given as a Z: drive path).  Every value of
every step is compared as IEEE 754 bits.  Prints one line per platform and
exits 1 if any differs; a platform whose emulator is missing is reported as
skipped with the reason.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HOST = ROOT / "examples" / "c_host" / "fmu_host.c"
QEMU = "qemu-aarch64-static"
ARM_SYSROOT = Path("/usr/aarch64-linux-gnu")


def _zig(target: str, out: Path) -> list[str]:
    return [sys.executable, "-m", "ziglang", "cc", "-target", target, "-O2", "-o", str(out),
            str(HOST)] + (["-lshell32"] if "windows" in target else ["-ldl", "-lm"])


EMULATED = ("aarch64-linux", "win64")


def platforms(work: Path, emulated=EMULATED) -> dict:
    """platform -> (command prefix, folder argument style) or the reason it cannot run,
    for linux64 and the ``emulated`` platforms."""
    out: dict = {}
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc:
        exe = work / "host_linux64"
        subprocess.run([cc, "-O2", "-o", str(exe), str(HOST), "-ldl", "-lm"], check=True)
        out["linux64"] = ([str(exe)], "posix")
    else:
        out["linux64"] = "no C compiler"
    try:
        import ziglang  # noqa: F401
    except ImportError:
        out["aarch64-linux"] = out["win64"] = "the ziglang package is not installed"
        return out
    if "aarch64-linux" not in emulated:
        pass
    elif shutil.which(QEMU) and (ARM_SYSROOT / "lib").is_dir():
        exe = work / "host_aarch64"
        subprocess.run(_zig("aarch64-linux-gnu.2.17", exe), check=True, capture_output=True)
        out["aarch64-linux"] = ([QEMU, "-L", str(ARM_SYSROOT), str(exe)], "posix")
    else:
        out["aarch64-linux"] = (f"no {QEMU} or no {ARM_SYSROOT} (Debian: qemu-user-static, "
                                "libc6-arm64-cross)")
    wine = shutil.which("wine64") or shutil.which("wine")
    if "win64" not in emulated:
        pass
    elif wine:
        exe = work / "host_win64.exe"
        subprocess.run(_zig("x86_64-windows-gnu", exe), check=True, capture_output=True)
        out["win64"] = ([wine, str(exe)], "wine")
    else:
        out["win64"] = "no wine64 (Debian: wine64)"
    return out


def _ground(duration: float, h: float) -> str:
    sys.path[:0] = [str(ROOT)]
    from control_design.records import load_record, resample

    accel = resample(load_record("elcentro"), h).accel[:-1]
    n = accel.size if duration <= 0 else min(accel.size, round(duration / h))
    return "\n".join(repr(float(w)) for w in accel[:n]) + "\n"


def crosscheck(duration: float = 0.0, h: float = 0.001, emulated=EMULATED) -> dict:
    sys.path[:0] = [str(ROOT)]
    import control_design as cd
    from hpamd_fmu.build import build_fmus

    report: dict = {"step": h, "platforms": {}}
    with tempfile.TemporaryDirectory(prefix="hpamd_cross_") as tmp:
        work = Path(tmp)
        folder = work / "Projekte" / "Gebäude"
        design = cd.design_controller(cd.HPAMDModel(4, 400.0), r_paper=6e-7, dt=0.01)
        built = build_fmus(design, work / "fmus", force_limit=14709.975)
        dirs, guids = {}, {}
        for name, fmu in (("controller", built.controller), ("structure", built.structure)):
            dirs[name] = folder / name
            with zipfile.ZipFile(fmu) as z:
                z.extractall(dirs[name])
                text = z.read("modelDescription.xml").decode()
            guids[name] = text.split('guid="', 1)[1].split('"', 1)[0]
        ground = _ground(duration, h)
        report["steps"] = ground.count("\n")
        reference = None
        for platform, how in platforms(work, emulated).items():
            if isinstance(how, str):
                report["platforms"][platform] = {"result": "skipped", "reason": how}
                continue
            prefix, style = how

            def arg(p: Path, style=style) -> str:
                return "Z:" + str(p).replace("/", "\\") if style == "wine" else str(p)

            cmd = prefix + ["--loop", arg(dirs["controller"]), guids["controller"],
                            arg(dirs["structure"]), guids["structure"], repr(h), "bits"]
            env = {**os.environ, "WINEDEBUG": "-all"}
            start = time.perf_counter()
            run = subprocess.run(cmd, input=ground, capture_output=True, text=True, env=env,
                                 errors="replace",
                                 timeout=3600)
            seconds = time.perf_counter() - start
            lines = run.stdout.splitlines()
            entry = {"seconds": round(seconds, 1), "steps": len(lines)}
            if run.returncode != 0 or len(lines) != report["steps"]:
                entry.update(result="failed", returncode=run.returncode,
                             stderr=run.stderr[-1500:])
            elif reference is None:
                reference = lines
                entry["result"] = "reference"
            else:
                diff = next((i for i, (a, b) in enumerate(zip(lines, reference, strict=True))
                             if a != b), None)
                entry["result"] = ("identical bits" if diff is None
                                   else f"differs from step {diff + 1}")
            report["platforms"][platform] = entry
    return report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.0,
                        help="seconds of El Centro (default: the whole record)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    report = crosscheck(args.duration)
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(f"{report['steps']} coupled steps of {report['step']} s, El Centro, paper's design")
        for platform, entry in report["platforms"].items():
            detail = entry.get("reason") or f"{entry['steps']} steps, {entry['seconds']} s"
            print(f"  {platform:14s} {entry['result']}: {detail}")
    bad = [p for p, e in report["platforms"].items()
           if e["result"] not in ("reference", "identical bits", "skipped")]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
