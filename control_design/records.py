"""Ground motions: the bundled El Centro record, file readers, resampling, scaling.

A :class:`GroundMotion` is a uniformly sampled ground acceleration in m/s²,
starting at t = 0.  Records come from

* the bundled El Centro 1940 N-S record (``load_record("elcentro")``),
* PEER NGA ``.AT2`` files (:func:`read_at2`),
* two-column (time, acceleration) text or CSV files (:func:`read_two_column`).

The controller runs at its own sampling period, so a record is brought to it
by :func:`resample` (linear interpolation: the record is then exactly the
piecewise-linear input that the first-order hold of eq. (3) assumes) and, if
wanted, scaled to a target peak ground acceleration by :func:`scale_to_pga`.

:func:`scale_time` compresses (S < 1) or stretches the time axis of a record,
accelerations unchanged, as a shaking table does for a reduced-scale model
(similitude with equal accelerations and length scale λ: S = √λ).  The
factor travels with the record (:attr:`GroundMotion.time_scale`) so that every
output naming the record can say which time axis it used.

Malformed files raise ``ValueError`` with the file name and line number.
"""

from __future__ import annotations

import math
import os
import re
from importlib import resources
from pathlib import Path

import numpy as np

from .constants import STANDARD_GRAVITY
from .ground_motion import GroundMotion, check_time_scale, scale_time
from .plausibility import plain_decimal_problem
from .validation import check_positive
from .work_limits import check_magnitude, check_samples, limit

__all__ = [
    "GroundMotion",
    "UNITS",
    "ELCENTRO_NAME",
    "ELCENTRO_ALIASES",
    "load_record",
    "as_record",
    "elcentro",
    "read_at2",
    "read_two_column",
    "resample",
    "scale_to_pga",
    "scale_time",
    "check_time_scale",
    "units_factor",
]

#: Acceleration units accepted by the readers -> factor to m/s².
UNITS: dict[str, float] = {
    "g": STANDARD_GRAVITY,
    "m/s2": 1.0,
    "m/s^2": 1.0,
    "m/s²": 1.0,
    "m/s/s": 1.0,
    "cm/s2": 0.01,
    "cm/s^2": 0.01,
    "cm/s²": 0.01,
    "cm/s/s": 0.01,
    "gal": 0.01,
}

ELCENTRO_NAME = "El Centro 1940 N-S"
#: Names of the bundled record accepted by :func:`load_record`.
ELCENTRO_ALIASES = ("elcentro", "el-centro", "el_centro")
_ELCENTRO_FILE = "elcentro_1940_ns.csv"

#: Largest relative deviation of one time step from the mean step that still
#: counts as uniform sampling (printed times carry a few digits only).
_UNIFORM_RTOL = 1e-3

#: Largest relative error of a scaled record's PGA (a few roundings of float64).
_PGA_RTOL = 1e-12


def units_factor(units: str) -> float:
    """Factor from ``units`` (see :data:`UNITS`, case-insensitive) to m/s².

    Parameters
    ----------
    units : str
        ``"g"``, ``"m/s2"``, ``"cm/s2"``, ``"gal"`` or a spelling of :data:`UNITS`.

    Returns
    -------
    float
        m/s² per unit.
    """
    key = str(units).strip().lower().replace(" ", "")
    if key not in UNITS:
        raise ValueError(f"units must be one of {', '.join(UNITS)}; got {units!r}")
    return UNITS[key]


def _read_lines(path: Path) -> list[str]:
    """The file's lines, refused before reading if it is over the ``record_mb`` limit."""
    max_bytes = int(limit("record_mb") * 1e6)
    try:
        with path.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > max_bytes:
                raise ValueError(f"{path}: {size / 1e6:.1f} MB, over the limit of "
                                 f"{max_bytes / 1e6:g} MB for a record file (raise it with "
                                 f"HPAMD_MAX_RECORD_MB=...)")
            # Bounded even when the size lies (a pipe, a growing file).
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise ValueError(f"{path}: over the limit of {max_bytes / 1e6:g} MB for a record file "
                         f"(raise it with HPAMD_MAX_RECORD_MB=...)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file ({exc.reason} at byte {exc.start})") from None
    return text.splitlines()


def _check_samples(accel: np.ndarray, lines: list[int], path: Path) -> None:
    """Refuse the first sample over the ``pga_g`` limit, naming its line."""
    big = np.flatnonzero(~(np.abs(accel) <= limit("pga_g") * STANDARD_GRAVITY))
    if big.size:
        i = int(big[0])
        check_magnitude(f"{path}, line {lines[i]}: acceleration", float(accel[i]))


