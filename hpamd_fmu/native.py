"""The native FMUs' binaries: shipped with the package, or compiled for every platform.

The C binary of a model does not depend on the design (parameters come from
``resources/hpamd_parameters.txt``), so the binaries of the sources in
``hpamd_fmu/c`` for every platform are shipped with the package
(``hpamd_fmu/binaries/``, written by ``make native``, i.e. ``python -m
hpamd_fmu.native ship``): a build needs no compiler and takes seconds.
``binaries/SOURCES.json`` records the hash of the sources and flags each was
built from; when the sources differ (a developer's change), the binaries are
compiled, once per source text and target, into a cache folder owned by the
toolbox (:func:`cache_dir`), one progress line per platform.  The sources
and platforms are :mod:`hpamd_fmu.native_sources`'.

The compiler is the ``ziglang`` package from PyPI (``pip install
'hpamd[native]'``), which cross-compiles C for every FMI platform here with
a glibc 2.17 baseline on Linux, macOS 10.13 (x86_64) and 11.0 (arm64); without
it, the system ``cc`` builds the host platform's binary only, and the build
says so.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .native_sources import (
    C_DIR,
    FMI_VERSIONS,
    MODELS,
    PLATFORMS,
    PLATFORMS_FMI3,
    c_sources,
    fmi_headers,
    host_platform,
    model_files,
    model_header,
    platforms_of,
)

__all__ = ["PLATFORMS", "PLATFORMS_FMI3", "FMI_VERSIONS", "platforms_of", "model_files",
           "CompiledBinaries", "compile_binaries", "cache_dir", "c_sources",
           "fmi_headers", "model_header", "NativeBuildError", "zig_available", "host_platform",
           "universal_mach_o", "SHIPPED_DIR", "source_key", "shipped_binary", "ship",
           "check_shipped", "C_DIR", "MODELS"]

#: The binaries shipped with the package (``make native``).
SHIPPED_DIR = Path(__file__).with_name("binaries")
_MANIFEST = "SOURCES.json"

_CFLAGS = ("-std=c99", "-O2", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-Wall",
           "-Wextra", "-Werror")
#: zig only: strip the symbols nothing loads (the exported FMI functions stay).
_ZIG_FLAGS = ("-s",)


class NativeBuildError(RuntimeError):
    """The C code could not be compiled (the compiler's message included)."""


@dataclass(frozen=True)
class CompiledBinaries:
    """Paths of compiled binaries by FMI platform folder, and notes for the user.

    Attributes
    ----------
    binaries : dict of str -> pathlib.Path
        FMI binary folder -> the binary (shipped, cached or just compiled).
    compiler : str
        ``"shipped"``, ``"zig"`` or the system C compiler's path.
    notes : tuple of str
        What the user should know (only the host's binary built, and why).
    """

    binaries: dict
    compiler: str
    notes: tuple = ()


def cache_dir() -> Path:
    """The toolbox's cache of compiled binaries.

    ``$HPAMD_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/hpamd`` or
    ``~/.cache/hpamd``; binaries live under ``native/``.

    Returns
    -------
    pathlib.Path
    """
    env = os.environ.get("HPAMD_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hpamd"


def zig_available() -> bool:
    """Whether the ``ziglang`` package is installed.

    Returns
    -------
    bool
    """
    return importlib.util.find_spec("ziglang") is not None


def _compiler_command(zig_target: str | None) -> list[str]:
    if zig_target is None:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise NativeBuildError("no C compiler: install the ziglang package "
                                   "(pip install '.[native]' from the repository) or a system cc")
        return [cc, "-fPIC"]
    return [sys.executable, "-m", "ziglang", "cc", "-target", zig_target]


def _link_flags(model: str, zig_target: str | None) -> list[str]:
    target = zig_target or ""
    flags = [] if "windows" in target else ["-lm"]
    if "macos" in target:  # the install name a loader records: the model identifier's
        flags.append(f"-Wl,-install_name,{model}.dylib")
    return flags


def _compile_one(model: str, files: dict, zig_target: str | None, out: Path) -> None:
    with tempfile.TemporaryDirectory(prefix="hpamd_cc_") as tmp:
        tmp = Path(tmp)
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        # Relative names, run in the folder: no temporary path ends up in a binary.
        sources = [n for n in files if n.endswith(".c")]
        extra = list(_ZIG_FLAGS) if zig_target else []
        cmd = (_compiler_command(zig_target) + list(_CFLAGS) + extra + ["-I."] + sources
               + ["-o", "out.bin"] + _link_flags(model, zig_target))
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp)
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

    Parameters
    ----------
    thin : list of bytes
        The thin images (x86_64, arm64).

    Returns
    -------
    bytes

    Raises
    ------
    NativeBuildError
        If an image is not a 64-bit Mach-O.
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


def source_key(model: str, fmi_version: int = 2) -> str:
    """The hash of everything a binary of ``model`` is built from (sources and flags).

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.

    Returns
    -------
    str
        16 hexadecimal digits (the key of ``SOURCES.json`` and of the cache).
    """
    files = c_sources(model, fmi_version)
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    digest.update(" ".join(_CFLAGS + _ZIG_FLAGS).encode())
    digest.update(repr(sorted(platforms_of(fmi_version).items())).encode())
    return digest.hexdigest()[:16]


def _manifest(folder: Path) -> dict:
    try:
        return json.loads((folder / _MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def shipped_binary(model: str, folder: str, fmi_version: int = 2,
                   shipped: Path | None = None) -> Path | None:
    """The shipped binary of ``model`` for the FMI binary ``folder``.

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    folder : str
        An FMI binary folder of :func:`platforms_of` ``(fmi_version)``.
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.
    shipped : pathlib.Path, optional
        The folder of shipped binaries (default :data:`SHIPPED_DIR`).

    Returns
    -------
    pathlib.Path or None
        None unless it was built from the current sources (:func:`source_key`).
    """
    shipped = SHIPPED_DIR if shipped is None else Path(shipped)
    key = _manifest(shipped).get("sources", {}).get(f"{model}/fmi{fmi_version}")
    if key != source_key(model, fmi_version):
        return None
    path = shipped / f"fmi{fmi_version}" / folder / f"{model}{platforms_of(fmi_version)[folder][1]}"
    return path if path.is_file() else None


def _say(line: str) -> None:
    print(f"hpamd: {line}", file=sys.stderr, flush=True)


def compile_binaries(model: str, platforms=None, fmi_version: int = 2,
                     progress=_say) -> CompiledBinaries:
    """Binaries of ``model`` for ``platforms`` (FMI folder names; default: all).

    The shipped ones (:func:`shipped_binary`) when they are those of the current
    sources; otherwise compiled, with ``ziglang`` for every platform of
    :data:`PLATFORMS` (FMI 3.0: :data:`PLATFORMS_FMI3`; once: cached), without
    it for the host platform only, with the system cc.

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    platforms : sequence of str, optional
        FMI binary folders (default every one of the version's).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.
    progress : callable
        Called with one line per platform compiled (default: printed on stderr).

    Returns
    -------
    CompiledBinaries

    Raises
    ------
    ValueError
        An unknown platform.
    NativeBuildError
        No compiler for the sources, or a compilation that failed.
    """
    table = platforms_of(fmi_version)
    wanted = list(table) if platforms is None else list(platforms)
    unknown = [p for p in wanted if p not in table]
    if unknown:
        raise ValueError(f"unknown platform(s) {', '.join(unknown)}; choose from "
                         f"{', '.join(table)}")
    out = {p: shipped_binary(model, p, fmi_version) for p in wanted}
    if all(out.values()):
        return CompiledBinaries(binaries=out, compiler="shipped")
    files = c_sources(model, fmi_version)
    notes = []
    if zig_available():
        compiler = "zig"
    else:
        host = host_platform(fmi_version)
        if host is None:
            raise NativeBuildError("the ziglang package is not installed and this host "
                                   "platform has no FMI 2.0 binary folder here: "
                                   "pip install '.[native]' from the repository")
        wanted = [p for p in wanted if out[p] or p == host]
        compiler = shutil.which("cc") or "cc"
        notes.append(f"the ziglang package is not installed and the shipped binaries are not "
                     f"those of these sources: built the {host} binary only, with the system C "
                     f"compiler {compiler} (no glibc 2.17 baseline); pip install '.[native]' "
                     "from the repository for every platform")
    key = source_key(model, fmi_version)
    result = {}
    for folder in wanted:
        if out.get(folder):
            result[folder] = out[folder]
            continue
        targets, suffix = table[folder]
        path = cache_dir() / "native" / key / folder / f"{model}{suffix}"
        if compiler != "zig":
            path = path.with_name(f"{model}.cc{suffix}")
        if not path.is_file():
            progress(f"compiling {model} (FMI {fmi_version}.0) for {folder} with "
                     f"{'zig, ' + ' + '.join(targets) if compiler == 'zig' else compiler}: "
                     "the first build of these sources takes up to a minute per platform")
            if compiler == "zig":
                _zig_binary(model, files, targets, path, reuse=True)
            else:
                _compile_one(model, files, None, path)
        result[folder] = path
    return CompiledBinaries(binaries=result, compiler=compiler, notes=tuple(notes))


def ship(out: Path = SHIPPED_DIR, progress=_say, platforms: dict | None = None) -> dict:
    """Compile every model, FMI version and platform with zig into ``out`` (the
    package's ``binaries/`` by default) and write its ``SOURCES.json``.

    The binaries are compiled in a cache of their own (removed after), never
    taken from the user's cache.

    Parameters
    ----------
    out : Path
        The folder written: ``fmi<version>/<platform folder>/<model><suffix>``
        and ``SOURCES.json``.
    progress : callable
        Called with one line per binary compiled.
    platforms : dict, optional
        FMI version -> the platform folders to compile (default: every
        platform of every version).

    Returns
    -------
    dict
        The manifest written to ``SOURCES.json``.
    """
    if not zig_available():
        raise NativeBuildError("shipping the binaries needs the ziglang package: "
                               "pip install '.[native]' from the repository")
    out = Path(out)
    manifest = {"compiler": f"ziglang {_zig_version()}", "flags": list(_CFLAGS + _ZIG_FLAGS),
                "sources": {}}
    old_cache = os.environ.get("HPAMD_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="hpamd_ship_") as cache:
        os.environ["HPAMD_CACHE_DIR"] = cache
        try:
            for version in FMI_VERSIONS:
                for model in MODELS:
                    wanted = None if platforms is None else platforms.get(version, ())
                    built = _compile_fresh(model, version, progress, wanted)
                    for folder, path in built.items():
                        dest = out / f"fmi{version}" / folder / path.name
                        dest.parent.mkdir(parents=True, exist_ok=True)
                        shutil.copyfile(path, dest)
                    manifest["sources"][f"{model}/fmi{version}"] = source_key(model, version)
        finally:
            if old_cache is None:
                os.environ.pop("HPAMD_CACHE_DIR", None)
            else:
                os.environ["HPAMD_CACHE_DIR"] = old_cache
    (out / _MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n",
                                 encoding="utf-8")
    return manifest


def check_shipped(progress=_say, platforms: dict | None = None) -> list[str]:
    """Rebuild the shipped binaries with zig and compare them byte for byte.

    Parameters
    ----------
    progress : callable
        Called with one line per binary compiled.
    platforms : dict, optional
        FMI version -> the platform folders to rebuild (default: all of them,
        as ``make native-check``).

    Returns
    -------
    list of str
        The problems found: a manifest that differs, a binary missing on
        either side or different bytes (empty when the rebuild equals the
        shipped binaries).
    """
    problems = []
    with tempfile.TemporaryDirectory(prefix="hpamd_check_") as tmp:
        rebuilt_dir = Path(tmp)
        manifest = ship(rebuilt_dir, progress, platforms)
        shipped = json.loads((SHIPPED_DIR / _MANIFEST).read_text(encoding="utf-8"))
        if manifest["sources"] != shipped["sources"]:
            problems.append("SOURCES.json: the shipped sources differ from hpamd_fmu/c "
                            "(run make native)")
        for version in FMI_VERSIONS:
            wanted = platforms_of(version) if platforms is None else platforms.get(version, ())
            for model in MODELS:
                for folder in wanted:
                    name = f"{model}{platforms_of(version)[folder][1]}"
                    rel = Path(f"fmi{version}") / folder / name
                    ours, theirs = rebuilt_dir / rel, SHIPPED_DIR / rel
                    if not theirs.is_file():
                        problems.append(f"{rel}: not shipped")
                    elif ours.read_bytes() != theirs.read_bytes():
                        problems.append(f"{rel}: the rebuilt binary differs from the shipped one")
    return problems


def _compile_fresh(model: str, fmi_version: int, progress, wanted=None) -> dict:
    """The platforms ``wanted`` (default: all) of ``model`` compiled with zig (not
    the shipped binaries)."""
    files = c_sources(model, fmi_version)
    key = source_key(model, fmi_version)
    result = {}
    for folder, (targets, suffix) in platforms_of(fmi_version).items():
        if wanted is not None and folder not in wanted:
            continue
        path = cache_dir() / "native" / key / folder / f"{model}{suffix}"
        progress(f"compiling {model} (FMI {fmi_version}.0) for {folder} with zig, "
                 f"{' + '.join(targets)}")
        _zig_binary(model, files, targets, path, reuse=False)
        result[folder] = path
    return result


def _zig_binary(model: str, files: dict, targets, path: Path, reuse: bool) -> None:
    """``path``: the binary of ``targets`` (one, or the slices of a universal Mach-O),
    each compiled beside it (or, with ``reuse``, taken if already there)."""
    images = []
    for target in targets:
        thin = path.with_name(f"{model}.{target}{path.suffix}")
        if not (reuse and thin.is_file()):
            _compile_one(model, files, target, thin)
        images.append(thin)
    if len(images) == 1:
        shutil.copyfile(images[0], path)
    else:
        path.write_bytes(universal_mach_o([p.read_bytes() for p in images]))


def _zig_version() -> str:
    run = subprocess.run(_compiler_command("x86_64-linux-gnu")[:3] + ["version"],
                         capture_output=True, text=True, timeout=120)
    return run.stdout.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hpamd_fmu.native",
                                     description="Compile the native FMUs' binaries.")
    parser.add_argument("command", choices=["ship", "check"],
                        help="ship: every platform into hpamd_fmu/binaries (make native); "
                             "check: rebuild every platform and compare with the shipped "
                             "bytes (make native-check)")
    parser.add_argument("--out", default=str(SHIPPED_DIR),
                        help="ship: the folder (default: the package's)")
    args = parser.parse_args(argv)
    if args.command == "check":
        problems = check_shipped()
        for problem in problems:
            print(problem)
        print("the shipped binaries are those of the sources" if not problems
              else f"{len(problems)} problem(s)")
        return 1 if problems else 0
    manifest = ship(Path(args.out))
    print(f"wrote {len(manifest['sources'])} model builds into {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
