"""What the native FMUs do the same on every machine: numbers whatever the locale,
resource locations as every tool writes them, no fused multiply-add in any build."""

from __future__ import annotations

import ctypes
import json
import math
import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmu_support import Slave, design

from hpamd_fmu import native
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts.fmpy_master import extracted

ROOT = Path(__file__).resolve().parents[2]


def _cc():
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    lib = tmp_path_factory.mktemp("core") / "core.so"
    subprocess.run([_cc(), "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra",
                    "-Werror", str(native.C_DIR / "hpamd_common.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, timeout=120)
    so = ctypes.CDLL(str(lib))
    so.hpamd_read_hex.restype = ctypes.c_void_p
    so.hpamd_read_hex.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_double)]
    so.hpamd_uri_path.restype = ctypes.c_void_p
    so.hpamd_uri_path.argtypes = [ctypes.c_char_p, ctypes.c_int]
    return so


def _read(core, text: str):
    buf = ctypes.create_string_buffer(text.encode())
    out = ctypes.c_double()
    end = core.hpamd_read_hex(buf, ctypes.byref(out))
    if end is None:
        return None
    return out.value, end - ctypes.addressof(buf)


def test_the_hex_reader_gives_exactly_what_float_hex_wrote(core):
    """Python's float.hex and float.fromhex are the independent reference."""
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, size=3000, dtype=np.uint64)
    values = [struct.unpack("<d", struct.pack("<Q", int(b)))[0] for b in bits]
    values += [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
               math.inf, -math.inf, 1 / 3, 0.1, -74660.94290953084, 2.0**1000]
    checked = 0
    for x in values:
        if math.isnan(x):
            continue
        got = _read(core, x.hex() + " ")
        assert got is not None, x.hex()
        assert got[1] == len(x.hex())
        assert struct.pack("<d", got[0]) == struct.pack("<d", x), x.hex()
        checked += 1
    assert checked > 2900
    assert _read(core, "2 ") == (2.0, 1) and _read(core, "-17\n") == (-17.0, 3)


@pytest.mark.parametrize("text", ["1.5", "1,5", "0x", "0x.p+1", "x1p+0", "nan",
                                  "0x1.00000000000001p+0", "0x1p+"])
def test_the_hex_reader_refuses_what_is_not_one(core, text):
    got = _read(core, text)
    assert got is None or got[1] < len(text)  # the file reader then names the line


def _uri(core, uri: str, windows: bool):
    p = core.hpamd_uri_path(uri.encode(), int(windows))
    if not p:
        return None
    return ctypes.string_at(p).decode("utf-8")


@pytest.mark.parametrize("uri,windows,path", [
    ("file:///home/a%20b/res/", False, "/home/a b/res"),
    ("file:/home/a/res", False, "/home/a/res"),
    ("file://localhost/home/a/res", False, "/home/a/res"),
    ("file:///D:/Projekte/Geb%C3%A4ude/res/", True, "D:\\Projekte\\Gebäude\\res"),
    ("file:///D:/Projekte/Gebäude/res", True, "D:\\Projekte\\Gebäude\\res"),
    ("file:///home/Geb%c3%a4ude/res", False, "/home/Gebäude/res"),
    ("file://server/share/fmu/res", True, "\\\\server\\share\\fmu\\res"),
    ("file:///C:/a%25b", True, "C:\\a%b"),
    ("/plain/path/", False, "/plain/path"),
    ("file:///a/%zz", False, "/a/%zz"),
])
def test_resource_locations_are_decoded_as_every_tool_writes_them(core, uri, windows, path):
    assert _uri(core, uri, windows) == path


def test_a_file_uri_with_a_host_is_refused_off_windows(core):
    assert _uri(core, "file://server/share/res", False) is None


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus(design(), tmp_path_factory.mktemp("fmus_locale"), platforms=["linux64"],
                      force_limit=14709.975)


_RUN = r"""
import json, locale, sys
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/tests"]
if sys.argv[2] != "C":
    locale.setlocale(locale.LC_ALL, sys.argv[2])
from fmu_support import Slave
s, c = Slave(sys.argv[3]), Slave(sys.argv[4])
s.init()
c.init()
out = []
for j in range(200):
    t = j * 0.001
    s.set(ground_acceleration=1.0 if j < 50 else 0.0, actuator_force=c.get("actuator_force")[0])
    c.set(roof_velocity=s.get("roof_velocity")[0], amd_velocity=s.get("amd_velocity")[0])
    s.fmu.doStep(t, 0.001)
    c.fmu.doStep(t, 0.001)
    out.append([s.get("roof_displacement")[0].hex(), c.get("actuator_force")[0].hex()])
print(json.dumps({"radix": locale.localeconv()["decimal_point"], "out": out}))
"""


