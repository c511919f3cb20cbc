"""Matplotlib summary figure of a study.
"""

from __future__ import annotations

import numpy as np

__all__ = ["summary_plot"]


def summary_plot(table, path, title: str = "") -> None:
    """Median and 84th percentile reductions against R, one line per α.

    One panel per reduction column of ``table``; the percentiles are over
    records and every other swept parameter (m_a, delay, coupling) at the
    same (α, R).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    red_cols = [c for c in table.column_names if c.startswith("reduction_")][:3]
    if not red_cols:
        red_cols = []
    r = table.column("r_paper").to_numpy()
    alpha = table.column("alpha").to_numpy()
    fig, axes = plt.subplots(1, max(1, len(red_cols)), figsize=(4.2 * max(1, len(red_cols)),
                                                                3.6), squeeze=False)
    labels = {"reduction_roof_absolute_acceleration_peak_m_s2": "roof acceleration",
              "reduction_roof_displacement_peak_m": "roof displacement",
              "reduction_sri": "SRI"}
    for ax, col in zip(axes[0], red_cols, strict=False):
        vals = table.column(col).to_numpy(zero_copy_only=False)
        for a in np.unique(alpha):
            pts = []
            for x in np.unique(r[alpha == a]):
                v = vals[(alpha == a) & (r == x)]
                v = v[np.isfinite(v)]  # unstable designs (NaN) are left out
                if v.size:
                    pts.append((x, np.median(v), np.percentile(v, 84)))
            if not pts:
                continue
            rs, med, p84 = (np.array(c) for c in zip(*pts, strict=True))
            line, = ax.semilogx(rs, 100 * med, "o-", label=f"α = {a:g} median")
            ax.semilogx(rs, 100 * p84, "--", color=line.get_color(),
                        label=f"α = {a:g} 84th pct")
        ax.set_xlabel("R (paper's units)")
        ax.set_ylabel(f"reduction of {labels.get(col, col[10:])} (%)")
        ax.grid(True, which="both", alpha=0.3)
    if red_cols:
        axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{title}: {table.num_rows} cases" if title else f"{table.num_rows} cases")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
