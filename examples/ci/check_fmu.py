"""A user's CI check of the HP-AMD FMUs, with fmpy only (besides building them).

1. build both FMUs for the paper's α = 4 design (``hpamd fmu build``);
2. validate them with ``fmpy.validation.validate_fmu`` (no problem allowed);
3. co-simulate El Centro 1940 with fmpy (h = 1 ms, τ = 1 ms), once with the
   design's gains and once with the gains set to zero through the FMU's
   parameters (the AMD riding passively);
4. check the peaks against bounds: the controller must cut the peak roof
   displacement by at least ``MIN_REDUCTION`` and stay within the actuator's
   1500 kgf.

Exit status 0 when every check passes, 1 otherwise (each failure printed).

    python examples/ci/check_fmu.py [--out fmus]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from fmpy.validation import validate_fmu

from control_design.records import load_record, resample
from hpamd_fmu.hosts import run_host

#: Measured: 0.0209 m controlled against 0.0480 m with zero gains (56 %).
MIN_REDUCTION = 0.40
FORCE_LIMIT_KGF = 1500.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="fmus", help="where to build the FMUs")
    args = parser.parse_args(argv)
    out = Path(args.out)
    subprocess.run([sys.executable, "-m", "control_design", "fmu", "build", "--out", str(out)],
                   check=True)
    ctrl, struct = out / "HPAMDController.fmu", out / "HPAMDStructure.fmu"
    failures = []
    for fmu in (ctrl, struct):
        problems = validate_fmu(str(fmu))
        failures += [f"{fmu.name}: {p}" for p in problems]
    h = 0.001
    ground = resample(load_record("elcentro"), h).accel[:-1]
    on = run_host("fmpy", ctrl, struct, ground, h, controller_values={"delay": 0.001})
    off = run_host("fmpy", ctrl, struct, ground, h,
                   controller_values={"gain_roof_velocity": 0.0, "gain_amd_velocity": 0.0})
    reduction = 1 - on.metrics["roof_disp_peak_m"] / off.metrics["roof_disp_peak_m"]
    print(f"roof displacement peak: {on.metrics['roof_disp_peak_m']:.4f} m controlled, "
          f"{off.metrics['roof_disp_peak_m']:.4f} m with zero gains ({100 * reduction:.1f} % less)")
    print(f"force peak: {on.metrics['force_peak_kgf']:.1f} kgf")
    if reduction < MIN_REDUCTION:
        failures.append(f"roof displacement reduced by {100 * reduction:.1f} % < "
                        f"{100 * MIN_REDUCTION:.0f} %")
    if on.metrics["force_peak_kgf"] > FORCE_LIMIT_KGF * (1 + 1e-12):
        failures.append(f"force peak {on.metrics['force_peak_kgf']:.1f} kgf > {FORCE_LIMIT_KGF}")
    for f in failures:
        print(f"FAIL: {f}")
    print("all checks passed" if not failures else f"{len(failures)} check(s) failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
