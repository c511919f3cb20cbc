"""The HP-AMD controller's law, once for both pythonfmu scripts (FMI 2.0 and 3.0).

The sampled, delayed, saturated law with command gains, its run state, its
parameter checks and its messages, as the mix-in :class:`SampledLaw` of the
slave classes of :mod:`hpamd_fmu.controller` (pythonfmu, FMI 2.0) and
:mod:`hpamd_fmu.controller3` (pythonfmu3, FMI 3.0); the C core of
``hpamd_fmu/c`` is the native twin.  The module is standard-library only and
imports neither pythonfmu nor the toolbox, because it runs inside the FMUs:
the build ships it next to the script under a module name unique to its
content (``hpamd_controller_law_<hash>.py``, see :mod:`hpamd_fmu.build`),
since pythonfmu imports every FMU's modules into the host's one Python
process by name.  Timing: see :mod:`hpamd_fmu.controller` and docs/FMU.md.
"""

from __future__ import annotations

import math
import os

__all__ = ["SampledLaw", "COMMAND_GAINS", "UNITS", "PARAMETER_FILE", "PARAMETERS",
           "FIXED_PARAMETERS", "DELAYS", "timing_problems", "latency_steps",
           "read_parameter_file", "safe_command"]

#: The resource file with the parameters' start values (hpamd_fmu.resource).
PARAMETER_FILE = "hpamd_parameters.txt"

#: The paper's parameters, in value-reference order (hpamd_fmu.variables); a
#: build's are its resource file's ``parameter_names``.
PARAMETERS = ("gain_roof_velocity", "gain_amd_velocity", "force_limit", "command_gain_1",
              "command_gain_2", "command_gain_3", "command_gain_4", "dt", "delay",
              "step")
FIXED_PARAMETERS = frozenset(("dt", "delay", "step"))

#: Command gains K_1..K_4 on the previous commands (delays up to 4 samples).
COMMAND_GAINS = tuple(f"command_gain_{i}" for i in range(1, 5))
DELAYS = len(COMMAND_GAINS)

#: Units of the paper's variables (a build's are in its model description).
UNITS = {
    "roof_velocity": "m/s",
    "amd_velocity": "m/s",
    "actuator_force": "N",
    "gain_roof_velocity": "N.s/m",
    "gain_amd_velocity": "N.s/m",
    "dt": "s",
    "delay": "s",
    "force_limit": "N",
    "step": "s",
    **{name: "1" for name in COMMAND_GAINS},
}

#: Relative tolerance on "h divides Δt" and on the host's communication times.
_TIME_RTOL = 1e-9


def read_parameter_file(path: str) -> dict:
    """Name -> float(s) or word of a parameter file (hpamd_fmu.resource's format).

    A copy of :func:`hpamd_fmu.resource.parse_parameter_file`, because the
    FMU's script runs without the toolbox installed; a test checks both.

    Parameters
    ----------
    path : str
        The resource file ``hpamd_parameters.txt``.

    Returns
    -------
    dict
        Name -> list of floats, a word, or a list of words.
    """
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.strip() or line.startswith("#"):
                continue
            name, *values = line.split()
            if name in ("input_names", "output_names", "parameter_names", "variables",
                        "build_coupling"):
                out[name] = values
            elif name in ("model", "guid", "coupling", "checksum") or name.startswith("coupling_"):
                out[name] = values[0]
            else:
                out[name] = [float.fromhex(v) for v in values]
    return out


def safe_command(gains, values) -> float:
    """``Σ g_i x_i`` without spurious overflow (as hpamd_common's safe_sum).

    The plain sum first; when it is not finite, the terms are summed as
    mantissas scaled to the largest exponent, so that the result is the
    correctly signed huge value (or ±inf beyond the largest double).

    Parameters
    ----------
    gains : sequence of float
        ``g_i`` (N·s/m for the sensor gains, 1 for the command gains).
    values : sequence of float
        ``x_i``, as many (m/s or N).

    Returns
    -------
    float
        The sum (N).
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

    Parameters
    ----------
    delay : float
        The controller's delay τ (s).
    step : float
        The communication step h (s).

    Returns
    -------
    int
        ``d = max(1, ⌈τ/h⌉)``.
    """
    return max(1, math.ceil(delay / step - _TIME_RTOL))


