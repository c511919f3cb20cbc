"""Baselines: the HP-AMD against a passive TMD and an LQR active mass driver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..baselines import den_hartog_tmd, lqr_design
from ..constants import PAPER_AMD_MASS_KG
from ..exceptions import GainConvergenceError
from ..gain import design_controller
from ..metrics import peak_metrics, reductions
from ..model import HPAMDModel
from ..records import load_record
from ..response import batch_metrics, prepare_record, simulate_history
from .alpha import CURVE_KEYS

__all__ = ['BaselineStudy', 'baseline_study', 'tmd_reductions']



# --- Baselines ---------------------------------------------

#: R grids (paper's units) of the baseline efficiency curves: the LQR's
#: infinite-horizon index needs far larger R for the same force.
BASELINE_R_GRID = np.geomspace(1e-4, 1e-7, 25)
LQR_R_GRID = np.geomspace(1.0, 1e-7, 29)


@dataclass
class BaselineStudy:
    """HP-AMD, discrete LQR, Den Hartog TMD and the bare frame under one record.

    Attributes
    ----------
    curves : dict
        ``label -> {"actuator_force_peak_kgf": array, "reduction_<key>": array,
        "r_paper": array}`` over :data:`BASELINE_R_GRID` (zoh, linear).
    table : list of dict
        El Centro metrics of single designs: ``label``, the peak metrics,
        reductions, AMD stroke.
    tmd : TunedMassDamper
    """

    curves: dict
    table: list
    tmd: object


def baseline_study(record=None, alpha: float = 4.0, r_grid=BASELINE_R_GRID,
                   lqr_r_grid=LQR_R_GRID, r_paper: float = 6e-7) -> BaselineStudy:
    """Efficiency curves and El Centro metrics of the HP-AMD and the baselines.

    Parameters
    ----------
    record : GroundMotion, optional
        Default El Centro.
    alpha : float
        α of the HP-AMD and of the LQR's plant (both with the paper's coupling).
    r_grid, lqr_r_grid : sequence of float
        R (paper's units) of the HP-AMD's and of the LQR's curve.
    r_paper : float
        R of the single designs in the table.

    Returns
    -------
    BaselineStudy
    """

    record = prepare_record(load_record() if record is None else record, 0.01)
    model = HPAMDModel(alpha=alpha)
    bare = peak_metrics(simulate_history(None, record, model=model))
    makers = {f"HP-AMD, output feedback (α = {alpha:g})":
              (lambda r: design_controller(model, r_paper=r), r_grid),
              f"discrete LQR, state feedback (α = {alpha:g})":
              (lambda r: lqr_design(model, r_paper=r), lqr_r_grid)}
    curves = {}
    for label, (make, grid) in makers.items():
        designs, rs = [], []
        for r in grid:
            try:
                designs.append(make(float(r)))
                rs.append(float(r))
            except GainConvergenceError:
                continue
        metrics = batch_metrics(designs, record, "zoh")
        curve = {"r_paper": np.array(rs),
                 "actuator_force_peak_kgf": np.array(
                     [m["actuator_force_peak_kgf"] if m["stable"] else np.nan
                      for m in metrics])}
        for key in CURVE_KEYS:
            curve[f"reduction_{key}"] = np.array(
                [reductions(m, bare)[key] if m["stable"] else np.nan for m in metrics])
        curves[label] = curve
    tmd = den_hartog_tmd(PAPER_AMD_MASS_KG)
    tmd_resp = simulate_history(None, record, model=tmd.model)
    rows = []

    def add(label, resp, metrics=None):
        m = peak_metrics(resp) if metrics is None else metrics
        red = reductions(m, bare)
        rows.append({"label": label, **{k: m[k] for k in CURVE_KEYS},
                     **{f"reduction_{k}": red[k] for k in CURVE_KEYS},
                     "actuator_force_peak_kgf": m["actuator_force_peak_kgf"],
                     "amd_stroke_peak_m": float(np.max(np.abs(resp.amd_stroke)))
                     if resp is not None else None})

    rows.append({"label": "uncontrolled", **{k: bare[k] for k in CURVE_KEYS},
                 **{f"reduction_{k}": 0.0 for k in CURVE_KEYS}, "actuator_force_peak_kgf": None,
                 "amd_stroke_peak_m": None})
    add(f"TMD, Den Hartog (m = {tmd.mass:g} kg, f = {tmd.frequency_ratio:.3f}·f_1, "
        f"ζ = {tmd.damping_ratio:.3f})", tmd_resp)
    hp = design_controller(model, r_paper=r_paper)
    add(f"HP-AMD α = {alpha:g}, R = {r_paper:g}", simulate_history(hp, record, "zoh"))
    lqr = lqr_design(model, r_paper=r_paper)
    add(f"discrete LQR α = {alpha:g}, R = {r_paper:g}", simulate_history(lqr, record, "zoh"))
    return BaselineStudy(curves=curves, table=rows, tmd=tmd)


def tmd_reductions(record) -> dict:
    """Reductions of a Den Hartog TMD (the default mass) against the bare frame.

    Parameters
    ----------
    record : GroundMotion
        The ground motion.

    Returns
    -------
    dict
        Reduction of each peak metric (fraction; None where undefined).
    """
    bare = peak_metrics(simulate_history(None, record, model=HPAMDModel()))
    return reductions(peak_metrics(simulate_history(None, record,
                                                    model=den_hartog_tmd().model)), bare)
