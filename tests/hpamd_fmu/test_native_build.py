"""The native FMUs as files: model description, sources, binaries of every platform."""

from __future__ import annotations

import math
import struct
import zipfile
from io import BytesIO
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_support import built_fmus, design

from hpamd_fmu.build import build_controller_fmu, build_fmus
from hpamd_fmu.native import PLATFORMS, zig_available

#: Every function of the FMI 2.0 co-simulation interface (FMI 2.0.4, 2.1 and 4.1).
FMI2_CS_FUNCTIONS = (
    "fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate "
    "fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode "
    "fmi2ExitInitializationMode fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger "
    "fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean fmi2SetString "
    "fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize "
    "fmi2SerializeFMUstate fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative "
    "fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep "
    "fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus "
    "fmi2GetStringStatus").split()

#: The Linux baseline: glibc 2.17 (RHEL/CentOS 7, 2012).
GLIBC_BASELINE = (2, 17)
ALLOWED_NEEDED = {"libc.so.6", "libm.so.6"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory, "native")


#: The cross-compiled binaries need the ziglang package (hpamd[native]).
needs_zig = pytest.mark.skipif(not zig_available(),
                               reason="ziglang is not installed: pip install '.[native]'")


def _files(fmu) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()}


MODELS = ("controller", "structure")


@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_reports_no_problem(fmus, model):
    assert validate_fmu(str(getattr(fmus, model))) == []


@pytest.mark.parametrize("model", MODELS)
def test_fmutool_check_passes(fmus, model):
    import subprocess
    import sys
    from pathlib import Path

    fmutool = Path(sys.executable).with_name("fmutool")
    if not fmutool.exists():
        pytest.skip("fmu-manipulation-toolbox (fmutool) is not installed: pip install '.[hosts]'")
    run = subprocess.run([str(fmutool), "-input", str(getattr(fmus, model)), "-check"],
                         capture_output=True, text=True, timeout=120)
    text = run.stdout + run.stderr
    assert run.returncode == 0, text
    assert "No semantic error" in text and "compliant with FMI-2.0" in text


