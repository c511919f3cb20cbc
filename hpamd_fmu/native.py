"""Compile the native FMUs' C code for every platform, with a cache.

The C binary of a model does not depend on the design (parameters come from
``resources/hpamd_parameters.txt``), so it is compiled once per source text
and target and kept in a cache folder owned by the toolbox
(:func:`cache_dir`): tests and repeated builds reuse it.

The compiler is the ``ziglang`` package from PyPI (``pip install
'hpamd[native]'``), which cross-compiles C for every FMI platform here with
a glibc 2.17 baseline on Linux; without it, the system ``cc`` builds the
host platform's binary only, and the build says so.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import shutil
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["PLATFORMS", "PLATFORMS_FMI3", "FMI_VERSIONS", "platforms_of", "model_files",
           "CompiledBinaries", "compile_binaries", "cache_dir", "c_sources",
           "fmi_headers", "model_header", "NativeBuildError", "zig_available", "host_platform",
           "universal_mach_o"]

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

#: FMI versions this module compiles for: (API layer, headers).  The API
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
    "darwin64": (("x86_64-macos", "aarch64-macos"), ".dylib"),
}

#: FMI 3.0 platform tuples -> (zig targets, file suffix): one architecture
#: per folder, so no universal Mach-O.
PLATFORMS_FMI3 = {
    "x86_64-linux": (("x86_64-linux-gnu.2.17",), ".so"),
    "aarch64-linux": (("aarch64-linux-gnu.2.17",), ".so"),
    "x86_64-windows": (("x86_64-windows-gnu",), ".dll"),
    "x86_64-darwin": (("x86_64-macos",), ".dylib"),
    "aarch64-darwin": (("aarch64-macos",), ".dylib"),
}


def platforms_of(fmi_version: int = 2) -> dict:
    """The binary folders of FMI ``fmi_version`` (2 or 3) this module builds."""
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    return PLATFORMS if fmi_version == 2 else PLATFORMS_FMI3

_CFLAGS = ("-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-Wall",
           "-Wextra", "-Werror")


class NativeBuildError(RuntimeError):
    """The C code could not be compiled (the compiler's message included)."""


@dataclass(frozen=True)
class CompiledBinaries:
    """Paths of compiled binaries by FMI platform folder, and notes for the user."""

    binaries: dict
    compiler: str
    notes: tuple = ()


def cache_dir() -> Path:
    """The toolbox's cache of compiled binaries.

    ``$HPAMD_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/hpamd`` or
    ``~/.cache/hpamd``; binaries live under ``native/``.
    """
    env = os.environ.get("HPAMD_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hpamd"


def zig_available() -> bool:
    """True if the ``ziglang`` package is installed."""
    return importlib.util.find_spec("ziglang") is not None


def fmi_headers(fmi_version: int = 2) -> dict[str, str]:
    """The FMI 2.0 (or 3.0) headers shipped with fmpy: name -> text."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    return {name: (folder / name).read_text(encoding="utf-8")
            for name in FMI_VERSIONS[fmi_version][1]}


def model_files(model: str, fmi_version: int = 2) -> tuple[str, ...]:
    """The C files of ``model`` for FMI ``fmi_version``: core, then API layer."""
    if model not in _MODEL_FILES:
        raise ValueError(f"model must be one of {', '.join(_MODEL_FILES)}, got {model!r}")
    platforms_of(fmi_version)
    return _MODEL_FILES[model][:-1] + (FMI_VERSIONS[fmi_version][0],)


def model_header(model: str, fmi_version: int = 2) -> str:
    """``hpamd_model.h``: which model's core the FMI layer serves.

    The same for every build (and FMI version): dimensions, and so the value
    reference of FMI 3.0's ``time``, come from the resource file.
    """
    del fmi_version
    declare = ("" if model in _CORE_DECLARED
               else f"extern const hpamd_model_ops {_OPS[model]};\n")
    return (f"/* Written by hpamd fmu build: the model of this FMU. */\n"
            f"{declare}#define HPAMD_MODEL_OPS {_OPS[model]}\n")


def c_sources(model: str, fmi_version: int = 2) -> dict[str, str]:
    """Every file a compiler needs for ``model``: name -> text (``.c`` first)."""
    files = {name: (C_DIR / name).read_text(encoding="utf-8")
             for name in model_files(model, fmi_version)}
    files.update({name: (C_DIR / name).read_text(encoding="utf-8") for name in _HEADERS})
    files["hpamd_model.h"] = model_header(model, fmi_version)
    files.update(fmi_headers(fmi_version))
    return files


def _compiler_command(zig_target: str | None) -> list[str]:
    if zig_target is None:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise NativeBuildError("no C compiler: install the ziglang package "
                                   "(pip install '.[native]' from the repository) or a system cc")
        return [cc, "-fPIC"]
    return [sys.executable, "-m", "ziglang", "cc", "-target", zig_target]


def host_platform(fmi_version: int = 2) -> str | None:
    """The FMI binary folder of this machine (None if this module builds none for it)."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux64" if fmi_version == 2 else "x86_64-linux"
    if sys.platform.startswith("linux") and machine in ("aarch64", "arm64"):
        return "aarch64-linux"
    return None


def _compile_one(model: str, files: dict, zig_target: str | None, out: Path) -> None:
    with tempfile.TemporaryDirectory(prefix="hpamd_cc_") as tmp:
        tmp = Path(tmp)
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        sources = [str(tmp / n) for n in files if n.endswith(".c")]
        target = zig_target or ""
        libm = [] if "windows" in target else ["-lm"]
        cmd = (_compiler_command(zig_target) + list(_CFLAGS) + [f"-I{tmp}"] + sources
               + ["-o", str(tmp / "out.bin")] + libm)
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            raise NativeBuildError(f"compiling {model} for {zig_target or 'the host'} failed: "
                                   + (run.stderr.strip() or run.stdout.strip())[-2000:])
        out.parent.mkdir(parents=True, exist_ok=True)
        partial = out.with_name(out.name + f".{os.getpid()}.tmp")
        shutil.copyfile(tmp / "out.bin", partial)
        os.replace(partial, out)


def universal_mach_o(thin: list[bytes]) -> bytes:
    """A universal ("fat") Mach-O of thin 64-bit Mach-O images.

    Written by hand: ``lipo`` is not available off macOS, and the format is
    a big-endian header of (cputype, cpusubtype, offset, size, align) per
    image, each image aligned to 2^14 bytes.
    """
    align = 14
    header = struct.pack(">II", 0xCAFEBABE, len(thin))
    offset = 1 << align
    entries, body = [], b""
    for image in thin:
        magic, cputype, subtype = struct.unpack("<III", image[:12])
        if magic != 0xFEEDFACF:
            raise NativeBuildError("not a 64-bit Mach-O image")
        entries.append(struct.pack(">iiIII", cputype, subtype, offset, len(image), align))
        pad = (-(offset + len(image))) % (1 << align)
        body += image + b"\0" * pad
        offset += len(image) + pad
    head = header + b"".join(entries)
    return head + b"\0" * ((1 << align) - len(head)) + body


def compile_binaries(model: str, platforms=None, fmi_version: int = 2) -> CompiledBinaries:
    """Binaries of ``model`` for ``platforms`` (FMI folder names; default: all).

    With ``ziglang`` installed every platform of :data:`PLATFORMS` (FMI 3.0:
    :data:`PLATFORMS_FMI3`) is built (once: cached); without it, the host
    platform only, with the system cc.
    """
    files = c_sources(model, fmi_version)
    table = platforms_of(fmi_version)
    notes = []
    if zig_available():
        wanted = list(table) if platforms is None else list(platforms)
        compiler = "zig"
    else:
        host = host_platform(fmi_version)
        if host is None:
            raise NativeBuildError("the ziglang package is not installed and this host "
                                   "platform has no FMI 2.0 binary folder here: "
                                   "pip install '.[native]' from the repository")
        wanted = [host] if platforms is None else [p for p in platforms if p == host]
        compiler = shutil.which("cc") or "cc"
        notes.append(f"the ziglang package is not installed: built the {host} binary only, "
                     f"with the system C compiler {compiler} (no glibc 2.17 baseline); "
                     "pip install '.[native]' from the repository for every platform")
    unknown = [p for p in wanted if p not in table]
    if unknown:
        raise ValueError(f"unknown platform(s) {', '.join(unknown)}; choose from "
                         f"{', '.join(table)}")
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    digest.update(" ".join(_CFLAGS).encode())
    key = digest.hexdigest()[:16]
    out = {}
    for folder in wanted:
        targets, suffix = table[folder]
        path = cache_dir() / "native" / key / folder / f"{model}{suffix}"
        if compiler != "zig":
            path = path.with_name(f"{model}.cc{suffix}")
        if not path.is_file():
            if compiler == "zig":
                images = []
                for target in targets:
                    thin = path.with_name(f"{model}.{target}{suffix}")
                    if not thin.is_file():
                        _compile_one(model, files, target, thin)
                    images.append(thin)
                if len(images) == 1:
                    shutil.copyfile(images[0], path)
                else:
                    path.write_bytes(universal_mach_o([p.read_bytes() for p in images]))
            else:
                _compile_one(model, files, None, path)
        out[folder] = path
    return CompiledBinaries(binaries=out, compiler=compiler, notes=tuple(notes))
