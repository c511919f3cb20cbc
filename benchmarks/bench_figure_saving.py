"""CPU time of writing a report figure: ``save_figure`` against ``Figure.savefig``, in one run.

    python benchmarks/bench_figure_saving.py [--figures N] [--repeat N]

The first two write the same constrained-layout figure as a PNG at the
report's dpi (the same pixels, checked in the tests): ``Figure.savefig`` lays
the figure out in a draw that renders nothing and again in the drawing;
``control_design.report.tables.save_figure`` prints it on the Agg canvas,
laid out once.  The third is the same figure placed as the report's figures
are, with margins fixed in inches (``control_design.plotting.layout``) and
titles at a fixed height: nothing is measured before the drawing.  The best
of ``--repeat`` runs of each is kept; ratio > 1: the second side is faster.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from control_design.plotting.layout import TITLE_Y, Margins, figure_title, grid_figure
from control_design.report.tables import FIGURE_DPI, save_figure


def _figure(fixed: bool = False) -> Figure:
    if fixed:
        fig, axes = grid_figure((12, 4.0), 1, 3, Margins())
    else:
        fig = Figure(figsize=(12, 4.0), layout="constrained")
        axes = fig.subplots(1, 3)
    t = np.linspace(0, 30, 3000)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin((k + 1) * t) * np.exp(-t / 20), label=f"floor {k + 1}")
        ax.set(xlabel="time (s)", ylabel="drift (m)")
        ax.set_title(f"case {k + 1}", y=TITLE_Y if fixed else None)
        ax.legend()
    if fixed:
        figure_title(fig, "responses", fontsize=12)
    else:
        fig.suptitle("responses")
    return fig


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=int, default=10, help="figures per run (default 10)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each, best kept")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-figures-") as tmp:
        tmp = Path(tmp)
        sides = {
            "Figure.savefig": lambda: _figure().savefig(tmp / "a.png", dpi=FIGURE_DPI),
            "save_figure": lambda: save_figure(_figure(), tmp, "b.png"),
            "save_figure, fixed margins": lambda: save_figure(_figure(True), tmp, "c.png"),
        }
        best = dict.fromkeys(sides, float("inf"))
        for _ in range(args.repeat):
            for name, write in sides.items():
                start = time.process_time()
                for _ in range(args.figures):
                    write()
                best[name] = min(best[name], time.process_time() - start)
    print(f"{args.figures} figures, best of {args.repeat} (CPU s): "
          + ", ".join(f"{name} {t:.2f}" for name, t in best.items()))
    print(f"speed-up of save_figure over Figure.savefig: "
          f"{best['Figure.savefig'] / best['save_figure']:.2f}x")
    print(f"speed-up of fixed margins over constrained layout (both save_figure): "
          f"{best['save_figure'] / best['save_figure, fixed margins']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
