"""Property tests of the input layers: a finite result or a ``ValueError``, nothing else.

Readers of record files, :func:`resample`, :func:`scale_to_pga` and the study
parser get generated input (numbers near the limits of float64, NaN and
infinities, malformed text) and must either return a record, a resampled or
scaled record or a study whose every number is finite, or raise
``ValueError`` (a one-line message).  Where the result has an independent
property it is checked too: a resampled record stays within the original's
range (linear interpolation), a scaled record has the requested PGA.

CI runs :data:`EXAMPLES` examples per property (2,000 by default, set
``HPAMD_FUZZ_EXAMPLES`` to change; a quarter for structure documents and a
tenth for study chunks, which cost a building or a Parquet file each),
derandomised so that every run draws the same inputs.  Structure documents
give a finite building or a one-line ``ValueError`` naming the file; a study
chunk changed in any way after it was written is never reused.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import control_design as cd
from control_design.records import read_at2, read_two_column
from control_design.sweep import Study, validate_study

EXAMPLES = int(os.environ.get("HPAMD_FUZZ_EXAMPLES", "2000"))

FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

G = cd.STANDARD_GRAVITY

#: Numbers a file may hold: ordinary ones, float64's edges, and text that is not one.
EDGE_FLOATS = st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 2.2e-308, 1e300, 1.7976931348623157e308,
                               -1e308, 1e-9, 1e9, 0.01, 0.02, -0.02])
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), EDGE_FLOATS,
                    st.integers(-10, 10).map(float))
TOKENS = st.one_of(NUMBERS.map(repr), NUMBERS.map(lambda x: f"{x:.3e}"),
                   st.sampled_from(["nan", "-inf", "inf", "1e309", "-1e400", "", "abc",
                                    "0x10", "1_0", "1e", "--1", "+.5", "NaN", "Infinity"]))
SEPARATORS = st.sampled_from([",", ";", "\t", " ", ", ", "  "])


def _tmpdir() -> Path:
    # One folder for the module (a function-scoped fixture would be shared by
    # every example anyway).
    return Path(tempfile.mkdtemp(prefix="hpamd_fuzz_"))


TMP = _tmpdir()


def _write(name: str, text: str) -> Path:
    path = TMP / name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


def assert_finite_record(record: cd.GroundMotion) -> None:
    # Every number a record reports is finite, and consistent with its samples.
    event("accepted (a finite record)")
    assert isinstance(record, cd.GroundMotion)
    assert record.n_samples >= 2
    assert math.isfinite(record.dt) and record.dt > 0
    assert np.all(np.isfinite(record.accel))
    assert np.all(np.isfinite(record.time))
    assert math.isfinite(record.duration)
    assert math.isfinite(record.pga) and math.isfinite(record.pga_time)
    assert record.duration == pytest.approx(record.dt * (record.n_samples - 1), rel=1e-12)


def assert_value_error(exc: BaseException, path: Path | None = None) -> None:
    event("refused (ValueError)")
    assert isinstance(exc, ValueError), repr(exc)
    message = str(exc)
    assert message and "\n" not in message
    if path is not None:
        assert path.name in message, message


# --- record readers ---------------------------------------------------------------

@st.composite
def two_column_files(draw):
    sep = draw(SEPARATORS)
    header = draw(st.sampled_from(["", "time_s,accel_g\n", "t (s), a (m/s2)\n", "# c\n",
                                   "time accel_furlong\n", "t;a [cm/s^2]\n"]))
    uniform = draw(st.booleans())
    n = draw(st.integers(0, 12))
    dt = draw(st.one_of(EDGE_FLOATS, st.floats(1e-6, 10.0)))
    t0 = draw(st.one_of(st.just(0.0), NUMBERS))
    # Half the files are well formed, so that the numbers (edges of float64
    # included) are what is tested, not only the syntax.
    clean = draw(st.booleans())
    if clean:
        header = draw(st.sampled_from(["time_s,accel_g\n", "t (s), a (m/s2)\n"]))
        uniform = True
    rows = []
    for k in range(n):
        t = repr(t0 + k * dt) if uniform else draw(TOKENS)
        a = draw(st.one_of(st.floats(-2.0, 2.0), EDGE_FLOATS).map(repr) if clean else TOKENS)
        extra = "" if clean else draw(st.sampled_from(["", "", "", f"{sep}1"]))
        rows.append(f"{t}{sep}{a}{extra}")
    return header + "\n".join(rows) + draw(st.sampled_from(["", "\n", "\n\n"]))


@FUZZ
@given(text=two_column_files(), units=st.sampled_from([None, "g", "m/s2", "gal", "furlong"]))
def test_two_column_reader_gives_a_finite_record_or_a_value_error(text, units):
    path = _write("fuzz.csv", text)
    try:
        record = read_two_column(path, units=units)
    except Exception as exc:  # noqa: BLE001 - the property is about the exception type
        assert_value_error(exc, path)
        return
    assert_finite_record(record)


@st.composite
def at2_files(draw):
    units = draw(st.sampled_from(["ACCELERATION TIME SERIES IN UNITS OF G",
                                  "ACCELERATION IN CM/SEC/SEC", "UNITS: ?"]))
    clean = draw(st.booleans())  # half well formed: the numbers are what is tested
    good = st.one_of(st.floats(-2.0, 2.0), EDGE_FLOATS).map(repr)
    samples = draw(st.lists(good if clean else st.one_of(TOKENS, good), max_size=12))
    npts = str(len(samples)) if clean else draw(st.one_of(
        st.just(str(len(samples))), st.integers(0, 12).map(str),
        st.sampled_from(["99999999999999999999", "-3", "x"])))
    dt = draw(st.one_of(EDGE_FLOATS.map(repr), st.floats(1e-6, 1.0).map(repr))
              if clean else st.one_of(TOKENS, EDGE_FLOATS.map(repr)))
    spec = draw(st.sampled_from([f"NPTS= {npts}, DT= {dt} SEC", f"  {npts}   {dt}   NPTS, DT"]
                                + ([] if clean else [f"NPTS={npts} DT={dt}", "garbage"])))
    if clean:
        units = units.replace("UNITS: ?", "ACCELERATION IN UNITS OF G")
    per_line = draw(st.integers(1, 5))
    body = "\n".join(" ".join(samples[i:i + per_line])
                     for i in range(0, len(samples), per_line))
    return f"PEER NGA\nevent\n{units}\n{spec}\n{body}\n"


@FUZZ
@given(text=at2_files(), units=st.sampled_from([None, None, "g", "cm/s2"]))
def test_at2_reader_gives_a_finite_record_or_a_value_error(text, units):
    path = _write("fuzz.AT2", text)
    try:
        record = read_at2(path, units=units)
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc, path)
        return
    assert_finite_record(record)


# --- resample and scale_to_pga ----------------------------------------------------

RECORD_DT = st.one_of(EDGE_FLOATS, st.floats(1e-4, 1.0), st.floats(allow_nan=True))
SAMPLES = st.lists(st.one_of(st.floats(-50.0, 50.0), EDGE_FLOATS), min_size=0, max_size=8)


def _record_or_none(dt, accel):
    try:
        return cd.GroundMotion("fuzz", dt, accel)
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc)
        return None


@FUZZ
@given(dt=RECORD_DT, accel=SAMPLES,
       new_dt=st.one_of(st.floats(allow_nan=True, allow_infinity=True), EDGE_FLOATS,
                        st.floats(1e-3, 2.0)))
def test_resample_gives_a_finite_record_within_the_original_range_or_a_value_error(
        dt, accel, new_dt):
    record = _record_or_none(dt, accel)
    if record is None:
        return
    assert_finite_record(record)
    try:
        out = cd.resample(record, new_dt)
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc)
        return
    assert_finite_record(out)
    assert out.dt == new_dt
    # Linear interpolation never leaves the range of the samples it joins.
    lo, hi = float(np.min(record.accel)), float(np.max(record.accel))
    assert np.all(out.accel >= lo) and np.all(out.accel <= hi)
    assert out.duration <= record.duration * (1 + 1e-9)


@FUZZ
@given(dt=RECORD_DT, accel=SAMPLES,
       pga=st.one_of(st.floats(allow_nan=True, allow_infinity=True), EDGE_FLOATS,
                     st.floats(1e-3, 3.0)))
def test_scale_to_pga_gives_the_requested_peak_or_a_value_error(dt, accel, pga):
    record = _record_or_none(dt, accel)
    if record is None:
        return
    try:
        out = cd.scale_to_pga(record, pga)
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc)
        return
    assert_finite_record(out)
    # The requested peak, to round-off of one multiplication and one division.
    assert out.pga == pytest.approx(pga * G, rel=1e-12)
    # Scaling keeps the shape: the same sample is the peak.
    assert np.argmax(np.abs(out.accel)) == np.argmax(np.abs(record.accel))


# --- the study parser -------------------------------------------------------------

VALUES = st.recursive(
    st.one_of(NUMBERS, st.integers(-2, 10 ** 10), st.booleans(),
              st.sampled_from(["paper", "momentum", "delay-aware", "zoh", "foh", "output",
                               "state", "elcentro", "kanai-tajimi", "file", "folder", "",
                               "amin-ang", "none", "sri", "*.AT2"])),
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.sampled_from(["geomspace", "linspace", "num",
                                                             "kind", "rise", "x"]),
                                            inner, max_size=3)),
    max_leaves=8)

GRID_KEYS = ["r_paper", "r", "alpha", "mass", "delay", "coupling", "law", "beta"]
STUDY_KEYS = ["name", "evaluation", "dt", "feedback", "lam", "tol", "chunk_cases", "speed"]
RECORD_KEYS = ["kind", "pga", "count", "seed", "s0", "omega_g", "zeta_g", "duration", "dt",
               "envelope", "name", "units", "path", "paths", "pattern"]


GOOD_DOCUMENT = {
    "study": {"name": "fuzz", "dt": 0.01},
    "grid": {"r_paper": [6e-7, 1e-6], "alpha": 4, "mass": 400, "delay": 0.0},
    "records": [{"kind": "elcentro", "pga": 0.3},
                {"kind": "kanai-tajimi", "count": 2, "seed": 1, "s0": 0.01, "duration": 5}],
}


@st.composite
def near_good_documents(draw):
    """A valid study with one to three values replaced: every key's checks are reached."""
    doc = {k: (dict(v) if isinstance(v, dict) else [dict(r) for r in v])
           for k, v in GOOD_DOCUMENT.items()}
    for _ in range(draw(st.sampled_from([0, 1, 1, 1, 2, 3]))):
        where = draw(st.sampled_from(["study", "grid", "records"]))
        if where == "records":
            table = doc["records"][draw(st.integers(0, 1))]
            keys = RECORD_KEYS
        else:
            table = doc[where]
            keys = STUDY_KEYS if where == "study" else GRID_KEYS
        # Half plausible values (in range, or at float64's edges), half anything.
        plausible = st.one_of(st.floats(1e-3, 1e3), st.integers(1, 5), EDGE_FLOATS,
                              st.lists(st.floats(1e-7, 10.0), min_size=1, max_size=3,
                                       unique=True))
        table[draw(st.sampled_from(keys))] = draw(
            plausible if draw(st.booleans()) else st.one_of(VALUES, NUMBERS))
    return doc