def timing_problems(dt, delay, step, force_limit=1.0, gains=(0.0, 0.0), command_gains=(),
                    names=None) -> list[str]:
    """Every problem with the controller's parameters (empty list: none).

    fmpy-style validation: all problems are reported, not only the first.

    Parameters
    ----------
    dt : float
        The sample period Δt (s).
    delay : float
        The delay τ (s), at most four samples.
    step : float
        The build's communication step h (s), dividing Δt.
    force_limit : float or sequence of float
        One limit or one per force (N).
    gains : sequence of float
        The sensor gains (N·s/m).
    command_gains : sequence of float
        The gains on the previous commands.
    names : dict, optional
        ``"gains"``, ``"force_limits"``, ``"command_gains"`` -> the parameter
        names of the values (default: the paper's).

    Returns
    -------
    list of str
        The problems, each naming its parameter.
    """
    problems = []
    names = names or {}
    limits = list(force_limit) if isinstance(force_limit, (list, tuple)) else [force_limit]
    gain_names = names.get("gains") or ["gain_roof_velocity", "gain_amd_velocity"]
    limit_names = names.get("force_limits") or (
        ["force_limit"] if len(limits) == 1 else [f"force_limit_{j}"
                                                  for j in range(1, len(limits) + 1)])
    command_names = names.get("command_gains") or [f"command_gain_{i}" for i in
                                                   range(1, len(command_gains) + 1)]

    def finite(name, value):
        try:
            ok = math.isfinite(float(value))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            problems.append(f"{name} must be a finite number, got {value!r}")
        return ok

    if finite("dt", dt) and dt <= 0:
        problems.append(f"dt must be positive, got {dt!r} s")
    if finite("delay", delay) and delay < 0:
        problems.append(f"delay must be non-negative, got {delay!r} s")
    if finite("step", step) and step <= 0:
        problems.append(f"step must be positive, got {step!r} s")
    for name, limit in zip(limit_names, limits, strict=True):
        try:
            if math.isnan(float(limit)) or float(limit) <= 0:
                problems.append(f"{name} must be positive (inf for none), got {limit!r} N")
        except (TypeError, ValueError):
            problems.append(f"{name} must be a number, got {limit!r}")
    for name, g in zip(gain_names, gains, strict=True):
        finite(name, g)
    for name, k in zip(command_names, command_gains, strict=True):
        finite(name, k)
    if not problems:
        ratio = dt / step
        if abs(ratio - round(ratio)) > _TIME_RTOL * max(1.0, ratio) or round(ratio) < 1:
            problems.append(
                f"step {step!r} s does not divide "
                f"dt {dt!r} s (ratio {ratio:.12g})")
    return problems


