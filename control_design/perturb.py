"""Model errors and sensor noise: a nominal design evaluated on other frames.

Table I's stiffness and damping matrices are full (identified), not the
tridiagonal matrices of a shear building, so "storey i is 20 % stiffer" needs
a definition.  We perturb them **per storey in drift coordinates**: with
``d = T x`` the inter-storey drifts (storey 1, ground to 1f, first),
``K = Tᵀ K_d T`` and

    K' = Tᵀ S K_d S T,    S = diag(sqrt(1 + ε_1), ..., sqrt(1 + ε_5))

(likewise ``C``).  For a shear building (``K_d`` diagonal) this multiplies
storey i's spring by ``1 + ε_i`` exactly; for the full matrix it scales storey
i's row and column of ``K_d`` (its diagonal by ``1 + ε_i``), keeps ``K'``
symmetric and positive definite for ``ε_i > -1``, and is the identity at
``ε = 0``.  Uniform ``ε`` scales the whole matrix.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .constants import N_STOREYS
from .discretize import foh_matrices
from .gain import GainDesign
from .model import HPAMDModel
from .validation import check_finite_array

__all__ = [
    "drift_transform",
    "storey_scaling",
    "Perturbation",
    "perturbed_model",
    "evaluate_on",
    "parse_perturbation",
    "sensor_noise",
    "zoh_loop",
]


def drift_transform(n: int = N_STOREYS) -> np.ndarray:
    """``T`` with ``d = T x``: x roof first (x_5..x_1), d storey 1 (ground-1f) first."""
    T = np.zeros((n, n))
    for storey in range(1, n + 1):
        T[storey - 1, n - storey] = 1.0  # x_storey
        if storey > 1:
            T[storey - 1, n - storey + 1] = -1.0  # x_(storey-1)
    return T


def _factors(name: str, eps) -> np.ndarray:
    eps = check_finite_array(name, eps)
    if eps.ndim == 0:
        eps = np.full(N_STOREYS, float(eps))
    if eps.shape != (N_STOREYS,):
        raise ValueError(f"{name} must be one value or {N_STOREYS} (storeys 1..5), "
                         f"got shape {eps.shape}")
    if np.any(eps <= -1.0):
        raise ValueError(f"{name} must be > -1 (a factor 1 + ε > 0), got {eps.tolist()}")
    return eps


def storey_scaling(matrix, eps) -> np.ndarray:
    """``Tᵀ S T⁻ᵀ matrix T⁻¹ S T``: each storey's part scaled by ``1 + ε_i`` (module docs)."""
    matrix = check_finite_array("matrix", matrix, ndim=2)
    e = _factors("eps", eps)
    T = drift_transform(matrix.shape[0])
    Tinv = np.linalg.inv(T)
    in_drifts = Tinv.T @ matrix @ Tinv
    s = np.sqrt(1.0 + e)
    out = T.T @ (s[:, None] * in_drifts * s[None, :]) @ T
    return 0.5 * (out + out.T)  # symmetric to the last bit


@dataclass(frozen=True)
class Perturbation:
    """Relative errors per storey (storey 1, ground to 1f, first)."""

    stiffness: tuple[float, ...] = (0.0,) * N_STOREYS
    damping: tuple[float, ...] = (0.0,) * N_STOREYS

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", tuple(_factors("stiffness", self.stiffness)))
        object.__setattr__(self, "damping", tuple(_factors("damping", self.damping)))

    @property
    def is_nominal(self) -> bool:
        return not any(self.stiffness) and not any(self.damping)

    def as_dict(self) -> dict:
        return {"stiffness": list(self.stiffness), "damping": list(self.damping)}

    def label(self) -> str:
        def one(values):
            v = np.asarray(values)
            if np.all(v == v[0]):
                return f"{100 * v[0]:+.0f} %"
            return "/".join(f"{100 * x:+.0f}" for x in v) + " %"
        return f"K {one(self.stiffness)}, C {one(self.damping)}"


def perturbed_model(model: HPAMDModel, perturbation: Perturbation) -> HPAMDModel:
    """``model`` on the frame with ``perturbation`` (the AMD unchanged)."""
    if not isinstance(perturbation, Perturbation):
        raise ValueError("perturbation must be a Perturbation")
    if perturbation.is_nominal:
        return model
    ks = storey_scaling(model.Ks, perturbation.stiffness)
    cs = storey_scaling(model.Cs, perturbation.damping)
    return HPAMDModel(alpha=model.alpha, mass=model.mass, coupling=model.coupling,
                      amd_damping=model.amd_damping, amd_stiffness=model.amd_stiffness,
                      structure=(model.Ms, cs, ks))


def evaluate_on(design: GainDesign, model: HPAMDModel) -> GainDesign:
    """The same gain (designed on ``design.model``) acting on ``model``."""
    if model is design.model:
        return design
    return dataclasses.replace(design, model=model, foh=foh_matrices(model.Ac, design.dt),
                               extra=design.extra | {"designed_on": design.model})


def parse_perturbation(text: str) -> Perturbation:
    """``"k=0.2,c=-0.2"`` or ``"k=0.1/0/0/0/-0.2"`` (storeys 1..5) -> :class:`Perturbation`."""
    values = {"k": 0.0, "c": 0.0}
    for part in str(text).split(","):
        key, sep, val = part.partition("=")
        key = key.strip().lower()
        if not sep or key not in values:
            raise ValueError(f"perturb must be k=E and/or c=E (E a fraction, or five "
                             f"separated by '/'), got {text!r}")
        try:
            nums = [float(v) for v in val.split("/")]
        except ValueError:
            raise ValueError(f"perturb: {part!r} is not a number or five numbers") from None
        values[key] = nums[0] if len(nums) == 1 else nums
    return Perturbation(stiffness=values["k"], damping=values["c"])


def sensor_noise(n_samples: int, rms: float, n_outputs: int = 2, seed: int = 0) -> np.ndarray:
    """White Gaussian measurement noise (samples x outputs), RMS ``rms`` (m/s)."""
    rng = np.random.default_rng(seed)
    return rng.normal(scale=float(rms), size=(int(n_samples), int(n_outputs)))


def zoh_loop(model: HPAMDModel, state_gain, dt: float):
    """``(A, F1, F0)`` of the zoh loop ``z_k = A z_{k-1} + F1 w_k + F0 w_{k-1}``.

    The same loop as :func:`~control_design.loops.zoh_closed_loop`
    (command held, ground linearly interpolated), from one exponential of a
    15 x 15 matrix instead of two larger ones: the study evaluates a
    thousand frames, and the exponentials are its cost.
    """
    n = model.Ac.shape[0]
    aug = np.zeros((n + 3, n + 3))
    aug[:n, :n] = model.Ac
    aug[:n, n] = model.Bc[:, 0]
    aug[:n, n + 1] = model.Ec[:, 0]
    aug[n + 1, n + 2] = 1.0 / dt  # w ramps from w_{k-1} by (w_k - w_{k-1}) over dt
    E = scipy.linalg.expm(aug * dt)
    Ad, Bd = E[:n, :n], E[:n, n]
    F1 = E[:n, n + 2]
    F0 = E[:n, n + 1] - E[:n, n + 2]
    K = np.asarray(state_gain, float).reshape(-1)
    return Ad + np.outer(Bd, K), F1, F0
