"""``hpamd reproduce``: every table and figure of the paper, and the report.

The report is assembled from sections (:class:`Section`): each runs the
studies it quotes (:mod:`control_design.studies.reproduction`) and hands
their results to its formatter in :mod:`control_design.report`, which returns
Markdown and writes the figures and CSV files into the output folder.  The
sections run side by side in worker processes; the whole output folder is
written atomically.
"""

from __future__ import annotations

import gc
import multiprocessing
import shutil
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..constants import PAPER_TIME_SCALE, REPRODUCE_WORKERS
from ..files import (
    atomic_directory,
    atomic_files,
    check_not_symlink,
    check_replaceable_file,
    check_replaceable_folder,
    output_lock,
    owned_files,
    record_owned,
)
from ..progress import note
from ..records import check_time_scale
from ..studies import reproduction
from .html import markdown_to_html
from .limits import (
    alpha_section,
    baselines_section,
    delay_section,
    drift_section,
    limits_section,
    robustness_section,
)
from .response import response_section
from .table2 import table2_section
from .time_scale import time_scale_section

__all__ = ["reproduce", "SECTIONS", "Section"]

REGENERATE = "hpamd reproduce --out reproduce-out --update-docs docs/REPRODUCTION.md"


def _header(results: None, out: Path) -> str:
    return f"""# Reproduction of Wang, Lee and Chen, HP-AMD

This file is generated: `{REGENERATE}` (or `make docs`) writes it, together
with the figures and the CSV data behind them.  Paper values are copied from
the paper; ours are computed by this toolbox.  SI inside; R is quoted as
printed in the paper (kgf-based units, `R_SI = R_paper / 9.80665`).
"""


@dataclass(frozen=True)
class Section:
    """One part of the report: the studies it quotes and the formatter of their results.

    ``compute(progress[, time_scale=])`` (:mod:`control_design.studies.reproduction`)
    returns the results; ``write(results, out)`` formats them as Markdown and
    writes their CSV files and figures into ``out``, computing nothing.
    ``time_scaled``: ``compute`` takes the record's time scale.

    Attributes
    ----------
    write : callable
        ``write(results, out)``: the section's Markdown.
    compute : callable, optional
        ``compute(progress[, time_scale=])``: its results; None for a section
        that quotes no study.
    time_scaled : bool, default False
        Whether ``compute`` takes the record's time scale.
    """

    write: Callable[[Any, Path], str]
    compute: Callable[..., Any] | None = None
    time_scaled: bool = False

    @property
    def name(self) -> str:
        return self.write.__name__.strip("_").replace("_", " ")

    def run(self, out: Path, progress: bool, time_scale: float = PAPER_TIME_SCALE) -> str:
        """The section's Markdown (its files written into ``out``).

        Parameters
        ----------
        out : pathlib.Path
            The report's folder.
        progress : bool
            Whether to show progress.
        time_scale : float, default 0.5
            The record's time scale (dimensionless).

        Returns
        -------
        str
            Markdown.
        """
        if self.compute is None:
            return self.write(None, out)
        kwargs = {"time_scale": time_scale} if self.time_scaled else {}
        return self.write(self.compute(progress, **kwargs), out)


#: The report's sections, in order.
SECTIONS: list[Section] = [
    Section(_header),
    Section(table2_section, reproduction.table2_results),
    Section(time_scale_section, reproduction.time_scale_evidence, time_scaled=True),
    Section(response_section, reproduction.response_results, time_scaled=True),
    Section(delay_section, reproduction.delay_results),
    Section(limits_section, reproduction.limits_results),
    Section(drift_section, reproduction.drift_results),
    Section(alpha_section, reproduction.alpha_results),
    Section(robustness_section, reproduction.robustness_results),
    Section(baselines_section, reproduction.baselines_results),
]

#: The sections from the longest to the shortest, the order in which the
#: workers take them (measured beside each other with two workers: 2.1 s,
#: 1.2-1.5 s and 1.1 s for the first three, 0.5 s down to 0.2 s for the
#: others; the rest take less).
_LONGEST_FIRST = ("response_section", "alpha_section", "time_scale_section",
                  "robustness_section", "limits_section", "baselines_section",
                  "delay_section", "drift_section")


def _cost_rank(section: Section) -> int:
    name = section.write.__name__
    return _LONGEST_FIRST.index(name) if name in _LONGEST_FIRST else len(_LONGEST_FIRST)


def _run_section(section: Section, out: Path, progress: bool, time_scale: float,
                 i: int, n: int) -> str:
    note(f"reproduce: section {i}/{n}: {section.name}", progress)
    t0 = time.perf_counter()
    text = section.run(out, progress, time_scale)
    note(f"reproduce: section {i}/{n}: {section.name} done in "
         f"{time.perf_counter() - t0:.1f} s", progress)
    return text


