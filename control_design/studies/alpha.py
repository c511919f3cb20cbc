"""Which α really helps: the paper's cases at the actuator's force and stroke limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..actuator import MTS244
from ..constants import DEFAULT_DT, PAPER_AMD_MASS_KG, STANDARD_GRAVITY
from ..exceptions import GainConvergenceError
from ..gain import design_controller
from ..metrics import peak_metrics, peak_metrics_of_responses, reductions
from ..model import HPAMDModel
from ..records import load_record
from ..response import prepare_record, simulate_history
from ..saturation import limited_history_chunks

__all__ = ['AlphaStudy', 'alpha_study', 'CURVE_KEYS', 'LimitBinding', 'limit_binding']



# --- Which α really helps ----------------------------------

#: α of the study, and R as R_1 / α² with R_1 on this grid (paper's units):
#: the paper's own R (1e-5, 1e-6, 6e-7 for α = 1, 2, 4) follow 1/α² roughly,
#: and with the momentum coupling R_1/α² is exactly the α = 1 design (docs).
ALPHA_STUDY_ALPHAS = tuple(range(1, 9))
ALPHA_STUDY_R1_GRID = np.geomspace(1e-3, 1e-7, 17)
CURVE_KEYS = ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri")


@dataclass
class AlphaStudy:
    """Reductions against α at the actuator's limits, for each coupling.

    Attributes
    ----------
    rows : list of dict
        One per (coupling, α, R): ``coupling``, ``alpha``, ``r_paper``,
        ``stable``, the metrics with limits (``reduction_*``, peaks, seconds
        of saturation) and ``within_limits`` (the linear response respects
        every limit, so no saturation happens).
    alphas : tuple of int
        The stroke amplifications studied.
    limits : ActuatorLimits
        The actuator's limits the responses ran with.
    best : dict
        ``best[coupling][key]``: per α, the best reduction of ``key`` over R
        with the limits on (saturation allowed).
    best_within : dict
        ``best_within[coupling][key]``: the same among designs within limits.
    """

    rows: list
    alphas: tuple
    limits: object
    best: dict = field(default_factory=dict)
    best_within: dict = field(default_factory=dict)


def alpha_study(record=None, limits=None, alphas: Sequence[int] = ALPHA_STUDY_ALPHAS,
                r1_grid: Sequence[float] = ALPHA_STUDY_R1_GRID,
                couplings: Sequence[str] = ("paper", "momentum"),
                mass: float | None = None) -> AlphaStudy:
    """The α study: every (coupling, α, R) under ``record`` with ``limits``.

    Parameters
    ----------
    record : GroundMotion, optional
        Default El Centro.
    limits : ActuatorLimits, optional
        Default the MTS 244.11.
    alphas : sequence of int
    r1_grid : sequence of float
        R = R_1 / α² (paper's units).
    couplings : sequence of {"paper", "momentum"}
    mass : float, optional
        m_a (default 400 kg).

    Returns
    -------
    AlphaStudy
    """

    limits = MTS244 if limits is None else limits
    mass = PAPER_AMD_MASS_KG if mass is None else mass
    record = prepare_record(load_record() if record is None else record,
                            DEFAULT_DT)
    bare = peak_metrics(simulate_history(None, record, model=HPAMDModel(mass=mass)))
    keys, designs = [], []
    for coupling in couplings:
        for alpha in alphas:
            model = HPAMDModel(alpha=float(alpha), mass=mass, coupling=coupling)
            for r1 in r1_grid:
                r = float(r1) / alpha**2
                try:
                    designs.append(design_controller(model, r_paper=r))
                except GainConvergenceError:
                    continue
                keys.append((coupling, int(alpha), r))
    rows: list = [None] * len(designs)
    # A chunk of designs at a time: only each response's row is kept.
    for part, responses in limited_history_chunks(designs, record, limits):
        for i, resp, m in zip(part, responses, peak_metrics_of_responses(responses),
                              strict=True):
            rows[i] = _row(keys[i], resp, m, bare)
    study = AlphaStudy(rows=rows, alphas=tuple(int(a) for a in alphas), limits=limits)
    for coupling in couplings:
        study.best[coupling], study.best_within[coupling] = {}, {}
        for key in CURVE_KEYS:
            best, within = [], []
            for alpha in study.alphas:
                sel = [rw for rw in rows if rw["coupling"] == coupling and rw["alpha"] == alpha
                       and rw["stable"]]
                vals = [rw[f"reduction_{key}"] for rw in sel]
                best.append(max(vals) if vals else np.nan)
                inside = [rw[f"reduction_{key}"] for rw in sel if rw["within_limits"]]
                within.append(max(inside) if inside else np.nan)
            study.best[coupling][key] = np.array(best)
            study.best_within[coupling][key] = np.array(within)
    return study


def _row(key: tuple, resp, m: dict, bare: dict) -> dict:
    """The α study's row of one design's limited response ``resp`` (metrics ``m``)."""
    coupling, alpha, r = key
    stable = resp.extra["stable"]
    red = reductions(m, bare)
    lin_force = float(np.max(np.abs(resp.command)))
    row = {"coupling": coupling, "alpha": alpha, "r_paper": r, "stable": stable,
           "engine": resp.engine,
           "within_limits": bool(stable and resp.engine == "linear"),
           "actuator_force_peak_kgf": m["actuator_force_peak_kgf"],
           "command_peak_kgf": lin_force / STANDARD_GRAVITY,
           "actuator_stroke_peak_m": m["actuator_stroke_peak_m"],
           "actuator_velocity_peak_m_s": float(np.max(np.abs(resp.actuator_velocity))),
           "force_saturated_s": float(np.count_nonzero(resp.force_saturated) * resp.dt),
           "velocity_limited_s": float(np.count_nonzero(resp.velocity_limited) * resp.dt),
           "end_stop_s": float(np.count_nonzero(resp.at_end_stop) * resp.dt),
           "velocity_unheld_samples": int(np.count_nonzero(resp.velocity_unheld))}
    for k in CURVE_KEYS:
        row[f"reduction_{k}"] = red[k] if stable else np.nan
    return row


@dataclass
class LimitBinding:
    """Which limit the best momentum-coupled design of each α touches.

    Attributes
    ----------
    flow, force, free : list
        α whose best design (largest reduction of the key, stable) is
        flow-limited, force-saturated, or inside every limit.
    best_paper_index : int
        Index of the α with the largest reduction of the key with the
        paper's coupling.
    momentum_span : dict
        ``key -> (min, max)`` over α of the best momentum-coupled reductions.
    """

    flow: list
    force: list
    free: list
    best_paper_index: int
    momentum_span: dict = field(default_factory=dict)


def limit_binding(study: AlphaStudy,
                  key: str = "roof_absolute_acceleration_peak_m_s2") -> LimitBinding:
    """The limits binding at the best design of each α (see :class:`LimitBinding`).

    Parameters
    ----------
    study : AlphaStudy
        The α study.
    key : str, default "roof_absolute_acceleration_peak_m_s2"
        The metric whose best design is judged.

    Returns
    -------
    LimitBinding
    """
    i_pap = int(np.nanargmax(study.best["paper"][key]))
    rows_m = [r for r in study.rows if r["coupling"] == "momentum"]
    best_rows = {}
    for alpha in study.alphas:
        sel = [r for r in rows_m if r["alpha"] == alpha and r["stable"]]
        best_rows[alpha] = max(sel, key=lambda r: r[f"reduction_{key}"])
    flow = [al for al, r in best_rows.items() if r["velocity_limited_s"] > 0]
    force = [al for al, r in best_rows.items() if r["force_saturated_s"] > 0]
    free = [al for al in study.alphas if al not in flow + force]
    mom = study.best["momentum"]
    span = {k: (np.nanmin(mom[k]), np.nanmax(mom[k])) for k in CURVE_KEYS}
    return LimitBinding(flow=flow, force=force, free=free, best_paper_index=i_pap,
                        momentum_span=span)
