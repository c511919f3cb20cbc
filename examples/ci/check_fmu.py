"""A user's CI check of built HP-AMD FMUs, with fmpy alone (no hpamd import).

1. validate both FMUs with ``fmpy.validation.validate_fmu`` (no problem allowed);
2. co-simulate them with fmpy's ``FMU2Slave`` (a Jacobi master, step h = the
   FMUs' DefaultExperiment step) under a ground motion, once with the
   design's gains and once with the gains set to zero through the
   controller's parameters (the AMD riding passively);
3. check the peaks against bounds: the controller must cut the peak roof
   displacement by at least ``MIN_REDUCTION`` and keep the force within
   ``--max-force`` (default: the controller's ``force_limit``, which must then
   be finite: a build without a force limit is reported, since no force could
   fail the check);
4. check that both FMUs carry a binary for every platform users run them on
   (linux64, aarch64-linux, win64, darwin64).

The ground motion is a two-column CSV (time in s, acceleration in m/s²), e.g.
the El Centro 1940 N-S record shipped with the toolbox
(``control_design/data/elcentro_1940_ns.csv``; see its header for units).

Exit status 0 when every check passes, 1 otherwise (each failure printed).

    python check_fmu.py fmus/HPAMDController.fmu fmus/HPAMDStructure.fmu --record elcentro.csv
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import zipfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

#: Measured on the paper's α = 4 design under El Centro: 0.0209 m controlled
#: against 0.0480 m with zero gains (56 % less).
MIN_REDUCTION = 0.40
#: The binary folders every FMU must carry (FMI 2.0 names; aarch64-linux is FMI 3.0's).
PLATFORMS = {"linux64": ".so", "aarch64-linux": ".so", "win64": ".dll", "darwin64": ".dylib"}
#: Units of the record's second column, in m/s², by the header word that names them.
UNITS = {"g": 9.80665, "m/s2": 1.0, "m/s^2": 1.0, "cm/s2": 0.01, "gal": 0.01}


def read_record(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Time and ground acceleration (m/s²) of a two-column CSV; units from a '# ... units' line."""
    scale = 1.0
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") and "unit" in line.lower():
                for word, factor in UNITS.items():
                    if f" {word}" in line.lower().replace("(", " ").replace(")", " "):
                        scale = factor
    data = np.genfromtxt(path, delimiter=",", comments="#", invalid_raise=True)
    data = data[~np.isnan(data).any(axis=1)]  # a header row of names
    return data[:, 0], data[:, 1] * scale


class Slave:
    """One co-simulation FMU, its variables by name."""

    def __init__(self, path: str, workdir: str, start: dict | None = None) -> None:
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        experiment = md.defaultExperiment
        self.step = float(experiment.stepSize) if experiment and experiment.stepSize else None
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, workdir),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=md.coSimulation.modelIdentifier)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (start or {}).items():
            self.fmu.setReal([self.vr[name]], [float(value)])
        self.fmu.exitInitializationMode()

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def missing_binaries(fmu: str) -> list[str]:
    """The platforms of :data:`PLATFORMS` the FMU has no binary for."""
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    model = read_model_description(fmu).coSimulation.modelIdentifier
    return [f"no binary for {folder} (binaries/{folder}/{model}{suffix})"
            for folder, suffix in PLATFORMS.items()
            if f"binaries/{folder}/{model}{suffix}" not in names]


def cosimulate(controller: str, structure: str, time: np.ndarray, accel: np.ndarray,
               gains: dict | None = None) -> dict:
    """Peaks of a Jacobi co-simulation of the pair at the FMUs' step."""
    work = tempfile.mkdtemp(prefix="hpamd_check_")
    try:
        ctrl = Slave(controller, f"{work}/c", gains)
        struct = Slave(structure, f"{work}/s")
        h = ctrl.step or 0.001
        ground = np.interp(np.arange(0.0, time[-1], h), time, accel)
        peaks = {"roof_displacement": 0.0, "roof_absolute_acceleration": 0.0,
                 "actuator_force": 0.0}
        t = 0.0
        for w in ground:
            roof_v, amd_v, roof_x, roof_a = struct.get(
                "roof_velocity", "amd_velocity", "roof_displacement",
                "roof_absolute_acceleration")
            (force,) = ctrl.get("actuator_force")
            ctrl.set(roof_velocity=roof_v, amd_velocity=amd_v)
            struct.set(actuator_force=force, ground_acceleration=w)
            ctrl.fmu.doStep(t, h)
            struct.fmu.doStep(t, h)
            t += h
            for name, value in (("roof_displacement", roof_x),
                                ("roof_absolute_acceleration", roof_a),
                                ("actuator_force", force)):
                peaks[name] = max(peaks[name], abs(value))
        (limit,) = ctrl.get("force_limit")
        peaks["force_limit"] = limit
        ctrl.close()
        struct.close()
        return peaks
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("controller", help="HPAMDController.fmu")
    parser.add_argument("structure", help="HPAMDStructure.fmu")
    parser.add_argument("--record", required=True,
                        help="two-column CSV: time (s), ground acceleration")
    parser.add_argument("--max-force", type=float, default=None,
                        help="bound on the force peak, N (default: the controller's "
                             "force_limit)")
    args = parser.parse_args(argv)
    failures = []
    for fmu in (args.controller, args.structure):
        failures += [f"{fmu}: {p}" for p in validate_fmu(fmu)]
        failures += [f"{fmu}: {p}" for p in missing_binaries(fmu)]
    time, accel = read_record(args.record)
    on = cosimulate(args.controller, args.structure, time, accel)
    off = cosimulate(args.controller, args.structure, time, accel,
                     {"gain_roof_velocity": 0.0, "gain_amd_velocity": 0.0})
    reduction = 1 - on["roof_displacement"] / off["roof_displacement"]
    print(f"roof displacement peak: {on['roof_displacement']:.4f} m controlled, "
          f"{off['roof_displacement']:.4f} m with zero gains ({100 * reduction:.1f} % less)")
    bound = on["force_limit"] if args.max_force is None else args.max_force
    print(f"force peak: {on['actuator_force']:.1f} N (bound {bound:.1f} N)")
    if reduction < MIN_REDUCTION:
        failures.append(f"roof displacement reduced by {100 * reduction:.1f} % < "
                        f"{100 * MIN_REDUCTION:.0f} %")
    if not math.isfinite(bound):
        failures.append("force_limit is inf (the FMUs were built without --force-limit or "
                        "--limits): give --max-force, or build with a force limit")
    elif on["actuator_force"] > bound * (1 + 1e-12):
        failures.append(f"force peak {on['actuator_force']:.1f} N > {bound:.1f} N")
    for f in failures:
        print(f"FAIL: {f}")
    print("all checks passed" if not failures else f"{len(failures)} check(s) failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
