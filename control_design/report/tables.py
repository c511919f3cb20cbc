"""Helpers of the report sections: CSV files, figures and number formatting.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v)
                             for k, v in row.items()})


def columns_csv(path: Path, columns: dict) -> None:
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], float) for n in names])
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.10g}" for v in row) + "\n")


def save_figure(fig, out: Path, name: str) -> str:
    (out / "figures").mkdir(exist_ok=True)
    fig.savefig(out / "figures" / name, dpi=110)
    return f"figures/{name}"


def percent(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.0f} %"


def number(x, fmt="{:.3g}") -> str:
    return "–" if x is None or not np.isfinite(x) else fmt.format(x)


def deviation(ours, paper, kind: str) -> str:
    """Deviation of ours from the paper: points for fractions, % otherwise."""
    if ours is None or not np.isfinite(ours):
        return "–"
    if kind == "frac":
        return f"{100 * (ours - paper):+.0f} pp"
    return f"{100 * (ours / paper - 1):+.0f} %"
