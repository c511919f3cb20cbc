"""Delay sweep: closed-loop modes of the paper's and the delay-aware law against τ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..constants import DEFAULT_DT, r_si_to_paper
from ..gain import GainDesign, design_controller
from ..laws import DELAY_LAWS, law_for
from ..loops import delayed_loop
from ..model import HPAMDModel
from ..modes import classify_poles, closed_loop_modes, pole_frequency_damping, rigid_body_poles
from ..validation import (
    check_choice,
    check_finite_array,
)

__all__ = ['DelaySweep', 'delay_sweep', 'DelayStudy', 'delay_study', 'REPORT_DELAY_CASES']



@dataclass
class DelaySweep:
    """Closed-loop poles of one design and law over a grid of delays.

    Attributes
    ----------
    design : GainDesign
        The design (model, gain, sampling interval).
    delays : ndarray, shape (n,)
        τ (s), increasing from 0.
    law : str
        ``"paper"`` or ``"delay-aware"``.
    first_mode_frequency_hz, first_mode_damping : ndarray, shape (n,)
        The first structural mode, followed from τ = 0 (the zoh modal table)
        by continuity in τ.
    least_damping, least_damped_frequency_hz : ndarray, shape (n,)
        The smallest damping ratio of any complex pole of the loop (negative
        when it is unstable), and that pole's frequency: no identification of
        modes needed.
    spectral_radius : ndarray, shape (n,)
        max |z| of the loop, the AMD's rigid-body pole (z = 1) excluded.
    stable : ndarray of bool, shape (n,)
    info : dict
        ``r_paper``: the design's R as printed in the paper.
    """

    design: GainDesign
    law: str
    delays: np.ndarray
    first_mode_frequency_hz: np.ndarray
    first_mode_damping: np.ndarray
    least_damping: np.ndarray
    least_damped_frequency_hz: np.ndarray
    spectral_radius: np.ndarray
    stable: np.ndarray
    info: dict = field(default_factory=dict)

    def rows(self) -> list[dict]:
        """One JSON-ready row per delay: the case, τ (s and samples) and the poles' figures."""
        return [{"alpha": self.design.model.alpha, "r_paper": self.info["r_paper"],
                 "law": self.law, "delay_s": float(tau),
                 "delay_samples": float(tau / self.design.dt),
                 "first_mode_frequency_hz": float(self.first_mode_frequency_hz[i]),
                 "first_mode_damping_ratio": float(self.first_mode_damping[i]),
                 "least_damping_ratio": float(self.least_damping[i]),
                 "least_damped_frequency_hz": float(self.least_damped_frequency_hz[i]),
                 "spectral_radius": float(self.spectral_radius[i]),
                 "stable": bool(self.stable[i])}
                for i, tau in enumerate(self.delays)]

    def stable_until(self) -> int | None:
        """Index of the largest delay up to which every delay is stable.

        ``None`` when every delay of the grid is stable, ``-1`` when none is.
        """
        bad = np.flatnonzero(~self.stable)
        if bad.size == 0:
            return None
        return int(bad[0]) - 1


def delay_sweep(design: GainDesign, delays: Sequence[float], law: str = "paper"
                ) -> DelaySweep:
    """First-mode damping and spectral radius against the delay.

    Parameters
    ----------
    design : GainDesign
    delays : sequence of float
        Increasing, starting at 0, fine enough for the poles to move little
        between neighbours (a step of Δt/40 is ample).
    law : {"paper", "delay-aware"}

    Returns
    -------
    DelaySweep

    Notes
    -----
    At τ = 0 the first mode is that of the zoh modal table
    (:func:`~control_design.modes.closed_loop_modes`, followed from the
    open loop by a root locus).  Each further τ pairs it with the nearest
    pole of the next loop: a continuation in τ, one eigenvalue problem per
    delay, where a root locus per delay
    (:func:`~control_design.modes.delayed_modes`, the check in the tests)
    costs dozens.  The higher modes are not followed: with a delay their
    poles come close to the delay line's, and which is "mode 4" depends on
    the path (τ or gain); ``least_damping`` needs no such choice.
    """
    delays = check_finite_array("delays", delays, ndim=1)
    if delays.size == 0 or delays[0] != 0.0 or np.any(np.diff(delays) <= 0):
        raise ValueError("delays must increase strictly from 0")
    check_choice("law", law, DELAY_LAWS)
    zoh = closed_loop_modes(design, "zoh")
    current = complex(zoh.modes[0].z)
    n = delays.size
    freq, zeta, least, least_f, radius = (np.empty(n) for _ in range(5))
    stable = np.empty(n, bool)
    for i, tau in enumerate(delays):
        poles = np.linalg.eigvals(delayed_loop(design.model, design.dt,
                                               law_for(design, tau, law)).A)
        rigid = rigid_body_poles(poles, design.dt)
        upper = poles[classify_poles(poles, exclude=rigid)[0]]
        if i > 0:
            current = complex(upper[np.argmin(np.abs(upper - current))])
        f, z = pole_frequency_damping(np.array([current]), design.dt)
        freq[i], zeta[i] = f[0], z[0]
        f_all, z_all = pole_frequency_damping(upper, design.dt)
        j = int(np.argmin(z_all))
        least[i], least_f[i] = z_all[j], f_all[j]
        others = np.abs(poles[~rigid])
        radius[i] = float(others.max()) if others.size else 0.0
        stable[i] = bool(np.all(others < 1.0))
    return DelaySweep(design=design, law=law, delays=delays, first_mode_frequency_hz=freq,
                      first_mode_damping=zeta, least_damping=least,
                      least_damped_frequency_hz=least_f, spectral_radius=radius,
                      stable=stable, info={"r_paper": r_si_to_paper(design.r)})


#: The report's delay cases: (α, R in the paper's units, law).
REPORT_DELAY_CASES = ((4, 6e-7, "paper"), (4, 6e-7, "delay-aware"), (4, 4e-7, "delay-aware"),
                      (2, 1e-6, "paper"), (2, 1e-6, "delay-aware"))


@dataclass
class DelayStudy:
    """Delay sweeps of several designs and laws on one grid of delays.

    Attributes
    ----------
    delays : ndarray
        τ (s), from 0 to 2Δt in steps of Δt/20.
    sweeps : list of DelaySweep
        One per case, in the order of the cases.
    index_dt : int
        Index of τ = Δt in ``delays``.
    """

    delays: np.ndarray
    sweeps: list
    index_dt: int


def delay_study(dt: float = DEFAULT_DT,
                cases: Sequence[tuple] = REPORT_DELAY_CASES) -> DelayStudy:
    """:func:`delay_sweep` of each ``(α, R_paper, law)`` case, τ from 0 to 2Δt.

    Parameters
    ----------
    dt : float, default 0.01
        Sampling interval (s).
    cases : sequence of tuple
        ``(alpha, r_paper, law)`` of each sweep; the report's cases by default.

    Returns
    -------
    DelayStudy
    """
    taus = np.linspace(0.0, 2 * dt, 41)
    designs = {(a, r): design_controller(HPAMDModel(alpha=a), r_paper=r, dt=dt)
               for a, r, _ in cases}
    sweeps = [delay_sweep(designs[a, r], taus, law) for a, r, law in cases]
    return DelayStudy(delays=taus, sweeps=sweeps,
                      index_dt=int(np.argmin(np.abs(taus - dt))))
