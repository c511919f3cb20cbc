"""The studies behind each section of the reproduction report (``hpamd reproduce``).

One function per section: it runs every study the section quotes and returns
their results; the section of the same name in :mod:`control_design.report`
formats them (Markdown, CSV, figures) and computes nothing.
:data:`control_design.report.document.SECTIONS` pairs the two.  Every
function takes ``progress`` (show progress on the long sweeps); those of the
paper's time-domain figures take ``time_scale`` too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..constants import DEFAULT_DT, PAPER_TIME_SCALE
from ..progress import progress_bar
from .alpha import AlphaStudy, LimitBinding, alpha_study, limit_binding
from .baselines import BaselineStudy, baseline_study, tmd_reductions
from .delay import DelayStudy, delay_study
from .drift import DriftStudy, drift_study
from .limits import LimitCases, limit_cases_study, reproduction_record
from .paper_response import ResponseStudy, response_study, response_study_steps
from .robustness import RobustnessStudy, paper_robustness_study
from .sri_account import DampingBound, damping_bound, sri_variants
from .table2 import Table2Case, best_dt, dt_study, table2_cases, table2_deviations
from .table2_readings import table2_readings
from .time_factor import TimeFactorSweep, figure_key_numbers, time_factor_sweep
from .time_scale import (
    ReadingResult,
    demands_reproduced,
    readings_study,
    sample_and_fine_reductions,
)

__all__ = ["Table2Results", "TimeScaleEvidence", "AlphaResults", "table2_results",
           "time_scale_evidence", "response_results", "delay_results", "limits_results",
           "drift_results", "alpha_results", "robustness_results", "baselines_results"]


@dataclass
class Table2Results:
    """Table II with each evaluation at ``dt``, and the Δt study with its best row.

    Attributes
    ----------
    dt : float
        Sampling interval of the evaluations (s).
    cases : list of Table2Case
        Table II's blocks with our modes.
    dt_rows : list of dict
        The Δt study's rows (:func:`~.table2.dt_study`).
    best : dict
        Its best row.
    deviations : dict
        Where the evaluations are farthest from Table II (:func:`~.table2.table2_deviations`).
    """

    dt: float
    cases: list[Table2Case]
    dt_rows: list[dict]
    best: dict
    deviations: dict


def table2_results(progress: bool = False, dt: float = DEFAULT_DT) -> Table2Results:
    """:func:`~.table2.table2_cases`, their deviations, :func:`~.table2.dt_study` (best Δt).

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.
    dt : float, default 0.01
        Sampling interval (s).

    Returns
    -------
    Table2Results
    """
    rows = dt_study()
    cases = table2_cases(dt=dt)
    return Table2Results(dt=dt, cases=cases, dt_rows=rows, best=best_dt(rows),
                         deviations=table2_deviations(cases))


@dataclass
class TimeScaleEvidence:
    """Every number of the section on the paper's ground motion.

    Attributes
    ----------
    time_scale : float
        The record's time scale the report adopts (dimensionless).
    results : list of ReadingResult
        The readings (:func:`~.time_scale.readings_study`), real time first,
        then the paper's time scale.
    sweep : TimeFactorSweep
        The time-factor sweep.
    keys : dict
        The figures' key numbers, by time scale.
    demands : tuple
        :func:`~.time_scale.demands_reproduced` of the readings.
    bounds : dict of str to DampingBound
        The SRI account's damping bound, by reading label.
    sri : dict of str to dict
        The SRI variants' reductions, by reading label.
    grid : dict of str to dict
        The roof-acceleration reductions at the samples and on the fine grid,
        by reading label (the first two readings).
    table2_rows : list of dict
        The Table II readings of :func:`~.table2_readings.table2_readings`.
    """

    time_scale: float
    results: list[ReadingResult]
    sweep: TimeFactorSweep
    keys: dict
    demands: tuple
    bounds: dict[str, DampingBound] = field(default_factory=dict)
    sri: dict[str, dict] = field(default_factory=dict)
    grid: dict[str, dict] = field(default_factory=dict)
    table2_rows: list[dict] = field(default_factory=list)


def time_scale_evidence(progress: bool = False,
                        time_scale: float = PAPER_TIME_SCALE) -> TimeScaleEvidence:
    """The readings of the record, the time-factor sweep, the SRI account, Table II readings.

    ``time_scale`` is the reading the report adopts (its figures); the
    readings themselves are always both, real time and the paper's scale.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.
    time_scale : float, default 0.5
        The record's time scale the report adopts (dimensionless).

    Returns
    -------
    TimeScaleEvidence
    """
    results = readings_study(time_scale=PAPER_TIME_SCALE)
    real, scaled = results[0], results[1]
    return TimeScaleEvidence(
        time_scale=time_scale, results=results, sweep=time_factor_sweep(),
        # The readings' paper quantities at these two time scales, not again.
        keys={s: figure_key_numbers(s, reading=r)
              for s, r in ((PAPER_TIME_SCALE, scaled), (1.0, real))},
        demands=demands_reproduced(results),
        bounds={r.reading.label: damping_bound(r.record) for r in (scaled, real)},
        sri={r.reading.label: sri_variants(r.responses, r.bare) for r in (scaled, real)},
        grid={r.reading.label: sample_and_fine_reductions(r) for r in results[:2]},
        table2_rows=table2_readings())


def response_results(progress: bool = False,
                     time_scale: float = PAPER_TIME_SCALE) -> ResponseStudy:
    """:func:`~.paper_response.response_study`, with a progress bar over its steps.

    Parameters
    ----------
    progress : bool, default False
        Whether to show the progress bar.
    time_scale : float, default 0.5
        The record's time scale (dimensionless).

    Returns
    -------
    ResponseStudy
    """
    with progress_bar(response_study_steps(), "efficiency curves", unit="step",
                      enabled=progress, leave=False) as bar:
        return response_study(time_scale, progress=bar.update)


def delay_results(progress: bool = False) -> DelayStudy:
    """:func:`~.delay.delay_study` with the report's cases.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    DelayStudy
    """
    return delay_study()


def limits_results(progress: bool = False) -> LimitCases:
    """:func:`~.limits.limit_cases_study` under the reproduction's record.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    LimitCases
    """
    return limit_cases_study(reproduction_record())


def drift_results(progress: bool = False) -> DriftStudy:
    """:func:`~.drift.drift_study` under the reproduction's record, 60 s of quiet after it.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    DriftStudy
    """
    return drift_study(reproduction_record(), pad_seconds=60.0)


@dataclass
class AlphaResults:
    """The α study, the limits binding at its best designs, a Den Hartog TMD's reductions.

    Attributes
    ----------
    study : AlphaStudy
        The α study.
    binding : LimitBinding
        The limits binding at its best designs.
    tmd : dict
        A Den Hartog TMD's reductions (fraction).
    """

    study: AlphaStudy
    binding: LimitBinding
    tmd: dict


def alpha_results(progress: bool = False) -> AlphaResults:
    """:func:`~.alpha.alpha_study` under the reproduction's record, its binding limits, a TMD.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    AlphaResults
    """
    record = reproduction_record()
    study = alpha_study(record)
    return AlphaResults(study=study,
                        binding=limit_binding(study, "roof_absolute_acceleration_peak_m_s2"),
                        tmd=tmd_reductions(record))


def robustness_results(progress: bool = False) -> RobustnessStudy:
    """:func:`~.robustness.paper_robustness_study` under the reproduction's record.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    RobustnessStudy
    """
    return paper_robustness_study(reproduction_record())


def baselines_results(progress: bool = False) -> BaselineStudy:
    """:func:`~.baselines.baseline_study` under the reproduction's record.

    Parameters
    ----------
    progress : bool, default False
        Accepted for the report's sections; this study shows no progress.

    Returns
    -------
    BaselineStudy
    """
    return baseline_study(reproduction_record())
