"""Run an SSP package (``hpamd cosim --ssp``): the project's fmpy master and the dispatcher.

:func:`run_ssp` runs a package in one host from nothing but the file: the
components, connections, parameter sets, step and stop time all come from
it (:func:`hpamd_fmu.ssp_read.read_ssp`).  Hosts:

* ``"fmpy"``: :func:`run_fmpy_ssp`, the project's fixed-step Jacobi master
  over any number of FMUs (FMI 2.0 or 3.0), on fmpy's slaves with the raw
  FMI calls of :class:`~hpamd_fmu.hosts.fmpy_master.Instance`;
* ``"ecos"``: Ecos loads the package itself
  (:func:`hpamd_fmu.hosts.ecos.run_ecos_ssp`);
* ``"libcosim"``: libcosim loads the package itself (FMI 2.0 only,
  :func:`hpamd_fmu.hosts.libcosim.run_libcosim_ssp`).

FMPy's own SSP support (``fmpy.ssp.simulation.simulate_ssp``, fmpy 0.3)
runs an FMI 2.0 package but not as it is: it applies no parameter binding
of the package, sets no ``String``, and its connectors start at 0 with the
FMUs' outputs after initialisation never read, so the first step sees no
ground motion (docs/FMU.md, "Which tools read the package").

Every host records the structure's outputs (those of
:func:`~hpamd_fmu.hosts._common.wiring_of`) and each force at every
communication point, and the ground acceleration the structure held over
each step (``info["ground"]``, ``w_j`` for ``[t_j, t_{j+1})``), in a
:class:`~hpamd_fmu.hosts.CosimResult`.
"""

from __future__ import annotations

import math
import tempfile
import time as _time
from dataclasses import dataclass

import numpy as np

from ._common import CosimError, CosimResult, wiring_of

__all__ = ["SSP_HOSTS", "run_ssp", "run_fmpy_ssp", "SSPRoles", "ssp_roles", "ssp_steps",
           "system_result"]

SSP_HOSTS = ("fmpy", "ecos", "libcosim")

#: Model names of the HP-AMD FMUs.
_STRUCTURE, _CONTROLLER, _GROUND = "HPAMDStructure", "HPAMDController", "HPAMDGroundMotion"


@dataclass(frozen=True)
class SSPRoles:
    """Which component of a package is the structure, the controller, the ground motion.

    Attributes
    ----------
    structure, controller : str
        Component names.
    ground : str or None
        The component whose output drives the structure's ``ground_acceleration``
        (None: the input is left to the host).
    wiring : LoopWiring
        The pair's wiring (what is recorded).
    """

    structure: str
    controller: str
    ground: str | None
    wiring: object


def ssp_roles(system) -> SSPRoles:
    """The :class:`SSPRoles` of a read package (by the FMUs' model names).

    Parameters
    ----------
    system : SSPSystem
        The package, as :func:`hpamd_fmu.ssp_read.read_ssp` reads it.

    Returns
    -------
    SSPRoles
        Its structure, controller and ground-motion components.
    """
    by_model = {}
    for c in system.components:
        by_model.setdefault(c.model_description.modelName, []).append(c.name)
    for model in (_STRUCTURE, _CONTROLLER):
        if len(by_model.get(model, [])) != 1:
            raise CosimError(f"{system.path}: needs one {model} component, has "
                             f"{len(by_model.get(model, []))}")
    structure, controller = by_model[_STRUCTURE][0], by_model[_CONTROLLER][0]
    ground = next((c.start_element for c in system.connections
                   if (c.end_element, c.end_connector) == (structure, "ground_acceleration")),
                  None)
    wiring = wiring_of(system.component(controller).model_description,
                       system.component(structure).model_description, structure)
    return SSPRoles(structure=structure, controller=controller, ground=ground, wiring=wiring)


def ssp_steps(system, duration: float | None = None) -> int:
    """Communication steps from the package's start to its stop time (or ``duration``).

    Parameters
    ----------
    system : SSPSystem
        The package, as :func:`hpamd_fmu.ssp_read.read_ssp` reads it.
    duration : float, optional
        Run only this long (s), a whole number of the package's steps.

    Returns
    -------
    int
        The number of steps.
    """
    span = system.stop_time - system.start_time if duration is None else float(duration)
    if not (math.isfinite(span) and span > 0):
        raise ValueError(f"duration must be positive, got {span!r}")
    n = round(span / system.step)
    if n < 1 or abs(n * system.step - span) > 1e-9 * max(1.0, span):
        raise ValueError(f"{system.path}: {span:g} s is not a whole number of steps of "
                         f"{system.step:g} s")
    return n