def _comma_locale(tmp_path) -> dict | None:
    """LOCPATH and the name of a de_DE.UTF-8 locale made with localedef, or None."""
    localedef = shutil.which("localedef")
    if localedef is None:
        return None
    run = subprocess.run([localedef, "-i", "de_DE", "-f", "UTF-8",
                          str(tmp_path / "de_DE.UTF-8")], capture_output=True, timeout=120)
    if not (tmp_path / "de_DE.UTF-8").is_dir():
        return None
    del run
    return {"LOCPATH": str(tmp_path)}


def test_a_comma_locale_host_reads_the_same_numbers(fmus, tmp_path):
    """A host that called setlocale(LC_ALL, "de_DE.UTF-8") (as GUI tools do) runs the
    pair exactly as one in the C locale."""
    env_extra = _comma_locale(tmp_path)
    if env_extra is None:
        pytest.skip("no comma-decimal locale here (localedef from Debian's locales missing)")
    results = {}
    for name in ("C", "de_DE.UTF-8"):
        env = {**os.environ, **env_extra}
        run = subprocess.run([sys.executable, "-c", _RUN, str(ROOT), name,
                              str(fmus.structure), str(fmus.controller)],
                             capture_output=True, text=True, env=env, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        results[name] = json.loads(run.stdout.strip().splitlines()[-1])
    assert results["de_DE.UTF-8"]["radix"] == ","  # the locale did take effect
    assert results["C"]["radix"] == "."
    assert results["de_DE.UTF-8"]["out"] == results["C"]["out"]
    assert float.fromhex(results["C"]["out"][-1][1]) != 0.0


def test_a_folder_with_a_non_ascii_name_is_opened(fmus, tmp_path):
    """UTF-8 paths reach the file system unchanged (on Windows through _wfopen)."""
    folder = tmp_path / "Projekte" / "Gebäude mit Ümlaut"
    shutil.copytree(extracted(fmus.structure), folder)
    s = Slave.__new__(Slave)
    _run_from_folder(s, fmus.structure, folder)
    try:
        s.init()
        s.fmu.doStep(0.0, 0.001)
        assert s.fmu.fmi2GetReal is not None and not s.log
    finally:
        s.close()


def _fp_contract_build(tmp_path, model: str, flags: list[str]) -> Path:
    files = native.c_sources(model)
    src = tmp_path / f"src_{model}"
    src.mkdir()
    for name, text in files.items():
        (src / name).write_text(text, encoding="utf-8")
    out = tmp_path / f"{model}.so"
    run = subprocess.run([_cc(), "-std=gnu99", "-O3", "-shared", "-fPIC", *flags, "-I", str(src)]
                         + [str(src / n) for n in files if n.endswith(".c")]
                         + ["-o", str(out), "-lm"], capture_output=True, text=True, timeout=300)
    if run.returncode != 0:
        pytest.skip(f"the compiler takes no {' '.join(flags)}: {run.stderr[-300:]}")
    return out


def test_sources_built_with_contraction_allowed_give_the_shipped_bits(fmus, tmp_path):
    """The sources turn contraction off themselves: built with -ffp-contract=fast and
    FMA instructions allowed (what clang on ARM or gcc -march=native do), the
    structure gives the binary's histories bit for bit."""
    if native.host_platform() != "linux64":
        pytest.skip("the comparison runs the linux64 binary")
    flags = ["-ffp-contract=fast", "-mfma"]
    with open("/proc/cpuinfo") as fh:
        if " fma " not in fh.read():
            pytest.skip("this CPU has no FMA instructions")
    lib = _fp_contract_build(tmp_path, "HPAMDStructure", flags)
    rebuilt = tmp_path / "rebuilt"
    shutil.copytree(extracted(fmus.structure), rebuilt)
    shutil.copyfile(lib, rebuilt / "binaries" / "linux64" / "HPAMDStructure.so")
    results = []
    for folder in (Path(extracted(fmus.structure)), rebuilt):
        s = Slave.__new__(Slave)
        _run_from_folder(s, fmus.structure, folder)
        s.init(alpha=3.5)  # the FMU assembles and discretises the plant itself
        t, out = 0.0, []
        for j in range(300):
            s.set(ground_acceleration=math.sin(0.05 * j), actuator_force=100.0 * math.cos(0.1 * j))
            s.fmu.doStep(t, 0.0013)
            t += 0.0013
            out.append(s.get("roof_absolute_acceleration", "amd_stroke").tobytes())
        s.close()
        results.append(out)
    assert results[0] == results[1]


def _run_from_folder(s, fmu, folder):
    """Slave over an already unzipped folder."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from hpamd_fmu.hosts.fmpy_master import make_callbacks

    s.md = read_model_description(str(fmu))
    s.dir = str(folder)
    s.vr = {v.name: v.valueReference for v in s.md.modelVariables}
    s.log = []
    s._callbacks = make_callbacks(s.log)
    s.fmu = FMU2Slave(guid=s.md.guid, unzipDirectory=str(folder),
                      modelIdentifier=s.md.coSimulation.modelIdentifier, instanceName="x")
    s.fmu.instantiate(loggingOn=True, callbacks=s._callbacks)
