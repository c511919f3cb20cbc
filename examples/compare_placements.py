"""Where to put the AMD: on the roof or a lower floor, for two example buildings.

For the three- and twenty-storey shear buildings of ``examples/buildings/``,
design the eq. (18) output feedback (each AMD's floor velocity and its own
velocity) with the same control weight R for the AMD on the roof and on a
lower floor, and compare the closed loop's first-mode damping (sampled data,
zoh) and the El Centro 1940 peaks against the uncontrolled building (linear
loops: no actuator limits, which these forces would exceed for a real
actuator).

Run:  ``python examples/compare_placements.py [--json]``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from control_design.building_file import load_building
from control_design.gain import design_controller
from control_design.metrics import AMD_KEYS, METRIC_KEYS
from control_design.model import HPAMDModel
from control_design.modes import closed_loop_modes
from control_design.records import load_record
from control_design.response import response_metrics, simulate

HERE = Path(__file__).resolve().parent

#: file -> (the lower floor, counted down from the roof (1 = roof), R in SI).
#: R is the same for both placements, so the two designs weigh the actuator
#: effort alike; each is about the R that gives the roof AMD its largest
#: first-mode damping (a scan of R by decades and half-decades: 1e-8 gives
#: 8.0 % for three storeys, 1e-9 gives 9.4 % for twenty; much smaller R
#: destabilises the sampled loop).
CASES = {
    "three_storey.toml": (2, 1e-8),
    "twenty_storey.toml": (6, 1e-9),
}
DT = 0.01


def compare(path: Path, floor: int, r: float, record=None) -> list[dict]:
    """The roof (floor 1) and ``floor`` placements of the file's AMD: damping and peaks."""
    building = load_building(path)
    record = load_record("elcentro") if record is None else record
    rows = []
    for level in (1, floor):
        model = HPAMDModel(building=building, floor=level)
        design = design_controller(model, r=r, dt=DT)
        modal = closed_loop_modes(design, "zoh")
        bare = simulate(None, record, "zoh", model=model, dt=DT)
        metrics = response_metrics(simulate(design, record, "zoh"), bare)
        rows.append({
            "building": building.name, "n_floors": building.n_floors, "amd_floor": level,
            "outputs": design.outputs, "r_si": r,
            "first_mode_hz": modal.modes[0].frequency_hz,
            "first_mode_damping": modal.modes[0].damping_ratio,
            "stable": bool(modal.stable),
            "controlled": metrics["controlled"], "uncontrolled": metrics["uncontrolled"],
            "reduction": metrics["reduction"],
        })
    return rows


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    record = load_record("elcentro")
    rows = [row for name, (floor, r) in CASES.items()
            for row in compare(HERE / "buildings" / name, floor, r, record)]
    if args.json:
        print(json.dumps(rows, indent=2))
        return rows
    # The structure's metrics (reductions against the uncontrolled building) and the
    # peak actuator force, named as control_design.metrics names them.
    keys = [k for k in METRIC_KEYS if k not in AMD_KEYS]
    force = next(k for k in AMD_KEYS if k.endswith("_peak_n"))
    print(f"{'building':15s} {'AMD floor':>13s} {'mode 1':>8s} {'damping':>8s}  "
          + "  ".join(f"{k:>26s}" for k in keys) + f"  {force:>14s}")
    for row in rows:
        n, f = row["n_floors"], row["amd_floor"]
        level = "roof" if f == 1 else f"{f} = floor_{n + 1 - f}"
        print(f"{row['building']:15s} {level:>13s} {row['first_mode_hz']:6.3f}Hz "
              f"{100 * row['first_mode_damping']:7.2f}%  "
              + "  ".join(f"{100 * row['reduction'][k]:25.1f}%" for k in keys)
              + f"  {row['controlled'][force]:14.4g}")
    print("(reductions against the uncontrolled building under El Centro 1940 N-S)")
    return rows


if __name__ == "__main__":
    main()
