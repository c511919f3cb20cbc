"""Parsing a study document: the ``[grid]``, ``[[records]]`` and ``[metrics]`` tables,
every problem at once, each naming its file, line and key (docs/STUDIES.md)."""

from __future__ import annotations

from pathlib import Path

from ..constants import DEFAULT_DT, PAPER_AMD_MASS_KG, r_paper_to_si
from ..hysteretic_response import DEFAULT_SUBSTEPS
from ..laws import DELAY_LAWS, delay_split
from ..loops import DEFAULT_EVALUATION
from ..metrics import FORMER_METRIC_KEYS, GRID_METRIC_KEYS
from ..model import COUPLINGS
from .buildings import parse_building_axes, study_metric_keys
from .checks import Problems, check_delays, check_unknown_keys, grid_values
from .record_tables import parse_record
from .size import check_loop_memory, check_study_size
from .spec import Study
from .study_table import METRICS_KEYS, TOP_KEYS, parse_study_table

__all__ = ["GRID_KEYS", "parse_study"]

#: The parameters a grid may sweep (exactly one of r_paper and r).
GRID_KEYS = ("r_paper", "r", "alpha", "mass", "delay", "coupling", "law", "building",
             "amd_floor", "intensity")


def _parse_grid(p: Problems, doc: dict, kw: dict, base_dir=None) -> dict[str, list]:
    """The [grid] table: name -> values, with the defaults of the keys left out."""
    grid_doc = doc.get("grid")
    grid: dict[str, list] = {}
    if not isinstance(grid_doc, dict):
        p.add(("grid",), "missing: a [grid] table naming at least r_paper (or r) and alpha"
              if grid_doc is None else "must be a table")
        grid_doc = {}
    check_unknown_keys(p, ("grid",), grid_doc, GRID_KEYS)
    axes, kw["buildings"] = parse_building_axes(p, grid_doc, base_dir)
    grid.update(axes)
    if ("r" in grid_doc) == ("r_paper" in grid_doc):
        p.add(("grid",), "give exactly one of r_paper (R as printed in the paper) and r (SI)")
    for key in ("r_paper", "r"):
        if key in grid_doc:
            v = grid_values(p, ("grid", key), grid_doc[key], positive=True)
            if v is not None and key == "r_paper" and min(map(r_paper_to_si, v)) <= 0:
                p.add(("grid", key), f"{min(v):g} is zero in SI (R_SI = R_paper / g underflows)")
            elif v is not None:
                grid[key] = v
    # With building files, m_a defaults to each file's AMD mass (None: resolved per building).
    defaults = {"alpha": None, "mass": [None if "building" in grid_doc else PAPER_AMD_MASS_KG],
                "delay": [0.0], "coupling": ["paper"], "law": ["paper"]}
    for key, default in defaults.items():
        if key not in grid_doc:
            if default is None:
                p.add(("grid",), f"missing key {key!r}")
            else:
                grid[key] = default
            continue
        v = grid_values(p, ("grid", key), grid_doc[key], text=key in ("coupling", "law"),
                         positive=key in ("alpha", "mass"), nonneg=key == "delay")
        if v is None:
            continue
        choices = {"coupling": COUPLINGS, "law": DELAY_LAWS}.get(key)
        if choices is not None:
            bad = [c for c in v if c not in choices]
            if bad:
                p.add(("grid", key), f"unknown {key} {bad[0]!r}; one of "
                                     f"{', '.join(map(repr, choices))}")
                continue
        if key == "delay" and kw.get("evaluation", DEFAULT_EVALUATION) != "zoh" \
                and any(d > 0 for d in v):
            p.add(("grid", key), "a loop delay needs [study] evaluation = 'zoh' (the foh "
                                 "law of eq. 20 is instantaneous)")
            continue
        if key == "delay":
            check_delays(p, ("grid", key), v, kw.get("dt", DEFAULT_DT))
        grid[key] = v
    if "intensity" in grid_doc:  # factors of each record's own peak
        v = grid_values(p, ("grid", "intensity"), grid_doc["intensity"], positive=True)
        if v is not None:
            grid["intensity"] = v
    _check_hysteretic(p, grid, kw)
    return grid


