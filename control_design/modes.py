"""Closed-loop modes: :class:`Mode`, :class:`ModalAnalysis` and the modal tables.

The pole classifier (:func:`rigid_body_poles`, :func:`classify_poles`,
:func:`pole_frequency_damping`) and the choice of the structural poles are
written once in :mod:`control_design.poles` and re-exported here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .gain import GainDesign
from .laws import DelayedLaw
from .loops import DEFAULT_EVALUATION, closed_loop_matrix, delayed_loop
from .poles import (
    PAIR_TOL,
    RIGID_BODY_TOL,
    classify_poles,
    match_mode_shapes,
    pole_frequency_damping,
    rigid_body_poles,
    structural_shares,
    track_structural_poles,
)
from .validation import (
    check_finite_array,
    check_positive,
    check_square,
)

__all__ = ["Mode", "ModalAnalysis", "RIGID_BODY_TOL", "PAIR_TOL", "rigid_body_poles",
           "classify_poles", "pole_frequency_damping", "modal_analysis", "track_structural_poles",
           "structural_dofs", "match_mode_shapes", "structural_shares",
           "closed_loop_modes", "uncontrolled_modes", "delayed_modes"]


@dataclass(frozen=True)
class Mode:
    """One closed-loop mode.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency ``|s| / 2π``.
    damping_ratio : float
        ``-Re(s) / |s|`` (a ratio, 0.2755 for 27.55 %).
    s : complex
        Continuous-time equivalent pole ``ln(z) / Δt`` (upper half plane).
    z : complex or None
        Discrete pole (None for a continuous evaluation).
    structural_share : float
        Fraction of the mode's kinetic energy in the frame (not the AMD).
    """

    frequency_hz: float
    damping_ratio: float
    s: complex
    z: complex | None = None
    structural_share: float = 1.0

    @classmethod
    def from_pole(cls, s: complex, z: complex | None, share: float) -> Mode:
        """The mode of a continuous-equivalent pole ``s`` (and discrete ``z``).

        Parameters
        ----------
        s : complex
            Continuous-time (equivalent) pole; stored in the upper half plane.
        z : complex or None
            The discrete pole (None for a continuous evaluation).
        share : float
            Fraction of the mode's kinetic energy in the frame.

        Returns
        -------
        Mode
            Frequency ``|s| / 2π`` and damping ``-Re s / |s|`` (NaN and 1 for
            ``s = 0`` or an infinite ``s``).
        """
        mag = abs(s)
        finite = np.isfinite(mag) and mag > 0
        return cls(frequency_hz=mag / (2 * np.pi) if finite else float("nan"),
                   damping_ratio=-s.real / mag if finite else 1.0,
                   s=complex(s.real, abs(s.imag)), z=None if z is None else complex(z),
                   structural_share=float(share))

    @property
    def is_oscillatory(self) -> bool:
        """Whether ``s`` has an imaginary part (a negative real z has ``Im s = π/Δt``)."""
        return abs(self.s.imag) >= PAIR_TOL * max(1.0, abs(self.s))

    def as_dict(self) -> dict:
        """``{"frequency_hz", "damping_ratio"}`` as floats (the JSON of ``hpamd modal``)."""
        return {"frequency_hz": float(self.frequency_hz),
                "damping_ratio": float(self.damping_ratio)}


@dataclass
class ModalAnalysis:
    """Closed-loop modes of one evaluation.

    Attributes
    ----------
    modes : list of Mode
        The structural modes, by increasing frequency.
    rigid_body : list of complex
        Poles at z = 1 (s = 0): the AMD position under velocity feedback.
    extra : list of Mode
        Every other pole (real poles, surplus or aliased pairs).
    poles : ndarray
        All poles (z for discrete, s for continuous).
    spectral_radius : float
        max |z| (discrete) or max Re(s) (continuous: the spectral abscissa).
    stable : bool
        All poles strictly inside the unit circle (left half plane), the
        rigid-body pole excepted (it is marginal, not unstable).
    evaluation : str
    dt : float or None
    info : dict
        Details of the evaluation (the co-simulated loop's step, delay, ...).
    """

    modes: list[Mode]
    rigid_body: list[complex]
    extra: list[Mode]
    poles: np.ndarray
    spectral_radius: float
    stable: bool
    evaluation: str
    dt: float | None
    info: dict = field(default_factory=dict)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def damping_ratios(self) -> np.ndarray:
        return np.array([m.damping_ratio for m in self.modes])

    def as_dict(self) -> dict:
        """The table as JSON types: evaluation, dt, modes, counts, stability, radius."""
        return {
            "evaluation": self.evaluation,
            "dt": self.dt,
            "modes": [m.as_dict() for m in self.modes],
            "rigid_body_poles": len(self.rigid_body),
            "extra_modes": [m.as_dict() | {"s_real": m.s.real, "s_imag": m.s.imag}
                            for m in self.extra],
            "stable": bool(self.stable),
            "spectral_radius": float(self.spectral_radius),
        }


def structural_dofs(model) -> np.ndarray:
    """Mask of the building's degrees of freedom (the floors, not the AMDs).

    Parameters
    ----------
    model : HPAMDModel
        The building and its AMDs (the AMDs' DOFs first).

    Returns
    -------
    ndarray of bool, shape (n_dof,)
    """
    return np.arange(model.n_dof) >= model.n_amds


def modal_analysis(
    A,
    dt: float | None,
    masses,
    structural=None,
    n_modes: int = 5,
    evaluation: str = "",
    path=None,
) -> ModalAnalysis:
    """Identify structural modes from a closed-loop system matrix.

    Parameters
    ----------
    A : array_like, shape (N, N), N >= 2n
        Discrete (``dt`` given) or continuous (``dt=None``) system matrix
        whose first 2n states are ``[x; ẋ]``; further states (commands in
        flight, controller states) may follow.
    dt : float or None
        Sampling period; the equivalent continuous pole is ``s = ln z / Δt``.
    masses : array_like, shape (n,)
        Diagonal of the mass matrix, to weigh mode shapes.
    structural : array_like of bool, shape (n,), optional
        Which DOFs are structural (default: all but the first, the paper's
        AMD; :func:`structural_dofs` of a model).
    n_modes : int
        Number of structural modes to report (a model's ``n_floors``).
    evaluation : str
        The evaluation's name, kept in the result (``"zoh"``, ``"foh"``, ...).
    path : callable, optional
        ``path(κ)``: the system matrix with the gain scaled by κ (``path(1)``
        is ``A``).  Used, when there are more complex pairs than ``n_modes``,
        to follow each structural mode from the open loop (a root locus)
        instead of ranking pairs by their structural energy share.

    Returns
    -------
    ModalAnalysis
        The structural modes by increasing frequency, the rigid-body poles
        and every other pole.

    Notes
    -----
    When the system has exactly ``n_modes`` complex pairs, those are the
    structural modes.  The rigid-body poles (``|z - 1| < 1e-8`` or ``|s|``
    below the same bound; one per AMD under velocity feedback) and all other
    poles are kept apart.  For ``Δt`` too
    large the principal branch of ``ln z`` aliases frequencies above the
    Nyquist frequency ``1/(2Δt)``.
    """
    A = check_square("A", A)
    masses = np.asarray(masses, dtype=float)
    n = masses.size
    if A.shape[0] < 2 * n:
        raise ValueError(f"A must be at least {2 * n}x{2 * n} for {n} masses, got {A.shape}")
    if structural is None:
        structural = np.arange(n) > 0
    structural = np.asarray(structural, bool)
    if dt is not None:
        dt = check_positive("dt", dt)
    poles, vectors = np.linalg.eig(A)
    share = structural_shares(vectors, masses, structural)
    with np.errstate(divide="ignore"):
        rigid = rigid_body_poles(poles, dt)
        if dt is None:
            s = poles.astype(complex)
            radius = float(np.max(poles.real[~rigid])) if np.any(~rigid) else 0.0
            stable = bool(np.all(poles.real[~rigid] < 0))
        else:
            s = np.log(poles.astype(complex)) / dt
            radius = float(np.max(np.abs(poles)))
            stable = bool(np.all(np.abs(poles[~rigid]) < 1.0))

    def to_mode(i: int) -> Mode:
        return Mode.from_pole(s[i], None if dt is None else poles[i], share[i])

    upper, real = classify_poles(poles, rigid)
    if len(upper) <= n_modes:
        chosen = upper
    elif path is not None:
        chosen = track_structural_poles(path, poles, masses, structural, n_modes)
    else:
        chosen = sorted(upper, key=lambda i: -share[i])[:n_modes]
    chosen = sorted(chosen, key=lambda i: abs(s[i]))
    rest = [i for i in upper if i not in chosen] + real
    extra = [to_mode(i) for i in sorted(rest, key=lambda i: abs(s[i]))]
    return ModalAnalysis(
        modes=[to_mode(i) for i in chosen],
        rigid_body=[complex(p) for p in poles[rigid]],
        extra=extra,
        poles=poles,
        spectral_radius=radius,
        stable=stable,
        evaluation=evaluation,
        dt=dt,
    )


def closed_loop_modes(design: GainDesign,
                      evaluation: str = DEFAULT_EVALUATION) -> ModalAnalysis:
    """Closed-loop modal table of a design (Table II's quantities).

    Parameters
    ----------
    design : GainDesign
    evaluation : {"zoh", "foh", "continuous"}
        Default ``"zoh"``, as ``hpamd modal`` and ``simulate``.

    Returns
    -------
    ModalAnalysis
    """
    A = closed_loop_matrix(design, evaluation)
    dt = None if evaluation == "continuous" else design.dt

    def path(kappa: float) -> np.ndarray:
        return closed_loop_matrix(dataclasses.replace(design, gain=kappa * design.gain),
                                  evaluation)

    model = design.model
    result = modal_analysis(A, dt, np.diag(model.M), structural_dofs(model),
                            n_modes=model.n_floors, evaluation=evaluation, path=path)
    result.info.update(gain=design.gain.tolist(), iterations=design.iterations,
                       outputs=design.outputs)
    return result


def uncontrolled_modes(model) -> ModalAnalysis:
    """Modes of the bare frame (Table I), from its continuous state matrix.

    Parameters
    ----------
    model : HPAMDModel
        The building (its AMD left out).

    Returns
    -------
    ModalAnalysis
    """
    return modal_analysis(model.uncontrolled_state_matrix(), None, np.diag(model.Ms),
                          structural=np.ones(model.Ms.shape[0], bool),
                          evaluation="uncontrolled")


def delayed_modes(design: GainDesign, law: DelayedLaw) -> ModalAnalysis:
    """Closed-loop modes of ``law`` on ``design.model`` at ``design.dt``.

    Structural modes are followed from the open loop by scaling the law
    (a root locus), since the delay line adds complex pairs of its own.

    Parameters
    ----------
    design : GainDesign
        The building and the sampling period Δt.
    law : DelayedLaw
        The control law with its delay (:func:`control_design.laws.law_for`).

    Returns
    -------
    ModalAnalysis
        ``evaluation="delay <τ> s"``; ``info`` holds the delay and the law's gains.
    """
    check_finite_array("output_gain", law.output_gain)
    loop = delayed_loop(design.model, design.dt, law, ground=False)  # the modes: A alone

    def path(kappa: float) -> np.ndarray:
        # The law enters only through K (linear in it): A(κ) = Φ + Γ κK, with
        # the loop's discretisation computed once rather than at every step.
        return loop.Phi + loop.Gamma @ (kappa * loop.K)

    model = design.model
    result = modal_analysis(loop.A, design.dt, np.diag(model.M), structural_dofs(model),
                            n_modes=model.n_floors, evaluation=f"delay {law.delay:g} s",
                            path=path)
    result.info.update(delay=law.delay, command_gains=np.asarray(law.command_gains).tolist(),
                       output_gain=np.asarray(law.output_gain).ravel().tolist())
    return result
