"""CPU time of writing a report figure: ``save_figure`` against Matplotlib's writers, in one run.

    python benchmarks/bench_figure_saving.py [--figures N] [--repeat N]
    python benchmarks/bench_figure_saving.py --report [--repeat N]

Five ways to write a figure of three axes of 3000-point curves as a PNG at the
report's dpi (the same pixels, checked in the tests):

* ``Figure.savefig``: a constrained-layout figure, laid out in a draw that
  renders nothing and again in the drawing;
* ``print_png``: the same figure on the Agg canvas, laid out once (RGBA,
  Pillow's default zlib level 6);
* ``save_figure``: the same again through
  ``control_design.report.tables.save_figure`` (an opaque figure stored RGB
  at zlib level 3);
* ``save_figure, fixed margins, all ticks``: the figure placed as the
  report's figures are, margins fixed in inches and titles at a fixed
  height, nothing measured before the drawing, but Matplotlib's default tick
  locator (ticks made for the round values just outside the view too);
* ``save_figure, fixed margins``: the report's figure as
  ``control_design.plotting.layout.grid_figure`` makes it (ticks only in
  the view).

The best of ``--repeat`` runs of each is kept; ratio > 1: the second side is faster.

With ``--report``, the 14 figures of ``hpamd reproduce`` instead: the report's
sections are run once (single-threaded) and each figure kept as it is handed
to ``save_figure`` (pickled, so that every run draws a fresh copy); then the
total CPU time to write all 14 with Matplotlib's ``print_png`` and Matplotlib's
default tick locator (the report's writer before), with ``save_figure`` and
that locator, and with ``save_figure`` as the report makes them.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import AutoLocator

from control_design.plotting.layout import (
    TITLE_Y,
    Margins,
    ViewTickLocator,
    figure_title,
    grid_figure,
)
from control_design.report.tables import FIGURE_DPI, save_figure


def _figure(fixed: bool = False, view_ticks: bool = True) -> Figure:
    if fixed:
        fig, axes = grid_figure((12, 4.0), 1, 3, Margins())
        if not view_ticks:
            for ax in axes:
                ax.xaxis.set_major_locator(AutoLocator())
                ax.yaxis.set_major_locator(AutoLocator())
    else:
        fig = Figure(figsize=(12, 4.0), layout="constrained")
        axes = fig.subplots(1, 3)
    t = np.linspace(0, 30, 3000)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin((k + 1) * t) * np.exp(-t / 20), label=f"floor {k + 1}")
        ax.set(xlabel="time (s)", ylabel="drift (m)")
        ax.set_title(f"case {k + 1}", y=TITLE_Y if fixed else None)
        ax.grid(True, alpha=0.3)
        ax.legend()
    if fixed:
        figure_title(fig, "responses", fontsize=12)
    else:
        fig.suptitle("responses")
    return fig


def _print_png(fig: Figure, path: Path) -> None:
    fig.dpi = FIGURE_DPI
    FigureCanvasAgg(fig).print_png(path)


def _report_figures(tmp: Path) -> dict[str, bytes]:
    """The figures of ``hpamd reproduce`` (name -> pickle), as its sections hand them over."""
    from control_design.report import document, tables
    from control_design.report import limits as report_limits
    from control_design.report import response as report_response
    from control_design.report import time_scale as report_time_scale

    figures = {}

    def keep(fig, out, name):
        figures[name] = pickle.dumps(fig)
        return tables.save_figure(fig, out, name)

    tmp.mkdir()
    modules = (report_response, report_limits, report_time_scale)
    for module in modules:
        module.save_figure = keep
    try:
        document._run_sections(document.SECTIONS, tmp, False, workers=1)
    finally:
        for module in modules:
            module.save_figure = tables.save_figure
    return figures


def _all_ticks(fig: Figure) -> Figure:
    """``fig`` with Matplotlib's default locator wherever the report's view-only one is."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if isinstance(axis.get_major_locator(), ViewTickLocator):
                axis.set_major_locator(AutoLocator())
    return fig


