"""The FMI cross-check layout of the HP-AMD FMUs (``hpamd fmu crosscheck --out DIR``).

The FMI cross-check rules (modelica/fmi-cross-check) have each exporting
tool publish, per model, ``fmus/<FMI version>/cs/<platform>/<tool>/<tool
version>/<Model>/`` with the FMU, ``<Model>_ref.csv`` (the expected
outputs), ``<Model>_in.csv`` (its inputs, where it has any),
``<Model>_ref.opt`` (start, stop, step, tolerance), a ``ReadMe.md`` and
``<Model>_cc.sh`` (the FMI Compliance Checker's run the rules ask for);
importing tools then run each FMU on its inputs and compare with the
reference.  :func:`write_crosscheck` writes that layout for any list of
models (:class:`CrossCheckModel`): FMI 2.0 under ``fmus/2.0/cs/linux64``,
FMI 3.0 under ``fmus/3.0/cs/x86_64-linux`` (the platform tuple of FMI 3.0).

The references come from the toolbox's own models, not from the FMUs:
:func:`loop_models` takes the controller's inputs and outputs and the
structure's from :mod:`control_design.multirate`'s histories and the ground
motion from :func:`control_design.records.resample`.  An input is piecewise
constant over each communication step, so ``_in.csv`` repeats each time
(the rules' way of writing a discontinuity): a tool that interpolates
reads the value held over the step.

The rules allow at most 1 MB per file besides the FMU, which bounds the
experiment (:data:`STOP_TIME`: El Centro's first 2 s, the peaks).
:func:`crosscheck_problems` runs ``fmpy.cross_check``'s validation on it.
Nothing is submitted anywhere.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from control_design.files import atomic_directory
from control_design.multirate import response_outputs
from control_design.signals import floor_signal

from .hosts._common import loop_wiring

__all__ = ["CrossCheckModel", "STOP_TIME", "TOOL", "PLATFORMS", "MAX_REFERENCE_SIGNALS",
           "model_folder", "loop_models",
           "write_crosscheck", "crosscheck_problems", "csv_text"]

#: El Centro's first 2 s: the peaks of the response, within the rules' 1 MB per file.
STOP_TIME = 2.0
TOOL = "hpamd"
#: The cross-check platform folder of each FMI version (this machine's binaries are run);
#: the rules (4.1) name FMI 1.0 and 2.0 folders only, FMI 3.0 takes its platform tuple.
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
#: The rules recommend at most 10 signals in a reference.
MAX_REFERENCE_SIGNALS = 10


@dataclass(frozen=True)
class CrossCheckModel:
    """One model of the layout.

    Attributes
    ----------
    model : str
        The model identifier (``HPAMDController``, ...): the folder and file names.
    fmu : Path
    inputs : mapping of str -> ndarray, shape (n,)
        Each input's value held over ``[t_j, t_{j+1})`` (empty: no inputs).
    reference : mapping of str -> ndarray, shape (n + 1,)
        Each output at ``t_j``.
    description : str
        What the model is and what the reference is (for ``ReadMe.md``).
    """

    model: str
    fmu: Path
    inputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    reference: Mapping[str, np.ndarray] = field(default_factory=dict)
    description: str = ""


def model_folder(out, fmi_version: int, model: str, version: str) -> Path:
    """``out/fmus/<v>/cs/<platform>/hpamd/<version>/<model>``.

    Parameters
    ----------
    out : path
        The vendor folder.
    fmi_version : {2, 3}
    model : str
        The model identifier.
    version : str
        The toolbox's version (the tool version of the layout).

    Returns
    -------
    Path
        The model's folder.
    """
    return (Path(out) / "fmus" / f"{fmi_version}.0" / "cs" / PLATFORMS[fmi_version] / TOOL
            / version / model)


def csv_text(time: np.ndarray, columns: Mapping[str, np.ndarray]) -> str:
    """A cross-check CSV: ``"time",<names>`` and one row per time, 17 significant digits.

    Parameters
    ----------
    time : ndarray, shape (m,)
        The rows' times (s).
    columns : mapping of str -> ndarray, shape (m,)
        Variable name -> its values (SI units).

    Returns
    -------
    str
        The CSV text.
    """
    header = ",".join(f'"{n}"' for n in ("time", *columns))
    data = np.column_stack([time, *columns.values()])
    rows = (",".join(f"{x:.17g}" for x in row) for row in data)
    return header + "\n" + "\n".join(rows) + "\n"


def _held(step: float, inputs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """Piecewise-constant inputs as rows: each value at the start and at the end of its step."""
    n = len(next(iter(inputs.values())))
    t = step * np.arange(n + 1)
    time = np.repeat(t, 2)[1:-1]  # t0, t1, t1, t2, t2, ..., tn
    return time, {k: np.repeat(np.asarray(v, float), 2) for k, v in inputs.items()}


def loop_models(design, built, response, ground, ground_fmu=None,
                ground_reference=None) -> list[CrossCheckModel]:
    """The controller, the structure (and the ground motion) with the loop's histories.

    Parameters
    ----------
    design : GainDesign
    built : BuiltFMUs
        The pair (:func:`hpamd_fmu.build.build_fmus`).
    response : MultirateResponse
        :func:`control_design.multirate.simulate_multirate` of the pair's loop
        under ``ground``.
    ground : ndarray, shape (n,)
        ``w_j`` held over each step.
    ground_fmu : path, optional
        ``HPAMDGroundMotion.fmu``; its model is included with ``ground_reference``.
    ground_reference : ndarray, shape (n + 1,), optional
        The ground-motion FMU's output (m/s²) at every ``t_j``.

    Returns
    -------
    list of CrossCheckModel
        The controller, the structure, then the ground motion if given.
    """
    wiring = loop_wiring(built.controller, built.structure)
    outputs = response_outputs(design, response)
    force = np.asarray(response.force, float).reshape(len(response.force), -1)
    forces = dict(zip(wiring.forces, force.T, strict=True))
    states = {name: outputs[name] if name in outputs
              else response.states[:, design.model.state_index(name)]
              for name in wiring.sensors}
    from fmpy import read_model_description

    structure_outputs = [v.name for v in read_model_description(str(built.structure))
                         .modelVariables if v.causality == "output"]
    structure_reference = _structure_reference(design, response, outputs,
                                               structure_outputs[:MAX_REFERENCE_SIGNALS])
    models = [
        CrossCheckModel("HPAMDController", Path(built.controller),
                        inputs={k: v[:-1] for k, v in states.items()}, reference=forces,
                        description="the sampled, delayed output feedback law; inputs: the "
                                    "structure's sensed signals in the closed loop under the "
                                    "record; reference: the loop's force "
                                    "(control_design.multirate)"),
        CrossCheckModel("HPAMDStructure", Path(built.structure),
                        inputs={**{k: v[:-1] for k, v in forces.items()},
                                "ground_acceleration": np.asarray(ground, float)},
                        reference=structure_reference,
                        description="the building with its AMD; inputs: the closed loop's "
                                    "force and the record's ground acceleration; reference: "
                                    "the loop's structural response "
                                    "(control_design.multirate)")]
    if ground_fmu is not None:
        models.insert(0, CrossCheckModel(
            "HPAMDGroundMotion", Path(ground_fmu),
            reference={"ground_acceleration": np.asarray(ground_reference, float)},
            description="the ground-motion record played from the FMU's resources; "
                        "reference: the record resampled at the step "
                        "(control_design.records.resample)"))
    return models


def _structure_reference(design, response, outputs, names) -> dict:
    """Every structure output the multirate model computes (drifts from the states)."""
    model = design.model
    z = response.states
    ref = {}
    for name in names:
        if name in outputs:
            ref[name] = outputs[name]
        elif name.startswith("drift_"):
            i, n = int(name.split("_")[1]), model.n_floors
            upper = z[:, model.state_index(floor_signal("displacement", i, n))]
            lower = (z[:, model.state_index(floor_signal("displacement", i - 1, n))] if i > 1
                     else 0.0)
            ref[name] = upper - lower
        else:
            ref[name] = z[:, model.state_index(name)]
    return ref


def _readme(m: CrossCheckModel, fmi_version: int, version: str, step: float,
            stop: float) -> str:
    inputs = ", ".join(m.inputs) or "none"
    return (f"# {m.model}\n\n"
            f"FMI {fmi_version}.0 co-simulation FMU of the HP-AMD toolbox {version} (native C; "
            f"binaries for Linux, Windows and macOS, and its C sources).\n\n"
            f"{m.description[0].upper()}{m.description[1:]}.\n\n"
            f"* inputs ({m.model}_in.csv): {inputs}; each value is held over its "
            f"communication step (every time is written twice: the value before and after);\n"
            f"* reference ({m.model}_ref.csv): {', '.join(m.reference)} at every "
            f"communication point, computed by the toolbox as said above "
            f"(control_design), not by running the FMU;\n"
            f"* experiment ({m.model}_ref.opt): fixed step {step:g} s from 0 to {stop:g} s.\n\n"
            f"Written by `hpamd fmu crosscheck`; the toolbox's tests run the FMU on its "
            f"inputs with fmpy and compare with the reference (the rules' 10 % band and "
            f"1e-12 relative to each signal's peak).\n")


def write_crosscheck(out, sets: Mapping[int, Sequence[CrossCheckModel]], *, step: float,
                     version: str, stop_time: float = STOP_TIME) -> list[Path]:
    """Write the layout into the folder ``out`` (replaced as a whole).

    Parameters
    ----------
    out : path
        The vendor folder (``fmus/`` is created in it); written completely or
        not at all, and only over a folder the toolbox wrote.
    sets : mapping of int -> sequence of CrossCheckModel
        FMI version (2 or 3) -> its models, histories from 0 to ``stop_time``
        on the grid of ``step``.
    step : float
        The communication step (s).
    version : str
        The toolbox's version (a folder of the layout).
    stop_time : float
        The experiment's end (s).

    Returns
    -------
    list of Path
        The model folders.
    """
    n = round(stop_time / step)
    folders = []
    with atomic_directory(out) as tmp:
        for fmi_version, models in sets.items():
            for m in models:
                _write_model(model_folder(tmp, fmi_version, m.model, version), m, fmi_version,
                             version, step, stop_time, n)
                folders.append(model_folder(out, fmi_version, m.model, version))
    return folders


def _write_model(folder: Path, m: CrossCheckModel, fmi_version: int, version: str,
                 step: float, stop_time: float, n: int) -> None:
    folder.mkdir(parents=True)
    shutil.copyfile(m.fmu, folder / f"{m.model}.fmu")
    time = step * np.arange(n + 1)
    ref = {k: np.asarray(v, float)[:n + 1] for k, v in m.reference.items()}
    (folder / f"{m.model}_ref.csv").write_text(csv_text(time, ref), encoding="utf-8")
    if m.inputs:
        t_in, held = _held(step, {k: np.asarray(v)[:n] for k, v in m.inputs.items()})
        (folder / f"{m.model}_in.csv").write_text(csv_text(t_in, held), encoding="utf-8")
    (folder / f"{m.model}_ref.opt").write_text(
        f"StepSize,{step!r}\nStartTime,0.0\nStopTime,{float(stop_time)!r}\nRelTol,1e-06\n",
        encoding="utf-8")
    (folder / "ReadMe.md").write_text(_readme(m, fmi_version, version, step, stop_time),
                                      encoding="utf-8")
    inputs = f"-i {m.model}_in.csv " if m.inputs else ""
    (folder / f"{m.model}_cc.sh").write_text(
        "#!/bin/sh\n# The rules' run of the FMI Compliance Checker on this FMU (fmuCheck).\n"
        f"fmuCheck.linux64 {inputs}-o {m.model}_cc.csv -e {m.model}_cc.log -l 3 -n 0 "
        f"-h {step!r} -s {float(stop_time)!r} {m.model}.fmu\n", encoding="utf-8")


def crosscheck_problems(out) -> list[str]:
    """``fmpy.cross_check``'s problems with the layout in ``out`` (empty: none).

    ``validate_vendor_repo.validate_repo`` visits FMI 1.0 and 2.0 folders;
    the FMI 3.0 model folders are checked with its ``validate_test_fmu``.

    Parameters
    ----------
    out : path
        The vendor folder (:func:`write_crosscheck`).

    Returns
    -------
    list of str
        The problems.
    """
    from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu

    count, _, problems = validate_repo(str(out))
    problems = list(problems)
    three = Path(out) / "fmus" / "3.0"
    folders = sorted(p.parent for p in three.rglob("*_ref.opt")) if three.is_dir() else []
    for folder in folders:
        problems += validate_test_fmu(str(folder))
    if count + len(folders) == 0:
        problems.append(f"{out}: no model folder found")
    return problems