def _external(system, roles, ground, n: int) -> dict:
    """Values of the unconnected inputs: the ground acceleration if the package has no source."""
    missing = system.unconnected_inputs()
    if not missing:
        if ground is not None:
            raise ValueError(f"{system.path} plays its own ground motion; give no ground")
        return {}
    if missing != [(roles.structure, "ground_acceleration")] or ground is None:
        raise CosimError(f"{system.path}: inputs no component drives: "
                         f"{', '.join(f'{c}.{v}' for c, v in missing)}")
    w = np.asarray(ground, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)):
        raise ValueError(f"ground must be {n} finite values (one per step)")
    return {missing[0]: w}


def system_result(host: str, system, roles: SSPRoles, outputs: dict, force, ground,
                  wall: float) -> CosimResult:
    """A :class:`CosimResult` of the recorded histories of a package run.

    Parameters
    ----------
    host : str
        The host that ran the package.
    system : SSPSystem
        The package, as :func:`hpamd_fmu.ssp_read.read_ssp` reads it.
    roles : SSPRoles
        Its components' roles.
    outputs : dict of str -> ndarray, shape (n + 1,)
        The recorded structure outputs at each communication point.
    force : ndarray, shape (n + 1, k)
        Controller force (N) at each communication point.
    ground : array_like, shape (n,)
        Ground acceleration (m/s²) held over each step.
    wall : float
        Wall-clock time of the run (s).

    Returns
    -------
    CosimResult
        The histories, with the run's timing under ``info``.
    """
    n = len(ground)
    force = np.asarray(force, dtype=float)
    ground = np.asarray(ground, dtype=float)
    return CosimResult(host=host, scheme="jacobi", step=system.step,
                       time=system.start_time + system.step * np.arange(n + 1),
                       outputs=outputs, force=force[:, 0].copy() if force.shape[1] == 1
                       else force, ground=ground,
                       info={"ground": ground, "wall_time_s": wall, "steps": n,
                             "us_per_step": 1e6 * wall / max(n, 1), "ssp": str(system.path)})


def run_ssp(host: str, path, *, duration: float | None = None, ground=None) -> CosimResult:
    """Run the SSP package ``path`` in ``host`` from its start to its stop time.

    Parameters
    ----------
    host : {"fmpy", "ecos", "libcosim"}
    path : path
        The ``.ssp`` file.
    duration : float, optional
        Run only this long (s) instead of to the stop time.
    ground : array_like, optional
        Only for a package without a ground-motion component: ``w_j``
        (m/s²) for each step.

    Returns
    -------
    CosimResult
        The recorded histories and their peaks.
    """
    from ..ssp_read import read_ssp

    if host not in SSP_HOSTS:
        raise ValueError(f"host must be one of {', '.join(SSP_HOSTS)} for an SSP package; "
                         f"got {host!r}")
    with tempfile.TemporaryDirectory(prefix="hpamd_ssp_run_") as folder:
        system = read_ssp(path, folder)
        roles = ssp_roles(system)
        n = ssp_steps(system, duration)
        external = _external(system, roles, ground, n)
        if host == "fmpy":
            return run_fmpy_ssp(system, roles, n, external)
        if host == "ecos":
            from .ecos import run_ecos_ssp

            return run_ecos_ssp(system, roles, n, external)
        from .libcosim import run_libcosim_ssp

        return run_libcosim_ssp(system, roles, n, external)


def run_fmpy_ssp(system, roles: SSPRoles, n: int, external: dict) -> CosimResult:
    """The project's Jacobi master over every component of a read package.

    Every FMU steps from ``t_j`` with the outputs of the others at ``t_j``
    (each connection copies an output of row ``j`` into an input of row
    ``j``); ``external`` holds the values of the unconnected inputs.

    Parameters
    ----------
    system : SSPSystem
        The package, as :func:`hpamd_fmu.ssp_read.read_ssp` reads it.
    roles : SSPRoles
        Its components' roles.
    n : int
        Number of communication steps.
    external : dict
        ``(component, input) -> w_j``: the unconnected inputs' values, one
        per step.

    Returns
    -------
    CosimResult
        The recorded histories and their peaks.
    """
    from .fmpy_master import Instance

    insts = {}
    try:
        for c in system.components:
            insts[c.name] = Instance(c.fmu, c.name)
        for c in system.components:
            insts[c.name].initialize(system.start_time, c.parameters)
        return _loop(system, roles, insts, n, external)
    finally:
        for inst in insts.values():
            inst.free()


