"""The C sources of each native FMU and the platforms they are compiled for.

Every model (controller, structure, ground motion) is the one C core of
``hpamd_fmu/c`` with its model's file and a thin FMI 2.0 or 3.0 layer;
:func:`c_sources` gives everything a compiler needs (the FMI headers are
fmpy's), and :data:`PLATFORMS` / :data:`PLATFORMS_FMI3` the binary folders
and the zig targets of each (:mod:`hpamd_fmu.native` compiles them).
"""

from __future__ import annotations

import platform
import sys
from pathlib import Path

__all__ = ["C_DIR", "MODELS", "FMI_VERSIONS", "PLATFORMS", "PLATFORMS_FMI3", "platforms_of",
           "fmi_headers", "model_files", "model_header", "c_sources", "host_platform"]

#: The C sources of every model (the core, the models, the FMI layers).
C_DIR = Path(__file__).with_name("c")

#: Core and API files of each model (the order of SourceFiles).
_SHARED_FILES = ("hpamd_common.c", "hpamd_variables.c", "hpamd_instance.c")
_MODEL_FILES = {
    "HPAMDController": _SHARED_FILES + ("hpamd_controller.c", "fmi2_api.c"),
    "HPAMDStructure": _SHARED_FILES + ("hpamd_structure.c", "fmi2_api.c"),
    "HPAMDGroundMotion": _SHARED_FILES + ("hpamd_ground_motion.c", "fmi2_api.c"),
}
_OPS = {"HPAMDController": "hpamd_controller_ops", "HPAMDStructure": "hpamd_structure_ops",
        "HPAMDGroundMotion": "hpamd_ground_motion_ops"}
#: Models whose ops hpamd_core.h declares; the model header declares the others'.
_CORE_DECLARED = ("HPAMDController", "HPAMDStructure")
_HEADERS = ("hpamd_core.h", "hpamd_instance.h", "hpamd_variables.h")
_FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")

#: FMI versions the native build compiles for: (API layer, headers).  The API
#: layer replaces ``fmi2_api.c`` in :data:`_MODEL_FILES`; the core is the same.
FMI_VERSIONS = {2: ("fmi2_api.c", _FMI2_HEADERS), 3: ("fmi3_api.c", _FMI3_HEADERS)}

#: FMI 2.0 binary folder -> (zig targets, file suffix).  FMI 2.0 names no
#: folder for 64-bit ARM Linux; ``aarch64-linux`` is FMI 3.0's (and the one
#: tools use for FMI 2.0 too).  ``darwin64`` holds one universal Mach-O
#: (x86_64 and arm64), since FMI 2.0 has a single macOS folder.
PLATFORMS = {
    "linux64": (("x86_64-linux-gnu.2.17",), ".so"),
    "aarch64-linux": (("aarch64-linux-gnu.2.17",), ".so"),
    "win64": (("x86_64-windows-gnu",), ".dll"),
    "darwin64": (("x86_64-macos.10.13", "aarch64-macos.11.0"), ".dylib"),
}

#: FMI 3.0 platform tuples -> (zig targets, file suffix): one architecture
#: per folder, so no universal Mach-O.
PLATFORMS_FMI3 = {
    "x86_64-linux": (("x86_64-linux-gnu.2.17",), ".so"),
    "aarch64-linux": (("aarch64-linux-gnu.2.17",), ".so"),
    "x86_64-windows": (("x86_64-windows-gnu",), ".dll"),
    "x86_64-darwin": (("x86_64-macos.10.13",), ".dylib"),
    "aarch64-darwin": (("aarch64-macos.11.0",), ".dylib"),
}


def platforms_of(fmi_version: int = 2) -> dict:
    """The binary folders of FMI ``fmi_version`` (2 or 3) the native build compiles for.

    Parameters
    ----------
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.

    Returns
    -------
    dict of str -> (tuple of str, str)
        :data:`PLATFORMS` or :data:`PLATFORMS_FMI3`: folder -> (zig targets, suffix).

    Raises
    ------
    ValueError
        If ``fmi_version`` is neither 2 nor 3.
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    return PLATFORMS if fmi_version == 2 else PLATFORMS_FMI3


def host_platform(fmi_version: int = 2) -> str | None:
    """The FMI binary folder of this machine.

    Parameters
    ----------
    fmi_version : {2, 3}
        FMI 2.0 or 3.0 (their folder names differ).

    Returns
    -------
    str or None
        None if the native build has no folder for this machine.
    """
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux64" if fmi_version == 2 else "x86_64-linux"
    if sys.platform.startswith("linux") and machine in ("aarch64", "arm64"):
        return "aarch64-linux"
    return None


def fmi_headers(fmi_version: int = 2) -> dict[str, str]:
    """The FMI 2.0 (or 3.0) headers shipped with fmpy.

    Parameters
    ----------
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.

    Returns
    -------
    dict of str -> str
        File name -> text.
    """
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    return {name: (folder / name).read_text(encoding="utf-8")
            for name in FMI_VERSIONS[fmi_version][1]}


def model_files(model: str, fmi_version: int = 2) -> tuple[str, ...]:
    """The C files of ``model`` for FMI ``fmi_version``: core, then API layer.

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.

    Returns
    -------
    tuple of str
        File names in ``hpamd_fmu/c``, in the order of the FMU's SourceFiles.

    Raises
    ------
    ValueError
        If ``model`` or ``fmi_version`` is unknown.
    """
    if model not in _MODEL_FILES:
        raise ValueError(f"model must be one of {', '.join(_MODEL_FILES)}, got {model!r}")
    platforms_of(fmi_version)
    return _MODEL_FILES[model][:-1] + (FMI_VERSIONS[fmi_version][0],)


def model_header(model: str, fmi_version: int = 2) -> str:
    """``hpamd_model.h``: which model's core the FMI layer serves.

    The same for every build (and FMI version): dimensions, and so the value
    reference of FMI 3.0's ``time``, come from the resource file.

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    fmi_version : {2, 3}
        FMI 2.0 or 3.0 (the header is the same for both).

    Returns
    -------
    str
        The header's text.
    """
    del fmi_version
    declare = ("" if model in _CORE_DECLARED
               else f"extern const hpamd_model_ops {_OPS[model]};\n")
    return (f"/* Written by hpamd fmu build: the model of this FMU. */\n"
            f"{declare}#define HPAMD_MODEL_OPS {_OPS[model]}\n")


def c_sources(model: str, fmi_version: int = 2) -> dict[str, str]:
    """Every file a compiler needs for ``model``: name -> text (``.c`` first).

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.

    Returns
    -------
    dict of str -> str
        The C files, the core's headers, ``hpamd_model.h`` and the FMI headers.
    """
    files = {name: (C_DIR / name).read_text(encoding="utf-8")
             for name in model_files(model, fmi_version)}
    files.update({name: (C_DIR / name).read_text(encoding="utf-8") for name in _HEADERS})
    files["hpamd_model.h"] = model_header(model, fmi_version)
    files.update(fmi_headers(fmi_version))
    return files


#: The models with native binaries.
MODELS = tuple(_MODEL_FILES)
