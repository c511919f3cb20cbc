"""Why the paper's SRI reductions (20 / 60 / 89 %) are not an energy integral.

The paper defines the structural response index as "the sum of the strain
energy and the kinetic energy of the structure during the entire
earthquake".  Read as the time integral of that energy, its reduction is
bounded from below by the damping the controller adds: the bare frame's first
mode has 0.35 % damping, and the integral of a lightly damped resonant
response falls quickly with damping.  :func:`damping_bound` adds damping to
the first mode of the bare frame alone (no actuator force at all) and
reports the integral's reduction; Table II's α = 1 loop adds about 3.8 % to
that mode.  :func:`sri_variants` evaluates other readings of the sentence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..constants import DEFAULT_DT, PAPER_NUMBERS, TABLE_II
from ..metrics import structural_response_index
from ..model import HPAMDModel
from ..records import GroundMotion
from ..response import ResponseHistory, prepare_record, simulate_history

__all__ = ["SRI_VARIANTS", "DampingBound", "damping_bound", "modal_frame", "sri_variants",
           "variant_deviation"]

#: Readings of the paper's SRI sentence: key -> description.
SRI_VARIANTS = {
    "integral": "∫ (strain + kinetic energy) dt, relative velocities (ours)",
    "peak": "peak of strain + kinetic energy",
    "sqrt_integral": "square root of the integral (an RMS-like measure)",
    "sqrt_peak": "square root of the peak energy (an amplitude)",
    "absolute_integral": "integral, kinetic energy of the absolute velocities",
    "absolute_peak": "peak, kinetic energy of the absolute velocities",
    "absolute_amd_integral": "integral, absolute velocities, the AMD's kinetic energy included",
    "absolute_amd_peak": "peak, absolute velocities, the AMD's kinetic energy included",
    "integral_per_input": "integral over the energy the ground puts into the frame",
}


def modal_frame(model: HPAMDModel, frequencies_hz=None, damping=None,
                added_first_mode_damping: float = 0.0) -> HPAMDModel:
    """The bare frame with other modal frequencies / damping ratios, same mode shapes.

    ``added_first_mode_damping`` adds to the first mode's damping ratio only
    (a rank-one change of C_s along the mass-normalised first mode).

    Parameters
    ----------
    model : HPAMDModel
        The frame.
    frequencies_hz : array_like, optional
        Modal frequencies (Hz), lowest first; the frame's by default.
    damping : array_like, optional
        Modal damping ratios (dimensionless).
    added_first_mode_damping : float, default 0.0
        Damping ratio added to the first mode.

    Returns
    -------
    HPAMDModel
    """
    ms, cs, ks = model.Ms, model.Cs, model.Ks
    w2, phi = scipy.linalg.eigh(ks, ms)  # mass-normalised: φᵀ M φ = I
    if frequencies_hz is not None or damping is not None:
        w = 2 * np.pi * np.asarray(frequencies_hz) if frequencies_hz is not None \
            else np.sqrt(w2)
        zeta = np.asarray(damping)
        mp = ms @ phi
        ks = mp @ np.diag(w ** 2) @ mp.T
        cs = mp @ np.diag(2 * zeta * w) @ mp.T
        w2 = w ** 2
    if added_first_mode_damping:
        v = ms @ phi[:, 0]
        cs = cs + 2 * added_first_mode_damping * math.sqrt(w2[0]) * np.outer(v, v)
    return HPAMDModel(alpha=model.alpha, mass=model.mass, structure=(ms, cs, ks))


@dataclass
class DampingBound:
    """SRI (integral) reduction of the bare frame by added damping alone.

    Attributes
    ----------
    added_damping : ndarray
        Damping ratios added to the first mode (dimensionless).
    sri_reduction : ndarray
        SRI reduction at each (fraction).
    table2_added : float
        Table II's α = 1 first-mode damping ratio less Table I's.
    table2_reduction : float
        SRI reduction at that added damping (fraction).
    table2_modes_reduction : dict of int to float
        SRI reduction of the frame given all of Table II's modes, by α (fraction).
    paper_reduction_alpha1 : float
        The paper's SRI reduction at α = 1 (fraction).
    """

    added_damping: np.ndarray  # added to the first mode's damping ratio
    sri_reduction: np.ndarray
    table2_added: float  # Table II α = 1 first-mode damping less Table I's
    table2_reduction: float  # the same, at Table II's added damping
    table2_modes_reduction: dict[int, float]  # frame with all of Table II's modes, per α
    paper_reduction_alpha1: float = PAPER_NUMBERS["reduction_sri"][1]

    def damping_for_paper_alpha1(self) -> float:
        """Added first-mode damping giving the paper's α = 1 SRI reduction (interpolated)."""
        return float(np.interp(self.paper_reduction_alpha1, np.r_[0.0, self.sri_reduction],
                               np.r_[0.0, self.added_damping]))