def report_main(repeat: int) -> int:
    with tempfile.TemporaryDirectory(prefix="bench-figures-") as tmp:
        tmp = Path(tmp)
        figures = _report_figures(tmp / "report")
        sides = {
            "print_png, all ticks": lambda name, fig: _print_png(
                _all_ticks(fig), tmp / f"a-{name}"),
            "save_figure, all ticks": lambda name, fig: save_figure(
                _all_ticks(fig), tmp / "b", name),
            "save_figure": lambda name, fig: save_figure(fig, tmp / "c", name),
        }
        for folder in ("b", "c"):
            (tmp / folder).mkdir()
        # Sides interleaved figure by figure, the best of each figure kept: a
        # busy machine slows all three alike.
        best = {(side, name): float("inf") for side in sides for name in figures}
        for _ in range(repeat):
            for name, blob in figures.items():
                for side, write in sides.items():
                    fig = pickle.loads(blob)
                    start = time.process_time()
                    write(name, fig)
                    best[side, name] = min(best[side, name], time.process_time() - start)
        best = {side: sum(best[side, name] for name in figures) for side in sides}
        size = {"print_png": sum((tmp / f"a-{name}").stat().st_size for name in figures),
                "save_figure": sum((tmp / "c" / "figures" / name).stat().st_size
                                   for name in figures)}
    print(f"the {len(figures)} figures of hpamd reproduce, best of {repeat} (CPU s): "
          + ", ".join(f"{side} {t:.2f}" for side, t in best.items()))
    for slow, fast in (("print_png, all ticks", "save_figure, all ticks"),
                       ("save_figure, all ticks", "save_figure"),
                       ("print_png, all ticks", "save_figure")):
        print(f"speed-up of {fast} over {slow}: {best[slow] / best[fast]:.2f}x "
              f"({best[slow] - best[fast]:.2f} s)")
    print(f"PNG bytes: print_png {size['print_png']}, save_figure {size['save_figure']} "
          f"({size['save_figure'] / size['print_png']:.2f}x)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=int, default=10, help="figures per run (default 10)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each, best kept")
    parser.add_argument("--report", action="store_true",
                        help="time the 14 figures of hpamd reproduce instead")
    args = parser.parse_args(argv)
    if args.report:
        return report_main(args.repeat)
    with tempfile.TemporaryDirectory(prefix="bench-figures-") as tmp:
        tmp = Path(tmp)
        sides = {
            "Figure.savefig": lambda: _figure().savefig(tmp / "a.png", dpi=FIGURE_DPI),
            "print_png": lambda: _print_png(_figure(), tmp / "b.png"),
            "save_figure": lambda: save_figure(_figure(), tmp, "c.png"),
            "save_figure, fixed margins, all ticks":
                lambda: save_figure(_figure(True, view_ticks=False), tmp, "d.png"),
            "save_figure, fixed margins": lambda: save_figure(_figure(True), tmp, "e.png"),
        }
        best = dict.fromkeys(sides, float("inf"))
        for _ in range(args.repeat):
            for name, write in sides.items():
                start = time.process_time()
                for _ in range(args.figures):
                    write()
                best[name] = min(best[name], time.process_time() - start)
        size = {name: (tmp / f).stat().st_size for name, f in
                (("print_png", "b.png"), ("save_figure", "figures/c.png"))}
    print(f"{args.figures} figures, best of {args.repeat} (CPU s): "
          + ", ".join(f"{name} {t:.2f}" for name, t in best.items()))
    for slow, fast in (("Figure.savefig", "print_png"), ("print_png", "save_figure"),
                       ("save_figure", "save_figure, fixed margins, all ticks"),
                       ("save_figure, fixed margins, all ticks", "save_figure, fixed margins"),
                       ("Figure.savefig", "save_figure, fixed margins")):
        print(f"speed-up of {fast} over {slow}: {best[slow] / best[fast]:.2f}x")
    print(f"PNG bytes: print_png {size['print_png']}, save_figure {size['save_figure']} "
          f"({size['save_figure'] / size['print_png']:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
