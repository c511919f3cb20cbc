"""FMI 3.0 against FMI 2.0: cost per coupled step, same run (`python benchmarks/bench_fmi3.py`).

Pairs, built here from the same design (α = 4, Δt = 10 ms, h = 1 ms):

* ``native``: the C core behind the FMI 2.0 layer and behind the FMI 3.0 layer;
* ``python-controller``: the pythonfmu controller (FMI 2.0) and the
  pythonfmu3 controller (FMI 3.0), each with the native structure of its version.

Hosts that run both versions: the project's fmpy master
(``hpamd_fmu.hosts.fmpy_master``: FMU2Slave or FMU3Slave with raw ctypes
calls), the FMU container run by ``fmpy.simulate_fmu`` and Ecos (from an SSP
file).  Each figure is the host's own loop time over El Centro (31,180
coupled steps), best of ``--repeat`` runs (the versions alternating); the ratio FMI 3.0 / FMI 2.0 is
printed per host and pair.  libcosim runs FMI 2.0 only.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import control_design as cd  # noqa: E402
from hpamd_fmu.build import build_fmus  # noqa: E402
from hpamd_fmu.hosts import host_unavailable, run_host  # noqa: E402

H = 0.001
HOSTS = ("fmpy", "container", "ecos")


def build_pairs(folder: Path) -> dict:
    design = cd.design_controller(cd.HPAMDModel(4, 400), r_paper=6e-7, dt=0.01)
    pairs = {}
    for version, platform in ((2, "linux64"), (3, "x86_64-linux")):
        native = build_fmus(design, folder / f"native{version}", platforms=[platform],
                            fmi_version=version)
        python = build_fmus(design, folder / f"python{version}", kind="python",
                            platforms=[platform], fmi_version=version)
        pairs[("native", version)] = (native.controller, native.structure)
        pairs[("python-controller", version)] = (python.controller, native.structure)
    return pairs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    ground = cd.resample(cd.load_record("elcentro"), H).accel[:-1]
    rows = []
    with tempfile.TemporaryDirectory(prefix="hpamd_bench_fmi3_") as tmp:
        pairs = build_pairs(Path(tmp))
        for host in HOSTS:
            reason = host_unavailable(host)
            if reason:
                print(f"{host}: skipped ({reason})", file=sys.stderr)
                continue
            for pair in ("native", "python-controller"):
                # The versions alternate, so that a change of the shared
                # machine's load between runs hits both alike; best of each.
                us = {2: float("inf"), 3: float("inf")}
                for _ in range(args.repeat):
                    for version in (2, 3):
                        ctrl, struct = pairs[(pair, version)]
                        us[version] = min(us[version], run_host(host, ctrl, struct, ground, H)
                                          .info["us_per_step"])
                rows.append({"host": host, "pair": pair, "fmi2_us_per_step": us[2],
                             "fmi3_us_per_step": us[3], "ratio_fmi3_fmi2": us[3] / us[2]})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"{'host':10s} {'pair':18s} {'FMI 2.0 µs':>11s} {'FMI 3.0 µs':>11s} "
              f"{'3.0/2.0':>8s}")
        for r in rows:
            print(f"{r['host']:10s} {r['pair']:18s} {r['fmi2_us_per_step']:11.2f} "
                  f"{r['fmi3_us_per_step']:11.2f} {r['ratio_fmi3_fmi2']:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
