"""Limits on the amount of work one input may ask for (docs/WORK_LIMITS.md).

Every input that sets an amount of work (time steps, samples, cases, delay
samples, file size, nesting) is checked against one of these limits *before*
the work starts, so that a typo such as ``--dt 1e-9`` is refused in a moment
instead of ending in a ``MemoryError`` minutes later.  Each limit has a
default sized for this toolbox's models (twelve states, records of minutes)
on a laptop, and an environment variable that raises it; studies also take
``--max-cases``.  The refusal is a ``ValueError`` naming the input, its value,
the limit and how to raise it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .constants import STANDARD_GRAVITY

__all__ = ["WorkLimit", "LIMITS", "limit", "check_count", "samples_over", "check_samples",
           "check_magnitude", "steps_in", "count_problem", "check_maximum", "matrix_mb",
           "floors_problem", "floor_count_problem", "PER_FLOOR_KEYS"]


@dataclass(frozen=True)
class WorkLimit:
    """One limit: its name, default, unit and the work it bounds.

    Attributes
    ----------
    name : str
        The limit's name, e.g. ``"steps"``.
    default : float
        Its value when the environment does not set it, in ``unit``.
    unit : str
        What it counts, e.g. ``"samples"``, ``"MB"``.
    bounds : str
        The work it bounds, in words.
    how : str, optional
        A command-line option that also raises it, e.g. ``"--max-cases"``.
    """

    name: str
    default: float
    unit: str
    bounds: str
    how: str = ""

    @property
    def variable(self) -> str:
        """The environment variable that sets it."""
        return f"HPAMD_MAX_{self.name.upper()}"

    def value(self) -> float:
        """The limit in force: the environment variable if set, else the default."""
        raw = os.environ.get(self.variable)
        if raw is None or not raw.strip():
            return self.default
        try:
            x = float(raw)
        except ValueError:
            x = math.nan
        if not (math.isfinite(x) and x > 0):
            raise ValueError(f"{self.variable} must be a positive number, got {raw!r}")
        return x

    def raise_hint(self) -> str:
        """How to raise the limit: its option, if any, and its environment variable."""
        return f"raise it with {self.how + ' or ' if self.how else ''}{self.variable}=..."


#: Every work limit, by name (the table of docs/WORK_LIMITS.md).
LIMITS: dict[str, WorkLimit] = {lim.name: lim for lim in (
    WorkLimit("steps", 2_000_000, "steps",
              "time steps of one response or co-simulation, and samples of one record "
              "after resampling (duration / Δt, duration / h)"),
    WorkLimit("samples", 50_000_000, "samples",
              "samples of all the records of one study, and of one batch of synthetic "
              "motions (count × (burn-in + duration / dt))"),
    WorkLimit("cases", 100_000, "cases",
              "design points × records of one study (and the values of one grid axis)",
              how="--max-cases"),
    WorkLimit("delay_samples", 100, "samples",
              "samples of a loop delay: ⌈τ/Δt⌉ for a sampled loop, ⌈τ/h⌉ for a "
              "co-simulated one (the delay line is part of the state)"),
    WorkLimit("substeps", 1000, "steps per sample",
              "communication steps per controller sample, Δt / h"),
    WorkLimit("record_mb", 64, "MB", "size of one record file (read line by line)"),
    WorkLimit("study_kb", 1024, "KB", "size of one study file"),
    WorkLimit("structure_kb", 16_384, "KB", "size of one structure file (a building)"),
    WorkLimit("nesting", 64, "levels", "nesting of arrays and tables in a study file"),
    WorkLimit("yaml_nodes", 100_000, "nodes",
              "nodes of a YAML study file with its aliases expanded"),
    WorkLimit("sample_rate_hz", 1e6, "Hz",
              "the controller's sampling rate 1/Δt: below Δt = 1 µs the discretised "
              "poles of the frame are too close to z = 1 for its modes to be told apart"),
    WorkLimit("floors", 500, "floors",
              "floors of one building (a structure file): its design and modal analysis "
              "cost the cube of it (500 floors: about 20 s, 0.7 GB)"),
    WorkLimit("matrix_mb", 1024, "MB",
              "memory of the matrices of one computation: a structure file's mass, "
              "damping and stiffness (3 n² values), a study's closed loops (3 order² "
              "values each), float64"),
    WorkLimit("pga_g", 1000, "g",
              "magnitude of a ground acceleration (a sample, a PGA, a synthetic "
              "motion's RMS): larger values overflow the energy metrics"),
)}


def limit(name: str) -> float:
    """The value in force of the limit ``name`` (see :data:`LIMITS`).

    Parameters
    ----------
    name : str
        A key of :data:`LIMITS`.

    Returns
    -------
    float
        The limit, in its unit.
    """
    return LIMITS[name].value()


def _fmt(x: float) -> str:
    return f"{int(x)}" if float(x).is_integer() and abs(x) < 1e18 else f"{x:g}"


def count_problem(name: str, count: float, what: str) -> str | None:
    """``"<count> <what>, over the limit of ... (raise it with ...)"``, or None within it.

    Parameters
    ----------
    name : str
        A key of :data:`LIMITS`.
    count : float
        What the input asks for, in the limit's unit.
    what : str
        What is counted, for the message.

    Returns
    -------
    str or None
    """
    lim = LIMITS[name]
    bound = lim.value()
    if count <= bound:  # NaN and inf are over any limit
        return None
    return (f"{_fmt(count)} {what}, over the limit of {_fmt(bound)} {lim.unit} "
            f"({lim.raise_hint()})")


def check_count(name: str, count: float, what: str, subject: str) -> None:
    """Raise unless ``count`` (of ``name``'s unit) is within the limit ``name``.

    ``subject`` says which input asks for it (``"--dt 1e-09"``,
    ``"[grid] r_paper"``); ``what`` what is counted (``"time steps"``).

    Parameters
    ----------
    name : str
        A key of :data:`LIMITS`.
    count : float
        What the input asks for, in the limit's unit.
    what : str
        What is counted, for the message.
    subject : str
        The input that asks for it, for the message.

    Raises
    ------
    ValueError
        Naming ``subject``, the count, the limit and how to raise it.
    """
    problem = count_problem(name, count, what)
    if problem:
        raise ValueError(f"{subject}: {problem}")


def check_maximum(subject: str, count: float, what: str, maximum: float, why: str) -> None:
    """Raise unless ``count`` is within a fixed ``maximum`` that no setting raises.

    ``why`` says where the maximum comes from (``"the FMUs' C core, HPAMD_MAX_DOF in
    hpamd_core.h"``), so that the message says how it could change.

    Parameters
    ----------
    subject : str
        The input that asks for it, for the message.
    count : float
        What the input asks for.
    what : str
        What is counted, for the message.
    maximum : float
        The fixed maximum.
    why : str
        Where the maximum comes from, for the message.

    Raises
    ------
    ValueError
        Naming ``subject``, the count, the maximum and ``why``.
    """
    if not (count <= maximum):
        raise ValueError(f"{subject}: {_fmt(count)} {what}, over the maximum of "
                         f"{_fmt(maximum)} ({why})")


def matrix_mb(count: float, order: float) -> float:
    """Megabytes of ``count`` float64 matrices of ``order`` x ``order`` (inf on overflow).

    Parameters
    ----------
    count : float
        Number of matrices.
    order : float
        Order of each (rows = columns).

    Returns
    -------
    float
        Size (MB).
    """
    return float(count) * float(order) ** 2 * 8 / 1e6


#: The per-floor keys of a structure file, the mass first (the one a refusal names).
PER_FLOOR_KEYS = ("mass", "stiffness", "storey_stiffness", "damping", "damping_ratios")


def floors_problem(doc: dict) -> tuple[tuple[str], str] | None:
    """``((key,), why)`` if a structure document's floors are over the limits, else None.

    The floors are the longest per-floor list, counted before any matrix is
    made; the limits are ``floors`` and ``matrix_mb`` on the three n x n matrices.

    Parameters
    ----------
    doc : dict
        The structure document, as parsed from its file.

    Returns
    -------
    tuple or None
        ``((key,), why)``, or None within the limits.
    """
    sizes = [(len(doc[key]), key) for key in PER_FLOOR_KEYS if isinstance(doc.get(key), list)]
    if not sizes:
        return None
    n, key = max(sizes, key=lambda size: size[0])  # the first of the largest
    problem = floor_count_problem(n)
    return ((key,), problem) if problem else None


def floor_count_problem(n: int) -> str | None:
    """Why ``n`` floors are over the limits, or None: the one check of a building's size.

    The limits are ``floors`` and ``matrix_mb`` on its three n x n matrices
    (mass, damping, stiffness); a structure file and a model built from
    arrays are held to them alike.

    Parameters
    ----------
    n : int
        The number of floors.

    Returns
    -------
    str or None
        What is over which limit and how to raise it, or None within them.
    """
    return (count_problem("floors", n, "floors")
            or count_problem("matrix_mb", matrix_mb(3, n),
                             f"MB for the mass, damping and stiffness matrices of {n} floors"))


def samples_over(duration: float, dt: float) -> float:
    """``floor(duration/dt) + 1`` as a float (inf when it overflows), without allocating.

    Parameters
    ----------
    duration : float
        Length of the history (s).
    dt : float
        Sampling interval (s).

    Returns
    -------
    float
        Number of samples.
    """
    n = duration / dt  # float arithmetic: inf, never an exception, when it overflows
    return math.floor(n + 1e-9) + 1.0 if math.isfinite(n) else math.inf


def steps_in(span: float, step: float, rtol: float = 1e-9) -> float:
    """``⌈span/step⌉`` (less ``rtol`` of round-off) as a float: inf when it overflows.

    Parameters
    ----------
    span : float
        The interval (s).
    step : float
        The step (s).
    rtol : float, default 1e-9
        Round-off allowed, relative to one step.

    Returns
    -------
    float
        Number of steps.
    """
    n = span / step
    return float(math.ceil(n - rtol)) if math.isfinite(n) else math.inf


def check_samples(subject: str, duration: float, dt: float, name: str = "steps") -> int:
    """The sample count of ``duration`` at ``dt``, refused over the limit ``name``.

    Parameters
    ----------
    subject : str
        The input that asks for the samples, for the message.
    duration : float
        Length of the history (s).
    dt : float
        Sampling interval (s).
    name : str, default "steps"
        A key of :data:`LIMITS`.

    Returns
    -------
    int
        Number of samples.
    """
    n = samples_over(duration, dt)
    check_count(name, n, f"samples ({duration:g} s at {dt:g} s)", subject)
    return int(n)


def check_magnitude(subject: str, value_m_s2: float) -> None:
    """Raise if an acceleration (m/s²) is over the ``pga_g`` limit (non-finite included).

    Parameters
    ----------
    subject : str
        The input, for the message.
    value_m_s2 : float
        The acceleration (m/s²).

    Raises
    ------
    ValueError
        Naming ``subject``, the value in g and the limit.
    """
    lim = LIMITS["pga_g"]
    bound = lim.value()
    g = abs(value_m_s2) / STANDARD_GRAVITY
    if not (g <= bound):
        raise ValueError(f"{subject}: {g:g} g, over the limit of {_fmt(bound)} g "
                         f"({lim.raise_hint()})")

