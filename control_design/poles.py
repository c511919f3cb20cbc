"""The pole classifier and the choice of a closed loop's structural poles.

Written once here and used by every modal table and study:
:func:`rigid_body_poles` (the AMD's pole at z = 1), :func:`classify_poles`
(one member of each complex pair, and the real poles) and
:func:`pole_frequency_damping` (``s = ln z / Δt``, ``|s| / 2π``, ``-Re s / |s|``);
the structural poles among more pairs than modes, followed from the open loop
(:func:`track_structural_poles`, a root locus) or matched to the frame's mode
shapes (:func:`match_mode_shapes`).  :mod:`control_design.modes` re-exports
them beside the modal tables.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["RIGID_BODY_TOL", "PAIR_TOL", "rigid_body_poles", "classify_poles",
           "pole_frequency_damping", "structural_shares", "track_structural_poles",
           "match_mode_shapes"]


#: |z - 1| below which a discrete pole counts as the AMD's rigid-body pole.
RIGID_BODY_TOL = 1e-8

#: ``|Im p| / max(1, |p|)`` above which a pole is one member of a complex pair.
#: Relative to ``|p|`` because the round-off of an eigenvalue scales with it;
#: for the stable poles (``|z| <= 1``) it is the absolute ``Im z > 1e-9``.
PAIR_TOL = 1e-9


def rigid_body_poles(poles: np.ndarray, dt: float | None) -> np.ndarray:
    """Mask of the rigid-body poles: ``|z - 1|`` (``dt`` given) or ``|s|`` below the bound.

    Parameters
    ----------
    poles : array_like of complex
        Discrete poles ``z`` (``dt`` given) or continuous poles ``s``.
    dt : float or None
        Sampling period (s); None for continuous poles.

    Returns
    -------
    ndarray of bool
        True at the poles within :data:`RIGID_BODY_TOL` of z = 1 (s = 0).
    """
    poles = np.asarray(poles)
    return np.abs(poles - (0.0 if dt is None else 1.0)) < RIGID_BODY_TOL


def classify_poles(poles: np.ndarray, exclude=None) -> tuple[list[int], list[int]]:
    """Indices of the upper member of each complex pair, and of the real poles.

    A negative real z is a single pole (``ln z`` has ``Im = π/Δt``), not a
    pair.  Poles where ``exclude`` is true are in neither list.

    Parameters
    ----------
    poles : array_like of complex
        The poles.
    exclude : array_like of bool, optional
        Poles left out of both lists (the rigid-body poles, say).

    Returns
    -------
    upper : list of int
        The member with ``Im > 0`` of each complex pair (:data:`PAIR_TOL`).
    real : list of int
        The real poles.
    """
    poles = np.asarray(poles)
    exclude = np.zeros(poles.shape, bool) if exclude is None else np.asarray(exclude, bool)
    imag = poles.imag / np.maximum(1.0, np.abs(poles))
    upper = [i for i in range(len(poles)) if not exclude[i] and imag[i] > PAIR_TOL]
    real = [i for i in range(len(poles)) if not exclude[i] and abs(imag[i]) <= PAIR_TOL]
    return upper, real


def pole_frequency_damping(z, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(|s| / 2π, -Re s / |s|)`` of discrete poles, ``s = ln z / Δt``.

    Parameters
    ----------
    z : array_like of complex
        Discrete poles.
    dt : float
        Sampling period Δt (s).

    Returns
    -------
    frequency_hz : ndarray
        Undamped natural frequency of each pole (Hz).
    damping_ratio : ndarray
        Its damping ratio.
    """
    s = np.log(np.asarray(z).astype(complex)) / dt
    # |s| as hypot, like abs() of one pole in Mode.from_pole: numpy's complex
    # abs over an array rounds the last bit apart from it on some CPUs.
    mag = np.hypot(s.real, s.imag)
    return mag / (2 * np.pi), -s.real / mag


def structural_shares(vectors: np.ndarray, masses: np.ndarray,
                      structural: np.ndarray) -> np.ndarray:
    """Kinetic-energy share of the structural DOFs in each eigenvector.

    Parameters
    ----------
    vectors : ndarray, shape (N, m)
        Eigenvectors (columns) of a system whose first 2n states are
        ``[x; ẋ]``; rows past 2n (controller states) are not read.
    masses : ndarray, shape (n,)
        Diagonal of the mass matrix.
    structural : ndarray of bool, shape (n,)
        Which DOFs are structural (not the AMDs).

    Returns
    -------
    ndarray, shape (m,)
        Share of each eigenvector's velocity energy in the structural DOFs.
    """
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

    Parameters
    ----------
    path : callable
        ``path(κ)``: the system matrix with the gain scaled by κ.
    final_poles : ndarray
        Eigenvalues of ``path(1)``.
    masses : array_like, shape (n,)
        Diagonal of the mass matrix.
    structural : array_like of bool, shape (n,)
        Which DOFs are structural.
    n_modes : int
        Structural pairs to follow.
    max_halvings : int
        Smallest step of κ, ``2 ** -max_halvings``; at it an ambiguous step is
        settled by an optimal assignment.

    Returns
    -------
    list of int
        Indices into ``final_poles`` of the followed poles with ``Im > 0``.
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
    criterion), the best matches first, each pole once.

    Parameters
    ----------
    vectors : ndarray
        Eigenvectors (columns) of the closed loop; rows ``n_amds`` to
        ``n_amds + n_floors`` are the floor displacements.
    candidates : list of int
        Columns of ``vectors`` to choose from (the upper members of pairs).
    model : HPAMDModel
        The building (its ``Ks``, ``Ms``).
    n_modes : int, optional
        Modes to match (default ``model.n_floors``).

    Returns
    -------
    list of int
        The chosen members of ``candidates``, best match first.
    """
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