def _parse_float(token: str, path: Path, lineno: int) -> float:
    try:
        value = float(token)
    except ValueError:
        raise ValueError(f"{path}, line {lineno}: not a number: {token!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}, line {lineno}: value is not finite: {token!r}")
    problem = plain_decimal_problem(token)  # float() reads "1_0" as ten
    if problem:
        raise ValueError(f"{path}, line {lineno}: {problem}")
    return value


def _units_from_header(header: str) -> str | None:
    # The acceleration column's name: "accel_g", "acc (m/s2)", "a [cm/s^2]".
    fields = [f for f in re.split(r"[,;\t]|\s{2,}", header.strip()) if f]
    if len(fields) < 2:
        fields = header.split()
    if len(fields) < 2:
        return None
    name = fields[-1].strip().lower()
    bracket = re.search(r"[\(\[]\s*([^\)\]]+?)\s*[\)\]]", name)
    candidates = [bracket.group(1)] if bracket else []
    candidates.append(name.rsplit("_", 1)[-1])
    for cand in candidates:
        key = cand.replace(" ", "")
        if key in UNITS:
            return key
    return None


def read_two_column(path, units: str | None = None, name: str | None = None) -> GroundMotion:
    """Read a two-column (time, acceleration) text or CSV file.

    Parameters
    ----------
    path : path-like
        Columns separated by commas, semicolons, tabs or spaces.  Lines
        starting with ``#`` and blank lines are ignored; one header line
        before the data is allowed.  Times must start anywhere, increase and
        be uniform (to 0.1 %); the first sample is taken as t = 0.
    units : str, optional
        Acceleration units, one of :data:`UNITS`.  Default: taken from the
        header's acceleration column (``accel_g``, ``acc (m/s2)``, ...); an
        error if the header does not say.
    name : str, optional
        Record name (default: the file name).

    Returns
    -------
    GroundMotion

    Raises
    ------
    ValueError
        Naming the file and line: no data, a non-numeric or non-finite
        value, a row without exactly two columns, time not increasing or not
        uniform, unknown or missing units.
    """
    path = Path(path)
    header: tuple[int, str] | None = None
    times: list[float] = []
    values: list[float] = []
    lines: list[int] = []
    for lineno, raw in enumerate(_read_lines(path), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f for f in re.split(r"[,;\s]+", line) if f]
        if not times and header is None and re.search(r"[a-df-zA-DF-Z]", line) \
                and not _looks_numeric(fields):
            header = (lineno, line)
            continue
        if len(fields) != 2:
            raise ValueError(f"{path}, line {lineno}: expected 2 columns (time, acceleration), "
                             f"got {len(fields)}")
        times.append(_parse_float(fields[0], path, lineno))
        values.append(_parse_float(fields[1], path, lineno))
        lines.append(lineno)
    if len(times) < 2:
        raise ValueError(f"{path}: no data (need at least 2 rows of time, acceleration; "
                         f"found {len(times)})")
    if units is None:
        units = _units_from_header(header[1]) if header is not None else None
        if units is None:
            where = f"line {header[0]}" if header is not None else "no header"
            raise ValueError(f"{path}: units of the acceleration not given and not found in "
                             f"the header ({where}); pass units (one of {', '.join(UNITS)})")
    try:
        factor = units_factor(units)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    t = np.asarray(times)
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(t)
    bad = np.flatnonzero(~np.isfinite(steps))
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}, line {lines[i]}: time step is not finite "
                         f"({times[i - 1]:g} s, then {times[i]:g} s)")
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}, line {lines[i]}: time does not increase "
                         f"({times[i - 1]:g} s, then {times[i]:g} s)")
    # The median step is the reference, so the message names the first line
    # that breaks the pattern rather than one skewed by it.
    typical = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - typical) > _UNIFORM_RTOL * typical)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}, line {lines[i]}: non-uniform time step "
                         f"{steps[i - 1]:g} s (typical step {typical:g} s)")
    dt = t[-1] / (t.size - 1) - t[0] / (t.size - 1)  # no overflow of t[-1] - t[0]
    with np.errstate(over="ignore"):
        accel = np.asarray(values) * factor
    _check_samples(accel, lines, path)
    try:
        return GroundMotion(name=name or path.name, dt=float(dt), accel=accel)
    except ValueError as exc:
        raise ValueError(f"{path}, line {lines[-1]}: {exc}") from None


