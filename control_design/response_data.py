"""The response types: one earthquake time history (a ``control.TimeResponseData``) and a batch.

A :class:`Response` is python-control's ``TimeResponseData`` with the
toolbox's named signals: input ``ground_acceleration``, outputs
:func:`~control_design.loops.closed_loop_output_names` (``roof_displacement``,
``roof_absolute_acceleration``, each AMD's ``amd_stroke``,
``actuator_stroke`` and ``actuator_force``, the storey drifts), states the
model's :attr:`~control_design.model.HPAMDModel.state_names`, in
python-control's layout (``outputs`` (outputs, T), ``states`` (states, T)).
The physical histories are also attributes, samples first (``force``,
``amd_stroke``, ``drifts``, ..., and ``state_history`` (T, states)).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import control
import numpy as np

from .constants import r_si_to_paper
from .gain import GainDesign
from .model import HPAMDModel
from .records import GroundMotion
from .signals import GROUND_ACCELERATION, drift_names, floor_signal

__all__ = ["Response", "BatchResponse", "response_output_names"]


def response_output_names(model: HPAMDModel) -> list[str]:
    """The outputs of a :class:`Response` (and of ``closed_loop_statespace``) of ``model``."""
    return ([floor_signal("displacement", model.n_floors, model.n_floors),
             model.roof_acceleration_name] + model.amd_names("amd_stroke")
            + model.amd_names("actuator_stroke") + model.amd_names("actuator_force")
            + drift_names(model.n_floors))


def _per_amd(values: np.ndarray) -> np.ndarray:
    # (T, k) histories: one AMD's as (T,), as for the paper; several as (T, k).
    return values[:, 0] if values.shape[1] == 1 else values


class Response(control.TimeResponseData):
    """One earthquake time history, a ``control.TimeResponseData``.

    Parameters
    ----------
    model : HPAMDModel
    design : GainDesign or None
        None for the uncontrolled structure.
    evaluation : str
        ``"foh"`` or ``"zoh"``.
    record : GroundMotion
        The ground motion at the sampling period used.
    states : ndarray, shape (T, 2 n_dof)
        ``z`` at the samples, samples first (m, m/s; relative to the ground);
        :attr:`state_history` afterwards (``states`` is python-control's
        (2 n_dof, T) layout).
    force : ndarray, shape (T,) or (T, k)
        Actuator forces ``u[k] = G D z[k]`` (N); held over the sample for zoh.
        One AMD: (T,); k AMDs: (T, k).
    extra : dict, optional
    """

    def __init__(self, model: HPAMDModel, design: GainDesign | None, evaluation: str,
                 record: GroundMotion, states: np.ndarray, force: np.ndarray,
                 extra: dict | None = None) -> None:
        self.model = model
        self.design = design
        self.evaluation = evaluation
        self.record = record
        self.state_history = states
        self.force = force
        self.extra = {} if extra is None else extra
        outputs = np.vstack([self.roof_displacement[None], self.roof_abs_accel[None],
                             np.reshape(self.amd_stroke.T, (model.n_amds, -1)),
                             np.reshape(self.actuator_stroke.T, (model.n_amds, -1)),
                             np.reshape(np.asarray(force).T, (model.n_amds, -1)),
                             self.drifts.T])
        super().__init__(
            record.time, outputs, states=states.T, inputs=record.accel[None],
            output_labels=response_output_names(model), state_labels=model.state_names,
            input_labels=[GROUND_ACCELERATION], title=f"{self.label()} under {record.name}",
            sysname="hpamd")

    @property
    def controlled(self) -> bool:
        return self.design is not None

    @property
    def dt(self) -> float:
        return self.record.dt

    @property
    def ground_accel(self) -> np.ndarray:
        """ẍ_g (m/s²)."""
        return self.record.accel

    def state(self, name: str) -> np.ndarray:
        """One state's history by name (``"roof_velocity"``)."""
        return self.state_history[:, self.model.state_index(name)]

    @property
    def forces(self) -> np.ndarray:
        """Actuator forces, shape (T, k) whatever k (N)."""
        return np.reshape(self.force, (self.force.shape[0], -1))

    @property
    def structure_displacements(self) -> np.ndarray:
        """Floor displacements, roof first (m), shape (T, n)."""
        k = self.model.n_amds
        return self.state_history[:, k:k + self.model.n_floors]

    @property
    def structure_velocities(self) -> np.ndarray:
        """Floor velocities, roof first (m/s), shape (T, n)."""
        start = self.model.n_dof + self.model.n_amds
        return self.state_history[:, start:start + self.model.n_floors]

    @property
    def roof_displacement(self) -> np.ndarray:
        """x_n relative to the ground (m)."""
        return self.state_history[:, self.model.n_amds]

    @cached_property
    def roof_abs_accel(self) -> np.ndarray:
        """ẍ_n + ẍ_g (m/s²) from eq. (2) at the samples.

        A force acting through the pulley besides the actuator's (the end
        stops of :mod:`control_design.saturation`, ``extra["contact_force_n"]``)
        is included.
        """
        c, d_u, d_w = self.model.roof_acceleration_terms()
        force = self.force + self.extra.get("contact_force_n", 0.0)
        if self.model.n_amds == 1:
            return self.state_history @ c + d_u[0] * force + d_w * self.ground_accel
        return self.state_history @ c + force @ d_u + d_w * self.ground_accel

    @property
    def roof_absolute_acceleration(self) -> np.ndarray:
        """:attr:`roof_abs_accel` under its signal name."""
        return self.roof_abs_accel

    def _amd_difference(self, offset: int) -> np.ndarray:
        m, z = self.model, self.state_history
        k = m.n_amds
        return np.stack([z[:, offset + j] - z[:, offset + k + m.amd_floor_index(j)]
                         for j in range(k)], axis=1)

    @property
    def amd_stroke(self) -> np.ndarray:
        """Mass-block stroke x_a - x_f on its floor (m): (T,), or (T, k) for k AMDs."""
        return _per_amd(self._amd_difference(0))

    @property
    def actuator_stroke(self) -> np.ndarray:
        """Actuator stroke (x_a - x_f)/α (m)."""
        return self.amd_stroke / (self.model.alpha if self.model.n_amds == 1
                                  else self.model.alphas)

    @property
    def amd_relative_velocity(self) -> np.ndarray:
        """ẋ_a - ẋ_f (m/s)."""
        return _per_amd(self._amd_difference(self.model.n_dof))

    @property
    def power(self) -> np.ndarray:
        """Hydraulic power u (ẋ_a - ẋ_f)/α (W), the paper's section 4.3."""
        return self.force * self.amd_relative_velocity / (
            self.model.alpha if self.model.n_amds == 1 else self.model.alphas)

    @property
    def drifts(self) -> np.ndarray:
        """Inter-storey drifts (m), shape (T, n), storey 1 (ground-1f) first."""
        x = self.structure_displacements[:, ::-1]  # x_1 .. x_n
        return np.diff(x, axis=1, prepend=0.0)

    def to_time_response(self) -> Response:
        """The response itself (it is a ``control.TimeResponseData``); kept for callers."""
        return self

    def label(self) -> str:
        """A legend label: the design's parameters, or "uncontrolled"."""
        if self.design is None:
            return "uncontrolled"
        m = self.model
        device = (f"α = {m.alpha:g}, m_a = {m.mass:g} kg" if m.n_amds == 1
                  else f"{m.n_amds} AMDs")
        return (f"{device}, R = {r_si_to_paper(self.design.r):.3g}, "
                f"{self.design.feedback} feedback, {self.evaluation}")


