"""The HP-AMD controller as a pythonfmu3 slave: the FMI 3.0 twin of ``controller.py``.

The FMU script of ``hpamd fmu build --fmi-version 3 --kind python``, shipped
like the FMI 2.0 script under a module name unique to its content.  The law,
timing, parameter checks and messages are those of
:mod:`hpamd_fmu.controller` (the FMI 2.0 pythonfmu script) and of the C core:
the script cannot import either (a pythonfmu3 FMU carries its one script and
pythonfmu3, not pythonfmu or the toolbox), so it holds a copy, and the test
suite holds the three to each other (the same forces to 1e-12 N over El
Centro, the same refusals).  FMI 3.0's differences:

* the independent variable ``time`` (value reference 13, after the model's),
  the current communication point;
* a refused step is ``fmi3Error`` (pythonfmu3 passes a step result's status
  through), as in the native FMU; setters still return OK with a logged error
  (an exception in a pythonfmu3 setter is not an error status it reports).
"""

from __future__ import annotations

import math
import os

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3Variability
from pythonfmu3.fmi3slave import Fmi3StepResult

__all__ = ["HPAMDController", "COMMAND_GAINS", "UNITS", "PARAMETER_FILE",
           "timing_problems", "latency_steps", "read_parameter_file", "safe_command"]

#: The resource file with the parameters' start values (hpamd_fmu.resource).
PARAMETER_FILE = "hpamd_parameters.txt"

#: The parameters, in value-reference order (hpamd_fmu.variables).
PARAMETERS = ("gain_roof_velocity", "gain_amd_velocity", "force_limit", "command_gain_1",
              "command_gain_2", "command_gain_3", "command_gain_4", "sample_period", "delay",
              "communication_step")
_FIXED = frozenset(("sample_period", "delay", "communication_step"))

#: Command gains K_1..K_4 on the previous commands (delays up to 4 samples).
COMMAND_GAINS = tuple(f"command_gain_{i}" for i in range(1, 5))

#: Units of the variables, written into the model description by the build.
UNITS = {
    "roof_velocity": "m/s",
    "amd_velocity": "m/s",
    "actuator_force": "N",
    "gain_roof_velocity": "N.s/m",
    "gain_amd_velocity": "N.s/m",
    "sample_period": "s",
    "delay": "s",
    "force_limit": "N",
    "communication_step": "s",
    **{name: "1" for name in ("command_gain_1", "command_gain_2", "command_gain_3",
                              "command_gain_4")},
}

#: Relative tolerance on "h divides Δt" and on the host's communication times.
_TIME_RTOL = 1e-9


def read_parameter_file(path: str) -> dict:
    """Name -> float(s) or word of a parameter file (hpamd_fmu.resource's format).

    A copy of :func:`hpamd_fmu.resource.parse_parameter_file`, because the
    FMU's script runs without the toolbox installed; a test checks both.
    """
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.strip() or line.startswith("#"):
                continue
            name, *values = line.split()
            if name in ("model", "guid", "coupling"):
                out[name] = values[0]
            else:
                out[name] = [float.fromhex(v) for v in values]
    return out


def safe_command(gains, values) -> float:
    """``Σ g_i x_i`` without spurious overflow (as hpamd_common's safe_sum).

    The plain sum first; when it is not finite, the terms are summed as
    mantissas scaled to the largest exponent, so that the result is the
    correctly signed huge value (or ±inf beyond the largest double).
    """
    terms = []
    for g, x in zip(gains, values, strict=True):
        mg, eg = math.frexp(g)
        mx, ex = math.frexp(x)
        if mg * mx != 0.0:
            terms.append((mg * mx, eg + ex))
    if not terms:
        return 0.0
    emax = max(e for _, e in terms)
    s = sum(m * 2.0 ** (e - emax) if e - emax >= -1100 else 0.0 for m, e in terms)
    try:
        return math.ldexp(s, emax)
    except OverflowError:
        return math.copysign(math.inf, s)


def latency_steps(delay: float, step: float) -> int:
    """Communication steps from a sample to the step its command is applied in.

    ``max(1, ⌈τ/h⌉)``: a command computed from inputs set at ``t`` is visible
    to the master at ``t + h`` at the earliest.
    """
    return max(1, math.ceil(delay / step - _TIME_RTOL))