def damping_bound(record: GroundMotion, added=(0.001, 0.002, 0.005, 0.01),
                  dt: float = DEFAULT_DT) -> DampingBound:
    """SRI reduction of the bare frame with damping added to its first mode.

    Parameters
    ----------
    record : GroundMotion
        The ground motion.
    added : sequence of float, default (0.001, 0.002, 0.005, 0.01)
        Damping ratios added to the first mode (dimensionless).
    dt : float, optional
        Sampling interval (s).

    Returns
    -------
    DampingBound
    """
    rec = prepare_record(record, dt)
    bare = HPAMDModel()

    def sri(model):
        return structural_response_index(simulate_history(None, rec, model=model, dt=dt))

    s0 = sri(bare)
    added = np.asarray(added, dtype=float)
    red = np.array([1 - sri(modal_frame(bare, added_first_mode_damping=d)) / s0 for d in added])
    t2 = float(TABLE_II[1][1][0] - TABLE_II[None][1][0])
    t2_red = 1 - sri(modal_frame(bare, added_first_mode_damping=t2)) / s0
    modes = {a: 1 - sri(modal_frame(bare, *TABLE_II[a])) / s0 for a in (1, 2, 4)}
    return DampingBound(added, red, t2, float(t2_red), modes)


def cumulative_trapezoid(y: np.ndarray, dx: float) -> np.ndarray:
    """The running trapezoidal integral of ``y`` from 0, one value per sample.

    ``scipy.integrate.cumulative_trapezoid(y, dx=dx, initial=0)`` in the same
    arithmetic, written here because importing scipy.integrate (0.16 s) costs
    more than this whole account.
    """
    return np.concatenate(([0.0], np.cumsum(dx * (y[1:] + y[:-1]) / 2.0)))


def _variant_values(resp: ResponseHistory) -> dict[str, float]:
    m = resp.model
    x, v = resp.structure_displacements, resp.structure_velocities
    ground_v = cumulative_trapezoid(resp.ground_accel, resp.dt)
    strain = 0.5 * np.einsum("ti,ij,tj->t", x, m.Ks, x)
    kinetic = 0.5 * np.einsum("ti,ij,tj->t", v, m.Ms, v)
    va = v + ground_v[:, None]
    kinetic_abs = 0.5 * np.einsum("ti,ij,tj->t", va, m.Ms, va)
    amd_abs = (0.5 * m.mass * (resp.state_history[:, m.state_index("amd_velocity")] + ground_v) ** 2
               if resp.controlled else np.zeros_like(strain))
    # Energy the ground puts into the frame: ∫ -ẍ_g 1ᵀ M_s ẋ dt.
    ground_input = np.trapezoid(-resp.ground_accel * (v @ np.diag(m.Ms)), dx=resp.dt)

    def integral(e):
        return float(np.trapezoid(e, dx=resp.dt))

    e, e_abs, e_amd = strain + kinetic, strain + kinetic_abs, strain + kinetic_abs + amd_abs
    return {
        "integral": integral(e), "peak": float(e.max()),
        "sqrt_integral": math.sqrt(integral(e)), "sqrt_peak": math.sqrt(float(e.max())),
        "absolute_integral": integral(e_abs), "absolute_peak": float(e_abs.max()),
        "absolute_amd_integral": integral(e_amd), "absolute_amd_peak": float(e_amd.max()),
        "integral_per_input": integral(e) / abs(ground_input),
    }


def sri_variants(responses: dict[int, ResponseHistory],
                 bare: ResponseHistory) -> dict[str, dict[int, float]]:
    """Reduction of each of :data:`SRI_VARIANTS` for the paper's designs, by α.

    Parameters
    ----------
    responses : dict of int to ResponseHistory
        Responses of the paper's designs, by α.
    bare : ResponseHistory
        Response of the uncontrolled frame.

    Returns
    -------
    dict
        ``variant -> α -> reduction`` (fraction).
    """
    ref = _variant_values(bare)
    ours = {a: _variant_values(r) for a, r in responses.items()}
    return {k: {a: 1.0 - ours[a][k] / ref[k] for a in responses} for k in SRI_VARIANTS}


def variant_deviation(reductions_by_alpha: dict[int, float]) -> float:
    """RMS deviation (fraction) from the paper's 20 / 60 / 89 % over α = 1, 2, 4.

    Parameters
    ----------
    reductions_by_alpha : dict of int to float
        Reductions at α = 1, 2, 4 (fraction).

    Returns
    -------
    float
    """
    paper = PAPER_NUMBERS["reduction_sri"]
    return math.sqrt(np.mean([(reductions_by_alpha[a] - paper[a]) ** 2 for a in paper]))