def _loop(system, roles, insts, n, external) -> CosimResult:
    h, t0 = system.step, system.start_time
    names = [c.name for c in system.components]
    ins = {c: [v.name for v in insts[c].md.modelVariables if v.causality == "input"]
           for c in names}
    outs = {c: [v.name for v in insts[c].md.modelVariables if v.causality == "output"]
            for c in names}
    inbuf = {c: np.zeros((n + 1, len(ins[c]))) for c in names}
    outbuf = {c: np.zeros((n + 1, len(outs[c]))) for c in names}
    for (comp, var), values in external.items():
        inbuf[comp][:n, ins[comp].index(var)] = values
    copies = [(outbuf[c.start_element], outs[c.start_element].index(c.start_connector),
               inbuf[c.end_element], ins[c.end_element].index(c.end_connector))
              for c in system.connections]
    calls = [_calls(insts[c], ins[c], outs[c], inbuf[c], outbuf[c]) for c in names]
    for get, _, _ in calls:
        if get(0):
            raise CosimError("could not read the initial outputs")
    for src, i, dst, k in copies:
        dst[0, k] = src[0, i]
    wall = _time.perf_counter()
    for j in range(n):
        t = t0 + j * h
        status = 0
        for _, set_, do in calls:
            status |= set_(j) | do(t, h)
        for get, _, _ in calls:
            status |= get(j + 1)
        if status:
            _fail(insts, t)
        for src, i, dst, k in copies:
            dst[j + 1, k] = src[j + 1, i]
    wall = _time.perf_counter() - wall
    s = roles.structure
    outputs = {name: outbuf[s][:, outs[s].index(name)].copy() for name in roles.wiring.recorded}
    force = np.column_stack([outbuf[roles.controller][:, outs[roles.controller].index(f)]
                             for f in roles.wiring.forces])
    ground = inbuf[s][:n, ins[s].index("ground_acceleration")]
    return system_result("fmpy", system, roles, outputs, force, ground, wall)


def _calls(inst, inputs, outputs, inbuf, outbuf):
    """(get(row), set(row), do(t, h)) of one instance on raw addresses (status: 0 OK)."""
    c = inst.component
    vin, vout = inst.vrs(inputs), inst.vrs(outputs)
    p_in, p_out, k_in, k_out = vin.ctypes.data, vout.ctypes.data, len(inputs), len(outputs)
    in_base, in_stride = inbuf.ctypes.data, inbuf.strides[0]
    out_base, out_stride = outbuf.ctypes.data, outbuf.strides[0]
    inst._keep = (vin, vout)  # the arrays outlive the calls
    set_real, get_real, do_step = inst.set_real, inst.get_real, inst.do_step
    if inst.fmi_version == 3:
        flags, last = np.zeros(4, dtype=np.uint8), np.zeros(1)
        inst._keep += (flags, last)
        p = [flags.ctypes.data + i for i in range(3)] + [last.ctypes.data]

        def get(j):
            return get_real(c, p_out, k_out, out_base + j * out_stride, k_out) if k_out else 0

        def set_(j):
            return set_real(c, p_in, k_in, in_base + j * in_stride, k_in) if k_in else 0

        def do(t, h):
            return do_step(c, t, h, True, *p)
    else:
        def get(j):
            return get_real(c, p_out, k_out, out_base + j * out_stride) if k_out else 0

        def set_(j):
            return set_real(c, p_in, k_in, in_base + j * in_stride) if k_in else 0

        def do(t, h):
            return do_step(c, t, h, 1)
    return get, set_, do


def _fail(insts, t: float):
    msgs = [inst.describe("step failed") for inst in insts.values() if inst.messages]
    raise CosimError(f"co-simulation failed in the step from t = {t:.6g} s: "
                     + (" | ".join(msgs) if msgs else "an FMU returned a non-OK status"))
