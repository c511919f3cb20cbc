"""The studies behind the paper's Figures 4-11.

* efficiency curves (Figs. 4, 7, 11): reductions of the peak roof
  acceleration, peak roof displacement and SRI against the peak actuator
  force, sweeping R on a log grid, for several configurations;
* time histories of the paper's three designs (Figs. 5, 8, 9, 10);
* frequency responses of the roof acceleration and displacement (Fig. 6),
  ``C (zI - A)⁻¹ B + D`` on the unit circle, as python-control's
  :func:`control.frequency_response` evaluates it;
* the paper's quoted numbers beside ours (:func:`paper_numbers`).

Everything takes the record and the evaluation as parameters; the defaults
are El Centro, Δt = 0.01 s and the zoh evaluation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from ..constants import (
    DEFAULT_DT,
    PAPER_AMD_MASS_KG,
    PAPER_CASES,
    PAPER_NUMBERS,
    STANDARD_GRAVITY,
    r_si_to_paper,
)
from ..exceptions import GainConvergenceError
from ..gain import GainDesign, design_controller
from ..loops import DEFAULT_EVALUATION, RESPONSE_EVALUATIONS, recursion_matrices
from ..metrics import METRIC_KEYS, peak_metrics, reductions
from ..model import HPAMDModel
from ..records import GroundMotion, load_record, resample, scale_to_pga
from ..response import (
    ResponseHistory,
    batch_metrics,
    prepare_record,
    simulate_batch,
    simulate_history,
)
from ..signals import GROUND_ACCELERATION

if TYPE_CHECKING:
    import control

__all__ = ["alpha4_summary", "sensitivity_study", "max_gap_at_equal_force", "best_reduction",
    "Configuration",
    "EfficiencyCurve",
    "DEFAULT_R_GRID",
    "FIGURE4_CONFIGS",
    "FIGURE7_CONFIGS",
    "FIGURE11_CONFIGS",
    "efficiency_curves",
    "paper_case_designs",
    "paper_case_responses",
    "closed_loop_frequency_system",
    "discrete_frequency_response",
    "transfer_functions",
    "force_matched_reductions",
    "paper_numbers",
]

#: R (paper's units) of the efficiency curves: 31 points, 1e-4 down to 1e-7.
DEFAULT_R_GRID = np.geomspace(1e-4, 1e-7, 31)

#: Reductions plotted on the efficiency curves (keys of the metrics).
CURVE_KEYS = ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri")


@dataclass(frozen=True)
class Configuration:
    """One curve of an efficiency figure."""

    label: str
    alpha: float = 4.0
    mass: float = PAPER_AMD_MASS_KG
    feedback: str = "output"

    def model(self, **kwargs) -> HPAMDModel:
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
    evaluation : str
    r_paper : ndarray
        R as printed in the paper (kgf-based units).
    metrics : list of dict
        :func:`~control_design.metrics.peak_metrics` per R (NaN where the
        design did not converge or the loop is unstable).
    uncontrolled : dict
        Metrics of the bare frame under the same record.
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
        """One metric over the grid."""
        return np.array([np.nan if m[key] is None else m[key] for m in self.metrics], float)

    def reductions_of(self, key: str) -> np.ndarray:
        """One reduction (fraction) over the grid."""
        return np.array([np.nan if r[key] is None else r[key] for r in self.reduction], float)

    @property
    def actuator_force_peak_kgf(self) -> np.ndarray:
        return self.values("actuator_force_peak_kgf")

    @property
    def stable(self) -> np.ndarray:
        return np.array([bool(m.get("stable", True)) for m in self.metrics])

    def rows(self) -> list[dict]:
        """CSV rows: one per R."""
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


def paper_case_designs(dt: float = DEFAULT_DT,
                       mass: float = PAPER_AMD_MASS_KG) -> dict[int, GainDesign]:
    """The paper's designs: α = 1, 2, 4 at R = 1e-5, 1e-6, 6e-7 (m_a = 400 kg)."""
    return {a: design_controller(HPAMDModel(alpha=a, mass=mass), r_paper=r, dt=dt)
            for a, r in PAPER_CASES.items()}


