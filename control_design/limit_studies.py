"""The studies of issue 5: delay, drift, α at the actuator's limits, robustness, baselines.

* :func:`delay_sweep`: first-mode damping and spectral radius against the
  delay τ for the paper's law and the delay-aware law;
* :func:`drift_study`: AMD stroke under El Centro and an offset record, with
  and without centring, and the effect of centring on the modal table;
* :func:`alpha_study`: reductions against α at the actuator's limits, for both
  couplings;
* :func:`robustness_study`: one nominal design on perturbed frames (storey
  stiffness and damping) and with sensor noise;
* :func:`baseline_study`: LQR, Den Hartog TMD and the uncontrolled frame
  beside the HP-AMD.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._validation import check_choice, check_finite_array
from .closed_loop import RIGID_BODY_TOL, closed_loop_modes
from .constants import N_STOREYS, r_si_to_paper
from .delay import DelayedLaw, delay_aware_law, delayed_loop, paper_law
from .gain import GainDesign

__all__ = [
    "DELAY_LAWS",
    "law_for",
    "DelaySweep",
    "delay_sweep",
    "DriftStudy",
    "drift_study",
    "AlphaStudy",
    "alpha_study",
    "RobustnessStudy",
    "robustness_study",
    "BaselineStudy",
    "baseline_study",
    "CURVE_KEYS",
    "NOISE_LEVELS",
    "ROBUSTNESS_ERROR",
]

#: ``--design``: the eq. (18) gain as designed, or with the in-flight commands.
DELAY_LAWS = ("paper", "delay-aware")


def law_for(design: GainDesign, delay: float, kind: str = "paper") -> DelayedLaw:
    """The law ``kind`` (:data:`DELAY_LAWS`) of ``design`` for the delay ``τ``."""
    check_choice("design", kind, DELAY_LAWS)
    return paper_law(design, delay) if kind == "paper" else delay_aware_law(design, delay)


def _damping(z: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    s = np.log(z.astype(complex)) / dt
    return np.abs(s) / (2 * np.pi), -s.real / np.abs(s)


@dataclass
class DelaySweep:
    """Closed-loop poles of one design and law over a grid of delays.

    Attributes
    ----------
    delays : ndarray, shape (n,)
        τ (s), increasing from 0.
    law : str
        ``"paper"`` or ``"delay-aware"``.
    first_mode_frequency_hz, first_mode_damping : ndarray, shape (n,)
        The first structural mode, followed from τ = 0 (the zoh modal table)
        by continuity in τ.
    least_damping, least_damped_frequency_hz : ndarray, shape (n,)
        The smallest damping ratio of any complex pole of the loop (negative
        when it is unstable), and that pole's frequency: no identification of
        modes needed.
    spectral_radius : ndarray, shape (n,)
        max |z| of the loop, the AMD's rigid-body pole (z = 1) excluded.
    stable : ndarray of bool, shape (n,)
    """

    design: GainDesign
    law: str
    delays: np.ndarray
    first_mode_frequency_hz: np.ndarray
    first_mode_damping: np.ndarray
    least_damping: np.ndarray
    least_damped_frequency_hz: np.ndarray
    spectral_radius: np.ndarray
    stable: np.ndarray
    info: dict = field(default_factory=dict)

    def rows(self) -> list[dict]:
        return [{"alpha": self.design.model.alpha, "r_paper": self.info["r_paper"],
                 "law": self.law, "delay_s": float(tau),
                 "delay_samples": float(tau / self.design.dt),
                 "first_mode_frequency_hz": float(self.first_mode_frequency_hz[i]),
                 "first_mode_damping_ratio": float(self.first_mode_damping[i]),
                 "least_damping_ratio": float(self.least_damping[i]),
                 "least_damped_frequency_hz": float(self.least_damped_frequency_hz[i]),
                 "spectral_radius": float(self.spectral_radius[i]),
                 "stable": bool(self.stable[i])}
                for i, tau in enumerate(self.delays)]


def delay_sweep(design: GainDesign, delays: Sequence[float], law: str = "paper"
                ) -> DelaySweep:
    """First-mode damping and spectral radius against the delay.

    Parameters
    ----------
    design : GainDesign
    delays : sequence of float
        Increasing, starting at 0, fine enough for the poles to move little
        between neighbours (a step of Δt/40 is ample).
    law : {"paper", "delay-aware"}

    Notes
    -----
    At τ = 0 the first mode is that of the zoh modal table
    (:func:`~control_design.closed_loop.closed_loop_modes`, followed from the
    open loop by a root locus).  Each further τ pairs it with the nearest
    pole of the next loop: a continuation in τ, one eigenvalue problem per
    delay, where a root locus per delay
    (:func:`~control_design.delay.delayed_modes`, the check in the tests)
    costs dozens.  The higher modes are not followed: with a delay their
    poles come close to the delay line's, and which is "mode 4" depends on
    the path (τ or gain); ``least_damping`` needs no such choice.
    """
    delays = check_finite_array("delays", delays, ndim=1)
    if delays.size == 0 or delays[0] != 0.0 or np.any(np.diff(delays) <= 0):
        raise ValueError("delays must increase strictly from 0")
    check_choice("law", law, DELAY_LAWS)
    zoh = closed_loop_modes(design, "zoh")
    current = complex(zoh.modes[0].z)
    n = delays.size
    freq, zeta, least, least_f, radius = (np.empty(n) for _ in range(5))
    stable = np.empty(n, bool)
    for i, tau in enumerate(delays):
        poles = np.linalg.eigvals(delayed_loop(design.model, design.dt,
                                               law_for(design, tau, law)).A)
        rigid = np.abs(poles - 1.0) < RIGID_BODY_TOL
        upper = poles[~rigid & (poles.imag > 1e-9)]
        if i > 0:
            current = complex(upper[np.argmin(np.abs(upper - current))])
        f, z = _damping(np.array([current]), design.dt)
        freq[i], zeta[i] = f[0], z[0]
        f_all, z_all = _damping(upper, design.dt)
        j = int(np.argmin(z_all))
        least[i], least_f[i] = z_all[j], f_all[j]
        others = np.abs(poles[~rigid])
        radius[i] = float(others.max()) if others.size else 0.0
        stable[i] = bool(np.all(others < 1.0))
    return DelaySweep(design=design, law=law, delays=delays, first_mode_frequency_hz=freq,
                      first_mode_damping=zeta, least_damping=least,
                      least_damped_frequency_hz=least_f, spectral_radius=radius,
                      stable=stable, info={"r_paper": r_si_to_paper(design.r)})


# --- Which α really helps (issue 5, item 4) ----------------------------------

#: α of the study, and R as R_1 / α² with R_1 on this grid (paper's units):
#: the paper's own R (1e-5, 1e-6, 6e-7 for α = 1, 2, 4) follow 1/α² roughly,
#: and with the momentum coupling R_1/α² is exactly the α = 1 design (docs).
ALPHA_STUDY_ALPHAS = tuple(range(1, 9))
ALPHA_STUDY_R1_GRID = np.geomspace(1e-3, 1e-7, 17)
CURVE_KEYS = ("roof_abs_accel_peak_m_s2", "roof_disp_peak_m", "sri")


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
    best : dict
        ``best[coupling][key]``: per α, the best reduction of ``key`` over R
        with the limits on (saturation allowed), and
        ``best_within[coupling][key]`` the best among designs within limits.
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
    """
    from .constants import PAPER_AMD_MASS_KG
    from .gain import GainConvergenceError, design_controller
    from .limits import MTS244, simulate_limited_batch
    from .metrics import peak_metrics, reductions
    from .model import HPAMDModel
    from .records import load_record
    from .response import prepare_record, simulate

    limits = MTS244 if limits is None else limits
    mass = PAPER_AMD_MASS_KG if mass is None else mass
    record = prepare_record(load_record() if record is None else record, 0.01)
    bare = peak_metrics(simulate(None, record, model=HPAMDModel(mass=mass)))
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
    responses = simulate_limited_batch(designs, record, limits)
    rows = []
    for (coupling, alpha, r), resp in zip(keys, responses, strict=True):
        stable = resp.extra["stable"]
        m = peak_metrics(resp)
        red = reductions(m, bare)
        lin_force = float(np.max(np.abs(resp.command)))
        row = {"coupling": coupling, "alpha": alpha, "r_paper": r, "stable": stable,
               "engine": resp.engine,
               "within_limits": bool(stable and resp.engine == "linear"),
               "force_peak_kgf": m["force_peak_kgf"],
               "command_peak_kgf": lin_force / 9.80665,
               "actuator_stroke_peak_m": m["actuator_stroke_peak_m"],
               "actuator_velocity_peak_m_s": float(np.max(np.abs(resp.actuator_velocity))),
               "force_saturated_s": float(np.count_nonzero(resp.force_saturated) * resp.dt),
               "velocity_limited_s": float(np.count_nonzero(resp.velocity_limited)
                                           * resp.dt),
               "end_stop_s": float(np.count_nonzero(resp.at_end_stop) * resp.dt),
               "velocity_unheld_samples": int(np.count_nonzero(resp.velocity_unheld))}
        for key in CURVE_KEYS:
            row[f"reduction_{key}"] = red[key] if stable else np.nan
        rows.append(row)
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


