"""Earthquake time histories and the physical signals computed from them.

:class:`ResponseSignals` holds every signal computation of a response (roof
absolute acceleration, strokes, drifts, hydraulic power, ...), written once.
Two types use it:

* :class:`ResponseHistory`, plain arrays: what the studies and the report
  need (histories and peaks), with no python-control object and so no
  python-control import;
* :class:`~control_design.response_data.Response`, the public
  ``control.TimeResponseData`` that :func:`~control_design.response.simulate`
  returns (python-control's layout, named signals, ``to_pandas``).

:meth:`ResponseSignals.to_time_response` turns the first into the second.
The limited engine's histories (:class:`LimitedHistory`) carry, besides,
which actuator limit acted at each sample (:class:`LimitedSignals`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .constants import r_si_to_paper
from .signals import drift_names, floor_signal

if TYPE_CHECKING:
    from .gain import GainDesign
    from .model import HPAMDModel
    from .records import GroundMotion
    from .response_data import Response

__all__ = ["ResponseSignals", "ResponseHistory", "BatchResponse", "LimitedSignals",
           "LimitedHistory", "response_output_names", "LIMITED_FIELDS"]


def response_output_names(model: HPAMDModel) -> list[str]:
    """The outputs of a :class:`Response` (and of ``closed_loop_statespace``) of ``model``."""
    return ([floor_signal("displacement", model.n_floors, model.n_floors),
             model.roof_acceleration_name] + model.amd_names("amd_stroke")
            + model.amd_names("actuator_stroke") + model.amd_names("actuator_force")
            + drift_names(model.n_floors))


def _per_amd(values: np.ndarray) -> np.ndarray:
    # (T, k) histories: one AMD's as (T,), as for the paper; several as (T, k).
    return values[:, 0] if values.shape[1] == 1 else values


class ResponseSignals:
    """One earthquake time history and the physical signals computed from it.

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
        :attr:`state_history` afterwards.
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

    def _arguments(self) -> dict:
        # What the constructor of either type takes, to convert one into the other.
        return {"model": self.model, "design": self.design, "evaluation": self.evaluation,
                "record": self.record, "states": self.state_history, "force": self.force,
                "extra": self.extra}

    def to_time_response(self) -> Response:
        """These signals as a :class:`~control_design.response_data.Response`
        (a ``control.TimeResponseData``): the response itself if it is one."""
        from .response_data import Response

        return Response(**self._arguments())

    def output_history(self) -> np.ndarray:
        """The outputs :func:`response_output_names`, python-control's layout (outputs, T)."""
        k = self.model.n_amds
        return np.vstack([self.roof_displacement[None], self.roof_abs_accel[None],
                          np.reshape(self.amd_stroke.T, (k, -1)),
                          np.reshape(self.actuator_stroke.T, (k, -1)),
                          np.reshape(np.asarray(self.force).T, (k, -1)),
                          self.drifts.T])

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

    def label(self) -> str:
        """A legend label: the design's parameters, or "uncontrolled"."""
        if self.design is None:
            return "uncontrolled"
        m = self.model
        device = (f"α = {m.alpha:g}, m_a = {m.mass:g} kg" if m.n_amds == 1
                  else f"{m.n_amds} AMDs")
        return (f"{device}, R = {r_si_to_paper(self.design.r):.3g}, "
                f"{self.design.feedback} feedback, {self.evaluation}")


class ResponseHistory(ResponseSignals):
    """One earthquake time history as plain arrays (parameters of :class:`ResponseSignals`).

    What :func:`~control_design.response.simulate_history` returns: the
    signals of a :class:`~control_design.response_data.Response` without
    python-control (:meth:`to_time_response` makes the ``Response``).
    """

    @property
    def time(self) -> np.ndarray:
        """The sample times (s)."""
        return self.record.time


#: The arrays of a :class:`LimitedSignals` beyond a response's.
LIMITED_FIELDS = ("limits", "law", "engine", "xi", "command", "controller_force",
                  "flow_correction", "end_stop_force", "force_saturated", "velocity_limited",
                  "at_end_stop", "velocity_unheld")


class LimitedSignals:
    """What a response of the saturating engine carries besides its histories.

    ``force[k]`` is the actuator force at the piston as the sample that
    starts at ``t_k`` begins: the command acting then (``u_k`` without
    delay, a command in flight with one), saturated, less what the flow
    limit takes away over that sample.  The end-stop force is not part of it
    (it is in ``end_stop_force`` and in the roof acceleration).  Arrays have
    one value per sample.

    Attributes
    ----------
    limits : ActuatorLimits or None
    law : DelayedLaw
    engine : str
        ``"linear"`` (no limit bound) or ``"step"``.
    xi : ndarray, shape (T, 2 n_dof + L)
        The loop state, plant states then the L commands in flight.
    command : ndarray, shape (T,)
        The controller's command before saturation, ``K ξ_k`` (+ ``G n_k``).
    controller_force : ndarray, shape (T,)
        The command after saturation (the controller's output).
    flow_correction : ndarray, shape (T,)
        Force given up to the flow limit over the sample (N, <= 0 in effect).
    end_stop_force : ndarray, shape (T,)
        Mean force of the end stop over the sample, the end-of-sample impact
        included (N).
    force_saturated, velocity_limited, at_end_stop, velocity_unheld : ndarray of bool
        Which limit acted in the sample; ``velocity_unheld`` marks samples in
        which even ``±F`` could not hold the flow limit (the velocity then
        exceeds V at the end of the sample).
    """

    def __init__(self, *, limits=None, law=None, engine: str = "linear", **arrays) -> None:
        self.limits, self.law, self.engine = limits, law, engine
        for name in LIMITED_FIELDS[3:]:
            setattr(self, name, arrays.pop(name, None))
        super().__init__(**arrays)

    def _arguments(self) -> dict:
        return super()._arguments() | {name: getattr(self, name) for name in LIMITED_FIELDS}

    def to_time_response(self):
        """These signals as a :class:`~control_design.saturation.LimitedResponse`."""
        from .response_data import LimitedResponse

        return LimitedResponse(**self._arguments())

    @property
    def actuator_velocity(self) -> np.ndarray:
        """Piston velocity (ẋ_a - ẋ_f)/α (m/s): (T,), or (T, k) for k AMDs."""
        m = self.model
        return self.amd_relative_velocity / (m.alpha if m.n_amds == 1 else m.alphas)


class LimitedHistory(LimitedSignals, ResponseHistory):
    """A :class:`ResponseHistory` of the saturating engine (:class:`LimitedSignals`)."""


@dataclass
class BatchResponse:
    """Time histories of many designs under one ground motion.

    Arrays, samples before states (the engine's layout); ``batch[i]`` is
    member ``i`` as a :class:`~control_design.response_data.Response` (a
    ``control.TimeResponseData``), ``batch.history(i)`` as a
    :class:`ResponseHistory`.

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

    def history(self, i: int) -> ResponseHistory:
        """Member ``i`` as a :class:`ResponseHistory`."""
        return ResponseHistory(model=self.models[i], design=self.designs[i],
                               evaluation=self.evaluation, record=self.record,
                               states=self.states[i], force=self.force[i],
                               extra={"stable": bool(self.stable[i]),
                                      "spectral_radius": float(self.spectral_radius[i])})

    def __getitem__(self, i: int) -> Response:
        return self.history(i).to_time_response()

    def __iter__(self):
        return (self[i] for i in range(len(self)))
