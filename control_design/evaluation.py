"""The benchmark evaluation criteria of a design on a building (docs/HYSTERESIS.md).

The criteria of the ASCE benchmark problems for seismically excited
buildings: Ohtori, Christenson, Spencer and Dyke (2004), "Benchmark control
problems for seismically excited nonlinear buildings", J. Eng. Mech. 130(4),
J1-J17, which extend those of Spencer, Dyke and Deoskar (1998) for the AMD
benchmark.  Each response criterion is the controlled building's measure over
the same building's uncontrolled one under the same record and intensity;
the benchmark's value of a criterion is its largest over the records and
intensities (column ``max``).

Definitions used here (storeys of uniform height, which cancels in every
ratio; RMS over the record; the device stroke is the mass block's relative
to its floor, the power the hydraulic power u (ẋ_a - ẋ_f)/α):

====  =====================================================================
J1    peak drift: max_t,i |d_i| / (the same, uncontrolled)
J2    peak floor absolute acceleration, every floor
J3    peak base shear, Σ_j m_j ẍ_abs,j (floors and mass blocks)
J4    normed (RMS) drift, largest storey
J5    normed floor absolute acceleration
J6    normed base shear
J7    ductility: max_i peak |d_i| / d_y,i (hysteretic buildings)
J8    dissipated hysteretic energy: largest storey's
J9    yielded storeys
J10   normed ductility: max_i RMS(d_i) / d_y,i
J11   peak control force / the building's seismic weight W (not normalised
      by the uncontrolled building, which has none)
J12   peak device stroke / the uncontrolled peak floor displacement
J13   peak total power / (uncontrolled peak floor velocity · W)
J14   mean total power / (uncontrolled peak floor velocity · W)
J15   number of devices; J16 number of sensors; J17 controller states
      (commands in flight)
====  =====================================================================

Linear buildings get J1-J6 and J11-J17; J7-J10 need yielding storeys.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .constants import STANDARD_GRAVITY
from .hysteresis import storey_springs
from .hysteretic_response import DEFAULT_SUBSTEPS, hysteretic_peak_metrics, simulate_hysteretic
from .records import GroundMotion, scale_to_pga
from .response import simulate_history
from .saturation import limited_histories

__all__ = ["CRITERIA", "DEFAULT_INTENSITIES", "Evaluation", "evaluate", "response_measures",
           "intensity_study"]

#: Criterion key -> (short name, needs yielding storeys).
CRITERIA = {
    "J1": ("peak drift", False), "J2": ("peak floor acceleration", False),
    "J3": ("peak base shear", False), "J4": ("normed drift", False),
    "J5": ("normed floor acceleration", False), "J6": ("normed base shear", False),
    "J7": ("ductility", True), "J8": ("dissipated energy", True),
    "J9": ("yielded storeys", True), "J10": ("normed ductility", True),
    "J11": ("peak control force / W", False), "J12": ("peak device stroke", False),
    "J13": ("peak control power", False), "J14": ("mean control power", False),
    "J15": ("devices", False), "J16": ("sensors", False), "J17": ("controller states", False),
}
#: The default intensities: fractions of each record's own peak.
DEFAULT_INTENSITIES = (0.5, 1.0, 1.5)


def _rms(a: np.ndarray, axis=0) -> np.ndarray:
    return np.sqrt(np.mean(np.asarray(a) ** 2, axis=axis))


def response_measures(resp) -> dict:
    """The measures behind the criteria of one response (linear or hysteretic history).

    Parameters
    ----------
    resp : ResponseHistory or HystereticHistory
        One response (a hysteretic one's storey forces enter the restoring forces).

    Returns
    -------
    dict of str -> float
        Peaks and RMS of the drifts, floor accelerations and base shear, peak
        displacement and velocity, the weight; the device's with a design.
    """
    m = resp.model
    z, n_dof = resp.state_history, m.n_dof
    x, v = z[:, :n_dof], z[:, n_dof:]
    restoring = x @ m.K.T
    storey = getattr(resp, "storey_force", None)
    if storey is not None:  # the storeys' departure from their initial stiffness
        k_spring, T = storey_springs(m)
        restoring = restoring + (storey - resp.drifts * k_spring) @ T
    loads = resp.forces @ m.B.T - v @ m.C.T - restoring
    contact = resp.extra.get("contact_force_n")
    if contact is not None:
        loads = loads + np.reshape(contact, (len(z), -1)) @ m.B.T
    absolute = np.linalg.solve(m.M, loads.T).T  # ẍ + ẍ_g of every DOF
    floors = slice(m.n_amds, n_dof)
    base_shear = absolute @ (m.M @ np.ones(n_dof))  # 1ᵀ M (ẍ + ẍ_g)
    drifts = resp.drifts
    out = {"drift_peak": np.max(np.abs(drifts)), "drift_rms": np.max(_rms(drifts)),
           "acceleration_peak": np.max(np.abs(absolute[:, floors])),
           "acceleration_rms": np.max(_rms(absolute[:, floors])),
           "base_shear_peak": np.max(np.abs(base_shear)), "base_shear_rms": _rms(base_shear),
           "displacement_peak": np.max(np.abs(x[:, floors])),
           "velocity_peak": np.max(np.abs(v[:, floors])),
           "weight": STANDARD_GRAVITY * float(np.trace(m.Ms))}
    if resp.design is not None:
        power = np.abs(np.reshape(resp.power, (len(z), -1))).sum(axis=1)
        out.update(force_peak=np.max(np.abs(resp.forces)),
                   stroke_peak=np.max(np.abs(resp.amd_stroke)),
                   power_peak=np.max(power), power_mean=float(np.mean(power)))
    hysteresis = getattr(resp, "hysteresis", None)
    if hysteresis is not None:
        dy, _ = hysteresis.per_storey()
        out.update(ductility=np.max(np.max(np.abs(drifts), axis=0) / dy),
                   normed_ductility=np.max(_rms(drifts) / dy),
                   energy=float(np.max(resp.dissipated_energy)),
                   yielded=int(np.count_nonzero(resp.yielded)))
    return {k: float(v) for k, v in out.items()}


def _ratio(c, u):
    return None if c is None or u is None or u == 0 else c / u


def _criteria(ours: dict, bare: dict, devices: int, sensors: int, states: int) -> dict:
    out = {
        "J1": _ratio(ours["drift_peak"], bare["drift_peak"]),
        "J2": _ratio(ours["acceleration_peak"], bare["acceleration_peak"]),
        "J3": _ratio(ours["base_shear_peak"], bare["base_shear_peak"]),
        "J4": _ratio(ours["drift_rms"], bare["drift_rms"]),
        "J5": _ratio(ours["acceleration_rms"], bare["acceleration_rms"]),
        "J6": _ratio(ours["base_shear_rms"], bare["base_shear_rms"]),
        "J7": _ratio(ours.get("ductility"), bare.get("ductility")),
        "J8": _ratio(ours.get("energy"), bare.get("energy")),
        "J9": _ratio(ours.get("yielded"), bare.get("yielded")),
        "J10": _ratio(ours.get("normed_ductility"), bare.get("normed_ductility")),
        "J11": _ratio(ours.get("force_peak"), ours["weight"]),
        "J12": _ratio(ours.get("stroke_peak"), bare["displacement_peak"]),
        "J13": _ratio(ours.get("power_peak"), bare["velocity_peak"] * ours["weight"]),
        "J14": _ratio(ours.get("power_mean"), bare["velocity_peak"] * ours["weight"]),
        "J15": float(devices), "J16": float(sensors), "J17": float(states),
    }
    return out


@dataclass
class Evaluation:
    """The criteria of one design over records and intensities.

    Attributes
    ----------
    cases : list of (str, float)
        ``(record name, intensity)`` of each column.
    values : dict
        Criterion -> list of values per case (None: not defined, e.g. J7-J10
        of a linear building or J9 when the uncontrolled building did not yield).
    hysteretic : bool
    measures : list of (dict, dict)
        Controlled and uncontrolled measures of each case.
    """

    cases: list
    values: dict
    hysteretic: bool
    measures: list = field(default_factory=list)

    def worst(self, key: str) -> float | None:
        """The benchmark's value of a criterion: its largest over the cases.

        Parameters
        ----------
        key : str
            A criterion (``"J1"`` ..).

        Returns
        -------
        float or None
            None when no case has a value.
        """
        got = [v for v in self.values[key] if v is not None]
        return max(got) if got else None

    def rows(self) -> list[list]:
        """Header then one row per criterion: key, name, each case, max."""
        head = ["criterion", "name"] + [f"{name} x{s:g}" for name, s in self.cases] + ["max"]
        return [head] + [[key, CRITERIA[key][0]] + list(self.values[key]) + [self.worst(key)]
                         for key in CRITERIA]

    def as_dict(self) -> dict:
        """The JSON form."""
        return {"cases": [{"record": name, "intensity": s} for name, s in self.cases],
                "hysteretic": self.hysteretic,
                "criteria": {key: {"name": CRITERIA[key][0], "values": self.values[key],
                                   "max": self.worst(key)} for key in CRITERIA},
                "normalisation": "controlled / the same building uncontrolled, same record "
                                 "and intensity (J11: / seismic weight; J12-J14: by the "
                                 "uncontrolled peak floor displacement and velocity)"}

    def _cells(self) -> list[list[str]]:
        def cell(v):
            return "-" if v is None else f"{v:.4g}"
        return [r if i == 0 else r[:2] + [cell(v) for v in r[2:]]
                for i, r in enumerate(self.rows())]

    def to_text(self) -> str:
        """A fixed-width table."""
        cells = self._cells()
        widths = [max(len(r[j]) for r in cells) for j in range(len(cells[0]))]
        return "\n".join("  ".join(c.ljust(w) if j < 2 else c.rjust(w)
                                   for j, (c, w) in enumerate(zip(r, widths, strict=True)))
                         for r in cells) + "\n"

    def to_markdown(self) -> str:
        """A Markdown table."""
        cells = self._cells()
        lines = ["| " + " | ".join(cells[0]) + " |",
                 "|" + "|".join("---" if j < 2 else "---:" for j in range(len(cells[0]))) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in cells[1:]]
        return "\n".join(lines) + "\n"

    def to_csv(self) -> str:
        """CSV, empty cells where a criterion is not defined."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        for i, r in enumerate(self.rows()):
            writer.writerow(r if i == 0 else r[:2] + ["" if v is None else repr(float(v))
                                                      for v in r[2:]])
        return buf.getvalue()


def evaluate(design, records: Sequence, intensities: Sequence[float] = DEFAULT_INTENSITIES, *,
             hysteresis=None, law=None, limits=None, bare_model=None,
             substeps: int | None = None) -> Evaluation:
    """The benchmark criteria of ``design`` over ``records`` at ``intensities``.

    Parameters
    ----------
    design : GainDesign
        Designed on the building (at its initial stiffness if hysteretic).
    records : sequence of GroundMotion
    intensities : sequence of float
        Fractions of each record's own peak ground acceleration (> 0).
    hysteresis : Hysteresis, optional
        Yielding storeys (:mod:`control_design.hysteresis`); None: linear.
    law, limits :
        The controller's delay law and actuator limits, as in
        :func:`control_design.saturation.limited_histories` (hysteretic: the
        force limit only).
    bare_model : HPAMDModel, optional
        The uncontrolled building (default: the design's model).
    substeps : int, optional
        Of the hysteretic integrator.

    Returns
    -------
    Evaluation
    """
    records = list(records)
    if not records or not all(isinstance(r, GroundMotion) for r in records):
        raise ValueError("records must be a non-empty sequence of GroundMotion")
    scales = [float(s) for s in intensities]
    if not scales or not all(np.isfinite(s) and s > 0 for s in scales):
        raise ValueError(f"intensities must be positive numbers, got {list(intensities)}")
    bare_model = design.model if bare_model is None else bare_model
    cases, values, measures = [], {key: [] for key in CRITERIA}, []
    L = 0 if law is None else int(np.asarray(law.command_gains).reshape(-1).size)
    for record in records:
        for scale in scales:
            rec = scale_to_pga(record, scale * record.pga / STANDARD_GRAVITY)
            ours, bare = _responses(design, rec, hysteresis, law, limits, bare_model, substeps)
            mo, mb = response_measures(ours), response_measures(bare)
            row = _criteria(mo, mb, design.model.n_amds, len(design.outputs), L)
            for key in CRITERIA:
                values[key].append(row[key])
            cases.append((record.name, scale))
            measures.append((mo, mb))
    return Evaluation(cases, values, hysteresis is not None, measures)


def _responses(design, rec, hysteresis, law, limits, bare_model, substeps):
    if hysteresis is not None:
        m = DEFAULT_SUBSTEPS if substeps is None else substeps
        ours = simulate_hysteretic(design, rec, hysteresis, law=law, limits=limits,
                                   substeps=m)
        bare = simulate_hysteretic(None, ours.record, hysteresis, model=bare_model,
                                   dt=design.dt, substeps=m)
        return ours, bare
    if law is None and limits is None:
        ours = simulate_history(design, rec)
    else:
        ours = limited_histories([design], rec, limits, [law])[0]
    return ours, simulate_history(None, ours.record, model=bare_model, dt=design.dt)


def intensity_study(design, record, intensities, hysteresis, *, model=None, law=None,
                    limits=None, substeps: int | None = None, progress=None) -> list[dict]:
    """An incremental dynamic analysis: one hysteretic response per intensity of a record.

    Parameters
    ----------
    design : GainDesign or None
        None: the uncontrolled building of ``model``.
    record : GroundMotion
    intensities : sequence of float
        Fractions of the record's own peak ground acceleration (> 0).
    hysteresis : Hysteresis
    model, law, limits, substeps :
        As :func:`control_design.hysteretic_response.simulate_hysteretic`.
    progress : callable, optional
        Called with 1 after each case (a ``tqdm`` bar's ``update``).

    Returns
    -------
    list of dict
        Per intensity: ``intensity``, ``pga_g`` and
        :func:`~control_design.hysteretic_response.hysteretic_peak_metrics`.
        The building's matrices are computed once for all the cases.
    """
    m = DEFAULT_SUBSTEPS if substeps is None else substeps
    dt = None if design is not None else 0.01
    rows = []
    for s in intensities:
        s = float(s)
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"intensities must be positive numbers, got {s!r}")
        pga = s * record.pga / STANDARD_GRAVITY
        h = simulate_hysteretic(design, scale_to_pga(record, pga), hysteresis, model=model,
                                dt=dt, law=law, limits=limits, substeps=m)
        rows.append({"intensity": s, "pga_g": pga, **hysteretic_peak_metrics(h)})
        if progress is not None:
            progress(1)
    return rows
