"""Which ground motion the paper's time-domain figures used: readings of the record.

The paper's structure is a model "to be tested on a shaking table"; a
reduced-scale model is driven by a record whose time axis is compressed by the
similitude law (equal accelerations, length scale λ: time scale √λ).  The
paper does not say which record, time scale or PGA it used, so each is a
*reading*; this module computes the paper's every time-domain number under
each reading and decides, against stated tolerances, which are reproduced:

* :func:`readings_study`: real time, time scale 0.5, time scale 0.5 with the
  record at 0.348 g, and the PGA-only scaling that fits the demands best;
* :func:`intersample_roof_accel`: the roof acceleration between the samples.

The sweep over the time scale and the figures' key numbers under a reading
are in :mod:`control_design.studies.time_factor`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..constants import DEFAULT_DT, PAPER_CASES, PAPER_NUMBERS, STANDARD_GRAVITY
from ..gain import design_controller
from ..intersample import intersample_history
from ..metrics import peak_metrics, reductions
from ..model import HPAMDModel
from ..records import GroundMotion, load_record, scale_time, scale_to_pga
from ..response import ResponseHistory, prepare_record, simulate_history

__all__ = ["demands_reproduced", "demand_gap", "ALTERNATIVE_PGA_G", "DEMAND_RTOL",
           "REDUCTION_ATOL", "FINE_SUBSTEPS", "QUANTITIES", "Reading", "Verdict",
           "ReadingResult", "intersample_roof_accel", "paper_quantities", "best_pga_factor",
           "readings_study", "PAPER_STROKE_TO_FORCE", "sample_and_fine_reductions"]

#: The peak of other versions of the El Centro N-S record in circulation (g).
ALTERNATIVE_PGA_G = 0.348
#: A force, stroke or power is reproduced within this relative deviation.
DEMAND_RTOL = 0.10
#: A reduction is reproduced within this many percentage points (as a fraction).
REDUCTION_ATOL = 0.05
#: Substeps of Δt for the roof acceleration between samples (1 ms at Δt = 10 ms).
FINE_SUBSTEPS = 10

_P = PAPER_NUMBERS
#: The paper's time-domain numbers: (key, label, paper value, kind), kind
#: ``"demand"`` (relative tolerance) or ``"reduction"`` (absolute).
QUANTITIES: tuple[tuple[str, str, float, str], ...] = (
    *((f"u_max_kgf_{a}", f"α = {a}: u_max (kgf)", _P["u_max_kgf"][a], "demand")
      for a in (1, 2, 4)),
    *((f"power_w_{a}", f"α = {a}: peak power (W)", _P["power_w"][a], "demand")
      for a in (1, 2, 4)),
    ("amd_stroke_cm", "α = 4: peak AMD stroke (cm)", 100 * _P["alpha4_amd_stroke_m"], "demand"),
    ("actuator_stroke_cm", "α = 4: peak actuator stroke (cm)",
     100 * _P["alpha4_actuator_stroke_m"], "demand"),
    ("accel_reduction_4", "α = 4: roof acceleration reduction (at the samples)",
     _P["alpha4_reduction_roof_absolute_acceleration"], "reduction"),
    ("accel_reduction_fine_4", "α = 4: roof acceleration reduction (1 ms grid)",
     _P["alpha4_reduction_roof_absolute_acceleration"], "reduction"),
    ("disp_reduction_4", "α = 4: roof displacement reduction",
     _P["alpha4_reduction_roof_displacement"], "reduction"),
    *((f"sri_reduction_{a}", f"α = {a}: SRI reduction", _P["reduction_sri"][a], "reduction")
      for a in (1, 2, 4)),
)
#: The paper's AMD stroke over its peak force (cm/kgf): 2.59 cm / 800 kgf.
PAPER_STROKE_TO_FORCE = 100 * _P["alpha4_amd_stroke_m"] / _P["alpha4_force_kgf"]


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's ground motion: a time scale and a PGA.

    Attributes
    ----------
    label : str
        The reading in words.
    time_scale : float
        The factor of the record's time axis (1: real time).
    pga_g : float or None
        The record's peak (g); None: the record as bundled.
    """

    label: str
    time_scale: float = 1.0
    pga_g: float | None = None

    def record(self, base: GroundMotion) -> GroundMotion:
        """The record under this reading.

        Parameters
        ----------
        base : GroundMotion
            The record as bundled.

        Returns
        -------
        GroundMotion
            Scaled to the reading's PGA, then its time axis by the time scale.
        """
        scaled = base if self.pga_g is None else scale_to_pga(base, self.pga_g)
        return scale_time(scaled, self.time_scale)


