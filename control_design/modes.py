"""Closed-loop modes: :class:`Mode`, :class:`ModalAnalysis` and the pole classifier.

The classifier is written once here and used by every modal table and study:
:func:`rigid_body_poles` (the AMD's pole at z = 1), :func:`classify_poles`
(one member of each complex pair, and the real poles) and
:func:`pole_frequency_damping` (``s = ln z / Δt``, ``|s| / 2π``, ``-Re s / |s|``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .gain import GainDesign
from .laws import DelayedLaw
from .loops import DEFAULT_EVALUATION, closed_loop_matrix, delayed_loop
from .validation import (
    check_finite_array,
    check_positive,
    check_square,
)

__all__ = ["Mode", "ModalAnalysis", "RIGID_BODY_TOL", "PAIR_TOL", "rigid_body_poles",
           "classify_poles", "pole_frequency_damping", "modal_analysis", "track_structural_poles",
           "structural_dofs", "match_mode_shapes",
           "closed_loop_modes", "uncontrolled_modes", "delayed_modes"]


#: |z - 1| below which a discrete pole counts as the AMD's rigid-body pole.
RIGID_BODY_TOL = 1e-8

#: ``|Im p| / max(1, |p|)`` above which a pole is one member of a complex pair.
#: Relative to ``|p|`` because the round-off of an eigenvalue scales with it;
#: for the stable poles (``|z| <= 1``) it is the absolute ``Im z > 1e-9``.
PAIR_TOL = 1e-9


def rigid_body_poles(poles: np.ndarray, dt: float | None) -> np.ndarray:
    """Mask of the rigid-body poles: ``|z - 1|`` (``dt`` given) or ``|s|`` below the bound."""
    poles = np.asarray(poles)
    return np.abs(poles - (0.0 if dt is None else 1.0)) < RIGID_BODY_TOL


def classify_poles(poles: np.ndarray, exclude=None) -> tuple[list[int], list[int]]:
    """Indices of the upper member of each complex pair, and of the real poles.

    A negative real z is a single pole (``ln z`` has ``Im = π/Δt``), not a
    pair.  Poles where ``exclude`` is true are in neither list.
    """
    poles = np.asarray(poles)
    exclude = np.zeros(poles.shape, bool) if exclude is None else np.asarray(exclude, bool)
    imag = poles.imag / np.maximum(1.0, np.abs(poles))
    upper = [i for i in range(len(poles)) if not exclude[i] and imag[i] > PAIR_TOL]
    real = [i for i in range(len(poles)) if not exclude[i] and abs(imag[i]) <= PAIR_TOL]
    return upper, real


def pole_frequency_damping(z, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(|s| / 2π, -Re s / |s|)`` of discrete poles, ``s = ln z / Δt``."""
    s = np.log(np.asarray(z).astype(complex)) / dt
    # |s| as hypot, like abs() of one pole in Mode.from_pole: numpy's complex
    # abs over an array rounds the last bit apart from it on some CPUs.
    mag = np.hypot(s.real, s.imag)
    return mag / (2 * np.pi), -s.real / mag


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
        """The mode of a continuous-equivalent pole ``s`` (and discrete ``z``)."""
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
    """Mask of the building's degrees of freedom (the floors, not the AMDs), shape (n_dof,)."""
    return np.arange(model.n_dof) >= model.n_amds


def structural_shares(vectors: np.ndarray, masses: np.ndarray,
                      structural: np.ndarray) -> np.ndarray:
    # Kinetic-energy share of the structural DOFs in each eigenvector's
    # velocity part (rows n..2n-1; rows past 2n are controller states).
    n = masses.size
    vel = np.abs(vectors[n:2 * n, :]) ** 2 * masses[:, None]
    total = vel.sum(axis=0)
    return vel[structural, :].sum(axis=0) / np.where(total > 0, total, 1.0)


#: Poles closer than this are one (a double pole) for the step control.
_SAME_POLE = 1e-9


class _LocusPoles:
    """Eigenvalues of ``path(κ)``, kept by κ, a few points computed ahead in one call.

    The continuation asks again for points it rejected (a halved step comes
    back to them), and it asks for the points just ahead or halfway: one
    batched ``eigvals`` over a stack of them costs little more than one
    (the per-call overhead dominates for these small matrices), and each
    matrix's eigenvalues are the same as from a call of its own.
    """

    def __init__(self, path, final_poles: np.ndarray, ahead: int = 1):
        self.path, self.ahead = path, ahead
        self.known = {1.0: final_poles}

    def __call__(self, target: float, kappa: float, step: float) -> np.ndarray:
        known = self.known
        if target not in known:
            half = step / 2
            wanted = [target, kappa + half, *(target + j * half for j in range(1, self.ahead + 1))]
            wanted = [k for k in dict.fromkeys(wanted) if 0.0 < k < 1.0 and k not in known]
            values = np.linalg.eigvals(np.stack([self.path(k) for k in wanted]))
            known.update(zip(wanted, values, strict=True))
        return known[target]


