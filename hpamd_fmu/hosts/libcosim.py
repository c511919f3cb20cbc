"""libcosimpy, the Open Simulation Platform's co-simulation engine (fixed step, Jacobi).

libcosim's fixed-step algorithm steps every FMU from ``t_j`` and then
transfers the outputs to the connected inputs, so the controller and the
structure see each other's outputs of the previous communication point, as
in :mod:`hpamd_fmu.hosts.fmpy_master`.  The ground acceleration enters
through an override manipulator set before each step; a last-value
observer reads the outputs after it.  Time is in integer nanoseconds.
"""

from __future__ import annotations

import shutil
import tempfile
import time as _time
from pathlib import Path

import numpy as np

from ._common import CosimError, CosimResult, loop_wiring
from .ssp_master import system_result

__all__ = ["run_libcosim", "libcosim_available"]


def libcosim_available() -> str | None:
    """None if libcosimpy can run here, else the reason."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        log_output_level(CosimLogLevel.ERROR)
        CosimExecution.from_step_size(step_size=1_000_000)
    except Exception as exc:  # noqa: BLE001 - any failure is a reason to skip
        return (f"libcosimpy is not usable here ({exc!r}); pip install "
                "'.[hosts]' in a clone of the hpamd repository")
    return None


def _ns(seconds: float) -> int:
    ns = round(seconds * 1e9)
    if ns <= 0 or abs(ns - seconds * 1e9) > 1e-6 * max(1.0, seconds * 1e9):
        raise ValueError(f"libcosim needs a step that is a whole number of nanoseconds, "
                         f"got {seconds!r} s")
    return ns


def run_libcosim(controller_fmu, structure_fmu, ground, step: float,
                 controller_values=None) -> CosimResult:
    """Co-simulate from rest with libcosim.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
        The controller and structure FMUs.
    ground : array_like, shape (n,)
        ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.
    step : float
        Communication step (s), a whole number of nanoseconds.
    controller_values : dict, optional
        Start values of the controller (``step`` is set to ``step``).

    Returns
    -------
    CosimResult
        The recorded histories and their peaks.
    """
    reason = libcosim_available()
    if reason:
        raise CosimError(reason)
    from fmpy import read_model_description

    for fmu in (controller_fmu, structure_fmu):
        # libcosim loads FMI 1.0 and 2.0 FMUs only; an FMI 3.0 FMU crashes
        # libcosimpy 0.0.6's process (measured: SIGSEGV), so refuse it here.
        if read_model_description(str(fmu)).fmiVersion.startswith("3"):
            raise CosimError(f"{fmu} is an FMI 3.0 FMU: libcosim runs FMI 1.0 and 2.0 FMUs "
                             "only (use --host fmpy, container or ecos)")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    w = np.asarray(ground, dtype=float)
    if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)):
        raise ValueError("ground must be a finite 1-D array with at least one sample")
    h = float(step)
    n = w.size
    wiring = loop_wiring(controller_fmu, structure_fmu)
    log_output_level(CosimLogLevel.ERROR)  # libcosim's default level logs every FMI call
    with tempfile.TemporaryDirectory(prefix="hpamd_libcosim_") as tmp:
        # Copies with distinct names: libcosim caches FMUs by path.
        ctrl_path = Path(tmp) / "HPAMDController.fmu"
        struct_path = Path(tmp) / "HPAMDStructure.fmu"
        shutil.copy(controller_fmu, ctrl_path)
        shutil.copy(structure_fmu, struct_path)
        execution = CosimExecution.from_step_size(step_size=_ns(h))
        s_idx = execution.add_local_slave(CosimLocalSlave(fmu_path=str(struct_path),
                                                          instance_name="structure"))
        c_idx = execution.add_local_slave(CosimLocalSlave(fmu_path=str(ctrl_path),
                                                          instance_name="controller"))
        if s_idx < 0 or c_idx < 0:
            raise CosimError("libcosim could not load the FMUs")
        refs = {}
        for idx in (s_idx, c_idx):
            refs[idx] = {v.name.decode(): v.reference for v in execution.slave_variables(idx)}
        s_vr, c_vr = refs[s_idx], refs[c_idx]
        # Each controller input from the structure output of its name, each force back.
        for name in wiring.sensors:
            execution.connect_real_variables(s_idx, s_vr[name], c_idx, c_vr[name])
        for name in wiring.forces:
            execution.connect_real_variables(c_idx, c_vr[name], s_idx, s_vr[name])
        for name, value in {"step": h, **(controller_values or {})}.items():
            if not execution.real_initial_value(c_idx, c_vr[name], float(value)):
                raise CosimError(f"libcosim could not set the controller's {name}")
        manipulator = CosimManipulator.create_override()
        execution.add_manipulator(manipulator=manipulator)
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer=observer)
        out_vrs = [s_vr[name] for name in wiring.recorded]
        ground_vr = [s_vr["ground_acceleration"]]
        force_vr = [c_vr[name] for name in wiring.forces]
        out = np.zeros((n + 1, len(out_vrs)))
        force = np.zeros((n + 1, len(force_vr)))
        wall = _time.perf_counter()
        for j in range(n):
            manipulator.slave_real_values(s_idx, ground_vr, [float(w[j])])
            if not execution.step():
                raise CosimError(f"libcosim step from t = {j * h:.6g} s failed: "
                                 f"{execution.status()}")
            out[j + 1] = observer.last_real_values(s_idx, out_vrs)
            force[j + 1] = observer.last_real_values(c_idx, force_vr)
        wall = _time.perf_counter() - wall
        del observer, manipulator, execution
    outputs = {name: out[:, i].copy() for i, name in enumerate(wiring.recorded)}
    return CosimResult(host="libcosim", scheme="jacobi", step=h, time=h * np.arange(n + 1),
                       outputs=outputs, force=force[:, 0].copy() if len(force_vr) == 1 else force,
                       info={"wall_time_s": wall, "steps": n, "us_per_step": 1e6 * wall / n})


def run_libcosim_ssp(system, roles, n: int, external: dict) -> CosimResult:
    """Run a read SSP package (:func:`hpamd_fmu.ssp_read.read_ssp`) as libcosim loads it.

    libcosim reads the package file itself (components, connections, each
    component's parameter set, the ``DefaultExperiment`` and its OSP fixed
    step); the values of ``external`` (``(component, input) -> w_j``) are
    overridden before each step.  FMI 2.0 packages only.
    """
    reason = libcosim_available()
    if reason:
        raise CosimError(reason)
    if any(c.model_description.fmiVersion.startswith("3") for c in system.components):
        raise CosimError(f"{system.path} holds FMI 3.0 FMUs: libcosim runs FMI 1.0 and 2.0 "
                         "FMUs only (use --host fmpy or ecos)")
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    try:
        execution = CosimExecution.from_ssp_file(str(system.path))
    except AssertionError:
        raise CosimError(f"libcosim could not load {system.path}: "
                         f"{get_last_error_message()}") from None
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in index.items()}
    w = roles.wiring
    s, c = roles.structure, roles.controller
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=manipulator)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    sets = [(index[comp], [refs[comp][var]], values) for (comp, var), values in external.items()]
    out_vrs = [refs[s][k] for k in w.recorded]
    force_vr = [refs[c][k] for k in w.forces]
    ground_vr = [refs[s]["ground_acceleration"]]
    out = np.zeros((n + 1, len(out_vrs)))
    force = np.zeros((n + 1, len(force_vr)))
    ground = np.zeros(n)
    wall = _time.perf_counter()
    for j in range(n):
        for slave, vr, values in sets:
            manipulator.slave_real_values(slave, vr, [float(values[j])])
        if not execution.step():
            raise CosimError(f"libcosim step from t = {j * system.step:.6g} s failed: "
                             f"{get_last_error_message()}")
        out[j + 1] = observer.last_real_values(index[s], out_vrs)
        force[j + 1] = observer.last_real_values(index[c], force_vr)
        # What the structure held over the step: libcosim's observer reads the
        # input as it was during the step (measured: the values a run fed).
        ground[j] = observer.last_real_values(index[s], ground_vr)[0]
    wall = _time.perf_counter() - wall
    del observer, manipulator, execution
    outputs = {name: out[:, i].copy() for i, name in enumerate(w.recorded)}
    return system_result("libcosim", system, roles, outputs, force, ground, wall)