class SampledLaw:
    """The controller law as a mix-in of a pythonfmu / pythonfmu3 slave class.

    The slave class (``class C(SampledLaw, Fmi2Slave)``) sets
    ``_error_status`` (its FMI's error status for :meth:`log`), overrides
    :meth:`_step_refused` (what its ``do_step`` returns on a refusal) and
    :meth:`_set_communication_point` where FMI needs more than the run state,
    and calls :meth:`_start_law` and :meth:`_register_law_variables` from its
    ``__init__`` and :meth:`_set_parameters` from its float setter.

    The sensors, forces and parameter names come from the resource file
    (``input_names``, ``output_names``, ``parameter_names``): with r sensors
    and k forces the parameters are the k x r gains (row by row), the k force
    limits, the command gains of delays 1..4 (k x k each), ``dt``, ``delay``,
    ``step``.
    """

    author = "HP-AMD toolbox developers"
    description = ("HP-AMD controller: u_k = sat(G y_k + sum_i K_i u_(k-i)) sampled every "
                   "dt, applied after delay (at least one communication step), "
                   "held")
    _error_status = None

    def _start_law(self) -> None:
        start = read_parameter_file(os.path.join(self.resources, PARAMETER_FILE))
        self._sensors = list(start["input_names"])
        self._forces = list(start["output_names"])
        self._parameters = list(start["parameter_names"])
        r, k = len(self._sensors), len(self._forces)
        names = self._parameters
        self._gain_names = [names[j * r:(j + 1) * r] for j in range(k)]
        self._limit_names = names[k * r:k * r + k]
        base = k * r + k
        self._command_names = [[names[base + (d * k + j) * k:base + (d * k + j + 1) * k]
                                for j in range(k)] for d in range(DELAYS)]
        for name in self._parameters:
            setattr(self, name, float(start[name][0]))
        for name in self._sensors + self._forces:
            setattr(self, name, 0.0)
        self._input_vrs = list(range(r))
        # Run state (not FMI variables; saved with the FMU state).
        self._next_sample = 0         # k of the next sample instant t_0 + k·Δt
        self._start_time = 0.0
        self._time = 0.0              # the current communication point
        self._pending = []            # [[sample_instant, [commands]], ...] in order
        self._history = self._no_history()  # c_(k-1), c_(k-2), ... (saturated)
        self._initialized = False
        self._refusal = ""

    def _no_history(self):
        return [[0.0] * len(self._forces) for _ in range(DELAYS)]

    def _register_law_variables(self, variable, causality, variability) -> None:
        """Register the model's variables in value-reference order with the
        framework's variable class and causality / variability enums."""
        for name in self._sensors:
            self.register_variable(variable(name, causality=causality.input,
                                            variability=variability.continuous))
        for name in self._forces:
            self.register_variable(variable(name, causality=causality.output,
                                            variability=variability.discrete))
        for name in self._parameters:
            self.register_variable(variable(
                name, causality=causality.parameter,
                variability=(variability.fixed if name in FIXED_PARAMETERS
                             else variability.tunable)))

    def _set_communication_point(self, t: float) -> None:
        self._time = t

    def _step_refused(self):
        return False

    # --- FMI life cycle ------------------------------------------------------
    def setup_experiment(self, start_time, *args):
        """Keep the start time: the first sample instant.

        Parameters
        ----------
        start_time : float
            ``t_0`` (s).
        *args
            The stop time and tolerances, not used.
        """
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        """Check the parameters; the law starts, or every step is refused with the reasons."""
        value = self.__getattribute__
        gains = [n for row in self._gain_names for n in row]
        commands = [n for d in self._command_names for row in d for n in row]
        problems = timing_problems(self.dt, self.delay, self.step,
                                   [value(n) for n in self._limit_names],
                                   [value(n) for n in gains], [value(n) for n in commands],
                                   names={"gains": gains, "force_limits": self._limit_names,
                                          "command_gains": commands})
        if problems:
            # Refused: every message is logged now, and every doStep refuses
            # with the reasons.  Not an exception: pythonfmu 0.7 turns it into
            # fmi2Fatal, after which FMI allows no call at all, and freeing
            # such an instance corrupts pythonfmu's Python objects.
            for p in problems:
                self.log(f"HPAMDController: {p}", self._error_status)
            self._refusal = ("HPAMDController: refused at initialisation: "
                             + "; ".join(problems))
            self.log(self._refusal, self._error_status)
            return
        self._set_communication_point(self._start_time)
        self._next_sample = 0
        self._pending = []
        self._history = self._no_history()
        self._initialized = True

    def _refuse(self, message):
        self.log(f"HPAMDController: {message}", self._error_status)
        return self._step_refused()

    def _kept(self) -> str:
        return ", ".join(f"{name} kept at {getattr(self, name)!r} N" for name in self._forces)

    def do_step(self, current_time, step_size):
        """Sample at the instants in ``[t, t + h)``; apply the commands whose delay has passed.

        Parameters
        ----------
        current_time : float
            The communication point t the step starts at (s).
        step_size : float
            The communication step h (s), dividing Δt.

        Returns
        -------
        bool or pythonfmu3.Fmi3StepResult
            True for a step taken; the framework's refusal (logged) otherwise.
        """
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
        dt = self.dt
        ratio = dt / h
        k = math.floor(ratio + 0.5)
        if k < 1 or abs(ratio - k) > _TIME_RTOL * max(1.0, ratio):
            return self._refuse(f"communication step h = {h!r} s does not divide "
                                f"dt {dt!r} s (ratio {ratio:.12g}): step refused")
        ts = self._start_time + self._next_sample * dt
        at_sample = abs(t - ts) <= tol
        if not at_sample and t + h > ts + tol:
            return self._refuse(f"the step from t = {t!r} s with h = {h!r} s passes the "
                                f"sample instant {ts!r} s (dt {dt!r} s): step "
                                "refused")
        ys = [getattr(self, name) for name in self._sensors]
        # Checked at every step, sample instant or not: a host feeding NaN is
        # told at once, and the force is never NaN.
        if not all(math.isfinite(y) for y in ys):
            listed = ", ".join(f"{name} = {y!r}" for name, y in zip(self._sensors, ys,
                                                                     strict=True))
            return self._refuse(f"non-finite input at t = {t!r} s ({listed}); step refused, "
                                f"{self._kept()}")
        if at_sample:
            hist = self._history
            flat = [c for row in hist for c in row]
            commands = []
            for j in range(len(self._forces)):
                g = [getattr(self, name) for name in self._gain_names[j]]
                u = g[0] * ys[0]
                for gi, y in zip(g[1:], ys[1:], strict=True):
                    u += gi * y
                K = [getattr(self, name) for d in self._command_names
                     for name in d[j]]
                c = K[0] * flat[0]
                for ki, p in zip(K[1:], flat[1:], strict=True):
                    c += ki * p
                u += c
                if not math.isfinite(u):
                    u = safe_command(g + K, ys + flat)
                lim = getattr(self, self._limit_names[j])
                u = lim if u > lim else (-lim if u < -lim else u)
                if not math.isfinite(u):
                    return self._refuse(f"the command at t = {t!r} s overflows and "
                                        f"{self._limit_names[j]} is inf: step discarded, "
                                        f"{self._kept()}")
                commands.append(u)
            self._history = [commands] + hist[:-1]
            self._pending.append([ts, commands])
            self._next_sample += 1
        self._set_communication_point(t + h)
        pending = self._pending
        # The tolerance of the sample instants: a host that adds up its steps
        # (Ecos) is 1e-12 s early after 11,621 steps of 1 ms.
        tau = self.delay - 1e-6 * h
        while pending and self._time - pending[0][0] >= tau:
            for name, u in zip(self._forces, pending.pop(0)[1], strict=True):
                setattr(self, name, u)
        return True

    def _set_parameters(self, vrs, values, set_values) -> None:
        """The float setter: ``set_values`` is the framework's (``super().set_real``)."""
        # Fast path for the inputs (set every step by the host).
        if vrs == self._input_vrs:
            for name, value in zip(self._sensors, values, strict=True):
                setattr(self, name, value)
            return
        if not self._initialized:
            set_values(vrs, values)
            return
        # After initialisation: fixed parameters refused, tunable ones
        # validated, the last good value kept.  pythonfmu returns OK whatever
        # a setter does (an exception would be fmi2Fatal in pythonfmu 0.7),
        # so the refusal is a logged error only (docs/FMU.md, pythonfmu's limits).
        names = {v.value_reference: v.name for v in self.vars.values()}
        limits = set(self._limit_names)
        parameters = set(self._parameters)
        for vr, value in zip(vrs, values, strict=True):
            name = names.get(vr)
            if name == "time":
                self.log("HPAMDController: time is the independent variable and cannot be "
                         "set", self._error_status)
                continue
            if name in FIXED_PARAMETERS:
                self.log(f"HPAMDController: {name} is a fixed parameter and cannot be "
                         f"changed after initialisation (kept at {getattr(self, name)!r})",
                         self._error_status)
                continue
            if name in limits and (math.isnan(value) or not value > 0):
                self.log(f"HPAMDController: {name} must be positive (inf for none), "
                         f"got {value!r}; kept at {getattr(self, name)!r}", self._error_status)
                continue
            if name in parameters and name not in limits and not math.isfinite(value):
                self.log(f"HPAMDController: {name} must be a finite number, got {value!r}; "
                         f"kept at {getattr(self, name)!r}", self._error_status)
                continue
            set_values([vr], [value])

    # --- FMU state: the registered variables plus the run state -----------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state.update(_next_sample=self._next_sample, _start_time=self._start_time,
                     _time=self._time,
                     _pending=[[p[0], list(p[1])] for p in self._pending],
                     _history=[list(row) for row in self._history],
                     _initialized=self._initialized, _refusal=self._refusal)
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self._pending = [[p[0], list(p[1])] for p in state["_pending"]]
        self._history = [list(row) for row in state["_history"]]