@dataclass(frozen=True)
class Verdict:
    """One of the paper's numbers against ours, under a stated tolerance.

    Attributes
    ----------
    key, label : str
        The quantity's key and label in :data:`QUANTITIES`.
    paper, ours : float
        The paper's value and ours.
    kind : str
        ``"demand"`` (relative tolerance) or ``"reduction"`` (absolute).
    deviation : float
        Ours against the paper's: relative for a demand, absolute (fraction) for a
        reduction.
    tolerance : float
        The deviation allowed.
    """

    key: str
    label: str
    paper: float
    ours: float
    kind: str
    deviation: float
    tolerance: float

    @property
    def reproduced(self) -> bool:
        """Whether the deviation is within the tolerance."""
        return bool(np.isfinite(self.deviation) and abs(self.deviation) <= self.tolerance)


@dataclass
class ReadingResult:
    """The paper's time-domain numbers under one reading (keys of :data:`QUANTITIES`).

    Attributes
    ----------
    reading : Reading
        The reading.
    record : GroundMotion
        The record under it.
    values : dict of str to float
        Our values (:func:`paper_quantities`).
    responses : dict of int to ResponseHistory
        The paper's designs' responses, by α.
    bare : ResponseHistory or None
        The bare frame's.
    """

    reading: Reading
    record: GroundMotion
    values: dict[str, float]
    responses: dict[int, ResponseHistory] = field(repr=False, default_factory=dict)
    bare: ResponseHistory | None = field(repr=False, default=None)

    def verdicts(self) -> list[Verdict]:
        """Each of :data:`QUANTITIES` against the paper's, under its tolerance.

        Returns
        -------
        list of Verdict
        """
        out = []
        for key, label, paper, kind in QUANTITIES:
            ours = self.values[key]
            if kind == "demand":
                out.append(Verdict(key, label, paper, ours, kind, ours / paper - 1.0,
                                   DEMAND_RTOL))
            else:
                out.append(Verdict(key, label, paper, ours, kind, ours - paper, REDUCTION_ATOL))
        return out


def intersample_roof_accel(resp: ResponseHistory, substeps: int = FINE_SUBSTEPS) -> np.ndarray:
    """Roof absolute acceleration of a zoh response on the grid ``Δt / substeps``.

    The states between samples are :func:`~control_design.intersample.intersample_history`'s.

    Parameters
    ----------
    resp : ResponseHistory
        A zoh response.
    substeps : int
        Points per sample.

    Returns
    -------
    ndarray, shape ((T - 1)·substeps + 1,)
        Sample ``j`` is at ``j·Δt/substeps``; every ``substeps``-th value is the
        response's own ``roof_abs_accel``.
    """
    fine = intersample_history(resp, substeps)
    cy, dy = resp.model.output_matrices()
    row = resp.model.output_names.index(resp.model.roof_acceleration_name)
    return fine.states @ cy[row] + dy[row, 0] * fine.force + dy[row, 1] * fine.ground


