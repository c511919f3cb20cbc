"""Frequency responses of the roof acceleration and displacement (the paper's Fig. 6):
``C (zI - A)⁻¹ B + D`` on the unit circle, as python-control's
:func:`control.frequency_response` evaluates it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..constants import DEFAULT_DT
from ..gain import GainDesign
from ..loops import DEFAULT_EVALUATION, recursion_matrices
from ..model import HPAMDModel
from ..signals import GROUND_ACCELERATION
from .paper_cases import paper_case_designs

if TYPE_CHECKING:
    import control

__all__ = ["closed_loop_frequency_system", "discrete_frequency_response",
           "transfer_functions"]


def _frequency_matrices(
    design: GainDesign | None,
    evaluation: str,
    model: HPAMDModel | None,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    # (A, B, C, D, Δt) of closed_loop_frequency_system.
    model = design.model if design is not None else model
    A, F1, F0, K = recursion_matrices(design, evaluation, model=model, dt=dt)
    step = design.dt if design is not None else dt
    cy, dy = model.output_matrices()
    row = model.output_names.index(model.roof_acceleration_name)
    c_acc = cy[row] + dy[row, 0] * K  # u = K z
    C = np.vstack([c_acc, np.eye(A.shape[0])[model.state_index("roof_displacement")]])
    Dw = np.array([[dy[row, 1]], [0.0]])
    return A, (A @ F1 + F0)[:, None], C, C @ F1[:, None] + Dw, step


def closed_loop_frequency_system(
    design: GainDesign | None,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float = DEFAULT_DT,
) -> control.StateSpace:
    """Discrete closed loop from ẍ_g to the roof absolute acceleration and x_5.

    The recursion ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]`` in causal form
    (``ξ = z - F1 w``), with input ``ground_acceleration`` and outputs
    ``roof_absolute_acceleration`` (m/s² per m/s²) and ``roof_displacement``
    (m per m/s²); ``design=None`` is the bare frame of ``model`` under the
    same first-order hold.

    Parameters
    ----------
    design : GainDesign or None
        The design; None for the bare frame of ``model``.
    evaluation : {"zoh", "foh"}
        The discretisation of the loop.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float
        For ``design=None``: the sampling period (s).

    Returns
    -------
    control.StateSpace
    """
    import control  # deferred: only the python-control object needs it

    model = design.model if design is not None else model
    A, B, C, D, step = _frequency_matrices(design, evaluation, model, dt)
    return control.ss(A, B, C, D, step, inputs=[GROUND_ACCELERATION],
                      outputs=[model.roof_acceleration_name, "roof_displacement"])


def discrete_frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                                dt: float, omega: np.ndarray) -> np.ndarray:
    """``C (zI - A)⁻¹ B + D`` at ``z = e^{jωΔt}``, shape (outputs, inputs, len(omega)).

    Hand-written, not ``control.frequency_response``: importing python-control
    costs more than the whole report section that needs these curves.  The
    same arithmetic as python-control's evaluation without slycot (one LU
    solve per frequency, here batched).

    Parameters
    ----------
    A, B, C, D : ndarray
        The discrete system's matrices.
    dt : float
        Its sampling period (s).
    omega : array_like
        Angular frequencies (rad/s).

    Returns
    -------
    ndarray of complex, shape (outputs, inputs, len(omega))
    """
    z = np.exp(1j * np.asarray(omega, dtype=float) * dt)
    X = np.linalg.solve(z[:, None, None] * np.eye(A.shape[0]) - A, B)
    return np.moveaxis(C @ X + D, 0, -1)


def transfer_functions(
    frequencies_hz: Sequence[float] | None = None,
    evaluation: str = DEFAULT_EVALUATION,
    dt: float = DEFAULT_DT,
) -> dict:
    """Fig. 6: |roof absolute acceleration / ẍ_g| and |x_5 / ẍ_g|.

    Uncontrolled and α = 1, 2, 4 at the paper's R: the frequency responses
    (:func:`discrete_frequency_response`) of :func:`closed_loop_frequency_system`.

    Parameters
    ----------
    frequencies_hz : sequence of float, optional
        Frequencies (Hz); default 1200 points from 0.05 to 30 Hz.
    evaluation : {"zoh", "foh"}
        The discretisation of the loop.
    dt : float
        Sampling period (s).

    Returns
    -------
    dict
        ``{"frequency_hz": f, "curves": {label: (accel_mag, disp_mag_s2)},
        "evaluation": evaluation}``: the magnitudes (dimensionless, s²).
    """
    f = np.linspace(0.05, 30.0, 1200) if frequencies_hz is None else np.asarray(
        frequencies_hz, dtype=float)
    omega = 2 * np.pi * f
    systems = {"uncontrolled": _frequency_matrices(None, evaluation, HPAMDModel(), dt)}
    for a, design in paper_case_designs(dt).items():
        systems[f"α = {a}"] = _frequency_matrices(design, evaluation, None, dt)
    curves = {}
    for label, (A, B, C, D, step) in systems.items():
        mag = np.abs(discrete_frequency_response(A, B, C, D, step, omega))
        curves[label] = (mag[0, 0], mag[1, 0])
    return {"frequency_hz": f, "curves": curves, "evaluation": evaluation}
