"""The ground motions of a study: every ``[[records]]`` table loaded (or generated),
brought to the controller's Δt, scaled, and taken at every intensity of the grid.

An intensity ``s`` of ``[grid] intensity`` is the record times ``s`` (its peak
``s`` times its own, as ``hpamd evaluate`` takes intensities); each record at
each intensity is a record of the study, with its uncontrolled case.
"""

from __future__ import annotations

import fnmatch
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import StudyError
from ..records import GroundMotion, load_record, scale_to_pga
from ..response import prepare_record
from ..synthetic import KT_DEFAULT_OMEGA_G, KT_DEFAULT_ZETA_G, Envelope, KanaiTajimi
from ..work_limits import check_count

__all__ = ["StudyRecord", "record_id", "load_study_records", "kanai_tajimi_generator",
           "at_intensity"]


@dataclass(frozen=True)
class StudyRecord:
    """A ground motion of a study, at the controller's Δt and at one intensity.

    Attributes
    ----------
    motion : GroundMotion
        The samples, at the intensity.
    source : str
        Where it came from (``"elcentro"``, a path, ``"kanai-tajimi seed 1 #3"``).
    record_id : str
        Hash of the samples and Δt: the record's part of the case keys.
    intensity : float
        The factor of ``[grid] intensity`` the record was taken at (1: as loaded).
    """

    motion: GroundMotion
    source: str
    record_id: str
    intensity: float = 1.0


def record_id(motion: GroundMotion) -> str:
    """Hash of a motion's Δt and samples: its part of the case keys.

    Parameters
    ----------
    motion : GroundMotion
        The record.

    Returns
    -------
    str
        20 hexadecimal digits.
    """
    h = hashlib.sha256()
    h.update(np.float64(motion.dt).tobytes())
    h.update(np.ascontiguousarray(motion.accel, dtype="<f8").tobytes())
    return h.hexdigest()[:20]


def at_intensity(record: StudyRecord, intensity: float) -> StudyRecord:
    """A study record times ``intensity`` (itself at 1: the same case keys as without
    an intensity axis).

    Parameters
    ----------
    record : StudyRecord
        The record as loaded.
    intensity : float
        The factor (> 0).

    Returns
    -------
    StudyRecord
    """
    if intensity == 1.0:
        return record
    m = record.motion
    try:
        motion = GroundMotion(name=m.name, dt=m.dt, accel=m.accel * intensity,
                              time_scale=m.time_scale)
    except ValueError as exc:  # a peak over the pga_g work limit
        raise ValueError(f"at [grid] intensity {intensity:g}: {exc}") from None
    return StudyRecord(motion, record.source, record_id(motion), float(intensity))


def load_study_records(study) -> list[StudyRecord]:
    """Load, generate, resample and scale every record of a study, in study order, each
    at every intensity of its grid in turn.

    Parameters
    ----------
    study : Study
        The study.

    Returns
    -------
    list of StudyRecord

    Raises
    ------
    StudyError
        A missing file or folder, a folder without matching files, a
        malformed record (the reader's message, with the file and line).
    """
    intensities = study.grid.get("intensity", [1.0])
    out: list[StudyRecord] = []
    problems: list[str] = []
    for i, spec in enumerate(study.records):
        where = f"[[records]] #{i + 1} ({spec['kind']})"
        try:
            out.extend(at_intensity(r, s) for r in _load_one(study, spec)
                       for s in intensities)
            check_count("samples", sum(r.motion.n_samples for r in out),
                        "samples in the records so far", "the study's records")
        except (ValueError, OSError) as exc:
            line = study.record_lines[i] if i < len(study.record_lines) else None
            loc = f"{study.source}:{line}" if study.source and line else (study.source or
                                                                           "study")
            problems.append(f"{loc}: {where}: {exc}")
            if "HPAMD_MAX_SAMPLES" in str(exc):
                break  # loading more would only add to it
    if problems:
        raise StudyError(problems, study.source)
    return out


def _resolve(study, path: str) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else study.base_dir / p


def _scaled(study, motion: GroundMotion, source: str, pga,
            time_scales=None) -> list[StudyRecord]:
    timed = [prepare_record(motion, study.dt, s) for s in (time_scales or [1.0])]
    versions = [m if pga is None else scale_to_pga(m, g) for m in timed
                for g in (pga or [None])]
    return [StudyRecord(m, source, record_id(m)) for m in versions]


def _load_one(study, spec: dict) -> list[StudyRecord]:
    kind = spec["kind"]
    pga = spec.get("pga")
    if kind != "kanai-tajimi":
        return _load_recorded(study, spec, pga, spec.get("time_scale"))
    gen = kanai_tajimi_generator(spec, study.dt)
    motions = gen.motions(int(spec["count"]))
    return [r for i, m in enumerate(motions)
            for r in _scaled(study, m, f"kanai-tajimi seed {gen.seed} #{i}", None,
                             spec.get("time_scale"))]


def _load_recorded(study, spec: dict, pga, time_scales) -> list[StudyRecord]:
    kind = spec["kind"]
    if kind == "elcentro":
        return _scaled(study, load_record("elcentro"), "elcentro", pga, time_scales)
    if kind == "file":
        out = []
        for raw in spec["paths"]:
            path = _resolve(study, raw)
            if not path.is_file():
                raise ValueError(f"record file {str(path)!r} does not exist")
            out.extend(_scaled(study, load_record(str(path), units=spec.get("units")),
                               str(raw), pga, time_scales))
        return out
    folder = _resolve(study, spec["path"])  # kind "folder"
    if not folder.is_dir():
        raise ValueError(f"record folder {str(folder)!r} does not exist")
    pattern = spec.get("pattern", "*.AT2").lower()
    files = sorted(f for f in folder.iterdir()
                   if f.is_file() and fnmatch.fnmatch(f.name.lower(), pattern))
    if not files:
        raise ValueError(f"no file in {str(folder)!r} matches {pattern!r}")
    out = []
    for f in files:
        out.extend(_scaled(study, load_record(str(f), units=spec.get("units")),
                           str(Path(spec["path"]) / f.name), pga, time_scales))
    return out


def kanai_tajimi_generator(spec: dict, dt: float) -> KanaiTajimi:
    """The :class:`~control_design.synthetic.KanaiTajimi` of a ``[[records]]`` table.

    Parameters
    ----------
    spec : dict
        A checked table of kind ``"kanai-tajimi"``.
    dt : float
        The study's Δt (s): the motions' sampling period unless the table gives one.

    Returns
    -------
    KanaiTajimi
    """
    env = dict(spec.get("envelope", {"kind": "none"}))
    env.setdefault("kind", "amin-ang")
    pga = spec.get("pga")
    # Without s0 the motions are scaled to pga, so the level 1.0 is immaterial.
    return KanaiTajimi(
        s0=spec.get("s0", 1.0), omega_g=spec.get("omega_g", KT_DEFAULT_OMEGA_G),
        zeta_g=spec.get("zeta_g", KT_DEFAULT_ZETA_G),
        duration=spec.get("duration", 30.0), dt=spec.get("dt", dt),
        seed=spec.get("seed", 0), envelope=Envelope(**env),
        pga_g=None if pga is None else pga[0], name=spec.get("name", "kanai-tajimi"))
