"""HPAMDGroundMotion: the record as ``hpamd cosim`` feeds it, bit for bit, and the core's rules.

The expected samples are ``control_design.records.resample`` of the record,
computed in the test; the hold between grid points is the floor rule
written out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_support import Slave, Slave3

import control_design as cd
from hpamd_fmu.build import BuildError
from hpamd_fmu.ground_motion import MAX_SAMPLES, build_ground_motion_fmu, ground_samples
from hpamd_fmu.native import host_platform

H = 0.001


@pytest.fixture(scope="module")
def record():
    return cd.load_record("elcentro")


@pytest.fixture(scope="module")
def fmus(record, tmp_path_factory):
    samples = cd.resample(record, H).accel
    return {v: build_ground_motion_fmu(tmp_path_factory.mktemp(f"ground{v}"), samples, step=H,
                                       stop_time=record.duration, fmi_version=v,
                                       platforms=[host_platform(v)]) for v in (2, 3)}


def _slave(fmus, version):
    return (Slave if version == 2 else Slave3)(fmus[version], "ground")


def _play(slave, times):
    """The output at each of ``times`` (t_0 first), stepping from one to the next."""
    out = [slave.get("ground_acceleration")[0]]
    for t, t_next in zip(times[:-1], times[1:], strict=True):
        slave.fmu.doStep(t, t_next - t)
        out.append(slave.get("ground_acceleration")[0])
    return np.array(out)


@pytest.mark.parametrize("version", [2, 3])
def test_the_record_is_played_on_the_grid_bit_for_bit(fmus, record, version):
    expected = cd.resample(record, H).accel  # what hpamd cosim feeds, and its last sample
    slave = _slave(fmus, version)
    try:
        slave.init()
        played = _play(slave, H * np.arange(expected.size))
    finally:
        slave.close()
    np.testing.assert_array_equal(played, expected)


@pytest.mark.parametrize("version", [2, 3])
def test_another_step_holds_each_sample_and_the_ground_rests_after_the_record(fmus, record,
                                                                              version):
    w = cd.resample(record, H).accel
    times = 0.0025 * np.arange(round((record.duration + 0.5) / 0.0025) + 1)
    j = np.floor(times / H + 1e-6).astype(int)
    expected = np.where(j < w.size, w[np.minimum(j, w.size - 1)], 0.0)
    slave = _slave(fmus, version)
    try:
        slave.init()
        played = _play(slave, times)
    finally:
        slave.close()
    np.testing.assert_array_equal(played, expected)
    assert played[-1] == 0.0 and np.count_nonzero(played[times > record.duration + H]) == 0


def test_scale_multiplies_the_record(fmus, record):
    w = cd.resample(record, H).accel[:200]
    slave = _slave(fmus, 2)
    try:
        slave.init(scale=2.0)
        np.testing.assert_array_equal(_play(slave, H * np.arange(200)), 2.0 * w)
    finally:
        slave.close()


def test_misuse_is_refused_with_a_message(fmus):
    slave = _slave(fmus, 2)
    try:
        slave.init()
        slave.fmu.doStep(0.0, H)
        kept = slave.get("ground_acceleration")[0]
        with pytest.raises(FMICallException):
            slave.set(ground_acceleration=1.0)
        with pytest.raises(FMICallException):
            slave.set(scale=math.nan)
        with pytest.raises(FMICallException):
            slave.fmu.doStep(0.5, H)
        with pytest.raises(FMICallException):
            slave.fmu.setReal([4000], [1.0])
        assert slave.get("ground_acceleration", "scale").tolist() == [kept, 1.0]
        log = " | ".join(slave.log)
        for text in ("ground_acceleration is an output and cannot be set",
                     "scale must be a finite number, got nan; kept at 1",
                     "doStep at t = 0.5 s, expected 0.001 s",
                     "unknown Real value reference 4000"):
            assert f"HPAMDGroundMotion: {text}" in log
        slave.fmu.doStep(H, H)  # still usable
    finally:
        slave.close()


def test_a_saved_state_replays_the_same_samples(fmus, record):
    slave = _slave(fmus, 2)
    try:
        slave.init()
        _play(slave, H * np.arange(101))
        state = slave.fmu.getFMUstate()
        first = _play(slave, H * np.arange(100, 151))
        slave.fmu.setFMUstate(state)
        again = _play(slave, H * np.arange(100, 151))
        slave.fmu.freeFMUstate(state)
    finally:
        slave.close()
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, cd.resample(record, H).accel[100:151])


@pytest.mark.parametrize("version", [2, 3])
def test_the_model_description(fmus, record, version):
    assert validate_fmu(str(fmus[version])) == []
    md = read_model_description(str(fmus[version]))
    assert md.fmiVersion == f"{version}.0"
    assert float(md.defaultExperiment.stopTime) == record.duration
    assert float(md.defaultExperiment.stepSize) == H
    (out,) = [v for v in md.modelVariables if v.causality == "output"]
    assert (out.name, out.unit) == ("ground_acceleration", "m/s2")
    assert not [v for v in md.modelVariables if v.causality == "input"]


def test_a_record_too_long_for_the_core_is_refused(tmp_path, record):
    samples = ground_samples(record, 31.18 / (MAX_SAMPLES + 10))
    with pytest.raises(BuildError, match=f"plays 2 to {MAX_SAMPLES} samples, the record has "
                                         f"{samples.size}"):
        build_ground_motion_fmu(tmp_path, samples, step=31.18 / (MAX_SAMPLES + 10),
                                stop_time=31.18, platforms=[host_platform(2)])
    assert list(tmp_path.iterdir()) == []
