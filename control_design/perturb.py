"""Model errors and sensor noise: a nominal design evaluated on other frames.

Table I's stiffness and damping matrices are full (identified), not the
tridiagonal matrices of a shear building, so "storey i is 20 % stiffer" needs
a definition.  We perturb them **per storey in drift coordinates**: with
``d = T x`` the inter-storey drifts (storey 1, ground to first floor, first,
like the signals ``drift_1 .. drift_n``), ``K = Tᵀ K_d T`` and

    K' = Tᵀ S K_d S T,    S = diag(sqrt(1 + ε_1), ..., sqrt(1 + ε_n))

(likewise ``C``).  For a shear building (``K_d`` diagonal) this multiplies
storey i's spring by ``1 + ε_i`` exactly; for the full matrix it scales storey
i's row and column of ``K_d`` (its diagonal by ``1 + ε_i``), keeps ``K'``
symmetric and positive definite for ``ε_i > -1``, and is the identity at
``ε = 0``.  Uniform ``ε`` scales the whole matrix.

Lists of errors run **roof first**, like Table I, the structure files and
``storey_stiffness``: entry 0 is the storey just below the roof (``ε_n``), the
last entry the storey on the ground (``ε_1``).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from .constants import N_STOREYS
from .discretize import foh_matrices
from .gain import GainDesign
from .laws import DelayedLaw
from .loops import delayed_loop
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
    """``T`` with ``d = T x``: x roof first (x_n..x_1), d storey 1 (ground storey) first.

    Parameters
    ----------
    n : int, default 5
        Number of storeys.

    Returns
    -------
    ndarray, shape (n, n)
    """
    T = np.zeros((n, n))
    for storey in range(1, n + 1):
        T[storey - 1, n - storey] = 1.0  # x_storey
        if storey > 1:
            T[storey - 1, n - storey + 1] = -1.0  # x_(storey-1)
    return T


#: The order of a per-storey list, for messages.
_ORDER = "roof first: the storey below the roof .. the storey on the ground"


def _factors(name: str, eps, n: int | None = N_STOREYS) -> np.ndarray:
    # One value: every storey alike (n of them); a list: one per storey
    # (any length if n is None, checked against the building later).
    eps = check_finite_array(name, eps)
    if eps.ndim == 0:
        eps = np.full(N_STOREYS if n is None else n, float(eps))
    if eps.ndim != 1 or eps.size < 1 or (n is not None and eps.shape != (n,)):
        want = "one value per storey" if n is None else f"{n} ({_ORDER})"
        raise ValueError(f"{name} must be one value or {want}, got shape {eps.shape}")
    if np.any(eps <= -1.0):
        raise ValueError(f"{name} must be > -1 (a factor 1 + ε > 0), got {eps.tolist()}")
    return eps


@functools.lru_cache(maxsize=8)
def _drift_maps(n: int) -> tuple[np.ndarray, np.ndarray]:
    # T and T⁻¹ of n storeys, read-only: every perturbed frame of a study uses them.
    T = drift_transform(n)
    Tinv = np.linalg.inv(T)
    T.flags.writeable = Tinv.flags.writeable = False
    return T, Tinv


def storey_scaling(matrix, eps) -> np.ndarray:
    """``Tᵀ S T⁻ᵀ matrix T⁻¹ S T``: each storey's part scaled by ``1 + ε_i`` (module docs).

    ``eps``: one value for every storey, or one per storey, roof first (the
    storey just below the roof first, the ground storey last).

    Parameters
    ----------
    matrix : ndarray, shape (n, n)
        Stiffness (N/m) or damping (N s/m) matrix, roof first.
    eps : float or array_like, shape (n,)
        Relative error of every storey, or of each (dimensionless).

    Returns
    -------
    ndarray, shape (n, n)
        The scaled matrix, in the units of ``matrix``.
    """
    matrix = check_finite_array("matrix", matrix, ndim=2)
    e = _factors("eps", eps, matrix.shape[0])[::-1]  # storey 1 (ground) first, like T
    T, Tinv = _drift_maps(matrix.shape[0])
    in_drifts = Tinv.T @ matrix @ Tinv
    s = np.sqrt(1.0 + e)
    out = T.T @ (s[:, None] * in_drifts * s[None, :]) @ T
    return 0.5 * (out + out.T)  # symmetric to the last bit


@dataclass(frozen=True)
class Perturbation:
    """Relative errors per storey, roof first: the storey just below the roof first,
    the storey on the ground last (one value: every storey alike).

    Parameters
    ----------
    stiffness : tuple of float, default five zeros
        Relative error of each storey's stiffness (dimensionless).
    damping : tuple of float, default five zeros
        Relative error of each storey's damping (dimensionless).
    """

    stiffness: tuple[float, ...] = (0.0,) * N_STOREYS
    damping: tuple[float, ...] = (0.0,) * N_STOREYS

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", tuple(_factors("stiffness", self.stiffness, None)))
        object.__setattr__(self, "damping", tuple(_factors("damping", self.damping, None)))

    def for_storeys(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(ε_K, ε_C)`` for a building of ``n`` storeys (a uniform error fits any n).

        Parameters
        ----------
        n : int
            Number of storeys.

        Returns
        -------
        eps_k, eps_c : ndarray, shape (n,)
            Relative stiffness and damping errors (dimensionless).
        """
        out = []
        for name, values in (("stiffness", self.stiffness), ("damping", self.damping)):
            v = np.asarray(values, float)
            if v.size != n:
                if not np.all(v == v[0]):
                    raise ValueError(f"perturbation {name} has {v.size} storeys, the "
                                     f"building {n}")
                v = np.full(n, v[0])
            out.append(v)
        return out[0], out[1]

    @property
    def is_nominal(self) -> bool:
        return not any(self.stiffness) and not any(self.damping)

    def as_dict(self) -> dict:
        """The errors as a JSON-ready ``dict`` (``stiffness``, ``damping``, dimensionless)."""
        return {"stiffness": list(self.stiffness), "damping": list(self.damping)}

    def label(self) -> str:
        """``"K +20 %, C -20 %"``, or per storey ``"K +20/+0/+0 %"`` (roof first)."""
        def one(values):
            v = np.asarray(values)
            if np.all(v == v[0]):
                return f"{100 * v[0]:+.0f} %"
            return "/".join(f"{100 * x:+.0f}" for x in v) + " %"
        return f"K {one(self.stiffness)}, C {one(self.damping)}"