def paper_case_responses(
    evaluation: str = DEFAULT_EVALUATION,
    record: GroundMotion | None = None,
    dt: float = DEFAULT_DT,
    time_scale: float = 1.0,
) -> tuple[dict[int, ResponseHistory], ResponseHistory]:
    """Responses of the paper's three designs and of the bare frame (Figs. 5, 8-10).

    ``time_scale`` multiplies the record's time axis first (default 1).
    """
    record = prepare_record(load_record() if record is None else record, dt, time_scale)
    designs = paper_case_designs(dt)
    responses = {a: simulate_history(d, record, evaluation) for a, d in designs.items()}
    bare = simulate_history(None, record, evaluation, model=HPAMDModel(), dt=dt)
    return responses, bare


def _frequency_matrices(
    design: GainDesign | None,
    evaluation: str,
    model: HPAMDModel | None,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    # (A, B, C, D, Δt) of closed_loop_frequency_system.
    model = design.model if design is not None else model
    A, F1, F0, K = recursion_matrices(design, evaluation, model=model, dt=dt)
    step = design.dt if design is not None else dt
    cy, dy = model.output_matrices()
    row = model.output_names.index(model.roof_acceleration_name)
    c_acc = cy[row] + dy[row, 0] * K  # u = K z
    C = np.vstack([c_acc, np.eye(A.shape[0])[model.state_index("roof_displacement")]])
    Dw = np.array([[dy[row, 1]], [0.0]])
    return A, (A @ F1 + F0)[:, None], C, C @ F1[:, None] + Dw, step


def closed_loop_frequency_system(
    design: GainDesign | None,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float = DEFAULT_DT,
) -> control.StateSpace:
    """Discrete closed loop from ẍ_g to the roof absolute acceleration and x_5.

    The recursion ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]`` in causal form
    (``ξ = z - F1 w``), with input ``ground_acceleration`` and outputs
    ``roof_absolute_acceleration`` (m/s² per m/s²) and ``roof_displacement``
    (m per m/s²); ``design=None`` is the bare frame of ``model`` under the
    same first-order hold.
    """
    import control  # deferred: only the python-control object needs it

    model = design.model if design is not None else model
    A, B, C, D, step = _frequency_matrices(design, evaluation, model, dt)
    return control.ss(A, B, C, D, step, inputs=[GROUND_ACCELERATION],
                      outputs=[model.roof_acceleration_name, "roof_displacement"])


def discrete_frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                                dt: float, omega: np.ndarray) -> np.ndarray:
    """``C (zI - A)⁻¹ B + D`` at ``z = e^{jωΔt}``, shape (outputs, inputs, len(omega)).

    Hand-written, not ``control.frequency_response``: importing python-control
    costs more than the whole report section that needs these curves.  The
    same arithmetic as python-control's evaluation without slycot (one LU
    solve per frequency, here batched).
    """
    z = np.exp(1j * np.asarray(omega, dtype=float) * dt)
    X = np.linalg.solve(z[:, None, None] * np.eye(A.shape[0]) - A, B)
    return np.moveaxis(C @ X + D, 0, -1)


def transfer_functions(
    frequencies_hz: Sequence[float] | None = None,
    evaluation: str = DEFAULT_EVALUATION,
    dt: float = DEFAULT_DT,
) -> dict:
    """Fig. 6: |roof absolute acceleration / ẍ_g| and |x_5 / ẍ_g|.

    Uncontrolled and α = 1, 2, 4 at the paper's R: the frequency responses
    (:func:`discrete_frequency_response`) of :func:`closed_loop_frequency_system`.

    Returns
    -------
    dict
        ``{"frequency_hz": f, "curves": {label: (accel_mag, disp_mag_s2)}}``.
    """
    f = np.linspace(0.05, 30.0, 1200) if frequencies_hz is None else np.asarray(
        frequencies_hz, dtype=float)
    omega = 2 * np.pi * f
    systems = {"uncontrolled": _frequency_matrices(None, evaluation, HPAMDModel(), dt)}
    for a, design in paper_case_designs(dt).items():
        systems[f"α = {a}"] = _frequency_matrices(design, evaluation, None, dt)
    curves = {}
    for label, (A, B, C, D, step) in systems.items():
        mag = np.abs(discrete_frequency_response(A, B, C, D, step, omega))
        curves[label] = (mag[0, 0], mag[1, 0])
    return {"frequency_hz": f, "curves": curves, "evaluation": evaluation}


