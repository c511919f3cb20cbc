"""The HP-AMD controller as a pythonfmu slave: the sampled, delayed, saturated law.

This file is the template of the controller FMU's script.  ``hpamd fmu build``
writes a copy under a module name unique to its content
(``hpamd_controller_<hash>.py``, see :mod:`hpamd_fmu.build`) with
:data:`BUILD_DEFAULTS` replaced by the design's values, because pythonfmu
loads every FMU's script into the host's one Python process by module name:
two FMUs whose scripts share a name would silently run the same code.

Timing (see docs/FMU.md): with communication step h, sample period Δt = N·h
and delay τ, the controller reads its inputs at the start of each
``doStep(t_k, h)`` with ``t_k = k·Δt``, computes
``c_k = sat(G·y_k + Σ_i K_i c_(k-i))`` (``K_i``: the command gains of the
delay-aware law on its own previous commands; zero for the paper's law) and
outputs it from the communication point ``t_k + d·h`` on, with
``d = max(1, ⌈τ/h⌉)``: the earliest point at which a co-simulation master
can read an output computed from inputs set at ``t_k`` is ``t_k + h`` (FMI 2.0
co-simulation has no direct feedthrough).  The output holds the last
command (zero-order hold); commands still in flight are part of the FMU
state.

The module needs no third-party package at run time besides pythonfmu, which
pythonfmu embeds in the FMU.
"""

from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

__all__ = ["HPAMDController", "BUILD_DEFAULTS", "COMMAND_GAINS", "UNITS",
           "timing_problems", "latency_steps"]

#: Start values of the parameters; ``hpamd fmu build`` replaces this line.
BUILD_DEFAULTS = {"gain_roof_velocity": 0.0, "gain_amd_velocity": 0.0, "sample_period": 0.01, "delay": 0.001, "force_limit": 14709.975, "communication_step": 0.001, "command_gain_1": 0.0, "command_gain_2": 0.0, "command_gain_3": 0.0, "command_gain_4": 0.0}  # noqa: E501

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


class HPAMDController(Fmi2Slave):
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
        for name, value in BUILD_DEFAULTS.items():
            setattr(self, name, float(value))
        self.roof_velocity = 0.0
        self.amd_velocity = 0.0
        self.actuator_force = 0.0
        # Run state (not FMI variables; saved with the FMU state).
        self._step_index = 0          # communication steps done since start_time
        self._start_time = 0.0
        self._pending = []            # [[apply_at_step_index, command], ...] in order
        self._history = [0.0] * len(COMMAND_GAINS)  # c_(k-1), c_(k-2), ... (saturated)
        self._ratio = 1               # N = sample_period / communication_step
        self._latency = 1             # d of the module docstring
        self._initialized = False
        self._refusal = ""

        inp = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        self.register_variable(Real("roof_velocity", description="roof (5th floor) "
                                    "velocity relative to the ground", **inp))
        self.register_variable(Real("amd_velocity", description="mass-block velocity "
                                    "relative to the ground", **inp))
        self.register_variable(Real("actuator_force", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.discrete,
                                    description="actuator force command in effect"))
        tunable = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("gain_roof_velocity", description="G_1, on "
                                    "roof_velocity", **tunable))
        self.register_variable(Real("gain_amd_velocity", description="G_2, on "
                                    "amd_velocity", **tunable))
        self.register_variable(Real("force_limit", description="saturation |u| <= "
                                    "force_limit (MTS 244.11: 1.5 t)", **tunable))
        for i, name in enumerate(COMMAND_GAINS, 1):
            self.register_variable(Real(name, description=f"K_{i}, on the command of {i} "
                                        "sample(s) before (delay-aware law; 0: the paper's)",
                                        **tunable))
        self.register_variable(Real("sample_period", description="controller "
                                    "sampling period Δt", **fixed))
        self.register_variable(Real("delay", description="delay τ from sampling to "
                                    "actuation (effective: max(1, ceil(τ/h)) steps h)",
                                    **fixed))
        self.register_variable(Real("communication_step", description="the host's "
                                    "communication step h; must divide sample_period",
                                    **fixed))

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
            # fmi2Discard.  Not an exception: pythonfmu 0.7 turns it into
            # fmi2Fatal, after which FMI allows no call at all, and freeing
            # such an instance corrupts pythonfmu's Python objects.
            for p in problems:
                self.log(f"HPAMDController: {p}", Fmi2Status.error)
            self._refusal = ("HPAMDController: refused at initialisation: "
                             + "; ".join(problems))
            self.log(self._refusal, Fmi2Status.error)
            return
        self._ratio = round(self.sample_period / self.communication_step)
        self._latency = latency_steps(self.delay, self.communication_step)
        self._initialized = True

    def do_step(self, current_time, step_size):
        if not self._initialized:
            self.log(self._refusal or "HPAMDController: doStep before initialisation",
                     Fmi2Status.error)
            return False
        h = self.communication_step
        if abs(step_size - h) > _TIME_RTOL * h:
            self.log(f"HPAMDController: communication step {step_size!r} s differs from "
                     f"the parameter communication_step {h!r} s", Fmi2Status.error)
            return False
        j = self._step_index
        expected = self._start_time + j * h
        if abs(current_time - expected) > 1e-6 * h:
            self.log(f"HPAMDController: doStep at t = {current_time!r} s, expected "
                     f"{expected!r} s (steps must follow each other)", Fmi2Status.error)
            return False
        y1, y2 = self.roof_velocity, self.amd_velocity
        # Checked at every step, sample instant or not: a host feeding NaN is
        # told at once, and the force is never NaN.
        if not (math.isfinite(y1) and math.isfinite(y2)):
            self.log(f"HPAMDController: non-finite input at t = {current_time!r} s "
                     f"(roof_velocity = {y1!r}, amd_velocity = {y2!r}); step "
                     f"refused, actuator_force kept at {self.actuator_force!r} N",
                     Fmi2Status.error)
            return False
        if j % self._ratio == 0:
            u = self.gain_roof_velocity * y1 + self.gain_amd_velocity * y2
            hist = self._history
            u += (self.command_gain_1 * hist[0] + self.command_gain_2 * hist[1]
                  + self.command_gain_3 * hist[2] + self.command_gain_4 * hist[3])
            lim = self.force_limit
            u = lim if u > lim else (-lim if u < -lim else u)
            self._history = [u, hist[0], hist[1], hist[2]]
            self._pending.append([j + self._latency, u])
        j += 1
        pending = self._pending
        while pending and pending[0][0] <= j:
            self.actuator_force = pending.pop(0)[1]
        self._step_index = j
        return True

    def set_real(self, vrs, values):
        # Fast path for the two inputs (set every step by the host).
        if vrs == [0, 1]:
            self.roof_velocity, self.amd_velocity = values
        else:
            super().set_real(vrs, values)

    # --- FMU state: the registered variables plus the run state -----------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state.update(_step_index=self._step_index, _start_time=self._start_time,
                     _pending=[list(p) for p in self._pending], _ratio=self._ratio,
                     _history=list(self._history),
                     _latency=self._latency, _initialized=self._initialized,
                     _refusal=self._refusal)
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self._pending = [list(p) for p in state["_pending"]]
        self._history = list(state["_history"])
