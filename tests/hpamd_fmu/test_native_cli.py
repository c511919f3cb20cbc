"""``hpamd fmu build --kind`` and ``hpamd cosim --kind/--fmus``; the build without ziglang."""

from __future__ import annotations

import json
import zipfile

import pytest
from fmpy import read_model_description

from control_design.cli import main
from hpamd_fmu import native
from hpamd_fmu.build import build_controller_fmu

#: The CLI's peaks against the sampled-data model (both kinds ship its hold).
PEAK_RTOL = 1e-12


def _kinds(folder):
    return {name: read_model_description(str(folder / f"{name}.fmu")).coSimulation
            .needsExecutionTool for name in ("HPAMDController", "HPAMDStructure")}


@pytest.mark.parametrize("kind,needs_python", [("native", False), ("python", True)])
def test_build_writes_the_kind_asked_for(tmp_path, capsys, kind, needs_python):
    assert main(["fmu", "build", "--out", str(tmp_path), "--kind", kind, "--alpha", "2",
                 "--design", "delay-aware", "--limits", "mts244", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["kind"] == kind and doc["alpha"] == 2.0 and doc["end_stops"] is True
    assert set(_kinds(tmp_path).values()) == {needs_python}
    start = {v.name: v.start for v in
             read_model_description(str(tmp_path / "HPAMDController.fmu")).modelVariables}
    assert float(start["command_gain_1"]) != 0.0  # the delay-aware law's K_1


def test_the_default_kind_is_native(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path)]) == 0
    assert "(native)" in capsys.readouterr().out
    assert set(_kinds(tmp_path).values()) == {False}


@pytest.mark.parametrize("host", ["fmpy", "ecos"])
def test_cosim_reads_the_kind_from_prebuilt_fmus(tmp_path, capsys, host):
    from hpamd_fmu.hosts import host_unavailable

    if host_unavailable(host):
        pytest.skip(host_unavailable(host))
    assert main(["fmu", "build", "--out", str(tmp_path), "--kind", "python"]) == 0
    capsys.readouterr()
    assert main(["cosim", "--fmus", str(tmp_path), "--host", host, "--duration", "2",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["kind"] == "python"
    assert max(doc["relative_difference"].values()) <= PEAK_RTOL


def test_cosim_native_without_prebuilt_fmus(capsys):
    assert main(["cosim", "--kind", "native", "--duration", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["kind"] == "native" and max(doc["relative_difference"].values()) <= PEAK_RTOL


def test_cosim_refuses_fmus_of_another_kind_in_one_line(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["cosim", "--fmus", str(tmp_path), "--kind", "python", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hpamd: error: ") and err.count("\n") == 1
    assert "is a native FMU; give --kind native" in err


def test_without_ziglang_the_system_cc_builds_the_host_binary_and_says_so(
        tmp_path, monkeypatch):
    import shutil

    if native.host_platform() != "linux64" or not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("the fallback is checked on linux64 with a system C compiler")
    monkeypatch.setattr(native, "zig_available", lambda: False)
    # Sources that are not those of the shipped binaries (a developer's change).
    monkeypatch.setattr(native, "shipped_binary", lambda *args, **kw: None)
    monkeypatch.setenv("HPAMD_CACHE_DIR", str(tmp_path / "cache"))
    compiled = native.compile_binaries("HPAMDController")
    assert set(compiled.binaries) == {"linux64"}
    assert compiled.notes and "ziglang package is not installed" in compiled.notes[0]
    assert "linux64 binary only" in compiled.notes[0]
    # The fallback's binary is a working FMU binary: build an FMU with it.
    fmu = build_controller_fmu(tmp_path / "c.fmu", [1.0, 2.0], dt=0.01)
    with zipfile.ZipFile(fmu) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == [
            "binaries/linux64/HPAMDController.so"]
    from fmpy import simulate_fmu

    assert simulate_fmu(str(fmu))["time"][-1] == pytest.approx(1.0)


def test_binaries_are_compiled_once_and_cached(tmp_path, monkeypatch):
    monkeypatch.setattr(native, "shipped_binary", lambda *args, **kw: None)
    first = native.compile_binaries("HPAMDStructure", ["linux64"]).binaries["linux64"]
    stamp = first.stat().st_mtime_ns
    again = native.compile_binaries("HPAMDStructure", ["linux64"]).binaries["linux64"]
    assert again == first and again.stat().st_mtime_ns == stamp
    assert native.cache_dir() in first.parents


def test_cosim_states_its_peak_grid_like_simulate(capsys):
    # The same key as ``hpamd simulate``: the peaks are read at every step.
    assert main(["cosim", "--kind", "native", "--duration", "1", "--step", "0.002",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["peak_step"] == doc["step"] == 0.002
    assert main(["cosim", "--kind", "native", "--duration", "1", "--step", "0.002"]) == 0
    assert "peaks taken at every communication step, every 0.002 s" in capsys.readouterr().out
