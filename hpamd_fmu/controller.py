"""The HP-AMD controller as a pythonfmu slave: the sampled, delayed, saturated law.

This file is the controller FMU's script (the pythonfmu kind; the native
kind is the C code of ``hpamd_fmu/c``, with the same law, timing and
messages).  ``hpamd fmu build --kind python`` ships it under a module name
unique to its content (``hpamd_controller_<hash>.py``, see
:mod:`hpamd_fmu.build`), because pythonfmu loads every FMU's script into the
host's one Python process by module name; the parameters' start values come
from the resource file ``hpamd_parameters.txt`` written by the build.

Timing (see docs/FMU.md): with sample period Δt and delay τ, the controller
reads its inputs at the start of the ``doStep`` from each sample instant
``t_k = t_0 + k·Δt``, computes ``c_k = sat(G·y_k + Σ_i K_i c_(k-i))``
(``K_i``: the command gains of the delay-aware law on its own previous
commands; zero for the paper's law) and outputs it from the first
communication point at least ``max(h, τ)`` after ``t_k`` on (FMI 2.0
co-simulation has no direct feedthrough); with a constant step h that is
``t_k + d·h``, ``d = max(1, ⌈τ/h⌉)``.  Any step h that divides Δt works,
also one that changes during the run, as long as no step passes a sample
instant.  The output holds the last command (zero-order hold); commands
still in flight are part of the FMU state.

The law itself is :mod:`hpamd_fmu.controller_law` (shared with the FMI 3.0
script), shipped next to this script under its own content-hashed module
name; the build rewrites the import below to that name.  The module needs no
third-party package at run time besides pythonfmu, which pythonfmu embeds in
the FMU.
"""

from __future__ import annotations

import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

#: The law's file beside this script (the build ships it under a name unique
#: to its content and rewrites this line).
LAW_FILE = "controller_law.py"


def _law_beside_script():
    """The law module, loaded from this script's folder without a sys.modules
    entry: the host's one Python process may hold other FMUs' laws."""
    import importlib.util

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), LAW_FILE)
    spec = importlib.util.spec_from_file_location(LAW_FILE[:-3], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


if __package__:   # hpamd_fmu's module, in the toolbox
    from . import controller_law as _law
else:             # the FMU's script; pythonfmu executes it again in the same
    # namespace at each instantiation: the law is loaded once
    _law = globals().get("_law") or _law_beside_script()

__all__ = ["HPAMDController"]


class HPAMDController(_law.SampledLaw, Fmi2Slave):
    """Instantaneous optimal direct output feedback of the HP-AMD, sampled and delayed.

    Inputs ``roof_velocity``, ``amd_velocity`` (m/s); output
    ``actuator_force`` (N); parameters the gains (N·s/m), ``dt``,
    ``delay``, ``step`` (s) and ``force_limit`` (N).  A refused
    step is ``fmi2Discard`` (pythonfmu's result of a ``False`` step).

    Parameters
    ----------
    **kwargs
        The instance's arguments from pythonfmu (``instance_name``,
        ``resources``, ...); the parameters' start values come from the
        resource file in ``resources``.
    """

    _error_status = Fmi2Status.error

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._start_law()
        self._register_law_variables(Real, Fmi2Causality, Fmi2Variability)

    def set_real(self, vrs, values):
        """Set Real variables; after initialisation a fixed parameter is refused and a
        tunable one checked (refusals logged, the last good value kept).

        Parameters
        ----------
        vrs : list of int
            Value references.
        values : list of float
            Their values, as many.
        """
        self._set_parameters(vrs, values, super().set_real)
