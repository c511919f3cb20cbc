"""The ``[study]`` table of a study document, and the study's plausibility warnings."""

from __future__ import annotations

from ..files import plain_name_problem
from ..gain import FEEDBACKS
from ..loops import RESPONSE_EVALUATIONS
from ..plausibility import dt_warning, nyquist_warning, pga_warning, range_warning
from .buildings import PAPER_BUILDING
from .checks import Problems, check_number, check_unknown_keys

__all__ = ["STUDY_KEYS", "TOP_KEYS", "METRICS_KEYS", "DEFAULT_CHUNK_CASES",
           "parse_study_table", "study_warnings"]

STUDY_KEYS = {
    "name": "a name for reports (default: the file's stem)",
    "description": "free text",
    "evaluation": "'zoh' (default) or 'foh'",
    "dt": "controller sampling period in s (default 0.01)",
    "feedback": "'output' (default) or 'state'",
    "lam": "step factor of the gain iteration (default 1)",
    "tol": "tolerance of the gain iteration (default 1e-10)",
    "chunk_cases": "cases per chunk file and task (default 256)",
    "substeps": "substeps per sample of a hysteretic building's response (default 10)",
}
TOP_KEYS = ("study", "grid", "records", "metrics")
METRICS_KEYS = ("names",)
DEFAULT_CHUNK_CASES = 256


def parse_study_table(p: Problems, doc: dict) -> dict:
    """The ``[study]`` table: keyword arguments of :class:`~control_design.sweep.Study`.

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    doc : dict
        The study document.

    Returns
    -------
    dict
        The keys given, checked (those with a problem left out).
    """
    st = doc.get("study", {})
    if not isinstance(st, dict):
        p.add(("study",), "must be a table")
        st = {}
    check_unknown_keys(p, ("study",), st, tuple(STUDY_KEYS))
    kw: dict = {}
    if "name" in st:
        if isinstance(st["name"], str) and st["name"].strip():
            problem = plain_name_problem(st["name"].strip())
            if problem:
                p.add(("study", "name"), f"{problem}, got {st['name']!r}")
            else:
                kw["name"] = st["name"].strip()
        else:
            p.add(("study", "name"), f"must be a non-empty string, got {st['name']!r}")
    if "description" in st:
        if isinstance(st["description"], str):
            kw["description"] = st["description"]
        else:
            p.add(("study", "description"), "must be a string")
    for key, choices in (("evaluation", RESPONSE_EVALUATIONS), ("feedback", FEEDBACKS)):
        if key in st:
            if st[key] in choices:
                kw[key] = st[key]
            else:
                p.add(("study", key), f"must be one of {', '.join(map(repr, choices))}; "
                                      f"got {st[key]!r}")
    for key in ("dt", "lam", "tol"):
        if key in st:
            x = check_number(p, ("study", key), st[key], positive=True)
            if x is not None:
                kw[key] = x
    for key in ("chunk_cases", "substeps"):
        if key in st:
            x = check_number(p, ("study", key), st[key], positive=True, integer=True)
            if x is not None:
                kw[key] = x
    return kw


def study_warnings(study) -> list[str]:
    """The study's plausibility warnings (docs/WORK_LIMITS.md): Δt, PGAs, α, m_a and
    each building's modes against the Nyquist frequency of Δt.

    Parameters
    ----------
    study : Study
        The study.

    Returns
    -------
    list of str
        One line per warning, each naming the file and key.
    """
    where = study.source or "study"
    out = [dt_warning(study.dt, f"{where}: [study] dt")]
    for i, spec in enumerate(study.records):
        out += [pga_warning(g, f"{where}: [[records]] #{i + 1} pga")
                for g in spec.get("pga") or ()]
    out += [range_warning("alpha", a, f"{where}: [grid] alpha") for a in study.grid["alpha"]]
    out += [range_warning("amd_mass", m, f"{where}: [grid] mass")
            for m in study.grid["mass"] if m is not None]
    for name in study.grid.get("building", [PAPER_BUILDING]):
        M, _, K = study.building(name).matrices()
        out.append(nyquist_warning(M, K, study.dt, f"{where}: [grid] building {name!r}",
                                   "[study] dt"))
    return list(dict.fromkeys(w for w in out if w))
