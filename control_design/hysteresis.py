"""Hysteretic storeys of a shear building: the bilinear and Bouc-Wen laws (docs/HYSTERESIS.md).

Storey ``i`` of initial stiffness ``k`` and drift ``d`` carries the force

    f = a k d + (1 - a) k d_y z,

``a`` the post-yield ratio, ``d_y`` the yield drift and ``z`` a dimensionless
hysteretic variable in [-1, 1]:

* ``"bilinear"``: ``z = (d - p) / d_y`` of an elastic-perfectly-plastic
  spring with plastic drift ``p`` (``|z| <= 1``; ``p`` moves only while
  ``|z| = 1`` and the drift moves outward): kinematic hardening, initial
  stiffness ``k``, yield force ``k d_y``, post-yield stiffness ``a k``, the law
  of OpenSees' ``Steel01`` without isotropic hardening;
* ``"bouc-wen"``: ``ż = (ḋ - β |ḋ| |z|^(n-1) z - γ ḋ |z|^n) / d_y``.

Every per-storey list runs roof first, like the structure files (entry 0 is
the storey just below the roof, the last the storey on the ground);
:meth:`Hysteresis.per_storey` gives them storey 1 (the ground storey) first,
the order of the drifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .validation import check_choice

__all__ = ["HYSTERESIS_MODELS", "HYSTERESIS_KEYS", "Hysteresis", "storey_springs",
           "bouc_wen_rate", "DivergenceError", "hysteresis_from_table"]

#: The hysteresis laws of a structure file's ``[hysteresis]`` table.
HYSTERESIS_MODELS = ("bilinear", "bouc-wen")
#: The keys of a ``[hysteresis]`` table.
HYSTERESIS_KEYS = ("model", "yield_drift", "post_yield_ratio", "exponent", "beta", "gamma")


class DivergenceError(ValueError):
    """A hysteretic response that diverged (non-finite state or absurd ductility)."""


def _per_storey(name: str, value, n: int | None) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.size < 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a list of finite numbers, one per storey, roof "
                         f"first, got {value!r}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} has {arr.size} entries, expected {n} (one per storey)")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class Hysteresis:
    """The hysteretic law of every storey of a shear building.

    Parameters
    ----------
    model : {"bilinear", "bouc-wen"}
    yield_drift : sequence of float
        ``d_y`` per storey (m, > 0), roof first.
    post_yield_ratio : sequence of float
        ``a`` per storey, post-yield over initial stiffness, in [0, 1), roof first.
    exponent, beta, gamma : float
        Bouc-Wen's ``n`` (>= 1), ``β`` and ``γ`` (``β + γ > 0``; ``β + γ = 1``
        makes ``z`` approach 1 under monotonic loading); ignored by the
        bilinear law.
    """

    model: str
    yield_drift: tuple
    post_yield_ratio: tuple
    exponent: float = 2.0
    beta: float = 0.5
    gamma: float = 0.5

    def __post_init__(self) -> None:
        check_choice("model", self.model, HYSTERESIS_MODELS)
        dy = _per_storey("yield_drift", self.yield_drift, None)
        ratio = _per_storey("post_yield_ratio", self.post_yield_ratio, len(dy))
        if any(v <= 0 for v in dy):
            raise ValueError(f"yield_drift must be positive (m), got {list(dy)}")
        if any(not 0 <= v < 1 for v in ratio):
            raise ValueError(f"post_yield_ratio must lie in [0, 1), got {list(ratio)}")
        for name in ("exponent", "beta", "gamma"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if self.exponent < 1:
            raise ValueError(f"exponent must be >= 1, got {self.exponent!r}")
        if self.beta + self.gamma <= 0:
            raise ValueError(f"beta + gamma must be positive, got {self.beta!r} + "
                             f"{self.gamma!r}")
        object.__setattr__(self, "yield_drift", dy)
        object.__setattr__(self, "post_yield_ratio", ratio)
        for name in ("exponent", "beta", "gamma"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def n_storeys(self) -> int:
        """Number of storeys the law describes."""
        return len(self.yield_drift)

    def per_storey(self) -> tuple[np.ndarray, np.ndarray]:
        """``(d_y, a)`` as arrays, storey 1 (the ground storey) first: the drifts' order."""
        return (np.array(self.yield_drift[::-1]), np.array(self.post_yield_ratio[::-1]))

    def elastic(self, factor: float = 1e6) -> Hysteresis:
        """The same law with every yield drift times ``factor``: elastic in practice.

        Parameters
        ----------
        factor : float
            The yield drifts' factor.

        Returns
        -------
        Hysteresis
        """
        return Hysteresis(self.model, tuple(d * factor for d in self.yield_drift),
                          self.post_yield_ratio, self.exponent, self.beta, self.gamma)

    def as_dict(self) -> dict:
        """The JSON form: the file's keys, lists roof first."""
        doc = {"model": self.model, "yield_drift_m": list(self.yield_drift),
               "post_yield_ratio": list(self.post_yield_ratio)}
        if self.model == "bouc-wen":
            doc.update(exponent=self.exponent, beta=self.beta, gamma=self.gamma)
        return doc


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def _storey_list(spec: dict, key: str, n: int | None, what: str, problems: list):
    value = spec[key]
    if not isinstance(value, list) or not value:
        problems.append(((key,), f"must be a non-empty list of numbers ({what}), got {value!r}"))
        return None
    bad = next((i for i, v in enumerate(value) if not _finite(v)), None)
    if bad is not None:
        problems.append(((key,), f"entry {bad + 1} must be a finite number, got {value[bad]!r}"))
        return None
    if n is not None and len(value) != n:
        problems.append(((key,), f"has {len(value)} entries, expected {n} ({what})"))
        return None
    return np.array(value, dtype=float)


