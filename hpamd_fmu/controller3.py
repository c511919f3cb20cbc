"""The HP-AMD controller as a pythonfmu3 slave: the FMI 3.0 twin of ``controller.py``.

The FMU script of ``hpamd fmu build --fmi-version 3 --kind python``, shipped
like the FMI 2.0 script under a module name unique to its content.  The law,
timing, parameter checks and messages are those of
:mod:`hpamd_fmu.controller` (the FMI 2.0 pythonfmu script), written once in
:mod:`hpamd_fmu.controller_law`, which the build ships next to the script
under its own content-hashed module name (a pythonfmu3 FMU carries neither
pythonfmu nor the toolbox), and of the C core; the test suite holds the three
to each other (the same forces to 1e-12 N over El Centro, the same refusals).
FMI 3.0's differences:

* the independent variable ``time`` (value reference 13, after the model's),
  the current communication point;
* a refused step is ``fmi3Error`` (pythonfmu3 passes a step result's status
  through), as in the native FMU; setters still return OK with a logged error
  (an exception in a pythonfmu3 setter is not an error status it reports).
"""

from __future__ import annotations

import os

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3Variability
from pythonfmu3.fmi3slave import Fmi3StepResult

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


class HPAMDController(_law.SampledLaw, Fmi3Slave):
    """Instantaneous optimal direct output feedback of the HP-AMD, sampled and delayed.

    Inputs ``roof_velocity``, ``amd_velocity`` (m/s); output
    ``actuator_force`` (N); parameters the gains (N·s/m), ``dt``,
    ``delay``, ``step`` (s) and ``force_limit`` (N).

    Parameters
    ----------
    **kwargs
        The instance's arguments from pythonfmu3 (``instance_name``,
        ``resources``, ...); the parameters' start values come from the
        resource file in ``resources``.
    """

    _error_status = Fmi3Status.error

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._start_law()
        self.time = 0.0
        self._register_law_variables(Float64, Fmi3Causality, Fmi3Variability)
        # FMI 3.0's independent variable, after the model's (value reference 13).
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))

    def _set_communication_point(self, t):
        self._time = self.time = t

    def _step_refused(self):
        return Fmi3StepResult(status=Fmi3Status.error)

    def set_float64(self, vrs, values):
        """Set Float64 variables; after initialisation a fixed parameter is refused and a
        tunable one checked (refusals logged, the last good value kept).

        Parameters
        ----------
        vrs : list of int
            Value references.
        values : list of float
            Their values, as many.
        """
        self._set_parameters(vrs, values, super().set_float64)