def _start_worker(blas_threads: int | None) -> None:
    # A forked worker keeps the parent's BLAS setting; a spawned one sets it again.
    if blas_threads is not None:
        from threadpoolctl import threadpool_limits

        threadpool_limits(blas_threads)


def _run_sections(parts: list[Section], out: Path, progress: bool, workers: int,
                  time_scale: float = PAPER_TIME_SCALE) -> list[str]:
    """The Markdown of every section, in order; ``workers`` processes run them at once.

    The sections are independent (each writes its own files into ``out``), so
    that two of them, with their figures, run side by side; the largest start
    first (:data:`_LONGEST_FIRST`).  ``workers=1`` runs them here, in order.
    """
    n = len(parts)
    if workers <= 1 or n < 2:
        return [_run_section(s, out, progress, time_scale, i, n)
                for i, s in enumerate(parts, 1)]
    from threadpoolctl import threadpool_info

    blas = [pool["num_threads"] for pool in threadpool_info()]
    # fork where there is one: the worker starts with the toolbox imported
    # (spawn would import numpy, scipy, python-control and matplotlib again).
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    order = sorted(range(n), key=lambda i: _cost_rank(parts[i]))
    # The objects alive now (the modules, mostly) are left out of every
    # collection until the workers are done: a forked worker's collections
    # would otherwise write to each of them, copying the pages it shares with
    # this process (0.2-0.3 s of system time in a run), and run longer.  Not
    # when the caller froze objects itself: unfreezing would free its own.
    ours = gc.get_freeze_count() == 0
    if ours:
        gc.freeze()
    try:
        with ProcessPoolExecutor(min(workers, n), mp_context=multiprocessing.get_context(method),
                                 initializer=_start_worker,
                                 initargs=(min(blas) if blas else None,)) as pool:
            futures = {i: pool.submit(_run_section, parts[i], out, progress, time_scale,
                                      i + 1, n) for i in order}
            return [futures[i].result() for i in range(n)]
    finally:
        if ours:
            gc.unfreeze()


def reproduce(out, docs_path=None, progress: bool = True,
              time_scale: float = PAPER_TIME_SCALE, workers: int = REPRODUCE_WORKERS) -> Path:
    """Run every section into ``out`` (replaced atomically) and return it.

    Parameters
    ----------
    out : path
        Output folder; written completely or left as it was.
    docs_path : path, optional
        Also write the report Markdown there (e.g. ``docs/REPRODUCTION.md``).
    progress : bool
        Show progress bars on the long sweeps.
    time_scale : float
        Time scale of the record in the paper's time-domain figures (default
        :data:`~control_design.constants.PAPER_TIME_SCALE`; 1: real time).
    workers : int
        Processes that run the sections side by side (default
        :data:`~control_design.constants.REPRODUCE_WORKERS`; 1: all in this
        process, one after the other).  The outputs do not depend on it.

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    time_scale = check_time_scale(time_scale)
    out = Path(out)
    # Refused before the long run, and again where each output is written.
    check_replaceable_folder(out)
    if docs_path is not None:
        docs_path = Path(docs_path)
        check_replaceable_file(docs_path)
    with atomic_directory(out) as tmp:
        texts = _run_sections(SECTIONS, tmp, progress, workers, time_scale)
        text = "\n".join(texts)
        (tmp / "REPRODUCTION.md").write_text(text, encoding="utf-8")
        (tmp / "REPRODUCTION.html").write_text(
            markdown_to_html(text, "Reproduction of Wang, Lee and Chen, HP-AMD"),
            encoding="utf-8")
    if docs_path is not None:
        _update_docs(docs_path, text, sorted((out / "figures").glob("*.png")))
    return out


def _update_docs(docs_path: Path, text: str, pngs: list[Path]) -> None:
    """Write the report to ``docs_path`` and its figures to the ``figures/`` folder beside it.

    The docs copy carries its figures, so that the committed report shows
    them without running anything.  Only files the toolbox wrote are
    replaced (a user's own figure in that folder is left alone; one of the
    same name refuses the update); the text and the figures are renamed
    into place together, after all of them are complete.
    """
    fig_dir = docs_path.parent / "figures"
    check_not_symlink(fig_dir, "figures folder")  # never written through a link
    with output_lock(fig_dir):
        targets = [docs_path] + [fig_dir / png.name for png in pngs]
        for target in targets:
            check_replaceable_file(target)
        stale = owned_files(fig_dir) - {png.name for png in pngs}
        with atomic_files(targets) as tmps:
            tmps[0].write_text(text, encoding="utf-8")
            for png, tmp in zip(pngs, tmps[1:], strict=True):
                shutil.copyfile(png, tmp)
        record_owned(docs_path.parent, [docs_path.name])
        record_owned(fig_dir, [png.name for png in pngs], replace=True)
        for name in stale:  # figures an earlier run wrote that this one does not
            (fig_dir / name).unlink(missing_ok=True)
