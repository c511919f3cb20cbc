"""Robustness: the nominal design on frames with storey errors and with sensor noise.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..constants import DEFAULT_DT, N_STOREYS
from ..gain import GainDesign, design_controller
from ..lifted import lifted_recursion
from ..metrics import peak_metrics, peak_metrics_of_batch, reductions
from ..model import HPAMDModel
from ..modes import classify_poles, pole_frequency_damping, rigid_body_poles
from ..perturb import Perturbation, perturbed_model, sensor_noise, zoh_loop
from ..records import load_record
from ..response import BatchResponse, prepare_record, simulate_history
from ..saturation import limited_histories
from .alpha import CURVE_KEYS

__all__ = ['RobustnessStudy', 'robustness_study', 'paper_robustness_study', 'NOISE_LEVELS',
           'ROBUSTNESS_ERROR']



# --- Robustness --------------------------------------------

#: Relative error of the storey stiffness and damping of the study.
ROBUSTNESS_ERROR = 0.20
#: RMS of the sensor noise on both velocities (m/s), and seeds per level.
NOISE_LEVELS = (0.001, 0.005)
NOISE_SEEDS = 5


@dataclass
class RobustnessStudy:
    """A nominal design on perturbed frames and with noisy sensors.

    Attributes
    ----------
    design : GainDesign
        The nominal design.
    groups : dict
        ``group name -> list of rows``, one row per case: ``label``,
        ``stable``, ``spectral_radius``, ``first_mode_damping``,
        ``least_damping`` (zoh modal table of the perturbed loop) and the
        El Centro reductions (against the same perturbed frame uncontrolled)
        and peak force.
    nominal : dict
        The row of the unperturbed case.
    """

    design: GainDesign
    groups: dict
    nominal: dict

    def worst(self, group: str) -> dict:
        """Worst value of each quantity over a group (min reductions, max force).

        Parameters
        ----------
        group : str
            A key of :attr:`groups`.

        Returns
        -------
        dict
            The case count, the unstable count and the worst value of each quantity.
        """
        rows = self.groups[group]
        out = {"cases": len(rows), "unstable": sum(not r["stable"] for r in rows),
               "simulated": sum(bool(r.get("simulated", True)) for r in rows)}
        for key in ("first_mode_damping", "least_damping") + tuple(
                f"reduction_{k}" for k in CURVE_KEYS):
            out[key] = float(np.nanmin([r[key] for r in rows]))
        out["actuator_force_peak_kgf"] = float(np.nanmax([r["actuator_force_peak_kgf"]
                                                          for r in rows]))
        out["spectral_radius"] = float(np.nanmax([r["spectral_radius"] for r in rows]))
        return out


def _perturbation_groups(error: float) -> dict:
    # The cases are generated storey 1 (ground) first and handed to
    # Perturbation roof first (its order).
    z = (0.0,) * N_STOREYS
    groups = {"nominal": [Perturbation()]}
    groups["uniform K and C"] = [Perturbation(stiffness=(sk * error,) * N_STOREYS,
                                              damping=(sc * error,) * N_STOREYS)
                                 for sk in (-1, 1) for sc in (-1, 1)]
    one = []
    for which in ("stiffness", "damping"):
        for storey in range(N_STOREYS):
            for sign in (-1, 1):
                eps = list(z)
                eps[storey] = sign * error
                one.append(Perturbation(**{which: tuple(eps[::-1])}))
    groups["one storey at a time"] = one
    groups["every corner (2^10)"] = [
        Perturbation(stiffness=tuple(error * np.array(signs[:N_STOREYS][::-1])),
                     damping=tuple(error * np.array(signs[N_STOREYS:][::-1])))
        for signs in itertools.product((-1, 1), repeat=2 * N_STOREYS)]
    return groups


def robustness_study(design: GainDesign, record=None, error: float = ROBUSTNESS_ERROR,
                     noise_levels: Sequence[float] = NOISE_LEVELS,
                     noise_seeds: int = NOISE_SEEDS, corner_responses: int = 32,
                     seed: int = 5) -> RobustnessStudy:
    """Evaluate ``design`` (made on the nominal frame) on perturbed frames and noise.

    Parameters
    ----------
    design : GainDesign
    record : GroundMotion, optional
        Default El Centro.
    error : float
        ±error on each storey's stiffness and damping (0.2 = 20 %), see
        :mod:`control_design.perturb` for how a full matrix is perturbed.
    noise_levels : sequence of float
        RMS of white noise on both measured velocities (m/s).
    noise_seeds : int
        Noise realisations per level.
    corner_responses : int
        Of the 2^10 vertices of the box, all are checked for stability and
        damping; this many (drawn with ``seed``) also get an El Centro
        response.
    seed : int, default 5
        Seed of the draw of those vertices.

    Returns
    -------
    RobustnessStudy

    Notes
    -----
    Responses are linear (no actuator limits): the perturbations' effect
    alone.  The worst case of a box need not be at a vertex; for these
    smooth, nearly monotone dependences the vertices and the one-at-a-time
    cases bracket it.
    """

    record = prepare_record(load_record() if record is None else record, design.dt)
    rng = np.random.default_rng(seed)
    K = design.state_gain[0]
    groups: dict[str, list] = {}
    for name, perts in _perturbation_groups(float(error)).items():
        models = [perturbed_model(design.model, p) for p in perts]
        # The modal table needs each loop alone; the ground's hold only the
        # simulated cases (below).
        loops = [zoh_loop(m, K, design.dt, ground=False)[0] for m in models]
        rows = []
        # One call for the group: numpy solves each matrix of a stack on its
        # own (the same eigenvalues), without the per-call overhead.
        for p, poles in zip(perts, np.linalg.eigvals(np.stack(loops)), strict=True):
            rigid = rigid_body_poles(poles, design.dt)
            upper = poles[classify_poles(poles, exclude=rigid)[0]]
            radius = float(np.abs(poles[~rigid]).max())
            f, zeta = pole_frequency_damping(upper, design.dt)
            rows.append({"group": name, "label": p.label(), "stable": radius < 1.0,
                         "spectral_radius": radius,
                         # The loop has exactly the five structural pairs, the
                         # lowest in frequency is the first mode.
                         "first_mode_damping": float(zeta[np.argmin(f)]),
                         "least_damping": float(zeta.min()),
                         **{f"reduction_{k}": np.nan for k in CURVE_KEYS},
                         "actuator_force_peak_kgf": np.nan, "simulated": False})
        pick = np.arange(len(perts))
        if len(perts) > corner_responses:
            pick = np.sort(rng.choice(len(perts), corner_responses, replace=False))
        pick = [i for i in pick if rows[i]["stable"]]
        if pick:
            ctrl = _loop_metrics([zoh_loop(models[i], K, design.dt) for i in pick],
                                 [models[i] for i in pick],
                                 K, record, lifted_recursion, BatchResponse,
                                 peak_metrics_of_batch)
            bare_loops = [zoh_loop(models[i], np.zeros_like(K), design.dt) for i in pick]
            bare = _loop_metrics(bare_loops, [_bare(models[i]) for i in pick], None, record,
                                 lifted_recursion, BatchResponse, peak_metrics_of_batch)
            for i, m, b in zip(pick, ctrl, bare, strict=True):
                red = reductions(m, b)
                rows[i].update({f"reduction_{k}": red[k] for k in CURVE_KEYS},
                               actuator_force_peak_kgf=m["actuator_force_peak_kgf"], simulated=True)
        groups[name] = rows
    nominal = groups["nominal"][0]
    # Sensor noise on the nominal frame, superposed on the El Centro response.
    bare_nominal = peak_metrics(simulate_history(None, record, model=_bare(design.model)))
    for level in noise_levels:
        rows = []
        for s in range(int(noise_seeds)):
            noise = sensor_noise(record.n_samples, level, len(design.outputs), s)
            m = peak_metrics(limited_histories([design], record, None, noise=noise)[0])
            red = reductions(m, bare_nominal)
            rows.append(nominal | {"group": f"sensor noise {1e3 * level:g} mm/s RMS",
                                   "label": f"seed {s}",
                                   **{f"reduction_{k}": red[k] for k in CURVE_KEYS},
                                   "actuator_force_peak_kgf": m["actuator_force_peak_kgf"]})
        groups[f"sensor noise {1e3 * level:g} mm/s RMS"] = rows
    return RobustnessStudy(design=design, groups=groups, nominal=nominal)


def _bare(model):
    """The frame of ``model`` without its AMD device (the uncontrolled reference)."""
    return type(model)(alpha=model.alpha, mass=model.mass, coupling=model.coupling,
                       structure=(model.Ms, model.Cs, model.Ks))


def _loop_metrics(loops, models, K, record, lifted_recursion, BatchResponse,
                  batch_peak_metrics) -> list[dict]:
    """Peak metrics of zoh loops ``(A, F1, F0)`` (u = K z, or none), in chunks."""
    out = []
    for start in range(0, len(loops), 64):
        chunk = loops[start:start + 64]
        states = lifted_recursion(np.stack([c[0] for c in chunk]),
                                  np.stack([c[1] for c in chunk]),
                                  np.stack([c[2] for c in chunk]), record.accel)
        force = np.zeros(states.shape[:2]) if K is None else states @ K
        batch = BatchResponse(designs=[None if K is None else True] * len(chunk),
                              models=models[start:start + 64], evaluation="zoh",
                              record=record, states=states, force=force,
                              stable=np.ones(len(chunk), bool),
                              spectral_radius=np.ones(len(chunk)))
        out.extend(batch_peak_metrics(batch))
    return out


def paper_robustness_study(record=None, alpha: float = 4.0, r_paper: float = 6e-7,
                           dt: float = DEFAULT_DT) -> RobustnessStudy:
    """:func:`robustness_study` of the paper's design (default α = 4, R = 6e-7).

    Parameters
    ----------
    record : GroundMotion, optional
        The ground motion; El Centro by default.
    alpha : float, default 4.0
        Stroke amplification α (dimensionless).
    r_paper : float, default 6e-7
        Weighting R as printed in the paper.
    dt : float, optional
        Sampling interval (s).

    Returns
    -------
    RobustnessStudy
    """
    design = design_controller(HPAMDModel(alpha=alpha), r_paper=r_paper, dt=dt)
    return robustness_study(design, record)