def timing_problems(sample_period, delay, communication_step, force_limit=1.0,
                    gains=(0.0, 0.0), command_gains=()) -> list[str]:
    """Every problem with the controller's parameters (empty list: none).

    fmpy-style validation: all problems are reported, not only the first.
    """
    problems = []

    def finite(name, value):
        try:
            ok = math.isfinite(float(value))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            problems.append(f"{name} must be a finite number, got {value!r}")
        return ok

    if finite("sample_period", sample_period) and sample_period <= 0:
        problems.append(f"sample_period must be positive, got {sample_period!r} s")
    if finite("delay", delay) and delay < 0:
        problems.append(f"delay must be non-negative, got {delay!r} s")
    if finite("communication_step", communication_step) and communication_step <= 0:
        problems.append(f"communication_step must be positive, got {communication_step!r} s")
    try:
        if math.isnan(float(force_limit)) or float(force_limit) <= 0:
            problems.append(f"force_limit must be positive (inf for none), got {force_limit!r} N")
    except (TypeError, ValueError):
        problems.append(f"force_limit must be a number, got {force_limit!r}")
    for name, g in (("gain_roof_velocity", gains[0]), ("gain_amd_velocity", gains[1])):
        finite(name, g)
    for i, k in enumerate(command_gains, 1):
        finite(f"command_gain_{i}", k)
    if not problems:
        ratio = sample_period / communication_step
        if abs(ratio - round(ratio)) > _TIME_RTOL * max(1.0, ratio) or round(ratio) < 1:
            problems.append(
                f"communication_step {communication_step!r} s does not divide "
                f"sample_period {sample_period!r} s (ratio {ratio:.12g})")
    return problems


