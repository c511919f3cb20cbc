"""Designs a user would pick instead of the HP-AMD: discrete LQR and a passive TMD.

* :func:`lqr_design`: the discrete LQR (scipy's DARE solver and the gain
  formula, as python-control's ``dlqr`` computes them) on the
  zero-order-hold plant with the same ``Q = diag(K, M)`` and ``R``; returned
  as a state-feedback
  :class:`~control_design.gain.GainDesign` so every evaluation and the
  response engine accept it (evaluate it with ``"zoh"``, the hold it was
  designed for).
* :func:`den_hartog_tmd`: a passive tuned mass damper of the same mass on the
  roof, tuned to the first mode by Den Hartog's equal-peak rules.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .constants import DEFAULT_DT, PAPER_AMD_MASS_KG, r_paper_to_si
from .discretize import foh_matrices, zoh_matrices
from .gain import GainDesign
from .model import HPAMDModel
from .validation import check_positive

__all__ = ["lqr_design", "den_hartog", "TunedMassDamper", "den_hartog_tmd"]


def lqr_design(model: HPAMDModel, r: float | None = None, *, r_paper: float | None = None,
               dt: float = DEFAULT_DT) -> GainDesign:
    """Discrete LQR ``u = -K z`` minimising ``Σ zᵀQz + uᵀRu`` on the ZOH plant.

    States that Q does not weigh and that no other state depends on (the
    stroke of an AMD without a centring spring) get a zero gain: the Riccati
    equation is solved on the other states, where it is well posed.

    Parameters
    ----------
    model : HPAMDModel
    r, r_paper : float
        Control weight in SI or in the paper's units (exactly one).
    dt : float
        Sampling period (s).

    Returns
    -------
    GainDesign
        The LQR's state gain as a design on ``model``.
    """
    if (r is None) == (r_paper is None):
        raise ValueError("give exactly one of r (SI) and r_paper (paper's units)")
    r_si = check_positive("r", r) if r is not None else r_paper_to_si(
        check_positive("r_paper", r_paper))
    dt = check_positive("dt", dt)
    Ad, Bd = zoh_matrices(model.Ac, model.Bc, dt)
    K = np.zeros((model.n_amds, Ad.shape[0]))
    # An AMD without a centring spring has a stroke state that nothing
    # depends on and Q does not weigh: its pole stays at z = 1 whatever the
    # gain, the full DARE is not detectable (its pencil has eigenvalues on the
    # unit circle), and scipy accepts or refuses it on rounding (it refused
    # R = 5.6e-7 with two OpenBLAS threads on an AMD EPYC).  The optimal gain
    # ignores such a state, so the DARE is solved without it.
    keep = ~_inert_states(model.Ac, model.Q)
    K[:, keep] = _dlqr_gain(Ad[np.ix_(keep, keep)], Bd[keep], model.Q[np.ix_(keep, keep)],
                            r_si * np.eye(model.n_amds))
    names = list(model.state_names)
    return GainDesign(model=model, gain=-np.asarray(K), D=np.eye(len(names)), outputs=names,
                      r=r_si, dt=dt, foh=foh_matrices(model.Ac, dt), iterations=0,
                      last_change=0.0, lam=float("nan"), tol=float("nan"), feedback="state",
                      extra={"method": "dlqr"})


def _inert_states(Ac: np.ndarray, Q: np.ndarray) -> np.ndarray:
    # States no derivative depends on (a zero column of Ac) and Q does not
    # weigh: the other states' discrete dynamics and cost do not see them.
    return ~np.any(Ac, axis=0) & ~np.any(Q, axis=0) & ~np.any(Q, axis=1)


def _dlqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    # ``control.dlqr``'s gain (its scipy path, the same calls and arguments),
    # written here because importing python-control costs more than the study
    # that needs it: K = (BᵀXB + R)⁻¹ BᵀXA with X the stabilising DARE solution.
    X = scipy.linalg.solve_discrete_are(A, B, Q, R, s=np.zeros(B.shape))
    return scipy.linalg.solve(B.T @ X @ B + R, B.T @ X @ A)


def den_hartog(mass_ratio: float) -> tuple[float, float]:
    """Den Hartog's optimum ``(f_opt, ζ_opt)`` for an undamped primary, harmonic force.

    ``f = 1 / (1 + μ)`` (TMD frequency over the primary's) and
    ``ζ = sqrt(3μ / (8 (1 + μ)³))``.

    Parameters
    ----------
    mass_ratio : float
        TMD mass over the primary's, ``μ`` (dimensionless, > 0).

    Returns
    -------
    f_opt, zeta_opt : float
        Frequency ratio and damping ratio (dimensionless).
    """
    mu = check_positive("mass_ratio", mass_ratio)
    return 1.0 / (1.0 + mu), float(np.sqrt(3 * mu / (8 * (1 + mu) ** 3)))


@dataclass(frozen=True)
class TunedMassDamper:
    """A passive TMD and the model carrying it (no actuator force).

    Attributes
    ----------
    model : HPAMDModel
        The building with the TMD on the roof.
    mass : float
        TMD mass (kg).
    mass_ratio : float
        TMD mass over the tuned mode's modal mass (dimensionless).
    frequency_ratio : float
        TMD frequency over the tuned mode's (dimensionless).
    damping_ratio : float
        TMD damping ratio (dimensionless).
    stiffness : float
        TMD spring (N/m).
    damping : float
        TMD dashpot (N s/m).
    """

    model: HPAMDModel
    mass: float
    mass_ratio: float
    frequency_ratio: float
    damping_ratio: float
    stiffness: float
    damping: float


def den_hartog_tmd(mass: float = PAPER_AMD_MASS_KG, mode: int = 1) -> TunedMassDamper:
    """A TMD of ``mass`` on the roof tuned to ``mode`` of Table I's frame.

    The primary is the mode as an SDOF: modal mass ``φᵀ M_s φ`` with the
    shape scaled to 1 at the roof (where the TMD acts), frequency ``ω_j``.

    Parameters
    ----------
    mass : float, default 400.0
        TMD mass (kg); the paper's AMD mass by default.
    mode : int, default 1
        Mode tuned to, 1 the lowest.

    Returns
    -------
    TunedMassDamper
    """
    mass = check_positive("mass", mass)
    bare = HPAMDModel()
    w2, vecs = scipy.linalg.eigh(bare.Ks, bare.Ms)
    if not 1 <= mode <= len(w2):
        raise ValueError(f"mode must be in 1..{len(w2)}, got {mode}")
    phi = vecs[:, mode - 1] / vecs[0, mode - 1]
    modal_mass = float(phi @ bare.Ms @ phi)
    mu = mass / modal_mass
    f, zeta = den_hartog(mu)
    wt = f * np.sqrt(w2[mode - 1])
    k, c = mass * wt**2, 2 * zeta * mass * wt
    model = HPAMDModel(alpha=1.0, mass=mass, amd_damping=c, amd_stiffness=k)
    return TunedMassDamper(model=model, mass=mass, mass_ratio=mu, frequency_ratio=f,
                           damping_ratio=zeta, stiffness=k, damping=c)
