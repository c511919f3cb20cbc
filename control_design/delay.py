"""Sampled-data loops with a computation/actuation delay, and the delay-aware law.

A digital controller samples ``y_k = D z(t_k)`` at ``t_k = kΔt``, computes
``u_k`` and the actuator applies it from ``t_k + τ`` until the next command
takes over (zero-order hold).  With ``τ = mΔt + τ_f`` (``0 <= τ_f < Δt``) the
plant sees, over ``[t_k, t_{k+1})``, ``u_{k-m-1}`` until ``t_k + τ_f`` and
``u_{k-m}`` after it, so

    z_{k+1} = e^{A_cΔt} z_k + Γ_b u_{k-m-1} + Γ_a u_{k-m} + (ground, FOH)

with ``Γ_a = Γ(Δt - τ_f)``, ``Γ_b = e^{A_c(Δt-τ_f)} Γ(τ_f)`` and
``Γ(h) = ∫₀^h e^{A_c s} ds B_c``.  The state of the loop is
``ξ_k = [z_k; u_{k-1}; ...; u_{k-L}]`` with the ``L`` commands still in flight.

The delay-aware law (derived in ``docs/DESIGN.md``) is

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

from ._validation import check_finite_array, check_nonnegative
from .closed_loop import ModalAnalysis, modal_analysis
from .discretize import foh_matrices, zoh_matrices
from .gain import GainDesign, design_controller
from .model import HPAMDModel

__all__ = [
    "DelayedLaw",
    "DelayedLoop",
    "delay_split",
    "delayed_loop",
    "in_flight_effect",
    "paper_law",
    "delay_aware_law",
    "design_delay_aware",
    "delayed_modes",
]

# Delays within this fraction of a sample of a whole number of samples are
# taken as that whole number (so that τ = Δt is not split into Δt and 1e-17).
_SNAP = 1e-9


def delay_split(delay: float, dt: float) -> tuple[int, float, int]:
    """``(m, τ_f, L)``: whole samples, fraction (s) and commands in flight."""
    tau = check_nonnegative("delay", delay)
    ratio = tau / dt
    m = math.floor(ratio + _SNAP)
    frac = max(0.0, tau - m * dt)
    if frac <= _SNAP * dt:
        frac = 0.0
    return m, frac, m + (1 if frac > 0 else 0)


@dataclass(frozen=True)
class DelayedLaw:
    """``u_k = K_y y_k + Σ_{j=1}^{L} K_j u_{k-j}``.

    Attributes
    ----------
    output_gain : ndarray, shape (1, r)
        ``K_y`` on the measured outputs (N per output unit).
    command_gains : ndarray, shape (L,)
        ``K_j`` on the commands still in flight (dimensionless).
    D : ndarray, shape (r, 12)
        Output selection.
    delay : float
        The delay ``τ`` the law was made for (s).
    """

    output_gain: np.ndarray
    command_gains: np.ndarray
    D: np.ndarray
    delay: float

    def scaled(self, kappa: float) -> DelayedLaw:
        return dataclasses.replace(self, output_gain=kappa * self.output_gain,
                                   command_gains=kappa * self.command_gains)


@dataclass(frozen=True)
class DelayedLoop:
    """Closed loop ``ξ_k = A ξ_{k-1} + F_1 w_k + F_0 w_{k-1}``, ``u_k = K ξ_k``.

    ``ξ = [z; u_{k-1}; ...; u_{k-L}]``; the first 12 states are the plant's.
    """

    A: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    K: np.ndarray
    dt: float
    delay: float
    n_in_flight: int


def _gamma(model: HPAMDModel, h: float) -> tuple[np.ndarray, np.ndarray]:
    if h <= 0:
        n = model.Ac.shape[0]
        return np.eye(n), np.zeros((n, 1))
    return zoh_matrices(model.Ac, model.Bc, h)


def in_flight_effect(model: HPAMDModel, dt: float, delay: float) -> list[np.ndarray]:
    """``Λ_j`` (12x1): effect of ``u_{k-j}`` on ``z(t_k + τ)``, ``j = 1..L``.

    ``u_{k-j}`` acts on ``[t_k + τ - jΔt, t_k + τ - (j-1)Δt)``; the part of that
    interval inside ``[t_k, t_k + τ]``, ``[a, b]``, contributes
    ``e^{A_c(τ-b)} Γ(b - a)``.
    """
    _, _, L = delay_split(delay, dt)
    out = []
    for j in range(1, L + 1):
        a = max(0.0, delay - j * dt)
        b = min(delay, delay - (j - 1) * dt)
        _, g = _gamma(model, b - a)
        out.append(scipy.linalg.expm(model.Ac * (delay - b)) @ g)
    return out


def delayed_loop(model: HPAMDModel, dt: float, law: DelayedLaw) -> DelayedLoop:
    """The sampled-data loop of ``law`` with its delay, exact for ZOH commands.

    The ground acceleration enters by the first-order hold (it is a linearly
    interpolated record), as in :func:`control_design.zoh_closed_loop`.
    """
    m, frac, L = delay_split(law.delay, dt)
    n = model.Ac.shape[0]
    N = n + L
    Ad, Ga = _gamma(model, dt - frac)
    if frac > 0:
        Ef, Gf = _gamma(model, frac)
        Ad, Gb = Ad @ Ef, Ad @ Gf
    else:
        Ad = zoh_matrices(model.Ac, model.Bc, dt)[0]
        Gb = None
    K = np.zeros((1, N))
    K[0, :n] = (np.asarray(law.output_gain) @ law.D)[0]
    cg = np.asarray(law.command_gains, float).ravel()
    if cg.size != L:
        raise ValueError(f"command_gains must have {L} entries for delay {law.delay:g} s "
                         f"at dt {dt:g} s, got {cg.size}")
    K[0, n:] = cg
    Phi = np.zeros((N, N))
    Gam = np.zeros((N, 1))
    Phi[:n, :n] = Ad

    def slot(j: int) -> int:  # index of u_{k-j} in ξ_k
        return n + j - 1

    if m == 0:
        Gam[:n] += Ga
    else:
        Phi[:n, [slot(m)]] += Ga
    if Gb is not None:
        Phi[:n, [slot(m + 1)]] += Gb
    if L:
        Gam[n, 0] = 1.0
        for j in range(2, L + 1):
            Phi[slot(j), slot(j - 1)] = 1.0
    # Ground: exact FOH of a piecewise-linear record, same matrices as zoh.
    f = foh_matrices(model.Ac, dt)
    F1 = np.zeros((N, 1))
    F0 = np.zeros((N, 1))
    F1[:n] = f.Phi @ model.Ec
    F0[:n] = (f.P1 - f.Phi) @ model.Ec
    # u_k = K ξ_k, hence ξ_{k+1} = (Φ + Γ K) ξ_k + ground terms.
    return DelayedLoop(A=Phi + Gam @ K, F1=F1, F0=F0, K=K, dt=dt, delay=law.delay,
                       n_in_flight=L)


def paper_law(design: GainDesign, delay: float) -> DelayedLaw:
    """The eq. (18) gain applied as designed, ignoring the delay."""
    _, _, L = delay_split(delay, design.dt)
    return DelayedLaw(output_gain=design.gain.copy(), command_gains=np.zeros(L),
                      D=design.D, delay=float(delay))


def delay_aware_law(design: GainDesign, delay: float) -> DelayedLaw:
    """``u_k = G (y_k + Σ_j D Λ_j u_{k-j})``: the in-flight commands' effect added."""
    lam = in_flight_effect(design.model, design.dt, delay)
    cg = np.array([float((design.gain @ design.D @ lj)[0, 0]) for lj in lam])
    return DelayedLaw(output_gain=design.gain.copy(), command_gains=cg, D=design.D,
                      delay=float(delay))


def design_delay_aware(model: HPAMDModel, delay: float, **design_kwargs) -> tuple[
        GainDesign, DelayedLaw]:
    """Design the eq. (18) gain (``design_controller`` arguments) and its delay-aware law."""
    design = design_controller(model, **design_kwargs)
    return design, delay_aware_law(design, delay)


def delayed_modes(design: GainDesign, law: DelayedLaw) -> ModalAnalysis:
    """Closed-loop modes of ``law`` on ``design.model`` at ``design.dt``.

    Structural modes are followed from the open loop by scaling the law
    (a root locus), since the delay line adds complex pairs of its own.
    """
    check_finite_array("output_gain", law.output_gain)
    loop = delayed_loop(design.model, design.dt, law)

    def path(kappa: float) -> np.ndarray:
        return delayed_loop(design.model, design.dt, law.scaled(kappa)).A

    result = modal_analysis(loop.A, design.dt, np.diag(design.model.M),
                            evaluation=f"delay {law.delay:g} s", path=path)
    result.info.update(delay=law.delay, command_gains=np.asarray(law.command_gains).tolist(),
                       output_gain=np.asarray(law.output_gain).ravel().tolist())
    return result