class HPAMDController(Fmi3Slave):
    """Instantaneous optimal direct output feedback of the HP-AMD, sampled and delayed.

    Inputs ``roof_velocity``, ``amd_velocity`` (m/s); output
    ``actuator_force`` (N); parameters the gains (N·s/m), ``sample_period``,
    ``delay``, ``communication_step`` (s) and ``force_limit`` (N).
    """

    author = "HP-AMD toolbox developers"
    description = ("HP-AMD controller: u_k = sat(G y_k + sum_i K_i u_(k-i)) sampled every "
                   "sample_period, applied after delay (at least one communication step), "
                   "held")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        start = read_parameter_file(os.path.join(self.resources, PARAMETER_FILE))
        for name in PARAMETERS:
            setattr(self, name, float(start[name][0]))
        self.roof_velocity = 0.0
        self.amd_velocity = 0.0
        self.actuator_force = 0.0
        self.time = 0.0
        # Run state (not FMI variables; saved with the FMU state).
        self._next_sample = 0         # k of the next sample instant t_0 + k·Δt
        self._start_time = 0.0
        self._time = 0.0              # the current communication point
        self._pending = []            # [[sample_instant, command], ...] in order
        self._history = [0.0] * len(COMMAND_GAINS)  # c_(k-1), c_(k-2), ... (saturated)
        self._initialized = False
        self._refusal = ""

        inp = dict(causality=Fmi3Causality.input, variability=Fmi3Variability.continuous)
        self.register_variable(Float64("roof_velocity", description="roof (5th floor) "
                                    "velocity relative to the ground", **inp))
        self.register_variable(Float64("amd_velocity", description="mass-block velocity "
                                    "relative to the ground", **inp))
        self.register_variable(Float64("actuator_force", causality=Fmi3Causality.output,
                                    variability=Fmi3Variability.discrete,
                                    description="actuator force command in effect"))
        tunable = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable)
        fixed = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed)
        self.register_variable(Float64("gain_roof_velocity", description="G_1, on "
                                    "roof_velocity", **tunable))
        self.register_variable(Float64("gain_amd_velocity", description="G_2, on "
                                    "amd_velocity", **tunable))
        self.register_variable(Float64("force_limit", description="saturation |u| <= "
                                    "force_limit (MTS 244.11: 1.5 t)", **tunable))
        for i, name in enumerate(COMMAND_GAINS, 1):
            self.register_variable(Float64(name, description=f"K_{i}, on the command of {i} "
                                        "sample(s) before (delay-aware law; 0: the paper's)",
                                        **tunable))
        self.register_variable(Float64("sample_period", description="controller "
                                    "sampling period Δt", **fixed))
        self.register_variable(Float64("delay", description="delay τ from sampling to "
                                    "actuation", **fixed))
        self.register_variable(Float64("communication_step", description="the build's "
                                    "communication step h", **fixed))
        # FMI 3.0's independent variable, after the model's (value reference 13).
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))

    # --- FMI life cycle ------------------------------------------------------
    def setup_experiment(self, start_time, *args):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        problems = timing_problems(self.sample_period, self.delay, self.communication_step,
                                   self.force_limit,
                                   (self.gain_roof_velocity, self.gain_amd_velocity),
                                   [getattr(self, name) for name in COMMAND_GAINS])
        if problems:
            # Refused: every message is logged now, and every doStep returns
            # fmi3Error with the reasons, as the FMI 2.0 script does.
            for p in problems:
                self.log(f"HPAMDController: {p}", Fmi3Status.error)
            self._refusal = ("HPAMDController: refused at initialisation: "
                             + "; ".join(problems))
            self.log(self._refusal, Fmi3Status.error)
            return
        self._time = self.time = self._start_time
        self._next_sample = 0
        self._pending = []
        self._history = [0.0] * len(COMMAND_GAINS)
        self._initialized = True

    def _refuse(self, message):
        self.log(f"HPAMDController: {message}", Fmi3Status.error)
        return Fmi3StepResult(status=Fmi3Status.error)

    def do_step(self, current_time, step_size):
        if not self._initialized:
            return self._refuse(self._refusal[len("HPAMDController: "):] if self._refusal
                                else "doStep before a successful initialisation")
        t, h = float(current_time), float(step_size)
        if not (math.isfinite(t) and math.isfinite(h) and h > 0):
            return self._refuse(f"doStep(t = {t!r} s, h = {h!r} s): the time must be finite "
                                "and the step positive and finite")
        tol = 1e-6 * h
        if abs(t - self._time) > tol:
            return self._refuse(f"doStep at t = {t!r} s, expected {self._time!r} s (steps "
                                "must follow each other)")
        dt = self.sample_period
        ratio = dt / h
        k = math.floor(ratio + 0.5)
        if k < 1 or abs(ratio - k) > _TIME_RTOL * max(1.0, ratio):
            return self._refuse(f"communication step h = {h!r} s does not divide "
                                f"sample_period {dt!r} s (ratio {ratio:.12g}): step refused")
        ts = self._start_time + self._next_sample * dt
        at_sample = abs(t - ts) <= tol
        if not at_sample and t + h > ts + tol:
            return self._refuse(f"the step from t = {t!r} s with h = {h!r} s passes the "
                                f"sample instant {ts!r} s (sample_period {dt!r} s): step "
                                "refused")
        y1, y2 = self.roof_velocity, self.amd_velocity
        # Checked at every step, sample instant or not: a host feeding NaN is
        # told at once, and the force is never NaN.
        if not (math.isfinite(y1) and math.isfinite(y2)):
            return self._refuse(f"non-finite input at t = {t!r} s (roof_velocity = {y1!r}, "
                                f"amd_velocity = {y2!r}); step refused, actuator_force kept "
                                f"at {self.actuator_force!r} N")
        if at_sample:
            hist = self._history
            u = self.gain_roof_velocity * y1 + self.gain_amd_velocity * y2
            u += (self.command_gain_1 * hist[0] + self.command_gain_2 * hist[1]
                  + self.command_gain_3 * hist[2] + self.command_gain_4 * hist[3])
            if not math.isfinite(u):
                u = safe_command((self.gain_roof_velocity, self.gain_amd_velocity,
                                  self.command_gain_1, self.command_gain_2,
                                  self.command_gain_3, self.command_gain_4),
                                 (y1, y2, *hist))
            lim = self.force_limit
            u = lim if u > lim else (-lim if u < -lim else u)
            if not math.isfinite(u):
                return self._refuse(f"the command at t = {t!r} s overflows and force_limit "
                                    "is inf: step discarded, actuator_force kept at "
                                    f"{self.actuator_force!r} N")
            self._history = [u, hist[0], hist[1], hist[2]]
            self._pending.append([ts, u])
            self._next_sample += 1
        self._time = t + h
        self.time = self._time
        pending = self._pending
        tau = self.delay - _TIME_RTOL * h
        while pending and self._time - pending[0][0] >= tau:
            self.actuator_force = pending.pop(0)[1]
        return True

    def set_float64(self, vrs, values):
        # Fast path for the two inputs (set every step by the host).
        if vrs == [0, 1]:
            self.roof_velocity, self.amd_velocity = values
            return
        if not self._initialized:
            super().set_float64(vrs, values)
            return
        # After initialisation: fixed parameters refused, tunable ones
        # validated, the last good value kept; the refusal is a logged error
        # (docs/FMU.md, pythonfmu's limits).
        names = {v.value_reference: v.name for v in self.vars.values()}
        for vr, value in zip(vrs, values, strict=True):
            name = names.get(vr)
            if name == "time":
                self.log("HPAMDController: time is the independent variable and cannot be "
                         "set", Fmi3Status.error)
                continue
            if name in _FIXED:
                self.log(f"HPAMDController: {name} is a fixed parameter and cannot be "
                         f"changed after initialisation (kept at {getattr(self, name)!r})",
                         Fmi3Status.error)
                continue
            if name == "force_limit" and (math.isnan(value) or not value > 0):
                self.log(f"HPAMDController: force_limit must be positive (inf for none), "
                         f"got {value!r}; kept at {self.force_limit!r}", Fmi3Status.error)
                continue
            if name in PARAMETERS and name != "force_limit" and not math.isfinite(value):
                self.log(f"HPAMDController: {name} must be a finite number, got {value!r}; "
                         f"kept at {getattr(self, name)!r}", Fmi3Status.error)
                continue
            super().set_float64([vr], [value])

    # --- FMU state: the registered variables plus the run state -----------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state.update(_next_sample=self._next_sample, _start_time=self._start_time,
                     _time=self._time, _pending=[list(p) for p in self._pending],
                     _history=list(self._history), _initialized=self._initialized,
                     _refusal=self._refusal)
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self._pending = [list(p) for p in state["_pending"]]
        self._history = list(state["_history"])
