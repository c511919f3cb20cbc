"""The ``[[records]]`` tables of a study document: their kinds, keys and values."""

from __future__ import annotations

from ..records import units_factor
from ..synthetic import (
    ENVELOPES,
    KT_DEFAULT_OMEGA_G,
    KT_DEFAULT_ZETA_G,
    Envelope,
    KanaiTajimi,
)
from ..work_limits import limit
from .checks import Problems, check_number, check_unknown_keys, grid_values

__all__ = ["RECORD_KINDS", "RECORD_KEYS", "parse_record"]

RECORD_KINDS = ("elcentro", "file", "folder", "kanai-tajimi")

RECORD_KEYS = {
    "elcentro": ("kind", "pga", "time_scale"),
    "file": ("kind", "path", "paths", "units", "pga", "time_scale"),
    "folder": ("kind", "path", "pattern", "units", "pga", "time_scale"),
    "kanai-tajimi": ("kind", "count", "seed", "s0", "omega_g", "zeta_g", "duration", "dt",
                     "pga", "time_scale", "envelope", "name"),
}
ENVELOPE_KEYS = ("kind", "rise", "plateau_end", "decay")


def _parse_file_record(p: Problems, path: tuple, spec: dict, out: dict) -> None:
    """``kind = "file"``: one path or a list of them."""
    if ("path" in spec) == ("paths" in spec):
        p.add(path, "give exactly one of path and paths")
    else:
        paths = spec.get("paths", [spec.get("path")])
        if not isinstance(paths, list) or not paths or \
                not all(isinstance(x, str) and x for x in paths):
            p.add(path + ("paths" if "paths" in spec else "path",),
                  "must be a file path (or a non-empty list of them)")
        else:
            out["paths"] = paths


def _parse_folder_record(p: Problems, path: tuple, spec: dict, out: dict) -> None:
    """``kind = "folder"``: a folder and an optional glob pattern."""
    if not isinstance(spec.get("path"), str) or not spec["path"]:
        p.add(path + ("path",), "missing: the folder of the records")
    else:
        out["path"] = spec["path"]
    if "pattern" in spec:
        if isinstance(spec["pattern"], str) and spec["pattern"]:
            out["pattern"] = spec["pattern"]
        else:
            p.add(path + ("pattern",), "must be a glob pattern such as '*.AT2'")


def _parse_kanai_tajimi(p: Problems, path: tuple, spec: dict, out: dict, dt: float,
                        n_before: int) -> None:
    """``kind = "kanai-tajimi"``: seeded synthetic motions, their envelope and size."""
    if "count" not in spec:
        p.add(path, "missing key 'count' (number of motions)")
    else:
        x = check_number(p, path + ("count",), spec["count"], positive=True, integer=True)
        if x is not None:
            out["count"] = x
    if "seed" not in spec:
        p.add(path, "missing key 'seed' (synthetic motions must be seeded)")
    else:
        x = check_number(p, path + ("seed",), spec["seed"], nonneg=True, integer=True)
        if x is not None:
            out["seed"] = x
    if "s0" not in spec and "pga" not in spec:
        p.add(path, "give s0 (white-noise PSD, (m/s²)²·s/rad) or pga (g), or both")
    for key in ("s0", "omega_g", "zeta_g", "duration", "dt"):
        if key in spec:
            x = check_number(p, path + (key,), spec[key], positive=True)
            if x is not None:
                out[key] = x
    if "name" in spec:
        if isinstance(spec["name"], str) and spec["name"]:
            out["name"] = spec["name"]
        else:
            p.add(path + ("name",), "must be a non-empty string")
    if "envelope" in spec:
        env = spec["envelope"]
        epath = path + ("envelope",)
        if not isinstance(env, dict):
            p.add(epath, "must be a table, e.g. {kind = 'amin-ang', rise = 2, "
                         "plateau_end = 10, decay = 0.25}")
        else:
            check_unknown_keys(p, epath, env, ENVELOPE_KEYS)
            if env.get("kind", "amin-ang") not in ENVELOPES:
                p.add(epath + ("kind",), f"unknown envelope {env.get('kind')!r}; one of "
                                         f"{', '.join(map(repr, ENVELOPES))}")
            else:
                clean = {k: v for k, v in env.items() if k in ENVELOPE_KEYS}
                try:
                    Envelope(**({"kind": "amin-ang"} | clean))
                    out["envelope"] = clean
                except (TypeError, ValueError) as exc:
                    p.add(epath, str(exc))
    if len(p.items) == n_before:
        try:
            gen = KanaiTajimi(s0=out.get("s0", 1.0), duration=out.get("duration", 30.0),
                              dt=out.get("dt", dt), seed=out.get("seed", 0),
                              omega_g=out.get("omega_g", KT_DEFAULT_OMEGA_G),
                              zeta_g=out.get("zeta_g", KT_DEFAULT_ZETA_G))
        except ValueError as exc:
            p.add(path, str(exc))
        else:
            count = out["count"]
            samples = count * (gen.burn_in + gen.n_samples)
            if count > p.max_cases:
                p.over_limit(path + ("count",), f"count = {count} motions")
            elif samples > limit("samples"):
                p.over_limit(path + ("count",), f"count = {count} motions of "
                             f"{gen.burn_in} + {gen.n_samples} samples = {samples} samples",
                             "samples")


def parse_record(p: Problems, path: tuple, spec: dict, dt: float) -> dict | None:
    """A ``[[records]]`` table, checked: its kind's keys and values.

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    path : tuple
        The table's path in the document (``("records", i)``).
    spec : dict
        The table.
    dt : float
        The study's Δt (s), for a synthetic motion's default sampling.

    Returns
    -------
    dict or None
        The checked table (``pga`` and ``time_scale`` as lists); None if it has a
        problem.
    """
    kind = spec.get("kind")
    if kind not in RECORD_KINDS:
        p.add(path + ("kind",), "missing key 'kind'" if kind is None else
              f"unknown record kind {kind!r}; one of {', '.join(map(repr, RECORD_KINDS))}")
        return None
    n_before = len(p.items)
    check_unknown_keys(p, path, spec, RECORD_KEYS[kind])
    out = {"kind": kind}
    if "pga" in spec:
        if kind == "kanai-tajimi":
            x = check_number(p, path + ("pga",), spec["pga"], positive=True)
            out["pga"] = None if x is None else [x]
        else:
            out["pga"] = grid_values(p, path + ("pga",), spec["pga"], positive=True)
        big = [g for g in out["pga"] or () if not g <= limit("pga_g")]
        if big:
            p.over_limit(path + ("pga",), f"pga = {big[0]:g} g", "pga_g")
            out["pga"] = None
    if "time_scale" in spec:
        # The record's time axis times S, accelerations unchanged (records.scale_time).
        if kind == "kanai-tajimi":
            x = check_number(p, path + ("time_scale",), spec["time_scale"], positive=True)
            scales = None if x is None else [x]
        else:
            scales = grid_values(p, path + ("time_scale",), spec["time_scale"], positive=True)
        out["time_scale"] = None if scales is None else [float(x) for x in scales]
    if "units" in spec:
        try:
            units_factor(spec["units"])
            out["units"] = spec["units"]
        except ValueError as exc:
            p.add(path + ("units",), str(exc))
    if kind == "file":
        _parse_file_record(p, path, spec, out)
    elif kind == "folder":
        _parse_folder_record(p, path, spec, out)
    elif kind == "kanai-tajimi":
        _parse_kanai_tajimi(p, path, spec, out, dt, n_before)
    return out if len(p.items) == n_before else None