@st.composite
def study_documents(draw):
    if draw(st.booleans()):
        return draw(near_good_documents())
    doc = {}
    if draw(st.booleans()):
        doc["study"] = draw(st.dictionaries(st.sampled_from(STUDY_KEYS), VALUES, max_size=3))
    grid = {"r_paper": draw(st.one_of(VALUES, st.just([1e-6]))),
            "alpha": draw(st.one_of(VALUES, st.just(4)))}
    grid.update(draw(st.dictionaries(st.sampled_from(GRID_KEYS), VALUES, max_size=3)))
    doc["grid"] = grid
    recs = []
    for _ in range(draw(st.integers(0, 2))):
        rec = {"kind": draw(st.sampled_from(["elcentro", "kanai-tajimi", "file", "x"]))}
        rec.update(draw(st.dictionaries(st.sampled_from(RECORD_KEYS), VALUES, max_size=4)))
        recs.append(rec)
    doc["records"] = recs
    if draw(st.booleans()):
        doc["metrics"] = {"names": draw(VALUES)}
    return doc


@FUZZ
@given(doc=study_documents())
def test_study_parser_gives_a_finite_study_or_a_value_error(doc):
    try:
        study = Study.from_dict(doc)
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc)
        return
    event("accepted (a study)")
    for key in ("dt", "lam", "tol"):
        assert math.isfinite(getattr(study, key)) and getattr(study, key) > 0
    points = study.design_points()
    assert points
    for p in points:
        for x in (p.r_si, p.r_paper, p.alpha, p.mass, p.delay):
            assert math.isfinite(x)
        assert p.r_si > 0 and p.alpha > 0 and p.mass > 0 and p.delay >= 0