# --- Robustness (issue 5, item 5) --------------------------------------------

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
        """Worst value of each quantity over a group (min reductions, max force)."""
        rows = self.groups[group]
        out = {"cases": len(rows), "unstable": sum(not r["stable"] for r in rows),
               "simulated": sum(bool(r.get("simulated", True)) for r in rows)}
        for key in ("first_mode_damping", "least_damping") + tuple(
                f"reduction_{k}" for k in CURVE_KEYS):
            out[key] = float(np.nanmin([r[key] for r in rows]))
        out["force_peak_kgf"] = float(np.nanmax([r["force_peak_kgf"] for r in rows]))
        out["spectral_radius"] = float(np.nanmax([r["spectral_radius"] for r in rows]))
        return out


def _perturbation_groups(error: float) -> dict:
    from .robustness import Perturbation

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
                one.append(Perturbation(**{which: tuple(eps)}))
    groups["one storey at a time"] = one
    groups["every corner (2^10)"] = [
        Perturbation(stiffness=tuple(error * np.array(signs[:N_STOREYS])),
                     damping=tuple(error * np.array(signs[N_STOREYS:])))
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
        :mod:`control_design.robustness` for how a full matrix is perturbed.
    noise_levels : sequence of float
        RMS of white noise on both measured velocities (m/s).
    noise_seeds : int
        Noise realisations per level.
    corner_responses : int
        Of the 2^10 vertices of the box, all are checked for stability and
        damping; this many (drawn with ``seed``) also get an El Centro
        response.

    Notes
    -----
    Responses are linear (no actuator limits): the perturbations' effect
    alone.  The worst case of a box need not be at a vertex; for these
    smooth, nearly monotone dependences the vertices and the one-at-a-time
    cases bracket it.
    """
    from .limits import simulate_limited_batch
    from .metrics import _batch_peak_metrics, peak_metrics, reductions
    from .records import load_record
    from .response import BatchResponse, lifted_recursion, prepare_record, simulate
    from .robustness import perturbed_model, sensor_noise, zoh_loop

    record = prepare_record(load_record() if record is None else record, design.dt)
    rng = np.random.default_rng(seed)
    K = design.state_gain[0]
    groups: dict[str, list] = {}
    for name, perts in _perturbation_groups(float(error)).items():
        models = [perturbed_model(design.model, p) for p in perts]
        loops = [zoh_loop(m, K, design.dt) for m in models]
        rows = []
        for p, (A, _, _) in zip(perts, loops, strict=True):
            poles = np.linalg.eigvals(A)
            rigid = np.abs(poles - 1.0) < RIGID_BODY_TOL
            upper = poles[~rigid & (poles.imag > 1e-9)]
            radius = float(np.abs(poles[~rigid]).max())
            f, zeta = _damping(upper, design.dt)
            rows.append({"group": name, "label": p.label(), "stable": radius < 1.0,
                         "spectral_radius": radius,
                         # The loop has exactly the five structural pairs, the
                         # lowest in frequency is the first mode.
                         "first_mode_damping": float(zeta[np.argmin(f)]),
                         "least_damping": float(zeta.min()),
                         **{f"reduction_{k}": np.nan for k in CURVE_KEYS},
                         "force_peak_kgf": np.nan, "simulated": False})
        pick = np.arange(len(perts))
        if len(perts) > corner_responses:
            pick = np.sort(rng.choice(len(perts), corner_responses, replace=False))
        pick = [i for i in pick if rows[i]["stable"]]
        if pick:
            ctrl = _loop_metrics([loops[i] for i in pick], [models[i] for i in pick],
                                 K, record, lifted_recursion, BatchResponse,
                                 _batch_peak_metrics)
            bare_loops = [zoh_loop(models[i], np.zeros_like(K), design.dt) for i in pick]
            bare = _loop_metrics(bare_loops, [_bare(models[i]) for i in pick], None, record,
                                 lifted_recursion, BatchResponse, _batch_peak_metrics)
            for i, m, b in zip(pick, ctrl, bare, strict=True):
                red = reductions(m, b)
                rows[i].update({f"reduction_{k}": red[k] for k in CURVE_KEYS},
                               force_peak_kgf=m["force_peak_kgf"], simulated=True)
        groups[name] = rows
    nominal = groups["nominal"][0]
    # Sensor noise on the nominal frame, superposed on the El Centro response.
    bare_nominal = peak_metrics(simulate(None, record, model=_bare(design.model)))
    for level in noise_levels:
        rows = []
        for s in range(int(noise_seeds)):
            noise = sensor_noise(record.n_samples, level, len(design.outputs), s)
            m = peak_metrics(simulate_limited_batch([design], record, None, noise=noise)[0])
            red = reductions(m, bare_nominal)
            rows.append(nominal | {"group": f"sensor noise {1e3 * level:g} mm/s RMS",
                                   "label": f"seed {s}",
                                   **{f"reduction_{k}": red[k] for k in CURVE_KEYS},
                                   "force_peak_kgf": m["force_peak_kgf"]})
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


# --- Baselines (issue 5, item 6) ---------------------------------------------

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
        ``label -> {"force_peak_kgf": array, "reduction_<key>": array,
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
    """
    from .baselines import den_hartog_tmd, lqr_design
    from .constants import PAPER_AMD_MASS_KG
    from .gain import GainConvergenceError, design_controller
    from .metrics import batch_metrics, peak_metrics, reductions
    from .model import HPAMDModel
    from .records import load_record
    from .response import prepare_record, simulate

    record = prepare_record(load_record() if record is None else record, 0.01)
    model = HPAMDModel(alpha=alpha)
    bare = peak_metrics(simulate(None, record, model=model))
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
                 "force_peak_kgf": np.array([m["force_peak_kgf"] if m["stable"] else np.nan
                                             for m in metrics])}
        for key in CURVE_KEYS:
            curve[f"reduction_{key}"] = np.array(
                [reductions(m, bare)[key] if m["stable"] else np.nan for m in metrics])
        curves[label] = curve
    tmd = den_hartog_tmd(PAPER_AMD_MASS_KG)
    tmd_resp = simulate(None, record, model=tmd.model)
    rows = []

    def add(label, resp, metrics=None):
        m = peak_metrics(resp) if metrics is None else metrics
        red = reductions(m, bare)
        rows.append({"label": label, **{k: m[k] for k in CURVE_KEYS},
                     **{f"reduction_{k}": red[k] for k in CURVE_KEYS},
                     "force_peak_kgf": m["force_peak_kgf"],
                     "amd_stroke_peak_m": float(np.max(np.abs(resp.amd_stroke)))
                     if resp is not None else None})

    rows.append({"label": "uncontrolled", **{k: bare[k] for k in CURVE_KEYS},
                 **{f"reduction_{k}": 0.0 for k in CURVE_KEYS}, "force_peak_kgf": None,
                 "amd_stroke_peak_m": None})
    add(f"TMD, Den Hartog (m = {tmd.mass:g} kg, f = {tmd.frequency_ratio:.3f}·f_1, "
        f"ζ = {tmd.damping_ratio:.3f})", tmd_resp)
    hp = design_controller(model, r_paper=r_paper)
    add(f"HP-AMD α = {alpha:g}, R = {r_paper:g}", simulate(hp, record, "zoh"))
    lqr = lqr_design(model, r_paper=r_paper)
    add(f"discrete LQR α = {alpha:g}, R = {r_paper:g}", simulate(lqr, record, "zoh"))
    return BaselineStudy(curves=curves, table=rows, tmd=tmd)


