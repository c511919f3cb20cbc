"""Closed-loop earthquake time histories, single and batched.

Every evaluation is a recursion of the form of eq. (19)::

    z[k] = A z[k-1] + F1 w[k] + F0 w[k-1],      z[0] = 0 (at rest),

with ``w`` the ground acceleration sampled at the controller's Δt:

* ``"foh"``: ``(A_u, E_1, E_0)`` of eqs. (20)-(22), the paper's idealised law;
* ``"zoh"``: ``(A_z, F_1, F_0)`` of :func:`~control_design.loops.zoh_closed_loop`,
  the sampled-data law with the command held over each sample (the default:
  it is the reading that matches Table II best);
* uncontrolled (``design=None``): the same first-order hold with ``G = 0``
  (both evaluations coincide).

The control force is ``u[k] = G D z[k]`` and the outputs (roof absolute
acceleration, strokes, drifts, hydraulic power) follow from ``z``, ``u`` and
``w`` at the samples.

The engine is chosen by the loop's size (:func:`~control_design.lifted.recursion`):
up to :data:`~control_design.lifted.LIFTED_MAX_STATES` states (the paper's
12) a *block-lifted* form of the recursion, the same arithmetic as the step
loop reorganised so that numpy does a handful of matrix products instead of
3,000 Python iterations of a 12 x 12 product; above it, whose cost grows as
n² per step, the step loop itself.
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .constants import DEFAULT_DT
from .deprecation import renamed
from .gain import GainDesign
from .heap import keep_heap
from .histories import BatchResponse, ResponseHistory
from .intersample import intersample_history, peak_substeps
from .lifted import LIFTED_MAX_STATES, UNSTABLE_RADIUS, lifted_operators, recursion
from .loops import DEFAULT_EVALUATION, RESPONSE_EVALUATIONS, recursion_matrices
from .metrics import peak_metrics, peak_metrics_of_batch, peak_metrics_on_grid, reductions
from .model import HPAMDModel
from .records import GroundMotion, as_record, resample, scale_time
from .threads import with_limited_blas_threads
from .validation import (
    check_choice,
    check_positive,
)

if TYPE_CHECKING:
    from .response_data import Response

__all__ = ["response_metrics", "batch_metrics", "BatchResponse", "simulate",
           "simulate_batch", "simulate_history", "ResponseHistory", "prepare_record"]


def _response_type():
    from .response_data import Response  # deferred: python-control, a former name

    return Response


__getattr__ = renamed(__name__, {}, loaders={
    "Response": (_response_type, "control_design.Response (control_design.response_data)")})


def prepare_record(record: GroundMotion | str, dt: float, time_scale: float = 1.0
                   ) -> GroundMotion:
    """The record, its time axis times ``time_scale``, at the controller's Δt.

    Linear interpolation only if the (scaled) step differs from ``dt``: when
    ``time_scale · record.dt == dt`` the controller sees the record's samples.

    Parameters
    ----------
    record : GroundMotion, str or path-like
        The record, or its name (``"elcentro"``) or file
        (:func:`~control_design.records.as_record`).
    dt : float
        The controller's sampling period (s).
    time_scale : float
        Factor on the record's time axis (default 1).

    Returns
    -------
    GroundMotion
    """
    record = scale_time(as_record(record), time_scale)
    dt = check_positive("dt", dt)
    if abs(record.dt - dt) <= 1e-9 * dt:
        return record
    return resample(record, dt)


@with_limited_blas_threads
def simulate(
    design: GainDesign | None,
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
    time_scale: float = 1.0,
) -> Response:
    """Earthquake response of one design (or of the uncontrolled structure).

    Parameters
    ----------
    design : GainDesign or None
        None: the uncontrolled structure of ``model``.
    record : GroundMotion, str or path-like
        Resampled to the design's Δt (or ``dt``) by linear interpolation if
        its own sampling period differs.
    evaluation : {"foh", "zoh"}
        Default ``"zoh"``.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None``; default 0.01 s.
    time_scale : float
        Multiply the record's time axis by this factor first, accelerations
        unchanged (:func:`~control_design.records.scale_time`); default 1.

    Returns
    -------
    Response
        A ``control.TimeResponseData``: :func:`simulate_history` as
        python-control's type.

    Raises
    ------
    ValueError
        If the closed loop is unstable (spectral radius above
        :data:`UNSTABLE_RADIUS`): for instance the zoh evaluation of a small R.
    """
    from .response_data import Response  # deferred: python-control for the user's object

    return Response(simulate_history(design, record, evaluation, model=model, dt=dt,
                                     time_scale=time_scale))


@with_limited_blas_threads
def simulate_history(
    design: GainDesign | None,
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
    time_scale: float = 1.0,
) -> ResponseHistory:
    """:func:`simulate`'s histories and signals as plain arrays, without python-control.

    The same parameters, arrays and errors as :func:`simulate`; a
    :class:`~control_design.histories.ResponseHistory`
    (``control_design.response_data.Response(history)`` is the ``Response``).
    For computations that need only histories and peaks, such as the studies.

    Parameters
    ----------
    design : GainDesign or None
        None: the uncontrolled structure of ``model``.
    record : GroundMotion, str or path-like
        The record, or its name or file; resampled to Δt if needed.
    evaluation : {"foh", "zoh"}
        Default ``"zoh"``.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None``; default 0.01 s.
    time_scale : float
        Factor on the record's time axis (default 1).

    Returns
    -------
    ResponseHistory
    """
    batch = simulate_batch([design], record, evaluation, model=model, dt=dt,
                           time_scale=time_scale)
    if not batch.stable[0]:
        raise ValueError(f"the {evaluation} closed loop is unstable (spectral radius "
                         f"{batch.spectral_radius[0]:.6f} > 1): increase R or reduce dt")
    return batch.history(0)


@with_limited_blas_threads
def simulate_batch(
    designs: Sequence[GainDesign | None],
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
    time_scale: float = 1.0,
) -> BatchResponse:
    """Earthquake responses of many designs at once.

    All designs share one sampling period (the record is resampled once).
    ``None`` entries are the uncontrolled structure of ``model``.  Unstable
    closed loops are not an error here: their histories are NaN and
    ``stable`` is False.  Memory is ``N x T x 12`` floats (300 MB for 1,000
    El Centro responses); :func:`control_design.response.batch_metrics` works
    in chunks instead.  ``time_scale`` multiplies the record's time axis
    first, as in :func:`simulate`.

    Parameters
    ----------
    designs : sequence of GainDesign or None
        Sharing one sampling period; None entries: the uncontrolled structure.
    record : GroundMotion, str or path-like
        The record, or its name or file; resampled once to Δt if needed.
    evaluation : {"foh", "zoh"}
        Default ``"zoh"``.
    model : HPAMDModel, optional
        For None entries.
    dt : float, optional
        For a batch of None entries only; default 0.01 s.
    time_scale : float
        Factor on the record's time axis (default 1).

    Returns
    -------
    BatchResponse
    """
    designs = list(designs)
    if not designs:
        raise ValueError("designs must not be empty")
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    keep_heap()  # the response's MiB-sized arrays reuse freed memory (control_design.heap)
    periods = {d.dt for d in designs if d is not None}
    if dt is not None:
        periods.add(check_positive("dt", dt))
    if len(periods) > 1:
        raise ValueError(f"designs must share one sampling period, got {sorted(periods)}")
    step = periods.pop() if periods else DEFAULT_DT
    rec = prepare_record(record, step, time_scale)
    if len(designs) == 1:
        A, F1, F0, K, radius, ops = _loop_of(designs[0], evaluation, model, step)
        A, F1, F0, K, radius = A[None], F1[None], F0[None], K[None], radius[None]
    else:
        ops = None
        mats = [recursion_matrices(d, evaluation, model=model, dt=step) for d in designs]
        A, F1, F0, K = (np.stack([m[i] for m in mats]) for i in range(4))
        radius = np.array([_spectral_radius(d, a) for d, a in zip(designs, A, strict=True)])
    stable = radius <= UNSTABLE_RADIUS
    with np.errstate(over="ignore", invalid="ignore"):  # unstable loops blow up
        states = recursion(A, F1, F0, rec.accel, ops=ops)
        states[~stable] = np.nan
        force = (np.matmul(states, K[:, :, None])[..., 0] if K.ndim == 2
                 else np.matmul(states, K.transpose(0, 2, 1)))
    models = [d.model if d is not None else model for d in designs]
    return BatchResponse(designs=designs, models=models, evaluation=evaluation,
                         record=rec, states=states, force=force, stable=stable,
                         spectral_radius=radius)


def _spectral_radius(design: GainDesign | None, A: np.ndarray) -> float:
    # The uncontrolled frame is stable by Table I; its free AMD is a Jordan
    # block at z = 1, whose computed eigenvalues are only √ε accurate.
    return 1.0 if design is None else float(np.max(np.abs(np.linalg.eigvals(A))))


#: The loops of the designs simulated one at a time most recently: a script
#: that runs one design under several records builds its loop once.
_LOOP_CACHE_SIZE = 8
_loop_cache: OrderedDict = OrderedDict()
_loop_cache_lock = threading.Lock()  # callers' threads may simulate at once


def _loop_of(design: GainDesign | None, evaluation: str, model: HPAMDModel | None,
             step: float) -> tuple:
    """``(A, F1, F0, K, radius, ops)`` of one design's recursion, kept for its next run.

    An entry is used only for the same objects with the same gain (a weak
    reference and the arrays' bytes), so a design changed in place is rebuilt.
    """
    owner = design if design is not None else model
    key = (id(owner), evaluation, step)
    stamp = (None if design is None else
             (design.gain.tobytes(), design.D.tobytes(), id(design.model), id(design.foh)))
    with _loop_cache_lock:
        entry = _loop_cache.get(key)
        if entry is not None and entry[0]() is owner and entry[1] == stamp:
            _loop_cache.move_to_end(key)
            return entry[2]
        # The oldest loop goes before the new one is built, so that the new
        # operators reuse its memory rather than fault in fresh pages.
        while len(_loop_cache) >= _LOOP_CACHE_SIZE:
            _loop_cache.popitem(last=False)
    A, F1, F0, K = recursion_matrices(design, evaluation, model=model, dt=step)
    radius = np.array(_spectral_radius(design, A))
    ops = (lifted_operators(A[None], F1[None], F0[None]) if A.shape[0] <= LIFTED_MAX_STATES
           else None)
    value = (A, F1, F0, K, radius, ops)
    try:
        ref = weakref.ref(owner)
    except TypeError:  # not weakly referable: not kept
        return value
    with _loop_cache_lock:
        _loop_cache[key] = (ref, stamp, value)
        while len(_loop_cache) > _LOOP_CACHE_SIZE:
            _loop_cache.popitem(last=False)
    return value


def _peaks(resp: Response | ResponseHistory, substeps: int) -> dict:
    if substeps == 1:
        return peak_metrics(resp)
    fine = intersample_history(resp, substeps)
    return peak_metrics_on_grid(fine.state_history, fine.force, fine.ground, fine.dt, resp.model,
                                controlled=resp.design is not None)


@with_limited_blas_threads
def response_metrics(resp: Response | ResponseHistory,
                     uncontrolled: Response | ResponseHistory | None = None,
                     peak_step: float | None = None) -> dict:
    """Metrics of a response, of the uncontrolled structure, and reductions.

    Parameters
    ----------
    resp : Response or ResponseHistory
        A controlled response.
    uncontrolled : Response or ResponseHistory, optional
        The uncontrolled structure under the same record (computed if
        omitted).
    peak_step : float, optional
        Take the peaks (and the SRI integral) on the grid ``peak_step``, which
        must divide Δt (:func:`~control_design.intersample.intersample_history`; zoh
        responses only);
        default: at the samples, every Δt.

    Returns
    -------
    dict
        ``{"controlled": {...}, "uncontrolled": {...}, "reduction": {...}}``
        with the keys :data:`PEAK_KEYS` in each.
    """
    if uncontrolled is None:
        uncontrolled = simulate_history(None, resp.record, resp.evaluation,
                                        model=resp.model, dt=resp.dt)
    n = peak_substeps(resp.dt, peak_step)
    ours, bare = _peaks(resp, n), _peaks(uncontrolled, n)
    return {"controlled": ours, "uncontrolled": bare, "reduction": reductions(ours, bare)}


@with_limited_blas_threads
def batch_metrics(
    designs: Sequence,
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    chunk_size: int = 64,
    progress=None,
    time_scale: float = 1.0,
) -> list[dict]:
    """:func:`peak_metrics` of many designs, simulated in chunks.

    Parameters
    ----------
    designs : sequence of GainDesign
        Sharing one sampling period.
    record : GroundMotion, str or path-like
    evaluation : {"foh", "zoh"}
    chunk_size : int
        Designs simulated at once (memory ``chunk_size x T x 12`` floats).
    progress : callable, optional
        Called with the number of designs done after each chunk (e.g. a
        ``tqdm`` bar's ``update``).
    time_scale : float
        Multiply the record's time axis by this factor first (default 1).

    Returns
    -------
    list of dict
        Keys :data:`PEAK_KEYS` and ``"stable"``; the metrics of an unstable
        closed loop are NaN.
    """
    designs = list(designs)
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    record = scale_time(as_record(record), time_scale)
    if designs and designs[0] is not None:
        record = prepare_record(record, designs[0].dt)
    out: list[dict] = []
    for start in range(0, len(designs), int(chunk_size)):
        chunk = designs[start:start + int(chunk_size)]
        out.extend(peak_metrics_of_batch(simulate_batch(chunk, record, evaluation)))
        if progress is not None:
            progress(len(chunk))
    return out
