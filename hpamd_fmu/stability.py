"""Which communication steps keep the co-simulated loop stable: the controller FMU's table.

A host picks the communication step h itself (often Δt, the natural choice,
or its own default), and with the paper's design a Jacobi master at
h = Δt = 10 ms makes the loop unstable (spectral radius 1.131 per Δt) while
every FMU call returns OK.  So the build computes, for the steps a host may
use (every h = Δt/N, N = 1 .. :func:`table_ratios`), the loop's stability
under Jacobi and Gauss-Seidel coupling with the build's delay and law
(the poles of :func:`control_design.multirate.lifted_matrix`), and ships the table in
the controller's resource file.  At the first ``doStep`` whose step is in
the table and unstable under Jacobi coupling the FMU logs
:func:`warning_text` and returns ``fmi2Warning`` (FMI 3.0: ``fmi3Warning``);
``hpamd cosim`` prints the same text.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control_design.gain import GainDesign
from control_design.modes import pole_frequency_damping, rigid_body_poles
from control_design.multirate import lifted_matrix, multirate_loop

__all__ = ["StabilityRow", "stability_table", "table_ratios", "resource_entries",
           "warning_text", "SCHEMES"]

SCHEMES = ("jacobi", "gauss-seidel")
_SCHEME_TEXT = {"jacobi": "Jacobi coupling", "gauss-seidel": "Gauss-Seidel coupling, "
                "structure first"}


@dataclass(frozen=True)
class StabilityRow:
    """The co-simulated loop at one communication step and coupling scheme.

    Attributes
    ----------
    step : float
        The communication step h = Δt/N (s).
    ratio : int
        N.
    scheme : {"jacobi", "gauss-seidel"}
    stable : bool
        Whether every pole but the AMD's rigid-body one is inside the unit circle.
    spectral_radius : float
        Largest pole modulus of the loop over one sample period Δt.
    damping_ratio : float
        Smallest over the loop's modes (negative: growing).
    """

    step: float
    ratio: int
    scheme: str
    stable: bool
    spectral_radius: float
    damping_ratio: float


def table_ratios(dt: float, build_step: float) -> range:
    """N of the steps h = Δt/N in the table: 1 to max(20, twice the build's Δt/h).

    Parameters
    ----------
    dt : float
        The controller's sample period Δt (s).
    build_step : float
        The build's communication step h (s).

    Returns
    -------
    range
        The ratios N.
    """
    n_build = max(1, round(dt / build_step))
    return range(1, max(20, 2 * n_build) + 1)


def stability_table(design: GainDesign, delay: float, build_step: float,
                    command_gains=()) -> list[StabilityRow]:
    """Rows for every h = Δt/N of :func:`table_ratios` and both schemes.

    Parameters
    ----------
    design : GainDesign
        The controller's design (its ``dt`` is Δt).
    delay : float
        The controller's delay τ (s).
    build_step : float
        The build's communication step (s).
    command_gains : sequence
        ``K_i`` on the previous commands of a delay-aware law (empty: the
        paper's law), as :func:`control_design.multirate.multirate_loop` takes them.

    Returns
    -------
    list of StabilityRow
        By N, then scheme.
    """
    rows = []
    for n in table_ratios(design.dt, build_step):
        h = design.dt / n
        for scheme in SCHEMES:
            rows.append(_row(design, h, n, delay, scheme, command_gains))
    return rows


def _row(design, h, n, delay, scheme, command_gains) -> StabilityRow:
    """The poles of the lifted loop, judged as :func:`control_design.multirate.multirate_modes`
    does (the AMD's rigid-body pole at z = 1 is marginal, the register's z = 0 left out),
    without its matching of mode shapes, which the table does not need."""
    loop = multirate_loop(design, h, delay, scheme, command_gains=command_gains)
    poles = np.linalg.eigvals(lifted_matrix(loop))
    rigid = rigid_body_poles(poles, loop.dt)
    moving = poles[~rigid & (np.abs(poles) >= 1e-12)]
    _, damping = pole_frequency_damping(moving, loop.dt)
    return StabilityRow(h, n, scheme, bool(np.all(np.abs(poles[~rigid]) < 1.0)),
                        float(np.max(np.abs(poles))),
                        float(np.min(damping)) if damping.size else 1.0)


def resource_entries(rows: list[StabilityRow]) -> dict:
    """The table as lines of the controller's resource file (read by hpamd_controller.c).

    Parameters
    ----------
    rows : list of StabilityRow
        :func:`stability_table`'s rows.

    Returns
    -------
    dict
        Entry name -> numbers, for :func:`hpamd_fmu.resource.format_parameter_file`.
    """
    out: dict = {"stability_steps": [r.step for r in rows if r.scheme == "jacobi"]}
    for scheme in SCHEMES:
        key = scheme.replace("-", "_")
        mine = [r for r in rows if r.scheme == scheme]
        out[f"stability_stable_{key}"] = [float(r.stable) for r in mine]
        out[f"stability_radius_{key}"] = [r.spectral_radius for r in mine]
        out[f"stability_damping_{key}"] = [r.damping_ratio for r in mine]
    return out


def _num(x: float) -> str:
    """The shortest %g form that reads back exactly (hpamd_num in C)."""
    for digits in range(1, 18):
        text = f"{x:.{digits}g}"
        if float(text) == x:
            return text
    return f"{x:.17g}"


def warning_text(rows: list[StabilityRow], step: float, delay: float, dt: float,
                 scheme: str = "jacobi", model: str | None = "HPAMDController") -> str | None:
    """The warning for a run at ``step``, or None if the table says the loop holds.

    The text is the controller FMU's (``hpamd_controller.c`` writes the same
    words with the same numbers), after ``model:`` (none if ``model`` is None).

    Parameters
    ----------
    rows : list of StabilityRow
        :func:`stability_table`'s rows.
    step : float
        The run's communication step (s).
    delay : float
        The controller's delay (s).
    dt : float
        The controller's sample period (s).
    scheme : {"jacobi", "gauss-seidel"}
    model : str or None
        The prefix of the text.

    Returns
    -------
    str or None
        The warning.
    """
    mine = [r for r in rows if r.scheme == scheme]
    row = next((r for r in mine if abs(r.step - step) <= 1e-9 * step), None)
    if row is None or row.stable:
        return None
    stable = [r.step for r in mine if r.stable]
    largest = (f"the largest stable step is {_num(max(stable))} s" if stable
               else "no step of the table is stable")
    other = next(r for r in rows if r.ratio == row.ratio and r.scheme != scheme)
    other_text = (f"{_SCHEME_TEXT[other.scheme]}: stable at this step" if other.stable else
                  f"{_SCHEME_TEXT[other.scheme]}: unstable too, spectral radius "
                  f"{other.spectral_radius:.6g}")
    prefix = f"{model}: " if model else ""
    return (f"{prefix}the co-simulated loop is unstable with the communication step "
            f"h = {_num(step)} s ({_SCHEME_TEXT[scheme]}, delay {_num(delay)} s): spectral "
            f"radius {row.spectral_radius:.6g} per dt = {_num(dt)} s, smallest damping ratio "
            f"{row.damping_ratio:.4g}; the response will grow; {largest} ({other_text})")
