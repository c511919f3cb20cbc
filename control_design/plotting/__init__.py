"""Matplotlib figures (no computation): the paper's figures, the limits studies, a study summary."""

from .limits import (
    alpha_figure,
    baselines_figure,
    delay_figure,
    drift_figure,
    limits_figure,
)
from .paper import (
    efficiency_figure,
    figure4,
    figure5,
    figure6,
    figure7,
    figure8,
    figure9,
    figure10,
    figure11,
)
from .sweep import summary_plot
from .time_scale import time_factor_figure

__all__ = ["summary_plot", "delay_figure", "limits_figure", "drift_figure", "alpha_figure",
           "baselines_figure", "efficiency_figure", "figure4", "figure5", "figure6", "figure7",
           "figure8", "figure9", "figure10", "figure11", "time_factor_figure"]
