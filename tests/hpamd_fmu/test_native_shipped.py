"""The binaries shipped with the package: those of the sources, byte for byte; a build
takes them and compiles nothing; macOS slices with their deployment targets and names."""

from __future__ import annotations

import json
import shutil
import struct
import zipfile

import pytest
from fmu_support import design

from hpamd_fmu import native
from hpamd_fmu.build import build_fmus

needs_zig = pytest.mark.skipif(not native.zig_available(),
                               reason="the ziglang package (pip install '.[native]') rebuilds "
                                      "them")


def _manifest():
    return json.loads((native.SHIPPED_DIR / "SOURCES.json").read_text(encoding="utf-8"))


def test_every_shipped_binary_is_of_the_current_sources():
    """Stale binaries (sources changed, `make native` not run) are found here."""
    manifest = _manifest()
    for version in native.FMI_VERSIONS:
        for model in native.MODELS:
            assert manifest["sources"][f"{model}/fmi{version}"] == native.source_key(
                model, version), f"{model} FMI {version}: run make native"
            for folder in native.platforms_of(version):
                assert native.shipped_binary(model, folder, version) is not None


@needs_zig
def test_rebuilt_host_binaries_equal_the_shipped_ones_byte_for_byte():
    """zig is byte-reproducible here (relative source names, stripped): the host
    platform's binaries of every model, rebuilt from hpamd_fmu/c, equal the shipped
    ones.  `make native-check` rebuilds every platform the same way."""
    if native.host_platform() != "linux64":
        pytest.skip("rebuilds the linux64 binaries")
    lines = []
    host = {2: ["linux64"], 3: ["x86_64-linux"]}
    assert native.check_shipped(progress=lines.append, platforms=host) == []
    assert len(lines) == 2 * len(native.MODELS)
    assert all(line.startswith("compiling ") for line in lines)


@needs_zig
def test_a_changed_binary_is_reported(tmp_path, monkeypatch):
    """The check can fail: a shipped binary with one byte changed is named."""
    if native.host_platform() != "linux64":
        pytest.skip("rebuilds the linux64 binary")
    fake = tmp_path / "binaries"
    shutil.copytree(native.SHIPPED_DIR, fake)
    target = fake / "fmi2" / "linux64" / "HPAMDController.so"
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    monkeypatch.setattr(native, "SHIPPED_DIR", fake)
    problems = native.check_shipped(progress=lambda line: None, platforms={2: ["linux64"]})
    assert problems == ["fmi2/linux64/HPAMDController.so: the rebuilt binary differs from the "
                        "shipped one"]


def test_a_build_takes_the_shipped_binaries_and_compiles_nothing(tmp_path, monkeypatch):
    def no_compiler(*args, **kwargs):
        raise AssertionError("a compiler was run")

    monkeypatch.setattr(native, "_compile_one", no_compiler)
    monkeypatch.setattr(native, "zig_available", lambda: False)
    monkeypatch.setenv("HPAMD_CACHE_DIR", str(tmp_path / "empty-cache"))
    for version, table in ((2, native.PLATFORMS), (3, native.PLATFORMS_FMI3)):
        built = build_fmus(design(), tmp_path / f"fmi{version}", fmi_version=version)
        assert not built.notes
        for fmu, model in ((built.controller, "HPAMDController"),
                           (built.structure, "HPAMDStructure")):
            with zipfile.ZipFile(fmu) as z:
                for folder, (_, suffix) in table.items():
                    data = z.read(f"binaries/{folder}/{model}{suffix}")
                    assert data == native.shipped_binary(model, folder, version).read_bytes()
    assert not (tmp_path / "empty-cache").exists()


def test_a_compile_says_so_once_per_platform(tmp_path, monkeypatch):
    if native.host_platform() != "linux64":
        pytest.skip("compiles the linux64 binary")
    monkeypatch.setattr(native, "shipped_binary", lambda *args, **kw: None)
    monkeypatch.setenv("HPAMD_CACHE_DIR", str(tmp_path / "cache"))
    lines = []
    native.compile_binaries("HPAMDController", ["linux64"], progress=lines.append)
    assert len(lines) == 1 and "HPAMDController (FMI 2.0) for linux64" in lines[0]
    native.compile_binaries("HPAMDController", ["linux64"], progress=lines.append)
    assert len(lines) == 1  # cached: nothing to say


# --- macOS: every slice's load commands -----------------------------------------
_CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}
_MIN = {"x86_64": (10, 13), "arm64": (11, 0)}


def _slices(data: bytes):
    """Thin Mach-O images of a universal or thin file (read here by hand, independently
    of hpamd_fmu.native's writer)."""
    if struct.unpack(">I", data[:4])[0] == 0xCAFEBABE:
        n = struct.unpack(">I", data[4:8])[0]
        for i in range(n):
            _, _, offset, size, _ = struct.unpack(">iiIII", data[8 + 20 * i:28 + 20 * i])
            yield data[offset:offset + size]
    else:
        yield data


def _load_commands(image: bytes):
    magic, cpu, _, _, ncmds, _, _, _ = struct.unpack("<IiiIIIII", image[:32])
    assert magic == 0xFEEDFACF
    out, off = {"cpu": _CPU[cpu]}, 32
    for _ in range(ncmds):
        cmd, size = struct.unpack("<II", image[off:off + 8])
        if cmd == 0x32:  # LC_BUILD_VERSION: platform, minos
            platform, minos = struct.unpack("<II", image[off + 8:off + 16])
            out["min"] = (minos >> 16, (minos >> 8) & 0xFF)
            out["platform"] = platform
        elif cmd == 0x24:  # LC_VERSION_MIN_MACOSX
            version = struct.unpack("<I", image[off + 8:off + 12])[0]
            out["min"] = (version >> 16, (version >> 8) & 0xFF)
            out["platform"] = 1
        elif cmd == 0xD:  # LC_ID_DYLIB
            name_at = struct.unpack("<I", image[off + 8:off + 12])[0]
            out["id"] = image[off + name_at:off + size].split(b"\0")[0].decode()
        off += size
    return out


@pytest.mark.parametrize("version,folders", [(2, ["darwin64"]),
                                             (3, ["x86_64-darwin", "aarch64-darwin"])])
def test_every_macos_slice_names_its_model_and_an_old_enough_macos(version, folders):
    for model in native.MODELS:
        cpus = []
        for folder in folders:
            data = native.shipped_binary(model, folder, version).read_bytes()
            for image in _slices(data):
                lc = _load_commands(image)
                cpus.append(lc["cpu"])
                assert lc["platform"] == 1  # macOS
                assert lc["min"] == _MIN[lc["cpu"]], (model, folder, lc)
                assert lc["id"] == f"{model}.dylib"
        assert sorted(cpus) == ["arm64", "x86_64"]
