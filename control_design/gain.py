"""Instantaneous optimal direct output feedback: eq. (18) and section 3.3.

The gain ``G`` (p x r) of ``u[k] = G y[k] = G D z[k]`` minimises the trace of
``H`` of eq. (16); eq. (18) is its stationarity condition, solved by the
relaxed fixed-point iteration of section 3.3.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from math import isfinite
from operator import sub

import numpy as np

from .constants import DEFAULT_DT, r_paper_to_si
from .discretize import DISCRETIZATION_METHODS, FOHMatrices, foh_matrices
from .eq18 import ReducedEq18, SingleInputEq18, TwoOutputEq18, eq18_update
from .exceptions import GainConvergenceError
from .kept import KeptResults, arrays_key, kept_discretization
from .model import HPAMDModel
from .validation import (
    check_choice,
    check_definite,
    check_finite_array,
    check_positive,
    check_square,
)
from .work_limits import check_count

__all__ = [
    "GainConvergenceError",
    "DesignOptions",
    "ReducedEq18",
    "SingleInputEq18",
    "TwoOutputEq18",
    "GainDesign",
    "DEFAULT_OUTPUTS",
    "FEEDBACKS",
    "eq18_update",
    "instantaneous_optimal_gain",
    "design_controller",
]

#: The paper's measured outputs: roof velocity and AMD velocity (any model:
#: :meth:`HPAMDModel.default_outputs`).
DEFAULT_OUTPUTS = ("roof_velocity", "amd_velocity")
from .constants import FEEDBACKS  # noqa: E402 - re-exported

_TINY = np.finfo(float).tiny


def _iterate_floats(update, r: int, lam: float, tol: float, max_iter: int):
    g = [0.0] * r
    w = 1.0 / (1.0 + lam)
    change = float("inf")
    for it in range(1, max_iter + 1):
        try:
            gbar = update(g)
        except ZeroDivisionError:
            # S = 1 - G D B1 or a pivot of N hit zero: the iteration diverged.
            raise GainConvergenceError(it, float("inf"), tol) from None
        g_new = [(gi + lam * bi) * w for gi, bi in zip(g, gbar, strict=True)]
        scale = max(map(abs, g_new))
        if not isfinite(scale):
            raise GainConvergenceError(it, float("inf"), tol)
        change = max(map(abs, map(sub, g_new, g))) / max(scale, _TINY)
        g = g_new
        if change <= tol:
            return np.array([g]), it, change
    raise GainConvergenceError(max_iter, change, tol)


def instantaneous_optimal_gain(
    B1,
    Q,
    R,
    D,
    lam: float = 1.0,
    tol: float = 1e-10,
    max_iter: int = 10_000,
) -> tuple[np.ndarray, int, float]:
    """Solve eq. (18) by the iteration of section 3.3.

    Parameters
    ----------
    B1 : array_like, shape (n, p)
        ``(P1 + P2) B_c`` of eq. (11).
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : float or array_like, shape (p, p)
        Control weight, symmetric positive definite (SI).
    D : array_like, shape (r, n)
        Output selection, ``y = D z``, full row rank.
    lam : float
        Step factor λ > 0 of step (4): ``G ← (G + λḠ)/(1 + λ)``.
    tol : float
        Tolerance ε > 0 of step (5), applied to the relative change
        ``max|G⁽ⁱ⁺¹⁾ - G⁽ⁱ⁾| / max|G⁽ⁱ⁺¹⁾|``.  Since that change is
        ``λ/(1+λ)`` times the eq. (18) residual ``|Ḡ - G|``, the residual at
        the stop is about ``(1+λ)/λ · ε``: a small λ needs a smaller ε.
    max_iter : int
        Iteration limit.

    Returns
    -------
    G : ndarray, shape (p, r)
    iterations : int
    last_change : float

    Raises
    ------
    GainConvergenceError
        If the tolerance is not met within ``max_iter`` iterations or the
        iteration diverges.
    """
    B1 = check_finite_array("B1", B1, ndim=2)
    n, p = B1.shape
    Q = check_square("Q", Q, n)
    check_definite("Q", Q, semi=True)
    R = check_finite_array("R", np.atleast_2d(R), ndim=2)
    R = check_square("R", R, p)
    check_definite("R", R)
    D = check_finite_array("D", D, ndim=2)
    if D.shape[1] != n:
        raise ValueError(f"D must have {n} columns, got shape {D.shape}")
    if np.linalg.matrix_rank(D) < D.shape[0]:
        raise ValueError("D must have full row rank")
    lam = check_positive("lam", lam)
    tol = check_positive("tol", tol)
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")

    if p == 1 and D.shape[0] <= 4:
        update = (TwoOutputEq18 if D.shape[0] == 2 else SingleInputEq18)(B1, Q, R, D)
        return _iterate_floats(update, D.shape[0], lam, tol, int(max_iter))
    update = ReducedEq18(B1, Q, R, D)
    G = np.zeros((p, D.shape[0]))
    change = np.inf
    for it in range(1, int(max_iter) + 1):
        try:
            Gbar = update(G)
        except np.linalg.LinAlgError:
            raise GainConvergenceError(it, float("inf"), tol) from None
        G_new = (G + lam * Gbar) / (1.0 + lam)
        scale = float(abs(G_new).max())
        if not np.isfinite(scale):
            raise GainConvergenceError(it, float("inf"), tol)
        change = float(abs(G_new - G).max()) / max(scale, _TINY)
        G = G_new
        if change <= tol:
            return G, it, change
    raise GainConvergenceError(int(max_iter), change, tol)


@dataclass
class GainDesign:
    """A designed controller and everything needed to evaluate it.

    Attributes
    ----------
    model : HPAMDModel
    gain : ndarray, shape (p, r)
        ``G`` in SI (N per unit of each output, e.g. N·s/m for velocities).
    D : ndarray, shape (r, 2 n_dof)
        Output selection ``y = D z``.
    outputs : list of str
        Names of the fed-back states.
    r : float
        Control weight R in SI.
    dt : float
        Sampling period (s).
    foh : FOHMatrices
        Discretisation used for the design.
    iterations : int
    last_change : float
    lam, tol : float
    feedback : {"output", "state"}
        Output feedback on ``outputs`` (the paper's) or full state feedback.
    extra : dict
        Details of the design (the paper's R, the law's options).
    """

    model: HPAMDModel
    gain: np.ndarray
    D: np.ndarray
    outputs: list[str]
    r: float
    dt: float
    foh: FOHMatrices
    iterations: int
    last_change: float
    lam: float
    tol: float
    feedback: str = "output"
    extra: dict = field(default_factory=dict)

    @property
    def B1(self) -> np.ndarray:
        """``(P1 + P2) B_c`` (eq. 11)."""
        return self.foh.input_matrices(self.model.Bc)[0]

    @property
    def state_gain(self) -> np.ndarray:
        """``G D``: the gain on the full state (p x 12)."""
        return self.gain @ self.D


@dataclass(frozen=True)
class DesignOptions:
    """How :func:`design_controller` designs a gain (everything but the model and R).

    Attributes
    ----------
    dt : float
        Sampling period (s); default 0.01 s (see docs/REPRODUCTION.md).
    feedback : {"output", "state"}
        ``"output"``: ``y`` = the states named in ``outputs`` (default roof and
        AMD velocity).  ``"state"``: ``D = I``.
    outputs : sequence of str, optional
        State names or aliases for output feedback.
    lam, tol, max_iter :
        See :func:`instantaneous_optimal_gain`.
    discretization : {"expm", "series"}
        How to evaluate eqs. (4)-(8).
    """

    dt: float = DEFAULT_DT
    feedback: str = "output"
    outputs: Sequence[str] | None = None
    lam: float = 1.0
    tol: float = 1e-10
    max_iter: int = 10_000
    discretization: str = "expm"


_DEFAULT_DESIGN_OPTIONS = DesignOptions()
_DESIGN_OPTION_NAMES = frozenset(f.name for f in fields(DesignOptions))


def design_controller(
    model: HPAMDModel,
    *positional,
    r: float | None = None,
    r_paper: float | None = None,
    options: DesignOptions | None = None,
    **changes,
) -> GainDesign:
    """Design the instantaneous optimal (output or state) feedback gain.

    Parameters
    ----------
    model : HPAMDModel
        The structure and its AMDs.
    *positional
        Refused: R by position would not say its units (a TypeError that
        names ``r=`` and ``r_paper=``).
    r : float, optional
        Control weight R in SI (m/N), by keyword.  Exactly one of ``r`` and
        ``r_paper``.
    r_paper : float, optional
        R as printed in the paper (kgf-based units); ``r = r_paper / g``.
    options : DesignOptions, optional
        Δt, feedback, outputs, the iteration's ``lam``, ``tol``,
        ``max_iter`` and the discretization (default :class:`DesignOptions`).
    **changes
        Fields of :class:`DesignOptions` given by name (``dt=0.005``,
        ``feedback="state"``, ...), applied over ``options``.

    Returns
    -------
    GainDesign
    """
    if positional:
        value = positional[0]
        raise TypeError(f"design_controller() takes R by keyword, in its units: "
                        f"r={value!r} (SI) or r_paper={value!r} (as printed in the paper, "
                        f"r = r_paper / g); got it by position")
    unknown = sorted(set(changes) - _DESIGN_OPTION_NAMES)
    if unknown:
        raise TypeError(f"design_controller() got an unexpected keyword argument {unknown[0]!r}")
    opts = replace(options if options is not None else _DEFAULT_DESIGN_OPTIONS, **changes)
    dt, feedback, outputs = opts.dt, opts.feedback, opts.outputs
    lam, tol, max_iter, discretization = opts.lam, opts.tol, opts.max_iter, opts.discretization
    if not isinstance(model, HPAMDModel):
        raise ValueError("model must be an HPAMDModel")
    if (r is None) == (r_paper is None):
        raise ValueError("give exactly one of r (SI) and r_paper (paper's units)")
    r_si = check_positive("r", r) if r is not None else r_paper_to_si(
        check_positive("r_paper", r_paper))
    check_choice("feedback", feedback, FEEDBACKS)
    check_choice("discretization", discretization, DISCRETIZATION_METHODS)
    if feedback == "state":
        if outputs is not None:
            raise ValueError("outputs applies to feedback='output' only")
        names = list(model.state_names)
    else:
        names = list(model.default_outputs() if outputs is None else outputs)
    D = model.selection_matrix(names)
    dt = check_positive("dt", dt)
    check_count("sample_rate_hz", 1.0 / dt, "Hz sampling rate", f"dt = {dt!r} s")
    key = (arrays_key(model.Ac, model.Bc, model.Q, D), tuple(names), r_si, dt, lam, tol,
           max_iter, discretization, feedback)
    known = _DESIGNS.get(key)
    if known is not None:
        return _fresh(known, model)
    # The grids of R share their model's discretisation: kept (a copy).
    fohm = (kept_discretization("foh", model.Ac, None, dt) if discretization == "expm"
            else foh_matrices(model.Ac, dt, method=discretization))
    B1, _ = fohm.input_matrices(model.Bc)
    if not (np.all(np.isfinite(fohm.A)) and np.all(np.isfinite(B1))):
        raise ValueError(f"dt = {fohm.dt!r} s: the discretised model is not finite (the "
                         f"sampling period is far beyond the model's time scales: check dt "
                         f"and the model's masses, stiffnesses and dampings)")
    G, iterations, change = instantaneous_optimal_gain(
        B1, model.Q, r_si * np.eye(model.n_amds), D, lam=lam, tol=tol, max_iter=max_iter)
    design = GainDesign(model=model, gain=G, D=D, outputs=names, r=r_si,
                        dt=fohm.dt, foh=fohm, iterations=iterations,
                        last_change=change, lam=lam, tol=tol, feedback=feedback)
    _DESIGNS.put(key, _fresh(design, None))
    return design


#: Designs already made, by what defines them: the model's matrices ``A_c``,
#: ``B_c``, ``Q`` and the outputs' ``D``, the output names, R and the options.
#: The studies ask for the paper's designs (and the efficiency curves' grids)
#: again and again, on models built anew each time; a design is a pure
#: function of these, so a kept one is returned as a copy, on the caller's model.
_DESIGNS = KeptResults(8_000_000)


def _fresh(design: GainDesign, model) -> GainDesign:
    """A copy of ``design`` (its arrays too) on ``model``."""
    f = design.foh
    return replace(design, model=model, gain=design.gain.copy(), D=design.D.copy(),
                   outputs=list(design.outputs),
                   foh=replace(f, A=f.A.copy(), P1=f.P1.copy(), P2=f.P2.copy(),
                               Phi=f.Phi.copy()),
                   extra=dict(design.extra))
