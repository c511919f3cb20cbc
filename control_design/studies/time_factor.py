"""The paper's design against the record's time scale, and the key number of each of the
paper's Figs. 4-11 under a time scale (:mod:`control_design.studies.time_scale` has the
readings of the record).

* :func:`time_factor_sweep`: the stroke-to-force ratio (a property of the
  design, independent of the PGA) and the peak force against the time scale;
* :func:`figure_key_numbers`: the key number of each of Figs. 4-11 under a
  reading, to put the two readings side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import DEFAULT_DT, PAPER_CASES, PAPER_NUMBERS, STANDARD_GRAVITY
from ..gain import design_controller
from ..metrics import peak_metrics, reductions
from ..model import HPAMDModel
from ..records import GroundMotion, load_record, scale_time
from ..response import simulate_history
from .efficiency import (
    CURVE_KEYS,
    FIGURE4_CONFIGS,
    FIGURE7_CONFIGS,
    FIGURE11_CONFIGS,
    best_reduction,
    efficiency_curves,
)
from .time_scale import PAPER_STROKE_TO_FORCE, ReadingResult, paper_quantities

__all__ = ["TimeFactorSweep", "time_factor_sweep", "figure_key_numbers"]


@dataclass
class TimeFactorSweep:
    """Stroke-to-force ratio and peak force of one design against the time scale.

    Attributes
    ----------
    time_scale : ndarray
        The time scales of the record.
    stroke_to_force_cm_per_kgf : ndarray
        Peak AMD stroke over peak force at each (cm/kgf).
    force_kgf, stroke_cm, power_w : ndarray
        Peak actuator force (kgf), AMD stroke (cm) and hydraulic power (W) at each.
    alpha, r_paper : float
        The design: α and R (paper's units).
    pga_g : float
        The record's peak (g).
    paper_stroke_to_force : float
        The paper's stroke-to-force ratio (cm/kgf).
    paper_force_kgf : float
        The paper's peak force of the design (kgf).
    """

    time_scale: np.ndarray
    stroke_to_force_cm_per_kgf: np.ndarray
    force_kgf: np.ndarray
    stroke_cm: np.ndarray
    power_w: np.ndarray
    alpha: float
    r_paper: float
    pga_g: float
    paper_stroke_to_force: float = PAPER_STROKE_TO_FORCE
    paper_force_kgf: float = PAPER_NUMBERS["alpha4_force_kgf"]

    def rows(self) -> list[dict]:
        """CSV rows: one per time scale.

        Returns
        -------
        list of dict
        """
        return [{"time_scale": float(s), "stroke_to_force_cm_per_kgf": float(q),
                 "actuator_force_peak_kgf": float(f), "amd_stroke_cm": float(x),
                 "hydraulic_power_peak_w": float(p)}
                for s, q, f, x, p in zip(self.time_scale, self.stroke_to_force_cm_per_kgf,
                                         self.force_kgf, self.stroke_cm, self.power_w,
                                         strict=True)]

    def paper_force_crossing(self) -> float:
        """Time scale at which the peak force first crosses the paper's (NaN: never).

        Returns
        -------
        float
        """
        i_cross = np.flatnonzero(np.diff(np.sign(self.force_kgf - self.paper_force_kgf)))
        if not i_cross.size:
            return float("nan")
        i = i_cross[0]
        return float(np.interp(self.paper_force_kgf, self.force_kgf[i:i + 2],
                               self.time_scale[i:i + 2]))

    def ratio_range(self, max_time_scale: float = 0.6) -> tuple[float, float]:
        """(min, max) stroke-to-force ratio over time scales up to ``max_time_scale``.

        Parameters
        ----------
        max_time_scale : float
            The largest time scale taken.

        Returns
        -------
        tuple of float
            The smallest and largest ratio (cm/kgf).
        """
        low = self.time_scale <= max_time_scale
        return (float(np.min(self.stroke_to_force_cm_per_kgf[low])),
                float(np.max(self.stroke_to_force_cm_per_kgf[low])))


def time_factor_sweep(factors=None, alpha: float = 4.0, r_paper: float = PAPER_CASES[4],
                      base: GroundMotion | None = None,
                      dt: float = DEFAULT_DT) -> TimeFactorSweep:
    """The α = 4, R = 6e-7 design under the record at time scales 0.3-1.2 (default).

    A time scale whose scaled step is not Δt is linearly interpolated to Δt.

    Parameters
    ----------
    factors : array_like, optional
        The time scales; default 0.3 to 1.2 by 0.025.
    alpha : float
        The design's α.
    r_paper : float
        The design's R (paper's units).
    base : GroundMotion, optional
        The record; default El Centro.
    dt : float
        Sampling period (s).

    Returns
    -------
    TimeFactorSweep
    """
    factors = np.round(np.arange(0.3, 1.2 + 1e-9, 0.025), 4) if factors is None else \
        np.asarray(factors, dtype=float)
    base = load_record() if base is None else base
    design = design_controller(HPAMDModel(alpha=alpha), r_paper=r_paper, dt=dt)
    ms = [peak_metrics(simulate_history(design, base, time_scale=float(s))) for s in factors]
    force = np.array([m["actuator_force_peak_kgf"] for m in ms])
    stroke = 100 * np.array([m["amd_stroke_peak_m"] for m in ms])
    return TimeFactorSweep(factors, stroke / force, force, stroke,
                           np.array([m["hydraulic_power_peak_w"] for m in ms]), alpha, r_paper,
                           base.pga / STANDARD_GRAVITY)


def figure_key_numbers(time_scale: float, base: GroundMotion | None = None,
                       dt: float = DEFAULT_DT, reading: ReadingResult | None = None
                       ) -> dict[str, float]:
    """The key number of each of Figs. 4-11 (zoh) under the record at ``time_scale``.

    Keys: ``fig04_force``/``fig04_accel`` (force and reduction at the best
    roof-acceleration reduction, α = 4), ``fig05_stroke_cm``/``fig05_force``,
    ``fig07_force_<α>`` (force at the best roof-acceleration reduction),
    ``fig08_accel_<α>``, ``fig09_disp_<α>`` (reductions at the printed R),
    ``fig10_power_<α>``, ``fig11_accel_<m_a>`` (best roof-acceleration
    reduction); ``stroke_to_force_min``, the smallest AMD stroke over peak
    force (cm/kgf) of any R of the Fig. 4 grid.  ``reading``: the
    :func:`paper_quantities` of the record at ``time_scale`` if already
    computed (a :class:`ReadingResult` of :func:`readings_study` of the same
    record, time scale and Δt, no PGA scaling).

    Parameters
    ----------
    time_scale : float
        The record's time scale.
    base : GroundMotion, optional
        The record; default El Centro.
    dt : float
        Sampling period (s).
    reading : ReadingResult, optional
        The same record's :func:`paper_quantities`, if already computed.

    Returns
    -------
    dict of str to float
    """
    base = load_record() if base is None else base
    configs = FIGURE4_CONFIGS[:1] + FIGURE7_CONFIGS + FIGURE11_CONFIGS
    curves = efficiency_curves(configs, record=base, dt=dt, time_scale=time_scale)
    out: dict[str, float] = {}
    fig4 = curves["output feedback", "zoh"]
    red, force, _ = best_reduction(fig4, CURVE_KEYS[0])
    out["fig04_force"], out["fig04_accel"] = force, red
    # The smallest stroke-to-force ratio of any R on the grid.
    out["stroke_to_force_min"] = float(np.nanmin(100 * fig4.values("amd_stroke_peak_m")
                                                 / fig4.actuator_force_peak_kgf))
    values, responses, bare = (paper_quantities(scale_time(base, time_scale), dt)
                               if reading is None else
                               (reading.values, reading.responses, reading.bare))
    out["fig05_stroke_cm"], out["fig05_force"] = values["amd_stroke_cm"], values["u_max_kgf_4"]
    bare_m = peak_metrics(bare)
    for a in (1, 2, 4):
        out[f"fig07_force_{a}"] = best_reduction(curves[f"α = {a}", "zoh"], CURVE_KEYS[0])[1]
        r = reductions(peak_metrics(responses[a]), bare_m)
        out[f"fig08_accel_{a}"] = r["roof_absolute_acceleration_peak_m_s2"]
        out[f"fig09_disp_{a}"] = r["roof_displacement_peak_m"]
        out[f"fig10_power_{a}"] = values[f"power_w_{a}"]
    for m in (100, 400, 800):
        out[f"fig11_accel_{m}"] = best_reduction(curves[f"m_a = {m} kg", "zoh"],
                                                 CURVE_KEYS[0])[0]
    return out