def perturbed_model(model: HPAMDModel, perturbation: Perturbation) -> HPAMDModel:
    """``model`` on the frame with ``perturbation`` (the AMD unchanged).

    Parameters
    ----------
    model : HPAMDModel
        The building as designed.
    perturbation : Perturbation
        Relative errors of its storeys.

    Returns
    -------
    HPAMDModel
    """
    if not isinstance(perturbation, Perturbation):
        raise ValueError("perturbation must be a Perturbation")
    if perturbation.is_nominal:
        return model
    eps_k, eps_c = perturbation.for_storeys(model.n_floors)
    # Scaled by S > 0 in drift coordinates, the matrices stay as definite as the
    # validated model's: the model on them is not validated again (a study builds
    # a thousand), and shares the matrices that C_s and K_s do not enter.
    return model._on_congruent_frame(storey_scaling(model.Cs, eps_c),
                                     storey_scaling(model.Ks, eps_k))


def evaluate_on(design: GainDesign, model: HPAMDModel) -> GainDesign:
    """The same gain (designed on ``design.model``) acting on ``model``.

    Parameters
    ----------
    design : GainDesign
        The design whose gain is kept.
    model : HPAMDModel
        The building it acts on.

    Returns
    -------
    GainDesign
    """
    if model is design.model:
        return design
    return dataclasses.replace(design, model=model, foh=foh_matrices(model.Ac, design.dt),
                               extra=design.extra | {"designed_on": design.model})


