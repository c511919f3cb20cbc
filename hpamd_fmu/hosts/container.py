"""Renault's FMU container (``fmu_manipulation_toolbox``) run by ``fmpy.simulate_fmu``.

:func:`build_container` combines the controller and structure FMUs into one
FMU whose only input is ``ground_acceleration``; the container steps its
embedded FMUs itself, in C:

* ``"jacobi"`` (the container's default, parallel scheduling): both FMUs
  step with the other's outputs of the previous communication point, as in
  :mod:`hpamd_fmu.hosts.fmpy_master`;
* ``"gauss-seidel"`` (``sequential=True``): the structure steps first and the
  controller then reads the outputs it has just computed, one step ahead of
  its own clock; the loop delay is one step shorter (see
  :mod:`control_design.multirate`).

``fmpy.simulate_fmu`` applies the input at each communication point ``t_j``
before ``doStep(t_j, h)``; the ground acceleration is given on the same grid,
so the structure holds ``w_j`` over the step like in every other host.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
import time as _time
from pathlib import Path

import numpy as np

from ._common import CosimError, CosimResult, LoopWiring, loop_wiring

__all__ = ["build_container", "run_container", "container_available"]

_CTRL = "HPAMDController.fmu"
_STRUCT = "HPAMDStructure.fmu"


def container_available() -> str | None:
    """None if the container host can run here, else the reason."""
    try:
        import fmu_manipulation_toolbox.assembly  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure is a reason
        return (f"fmu_manipulation_toolbox is not importable ({exc!r}); pip install "
                "'.[hosts]' in a clone of the hpamd repository")
    return None


def build_container(controller_fmu, structure_fmu, out, step: float, scheme: str = "jacobi",
                    controller_values=None, wiring: LoopWiring | None = None) -> Path:
    """Write the container FMU ``out`` (communication step ``step``).

    Each controller input is linked from the structure output of the same
    name and each force back (:func:`~hpamd_fmu.hosts._common.loop_wiring`);
    the container's outputs are the recorded structure outputs and the forces.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
    out : path
        Container FMU to write.
    step : float
        The container's internal step (s); the controller's
        ``step`` start value is set to it.
    scheme : {"jacobi", "gauss-seidel"}
    controller_values : dict, optional
        Further start values of the controller (e.g. ``delay``).
    wiring : LoopWiring, optional
        Default: from the FMUs' model descriptions.

    Returns
    -------
    Path
        ``out``.
    """
    reason = container_available()
    if reason:
        raise CosimError(reason)
    from fmu_manipulation_toolbox.assembly import AssemblyNode

    if scheme not in ("jacobi", "gauss-seidel"):
        raise ValueError(f"scheme must be 'jacobi' or 'gauss-seidel', got {scheme!r}")
    out = Path(out)
    wiring = wiring or loop_wiring(controller_fmu, structure_fmu)
    with tempfile.TemporaryDirectory(prefix="hpamd_container_") as tmp:
        tmp = Path(tmp)
        shutil.copy(controller_fmu, tmp / _CTRL)
        shutil.copy(structure_fmu, tmp / _STRUCT)
        node = AssemblyNode(out.name, step_size=step, sequential=(scheme == "gauss-seidel"),
                            auto_link=False, auto_input=False, auto_output=False)
        # Order matters for the sequential (Gauss-Seidel) mode: structure first.
        node.add_fmu(_STRUCT)
        node.add_fmu(_CTRL)
        node.add_input("ground_acceleration", _STRUCT, "ground_acceleration")
        for name in wiring.sensors:
            node.add_link(_STRUCT, name, _CTRL, name)
        for name in wiring.forces:
            node.add_link(_CTRL, name, _STRUCT, name)
        for name in wiring.recorded:
            node.add_output(_STRUCT, name, name)
        for name in wiring.forces:
            node.add_output(_CTRL, name, name)
        values = {"step": step, **(controller_values or {})}
        for name, value in values.items():
            node.add_start_value(_CTRL, name, repr(float(value)))
        # The toolbox logs its progress at INFO level; keep the caller's output clean.
        tb_logger = logging.getLogger("fmu_manipulation_toolbox")
        level = tb_logger.level
        tb_logger.setLevel(logging.ERROR)
        try:
            node.make_fmu(tmp)
        finally:
            tb_logger.setLevel(level)
        built = tmp / out.name
        if not built.is_file():
            raise CosimError(f"fmucontainer did not write {out.name}")
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(built), out)
    return out


def run_container(controller_fmu, structure_fmu, ground, step: float, scheme: str = "jacobi",
                  controller_values=None, workdir=None) -> CosimResult:
    """Build the container and run it with ``fmpy.simulate_fmu`` from rest.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
        The controller and structure FMUs.
    ground : array_like, shape (n,)
        ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.
    step : float
        Communication step (s): the container's internal step and fmpy's
        output interval.
    scheme : {"jacobi", "gauss-seidel"}
    controller_values : dict, optional
        Further start values of the controller (e.g. ``delay``).
    workdir : path, optional
        Folder for the container FMU (default: a temporary folder, removed).

    Returns
    -------
    CosimResult
        The recorded histories and their peaks.
    """
    import fmpy

    w = np.asarray(ground, dtype=float)
    if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)):
        raise ValueError("ground must be a finite 1-D array with at least one sample")
    n = w.size
    h = float(step)
    wiring = loop_wiring(controller_fmu, structure_fmu)
    ctx = (tempfile.TemporaryDirectory(prefix="hpamd_container_run_") if workdir is None
           else contextlib.nullcontext(str(workdir)))
    with ctx as tmp:
        fmu = build_container(controller_fmu, structure_fmu, Path(tmp) / "HPAMDLoop.fmu", h,
                              scheme, controller_values, wiring)
        t = h * np.arange(n + 1)
        signal = np.zeros(n + 1, dtype=[("time", np.float64), ("ground_acceleration",
                                                                 np.float64)])
        signal["time"] = t
        signal["ground_acceleration"][:n] = w
        signal["ground_acceleration"][n] = w[-1]
        messages = []
        wall = _time.perf_counter()
        try:
            res = fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=t[-1],
                                    output_interval=h, input=signal,
                                    output=[*wiring.recorded, *wiring.forces],
                                    logger=lambda *a: messages.append(str(a[-1])),
                                    debug_logging=False)
        except Exception as exc:
            raise CosimError(f"container run failed: {exc}"
                             + (f": {'; '.join(messages)}" if messages else "")) from None
        wall = _time.perf_counter() - wall
    if res.shape[0] != n + 1 or not np.allclose(res["time"], t, rtol=0, atol=1e-9 * h + 1e-12):
        raise CosimError(f"container returned {res.shape[0]} samples, expected {n + 1}")
    outputs = {name: np.asarray(res[name], dtype=float) for name in wiring.recorded}
    force = np.column_stack([np.asarray(res[name], dtype=float) for name in wiring.forces])
    return CosimResult(host="container", scheme=scheme, step=h, time=np.asarray(res["time"]),
                       outputs=outputs, force=force[:, 0] if force.shape[1] == 1 else force,
                       info={"wall_time_s": wall, "steps": n, "us_per_step": 1e6 * wall / n})
