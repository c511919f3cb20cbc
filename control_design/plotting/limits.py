"""Matplotlib figures of the limits studies (delay, limits, drift, α, baselines).

Like :mod:`control_design.plotting.paper`: :class:`matplotlib.figure.Figure` built
directly (no pyplot), one function per figure, each returning the figure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..constants import ACTUATOR_CAPACITY_KGF, newton_to_kgf
from .layout import TITLE_Y, Margins, figure_title, grid_figure

__all__ = [
    "delay_figure",
    "limits_figure",
    "drift_figure",
    "alpha_figure",
    "baselines_figure",
]

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
_TITLES = {
    "roof_absolute_acceleration_peak_m_s2": "peak roof absolute acceleration",
    "roof_displacement_peak_m": "peak roof displacement",
    "sri": "SRI",
}
# Margins (inches) of the rows of three panels: room for their tick labels and titles.
_MARGINS_1X3 = Margins(left=0.56, right=0.06, wspace=0.7)


def delay_figure(sweeps: Sequence) -> Figure:
    """First-mode damping, least damping and spectral radius against τ/Δt.

    Parameters
    ----------
    sweeps : sequence of DelaySweep
        One sweep per (design, law).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = grid_figure((13, 4.2), 1, 3, _MARGINS_1X3.with_(wspace=0.84), sharex=True)
    for i, s in enumerate(sweeps):
        x = s.delays / s.design.dt
        color = _COLORS[i % len(_COLORS)]
        style = "-" if s.law == "delay-aware" else "--"
        label = f"α = {s.design.model.alpha:g}, R = {s.info['r_paper']:.2g}, {s.law}"
        axes[0].plot(x, 100 * s.first_mode_damping, style, color=color, label=label)
        axes[1].plot(x, 100 * s.least_damping, style, color=color, label=label)
        axes[2].plot(x, s.spectral_radius, style, color=color, label=label)
    axes[0].set_ylabel("first-mode damping (%)")
    axes[1].set_ylabel("least damping of any pole (%)")
    axes[2].set_ylabel("spectral radius (rigid-body pole excluded)")
    axes[1].axhline(0, color="0.3", lw=0.7)
    axes[2].axhline(1, color="0.3", lw=0.7)
    for ax, title in zip(axes, ("(a) first mode", "(b) least-damped pole",
                                "(c) spectral radius"), strict=True):
        ax.set_xlabel("delay τ / Δt")
        ax.set_title(title, fontsize=10, y=TITLE_Y)
        ax.grid(True, alpha=0.3)
    axes[2].legend(fontsize=7.5, loc="upper left")
    figure_title(fig, "Delay: the paper's law (dashed) and the delay-aware law (solid), "
                 "Δt = 10 ms, zoh", fontsize=11)
    return fig


