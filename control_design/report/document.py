"""``hpamd reproduce``: every table and figure of the paper, and the report.

The report is assembled from sections; each section is a function returning
Markdown (and writing its figures and CSV files into the output folder).
The whole output folder is written atomically.
"""

from __future__ import annotations

import functools
import shutil
import time
from collections.abc import Callable
from pathlib import Path

from ..constants import DEFAULT_DT, PAPER_TIME_SCALE, REPRODUCE_WORKERS
from ..files import (
    atomic_directory,
    atomic_files,
    check_replaceable_file,
    check_replaceable_folder,
    output_lock,
    owned_files,
    record_owned,
)
from ..progress import note
from ..records import check_time_scale
from ..studies.table2 import (
    TABLE2_DAMPING_ATOL,
    TABLE2_FREQUENCY_RTOL,
    best_dt,
    dt_study,
    dt_study_markdown,
    table2_cases,
    table2_markdown,
)
from .html import markdown_to_html
from .limits import SECTIONS as LIMITS_SECTIONS
from .response import SECTIONS as RESPONSE_SECTIONS
from .time_scale import SECTIONS as TIME_SCALE_SECTIONS

__all__ = ["reproduce", "SECTIONS"]

REGENERATE = "hpamd reproduce --out reproduce-out --update-docs docs/REPRODUCTION.md"


def _header(out: Path, progress: bool) -> str:
    return f"""# Reproduction of Wang, Lee and Chen, HP-AMD

This file is generated: `{REGENERATE}` (or `make docs`) writes it, together
with the figures and the CSV data behind them.  Paper values are copied from
the paper; ours are computed by this toolbox.  SI inside; R is quoted as
printed in the paper (kgf-based units, `R_SI = R_paper / 9.80665`).
"""


def _table2_section(out: Path, progress: bool) -> str:
    cases = table2_cases(dt=DEFAULT_DT)
    rows = dt_study()
    (out / "table2.md").write_text(table2_markdown(cases), encoding="utf-8")
    best = best_dt(rows)
    return f"""## Table II: closed-loop modes (m_a = 400 kg)

Regenerate with `hpamd table2` (or `hpamd table2 --json`).

{table2_markdown(cases)}
Evaluations of the same eq. (18) gain:

* **foh (eq. 20)**: the paper's idealised law, `u[k] = G D z[k]` inside the
  first-order-hold model with the same `z[k]` (an implicit law);
* **zoh (sampled data)**: the command computed at each sample and held over
  the sample, `z[k+1] = (e^(A_c Δt) + Γ G D) z[k]`;
* **continuous**: the same gain in continuous time, `A_c + B_c G D`.

The uncontrolled structure is the same in every column (Table I's matrices,
continuous-time eigenvalues).  With velocity feedback the AMD position has a
closed-loop pole at z = 1 (s = 0) and the AMD velocity one real pole; both are
reported apart (`hpamd modal`), not mixed into the table.

### Tolerances of the reproduction

The test suite checks the **zoh** column at Δt = 0.01 s against the paper for
all 15 controlled modes: frequency within ±{100 * TABLE2_FREQUENCY_RTOL:g} %
(relative) and damping within ±{100 * TABLE2_DAMPING_ATOL:g} percentage points.
Why these and not the paper's rounding (±0.005 Hz, ±0.005 %): the paper does
not state Δt nor how the law was sampled, and Table II is sensitive to both.
The foh and zoh columns, two readings of the same paper, differ by up to
5.7 percentage points (α = 4, mode 3); moving Δt by ±0.5 ms within the best
band below changes the zoh damping by up to about 1 point.  The tolerances sit
just above the deviation left at the best reading (largest: α = 4, mode 1
frequency, 1.53 against 1.49 Hz; α = 4 mode 2 damping, 22.9 against 21.3 %):
they were set from this reading, not before it.  They are well inside the
spread of the unstated choices, and tight enough to reject the other
readings (tested in `tests/test_table2.py`): the foh evaluation (eq. 20), the
momentum coupling, R used without the kgf conversion, and a Δt outside about
9.5-11 ms all fail them; Δt = 10.5 and 11 ms pass, as the sweep below shows.

## Choice of the sampling period

The paper does not state Δt.  Deviation of our closed-loop modes from
Table II (α = 1, 2, 4, all 15 controlled modes; pp = percentage points of
damping):

{dt_study_markdown(rows)}
The zoh evaluation is closest over a flat band Δt ≈ 9.5-11 ms (smallest RMS
damping deviation at Δt = {best['dt']:g} s: {100 * best['damping_rms_abs']:.2f} pp);
below it the modes are too heavily damped, above it the 27 Hz mode nears the
Nyquist frequency (at 20 ms it aliases to 23 Hz).  We take **Δt = 0.01 s**, a
round value inside the band, as the default (`--dt` changes it everywhere).
The foh evaluation (eq. 20) never gets closer than about 4 pp in damping at
any Δt: the paper's eigenvalues are better explained by a sampled-data
(held) implementation of its eq. (18) gain than by eq. (20) itself.
"""