def paper_quantities(record: GroundMotion, dt: float = DEFAULT_DT,
                     evaluation: str = "zoh") -> tuple[dict[str, float], dict, ResponseHistory]:
    """Our values of :data:`QUANTITIES` for the paper's three designs under ``record``.

    Parameters
    ----------
    record : GroundMotion
        The record.
    dt : float
        Sampling period (s).
    evaluation : {"zoh", "foh"}
        The discretisation of the loop.

    Returns
    -------
    values : dict of str to float
        Our values; also ``stroke_to_force_cm_per_kgf`` and
        ``power_to_force2_<α>`` (W/kgf²), two ratios that no scaling of the
        accelerations changes.
    responses : dict of int to ResponseHistory
        The responses, by α.
    bare : ResponseHistory
        The bare frame's.
    """
    rec = prepare_record(record, dt)
    bare = simulate_history(None, rec, evaluation, model=HPAMDModel(), dt=dt)
    bare_m = peak_metrics(bare)
    values: dict[str, float] = {}
    responses = {}
    for a, r in PAPER_CASES.items():
        resp = simulate_history(design_controller(HPAMDModel(alpha=a), r_paper=r, dt=dt),
                                rec, evaluation)
        responses[a] = resp
        m = peak_metrics(resp)
        red = reductions(m, bare_m)
        values[f"u_max_kgf_{a}"] = m["actuator_force_peak_kgf"]
        values[f"power_w_{a}"] = m["hydraulic_power_peak_w"]
        values[f"sri_reduction_{a}"] = red["sri"]
        values[f"power_to_force2_{a}"] = (m["hydraulic_power_peak_w"]
                                          / m["actuator_force_peak_kgf"] ** 2)
    m4 = peak_metrics(responses[4])
    red4 = reductions(m4, bare_m)
    values["amd_stroke_cm"] = 100 * m4["amd_stroke_peak_m"]
    values["actuator_stroke_cm"] = 100 * m4["actuator_stroke_peak_m"]
    values["accel_reduction_4"] = red4["roof_absolute_acceleration_peak_m_s2"]
    values["disp_reduction_4"] = red4["roof_displacement_peak_m"]
    values["stroke_to_force_cm_per_kgf"] = values["amd_stroke_cm"] / m4["actuator_force_peak_kgf"]
    if evaluation == "zoh":
        fine_bare = np.max(np.abs(intersample_roof_accel(bare)))
        fine = np.max(np.abs(intersample_roof_accel(responses[4])))
        values["accel_reduction_fine_4"] = 1.0 - fine / fine_bare
    else:
        values["accel_reduction_fine_4"] = math.nan
    return values, responses, bare


def best_pga_factor(values: dict[str, float]) -> float:
    """Factor on the accelerations that fits the paper's demands best.

    Forces and strokes scale with the factor c, powers with c²; c minimises
    the sum of squared log deviations of the eight demands of
    :data:`QUANTITIES` (closed form: the problem is linear in log c).

    Parameters
    ----------
    values : dict of str to float
        Our values (:func:`paper_quantities`) under the record to be scaled.

    Returns
    -------
    float
        The factor c (dimensionless).
    """
    lin, sq = [], []
    for key, _, paper, kind in QUANTITIES:
        if kind == "demand":
            (sq if key.startswith("power") else lin).append(math.log(values[key] / paper))
    return math.exp(-(sum(lin) + 2 * sum(sq)) / (len(lin) + 4 * len(sq)))


