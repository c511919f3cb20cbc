"""Helpers of the report sections: CSV files, figures and number formatting.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..constants import (
    ACTUATOR_CAPACITY_KGF,
    ACTUATOR_DYNAMIC_STROKE_M,
    ACTUATOR_PISTON_AREA_M2,
    ACTUATOR_STATIC_STROKE_M,
    ACTUATOR_SUPPLY_PRESSURE_PA,
    PAPER_CASES,
    PSI,
    TABLE_II,
)

#: The paper's actuator data (its section 2.1, from :mod:`control_design.constants`)
#: and the bare frame's first-mode damping (Table II), as the report's prose prints them.
PRINTED = {
    "capacity": f"{ACTUATOR_CAPACITY_KGF / 1000:g} t",
    "stroke": f"{100 * ACTUATOR_DYNAMIC_STROKE_M:g} cm",
    "static_stroke": f"{100 * ACTUATOR_STATIC_STROKE_M:g} cm",
    "mass_stroke": f"{100 * max(PAPER_CASES) * ACTUATOR_DYNAMIC_STROKE_M:g} cm",
    "area": f"{1e4 * ACTUATOR_PISTON_AREA_M2:g} cm²",
    "pressure": f"{ACTUATOR_SUPPLY_PRESSURE_PA / PSI:.0f} psi",
    "bare_damping": f"{100 * TABLE_II[None][1][0]:.2f} %",
}


def write_csv(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` as CSV, the first row's keys the header (floats to 10 digits).

    Parameters
    ----------
    path : pathlib.Path
        The file written.
    rows : list of dict
        The rows, each with the same keys.
    """
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v)
                             for k, v in row.items()})


def columns_csv(path: Path, columns: dict) -> None:
    """Write equal-length columns as CSV, their names the header (10 digits).

    Parameters
    ----------
    path : pathlib.Path
        The file written.
    columns : dict of str to array_like
        The columns, by name.
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], float) for n in names])
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.10g}" for v in row) + "\n")


#: Resolution of the report's PNG figures.
FIGURE_DPI = 110

#: zlib level of the PNG files.  The report's 14 figures, stored RGB, deflate
#: in 0.27 s at level 3 against 0.37 s at Pillow's default 6, into 1 % more
#: bytes: lines and flat fills leave a longer search little to find
#: (``python benchmarks/bench_figure_saving.py``).
PNG_COMPRESS_LEVEL = 3


def save_figure(fig, out: Path, name: str) -> str:
    """Write ``fig`` as ``out/figures/name`` (PNG at :data:`FIGURE_DPI`), its report link.

    The pixels are those of ``fig.savefig``; an opaque figure is stored
    without its alpha channel (RGB: a quarter fewer bytes to deflate, the same
    picture).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    out : pathlib.Path
        The report's folder.
    name : str
        The file's name.

    Returns
    -------
    str
        The link, relative to ``out``.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image, PngImagePlugin

    (out / "figures").mkdir(exist_ok=True)
    # savefig lays a constrained figure out in a whole draw that renders
    # nothing, then again in the drawing; drawing the Agg canvas lays it out
    # once: the same pixels for half the work.
    dpi, fig.dpi = fig.dpi, FIGURE_DPI
    try:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
    finally:
        fig.dpi = dpi
    height, width = rgba.shape[:2]
    if rgba[..., 3].min() == 255:
        # Pillow's decoder drops the alpha bytes while it reads the buffer (no copy in numpy).
        image = Image.new("RGB", (width, height))
        image.frombytes(rgba, "raw", "RGBX")
    else:
        image = Image.frombuffer("RGBA", (width, height), rgba, "raw", "RGBA", 0, 1)
    # The metadata and resolution that Matplotlib's own PNG writer records.
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, "
                              "https://matplotlib.org/")
    image.save(out / "figures" / name, format="png", pnginfo=info,
               dpi=(FIGURE_DPI, FIGURE_DPI), compress_level=PNG_COMPRESS_LEVEL)
    return f"figures/{name}"


def percent(x) -> str:
    """``x`` (a fraction) in whole percent; a dash for None or non-finite.

    Parameters
    ----------
    x : float or None
        The fraction.

    Returns
    -------
    str
    """
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.0f} %"


def number(x, fmt="{:.3g}") -> str:
    """``x`` formatted with ``fmt``; a dash for None or non-finite.

    Parameters
    ----------
    x : float or None
        The value.
    fmt : str, default "{:.3g}"
        The format.

    Returns
    -------
    str
    """
    return "–" if x is None or not np.isfinite(x) else fmt.format(x)


def deviation(ours, paper, kind: str) -> str:
    """Deviation of ours from the paper: points for fractions, % otherwise.

    Parameters
    ----------
    ours : float or None
        Our value.
    paper : float
        The paper's value.
    kind : str
        ``"frac"`` for a fraction, anything else for a value.

    Returns
    -------
    str
    """
    if ours is None or not np.isfinite(ours):
        return "–"
    if kind == "frac":
        return f"{100 * (ours - paper):+.0f} pp"
    return f"{100 * (ours / paper - 1):+.0f} %"