def track_structural_poles(path, final_poles: np.ndarray, masses, structural,
                           n_modes: int = 5, max_halvings: int = 12) -> list[int]:
    """Indices of ``final_poles`` that continue the open loop's structural pairs.

    ``path(κ)`` is the system matrix with the gain scaled by κ ∈ [0, 1]; at
    κ = 0 the structural pairs are the most structural eigenvectors, and each
    step of κ takes every followed pole to its nearest new pole (a root
    locus).  Steps are halved while that is ambiguous: two followed poles
    would meet one new pole, or, of a followed pole's new place and another
    new pole, either moved more than a third of the distance between the two
    (each new pole's move is from its nearest previous pole).

    Notes
    -----
    Only pairs with a followed pole bound the step: two other poles that
    meet (two real poles becoming a complex pair, where their speed along
    the locus has no bound) cannot be mistaken for a followed one, and
    halving the step for them, as for every pair of poles, took five times
    the eigenvalue problems on the delayed loops.  Each pair is judged by its
    own distance: the delay line's poles leave z = 0 fast (as κ^(1/n)) but
    far from the structural ones, and bounding every step by the fastest
    pole anywhere took 2.5 times the steps again (Table II's readings: 96 per
    locus, now 39).  A pole that moves fast onto a followed pole's place
    still halves the step.  Where the step accepts, the nearest poles are
    what an optimal assignment of all the poles gives the followed ones (the
    tests compare the two); only followed poles that stay together at the
    smallest step are assigned by ``scipy.optimize.linear_sum_assignment``,
    imported then (its package costs 0.15 s to import).
    """
    masses = np.asarray(masses, float)
    poles0, vec0 = np.linalg.eig(path(0.0))
    share0 = structural_shares(vec0, masses, structural)
    rigid0 = np.zeros(len(poles0), bool)
    upper0, _ = classify_poles(poles0, rigid0)
    chosen0 = sorted(upper0, key=lambda i: -share0[i])[:n_modes]
    followed = np.array([j for i in chosen0
                         for j in (i, int(np.argmin(np.abs(poles0 - np.conj(poles0[i])))))],
                        dtype=int)
    locus = _LocusPoles(path, final_poles)
    current, kappa, step = poles0, 0.0, 1.0 / 32
    smallest = 2.0 ** -max_halvings
    while kappa < 1.0:
        target = min(1.0, kappa + step)
        new = locus(target, kappa, step)
        cost = np.abs(current[:, None] - new[None, :])
        to = cost[followed].argmin(axis=1)
        distinct = np.unique(to).size == to.size
        if step > smallest:
            if not distinct:
                step /= 2
                continue
            moved = cost.min(axis=0)
            gaps = np.abs(new[to][:, None] - new[None, :])
            pair_moved = np.maximum(cost[followed, to][:, None], moved[None, :])
            if np.any((gaps > _SAME_POLE) & (pair_moved > gaps / 3)):
                step /= 2
                continue
        elif not distinct:
            from scipy.optimize import linear_sum_assignment

            to = linear_sum_assignment(cost)[1][followed]  # rows are 0..n-1 in order
        followed, current, kappa = to, new, target
        step = min(2 * step, 1.0 / 8)
    kept = set(followed.tolist())
    return [i for i in range(len(final_poles)) if i in kept and final_poles[i].imag > 0]


def match_mode_shapes(vectors: np.ndarray, candidates: list[int], model,
                      n_modes: int | None = None) -> list[int]:
    """The poles (of ``candidates``) whose floor displacements match the frame's modes.

    Each undamped mode shape of ``(K_s, M_s)`` takes the candidate
    eigenvector whose floor displacements match it best (modal assurance
    criterion), the best matches first, each pole once; ``n_modes`` default
    ``model.n_floors``.
    """
    import scipy.linalg  # deferred: only the co-simulated modes need it

    n_modes = model.n_floors if n_modes is None else n_modes
    _, shapes = scipy.linalg.eigh(model.Ks, model.Ms)
    floors = slice(model.n_amds, model.n_amds + shapes.shape[0])
    phi = vectors[floors][:, candidates]
    norms = np.sum(np.abs(phi) ** 2, axis=0)
    mac = np.abs(shapes.T @ phi) ** 2 / (np.sum(shapes ** 2, axis=0)[:, None]
                                         * np.where(norms > 0, norms, 1.0)[None, :])
    chosen: list[int] = []
    taken_modes: set[int] = set()
    for flat in np.argsort(-mac, axis=None):
        mode, col = divmod(int(flat), len(candidates))
        if len(chosen) == min(n_modes, shapes.shape[1], len(candidates)):
            break
        if mode in taken_modes or candidates[col] in chosen:
            continue
        taken_modes.add(mode)
        chosen.append(candidates[col])
    return chosen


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