def force_matched_reductions(curve: EfficiencyCurve, force_kgf: float) -> dict:
    """Reductions on ``curve`` where its peak force equals ``force_kgf``.

    Linear interpolation in log R between the two grid points around the
    force (the force grows monotonically as R falls); NaNs if out of range.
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


def paper_numbers(responses: dict[int, ResponseHistory], bare: ResponseHistory) -> dict:
    """Our values of the paper's quoted numbers, from the paper's three designs."""
    ours = {a: peak_metrics(r) for a, r in responses.items()}
    bare_m = peak_metrics(bare)
    red = {a: reductions(m, bare_m) for a, m in ours.items()}
    return {
        "alpha4_reduction_roof_absolute_acceleration":
            red[4]["roof_absolute_acceleration_peak_m_s2"],
        "alpha4_reduction_roof_displacement": red[4]["roof_displacement_peak_m"],
        "alpha4_reduction_sri": red[4]["sri"],
        "alpha4_amd_stroke_m": ours[4]["amd_stroke_peak_m"],
        "alpha4_actuator_stroke_m": ours[4]["actuator_stroke_peak_m"],
        "alpha4_force_kgf": ours[4]["actuator_force_peak_kgf"],
        "power_w": {a: m["hydraulic_power_peak_w"] for a, m in ours.items()},
        "reduction_sri": {a: r["sri"] for a, r in red.items()},
        "u_max_kgf": {a: m["actuator_force_peak_kgf"] for a, m in ours.items()},
        "uncontrolled": bare_m,
        "r_paper": {a: r_si_to_paper(resp.design.r) for a, resp in responses.items()},
        "actuator_force_peak_n": {a: m["actuator_force_peak_n"] for a, m in ours.items()},
    }


def alpha4_summary(design, record, evaluation, bare_metrics) -> dict:
    """Reductions and device demand of one design's response (a sensitivity row)."""
    return _summary(simulate_history(design, record, evaluation), bare_metrics)


def _summary(resp, bare_metrics) -> dict:
    m = peak_metrics(resp)
    r = reductions(m, bare_metrics)
    return {"acc": r["roof_absolute_acceleration_peak_m_s2"], "disp": r["roof_displacement_peak_m"],
            "sri": r["sri"], "stroke_cm": 100 * m["amd_stroke_peak_m"],
            "force_kgf": m["actuator_force_peak_kgf"], "power_w": m["hydraulic_power_peak_w"]}


def sensitivity_study(record) -> list[tuple[str, dict]]:
    """α = 4, R = 6e-7 under other readings of the paper (what we tried)."""
    rows = []
    r = PAPER_CASES[4]
    base_model = HPAMDModel(alpha=4)
    base = design_controller(base_model, r_paper=r)
    bare = peak_metrics(simulate_history(None, record, model=base_model))
    rows.append(("baseline: zoh, Δt = 0.01 s, coupling 'paper'",
                 alpha4_summary(base, record, "zoh", bare)))
    rows.append(("foh evaluation (eq. 19-22)", alpha4_summary(base, record, "foh", bare)))
    mom = design_controller(HPAMDModel(alpha=4, coupling="momentum"), r_paper=r)
    rows.append(("coupling 'momentum' (B = [-1/α; L/α])",
                 alpha4_summary(mom, record, "zoh", bare)))
    for dt in (0.005, 0.02):
        d = design_controller(base_model, r_paper=r, dt=dt)
        rec = resample(record, dt)
        bare_dt = peak_metrics(simulate_history(None, rec, model=base_model, dt=dt))
        batch = simulate_batch([d], rec, "zoh")
        if batch.stable[0]:
            rows.append((f"Δt = {dt:g} s (zoh)", _summary(batch.history(0), bare_dt)))
        else:
            rows.append((f"Δt = {dt:g} s (zoh): closed loop unstable", {}))
    ours = rows[0][1]["force_kgf"]
    pga = record.pga / STANDARD_GRAVITY * PAPER_NUMBERS["alpha4_force_kgf"] / ours
    scaled = scale_to_pga(record, pga)
    bare_s = peak_metrics(simulate_history(None, scaled, model=base_model))
    u_max = PAPER_NUMBERS["alpha4_force_kgf"]
    rows.append((f"record scaled to PGA {pga:.3f} g (matches u_max = {u_max:.0f} kgf)",
                 alpha4_summary(base, scaled, "zoh", bare_s)))
    return rows


def max_gap_at_equal_force(curve_a, curve_b, key) -> float:
    """Largest |difference| of a reduction between two curves at equal force."""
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
    """(best reduction, force at it, R at it)."""
    red = curve.reductions_of(key)
    if not np.any(np.isfinite(red)):
        return np.nan, np.nan, np.nan
    i = int(np.nanargmax(red))
    return float(red[i]), float(curve.actuator_force_peak_kgf[i]), float(curve.r_paper[i])