@dataclass
class BatchResponse:
    """Time histories of many designs under one ground motion.

    Arrays, samples before states (the engine's layout); ``batch[i]`` is
    member ``i`` as a :class:`Response` (a ``control.TimeResponseData``).

    Attributes
    ----------
    designs : list of GainDesign or None
    evaluation : str
    record : GroundMotion
    states : ndarray, shape (N, T, 2 n_dof)
        NaN for an unstable closed loop.
    force : ndarray, shape (N, T), or (N, T, k) for k AMDs
    models : list of HPAMDModel
    stable : ndarray of bool, shape (N,)
        Spectral radius of the recursion at most ``UNSTABLE_RADIUS``.
    spectral_radius : ndarray, shape (N,)
    """

    designs: list
    models: list
    evaluation: str
    record: GroundMotion
    states: np.ndarray
    force: np.ndarray
    stable: np.ndarray
    spectral_radius: np.ndarray
    #: (N, T) forces through the pulley besides the actuator's (end stops),
    #: in the roof acceleration only; None for none.
    contact_force: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.designs)

    def __getitem__(self, i: int) -> Response:
        return Response(model=self.models[i], design=self.designs[i],
                        evaluation=self.evaluation, record=self.record,
                        states=self.states[i], force=self.force[i],
                        extra={"stable": bool(self.stable[i]),
                               "spectral_radius": float(self.spectral_radius[i])})

    def __iter__(self):
        return (self[i] for i in range(len(self)))
