"""``hpamd fmu build --ssp`` and ``hpamd cosim --ssp``: one file, run as it is, named errors."""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from helpers import run_main
from test_ssp_package import DAMAGES, _damaged

import control_design as cd
from control_design.cli import main
from hpamd_fmu.hosts import host_unavailable
from hpamd_fmu.ssp_read import ssp_problems

H = 0.001
#: Peaks of two hosts' runs of the same loop: both equal the model to round-off.
PEAK_RTOL = 1e-12


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "fmus"
    code = main(["fmu", "build", "--ssp", "--out", str(out), "--json"])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def cosim_peaks():
    """``hpamd cosim``'s peaks (the pair, the ground fed from Python), whole El Centro."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["cosim", "--quiet", "--json"]) == 0
    return json.loads(buf.getvalue())


def test_the_build_writes_one_package_with_the_three_fmus(built):
    with zipfile.ZipFile(built / "HPAMD.ssp") as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/HPAMDGroundMotion.fmu",
            "resources/HPAMDStructure.fmu", "resources/HPAMDController.fmu"} <= names
    assert (built / "HPAMDGroundMotion.fmu").is_file()
    assert ssp_problems(built / "HPAMD.ssp") == []


KEYS = ("roof_displacement_peak_m", "amd_stroke_peak_m", "actuator_force_peak_n",
        "roof_absolute_acceleration_peak_m_s2")


@pytest.mark.parametrize("host", ["fmpy", "ecos", "libcosim"])
def test_the_package_alone_gives_hpamd_cosim_s_peaks(built, cosim_peaks, capsys, host):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)
    code, out, err = run_main(main, ["cosim", "--ssp", str(built / "HPAMD.ssp"), "--host", host,
                                     "--quiet", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["components"] == ["ground", "structure", "controller"]
    assert doc["duration_s"] == pytest.approx(cosim_peaks["duration_s"], abs=1e-9)
    for key in KEYS:
        assert doc[key] == pytest.approx(cosim_peaks[key], rel=PEAK_RTOL, abs=0), key
        assert doc["relative_difference"][key] <= PEAK_RTOL


def test_pga_and_time_scale_are_applied_at_build_time(tmp_path, capsys):
    out = tmp_path / "scaled"
    code, _, err = run_main(main, ["fmu", "build", "--ssp", "--out", str(out), "--pga", "0.5",
                                   "--time-scale", "0.5"], capsys)
    assert code == 0, err
    record = cd.scale_to_pga(cd.load_record("elcentro", time_scale=0.5), 0.5)
    expected = cd.resample(record, H).accel
    result = simulate_fmu(str(out / "HPAMDGroundMotion.fmu"), output_interval=H)
    np.testing.assert_array_equal(result["ground_acceleration"], expected)
    assert result["time"][-1] == pytest.approx(record.duration, abs=1e-12)


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_package_is_one_line_and_exit_2(built, tmp_path, capsys, damage):
    member, edit, message = DAMAGES[damage]
    bad = _damaged(built / "HPAMD.ssp", tmp_path / "HPAMD-bad.ssp", member, edit)
    code, out, err = run_main(main, ["cosim", "--ssp", str(bad), "--quiet"], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("hpamd: error: ")
    assert re.search(message, err), err


def test_a_host_that_does_not_read_packages_is_refused(built, capsys):
    code, _, err = run_main(main, ["cosim", "--ssp", str(built / "HPAMD.ssp"), "--host",
                                   "container"], capsys)
    assert code == 2
    assert err == "hpamd: error: --ssp runs in --host fmpy, ecos, libcosim; not container\n"


def test_a_package_of_another_design_is_refused(built, capsys):
    code, _, err = run_main(main, ["cosim", "--ssp", str(built / "HPAMD.ssp"), "--alpha", "2",
                                   "--quiet"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "holds another design" in err and "give the options it was built with" in err


def test_a_file_hpamd_did_not_write_is_not_replaced(tmp_path, capsys):
    out = tmp_path / "fmus"
    out.mkdir()
    (out / "HPAMD.ssp").write_text("mine")
    code, _, err = run_main(main, ["fmu", "build", "--ssp", "--out", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "HPAMD.ssp: exists and was not written by hpamd" in err
    assert (out / "HPAMD.ssp").read_text() == "mine"


def test_the_package_takes_the_name_given_inside_the_output_folder(tmp_path, capsys):
    out = tmp_path / "fmus"
    code, stdout, err = run_main(main, ["fmu", "build", "--out", str(out), "--ssp",
                                        "building.ssp", "--json"], capsys)
    assert code == 0, err
    assert json.loads(stdout)["ssp"] == str(out / "building.ssp")
    assert ssp_problems(out / "building.ssp") == [] and not (out / "HPAMD.ssp").exists()


def test_a_package_path_outside_the_output_folder_is_refused_before_the_build(tmp_path,
                                                                              capsys):
    code, _, err = run_main(main, ["fmu", "build", "--out", str(tmp_path / "fmus"), "--ssp",
                                   str(tmp_path / "elsewhere.ssp")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "is not a plain file name ending in .ssp" in err
    assert not (tmp_path / "fmus").exists()


def test_the_json_lists_every_file_the_build_wrote_by_role(tmp_path, capsys):
    out = tmp_path / "fmus"
    code, text, err = run_main(main, ["fmu", "build", "--ssp", "--out", str(out), "--json"],
                               capsys)
    assert code == 0, err
    files = json.loads(text)["files"]
    on_disk = sorted(p.name for p in out.iterdir())
    assert sorted(Path(p).name for p in files.values()) == on_disk
    assert {"controller_fmu", "structure_fmu", "ground_motion_fmu", "ssp_package",
            "manifest"} == set(files)