@FUZZ
@given(text=st.text(alphabet=st.sampled_from(list("[]{}=,.\"'#\n abr_pal0123e-+")),
                    max_size=80))
def test_study_file_text_gives_problems_or_a_study(text):
    path = _write("fuzz.toml", text)
    problems = validate_study(path)  # never raises: a list of one-line problems
    event("valid" if not problems else "problems listed")
    assert isinstance(problems, list)
    assert all(isinstance(p, str) and "\n" not in p for p in problems)


# --- structure files --------------------------------------------------------------------

#: Values a structure file's entries may hold: plausible, float64's edges, anything.
ENTRIES = st.one_of(st.floats(1e-2, 1e9), EDGE_FLOATS, NUMBERS, st.integers(-3, 10**6),
                    st.sampled_from(["1_0", "", None, True, [1.0]]))


@st.composite
def structure_documents(draw):
    """A shear building (or a matrix one) with some entries replaced, and sometimes too tall."""
    n = draw(st.one_of(st.integers(1, 6), st.sampled_from([0, 501, 2000])))
    floors = max(n, 0)

    def listed(good):
        values = [good] * floors
        for _ in range(draw(st.sampled_from([0, 0, 1, 2]))):
            if values:
                values[draw(st.integers(0, len(values) - 1))] = draw(ENTRIES)
        return values

    doc = {"mass": listed(1000.0)}
    if draw(st.booleans()) and floors <= 6:
        k = np.diag(np.full(floors, 4e6)) - np.diag(np.full(max(floors - 1, 0), 2e6), 1) \
            - np.diag(np.full(max(floors - 1, 0), 2e6), -1)
        doc["stiffness"] = [[float(x) for x in row] for row in k]
        if floors and draw(st.booleans()):
            i, j = draw(st.integers(0, floors - 1)), draw(st.integers(0, floors - 1))
            doc["stiffness"][i][j] = draw(ENTRIES)
    else:
        doc["storey_stiffness"] = listed(2e6)
    doc[draw(st.sampled_from(["damping_ratios", "rayleigh"]))] = (
        listed(0.02) if draw(st.booleans()) else {"modes": [1, 2], "ratios": [0.02, 0.02]})
    if draw(st.booleans()):
        doc["units"] = draw(st.sampled_from(["SI", "paper", "tonnes"]))
    if draw(st.booleans()):
        doc["amd"] = {"floor": draw(st.sampled_from([1, 2, 0, 9])), "alpha": draw(ENTRIES),
                      "mass": draw(st.sampled_from([40.0, 0.0, -1.0, 1e300]))}
    return doc