def _check_hysteretic(p: Problems, grid: dict, kw: dict) -> None:
    """What a building with ``[hysteresis]`` needs: the sampled loop (zoh) and delays of
    whole substeps (docs/HYSTERESIS.md)."""
    yielding = [name for name, b in kw["buildings"].items() if b.hysteresis is not None]
    if not yielding:
        return
    if kw.get("evaluation", DEFAULT_EVALUATION) != "zoh":
        p.add(("study", "evaluation"), f"building {yielding[0]!r} has [hysteresis]: its "
                                       f"response runs the sampled-data loop, 'zoh' only")
    dt = kw.get("dt", DEFAULT_DT)
    for d in grid.get("delay", []):
        try:
            fraction = delay_split(d, dt)[1] * kw.get("substeps", DEFAULT_SUBSTEPS) / dt
        except ValueError:  # a delay line over its limit: check_delays names it
            continue
        if abs(fraction - round(fraction)) > 1e-6:
            p.add(("grid", "delay"), f"delay = {d:g} s: building {yielding[0]!r} has "
                                     f"[hysteresis], whose response needs the delay's "
                                     f"fraction of a sample to be whole substeps of "
                                     f"dt / substeps; choose [study] substeps so that it is")
            return


def _parse_records(p: Problems, doc: dict, lines, dt: float) -> tuple[list[dict], list]:
    """The [[records]] tables, and the source line of each."""
    recs = doc.get("records")
    records: list[dict] = []
    record_lines: list = []
    if recs is None:
        p.add(("records",), "missing: at least one [[records]] table")
        recs = []
    elif not isinstance(recs, list) or not all(isinstance(r, dict) for r in recs):
        p.add(("records",), "must be an array of tables ([[records]])")
        recs = []
    elif not recs:
        p.add(("records",), "must name at least one record")
    for i, spec in enumerate(recs):
        path = ("records", i)
        record_lines.append((lines or {}).get(path))
        rec = parse_record(p, path, spec, dt)
        if rec is not None:
            records.append(rec)
    return records, record_lines


def _parse_metrics(p: Problems, doc: dict,
                   known: tuple[str, ...] = GRID_METRIC_KEYS) -> tuple[str, ...]:
    """The [metrics] table: the metric names, in the order of ``known`` (the study's
    columns, :data:`known` for the paper's frame)."""
    metrics = doc.get("metrics", {})
    names = known
    if not isinstance(metrics, dict):
        p.add(("metrics",), "must be a table")
        return names
    check_unknown_keys(p, ("metrics",), metrics, METRICS_KEYS)
    if "names" in metrics:
        v = metrics["names"]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            p.add(("metrics", "names"), "must be a non-empty list of metric names")
        else:
            bad = [x for x in v if x not in known]
            if bad:
                renamed = FORMER_METRIC_KEYS.get(bad[0])
                hint = f" (renamed {renamed!r})" if renamed else ""
                p.add(("metrics", "names"), f"unknown metric {bad[0]!r}{hint}; known: "
                                            f"{', '.join(known)}")
            elif len(set(v)) != len(v):
                p.add(("metrics", "names"), "repeats a metric")
            else:
                names = tuple(k for k in known if k in v)
    return names


def parse_study(doc, source, lines, base_dir,
                max_cases: int | None = None) -> tuple[list[str], Study | None]:
    """A parsed study document: (problems, study); the study is None if any problem.

    Parameters
    ----------
    doc : dict
        The parsed document (TOML or YAML).
    source : str or None
        The file it came from, for the messages.
    lines : dict or None
        ``key path -> line`` of the document's keys.
    base_dir : path-like or None
        Folder the relative paths start from (None: the working folder).
    max_cases : int, optional
        Bound on the cases and each grid axis (default: the ``cases`` work limit).

    Returns
    -------
    problems : list of str
        Every problem, each naming its file, line and key.
    study : Study or None
        The study; None if there is any problem.
    """
    p = Problems(source, lines, max_cases)
    if not isinstance(doc, dict):
        p.add((), "a study must be a table")
        return p.items, None
    check_unknown_keys(p, (), doc, TOP_KEYS)
    kw = parse_study_table(p, doc)
    grid = _parse_grid(p, doc, kw, base_dir)
    records, record_lines = _parse_records(p, doc, lines,
                                           kw.get("dt", DEFAULT_DT))
    floors = max([b.n_floors for b in kw["buildings"].values()], default=5)
    yielding = any(b.hysteresis is not None for b in kw["buildings"].values())
    names = _parse_metrics(p, doc, study_metric_keys(floors, yielding)[0])
    if not p.items:
        check_study_size(p, grid, records,
                         Path(base_dir) if base_dir is not None else Path.cwd())
    if not p.items:
        check_loop_memory(p, grid, kw["buildings"], kw.get("dt", DEFAULT_DT))
    if p.items:
        return p.items, None
    name = kw.pop("name", Path(source).stem if source else "study")
    study = Study(name=name, grid=grid, records=records, metrics=names, source=source,
                  base_dir=Path(base_dir) if base_dir is not None else Path.cwd(),
                  record_lines=record_lines, **kw)
    return [], study
