"""Shared by the FMU tests: one build of both FMUs per session, small FMI helpers."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

import control_design as cd
from control_design.constants import ACTUATOR_CAPACITY_N
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts.fmpy_master import extracted, make_callbacks

#: The paper's α = 4 design at Δt = 10 ms, the default of ``hpamd fmu build``.
ALPHA, R_PAPER, DT = 4.0, 6e-7, 0.01


@functools.cache
def design():
    return cd.design_controller(cd.HPAMDModel(ALPHA, 400.0), r_paper=R_PAPER, dt=DT)


_BUILT = {}


def built_fmus(tmp_path_factory, kind: str = "python"):
    """Both FMUs of ``kind`` built once per session (the first caller's tmp folder),
    saturated at the actuator's 1.5 t."""
    if kind not in _BUILT:
        _BUILT[kind] = build_fmus(design(), tmp_path_factory.mktemp(f"fmus_{kind}"), kind=kind,
                                  force_limit=ACTUATOR_CAPACITY_N)
    return _BUILT[kind]


class Slave:
    """An FMU2Slave with name-based get/set, its log kept, freed on close."""

    def __init__(self, fmu: Path, name: str = "instance"):
        self.md = read_model_description(str(fmu))
        self.dir = extracted(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[str] = []
        self._callbacks = make_callbacks(self.log)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)

    def init(self, **values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for k, v in values.items():
            if isinstance(v, str):
                self.fmu.setString([self.vr[k]], [v])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])

    def get(self, *names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - an instance in error cannot terminate
            pass
        self.fmu.freeInstance()


_BUILT3 = {}


def built_fmus3(tmp_path_factory, kind: str = "native"):
    """The FMI 3.0 pair of ``kind`` built once per session (every platform)."""
    if kind not in _BUILT3:
        _BUILT3[kind] = build_fmus(design(), tmp_path_factory.mktemp(f"fmus3_{kind}"),
                                   kind=kind, fmi_version=3, force_limit=ACTUATOR_CAPACITY_N)
    return _BUILT3[kind]


class Slave3:
    """An FMU3Slave with name-based get/set, its log kept (errors apart), freed on close."""

    def __init__(self, fmu: Path, name: str = "instance", **instantiate):
        from fmpy.fmi3 import FMU3Slave

        from hpamd_fmu.hosts.fmpy_master import make_log_message

        self.md = read_model_description(str(fmu))
        self.dir = extracted(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[str] = []
        self.errors: list[str] = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True,
                             logMessage=make_log_message(self.log, self.errors),
                             **instantiate)

    def init(self, **values):
        self.fmu.enterInitializationMode(startTime=0.0)
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for k, v in values.items():
            if isinstance(v, str):
                self.fmu.setString([self.vr[k]], [v])
            else:
                self.fmu.setFloat64([self.vr[k]], [float(v)])

    def get(self, *names) -> np.ndarray:
        return np.array(self.fmu.getFloat64([self.vr[n] for n in names]))

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - an instance in error cannot terminate
            pass
        self.fmu.freeInstance()
