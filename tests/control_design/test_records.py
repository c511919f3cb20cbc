"""Ground motions: the bundled record, the readers, resampling and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from control_design.constants import STANDARD_GRAVITY
from control_design.records import (
    GroundMotion,
    load_record,
    read_at2,
    read_two_column,
    resample,
    scale_to_pga,
)

G = STANDARD_GRAVITY


def test_elcentro_matches_its_published_description():
    # Independent values: the record's description (its header):
    # 1,560 samples at 0.02 s (31.18 s), peak 0.3188 g at 2.02 s.
    rec = load_record("elcentro")
    assert rec.n_samples == 1560
    assert rec.dt == pytest.approx(0.02, rel=1e-12)
    assert rec.duration == pytest.approx(31.18, rel=1e-12)
    assert rec.pga / G == pytest.approx(0.3188, abs=5e-5)
    assert rec.pga_time == pytest.approx(2.02, abs=1e-12)
    assert rec.time[-1] == pytest.approx(31.18, rel=1e-12)


def test_elcentro_first_samples_from_the_file_in_g():
    # The first three rows of the file, as printed: 0.00630, 0.00364, 0.00099 g.
    rec = load_record()
    np.testing.assert_allclose(rec.accel[:3] / G, [0.00630, 0.00364, 0.00099], rtol=1e-12)


def test_resample_to_half_step_is_exact_linear_interpolation():
    rec = load_record()
    half = resample(rec, 0.01)
    # 31.18 s at 0.01 s: 3,119 samples; the odd ones are midpoints.
    assert half.n_samples == 3119
    # Tolerance: the parsed step 31.18/1559 differs from 0.02 by round-off,
    # which shifts interpolation points by ~1e-15 s (slopes < 100 m/s³).
    np.testing.assert_allclose(half.accel[::2], rec.accel, rtol=0, atol=1e-11)
    np.testing.assert_allclose(half.accel[1::2], 0.5 * (rec.accel[:-1] + rec.accel[1:]),
                               rtol=0, atol=1e-11)


def test_resample_reproduces_a_linear_signal_at_any_step():
    # A linear ramp is reproduced exactly by linear interpolation.
    rec = GroundMotion("ramp", 0.02, 0.3 * 0.02 * np.arange(101))
    out = resample(rec, 0.007)
    np.testing.assert_allclose(out.accel, 0.3 * out.time, rtol=1e-12, atol=1e-14)
    assert out.time[-1] <= rec.duration + 1e-12
    assert rec.duration - out.time[-1] < 0.007


def test_scale_to_pga():
    rec = scale_to_pga(load_record(), 0.5)
    assert rec.pga == pytest.approx(0.5 * G, rel=1e-12)
    assert rec.pga_time == pytest.approx(2.02, abs=1e-12)


def test_ground_motion_is_read_only():
    rec = load_record()
    with pytest.raises(ValueError):
        rec.accel[0] = 1.0


def test_two_column_units(tmp_path):
    for units, factor in (("g", G), ("m/s2", 1.0), ("cm/s2", 0.01), ("gal", 0.01)):
        path = tmp_path / f"rec_{units.replace('/', '_')}.txt"
        path.write_text("0.0 1.0\n0.01 -2.0\n0.02 0.5\n", encoding="utf-8")
        rec = read_two_column(path, units=units)
        np.testing.assert_allclose(rec.accel, np.array([1.0, -2.0, 0.5]) * factor, rtol=1e-15)
        assert rec.dt == pytest.approx(0.01, rel=1e-12)


@pytest.mark.parametrize("header, factor", [
    ("time_s,accel_g", G),
    ("t (s), a (m/s2)", 1.0),
    ("time; acc [cm/s^2]", 0.01),
])
def test_two_column_units_from_header(tmp_path, header, factor):
    path = tmp_path / "rec.csv"
    path.write_text(f"# comment\n{header}\n0,1\n0.5,2\n1.0,3\n", encoding="utf-8")
    rec = load_record(str(path))
    np.testing.assert_allclose(rec.accel, np.array([1.0, 2.0, 3.0]) * factor, rtol=1e-15)
    assert rec.dt == pytest.approx(0.5)


def test_two_column_time_origin_shifted(tmp_path):
    path = tmp_path / "rec.csv"
    path.write_text("5.0,1\n5.1,2\n5.2,3\n", encoding="utf-8")
    rec = read_two_column(path, units="m/s2")
    assert rec.time[0] == 0.0
    assert rec.dt == pytest.approx(0.1, rel=1e-9)


AT2_NEW = """PEER NGA STRONG MOTION DATABASE RECORD
TEST 1/1/00, STATION X, 000
ACCELERATION TIME SERIES IN UNITS OF G
NPTS=    7, DT=   .0050 SEC
  .10000E-01  .20000E-01 -.30000E-01
  .40000E-01  .50000E-01
 -.60000E-01  .70000E-01
"""

AT2_OLD = """PEER STRONG MOTION DATABASE RECORD. PROCESSING BY PACIFIC ENGINEERING.
IMPERIAL VALLEY 05/19/40 0439, EL CENTRO ARRAY #9, 180
ACCELERATION TIME HISTORY IN UNITS OF G
   5    .01000    NPTS, DT
  .1E-01  .2E-01  .3E-01  .4E-01  .5E-01
