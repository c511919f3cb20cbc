"""The FMI 3.0 native FMUs: validation, variables, structure, sources, the five platforms."""

from __future__ import annotations

import math
import re
import shutil
import struct
import subprocess
import zipfile
from io import BytesIO
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_support import built_fmus, built_fmus3

from hpamd_fmu.native import zig_available
from hpamd_fmu.variables import variables_of

MODELS = ("controller", "structure")
IDENTIFIERS = {"controller": "HPAMDController", "structure": "HPAMDStructure"}
#: The platform tuples of the FMI 3.0 standard (section 2.5.1.4) these FMUs ship.
FMI3_PLATFORMS = {"x86_64-linux": ".so", "aarch64-linux": ".so", "x86_64-windows": ".dll",
                  "x86_64-darwin": ".dylib", "aarch64-darwin": ".dylib"}
GLIBC_BASELINE = (2, 17)
needs_zig = pytest.mark.skipif(not zig_available(),
                               reason="ziglang is not installed: pip install '.[native]'")


def _fmi3_functions() -> set[str]:
    """Every FMI 3.0 function, read from the standard's header that fmpy ships."""
    text = (Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h").read_text()
    return set(re.findall(r"#define\s+(fmi3\w+)\s+fmi3FullName", text))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus3(tmp_path_factory, "native")


def _files(fmu) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()}


@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_reports_no_problem(fmus, model):
    path = getattr(fmus, model)
    assert read_model_description(str(path)).fmiVersion == "3.0"
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("model", MODELS)
def test_the_variables_are_those_of_fmi2_plus_the_independent_time(fmus, tmp_path_factory,
                                                                    model):
    fmi3 = read_model_description(str(getattr(fmus, model)))
    fmi2 = read_model_description(str(getattr(built_fmus(tmp_path_factory, "native"), model)))
    key = ("name", "valueReference", "causality", "variability", "unit", "start")
    v3 = [tuple(getattr(v, k) for k in key) for v in fmi3.modelVariables]
    v2 = [tuple(getattr(v, k) for k in key) for v in fmi2.modelVariables]
    assert v3[:-1] == v2
    assert v3[-1][:4] == ("time", len(variables_of(IDENTIFIERS[model])), "independent",
                          "continuous")
    types2 = {"Real": "Float64", "Boolean": "Boolean", "String": "String"}
    assert [v.type for v in fmi3.modelVariables[:-1]] == [types2[v.type]
                                                          for v in fmi2.modelVariables]
    assert fmi3.guid != fmi2.guid  # the instantiation token: another FMU


@pytest.mark.parametrize("model", MODELS)
def test_units_display_units_and_explicit_empty_dependencies(fmus, model):
    root = ET.fromstring(_files(getattr(fmus, model))["modelDescription.xml"])
    units = {u.get("name"): u for u in root.iter("Unit")}
    # Display units: value_display = factor * value (FMI 3.0, 2.4.3).
    displays = {u: {d.get("name"): float(d.get("factor")) for d in e.iter("DisplayUnit")}
                for u, e in units.items()}
    assert displays["m/s"] == {"cm/s": 100.0} and displays["s"] == {"ms": 1000.0}
    if model == "structure":
        assert displays["m"] == {"cm": 100.0} and displays["m/s2"] == {"cm/s2": 100.0}
    else:
        assert displays["N"] == {"kN": 0.001}
        force = next(v for v in root.find("ModelVariables") if v.get("name") == "actuator_force")
        assert force.get("unit") == "N" and force.get("displayUnit") == "kN"
    every_unit = {v.get("unit") for v in root.find("ModelVariables") if v.get("unit")}
    assert every_unit <= set(units)
    structure = root.find("ModelStructure")
    outputs = sorted(int(v.get("valueReference")) for v in root.find("ModelVariables")
                     if v.get("causality") == "output")
    for tag in ("Output", "InitialUnknown"):
        nodes = structure.findall(tag)
        assert sorted(int(n.get("valueReference")) for n in nodes) == outputs
        assert all(n.get("dependencies") == "" for n in nodes)  # present and empty
    cs = root.find("CoSimulation")
    assert cs.get("needsExecutionTool") == "false" and cs.get("hasEventMode") == "false"
    assert cs.get("canGetAndSetFMUState") == cs.get("canSerializeFMUState") == "true"