#: The report's sections, in order.  Those of the paper's time-domain figures
#: take the record's time scale (``time_scale=``, see :func:`sections`).
SECTIONS: list[Callable[..., str]] = [_header, _table2_section, *TIME_SCALE_SECTIONS,
                                      *RESPONSE_SECTIONS, *LIMITS_SECTIONS]
_TIME_SCALED = (*TIME_SCALE_SECTIONS, *RESPONSE_SECTIONS)

#: The sections from the longest to the shortest (measured, about 4 s down to
#: 0.3 s; the others take less), the order in which the workers take them.
_LONGEST_FIRST = ("time_scale_section", "response_section", "alpha_section",
                  "robustness_section", "baselines_section", "delay_section",
                  "limits_section", "drift_section")


def _cost_rank(section) -> int:
    name = getattr(section, "func", section).__name__
    return _LONGEST_FIRST.index(name) if name in _LONGEST_FIRST else len(_LONGEST_FIRST)




def sections(time_scale: float = PAPER_TIME_SCALE) -> list[Callable[[Path, bool], str]]:
    """:data:`SECTIONS` with the time-domain ones bound to ``time_scale``."""
    return [functools.partial(s, time_scale=time_scale) if s in _TIME_SCALED else s
            for s in SECTIONS]


def _run_section(section, out: Path, progress: bool, i: int, n: int) -> str:
    name = getattr(section, "func", section).__name__.strip("_").replace("_", " ")
    note(f"reproduce: section {i}/{n}: {name}", progress)
    t0 = time.perf_counter()
    text = section(out, progress)
    note(f"reproduce: section {i}/{n}: {name} done in {time.perf_counter() - t0:.1f} s",
         progress)
    return text


def _start_worker(blas_threads: int | None) -> None:
    # A forked worker keeps the parent's BLAS setting; a spawned one sets it again.
    if blas_threads is not None:
        from threadpoolctl import threadpool_limits

        threadpool_limits(blas_threads)


def _run_sections(parts, out: Path, progress: bool, workers: int) -> list[str]:
    """The Markdown of every section, in order; ``workers`` processes run them at once.

    The sections are independent (each writes its own files into ``out``), so
    that two of them, with their figures, run side by side; the largest start
    first (:data:`_LONGEST_FIRST`).  ``workers=1`` runs them here, in order.
    """
    n = len(parts)
    if workers <= 1 or n < 2:
        return [_run_section(s, out, progress, i, n) for i, s in enumerate(parts, 1)]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from threadpoolctl import threadpool_info

    blas = [pool["num_threads"] for pool in threadpool_info()]
    # fork where there is one: the worker starts with the toolbox imported
    # (spawn would import numpy, scipy, python-control and matplotlib again).
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    order = sorted(range(n), key=lambda i: _cost_rank(parts[i]))
    with ProcessPoolExecutor(min(workers, n), mp_context=multiprocessing.get_context(method),
                             initializer=_start_worker,
                             initargs=(min(blas) if blas else None,)) as pool:
        futures = {i: pool.submit(_run_section, parts[i], out, progress, i + 1, n)
                   for i in order}
        return [futures[i].result() for i in range(n)]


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
        texts = _run_sections(sections(time_scale), tmp, progress, workers)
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
