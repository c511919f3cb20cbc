"""One FMU of any model, written as one archive (the controller, structure, ground motion).

The native kind ships the C sources and the compiled binaries
(:mod:`hpamd_fmu.native`); the python kind a pythonfmu script under a module
name that contains a hash of its content: pythonfmu imports every FMU's script
into the host's one Python process by module name, so two toolbox versions'
scripts must not share a name.  The GUID is a hash of the build inputs (model,
kind, parameter file, code): the same inputs give the same GUID.
"""

from __future__ import annotations

from pathlib import Path

from . import controller_law as _controller_law
from . import native
from .documentation import documentation_html
from .fmu_archive import build_description, content_hash, stable_guid, write_fmu_archive
from .model_description import check_registered_variables, model_description
from .model_description3 import model_description_fmi3
from .pythonfmu3_build import pythonfmu3_files, pythonfmu3_variable_problems
from .pythonfmu_build import pythonfmu_files
from .resource import RESOURCE_FILE, format_parameter_file
from .structure_resource import BuildError

__all__ = ["build_model_fmu", "controller_script"]


def build_model_fmu(model: str, kind: str, out: Path, starts: dict, resource_entries: dict,
                    step: float, python_script=None, python_options=None, platforms=None,
                    fmi_version: int = 2, interface=None,
                    stop_time: float | None = None) -> tuple[Path, tuple[str, ...]]:
    """Write one FMU of ``kind`` for FMI ``fmi_version``, completely or not at all.

    Parameters
    ----------
    model : str
        The model's name (``HPAMDController``, ``HPAMDStructure``, the ground motion's).
    kind : {"native", "python"}
        Native C binaries, or a pythonfmu (pythonfmu3 for FMI 3.0) script.
    out : pathlib.Path
        The FMU file to write.
    starts : dict of str -> value
        The start values of the model's parameters, by name.
    resource_entries : dict of str -> value
        The entries of the parameter file (:mod:`hpamd_fmu.resource`).
    step : float
        The DefaultExperiment's step size (s).
    python_script : tuple (str, str, dict of str -> str), optional
        Python kind: ``(module name, source, {module name: source} shipped beside
        it)`` (:func:`controller_script`).
    python_options : dict, optional
        Python kind: the capability flags given to pythonfmu.
    platforms : sequence of str, optional
        Native kind: the FMI binary folders (default every one).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`).
    stop_time : float, optional
        The DefaultExperiment's stop time (s).

    Returns
    -------
    path : pathlib.Path
        The FMU written.
    notes : tuple of str
        What the native build has to say (a platform's shipped binary used).

    Raises
    ------
    BuildError
        If the binaries cannot be compiled or pythonfmu registers other variables.
    """
    notes: tuple = ()
    body = format_parameter_file(model, resource_entries)
    if kind == "native":
        sources = native.c_sources(model, fmi_version)
        code = "".join(f"{k}\0{v}" for k, v in sorted(sources.items()))
    else:
        code = python_script[1]
    guid = stable_guid(model, kind, body, code, *(("fmi3",) if fmi_version == 3 else ()))
    resource = format_parameter_file(model, resource_entries, guid=guid)
    described = dict(guid=guid, starts=starts, step=step, interface=interface, stop_time=stop_time)
    files: dict[str, bytes] = {f"resources/{RESOURCE_FILE}": resource.encode(),
                               "documentation/index.html":
                                   documentation_html(model, kind, starts, step,
                                                  fmi_version, interface).encode()}
    if kind == "native":
        try:
            compiled = native.compile_binaries(model, platforms, fmi_version)
        except native.NativeBuildError as exc:
            raise BuildError(str(exc)) from None
        notes = compiled.notes
        c_files = [n for n in sources if n.endswith(".c")]
        for name, text in sources.items():
            files[f"sources/{name}"] = text.encode()
        files["sources/buildDescription.xml"] = build_description(model, c_files, fmi_version)
        for folder, path in compiled.binaries.items():
            files[f"binaries/{folder}/{path.name.split('.')[0]}{path.suffix}"] = (
                path.read_bytes())
        describe, extra = ((model_description_fmi3, {}) if fmi_version == 3 else
                           (model_description, {"source_files": c_files}))
        files["modelDescription.xml"] = describe(model, kind="native", **described, **extra)
    elif fmi_version == 3:
        raw = pythonfmu3_files(python_script, resource, python_options or {})
        files.update({k: v for k, v in raw.items() if k != "modelDescription.xml"})
        problems = pythonfmu3_variable_problems(model, raw["modelDescription.xml"], interface)
        if problems:
            raise BuildError("; ".join(problems))
        files["modelDescription.xml"] = model_description_fmi3(model, kind="python", **described)
    else:
        raw = pythonfmu_files(python_script, resource, python_options or {})
        files.update({k: v for k, v in raw.items() if k != "modelDescription.xml"})
        check_registered_variables(model, raw["modelDescription.xml"], interface)
        files["modelDescription.xml"] = model_description(model, kind="python", **described)
    return write_fmu_archive(out, files), notes




#: The controller scripts' line naming the law's file, rewritten for the FMU.
_LAW_FILE_LINE = 'LAW_FILE = "controller_law.py"\n'


def controller_script(prefix: str, script_file: str) -> tuple[str, str, dict[str, str]]:
    """A pythonfmu controller script and its law, each under a content-hashed name.

    The law (:mod:`hpamd_fmu.controller_law`) gets a content-hashed name like
    the script (see the module docstring); the script loads it from its folder.

    Parameters
    ----------
    prefix : str
        The script's module name before its hash (``hpamd_controller``).
    script_file : str or pathlib.Path
        The script's source file.

    Returns
    -------
    tuple (str, str, dict of str -> str)
        ``(module name, source, {module name: source} shipped beside it)``.

    Raises
    ------
    BuildError
        If the script has not exactly one line naming the law's file to rewrite.
    """
    law = Path(_controller_law.__file__).read_text(encoding="utf-8")
    law_name = f"hpamd_controller_law_{content_hash(law)}"
    source = Path(script_file).read_text(encoding="utf-8")
    if source.count(_LAW_FILE_LINE) != 1:
        raise BuildError(f"{script_file}: expected one line {_LAW_FILE_LINE.strip()!r} "
                         "to rewrite")
    source = source.replace(_LAW_FILE_LINE, f'LAW_FILE = "{law_name}.py"\n')
    return f"{prefix}_{content_hash(source)}", source, {law_name: law}
