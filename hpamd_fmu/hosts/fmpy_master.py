"""The project's own fixed-step co-simulation master on fmpy's ``FMU2Slave`` (Jacobi).

FMI 3.0 FMUs run the same loop on fmpy's ``FMU3Slave`` (``fmi3SetFloat64``,
``fmi3DoStep``, ``fmi3GetFloat64``); :class:`Instance` picks the version from
the model description.

Both FMUs step from ``t_j`` with the other's outputs at ``t_j``; the master
feeds the ground acceleration ``w_j`` to the structure for ``[t_j, t_{j+1})``.

The loop is the costly part (one coupled step = 2 ``fmi2SetReal``, 2
``fmi2DoStep``, 2 ``fmi2GetReal``).  It calls the FMI functions of the
libraries fmpy has loaded through ctypes prototypes taking raw addresses,
and every value goes straight from one FMU to the other through
preallocated numpy arrays: the structure writes its outputs into row
``j + 1`` of the history, the controller reads its inputs from that row,
and the controller writes its force next to the ground acceleration that the
structure reads.  fmpy's own wrappers (``setReal([...], [...])``) build
ctypes arrays and check statuses in Python on every call, which costs more
than the FMUs themselves.
"""

from __future__ import annotations

import ctypes
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ._common import RECORDED_OUTPUTS, CosimError, CosimResult, wiring_of
from .fmpy_loading import extracted, make_callbacks, make_log_message

__all__ = ["FMPyMaster", "Instance", "make_callbacks", "make_log_message",
           "jacobi_pair_loop", "PairWiring", "pair_wiring",
           "extracted"]

_SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                        ctypes.c_void_p)
_DO = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                       ctypes.c_int)
#: FMI 3.0: fmi3SetFloat64/fmi3GetFloat64 take the number of values too;
#: fmi3DoStep returns four flags through pointers.
_SET3 = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                         ctypes.c_void_p, ctypes.c_size_t)
_DO3 = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                        ctypes.c_bool, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_void_p)