# --- Drift and centring (issue 5, item 3) ------------------------------------

#: The offset of the drift study: 0.005 g, a baseline-uncorrected record.
DRIFT_OFFSET_G = 0.005
#: Centring frequencies of the study (Hz, the mass block alone), undamped.
CENTERING_HZ = (0.2, 0.5)


@dataclass
class DriftStudy:
    """Stroke histories with and without centring, and the modal tables.

    Attributes
    ----------
    responses : dict
        ``(record label, centring label) -> LimitedResponse`` (MTS limits on).
    modal : dict
        ``centring label -> ModalAnalysis`` (zoh).
    drift_speed : float
        Closed-form drift speed ``-α m_a a_0 / G_a`` of the uncentred design
        under the offset (m/s).
    offset : float
        ``a_0`` (m/s²).
    """

    responses: dict
    modal: dict
    designs: dict
    drift_speed: float
    offset: float


def drift_study(record=None, alpha: float = 4.0, r_paper: float = 6e-7,
                offset_g: float = DRIFT_OFFSET_G, centering_hz=CENTERING_HZ,
                pad_seconds: float = 30.0) -> DriftStudy:
    """The AMD stroke under El Centro and under the offset record, centred or not."""
    from .constants import STANDARD_GRAVITY
    from .drift import centered_model, offset_record
    from .gain import design_controller
    from .limits import MTS244, simulate_limited_batch
    from .model import HPAMDModel
    from .records import load_record
    from .response import prepare_record

    record = prepare_record(load_record() if record is None else record, 0.01)
    a0 = offset_g * STANDARD_GRAVITY
    base = HPAMDModel(alpha=alpha)
    designs = {"velocity feedback only": design_controller(base, r_paper=r_paper)}
    for f in centering_hz:
        designs[f"centring {f:g} Hz"] = design_controller(centered_model(base, f),
                                                          r_paper=r_paper)
    records = {record.name: offset_record(record, 0.0, name=record.name,
                                          pad_seconds=pad_seconds),
               f"{record.name} + {offset_g:g} g offset":
               offset_record(record, a0, pad_seconds=pad_seconds)}
    responses = {}
    for rlabel, rec in records.items():
        batch = simulate_limited_batch(list(designs.values()), rec, MTS244)
        for clabel, resp in zip(designs, batch, strict=True):
            responses[rlabel, clabel] = resp
    modal = {label: closed_loop_modes(d, "zoh") for label, d in designs.items()}
    d0 = designs["velocity feedback only"]
    g_a = d0.gain[0, d0.outputs.index("amd_velocity")]
    return DriftStudy(responses=responses, modal=modal, designs=designs,
                      drift_speed=-alpha * d0.model.mass * a0 / g_a, offset=a0)
