"""Efficiency curves (the paper's Figs. 4, 7 and 11): reductions of the peak roof
acceleration, peak roof displacement and SRI against the peak actuator force,
sweeping R on a log grid, for several configurations.

The paper's three designs and its quoted numbers are in
:mod:`control_design.studies.paper_cases`, the frequency responses of Fig. 6 in
:mod:`control_design.studies.frequency_response`.  Everything takes the record
and the evaluation as parameters; the defaults are El Centro, Δt = 0.01 s and
the zoh evaluation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..constants import DEFAULT_DT, PAPER_AMD_MASS_KG
from ..exceptions import GainConvergenceError
from ..gain import GainDesign, design_controller
from ..loops import DEFAULT_EVALUATION, RESPONSE_EVALUATIONS
from ..metrics import METRIC_KEYS, peak_metrics, reductions
from ..model import HPAMDModel
from ..records import GroundMotion, load_record
from ..response import batch_metrics, prepare_record, simulate_history

__all__ = ["Configuration", "EfficiencyCurve", "CURVE_KEYS", "DEFAULT_R_GRID",
           "FIGURE4_CONFIGS", "FIGURE7_CONFIGS", "FIGURE11_CONFIGS", "efficiency_curves",
           "force_matched_reductions", "max_gap_at_equal_force", "best_reduction"]

#: R (paper's units) of the efficiency curves: 31 points, 1e-4 down to 1e-7.
DEFAULT_R_GRID = np.geomspace(1e-4, 1e-7, 31)

#: Reductions plotted on the efficiency curves (keys of the metrics).
CURVE_KEYS = ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri")


@dataclass(frozen=True)
class Configuration:
    """One curve of an efficiency figure.

    Attributes
    ----------
    label : str
        The curve's label.
    alpha : float
        Stroke amplification α (dimensionless).
    mass : float
        AMD mass m_a (kg).
    feedback : str
        ``"output"`` or ``"state"``: the gain's feedback.
    """

    label: str
    alpha: float = 4.0
    mass: float = PAPER_AMD_MASS_KG
    feedback: str = "output"

    def model(self, **kwargs) -> HPAMDModel:
        """The paper's frame with this configuration's AMD.

        Parameters
        ----------
        **kwargs
            Further keywords of :class:`~control_design.model.HPAMDModel`.

        Returns
        -------
        HPAMDModel
        """
        return HPAMDModel(alpha=self.alpha, mass=self.mass, **kwargs)


FIGURE4_CONFIGS = (Configuration("output feedback"),
                   Configuration("state feedback", feedback="state"))
FIGURE7_CONFIGS = tuple(Configuration(f"α = {a}", alpha=float(a)) for a in (1, 2, 4))
FIGURE11_CONFIGS = tuple(Configuration(f"m_a = {m} kg", mass=float(m)) for m in (100, 400, 800))


@dataclass
class EfficiencyCurve:
    """Metrics of one configuration over the R grid, under one evaluation.

    Attributes
    ----------
    config : Configuration
        The curve's configuration.
    evaluation : str
        ``"zoh"`` or ``"foh"``.
    r_paper : ndarray
        R as printed in the paper (kgf-based units).
    metrics : list of dict
        :func:`~control_design.metrics.peak_metrics` per R (NaN where the
        design did not converge or the loop is unstable).
    uncontrolled : dict
        Metrics of the bare frame under the same record.

    Its ``reduction`` (computed) is :func:`~control_design.metrics.reductions`
    per R.
    """

    config: Configuration
    evaluation: str
    r_paper: np.ndarray
    metrics: list
    uncontrolled: dict
    reduction: list = field(init=False)

    def __post_init__(self) -> None:
        self.reduction = [reductions(m, self.uncontrolled) for m in self.metrics]

    def values(self, key: str) -> np.ndarray:
        """One metric over the grid.

        Parameters
        ----------
        key : str
            A key of the metrics.

        Returns
        -------
        ndarray
            Its value at each R (NaN where there is none).
        """
        return np.array([np.nan if m[key] is None else m[key] for m in self.metrics], float)

    def reductions_of(self, key: str) -> np.ndarray:
        """One reduction (fraction) over the grid.

        Parameters
        ----------
        key : str
            A key of the metrics.

        Returns
        -------
        ndarray
            Its reduction at each R (NaN where there is none).
        """
        return np.array([np.nan if r[key] is None else r[key] for r in self.reduction], float)

    @property
    def actuator_force_peak_kgf(self) -> np.ndarray:
        return self.values("actuator_force_peak_kgf")

    @property
    def stable(self) -> np.ndarray:
        return np.array([bool(m.get("stable", True)) for m in self.metrics])

    def rows(self) -> list[dict]:
        """CSV rows: one per R.

        Returns
        -------
        list of dict
        """
        out = []
        for i, r in enumerate(self.r_paper):
            row = {"configuration": self.config.label, "alpha": self.config.alpha,
                   "mass_kg": self.config.mass, "feedback": self.config.feedback,
                   "evaluation": self.evaluation, "r_paper": float(r),
                   "stable": bool(self.stable[i])}
            row.update({k: self.values(k)[i] for k in METRIC_KEYS})
            row.update({f"reduction_{k}": self.reductions_of(k)[i] for k in CURVE_KEYS})
            out.append(row)
        return out


def _nan_metrics() -> dict:
    return dict.fromkeys(METRIC_KEYS, np.nan) | {"drift_peaks_m": [np.nan] * 5,
                                                 "stable": False}


@lru_cache(maxsize=16)
def _designs(alpha: float, mass: float, feedback: str, r_grid: tuple[float, ...],
             dt: float) -> tuple[GainDesign | None, ...]:
    # Kept: the report evaluates the same designs under several time scales
    # (the designs do not depend on the record); None where the gain diverges.
    model = Configuration("", alpha=alpha, mass=mass, feedback=feedback).model()
    designs: list[GainDesign | None] = []
    for r in r_grid:
        try:
            designs.append(design_controller(model, r_paper=r, dt=dt, feedback=feedback))
        except GainConvergenceError:
            designs.append(None)
    return tuple(designs)


def efficiency_curves(
    configs: Sequence[Configuration],
    r_grid: Sequence[float] = DEFAULT_R_GRID,
    evaluations: Sequence[str] = (DEFAULT_EVALUATION,),
    record: GroundMotion | None = None,
    dt: float = DEFAULT_DT,
    progress: Callable[[int], None] | None = None,
    time_scale: float = 1.0,
) -> dict[tuple[str, str], EfficiencyCurve]:
    """Efficiency curves of several configurations, keyed ``(label, evaluation)``.

    Parameters
    ----------
    configs : sequence of Configuration
    r_grid : sequence of float
        R in the paper's units.
    evaluations : sequence of {"foh", "zoh"}
        One design per R serves every evaluation.
    record : GroundMotion, optional
        Default El Centro.
    dt : float
        Sampling period (s).
    progress : callable, optional
        Called with the number of steps done (designs, then simulations);
        ``len(configs) * len(r_grid) * (1 + len(evaluations))`` in all.
    time_scale : float
        Multiply the record's time axis by this factor first (default 1).

    Returns
    -------
    dict
        ``(label, evaluation) -> EfficiencyCurve``.
    """
    record = prepare_record(load_record() if record is None else record, dt, time_scale)
    r_grid = np.asarray(r_grid, dtype=float)
    for ev in evaluations:
        if ev not in RESPONSE_EVALUATIONS:
            raise ValueError(f"evaluations must be among {RESPONSE_EVALUATIONS}, got {ev!r}")
    bare = peak_metrics(simulate_history(None, record, model=HPAMDModel(), dt=dt))
    curves = {}
    done: dict[tuple, Configuration] = {}  # the same physics under another label
    for config in configs:
        key = (config.alpha, config.mass, config.feedback)
        if key in done:
            for ev in evaluations:
                c = curves[done[key].label, ev]
                curves[config.label, ev] = EfficiencyCurve(config, ev, c.r_paper, c.metrics,
                                                           bare)
            if progress is not None:
                progress(len(r_grid) * (1 + len(evaluations)))
            continue
        done[key] = config
        designs = _designs(*key, tuple(float(r) for r in r_grid), float(dt))
        if progress is not None:
            progress(len(designs))
        ok = [d for d in designs if d is not None]
        for ev in evaluations:
            found = iter(batch_metrics(ok, record, ev) if ok else [])
            metrics = [next(found) if d is not None else _nan_metrics() for d in designs]
            curves[config.label, ev] = EfficiencyCurve(config, ev, r_grid.copy(), metrics, bare)
            if progress is not None:
                progress(len(designs))
    return curves


def force_matched_reductions(curve: EfficiencyCurve, force_kgf: float) -> dict:
    """Reductions on ``curve`` where its peak force equals ``force_kgf``.

    Linear interpolation in log R between the two grid points around the
    force (the force grows monotonically as R falls); NaNs if out of range.

    Parameters
    ----------
    curve : EfficiencyCurve
        The curve.
    force_kgf : float
        The peak actuator force (kgf).

    Returns
    -------
    dict
        ``actuator_force_peak_kgf``, ``r_paper`` and each of :data:`CURVE_KEYS`
        (reductions, fractions).
    """
    force = curve.actuator_force_peak_kgf
    ok = np.isfinite(force)
    out = {"actuator_force_peak_kgf": force_kgf, "r_paper": np.nan}
    out.update(dict.fromkeys(CURVE_KEYS, np.nan))
    f, logr = force[ok], np.log(curve.r_paper[ok])
    if f.size < 2 or not (f.min() <= force_kgf <= f.max()):
        return out
    order = np.argsort(f)
    out["r_paper"] = float(np.exp(np.interp(force_kgf, f[order], logr[order])))
    for key in CURVE_KEYS:
        red = curve.reductions_of(key)[ok]
        out[key] = float(np.interp(force_kgf, f[order], red[order]))
    return out


def max_gap_at_equal_force(curve_a, curve_b, key) -> float:
    """Largest |difference| of a reduction between two curves at equal force.

    Parameters
    ----------
    curve_a, curve_b : EfficiencyCurve
        The curves; ``curve_b`` is interpolated at ``curve_a``'s forces.
    key : str
        The metric whose reduction is compared.

    Returns
    -------
    float
        The largest difference (fraction; NaN if the forces do not overlap).
    """
    fa, fb = curve_a.actuator_force_peak_kgf, curve_b.actuator_force_peak_kgf
    ra, rb = curve_a.reductions_of(key), curve_b.reductions_of(key)
    ok_b = np.isfinite(fb) & np.isfinite(rb)
    order = np.argsort(fb[ok_b])
    fb_s, rb_s = fb[ok_b][order], rb[ok_b][order]
    ok = np.isfinite(fa) & np.isfinite(ra) & (fa >= fb_s.min()) & (fa <= fb_s.max())
    if not np.any(ok):
        return np.nan
    return float(np.max(np.abs(ra[ok] - np.interp(fa[ok], fb_s, rb_s))))


def best_reduction(curve, key) -> tuple[float, float, float]:
    """(best reduction, force at it, R at it).

    Parameters
    ----------
    curve : EfficiencyCurve
        The curve.
    key : str
        The metric whose reduction is taken.

    Returns
    -------
    tuple of float
        The best reduction (fraction), the peak force there (kgf) and R (paper's
        units); NaNs if the curve has none.
    """
    red = curve.reductions_of(key)
    if not np.any(np.isfinite(red)):
        return np.nan, np.nan, np.nan
    i = int(np.nanargmax(red))
    return float(red[i]), float(curve.actuator_force_peak_kgf[i]), float(curve.r_paper[i])