"""


def test_at2_new_header(tmp_path):
    path = tmp_path / "x.AT2"
    path.write_text(AT2_NEW, encoding="utf-8")
    rec = load_record(str(path))
    np.testing.assert_allclose(rec.accel / G, [0.01, 0.02, -0.03, 0.04, 0.05, -0.06, 0.07],
                               rtol=1e-14)
    assert rec.dt == pytest.approx(0.005)
    assert rec.name == "TEST 1/1/00, STATION X, 000"


def test_at2_old_header_and_units_override(tmp_path):
    path = tmp_path / "y.at2"
    path.write_text(AT2_OLD, encoding="utf-8")
    rec = read_at2(path)
    assert rec.dt == pytest.approx(0.01)
    np.testing.assert_allclose(rec.accel / G, [0.01, 0.02, 0.03, 0.04, 0.05], rtol=1e-14)
    rec = read_at2(path, units="cm/s2")
    np.testing.assert_allclose(rec.accel, [0.0001, 0.0002, 0.0003, 0.0004, 0.0005], rtol=1e-12)


# --- bad input: ValueError naming the file and, where there is one, the line ---

@pytest.mark.parametrize("text, line, what", [
    ("time,accel_g\n", None, "no data"),
    ("# only comments\n\n", None, "no data"),
    ("0.0,0.1\n", None, "no data"),
    ("t,a_g\n0.0,0.1\n0.01,abc\n", 3, "not a number"),
    ("t,a_g\n0.0,0.1\nfoo,bar\n", 3, "not a number"),
    ("0.0,0.1\n0.01,nan\n", 2, "not finite"),
    ("0.0,0.1\n0.01,inf\n", 2, "not finite"),
    ("0.0,0.1\n0.01,0.2,0.3\n", 2, "expected 2 columns"),
    ("0.0\n0.01\n", 1, "expected 2 columns"),
    ("0.0,0.1\n0.02,0.2\n0.01,0.3\n", 3, "does not increase"),
    ("0.0,0.1\n0.01,0.2\n0.01,0.3\n", 3, "does not increase"),
    ("0.0,0.1\n0.01,0.2\n0.03,0.3\n0.04,0.3\n", 3, "non-uniform"),
])
def test_bad_two_column_files(tmp_path, text, line, what):
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as info:
        read_two_column(path, units="g")
    msg = str(info.value)
    assert str(path) in msg
    assert what in msg
    if line is not None:
        assert f"line {line}:" in msg


def test_unknown_and_missing_units(tmp_path):
    path = tmp_path / "rec.csv"
    path.write_text("0,1\n0.01,2\n", encoding="utf-8")
    with pytest.raises(ValueError, match="units must be one of") as info:
        read_two_column(path, units="furlongs")
    assert str(path) in str(info.value)
    with pytest.raises(ValueError, match="units of the acceleration not given") as info:
        read_two_column(path)
    assert str(path) in str(info.value)
    with pytest.raises(ValueError, match="units"):
        load_record("elcentro", units="cm/s2")


@pytest.mark.parametrize("text, line, what", [
    ("A\nB\n", None, "no data"),
    ("A\nB\nUNITS OF G\nNPTS= 3, DT= .01 SEC\n", None, "no data after"),
    ("A\nB\nUNITS OF G\nnonsense\n1 2 3\n", 4, "NPTS"),
    ("A\nB\nUNITS OF G\nNPTS= 3, DT= .01 SEC\n.1 .2\n.3 x\n", 6, "not a number"),
    ("A\nB\nUNITS OF G\nNPTS= 3, DT= .01 SEC\n.1 nan .3\n", 5, "not finite"),
    ("A\nB\nUNITS OF G\nNPTS= 4, DT= .01 SEC\n.1 .2 .3\n", 5, "NPTS = 4"),
    ("A\nB\nUNITS OF FURLONGS\nNPTS= 3, DT= .01 SEC\n.1 .2 .3\n", 3, "units not recognised"),
])
def test_bad_at2_files(tmp_path, text, line, what):
    path = tmp_path / "bad.AT2"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as info:
        load_record(str(path))
    msg = str(info.value)
    assert str(path) in msg and what in msg
    if line is not None:
        assert f"line {line}:" in msg


def test_binary_file_and_missing_file(tmp_path):
    path = tmp_path / "bin.csv"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(ValueError, match="not a text file") as info:
        read_two_column(path, units="g")
    assert str(path) in str(info.value)
    with pytest.raises(ValueError, match="neither 'elcentro' nor an existing file"):
        load_record(str(tmp_path / "missing.csv"))


def test_bad_arguments():
    rec = load_record()
    with pytest.raises(ValueError, match="dt"):
        resample(rec, 0.0)
    with pytest.raises(ValueError, match="longer than the record"):
        resample(rec, 100.0)
    with pytest.raises(ValueError, match="pga"):
        scale_to_pga(rec, -1.0)
    with pytest.raises(ValueError, match="zero everywhere"):
        scale_to_pga(GroundMotion("zero", 0.01, np.zeros(5)), 0.3)
    with pytest.raises(ValueError, match="accel"):
        GroundMotion("bad", 0.01, [0.0, np.nan])
    with pytest.raises(ValueError, match="at least 2"):
        GroundMotion("short", 0.01, [0.0])