@pytest.mark.parametrize("model", MODELS)
def test_model_description_declares_what_tools_need(fmus, model):
    md = read_model_description(str(getattr(fmus, model)))
    cs = md.coSimulation
    assert cs.needsExecutionTool is False
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    assert float(md.defaultExperiment.stepSize) == fmus.step
    assert md.version and md.copyright and md.license == "BSD-3-Clause"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs and {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    for unknown in md.outputs:
        assert unknown.dependencies == []  # explicit: no input of the same step
    root = ET.fromstring(_files(getattr(fmus, model))["modelDescription.xml"])
    for node in root.iter("Unknown"):
        assert node.get("dependencies") == ""


@pytest.mark.parametrize("model", MODELS)
def test_source_fmu_lists_every_shipped_c_file(fmus, model):
    files = _files(getattr(fmus, model))
    shipped = sorted(n[len("sources/"):] for n in files if n.startswith("sources/")
                     and n.endswith(".c"))
    md = ET.fromstring(files["modelDescription.xml"])
    listed = sorted(f.get("name") for f in md.iter("File"))
    build = ET.fromstring(files["sources/buildDescription.xml"])
    in_build = sorted(f.get("name") for f in build.iter("SourceFile"))
    assert shipped == listed == in_build and "fmi2_api.c" in shipped
    for header in ("hpamd_core.h", "hpamd_model.h", "fmi2Functions.h"):
        assert f"sources/{header}" in files
    assert b"<table" in files["documentation/index.html"]
    assert "resources/hpamd_parameters.txt" in files


@pytest.mark.parametrize("kind", ["native", "python"])
@pytest.mark.parametrize("model", MODELS)
def test_a_tool_run_with_its_defaults_runs_to_the_end(tmp_path_factory, kind, model):
    # fmpy's simulate_fmu with no options, as fmusim or a checker would run it:
    # the DefaultExperiment's stop time and step (doubled by fmpy for long runs).
    from fmpy import simulate_fmu

    fmu = getattr(built_fmus(tmp_path_factory, kind), model)
    result = simulate_fmu(str(fmu))
    experiment = read_model_description(str(fmu)).defaultExperiment
    stop, step = float(experiment.stopTime), float(experiment.stepSize)
    # fmpy doubles the step until at most 1000 intervals remain, the last one
    # shortened to end at the stop time.
    while stop / step > 1000:
        step *= 2
    assert result["time"][-1] == pytest.approx(stop, abs=1e-9)
    assert len(result) == math.ceil(stop / step - 1e-9) + 1


def test_the_guid_is_stable_for_the_same_build_inputs(tmp_path):
    guids = []
    for folder, gain in (("a", [1.0, 2.0]), ("b", [1.0, 2.0]), ("c", [1.0, 2.5])):
        path = build_controller_fmu(tmp_path / folder / "c.fmu", gain, dt=0.01,
                                    platforms=["linux64"])
        guids.append(read_model_description(str(path)).guid)
    assert guids[0] == guids[1] != guids[2]


def test_both_kinds_validate(tmp_path):
    built = build_fmus(design(), tmp_path, kind="python")
    for path in (built.controller, built.structure):
        assert validate_fmu(str(path)) == []


# --- binaries ----------------------------------------------------------------------
def _elf(data: bytes):
    from elftools.elf.elffile import ELFFile

    return ELFFile(BytesIO(data))


@needs_zig
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("folder,machine", [("linux64", "EM_X86_64"),
                                            ("aarch64-linux", "EM_AARCH64")])
def test_linux_binaries_need_glibc_2_17_and_no_python(fmus, model, folder, machine):
    name = f"binaries/{folder}/HPAMD{model.capitalize()}.so"
    assert_linux_binary_is_portable(_files(getattr(fmus, model))[name], machine)


def assert_linux_binary_is_portable(data: bytes, machine: str) -> None:
    """glibc 2.17 symbols at most, libc and libm only, the FMI 2.0 functions, no Python."""
    pytest.importorskip("elftools", reason="pyelftools: pip install '.[native]'")
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.gnuversions import GNUVerNeedSection

    elf = _elf(data)
    assert elf["e_machine"] == machine
    versions = set()
    for section in elf.iter_sections():
        if isinstance(section, GNUVerNeedSection):
            for _, auxiliaries in section.iter_versions():
                versions.update(a.name for a in auxiliaries)
    glibc = [tuple(int(x) for x in v[len("GLIBC_"):].split(".")[:2])
             for v in versions if v.startswith("GLIBC_")]
    assert glibc and max(glibc) <= GLIBC_BASELINE, sorted(versions)
    assert not [v for v in versions if v.startswith(("GLIBCXX", "CXXABI"))]
    needed = set()
    for section in elf.iter_sections():
        if isinstance(section, DynamicSection):
            needed |= {t.needed for t in section.iter_tags() if t.entry.d_tag == "DT_NEEDED"}
    assert needed <= ALLOWED_NEEDED and "libm.so.6" in needed, needed
    dynsym = elf.get_section_by_name(".dynsym")
    exported = {s.name for s in dynsym.iter_symbols() if s["st_shndx"] != "SHN_UNDEF"}
    assert set(FMI2_CS_FUNCTIONS) <= exported
    undefined = {s.name for s in dynsym.iter_symbols() if s["st_shndx"] == "SHN_UNDEF"
                 and s.name}
    assert not [s for s in undefined if s.startswith("Py")], undefined


@needs_zig
@pytest.mark.parametrize("model", MODELS)
def test_windows_binary_is_a_pe32plus_x86_64_dll_with_the_fmi_functions(fmus, model):
    data = _files(getattr(fmus, model))[f"binaries/win64/HPAMD{model.capitalize()}.dll"]
    assert data[:2] == b"MZ"
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[pe:pe + 4] == b"PE\0\0"
    assert struct.unpack_from("<H", data, pe + 4)[0] == 0x8664  # IMAGE_FILE_MACHINE_AMD64
    assert struct.unpack_from("<H", data, pe + 24)[0] == 0x20B  # PE32+
    for name in FMI2_CS_FUNCTIONS:
        assert name.encode() + b"\0" in data
    assert b"python" not in data.lower()


@needs_zig
@pytest.mark.parametrize("model", MODELS)
def test_macos_binary_is_universal_x86_64_and_arm64(fmus, model):
    data = _files(getattr(fmus, model))[f"binaries/darwin64/HPAMD{model.capitalize()}.dylib"]
    magic, count = struct.unpack_from(">II", data, 0)
    assert magic == 0xCAFEBABE and count == 2
    cpus = []
    for i in range(count):
        cputype, _, offset, size, _ = struct.unpack_from(">iiIII", data, 8 + 20 * i)
        assert struct.unpack_from("<I", data, offset)[0] == 0xFEEDFACF  # 64-bit Mach-O
        assert offset + size <= len(data)
        assert b"_fmi2DoStep\0" in data[offset:offset + size]
        cpus.append(cputype)
    assert sorted(cpus) == [0x01000007, 0x0100000C]  # CPU_TYPE_X86_64, CPU_TYPE_ARM64


@needs_zig
def test_every_platform_is_shipped(fmus):
    for model in MODELS:
        folders = {n.split("/")[1] for n in _files(getattr(fmus, model))
                   if n.startswith("binaries/")}
        assert folders == set(PLATFORMS)


def test_each_fmu_declares_the_record_s_duration_as_its_stop_time(tmp_path_factory):
    # El Centro (the default record) lasts 1559 x 0.02 s; the controller's run is the
    # longest whose fmpy default step (h doubled while over 1000 intervals: 2 ms)
    # divides its dt of 10 ms.
    fmus = built_fmus(tmp_path_factory, "native")
    stops = {model: float(read_model_description(str(getattr(fmus, model)))
                          .defaultExperiment.stopTime) for model in MODELS}
    assert stops["controller"] == 2.0
    assert stops["structure"] == pytest.approx(1559 * 0.02, abs=1e-12)