class Instance:
    """One FMU instance: fmpy's ``FMU2Slave`` plus raw-address FMI functions.

    Parameters
    ----------
    fmu : path
        The FMU file.
    name : str
        Instance name.
    logging : bool
        Turn the FMU's logging on; messages are kept in :attr:`messages`
        (and are part of a :class:`CosimError`).
    unzip_dir : path, optional
        Extract here; by default the FMU is extracted once per process
        (:func:`extracted`).
    """

    def __init__(self, fmu, name: str, logging: bool = True, unzip_dir=None):
        self.fmu = Path(fmu)
        self.md = read_model_description(str(self.fmu))
        self.dir = extracted(self.fmu) if unzip_dir is None else extract(
            str(self.fmu), unzipdir=str(unzip_dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[str] = []
        self.errors: list[str] = []
        #: 2 or 3, from the model description.
        self.fmi_version = 3 if self.md.fmiVersion.startswith("3") else 2
        args = dict(guid=self.md.guid, unzipDirectory=self.dir,
                    modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        if self.fmi_version == 3:
            from fmpy.fmi3 import FMU3Slave

            self.slave = FMU3Slave(**args)
            self._log3 = make_log_message(self.messages, self.errors)
            self.slave.instantiate(loggingOn=logging, logMessage=self._log3)
            dll = self.slave.dll
            self.set_real = _SET3(("fmi3SetFloat64", dll))
            self.get_real = _SET3(("fmi3GetFloat64", dll))
            self.do_step = _DO3(("fmi3DoStep", dll))
        else:
            self.slave = FMU2Slave(**args)
            self.slave.instantiate(loggingOn=logging, callbacks=self._callbacks())
            dll = self.slave.dll
            self.set_real = _SET(("fmi2SetReal", dll))
            self.get_real = _SET(("fmi2GetReal", dll))
            self.do_step = _DO(("fmi2DoStep", dll))
        self.component = self.slave.component.value if hasattr(
            self.slave.component, "value") else self.slave.component

    def _callbacks(self):
        self._cb = make_callbacks(self.messages, self.errors)  # must outlive the instance
        return self._cb

    def vrs(self, names) -> np.ndarray:
        """Value references of ``names`` as a uint32 array (keep it alive).

        Parameters
        ----------
        names : sequence of str
            Variable names of the FMU.

        Returns
        -------
        ndarray of uint32
            Their value references, in order.
        """
        try:
            return np.array([self.vr[n] for n in names], dtype=np.uint32)
        except KeyError as exc:
            raise CosimError(f"{self.fmu.name} has no variable {exc}") from None

    def set_start_values(self, values: dict) -> None:
        """Set parameters (before ``exitInitializationMode``).

        Parameters
        ----------
        values : dict
            Variable name -> value (float, bool or str, by the variable's type).
        """
        for name, value in values.items():
            if name not in self.vr:
                raise CosimError(f"{self.fmu.name} has no variable {name!r}")
            if self.types[name] == "String":
                self.slave.setString([self.vr[name]], [str(value)])
            elif self.types[name] == "Boolean":
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            elif self.fmi_version == 3:
                self.slave.setFloat64([self.vr[name]], [float(value)])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])

    def initialize(self, start_time: float, start_values: dict) -> None:
        """Initialise the instance with ``start_values``; CosimError if the FMU refuses.

        Parameters
        ----------
        start_time : float
            The start time (s).
        start_values : dict
            Parameters, as :meth:`set_start_values` takes them.
        """
        try:
            if self.fmi_version == 3:
                self.slave.enterInitializationMode(startTime=start_time)
            else:
                self.slave.setupExperiment(startTime=start_time)
                self.slave.enterInitializationMode()
            self.set_start_values(start_values)
            self.slave.exitInitializationMode()
        except CosimError:
            raise
        except Exception as exc:
            raise CosimError(self.describe(f"initialisation failed ({exc})")) from None
        # The HP-AMD FMUs refuse bad parameters by logging "... refused at
        # initialisation: <reasons>" (and discarding every step): stop here.
        refusals = [e for e in self.errors if "refused at initialisation" in e]
        if refusals:
            raise CosimError("; ".join(refusals))

    def describe(self, what: str) -> str:
        """An error message: the model's name, ``what`` and the FMU's own messages.

        Parameters
        ----------
        what : str
            What failed.

        Returns
        -------
        str
            The message.
        """
        log = "; ".join(m for m in self.messages if "Fatal py exception" not in m)
        return f"{self.md.modelName}: {what}" + (f": {log}" if log else "")

    def free(self) -> None:
        """Terminate (if possible) and free the instance."""
        try:
            self.slave.terminate()
        except Exception:  # noqa: BLE001 - a failed instance cannot terminate
            pass
        self.slave.freeInstance()


@dataclass(frozen=True)
class PairWiring:
    """How a plant and a controller FMU are connected (variable names).

    Attributes
    ----------
    plant_inputs : list of str
        The controller's outputs, then the external inputs, in that order.
    plant_outputs : list of str
        Recorded; the first ``len(controller_inputs)`` feed the controller.
    controller_inputs, controller_outputs : list of str
    """

    plant_inputs: list
    plant_outputs: list
    controller_inputs: list
    controller_outputs: list


#: The wiring of the paper's pair: force and ground acceleration in, the two
#: measured velocities to the controller.
PAIR_WIRING = PairWiring(plant_inputs=["actuator_force", "ground_acceleration"],
                         plant_outputs=list(RECORDED_OUTPUTS),
                         controller_inputs=["roof_velocity", "amd_velocity"],
                         controller_outputs=["actuator_force"])


def pair_wiring(plant: Instance, controller: Instance) -> PairWiring:
    """The wiring of a structure and controller pair, from their variables.

    The controller's outputs (``actuator_force[_j]``) and the ground
    acceleration drive the structure; the controller's inputs are the
    structure outputs of the same names; the structure's recorded outputs are
    those of :func:`~hpamd_fmu.hosts._common.wiring_of` (the paper's pair:
    :data:`PAIR_WIRING`).

    Parameters
    ----------
    plant, controller : Instance
        The structure and the controller.

    Returns
    -------
    PairWiring
        The names each FMU's inputs and outputs are wired by.
    """
    w = wiring_of(controller.md, plant.md, plant.fmu.name)
    return PairWiring(plant_inputs=[*w.forces, "ground_acceleration"],
                      plant_outputs=list(w.recorded), controller_inputs=list(w.sensors),
                      controller_outputs=list(w.forces))


def jacobi_pair_loop(plant: Instance, controller: Instance, wiring: PairWiring, external,
                     step: float, start_time: float = 0.0):
    """The coupled fixed-step loop of two initialised instances (Jacobi).

    The plant's inputs are the controller's outputs followed by the columns
    of ``external``; the controller's inputs are the first plant outputs.

    Parameters
    ----------
    plant, controller : Instance
    wiring : PairWiring
        ``len(wiring.plant_inputs)`` must be ``len(wiring.controller_outputs)
        + external.shape[1]``.
    external : ndarray, shape (n, m)
        External plant inputs held over each step ``[t_j, t_{j+1})``.
    step, start_time : float

    Returns
    -------
    out : ndarray, shape (n + 1, len(plant_outputs))
        Plant outputs at ``t_j``.
    inbuf : ndarray, shape (n + 1, len(plant_inputs))
        Plant inputs of the step from ``t_j`` (controller outputs at ``t_j``
        first).
    wall : float
        Seconds spent in the loop.
    """
    plant_inputs, plant_outputs = wiring.plant_inputs, wiring.plant_outputs
    controller_inputs, controller_outputs = wiring.controller_inputs, wiring.controller_outputs
    external = np.asarray(external, dtype=float)
    n, m = external.shape
    kc_out, k_out = len(controller_outputs), len(plant_outputs)
    if len(plant_inputs) != kc_out + m or len(controller_inputs) > k_out:
        raise ValueError("plant_inputs must be the controller outputs plus the external "
                         "inputs; controller_inputs the first plant outputs")
    h = float(step)
    out = np.zeros((n + 1, k_out))
    inbuf = np.zeros((n + 1, kc_out + m))
    inbuf[:n, kc_out:] = external
    s_in, s_out = plant.vrs(plant_inputs), plant.vrs(plant_outputs)
    c_in, c_out = controller.vrs(controller_inputs), controller.vrs(controller_outputs)
    k_in, kc_in = len(plant_inputs), len(controller_inputs)
    s_set, s_do, s_get, sc = plant.set_real, plant.do_step, plant.get_real, plant.component
    c_set, c_do, c_get, cc = (controller.set_real, controller.do_step, controller.get_real,
                              controller.component)
    p_s_in, p_s_out = s_in.ctypes.data, s_out.ctypes.data
    p_c_in, p_c_out = c_in.ctypes.data, c_out.ctypes.data
    out_base, out_stride = out.ctypes.data, out.strides[0]
    in_base, in_stride = inbuf.ctypes.data, inbuf.strides[0]
    if plant.fmi_version != controller.fmi_version:
        raise CosimError(f"{plant.fmu.name} is an FMI {plant.fmi_version}.0 FMU and "
                         f"{controller.fmu.name} an FMI {controller.fmi_version}.0 one")
    if plant.fmi_version == 3:
        return _jacobi_pair_loop3(plant, controller, (s_in, s_out, c_in, c_out), out, inbuf, h,
                                  start_time)
    if s_get(sc, p_s_out, k_out, out_base) | c_get(cc, p_c_out, kc_out, in_base):
        raise CosimError("could not read the initial outputs")
    wall = _time.perf_counter()
    # One coupled step: 2 set, 2 doStep, 2 get, statuses OR-ed (fmi2OK = 0; a
    # warning alone, 1, lets the run go on: a discard or worse makes it exceed 1);
    # addresses of the rows are computed, nothing is allocated.
    for j in range(n):
        t = start_time + j * h
        a_out = out_base + j * out_stride
        a_in = in_base + j * in_stride
        if (s_set(sc, p_s_in, k_in, a_in) | c_set(cc, p_c_in, kc_in, a_out)
                | s_do(sc, t, h, 1) | c_do(cc, t, h, 1)
                | s_get(sc, p_s_out, k_out, a_out + out_stride)
                | c_get(cc, p_c_out, kc_out, a_in + in_stride)) > _WARNING:
            _fail(plant, controller, t)
    return out, inbuf, _time.perf_counter() - wall


def _jacobi_pair_loop3(plant, controller, vrs, out, inbuf, h, start_time):
    """The loop of :func:`jacobi_pair_loop` with FMI 3.0's calls (same order, same data).

    ``vrs``: the value references of the plant's inputs and outputs and of the
    controller's inputs and outputs.
    """
    s_in, s_out, c_in, c_out = vrs
    n, k_out, kc_out = out.shape[0] - 1, len(s_out), len(c_out)
    k_in, kc_in = len(s_in), len(c_in)
    s_set, s_do, s_get, sc = plant.set_real, plant.do_step, plant.get_real, plant.component
    c_set, c_do, c_get, cc = (controller.set_real, controller.do_step, controller.get_real,
                              controller.component)
    p_s_in, p_s_out = s_in.ctypes.data, s_out.ctypes.data
    p_c_in, p_c_out = c_in.ctypes.data, c_out.ctypes.data
    out_base, out_stride = out.ctypes.data, out.strides[0]
    in_base, in_stride = inbuf.ctypes.data, inbuf.strides[0]
    # fmi3DoStep's outputs: event handling needed, terminate, early return
    # (three fmi3Boolean) and the last successful time; none is used by a
    # fixed-step Jacobi master of FMUs without events, but they must exist.
    flags = np.zeros(4, dtype=np.uint8)
    last = np.zeros(1)
    p_ev, p_term, p_early = (flags.ctypes.data + i for i in range(3))
    p_last = last.ctypes.data
    if (s_get(sc, p_s_out, k_out, out_base, k_out)
            | c_get(cc, p_c_out, kc_out, in_base, kc_out)):
        raise CosimError("could not read the initial outputs")
    wall = _time.perf_counter()
    for j in range(n):
        t = start_time + j * h
        a_out = out_base + j * out_stride
        a_in = in_base + j * in_stride
        if (s_set(sc, p_s_in, k_in, a_in, k_in) | c_set(cc, p_c_in, kc_in, a_out, kc_in)
                | s_do(sc, t, h, True, p_ev, p_term, p_early, p_last)
                | c_do(cc, t, h, True, p_ev, p_term, p_early, p_last)
                | s_get(sc, p_s_out, k_out, a_out + out_stride, k_out)
                | c_get(cc, p_c_out, kc_out, a_in + in_stride, kc_out)) > _WARNING:
            _fail(plant, controller, t)
    return out, inbuf, _time.perf_counter() - wall


#: fmi2Warning / fmi3Warning: the step was taken (the FMU logged why it warns).
_WARNING = 1


def _fail(plant: Instance, controller: Instance, t: float):
    msgs = [inst.describe("step failed") for inst in (plant, controller) if inst.messages]
    raise CosimError(f"co-simulation failed in the step from t = {t:.6g} s: "
                     + (" | ".join(msgs) if msgs else "an FMU returned a non-OK status"))


class FMPyMaster:
    """Fixed-step Jacobi master for the structure and controller FMUs.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
    controller_values, structure_values : dict, optional
        Parameter values set at initialisation (e.g. ``delay``).
    logging : bool
        FMU logging (on by default, so that errors carry their message).
    """

    host = "fmpy"
    scheme = "jacobi"

    def __init__(self, controller_fmu, structure_fmu, controller_values=None,
                 structure_values=None, logging: bool = True):
        self.controller_fmu = Path(controller_fmu)
        self.structure_fmu = Path(structure_fmu)
        self.controller_values = dict(controller_values or {})
        self.structure_values = dict(structure_values or {})
        self.logging = logging

    def run(self, ground, step: float, start_time: float = 0.0) -> CosimResult:
        """Co-simulate ``len(ground)`` steps of ``step`` seconds from rest.

        Parameters
        ----------
        ground : array_like, shape (n,)
            Ground acceleration ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.
        step : float
            Communication step h (s); the controller's ``step``
            is set to it.
        start_time : float
            ``t_0`` (s).

        Returns
        -------
        CosimResult
            The recorded histories and their peaks.
        """
        w = np.asarray(ground, dtype=float)
        if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)):
            raise ValueError("ground must be a finite 1-D array with at least one sample")
        h = float(step)
        n = w.size
        ctrl = struct = None
        try:
            struct = Instance(self.structure_fmu, "structure", self.logging)
            ctrl = Instance(self.controller_fmu, "controller", self.logging)
            struct.initialize(start_time, self.structure_values)
            ctrl.initialize(start_time, {"step": h, **self.controller_values})
            return self._loop(struct, ctrl, w, h, n, start_time)
        finally:
            for inst in (ctrl, struct):
                if inst is not None:
                    inst.free()

    def _loop(self, struct: Instance, ctrl: Instance, w, h, n, t0) -> CosimResult:
        wiring = pair_wiring(struct, ctrl)
        out, inbuf, wall = jacobi_pair_loop(struct, ctrl, wiring, external=w[:, None],
                                            step=h, start_time=t0)
        time = t0 + h * np.arange(n + 1)
        outputs = {name: out[:, i].copy() for i, name in enumerate(wiring.plant_outputs)}
        k = len(wiring.controller_outputs)
        # One force: its history; several: one column per force.
        force = inbuf[:, 0].copy() if k == 1 else inbuf[:, :k].copy()
        return CosimResult(host=self.host, scheme=self.scheme, step=h, time=time,
                           outputs=outputs, force=force,
                           info={"wall_time_s": wall, "steps": n,
                                 "us_per_step": 1e6 * wall / n})

