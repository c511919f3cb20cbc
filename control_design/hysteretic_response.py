"""Earthquake responses of hysteretic buildings under the sampled controller (docs/HYSTERESIS.md).

The controller is today's: every Δt it samples the outputs ``y_k = D z_k``,
computes ``u_k = sat(K_y (y_k + n_k) + Σ_j K_j u_(k-j))`` (the law of
:mod:`control_design.laws`, force limit and sensor noise included), and the
command acts from ``t_k + τ``, held; the ground acceleration is the record
interpolated linearly between samples.  The gain is designed on the model
at its initial stiffness.  The actuator's flow and stroke limits act at the
samples as on a linear building (:mod:`control_design.hysteretic_limits`).

Between samples the structure is integrated with a substep ``h = Δt / m``:

* ``"bilinear"`` (:class:`BilinearStoreys`): the building is linear while no
  storey changes between elastic and yielding, so each substep is the exact
  exponential of an augmented linear system (states, held command, storey
  offsets, ground value and slope); a storey that yields or unloads inside a
  substep is found by a cubic Hermite search and located exactly by Newton
  steps on the exact flow, and the substep goes on from there with the new
  stiffness.  The substep only sets how finely yielding is looked for.
* ``"bouc-wen"`` (:class:`BoucWenStoreys`): classical fourth-order
  Runge-Kutta on states, ``z`` and the energy integrals, with the ground
  exact at the stages.

Written by hand: no library integrates hysteretic storeys under a sampled
controller (scipy's ``solve_ivp`` would restart at every sample and every
yield, python-control has no nonlinear stepper, OpenSees is the slow
cross-check of ``tests``), and the bilinear integrator's exactness between
events is what makes it both fast and exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, partial

import numpy as np

from .actuator import ActuatorLimits
from .bilinear_storeys import BilinearStoreys
from .constants import DEFAULT_DT
from .histories import ResponseHistory
from .hysteresis import DivergenceError, Hysteresis, storey_springs
from .hysteretic_limits import LimitRecord, advance_sample, limited_sample, sample_limits
from .hysteretic_stretches import STRETCH_AFTER, STRETCH_MAX, stretch, try_stretch
from .kept import arrays_key
from .laws import DelayedLaw, delay_split, paper_law
from .metrics import AMD_KEYS, DRIFT_PEAKS, amd_metric_key, metric_keys, metric_set, reductions
from .response import prepare_record
from .storey_plants import BoucWenStoreys
from .validation import check_finite_array

__all__ = ["DEFAULT_SUBSTEPS", "HystereticHistory", "simulate_hysteretic", "DivergenceError",
           "DIVERGED_DUCTILITY", "HYSTERETIC_KEYS", "hysteretic_peak_metrics",
           "hysteretic_response_metrics", "STRETCH_MAX"]

#: Substeps per controller sample (Δt = 10 ms: a 1 ms substep).
DEFAULT_SUBSTEPS = 10
#: A ductility beyond any physical meaning: the run is stopped as diverged.
DIVERGED_DUCTILITY = 1e3
_DIVERGENCE_EVERY = 64  # samples between divergence checks


@dataclass
class _Controller:
    """The sampled law: ``u_k = sat(K_y y_k + Σ_j K_j u_(k-j) + G n_k)``."""

    output_gain: np.ndarray  # (k, r)
    command_gains: np.ndarray  # (L, k, k)
    D: np.ndarray  # (r, nz)
    whole: int  # whole samples of delay
    fraction_substeps: int  # substeps of the delay's fraction of a sample (0: none)
    force_limit: np.ndarray  # (k,), inf: none
    stroke_limit: np.ndarray  # (k,) at the piston (m), inf: none
    velocity_limit: np.ndarray  # (k,) at the piston (m/s), inf: none
    limits: object = None  # as given, for the response

    @property
    def key(self) -> tuple:
        """What a linear stretch depends on (the force limit is checked, not modelled)."""
        return (arrays_key(self.output_gain, self.command_gains, self.D), self.whole,
                self.fraction_substeps)



def _controller(design, law: DelayedLaw | None, limits, substeps: int, dt: float,
                k: int, nz: int) -> _Controller:
    if design is None:  # the uncontrolled building: a controller that sends nothing
        if limits is not None or law is not None:
            raise ValueError("law and limits need a controller (design)")
        return _Controller(np.zeros((k, 1)), np.zeros((0, k, k)), np.zeros((1, nz)), 0, 0,
                           np.full(k, np.inf), np.full(k, np.inf), np.full(k, np.inf))
    law = paper_law(design, 0.0) if law is None else law
    if not isinstance(law, DelayedLaw):
        raise ValueError("law must be a DelayedLaw (control_design.laws) or None")
    whole, fraction, _ = delay_split(law.delay, dt)
    frac_sub = fraction * substeps / dt
    if abs(frac_sub - round(frac_sub)) > 1e-6:
        raise ValueError(f"substeps: the delay's fraction of a sample ({fraction:g} s) must "
                         f"be a whole number of substeps (Δt / substeps = "
                         f"{dt / substeps:g} s); choose substeps so that it is")
    bounds = np.full((3, k), np.inf)  # F, S, V per actuator
    if limits is not None:
        items = list(limits) if isinstance(limits, (list, tuple)) else [limits] * k
        if len(items) != k or not all(isinstance(x, ActuatorLimits) for x in items):
            raise ValueError(f"limits must be one ActuatorLimits or one per actuator ({k})")
        bounds = np.array([item.bounds() for item in items], float).T
    return _Controller(np.asarray(law.output_gain, float), law.command_gain_blocks(),
                       np.asarray(law.D, float), whole, int(round(frac_sub)), *bounds,
                       limits=limits)


class HystereticHistory(ResponseHistory):
    """A :class:`~control_design.histories.ResponseHistory` of a hysteretic building.

    Besides the states and actuator forces at the samples (the force acting
    as each sample starts, as in a response of the saturating engine):

    Parameters
    ----------
    hysteresis : Hysteresis
    substeps : int
    storey_force : ndarray, shape (T, n)
        Storey forces (N), storey 1 (the ground storey) first.
    hysteretic_variable : ndarray, shape (T, n)
        ``z`` of each storey.
    command, controller_force : ndarray or None
        The command before and after the force limit (None uncontrolled).
    dissipated_energy : ndarray, shape (n,)
        Hysteretic energy of each storey over the record (J).
    yielded : ndarray of bool, shape (n,)
        Storeys that yielded (bilinear: entered the plastic branch;
        Bouc-Wen: a drift beyond ``d_y``).
    residual_drift : ndarray, shape (n,)
        ``d - f / k`` at the end: the drift each storey keeps when it
        unloads at its initial stiffness (m); 0 for an elastic storey.
    energy : dict or None
        With ``energy=True``: the energy balance (J) over the record,
        ``input``, ``damped``, ``actuator``, ``hysteretic``, ``kinetic``,
        ``strain`` (at the end).
    **arrays
        The parameters of :class:`~control_design.histories.ResponseHistory`.

    Each parameter is an attribute of the same name.
    """

    def __init__(self, *, hysteresis, substeps, storey_force, hysteretic_variable,
                 command, controller_force, dissipated_energy, yielded, residual_drift,
                 energy, **arrays) -> None:
        super().__init__(**arrays)
        self.hysteresis, self.substeps = hysteresis, substeps
        self.storey_force, self.hysteretic_variable = storey_force, hysteretic_variable
        self.command, self.controller_force = command, controller_force
        self.dissipated_energy, self.yielded = dissipated_energy, yielded
        self.residual_drift, self.energy = residual_drift, energy

    @cached_property
    def roof_abs_accel(self) -> np.ndarray:
        """ẍ_n + ẍ_g (m/s²): the initial-stiffness model's, less the storeys' departure
        from their initial stiffness."""
        m = self.model
        c, d_u, d_w = m.roof_acceleration_terms()
        # The end stops' force acts through the pulleys like the actuator's.
        contact = 0.0 if self.contact_force is None else np.reshape(
            self.contact_force, self.forces.shape)
        linear = self.state_history @ c + (self.forces + contact) @ d_u \
            + d_w * self.ground_accel
        k_spring, T = storey_springs(m)
        departure = self.storey_force - self.drifts * k_spring
        return linear - departure @ np.linalg.solve(m.M, T.T)[m.n_amds]

    @property
    def ductility(self) -> np.ndarray:
        """Peak drift over yield drift per storey, storey 1 first."""
        dy, _ = self.hysteresis.per_storey()
        return np.max(np.abs(self.drifts), axis=0) / dy


def simulate_hysteretic(design, record, hysteresis: Hysteresis, *, law: DelayedLaw | None = None,
                        limits=None, noise=None, model=None, dt: float | None = None,
                        substeps: int = DEFAULT_SUBSTEPS, energy: bool = False,
                        stretches: bool = True, held_ground: bool = False) -> HystereticHistory:
    """Earthquake response of a hysteretic building under the sampled controller.

    Parameters
    ----------
    design : GainDesign or None
        Designed on the building at its initial stiffness; None: the
        uncontrolled building of ``model`` (its AMDs free).
    record : GroundMotion
        Resampled to Δt if needed.
    hysteresis : Hysteresis
        The storeys' law (:mod:`control_design.hysteresis`); the building
        must be a shear building.
    law : DelayedLaw, optional
        Delay and command gains (:func:`control_design.laws.law_for`);
        default: the paper's law without delay.
    limits : ActuatorLimits or sequence of them, optional
        The actuator's force, stroke and flow limits, as the linear loop's
        (:mod:`control_design.saturation`, :mod:`control_design.hysteretic_limits`).
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs at the samples.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None`` (default 0.01 s).
    substeps : int
        Substeps per sample (docs/HYSTERESIS.md: the convergence study).
    energy : bool
        Also integrate the energy balance (slower).
    stretches : bool
        Bilinear law: take the samples in which no storey can change (and
        the force limit does not bind) many at a time, as one linear
        recursion (the same numbers to round-off); False: sample by sample.
    held_ground : bool
        Hold the record, resampled to the substep, over each substep (as an FMU's input).

    Returns
    -------
    HystereticHistory

    Raises
    ------
    DivergenceError
        A non-finite state or a ductility above :data:`DIVERGED_DUCTILITY`.
    """
    if not isinstance(hysteresis, Hysteresis):
        raise ValueError("hysteresis must be a control_design.hysteresis.Hysteresis")
    if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    substeps = int(substeps)
    if design is not None:
        model, step = design.model, design.dt
    else:
        if model is None:
            raise ValueError("model is required for the uncontrolled building (design=None)")
        step = DEFAULT_DT if dt is None else float(dt)
    rec = prepare_record(record, step)
    held = prepare_record(record, step / substeps).accel if held_ground else None
    w = rec.accel
    T_len = w.size
    k = model.n_amds
    ctl = _controller(design, law, limits, substeps, step, k, 2 * model.n_dof)
    if noise is not None:
        if design is None:
            raise ValueError("noise needs a controller (design)")
        noise = check_finite_array("noise", noise, ndim=2)
        if noise.shape != (T_len, ctl.D.shape[0]):
            raise ValueError(f"noise must have shape ({T_len}, {ctl.D.shape[0]}) (samples, "
                             f"outputs), got {noise.shape}")
        noise_cmd = noise @ ctl.output_gain.T
    else:
        noise_cmd = None
    cls = BilinearStoreys if hysteresis.model == "bilinear" else BoucWenStoreys
    plant = cls(model, hysteresis, substeps, step, energy)
    return _run(plant, ctl, design, model, rec, noise_cmd, energy,
                stretches and cls is BilinearStoreys and noise is None and not energy, held)


def _run(plant, ctl, design, model, rec, noise_cmd, energy: bool,
         stretches: bool, held=None) -> HystereticHistory:
    w = rec.accel
    T_len, dt = w.size, rec.dt
    k, n, nz, m = plant.k, plant.n, plant.nz, plant.m
    states = np.zeros((T_len, nz))
    sent = np.zeros((T_len, k))  # the saturated commands u_k
    commands = np.zeros((T_len, k))
    bilinear = isinstance(plant, BilinearStoreys)
    X = np.zeros(plant.na if bilinear else plant.size)
    # Per sample: the bilinear storeys' signs and plastic drifts, Bouc-Wen's z.
    signs = np.zeros((T_len, n)) if bilinear else None
    plastic = np.zeros((T_len, n)) if bilinear else None
    zvar = None if bilinear else np.zeros((T_len, n))
    zero = np.zeros(k)
    KD = ctl.output_gain @ ctl.D  # (k, nz)
    gains = list(enumerate(ctl.command_gains, 1))
    L = len(gains)
    limited = bool(np.any(np.isfinite(ctl.force_limit)))
    lo, hi = -ctl.force_limit, ctl.force_limit
    frac, whole = ctl.fraction_substeps, ctl.whole
    lim = None if design is None else sample_limits(model, ctl.force_limit, ctl.stroke_limit,
                                                    ctl.velocity_limit, dt)
    acted = LimitRecord(T_len, k) if ctl.limits is not None else None
    size = 8
    step = 0
    while step < T_len:
        z = X[:nz]
        states[step] = z
        if bilinear:
            signs[step] = plant.sign
            plastic[step] = plant.plastic
        else:
            zvar[step] = X[plant.iz]
        if stretches and held is None and plant.quiet >= STRETCH_AFTER and step < T_len - 1:
            sx = stretch(plant, ctl, dt)
            hist = [sent[step - j] if step >= j else zero for j in range(1, L + 1)]
            xi0 = np.concatenate([z, plant._offsets] + hist)
            B = min(size, T_len - 1 - step)
            took, xi, u = try_stretch(plant, ctl, sx, xi0, w[step:step + B + 1],
                                       plant._bounds)
            if lim is not None:  # a stroke or flow limit binds at the first sample past it
                took = lim.first_over(xi[:took, :nz])
                xi, u = xi[:took], u[:took]
            if took:
                states[step + 1:step + took + 1] = xi[:, :nz]
                sent[step:step + took] = commands[step:step + took] = u
                signs[step + 1:step + took + 1] = plant.sign
                plastic[step + 1:step + took + 1] = plant.plastic
                X[:nz] = xi[-1, :nz]
                step += took
                _check_divergence(plant, X, step * dt)
                size = min(STRETCH_MAX, 2 * size if took == B else max(8, 2 * took))
                if took == B:
                    continue
            plant.quiet = 0  # cut short: a few samples one by one first
            z = X[:nz]
        uc = KD @ z
        for j, gain in gains:
            if step >= j:
                uc = uc + gain @ sent[step - j]
        if noise_cmd is not None:
            uc = uc + noise_cmd[step]
        commands[step] = uc
        sent[step] = np.minimum(np.maximum(uc, lo), hi) if limited else uc
        if step == T_len - 1:
            break
        late = step - whole
        after = sent[late] if late >= 0 else zero
        if frac:
            before = sent[late - 1] if late >= 1 else zero
            segments = ((before, frac), (after, m - frac))
        else:
            segments = ((after, m),)
        slope = (w[step + 1] - w[step]) / dt
        if lim is None:
            X = advance_sample(plant, X, segments, w[step], slope, None, held, step * m)
        else:
            again = partial(advance_sample, plant, X.copy(), segments, w[step], slope,
                            copy=True, held=held, first=step * m)
            X, *acts = limited_sample(plant, X, again, segments[0][0], segments[-1][0],
                                      lim, dt)
            acted.record(step, *acts)
        if step % _DIVERGENCE_EVERY == 0 or step == T_len - 2:
            _check_divergence(plant, X, (step + 1) * dt)
        step += 1
    return _history(plant, ctl, design, model, rec, states, sent, commands, X,
                    (signs, plastic, zvar), energy, acted)


def _history(plant, ctl, design, model, rec, states, sent, commands, X, per_sample,
             energy: bool, acted) -> HystereticHistory:
    """The response of a run of :func:`_run` from its per-sample arrays and final state.

    ``per_sample``: the bilinear storeys' signs and plastic drifts, or
    Bouc-Wen's ``z`` (the others None); ``acted``: what the actuator limits
    did at each sample (None without limits).
    """
    signs, plastic, zvar = per_sample
    T_len, k, m = states.shape[0], plant.k, plant.m
    whole, frac = ctl.whole, ctl.fraction_substeps
    bilinear = isinstance(plant, BilinearStoreys)
    # The command acting as each sample starts: the oldest one in flight.
    first = np.arange(T_len) - whole - (1 if frac else 0)
    acting_at_start = np.where((first >= 0)[:, None], sent[np.clip(first, 0, None)], 0.0)
    if acted is not None:
        acting_at_start = acting_at_start + acted.flow
        acted.force_saturated = sent != commands
    drifts = states[:, :plant.n_dof] @ plant.T.T
    if bilinear:
        forces, zvar = plant.forces_and_z(drifts, signs, plastic)
        plant.finish(X)
        dissipated = plant.dissipated.copy()
        yielded = plant.yielded.copy()
        flows = plant.flow_totals
    else:
        forces, _ = plant.forces_and_z(drifts, zvar)
        integrals = X[plant.ie]
        flows = integrals[:3]
        dissipated = integrals[3:] - 0.5 * plant.k_post * (plant.dy * zvar[-1]) ** 2
        yielded = np.max(np.abs(drifts), axis=0) > plant.dy
    residual = drifts[-1] - forces[-1] / plant.k_spring
    balance = None
    if energy:
        kinetic, strain = plant.energy_now(states[-1, :plant.n_dof], states[-1, plant.n_dof:],
                                           plant.dy * zvar[-1])
        balance = {"input": float(flows[0]), "damped": float(flows[1]),
                   "actuator": float(flows[2]), "hysteretic": float(np.sum(dissipated)),
                   "kinetic": kinetic, "strain": strain}
    per_amd = (lambda a: a[:, 0]) if k == 1 else (lambda a: a)
    controlled = design is not None
    engine = f"hysteretic-{plant.hysteresis.model}"
    extra = {"stable": True, "engine": engine}
    limited = None
    if acted is not None:
        extra["contact_force_n"] = per_amd(acted.stop)
        limited = acted.signals(ctl.limits, engine, per_amd, commands, sent)
    return HystereticHistory(
        model=model, design=design, evaluation="zoh", record=rec, states=states,
        force=per_amd(acting_at_start), extra=extra, limited=limited,
        hysteresis=plant.hysteresis, substeps=m, storey_force=forces,
        hysteretic_variable=zvar, command=per_amd(commands) if controlled else None,
        controller_force=per_amd(sent) if controlled else None,
        dissipated_energy=dissipated, yielded=yielded, residual_drift=residual,
        energy=balance)


def _check_divergence(plant, X, t: float) -> None:
    if not np.all(np.isfinite(X)):
        raise DivergenceError(f"the hysteretic response diverged: a non-finite state at "
                              f"t = {t:.3f} s")
    mu = np.abs(plant.T @ X[:plant.n_dof]) / plant.dy
    if np.max(mu) > DIVERGED_DUCTILITY:
        i = int(np.argmax(mu))
        raise DivergenceError(f"the hysteretic response diverged: storey {i + 1} (1 = ground "
                              f"storey) reached a ductility of {mu[i]:.3g} at t = {t:.3f} s "
                              f"(over {DIVERGED_DUCTILITY:g})")


#: The metrics a hysteretic response adds to :data:`control_design.metrics.PEAK_KEYS`
#: (lists per storey, storey 1 first, as ``drift_peaks_m``).
HYSTERETIC_KEYS = ("ductility", "hysteretic_energy_j", "hysteretic_energy_total_j",
                   "residual_drift_m", "yielded_storeys")


def hysteretic_peak_metrics(history: HystereticHistory) -> dict:
    """:func:`control_design.metrics.peak_metrics` of a hysteretic response, and
    :data:`HYSTERETIC_KEYS`.

    The roof acceleration is the hysteretic building's, and the SRI's strain
    energy the recoverable one, ``½ Σ (a k d² + (1 - a) k (d_y z)²)``.

    Parameters
    ----------
    history : HystereticHistory
        One response.

    Returns
    -------
    dict
    """
    m = history.model
    k_spring, _ = storey_springs(m)
    dy, ratio = history.hysteresis.per_storey()
    d, z = history.drifts, history.hysteretic_variable
    v = history.structure_velocities
    strain = 0.5 * ((ratio * k_spring * d ** 2).sum(axis=1)
                    + ((1 - ratio) * k_spring * (dy * z) ** 2).sum(axis=1))
    kinetic = 0.5 * np.einsum("ti,ij,tj->t", v, m.Ms, v)
    out = metric_set(roof_abs_accel=history.roof_abs_accel,
                     roof_displacement=history.roof_displacement,
                     energy=strain + kinetic, dt=history.dt)
    controlled = history.design is not None
    k = m.n_amds
    stroke, rel, forces = history.amd_stroke, history.amd_relative_velocity, history.force
    for j in range(k):
        amd = metric_set(amd_stroke=stroke if k == 1 else stroke[:, j],
                         force=forces if k == 1 else forces[:, j],
                         relative_velocity=rel if k == 1 else rel[:, j],
                         alpha=np.float64(m.amds[j].alpha))
        for key in AMD_KEYS:
            out[amd_metric_key(key, j + 1, k)] = amd[key] if controlled else None
    row = {key: None if out.get(key) is None else float(out[key]) for key in metric_keys(k)}
    row[DRIFT_PEAKS] = np.max(np.abs(d), axis=0).tolist()
    row["ductility"] = history.ductility.tolist()
    row["hysteretic_energy_j"] = np.asarray(history.dissipated_energy, float).tolist()
    row["hysteretic_energy_total_j"] = float(np.sum(history.dissipated_energy))
    row["residual_drift_m"] = history.residual_drift.tolist()
    row["yielded_storeys"] = int(np.count_nonzero(history.yielded))
    return row


def hysteretic_response_metrics(history: HystereticHistory,
                                uncontrolled: HystereticHistory) -> dict:
    """``{"controlled", "uncontrolled", "reduction"}`` of a hysteretic response.

    The reductions (``1 - controlled / uncontrolled``) are those of
    :func:`control_design.metrics.reductions`, plus the peak ductility's and
    the total hysteretic energy's (None where the uncontrolled value is 0).

    Parameters
    ----------
    history : HystereticHistory
        The controlled response.
    uncontrolled : HystereticHistory
        The uncontrolled building under the same record.

    Returns
    -------
    dict
    """
    ours, bare = hysteretic_peak_metrics(history), hysteretic_peak_metrics(uncontrolled)
    red = reductions(ours, bare)
    for key, c, u in (("ductility", max(ours["ductility"]), max(bare["ductility"])),
                      ("hysteretic_energy_total_j", ours["hysteretic_energy_total_j"],
                       bare["hysteretic_energy_total_j"])):
        red[key] = 1.0 - c / u if u else None
    return {"controlled": ours, "uncontrolled": bare, "reduction": red}