@settings(FUZZ, max_examples=max(EXAMPLES // 4, 10))  # a building a few ms each
@given(doc=structure_documents())
def test_structure_documents_give_a_finite_building_or_a_value_error(doc):
    from control_design.building_file import building_from_mapping

    try:
        with np.errstate(all="ignore"):  # the checks' own overflow is what they refuse
            building = building_from_mapping(doc, "fuzz.toml")
    except Exception as exc:  # noqa: BLE001
        assert_value_error(exc, Path("fuzz.toml"))
        if len(doc["mass"]) > 500:  # refused for its size, naming the limit
            assert "HPAMD_MAX_FLOORS" in str(exc)
        return
    event("accepted (a building)")
    n = len(doc["mass"])
    assert 1 <= n <= 500
    M, C, K = building.matrices()
    for A in (M, C, K):
        assert A.shape == (n, n) and np.all(np.isfinite(A))
        np.testing.assert_array_equal(A, A.T)
    # A building the toolbox accepts has positive floor masses and a definite K.
    assert np.all(np.diag(M) > 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)


# --- study chunks ----------------------------------------------------------------------------

MUTATIONS = ("none", "value", "nan", "key", "checksum", "no checksum", "column")


@settings(FUZZ, max_examples=max(EXAMPLES // 10, 10))  # a Parquet file each
@given(n=st.integers(1, 6), values=st.lists(NUMBERS, min_size=12, max_size=12),
       mutation=st.sampled_from(MUTATIONS), where=st.integers(0, 5))
def test_a_chunk_is_reused_only_as_written(n, values, mutation, where):
    # Whatever is changed in a chunk file after it was written, its rows are reused
    # exactly as they were written (the file unchanged) or not at all (with a note).
    import pyarrow as pa
    import pyarrow.parquet as pq

    from control_design.sweep.results import chunk_table, read_chunks

    folder = Path(tempfile.mkdtemp(dir=TMP))
    keys = [f"case{i:02d}" for i in range(n)]
    cols = {"a": np.array(values[:n]), "b": np.array(values[6:6 + n])}
    table = chunk_table(keys, cols)
    where %= n
    if mutation == "value":
        a = cols["a"].copy()
        with np.errstate(over="ignore"):  # the largest float's next is inf: changed too
            a[where] = np.nextafter(a[where], np.inf) if np.isfinite(a[where]) else 0.5
        table = table.set_column(1, "a", pa.array(a))
    elif mutation == "nan":
        a = cols["a"].copy()
        a[where] = np.nan if not np.isnan(a[where]) else 1.0
        table = table.set_column(1, "a", pa.array(a))
    elif mutation == "key":
        table = table.set_column(0, "case_key", pa.array(
            [k if i != where else "other" for i, k in enumerate(keys)], pa.string()))
    elif mutation == "checksum":
        table = table.replace_schema_metadata({b"hpamd_sha256": b"0" * 64})
    elif mutation == "no checksum":
        table = table.replace_schema_metadata(None)
    elif mutation == "column":
        table = table.append_column("c", pa.array(np.zeros(n)))
    path = folder / "chunk-0.parquet"
    pq.write_table(table, path)
    notes = []
    found = read_chunks(folder, set(keys) | {"other"}, ("a", "b"), notes)
    if mutation == "none":
        assert notes == [] and path.exists()
        assert sorted(found) == keys
        for i, k in enumerate(keys):
            for c in ("a", "b"):
                np.testing.assert_array_equal(found[k][c], cols[c][i])  # NaN == NaN here
    else:
        assert found == {} and len(notes) == 1 and "checksum" in notes[0]
        assert not path.exists()
