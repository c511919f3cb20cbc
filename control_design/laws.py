"""Control laws: the paper's eq. (18) gain as designed and the delay-aware law.

The one place a law is chosen by name (:func:`law_for`).  The delay-aware law
(derived in ``docs/DESIGN.md``) is

    u_k = G (y_k + Σ_j D Λ_j u_{k-j})

where ``G`` is the eq. (18) gain and ``D Λ_j u_{k-j}`` is the exact effect on
the measured outputs, at the instant ``t_k + τ`` the new command acts, of the
commands still in flight.  At ``τ = 0`` it is the paper's law.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .gain import GainDesign
from .kept import kept_discretization
from .model import HPAMDModel
from .validation import (
    check_choice,
    check_nonnegative,
)
from .work_limits import check_count, steps_in

__all__ = ["DelayedLaw", "delay_split", "in_flight_effect", "paper_law", "delay_aware_law",
           "DELAY_LAWS", "law_for"]


# Delays within this fraction of a sample of a whole number of samples are
# taken as that whole number (so that τ = Δt is not split into Δt and 1e-17).
_SNAP = 1e-9


def delay_split(delay: float, dt: float) -> tuple[int, float, int]:
    """``(m, τ_f, L)``: whole samples, fraction (s) and commands in flight.

    Parameters
    ----------
    delay : float
        τ (s).
    dt : float
        Δt (s).

    Returns
    -------
    tuple
        ``(m, τ_f, L)``: whole samples, the fraction (s) and the commands in flight.
    """
    tau = check_nonnegative("delay", delay)
    ratio = tau / dt
    # The delay line is part of the loop's state: bounded (docs/WORK_LIMITS.md).
    check_count("delay_samples", steps_in(tau, dt, _SNAP), f"samples of dt = {dt:g} s",
                f"delay = {tau:g} s")
    m = math.floor(ratio + _SNAP)
    frac = max(0.0, tau - m * dt)
    if frac <= _SNAP * dt:
        frac = 0.0
    return m, frac, m + (1 if frac > 0 else 0)


@dataclass(frozen=True)
class DelayedLaw:
    """``u_k = K_y y_k + Σ_{j=1}^{L} K_j u_{k-j}``, ``u`` the k actuator forces.

    Attributes
    ----------
    output_gain : ndarray, shape (k, r)
        ``K_y`` on the measured outputs (N per output unit).
    command_gains : ndarray, shape (L,) for one actuator, (L, k, k) for several
        ``K_j`` on the commands still in flight (dimensionless).
    D : ndarray, shape (r, 2 n_dof)
        Output selection.
    delay : float
        The delay ``τ`` the law was made for (s).
    """

    output_gain: np.ndarray
    command_gains: np.ndarray
    D: np.ndarray
    delay: float

    @property
    def n_inputs(self) -> int:
        """Number of actuators k."""
        return int(np.shape(self.output_gain)[0])

    def command_gain_blocks(self) -> np.ndarray:
        """``K_j`` as (L, k, k) blocks, whatever the stored shape."""
        k = self.n_inputs
        return np.asarray(self.command_gains, float).reshape(-1, k, k)

    def scaled(self, kappa: float) -> DelayedLaw:
        """The law with every gain multiplied by ``kappa`` (the same delay and outputs).

        Parameters
        ----------
        kappa : float
            Gain scale (dimensionless).

        Returns
        -------
        DelayedLaw
        """
        return dataclasses.replace(self, output_gain=kappa * self.output_gain,
                                   command_gains=kappa * self.command_gains)


def hold_matrices(model: HPAMDModel, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold of the plant over ``step`` (s): ``(e^{A_c step}, Γ)``; identity at 0."""
    if step <= 0:
        n = model.Ac.shape[0]
        return np.eye(n), np.zeros((n, model.Bc.shape[1]))
    return kept_discretization("zoh", model.Ac, model.Bc, step)


def in_flight_effect(model: HPAMDModel, dt: float, delay: float) -> list[np.ndarray]:
    """``Λ_j`` (2 n_dof x k): effect of ``u_{k-j}`` on ``z(t_k + τ)``, ``j = 1..L``.

    ``u_{k-j}`` acts on ``[t_k + τ - jΔt, t_k + τ - (j-1)Δt)``; the part of that
    interval inside ``[t_k, t_k + τ]``, ``[a, b]``, contributes
    ``e^{A_c(τ-b)} Γ(b - a)``.

    Parameters
    ----------
    model : HPAMDModel
    dt : float
        Δt (s).
    delay : float
        τ (s).

    Returns
    -------
    list of ndarray, shape (2 n_dof, k)
        ``Λ_1 .. Λ_L``.
    """
    _, _, L = delay_split(delay, dt)
    out = []
    for j in range(1, L + 1):
        a = max(0.0, delay - j * dt)
        b = min(delay, delay - (j - 1) * dt)
        _, g = hold_matrices(model, b - a)
        out.append(scipy.linalg.expm(model.Ac * (delay - b)) @ g)
    return out


def _command_gains(blocks: list[np.ndarray], k: int) -> np.ndarray:
    # One actuator: an (L,) vector of floats; several: (L, k, k).
    if k == 1:
        return np.array([float(b[0, 0]) for b in blocks])
    return np.array(blocks).reshape(len(blocks), k, k)


def paper_law(design: GainDesign, delay: float) -> DelayedLaw:
    """The eq. (18) gain applied as designed, ignoring the delay.

    Parameters
    ----------
    design : GainDesign
    delay : float
        τ (s); the gain is the design's (eq. 18 does not see the delay).

    Returns
    -------
    DelayedLaw
    """
    _, _, L = delay_split(delay, design.dt)
    k = design.gain.shape[0]
    return DelayedLaw(output_gain=design.gain.copy(),
                      command_gains=_command_gains([np.zeros((k, k))] * L, k),
                      D=design.D, delay=float(delay))


def delay_aware_law(design: GainDesign, delay: float) -> DelayedLaw:
    """``u_k = G (y_k + Σ_j D Λ_j u_{k-j})``: the in-flight commands' effect added.

    Parameters
    ----------
    design : GainDesign
    delay : float
        τ (s).

    Returns
    -------
    DelayedLaw
    """
    lam = in_flight_effect(design.model, design.dt, delay)
    blocks = [design.gain @ design.D @ lj for lj in lam]
    return DelayedLaw(output_gain=design.gain.copy(),
                      command_gains=_command_gains(blocks, design.gain.shape[0]), D=design.D,
                      delay=float(delay))


#: The control laws by name: the eq. (18) gain as designed, or with the
#: in-flight commands (``--design``, a study's ``law``).
from .constants import DELAY_LAWS  # noqa: E402 - re-exported


def law_for(design: GainDesign, delay: float, kind: str = "paper") -> DelayedLaw:
    """The law ``kind`` (:data:`DELAY_LAWS`) of ``design`` for the delay ``τ``.

    Parameters
    ----------
    design : GainDesign
    delay : float
        τ (s).
    kind : {"paper", "delay-aware"}

    Returns
    -------
    DelayedLaw
    """
    check_choice("design", kind, DELAY_LAWS)
    return paper_law(design, delay) if kind == "paper" else delay_aware_law(design, delay)
