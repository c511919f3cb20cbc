"""Study results: Parquet chunk files, the results table, CSV and summary outputs.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..exceptions import StudyError
from ..files import atomic_file
from ..metrics import GRID_METRIC_KEYS
from ..plotting.sweep import summary_plot
from .plan import PreparedStudy
from .spec import Study

__all__ = ['read_results', 'reduction_percentiles', 'chunk_checksum', 'chunk_table',
           'arrow_array', 'arrow_table']





#: The key of a chunk file's checksum in its Parquet schema metadata.
CHECKSUM_KEY = b"hpamd_sha256"

#: numpy's type of each fixed-width column type (by pyarrow type name).
_FIXED_WIDTH = {"double": np.float64, "int64": np.int64}


def arrow_array(values, type_name: str | None = None):
    """``values`` as a pyarrow array: ``string``, ``bool``, ``int64`` or ``double``.

    Built from its buffers: ``pa.array`` and ``pa.table`` import pandas when
    it is installed (pyarrow's pandas shim: 0.85 s here, paid by a study's
    client while its workers wait for their next chunks); ``from_buffers``
    does not.  NaN stays NaN (no nulls), as ``pa.array`` of a float array.

    Parameters
    ----------
    values : sequence or ndarray
        One column's values.
    type_name : {"string", "bool", "int64", "double"}, optional
        Default: inferred as ``pa.array`` does for str, bool, int and float
        values.

    Returns
    -------
    pyarrow.Array
    """
    import pyarrow as pa  # deferred on purpose: only studies write tables

    if type_name is None:
        kind = np.asarray(values).dtype.kind
        type_name = {"U": "string", "b": "bool", "i": "int64", "u": "int64"}.get(kind, "double")
    n = len(values)
    if type_name == "string":
        data = [str(v).encode() for v in values]
        offsets = np.zeros(n + 1, dtype=np.int32)
        np.cumsum([len(d) for d in data], out=offsets[1:])
        return pa.Array.from_buffers(pa.string(), n, [None, pa.py_buffer(offsets),
                                                      pa.py_buffer(b"".join(data))])
    if type_name == "bool":
        bits = np.packbits(np.asarray(values, dtype=bool), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), n, [None, pa.py_buffer(bits)])
    array = np.ascontiguousarray(values, dtype=_FIXED_WIDTH[type_name])
    return pa.Array.from_buffers(pa.type_for_alias(type_name), n, [None, pa.py_buffer(array)])


def arrow_table(columns: dict):
    """A pyarrow table of ``name -> pyarrow.Array`` (:func:`arrow_array`'s), in order.

    Parameters
    ----------
    columns : dict of str to pyarrow.Array

    Returns
    -------
    pyarrow.Table
    """
    import pyarrow as pa

    return pa.Table.from_arrays(list(columns.values()), names=list(columns))


def chunk_checksum(keys, columns: dict[str, np.ndarray]) -> str:
    """SHA-256 of a chunk: its case keys (each a hash of the case that made it) and
    every metric column, by name, as float64 bytes.

    Parameters
    ----------
    keys : sequence of str
        The chunk's case keys.
    columns : dict of str to ndarray
        Its metric columns, by name.

    Returns
    -------
    str
        Hexadecimal digest.
    """
    h = hashlib.sha256()
    h.update(b"hpamd study chunk\n")
    h.update("\n".join(keys).encode())
    for name in sorted(columns):
        h.update(f"\n{name}\n".encode())
        h.update(np.ascontiguousarray(columns[name], dtype="<f8").tobytes())
    return h.hexdigest()


def chunk_table(keys, columns: dict[str, np.ndarray]):
    """The Parquet table of a chunk, its checksum in the schema metadata.

    Parameters
    ----------
    keys : sequence of str
        The chunk's case keys.
    columns : dict of str to ndarray
        Its metric columns, by name.

    Returns
    -------
    pyarrow.Table
    """
    table = arrow_table({"case_key": arrow_array(list(keys), "string"),
                         **{k: arrow_array(v, "double") for k, v in columns.items()}})
    return table.replace_schema_metadata({CHECKSUM_KEY: chunk_checksum(keys, columns)})


def write_parquet(table, path: Path) -> None:
    import pyarrow.parquet as pq

    with atomic_file(path) as tmp:
        pq.write_table(table, tmp)


def read_chunks(folder: Path, wanted: set[str], columns: tuple[str, ...] = GRID_METRIC_KEYS,
                notes: list[str] | None = None) -> dict[str, dict]:
    """Rows of the finished chunks whose case keys are in ``wanted`` (metrics ``columns``).

    A chunk whose checksum does not match its content (edited, damaged, or
    written without one) is not reused: it is removed, so that its cases are
    computed again, and ``notes`` gets a line saying so.
    """
    import pyarrow.parquet as pq

    found: dict[str, dict] = {}
    if not folder.is_dir():
        return found
    for f in sorted(folder.glob("chunk-*.parquet")):
        if f.is_symlink():
            continue  # not a chunk this toolbox wrote: never read through a link
        try:
            t = pq.read_table(f)
        except Exception as exc:  # a foreign or damaged file: say which
            raise StudyError([f"{f}: unreadable result chunk ({exc}); delete it to "
                              f"recompute its cases"]) from None
        if "case_key" not in t.column_names or any(
                k not in t.column_names for k in columns):
            continue  # another results version: its keys cannot match anyway
        keys = t.column("case_key").to_pylist()
        every = {k: t.column(k).to_numpy(zero_copy_only=False).astype(float)
                 for k in t.column_names if k != "case_key"}
        stored = (t.schema.metadata or {}).get(CHECKSUM_KEY, b"").decode(errors="replace")
        if stored != chunk_checksum(keys, every):
            if notes is not None:
                notes.append(f"{f}: does not match its checksum (edited or damaged); its "
                             f"{len(keys)} cases are computed again")
            f.unlink(missing_ok=True)
            continue
        for i, key in enumerate(keys):
            if key in wanted and key not in found:
                found[key] = {k: float(every[k][i]) for k in columns}
    return found


def results_table(study, plan: PreparedStudy, done: dict):
    """The results table of a study: one row per case of ``plan``, metrics from ``done``.

    ``done`` maps a case key to its metrics (the uncontrolled cases included).
    """
    points, records, case_rows = plan.points, plan.records, plan.case_rows
    base_keys, radius, stable, point_loop = (plan.base_keys, plan.radius, plan.stable,
                                             plan.point_loop)

    n = len(case_rows)
    ip = np.array([c[1] for c in case_rows], dtype=int)
    ir = np.array([c[2] for c in case_rows], dtype=int)
    cols: dict[str, object] = {"case_key": arrow_array([c[0] for c in case_rows], "string")}
    pt_cols = {
        "r_paper": [p.r_paper for p in points], "r_si": [p.r_si for p in points],
        "alpha": [p.alpha for p in points], "mass_kg": [p.mass for p in points],
        "delay_s": [p.delay for p in points], "coupling": [p.coupling for p in points],
        "law": [p.law for p in points],
    }
    for axis in ("building", "amd_floor"):  # only when the grid names them
        if axis in study.grid:
            pt_cols[axis] = [getattr(p, axis) for p in points]
    for key, values in pt_cols.items():
        cols[key] = arrow_array([values[i] for i in ip])
    cols["feedback"] = arrow_array([study.feedback] * n, "string")
    cols["evaluation"] = arrow_array([study.evaluation] * n, "string")
    cols["dt_s"] = arrow_array(np.full(n, study.dt))
    cols["spectral_radius"] = arrow_array(np.array([radius[point_loop[i]] for i in ip]))
    cols["stable"] = arrow_array([stable[point_loop[i]] for i in ip], "bool")
    cols["record_index"] = arrow_array(ir)
    cols["record_name"] = arrow_array([records[i].motion.name for i in ir], "string")
    cols["record_source"] = arrow_array([records[i].source for i in ir], "string")
    cols["record_id"] = arrow_array([records[i].record_id for i in ir], "string")
    # Per record once, then per case by index (a record's PGA is a max over it).
    cols["record_pga_m_s2"] = arrow_array(np.array([r.motion.pga for r in records])[ir])
    cols["record_time_scale"] = arrow_array(np.array([r.motion.time_scale for r in records])[ir])
    cols["record_duration_s"] = arrow_array(np.array([r.motion.duration for r in records])[ir])
    if "intensity" in study.grid:  # the factor of the record's own peak
        cols["intensity"] = arrow_array(np.array([r.intensity for r in records])[ir])
    all_keys, structure_keys = study.metric_columns()
    nan_row = dict.fromkeys(all_keys, float("nan"))
    rows = [done.get(c[0], nan_row) for c in case_rows]
    base = [done[base_keys[(points[p].building, r)]] for p, r in zip(ip, ir, strict=True)]
    for key in study.metrics:
        cols[key] = arrow_array(np.array([r[key] for r in rows]))
    for key in study.metrics:
        if key in structure_keys:
            cols[f"uncontrolled_{key}"] = arrow_array(np.array([b[key] for b in base]))
    for key in study.metrics:
        if key in structure_keys:
            c = np.array([r[key] for r in rows])
            u = np.array([b[key] for b in base])
            with np.errstate(divide="ignore", invalid="ignore"):
                red = np.where(u != 0, 1.0 - c / u, np.nan)
            cols[f"reduction_{key}"] = arrow_array(red)
    return arrow_table(cols)


def reduction_percentiles(table, columns: int = 3) -> dict:
    """Median and 84th percentile of each reduction column per (α, R).

    Returns ``column -> α -> (R values, medians, 84th percentiles)`` for the
    first ``columns`` ``reduction_*`` columns; the percentiles are over
    records and every other swept parameter (m_a, delay, coupling) at the same
    (α, R), unstable designs (NaN) left out.

    Parameters
    ----------
    table : pyarrow.Table
        The results table (:func:`read_results`).
    columns : int, default 3
        Number of ``reduction_*`` columns summarised.

    Returns
    -------
    dict
        ``column -> α -> (R values, medians, 84th percentiles)``; reductions are
        fractions (dimensionless).
    """
    red_cols = [c for c in table.column_names if c.startswith("reduction_")][:columns]
    r = table.column("r_paper").to_numpy()
    alpha = table.column("alpha").to_numpy()
    out = {}
    for col in red_cols:
        vals = table.column(col).to_numpy(zero_copy_only=False)
        out[col] = {}
        for a in np.unique(alpha):
            pts = []
            for x in np.unique(r[alpha == a]):
                v = vals[(alpha == a) & (r == x)]
                v = v[np.isfinite(v)]
                if v.size:
                    pts.append((x, np.median(v), np.percentile(v, 84)))
            if pts:
                out[col][a] = tuple(np.array(c) for c in zip(*pts, strict=True))
    return out


def write_outputs(study: Study, out: Path, table, plot: bool) -> dict:
    import pyarrow.csv as pcsv

    files = {"parquet": out / "results.parquet", "csv": out / "results.csv"}
    write_parquet(table, files["parquet"])
    with atomic_file(files["csv"]) as tmp:
        pcsv.write_csv(table, tmp)
    if plot:
        files["summary"] = out / "summary.png"
        with atomic_file(files["summary"]) as tmp:
            summary_plot(reduction_percentiles(table), table.num_rows, tmp, title=study.name)
    return files


def read_results(out):
    """The results table of a study output folder (``pyarrow.Table``).

    Parameters
    ----------
    out : str or os.PathLike
        The study's output folder.

    Returns
    -------
    pyarrow.Table
        One row per case.
    """
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "results.parquet")