def readings_study(base: GroundMotion | None = None, dt: float = DEFAULT_DT,
                   time_scale: float = 0.5) -> list[ReadingResult]:
    """The paper's numbers under four readings of its ground motion.

    Real time; ``time_scale``; ``time_scale`` with the record at
    :data:`ALTERNATIVE_PGA_G`; and the record in real time scaled by
    :func:`best_pga_factor` (the best any PGA-only scaling can do).

    Parameters
    ----------
    base : GroundMotion, optional
        The record; default El Centro.
    dt : float
        Sampling period (s).
    time_scale : float
        The time scale of the second and third readings.

    Returns
    -------
    list of ReadingResult
        The four readings, in that order.
    """
    base = load_record() if base is None else base
    pga = base.pga / STANDARD_GRAVITY
    readings = [Reading("real time (time scale 1)"),
                Reading(f"time scale {time_scale:g}", time_scale),
                Reading(f"time scale {time_scale:g}, PGA {ALTERNATIVE_PGA_G:g} g", time_scale,
                        ALTERNATIVE_PGA_G)]
    out = []
    for reading in readings:
        rec = reading.record(base)
        values, responses, bare = paper_quantities(rec, dt)
        out.append(ReadingResult(reading, rec, values, responses, bare))
    best = Reading(f"real time, best PGA-only scaling (PGA "
                   f"{pga * best_pga_factor(out[0].values):.3f} g)", 1.0,
                   pga * best_pga_factor(out[0].values))
    rec = best.record(base)
    values, responses, bare = paper_quantities(rec, dt)
    out.append(ReadingResult(best, rec, values, responses, bare))
    return out


def sample_and_fine_reductions(result: ReadingResult,
                               substeps: int = FINE_SUBSTEPS) -> dict[int, tuple[float, float]]:
    """Roof-acceleration reduction of each design at the samples and on the fine grid.

    Parameters
    ----------
    result : ReadingResult
        A reading's responses (zoh).
    substeps : int
        Points per sample of the fine grid.

    Returns
    -------
    dict of int to (float, float)
        By α: the reduction at the samples and on the fine grid (fractions).
    """
    bare_s = np.max(np.abs(result.bare.roof_abs_accel))
    bare_f = np.max(np.abs(intersample_roof_accel(result.bare, substeps)))
    return {a: (1.0 - np.max(np.abs(r.roof_abs_accel)) / bare_s,
                1.0 - np.max(np.abs(intersample_roof_accel(r, substeps))) / bare_f)
            for a, r in result.responses.items()}


def demands_reproduced(results) -> tuple[list[int], int, bool]:
    """Demands (forces, strokes, powers) within tolerance per reading of ``results``.

    Parameters
    ----------
    results : sequence of ReadingResult
        The readings of :func:`readings_study`.

    Returns
    -------
    counts : list of int
        Demands reproduced under each reading.
    demands : int
        The number of demands.
    time_scale_best : bool
        Whether the time-scaled reading (``results[1]``) beats both the
        real-time record (``results[0]``) and the best PGA-only scaling
        (``results[3]``).
    """
    n_ok = [sum(x.reproduced for x in r.verdicts() if x.kind == "demand") for r in results]
    n_dem = sum(1 for q in QUANTITIES if q[3] == "demand")
    return n_ok, n_dem, n_ok[1] > max(n_ok[0], n_ok[3])


def demand_gap(verdict, reading) -> tuple[float, float | None]:
    """What explains a demand's gap under ``reading`` (a :class:`ReadingResult`).

    Parameters
    ----------
    verdict : Verdict
        A demand's verdict.
    reading : ReadingResult
        The reading it was made under.

    Returns
    -------
    pga_g : float
        The PGA (g) the record would need for the quantity to match the
        paper's (powers scale with its square).
    power_ratio : float or None
        For a power, the relative deviation of power / u_max² from the paper's
        (no PGA changes it); None for the other demands.
    """
    pga = reading.record.pga / STANDARD_GRAVITY
    power = verdict.key.startswith("power")
    factor = (verdict.paper / verdict.ours) ** (0.5 if power else 1.0)
    if not power:
        return pga * factor, None
    a = verdict.key.rsplit("_", 1)[1]
    paper_u = dict((k, p) for k, _, p, _ in QUANTITIES)[f"u_max_kgf_{a}"]
    ratio = reading.values[f"power_to_force2_{a}"] / (verdict.paper / paper_u ** 2) - 1
    return pga * factor, ratio