def parse_perturbation(text: str, n_storeys: int = N_STOREYS) -> Perturbation:
    """``"k=0.2,c=-0.2"`` or ``"k=0.1/0/0/0/-0.2"`` (roof first) -> :class:`Perturbation`.

    A per-storey list runs roof first: its first entry is the storey just
    below the roof, its last the storey on the ground.  ``n_storeys`` (default
    the paper's 5) is the length such a list must have.

    Parameters
    ----------
    text : str
        The perturbation, e.g. ``"k=0.2,c=-0.2"``.
    n_storeys : int, default 5
        Length a per-storey list must have.

    Returns
    -------
    Perturbation
    """
    values = {"k": 0.0, "c": 0.0}
    count = str(n_storeys)
    for part in str(text).split(","):
        key, sep, val = part.partition("=")
        key = key.strip().lower()
        if not sep or key not in values:
            raise ValueError(f"perturb must be k=E and/or c=E (E a fraction, or {count} "
                             f"separated by '/'), got {text!r}")
        try:
            nums = [float(v) for v in val.split("/")]
        except ValueError:
            raise ValueError(f"perturb: {part!r} is not a number or {count} numbers") from None
        if len(nums) not in (1, n_storeys):
            raise ValueError(f"perturb: {part!r} must be one number or {count} ({_ORDER}), "
                             f"got {len(nums)}")
        values[key] = nums[0] if len(nums) == 1 else nums
    if n_storeys != N_STOREYS:
        values = {key: v if isinstance(v, list) else [v] * n_storeys
                  for key, v in values.items()}
    return Perturbation(stiffness=values["k"], damping=values["c"])


def sensor_noise(n_samples: int, rms: float, n_outputs: int = 2, seed: int = 0) -> np.ndarray:
    """White Gaussian measurement noise (samples x outputs), RMS ``rms`` (m/s).

    Parameters
    ----------
    n_samples : int
        Number of samples.
    rms : float
        RMS of each output's noise (m/s).
    n_outputs : int, default 2
        Number of measured outputs.
    seed : int, default 0
        Seed of the random generator.

    Returns
    -------
    ndarray, shape (n_samples, n_outputs)
        Noise (m/s).
    """
    rng = np.random.default_rng(seed)
    return rng.normal(scale=float(rms), size=(int(n_samples), int(n_outputs)))


def zoh_loop(model: HPAMDModel, state_gain, dt: float, ground: bool = True):
    """``(A, F1, F0)`` of the zoh loop ``z_k = A z_{k-1} + F1 w_k + F0 w_{k-1}``.

    The loop of :func:`~control_design.loops.zoh_closed_loop` (command held,
    ground linearly interpolated) for a state gain ``state_gain`` (k x 2 n_dof,
    or its one row for one actuator) acting on ``model``: the one builder,
    :func:`~control_design.loops.delayed_loop`, without delay.  ``ground=False``:
    ``(A, None, None)``, the loop alone (its modes), without the ground's hold.

    Parameters
    ----------
    model : HPAMDModel
        The building with its AMDs.
    state_gain : array_like, shape (k, 2 n_dof) or (2 n_dof,)
        State feedback gain (N per state unit).
    dt : float
        Sampling interval (s).
    ground : bool, default True
        Whether to include the ground's hold matrices.

    Returns
    -------
    A : ndarray
        Loop matrix.
    F1, F0 : ndarray or None
        Ground input matrices of the current and the previous sample.
    """
    K = np.asarray(state_gain, float).reshape(model.n_amds, -1)
    law = DelayedLaw(output_gain=K, command_gains=np.zeros(0), D=np.eye(K.shape[1]),
                     delay=0.0)
    loop = delayed_loop(model, dt, law, ground=ground)
    if not ground:
        return loop.A, None, None
    return loop.A, loop.F1[:, 0], loop.F0[:, 0]