def hysteresis_from_table(spec, n: int | None, shear: bool):
    """A structure file's ``[hysteresis]`` table: ``(Hysteresis or None, problems)``.

    Parameters
    ----------
    spec : dict
        The table as read.
    n : int or None
        The building's number of storeys, if known.
    shear : bool
        Whether the file gives ``storey_stiffness`` (a shear building).

    Returns
    -------
    hysteresis : Hysteresis or None
        None when there are problems.
    problems : list of (tuple, str)
        ``(key path within the table, message)``.
    """
    problems: list = []
    if not isinstance(spec, dict):
        return None, [((), f"must be a table of {', '.join(HYSTERESIS_KEYS)}, got {spec!r:.60}")]
    problems += [((key,), f"unknown key {key!r}; allowed: {', '.join(HYSTERESIS_KEYS)}")
                 for key in spec if key not in HYSTERESIS_KEYS]
    if not shear:
        problems.append(((), "needs a shear building: give storey_stiffness (the springs that "
                             "yield), not a stiffness matrix"))
    model = spec.get("model")
    if model not in HYSTERESIS_MODELS:
        problems.append((("model",), f"must be one of "
                                     f"{', '.join(map(repr, HYSTERESIS_MODELS))}, got {model!r}"))
    lists = {}
    for key, what in (("yield_drift", "yield drift per storey in m, roof's storey first"),
                      ("post_yield_ratio", "post-yield / initial stiffness per storey, "
                                           "roof's storey first")):
        if key not in spec:
            problems.append(((), f"missing key {key!r} ({what})"))
        else:
            lists[key] = _storey_list(spec, key, n, what, problems)
    dy, ratio = lists.get("yield_drift"), lists.get("post_yield_ratio")
    if dy is not None and np.any(dy <= 0):
        bad = int(np.argmax(dy <= 0))
        problems.append((("yield_drift",), f"entry {bad + 1} must be positive (m), got "
                                           f"{spec['yield_drift'][bad]!r}"))
    if ratio is not None and not np.all((ratio >= 0) & (ratio < 1)):
        bad = int(np.argmax((ratio < 0) | (ratio >= 1)))
        problems.append((("post_yield_ratio",), f"entry {bad + 1} must lie in [0, 1), got "
                                                f"{spec['post_yield_ratio'][bad]!r}"))
    shape = {}
    for key in ("exponent", "beta", "gamma"):
        if key in spec:
            if _finite(spec[key]):
                shape[key] = spec[key]
            else:
                problems.append(((key,), f"must be a finite number, got {spec[key]!r}"))
    if model == "bilinear" and any(k in spec for k in ("exponent", "beta", "gamma")):
        first = next(k for k in spec if k in ("exponent", "beta", "gamma"))
        problems.append(((first,), "applies to model 'bouc-wen' only"))
    if shape.get("exponent", 1.0) < 1:
        problems.append((("exponent",), f"must be >= 1, got {spec['exponent']!r}"))
    if shape.get("beta", 0.5) + shape.get("gamma", 0.5) <= 0:
        problems.append((("beta" if "beta" in spec else "gamma",),
                         f"beta + gamma must be positive, got {shape.get('beta', 0.5)!r} + "
                         f"{shape.get('gamma', 0.5)!r}"))
    if problems:
        return None, problems
    return Hysteresis(model=model, yield_drift=tuple(dy), post_yield_ratio=tuple(ratio),
                      **shape), []


def storey_springs(model) -> tuple[np.ndarray, np.ndarray]:
    """``(k, T)``: the storey springs (N/m, storey 1 first) and drifts ``d = T x`` of a model.

    ``T`` (n x n_dof) acts on the displacements ``x`` (AMDs first, floors
    roof first).  The structure must be a shear building, ``K_s = T_sᵀ
    diag(k) T_s``: the storeys that yield are its springs.

    Parameters
    ----------
    model : HPAMDModel
        A shear building and its AMDs.

    Returns
    -------
    k : ndarray, shape (n,)
    T : ndarray, shape (n, n_dof)

    Raises
    ------
    ValueError
        If ``K_s`` couples storeys (a full stiffness matrix has no storey
        spring to yield).
    """
    n, k_amd = model.n_floors, model.n_amds
    T = model.drift_matrix()[:, :model.n_dof]
    Ts = T[:, k_amd:k_amd + n]
    Ti = np.linalg.inv(Ts)
    Kd = Ti.T @ model.Ks @ Ti
    springs = np.diag(Kd).copy()
    off = Kd - np.diag(springs)
    if np.max(np.abs(off)) > 1e-9 * np.max(np.abs(springs)) or np.any(springs <= 0):
        raise ValueError("hysteretic storeys need a shear building (storey_stiffness in the "
                         "structure file): this stiffness matrix couples storeys, which "
                         "have no spring of their own to yield")
    return springs, T


def bouc_wen_rate(z, drift_rate, yield_drift, exponent: float, beta: float, gamma: float):
    """``ż`` of the Bouc-Wen law (1/s) for ``z`` and the drift rate ``ḋ`` (arrays or floats).

    Parameters
    ----------
    z : float or ndarray
        The hysteretic variable.
    drift_rate : float or ndarray
        ``ḋ`` (m/s).
    yield_drift : float or ndarray
        ``d_y`` (m).
    exponent, beta, gamma : float
        The law's ``n``, ``β``, ``γ``.

    Returns
    -------
    float or ndarray
    """
    az = np.abs(z)
    return (drift_rate - beta * np.abs(drift_rate) * az ** (exponent - 1) * z
            - gamma * drift_rate * az ** exponent) / yield_drift

