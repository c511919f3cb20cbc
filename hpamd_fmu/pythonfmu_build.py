"""The pythonfmu (FMI 2.0) step of an FMU build: the script and its resource into FMU files."""

from __future__ import annotations

import sys
import tempfile
import zipfile
from pathlib import Path

from .resource import RESOURCE_FILE

__all__ = ["pythonfmu_files", "script_fmu_files"]


def pythonfmu_files(script, resource: str, options: dict) -> dict[str, bytes]:
    """The files of the FMU pythonfmu builds from ``script`` and ``resource``.

    Parameters
    ----------
    script : tuple
        (module name, source, {module name: source} shipped beside it).
    resource : str
        The parameter file's text (:mod:`hpamd_fmu.resource`), shipped as a
        project file.
    options : dict
        Keyword arguments of pythonfmu's ``FmuBuilder.build_FMU``.

    Returns
    -------
    dict
        Name in the FMU -> bytes.
    """
    from pythonfmu import FmuBuilder

    def build(path: Path, project_files: list, folder: Path) -> Path:
        raw = folder / "raw.fmu"
        FmuBuilder.build_FMU(path, dest=raw, project_files=project_files, **options)
        return raw

    return script_fmu_files(script, resource, build)


def script_fmu_files(script, resource: str, build) -> dict[str, bytes]:
    """The files of the FMU that a pythonfmu-style builder makes of ``script``.

    The script, the modules shipped beside it and the parameter file are
    written to a temporary folder and given to ``build``.

    Parameters
    ----------
    script : tuple
        (module name, source, {module name: source} shipped beside it).
    resource : str
        The parameter file's text, shipped as a project file.
    build : callable
        ``build(script_path, project_files, folder)`` builds the FMU in
        ``folder`` and returns its path.

    Returns
    -------
    dict
        Name in the FMU -> bytes.
    """
    script_name, source, modules = script
    with tempfile.TemporaryDirectory(prefix="hpamd_fmu_build_") as tmp:
        tmp = Path(tmp)
        path = tmp / f"{script_name}.py"
        path.write_text(source, encoding="utf-8")
        (tmp / RESOURCE_FILE).write_text(resource, encoding="utf-8")
        project_files = [tmp / RESOURCE_FILE]
        for name, text in modules.items():
            (tmp / f"{name}.py").write_text(text, encoding="utf-8")
            project_files.append(tmp / f"{name}.py")
        saved_path = list(sys.path)
        try:
            raw = build(path, project_files, tmp)
        finally:
            # pythonfmu imports the script into this process and leaves its folder
            # on sys.path; undo both so that loading the FMU later imports the copy
            # inside the FMU.
            sys.path[:] = saved_path
            for name in (script_name, *modules):
                sys.modules.pop(name, None)
        with zipfile.ZipFile(raw) as z:
            return {item.filename: z.read(item.filename) for item in z.infolist()
                    if not item.is_dir()}