def limits_figure(cases: dict, limits) -> Figure:
    """Force and piston velocity histories, linear against saturated.

    Parameters
    ----------
    cases : dict
        ``label -> (linear, limited)`` responses of each design.
    limits : ActuatorLimits
        The limits drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = grid_figure((12, 2.6 * len(cases)), len(cases), 2,
                            Margins(left=0.86, right=0.06, wspace=0.75), sharex=True,
                            squeeze=False)
    F = newton_to_kgf(limits.force_n)
    for row, (label, (free, limited)) in enumerate(cases.items()):
        ax_f, ax_v = axes[row]
        t = limited.time
        ax_f.plot(t, newton_to_kgf(free.force), color="0.6", lw=0.8, label="no limits")
        ax_f.plot(t, newton_to_kgf(limited.force), color=_COLORS[row], lw=0.9,
                  label="MTS 244.11 limits")
        for sign in (-1, 1):
            ax_f.axhline(sign * F, color="k", ls=":", lw=1)
            ax_v.axhline(sign * 100 * limits.velocity_m_s, color="k", ls=":", lw=1)
        ax_v.plot(t, 100 * free.amd_relative_velocity / free.model.alpha, color="0.6", lw=0.8,
                  label="no limits")
        ax_v.plot(t, 100 * limited.actuator_velocity, color=_COLORS[row], lw=0.9,
                  label="MTS 244.11 limits")
        ax_f.set_ylabel("force (kgf)")
        ax_v.set_ylabel("piston velocity (cm/s)")
        ax_f.set_title(f"{label}: actuator force", fontsize=9.5, y=TITLE_Y)
        ax_v.set_title(f"{label}: piston velocity", fontsize=9.5, y=TITLE_Y)
        for ax in (ax_f, ax_v):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7.5, loc="upper right")
            ax.set_xlim(0, 15)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    figure_title(fig, "Actuator limits under El Centro (dotted: ±1.5 t, ±0.33 m/s)", fontsize=11)
    return fig


def drift_figure(study, mass_stroke_limit: float) -> Figure:
    """AMD stroke under El Centro and the offset record, with and without centring.

    Parameters
    ----------
    study : DriftStudy
        The drift study.
    mass_stroke_limit : float
        The mass block's stroke limit drawn (m).

    Returns
    -------
    matplotlib.figure.Figure
    """
    records = list(dict.fromkeys(k[0] for k in study.responses))
    fig, axes = grid_figure((12, 3.2 * len(records)), len(records), 1,
                            Margins(left=0.68, right=0.06), sharex=True)
    for ax, rlabel in zip(np.atleast_1d(axes), records, strict=True):
        for i, ((_, clabel), resp) in enumerate(
                (k, v) for k, v in study.responses.items() if k[0] == rlabel):
            ax.plot(resp.time, 100 * resp.amd_stroke, color=_COLORS[i], lw=0.9, label=clabel)
        for sign in (-1, 1):
            ax.axhline(sign * 100 * mass_stroke_limit, color="k", ls=":", lw=1)
        ax.set_ylabel("AMD stroke x_a − x_5 (cm)")
        ax.set_title(rlabel + " (record followed by rest)", fontsize=10, y=TITLE_Y)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    figure_title(fig, "AMD drift under velocity feedback and its centring (α = 4, R = 6e-7; "
                 "dotted: the ±30 cm end stops)", fontsize=11)
    return fig


def alpha_figure(study) -> Figure:
    """Best reductions against α at the actuator's limits, both couplings.

    Parameters
    ----------
    study : AlphaStudy
        The α study.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = grid_figure((13, 4.0), 1, 3, _MARGINS_1X3, sharex=True)
    a = np.array(study.alphas)
    for i, coupling in enumerate(study.best):
        for ax, key in zip(axes, _TITLES, strict=True):
            ax.plot(a, 100 * study.best[coupling][key], "-o", color=_COLORS[i], ms=4,
                    label=f"{coupling} coupling, limits on (saturation allowed)")
            ax.plot(a, 100 * study.best_within[coupling][key], "--", color=_COLORS[i],
                    label=f"{coupling} coupling, designs within the limits")
    for ax, key in zip(axes, _TITLES, strict=True):
        ax.set_title(f"best {_TITLES[key]} reduction", fontsize=10, y=TITLE_Y)
        ax.set_xlabel("stroke amplification α")
        ax.set_ylabel("reduction (%)")
        ax.grid(True, alpha=0.3)
    axes[2].legend(fontsize=7.5, loc="lower right")
    figure_title(fig, "Which α really helps: best reduction over R, MTS 244.11 limits, "
                 "El Centro, zoh", fontsize=11)
    return fig


def baselines_figure(study) -> Figure:
    """Efficiency curves of the HP-AMD and the LQR, with the TMD and the bare frame.

    Parameters
    ----------
    study : BaselineStudy
        The baseline study.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = grid_figure((13, 4.0), 1, 3, _MARGINS_1X3, sharex=True)
    tmd = next(r for r in study.table if r["label"].startswith("TMD"))
    for i, (label, curve) in enumerate(study.curves.items()):
        for ax, key in zip(axes, _TITLES, strict=True):
            ax.plot(curve["actuator_force_peak_kgf"], 100 * curve[f"reduction_{key}"], "-",
                    marker=".", color=_COLORS[i], label=label)
    for ax, key in zip(axes, _TITLES, strict=True):
        ax.axhline(100 * tmd[f"reduction_{key}"], color=_COLORS[2], ls="--",
                   label="passive TMD, same mass (no force)")
        ax.axhline(0, color="0.5", lw=0.8, label="uncontrolled")
        ax.axvline(ACTUATOR_CAPACITY_KGF, color="k", ls=":", lw=1, label="MTS 244.11: 1.5 t")
        ax.set_title(_TITLES[key], fontsize=10, y=TITLE_Y)
        ax.set_xlabel("peak actuator force (kgf)")
        ax.set_ylabel("reduction (%)")
        ax.set_xlim(0, 1700)
        ax.set_ylim(bottom=max(-20.0, ax.get_ylim()[0]))
        ax.grid(True, alpha=0.3)
    axes[2].legend(fontsize=7.5, loc="lower right")
    figure_title(fig, "Baselines: HP-AMD against a discrete LQR (state feedback, same Q and R), "
                 "a Den Hartog TMD and the bare frame (El Centro, zoh)", fontsize=11)
    return fig