@pytest.mark.parametrize("model", MODELS)
def test_the_sources_build_with_a_plain_c_compiler(fmus, model, tmp_path):
    files = _files(getattr(fmus, model))
    build = ET.fromstring(files["sources/buildDescription.xml"])
    assert build.get("fmiVersion") == "3.0"
    listed = [f.get("name") for f in build.iter("SourceFile")]
    shipped = sorted(n[len("sources/"):] for n in files
                     if n.startswith("sources/") and n.endswith(".c"))
    assert sorted(listed) == shipped and "fmi3_api.c" in listed and "fmi2_api.c" not in listed
    assert b"<table" in files["documentation/index.html"]
    assert b"FMI 3.0" in files["documentation/index.html"]
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no system C compiler")
    for name, data in files.items():
        if name.startswith("sources/"):
            (tmp_path / name[len("sources/"):]).write_bytes(data)
    lib = tmp_path / "out.so"
    run = subprocess.run([cc, "-std=c99", "-shared", "-fPIC", "-fvisibility=hidden",
                          "-I", str(tmp_path), *[str(tmp_path / n) for n in listed], "-o",
                          str(lib), "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    nm = shutil.which("nm")
    if nm:
        exported = set(subprocess.run([nm, "-D", "--defined-only", str(lib)],
                                      capture_output=True, text=True).stdout.split())
        assert _fmi3_functions() <= exported


@needs_zig
def test_every_fmi3_platform_is_shipped(fmus):
    for model in MODELS:
        names = {n for n in _files(getattr(fmus, model)) if n.startswith("binaries/")}
        assert names == {f"binaries/{folder}/{IDENTIFIERS[model]}{suffix}"
                         for folder, suffix in FMI3_PLATFORMS.items()}


@needs_zig
@pytest.mark.parametrize("model", MODELS)
def test_binaries_are_of_their_platform_and_export_every_fmi3_function(fmus, model):
    pytest.importorskip("elftools", reason="pyelftools: pip install '.[native]'")
    from elftools.elf.elffile import ELFFile
    from elftools.elf.gnuversions import GNUVerNeedSection

    files = _files(getattr(fmus, model))
    ident = IDENTIFIERS[model]
    functions = _fmi3_functions()
    assert len(functions) == 75  # FMI 3.0's header: every function is exported
    for folder, machine in (("x86_64-linux", "EM_X86_64"), ("aarch64-linux", "EM_AARCH64")):
        elf = ELFFile(BytesIO(files[f"binaries/{folder}/{ident}.so"]))
        assert elf["e_machine"] == machine
        dynsym = elf.get_section_by_name(".dynsym")
        exported = {s.name for s in dynsym.iter_symbols() if s["st_shndx"] != "SHN_UNDEF"}
        assert functions <= exported
        versions = set()
        for section in elf.iter_sections():
            if isinstance(section, GNUVerNeedSection):
                for _, auxiliaries in section.iter_versions():
                    versions.update(a.name for a in auxiliaries)
        glibc = [tuple(int(x) for x in v[len("GLIBC_"):].split(".")[:2])
                 for v in versions if v.startswith("GLIBC_")]
        assert glibc and max(glibc) <= GLIBC_BASELINE
    dll = files[f"binaries/x86_64-windows/{ident}.dll"]
    pe = struct.unpack_from("<I", dll, 0x3C)[0]
    assert dll[:2] == b"MZ" and dll[pe:pe + 4] == b"PE\0\0"
    assert struct.unpack_from("<H", dll, pe + 4)[0] == 0x8664  # AMD64
    assert all(f.encode() + b"\0" in dll for f in functions)
    for folder, cputype in (("x86_64-darwin", 0x01000007), ("aarch64-darwin", 0x0100000C)):
        image = files[f"binaries/{folder}/{ident}.dylib"]
        magic, cpu = struct.unpack_from("<Ii", image, 0)
        assert magic == 0xFEEDFACF and cpu == cputype  # thin 64-bit Mach-O
        assert all(b"_" + f.encode() + b"\0" in image for f in functions)


@pytest.mark.parametrize("model", MODELS)
def test_a_tool_run_with_its_defaults_runs_to_the_end(fmus, model):
    # fmpy's simulate_fmu with no options: the DefaultExperiment's step,
    # the DefaultExperiment's stop time, FMI 3.0 co-simulation.
    from fmpy import simulate_fmu

    fmu = getattr(fmus, model)
    result = simulate_fmu(str(fmu))
    experiment = read_model_description(str(fmu)).defaultExperiment
    stop, step = float(experiment.stopTime), float(experiment.stepSize)
    # fmpy doubles the step until at most 1000 intervals remain, the last one
    # shortened to end at the stop time.
    while stop / step > 1000:
        step *= 2
    assert result["time"][-1] == pytest.approx(stop, abs=1e-9)
    assert len(result) == math.ceil(stop / step - 1e-9) + 1
