"""The binaries shipped with the package: those of the sources, byte for byte; a build
takes them and compiles nothing; macOS slices with their deployment targets and names."""

from __future__ import annotations

import json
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


@pytest.mark.slow
@needs_zig
def test_rebuilt_binaries_equal_the_shipped_ones_byte_for_byte(tmp_path):
    """zig is byte-reproducible here (relative source names, stripped): every
    platform's binary rebuilt from hpamd_fmu/c equals the shipped one."""
    lines = []
    manifest = native.ship(tmp_path, progress=lines.append)
    assert manifest["sources"] == _manifest()["sources"]
    shipped = sorted(p.relative_to(native.SHIPPED_DIR)
                     for p in native.SHIPPED_DIR.rglob("*") if p.is_file())
    rebuilt = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    # Nine platform folders (FMI 2.0: four, FMI 3.0: five) per model, and the manifest.
    builds = 9 * len(native.MODELS)
    assert shipped == rebuilt and len(shipped) == builds + 1
    for rel in shipped:
        if rel.name != "SOURCES.json":
            assert (tmp_path / rel).read_bytes() == (native.SHIPPED_DIR / rel).read_bytes(), rel
    assert len(lines) == builds and all(line.startswith("compiling ") for line in lines)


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