def _looks_numeric(fields: list[str]) -> bool:
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return True


_AT2_NPTS = re.compile(r"NPTS\s*=\s*(\d+)", re.IGNORECASE)
_AT2_DT = re.compile(r"DT\s*=\s*([0-9.eE+-]+)", re.IGNORECASE)
# The older NGA layout: "  4000    .01000    NPTS, DT".
_AT2_OLD = re.compile(r"^\s*(\d+)\s+([0-9.eE+-]+)\s+NPTS\s*,\s*DT", re.IGNORECASE)


def read_at2(path, units: str | None = None, name: str | None = None) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` acceleration file.

    The format has four header lines (database, event and station, units,
    ``NPTS=..., DT=... SEC`` or the older ``npts dt NPTS, DT``) followed by
    the samples, several per line.

    Parameters
    ----------
    path : path-like
    units : str, optional
        Overrides the units stated on line 3 (``UNITS OF G`` or ``CM/S/S``).
    name : str, optional
        Record name (default: line 2 of the header, else the file name).

    Returns
    -------
    GroundMotion

    Raises
    ------
    ValueError
        Naming the file and line: a missing or malformed header, a
        non-numeric or non-finite sample, a sample count other than NPTS.
    """
    path = Path(path)
    lines = _read_lines(path)
    if len(lines) < 4:
        raise ValueError(f"{path}: no data (an AT2 file has 4 header lines and samples; "
                         f"found {len(lines)} lines)")
    spec = lines[3]
    old = _AT2_OLD.match(spec)
    if old:
        npts_s, dt_s = old.groups()
    else:
        npts_m, dt_m = _AT2_NPTS.search(spec), _AT2_DT.search(spec)
        if not (npts_m and dt_m):
            raise ValueError(f"{path}, line 4: expected 'NPTS= n, DT= dt SEC', "
                             f"got {spec.strip()!r}")
        npts_s, dt_s = npts_m.group(1), dt_m.group(1)
    npts = int(npts_s)
    dt = _parse_float(dt_s, path, 4)
    if units is None:
        unit_line = lines[2].upper()
        if "UNITS OF G" in unit_line or re.search(r"\bIN G\b", unit_line):
            units = "g"
        elif re.search(r"CM/S(EC)?/S(EC)?|CM/S(EC)?\^?2|\bGAL\b", unit_line):
            units = "cm/s2"
        else:
            raise ValueError(f"{path}, line 3: units not recognised in {lines[2].strip()!r}; "
                             f"pass units (one of {', '.join(UNITS)})")
    try:
        factor = units_factor(units)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if dt <= 0:
        raise ValueError(f"{path}, line 4: DT must be positive, got {dt:g}")
    values: list[float] = []
    sample_lines: list[int] = []
    last = 4
    for lineno, raw in enumerate(lines[4:], 5):
        for token in raw.split():
            values.append(_parse_float(token, path, lineno))
            sample_lines.append(lineno)
        if raw.strip():
            last = lineno
    if not values:
        raise ValueError(f"{path}: no data after the 4 header lines")
    if len(values) != npts:
        raise ValueError(f"{path}, line {last}: {len(values)} samples, header (line 4) "
                         f"says NPTS = {npts}")
    if npts < 2:
        raise ValueError(f"{path}, line {last}: {npts} sample; a record needs at least "
                         f"2 samples")
    if not math.isfinite(dt * (npts - 1)):
        raise ValueError(f"{path}, line 4: DT = {dt:g} s over NPTS = {npts} samples: the "
                         f"duration is not finite")
    with np.errstate(over="ignore"):
        accel = np.asarray(values) * factor
    _check_samples(accel, sample_lines, path)
    label = name or lines[1].strip() or path.name
    return GroundMotion(name=label, dt=dt, accel=accel)


def elcentro() -> GroundMotion:
    """The bundled El Centro 1940 N-S record (1,560 samples at 0.02 s, in m/s²)."""
    ref = resources.files("control_design") / "data" / _ELCENTRO_FILE
    with resources.as_file(ref) as path:
        record = read_two_column(path, units="g", name=ELCENTRO_NAME)
    return record


def load_record(spec: str = "elcentro", units: str | None = None,
                time_scale: float = 1.0) -> GroundMotion:
    """A ground motion by name or path.

    Parameters
    ----------
    spec : str
        ``"elcentro"`` for the bundled record, or the path of a ``.AT2``
        file or a two-column text/CSV file.
    units : str, optional
        Acceleration units of a file (see :func:`read_two_column`,
        :func:`read_at2`).  The bundled record is in g; other units for it
        are an error.
    time_scale : float
        Multiply the record's time axis by this factor (see
        :func:`scale_time`); default 1, the record in real time.

    Returns
    -------
    GroundMotion
    """
    factor = check_time_scale(time_scale)
    return scale_time(_load_unscaled(str(spec), units), factor)


def as_record(record: GroundMotion | str | os.PathLike) -> GroundMotion:
    """A :class:`GroundMotion` as given, or :func:`load_record` of a name or path.

    Every function that takes a record accepts the same: ``"elcentro"``, a
    file's path, or a :class:`GroundMotion`.

    Parameters
    ----------
    record : GroundMotion, str or path-like

    Returns
    -------
    GroundMotion

    Raises
    ------
    ValueError
        For anything else (naming the type given).
    """
    if isinstance(record, GroundMotion):
        return record
    if isinstance(record, str | os.PathLike):
        return load_record(os.fspath(record))
    raise ValueError(f"record must be a GroundMotion, a record's name ('elcentro') or a "
                     f"file's path; got {type(record).__name__}")


def _load_unscaled(spec: str, units: str | None) -> GroundMotion:
    if spec.strip().lower() in ELCENTRO_ALIASES:
        if units is not None and units_factor(units) != STANDARD_GRAVITY:
            raise ValueError(f"units {units!r}: the bundled El Centro record is in g")
        return elcentro()
    path = Path(spec)
    if not path.is_file():
        raise ValueError(f"record: {spec!r} is neither 'elcentro' nor an existing file")
    if path.suffix.lower() == ".at2":
        return read_at2(path, units=units)
    return read_two_column(path, units=units)


def resample(record: GroundMotion | str, dt: float) -> GroundMotion:
    """The record linearly interpolated at ``t = k·dt`` over its duration.

    Linear interpolation makes the resampled record the same
    piecewise-linear signal as the original when ``dt`` divides the
    original step, so the first-order hold of eq. (3) sees exactly the
    record.  A coarser ``dt`` skips the samples in between (and can miss
    the peak).

    Parameters
    ----------
    record : GroundMotion, str or path-like
        The record, or its name or file (:func:`as_record`).
    dt : float
        The new sampling period (s).

    Returns
    -------
    GroundMotion
    """
    record = as_record(record)
    dt = check_positive("dt", dt)
    # A tolerance of 1e-9 steps keeps the last sample when duration/dt is an
    # integer up to round-off; the count is checked before anything is allocated.
    n = check_samples(f"record {record.name!r} resampled at dt = {dt:g} s",
                      record.duration, dt)
    if n < 2:
        raise ValueError(f"dt = {dt:g} s is longer than the record ({record.duration:g} s)")
    t = dt * np.arange(n)
    return GroundMotion(name=record.name, dt=dt,
                        accel=np.interp(t, record.time, record.accel),
                        time_scale=record.time_scale)


def scale_to_pga(record: GroundMotion | str, pga_g: float) -> GroundMotion:
    """The record scaled so that its peak ground acceleration is ``pga_g`` (in g).

    Parameters
    ----------
    record : GroundMotion, str or path-like
        The record, or its name or file (:func:`as_record`).
    pga_g : float
        The peak ground acceleration wanted, in g (not m/s²).

    Returns
    -------
    GroundMotion
    """
    record = as_record(record)
    pga_g = check_positive("pga", pga_g)
    check_magnitude("pga", pga_g * STANDARD_GRAVITY)
    if record.pga == 0:
        raise ValueError(f"record {record.name!r} is zero everywhere; cannot scale its PGA")
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        factor = pga_g * STANDARD_GRAVITY / record.pga
        accel = record.accel * factor
    peak = float(np.max(np.abs(accel)))
    # The peak must come out as asked: a factor that overflows, or a target so
    # small that the samples become subnormal, would change the record's shape.
    target = pga_g * STANDARD_GRAVITY
    if not (math.isfinite(factor) and abs(peak - target) <= _PGA_RTOL * target):
        raise ValueError(f"pga = {pga_g!r} g: record {record.name!r} (PGA "
                         f"{record.pga / STANDARD_GRAVITY:g} g) cannot be scaled to it in "
                         f"float64 (the scaled peak would be {peak / STANDARD_GRAVITY:g} g)")
    return GroundMotion(name=f"{record.name} (PGA {pga_g:g} g)", dt=record.dt, accel=accel,
                        time_scale=record.time_scale)
