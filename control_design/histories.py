"""Time histories: one array container, :class:`TimeHistory`, for every response.

* :class:`TimeHistory`: time (s), states (samples first), actuator forces (N),
  ground acceleration (m/s²) on one uniform grid; what the intersample
  (:func:`~control_design.intersample.intersample_history`) and co-simulated
  multirate (:func:`~control_design.multirate.simulate_multirate`) loops give;
* :class:`ResponseHistory`: a :class:`TimeHistory` of one design under one
  record, with every physical signal computed from it (roof absolute
  acceleration, strokes, drifts, hydraulic power, ...), written once; a
  response of the saturating engine carries, besides, which actuator limit
  acted at each sample (:class:`LimitedSignals`, its :attr:`~ResponseHistory.limited`);
* :class:`BatchResponse`: many designs under one record, states (N, T, n).

None of them imports python-control.  The python-control adapter is
:class:`~control_design.response_data.Response`, a ``control.TimeResponseData``
that holds a :class:`ResponseHistory` (``Response(history)``); the conversion
goes that way only.
"""

from __future__ import annotations

import warnings
from dataclasses import fields
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .constants import r_si_to_paper
from .deprecation import renamed
from .limited_signals import LIMITED_FIELDS, LimitedSignals
from .signals import GROUND_ACCELERATION, drift_names, floor_signal

if TYPE_CHECKING:
    from .gain import GainDesign
    from .model import HPAMDModel
    from .records import GroundMotion

__all__ = ["TimeHistory", "ResponseHistory", "BatchResponse", "LimitedSignals",
           "response_output_names", "response_output_map", "LIMITED_FIELDS"]


def response_output_names(model: HPAMDModel) -> list[str]:
    """The outputs of a :class:`~control_design.response_data.Response` of ``model``.

    Parameters
    ----------
    model : HPAMDModel

    Returns
    -------
    list of str
        ``roof_displacement``, ``roof_absolute_acceleration``, each AMD's
        ``amd_stroke``, ``actuator_stroke`` and ``actuator_force``, then the
        storey drifts ``drift_1`` .. ``drift_n``; also the outputs of
        :func:`~control_design.loops.closed_loop_statespace`.
    """
    return ([floor_signal("displacement", model.n_floors, model.n_floors),
             model.roof_acceleration_name] + model.amd_names("amd_stroke")
            + model.amd_names("actuator_stroke") + model.amd_names("actuator_force")
            + drift_names(model.n_floors))


def response_output_map(model: HPAMDModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(C_z, D_u, d_w)``: the outputs :func:`response_output_names`, ``C_z z + D_u u + d_w ẍ_g``.

    Parameters
    ----------
    model : HPAMDModel

    Returns
    -------
    C_z : ndarray, shape (p, 2 n_dof)
        On the state ``z`` (m, m/s).
    D_u : ndarray, shape (p, k)
        On the actuator forces (N).
    d_w : ndarray, shape (p,)
        On the ground acceleration (m/s²).
    """
    k, n2 = model.n_amds, 2 * model.n_dof
    c_acc, d_force, d_ground = model.roof_acceleration_terms()
    stroke = model.stroke_matrix()
    roof = np.eye(n2)[model.n_amds]
    Cz = np.vstack([roof, c_acc, stroke, stroke / model.alphas[:, None], np.zeros((k, n2)),
                    model.drift_matrix()])
    Du = np.zeros((Cz.shape[0], k))
    Du[1] = d_force
    Du[2 + 2 * k:2 + 3 * k] = np.eye(k)
    dw = np.zeros(Cz.shape[0])
    dw[1] = d_ground
    return Cz, Du, dw


def _per_amd(values: np.ndarray) -> np.ndarray:
    # (T, k) histories: one AMD's as (T,), as for the paper; several as (T, k).
    return values[:, 0] if values.shape[1] == 1 else values


class TimeHistory:
    """Arrays on one uniform time grid: the container of every time history.

    Parameters
    ----------
    time : ndarray, shape (T,)
        Sample times (s), uniformly spaced.
    state_history : ndarray, shape (T, n), or (N, T, n) for a batch
        The loop's states, samples first (m, m/s; relative to the ground).
    force : ndarray, shape (T,) or (T, k); (N, T) or (N, T, k) for a batch
        Actuator forces (N) in effect from each sample on.
    ground : ndarray, shape (T,) or (T - 1,)
        Ground acceleration (m/s²): at the samples, or held over each step
        (``T - 1`` values, the co-simulated loop).
    contact_force : ndarray, optional
        Force through the pulley besides the actuator's (N; the end stops),
        shape of ``force``; None for none.
    """

    def __init__(self, time: np.ndarray, state_history: np.ndarray, force: np.ndarray,
                 ground: np.ndarray, contact_force: np.ndarray | None = None) -> None:
        self.time = time
        self.state_history = state_history
        self.force = force
        self.ground = ground
        self.contact_force = contact_force

    @property
    def dt(self) -> float:
        """The grid's step (s)."""
        return float(self.time[1] - self.time[0])

    @property
    def states(self) -> np.ndarray:
        """:attr:`state_history` (samples first)."""
        return self.state_history

    @property
    def stop_force(self) -> np.ndarray | None:
        """:attr:`contact_force`, the end stops' mean force over each step (N).

        Returns
        -------
        ndarray or None
        """
        return self.contact_force

    def named_signals(self) -> dict:
        """The history's named signals in python-control's layout (signals, T).

        What :class:`~control_design.response_data.Response`, the one
        python-control adapter of the family, wraps; each member with named
        signals (a response, a co-simulation) says which it has.

        Returns
        -------
        dict
            ``outputs``, ``states`` (or None), ``inputs`` (or None): arrays
            (signals, T); ``output_labels``, ``state_labels``,
            ``input_labels``: their names; ``title``.
        """
        raise NotImplementedError(f"a {type(self).__name__} has no named signals")


class ResponseHistory(TimeHistory):
    """One design (or the bare structure) under one record, and its physical signals.

    What :func:`~control_design.response.simulate_history` returns;
    ``control_design.response_data.Response(history)`` is the same response
    as a ``control.TimeResponseData``.

    Parameters
    ----------
    model : HPAMDModel
        The structure and its AMDs.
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
        Details of the computation (``stable``, ``spectral_radius``; the
        end stops' ``contact_force_n`` in N).
    limited : LimitedSignals, optional
        What the saturating engine adds (None for a linear response).
    **limited_fields
        The fields of :class:`LimitedSignals`, instead of ``limited``.
    """

    def __init__(self, model: HPAMDModel, design: GainDesign | None, evaluation: str,
                 record: GroundMotion, states: np.ndarray, force: np.ndarray,
                 extra: dict | None = None, limited: LimitedSignals | None = None,
                 **limited_fields) -> None:
        extra = {} if extra is None else extra
        super().__init__(record.time, states, force, record.accel,
                         contact_force=extra.get("contact_force_n"))
        self.model = model
        self.design = design
        self.evaluation = evaluation
        self.record = record
        self.extra = extra
        if limited_fields:
            limited = LimitedSignals(**limited_fields)
        self.limited = limited

    def __getattr__(self, name: str):
        # The saturating engine's arrays read as attributes of the response.
        if name in _LIMITED_NAMES:
            limited = self.__dict__.get("limited")
            if limited is not None:
                return getattr(limited, name)
        if name == "states":
            raise AttributeError("a ResponseHistory has state_history (T, n); "
                                 "Response(history).states is python-control's (n, T)")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def states(self):
        """Not offered: :attr:`state_history` is (T, n), python-control's ``states`` (n, T)."""
        raise AttributeError("states")

    def to_time_response(self):
        """Deprecated: ``control_design.response_data.Response(history)``."""
        warnings.warn("ResponseHistory.to_time_response() is deprecated; use "
                      "control_design.response_data.Response(history)", DeprecationWarning,
                      stacklevel=2)
        from .response_data import Response  # deferred: python-control, deprecated path

        return Response(self)

    def named_signals(self) -> dict:
        """The outputs :func:`response_output_names`, the states, the ground acceleration.

        Returns
        -------
        dict
            As :meth:`TimeHistory.named_signals`; the states are a view of
            :attr:`state_history`.
        """
        return {"outputs": self.output_history(),
                "output_labels": response_output_names(self.model),
                "states": self.state_history.T, "state_labels": list(self.model.state_names),
                "inputs": self.record.accel[None], "input_labels": [GROUND_ACCELERATION],
                "title": f"{self.label()} under {self.record.name}"}

    def output_history(self) -> np.ndarray:
        """The outputs :func:`response_output_names`, python-control's layout (outputs, T).

        The rows are the signal attributes (``roof_displacement``,
        ``roof_abs_accel``, ...), written into one array: each a column or a
        difference of columns of the state, so the cost grows with the
        outputs, not with outputs x states as a product with
        :func:`response_output_map` would.
        """
        m, z = self.model, self.state_history
        k, n = m.n_amds, m.n_floors
        out = np.empty((2 + 3 * k + n, z.shape[0]))
        out[0] = self.roof_displacement
        out[1] = self.roof_abs_accel
        self._amd_rows(0, out[2:2 + k])
        np.divide(out[2:2 + k], np.atleast_1d(self._alpha)[:, None], out=out[2 + k:2 + 2 * k])
        out[2 + 2 * k:2 + 3 * k] = self.forces.T
        x = z[:, k:k + n]  # roof first: x_n .. x_1
        out[2 + 3 * k] = x[:, n - 1]  # storey 1: x_1 - 0
        # Storeys 2..n as (T, n-1) differences written into the rows'
        # transpose: numpy then walks the state once (3x faster than
        # writing through a transposed output).
        np.subtract(x[:, n - 2::-1].T, x[:, n - 1:0:-1].T, out=out[3 + 3 * k:])
        return out

    @property
    def controlled(self) -> bool:
        """Whether a controller acts (False for the bare structure)."""
        return self.design is not None

    @property
    def dt(self) -> float:
        """The sampling period (s)."""
        return self.record.dt

    @property
    def ground_accel(self) -> np.ndarray:
        """ẍ_g (m/s²)."""
        return self.record.accel

    def state(self, name: str) -> np.ndarray:
        """One state's history by name (``"roof_velocity"``), in m or m/s.

        Parameters
        ----------
        name : str
            A name of :attr:`~control_design.model.HPAMDModel.state_names`.

        Returns
        -------
        ndarray, shape (T,)
        """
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
        stops of :mod:`control_design.saturation`, :attr:`contact_force`)
        is included.
        """
        c, d_u, d_w = self.model.roof_acceleration_terms()
        force = self.force + (0.0 if self.contact_force is None else self.contact_force)
        if self.model.n_amds == 1:
            return self.state_history @ c + d_u[0] * force + d_w * self.ground_accel
        return self.state_history @ c + force @ d_u + d_w * self.ground_accel

    @property
    def roof_absolute_acceleration(self) -> np.ndarray:
        """:attr:`roof_abs_accel` under its signal name (m/s²)."""
        return self.roof_abs_accel

    def _amd_rows(self, offset: int, out: np.ndarray) -> np.ndarray:
        # Each AMD's state at ``offset`` less its floor's, as the rows of ``out`` (k, T).
        m, z = self.model, self.state_history
        k = m.n_amds
        for j in range(k):
            np.subtract(z[:, offset + j], z[:, offset + k + m.amd_floor_index(j)], out=out[j])
        return out

    def _amd_difference(self, offset: int) -> np.ndarray:
        return self._amd_rows(offset, np.empty((self.model.n_amds, self.state_history.shape[0]))).T

    @property
    def amd_stroke(self) -> np.ndarray:
        """Mass-block stroke x_a - x_f on its floor (m): (T,), or (T, k) for k AMDs."""
        return _per_amd(self._amd_difference(0))

    @property
    def _alpha(self):
        return self.model.alpha if self.model.n_amds == 1 else self.model.alphas

    @property
    def actuator_stroke(self) -> np.ndarray:
        """Actuator stroke (x_a - x_f)/α (m)."""
        return self.amd_stroke / self._alpha

    @property
    def amd_relative_velocity(self) -> np.ndarray:
        """ẋ_a - ẋ_f (m/s)."""
        return _per_amd(self._amd_difference(self.model.n_dof))

    @property
    def actuator_velocity(self) -> np.ndarray:
        """Piston velocity (ẋ_a - ẋ_f)/α (m/s): (T,), or (T, k) for k AMDs."""
        return self.amd_relative_velocity / self._alpha

    @property
    def power(self) -> np.ndarray:
        """Hydraulic power u (ẋ_a - ẋ_f)/α (W), the paper's section 4.3."""
        return self.force * self.amd_relative_velocity / self._alpha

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


_LIMITED_NAMES = frozenset(f.name for f in fields(LimitedSignals))


class BatchResponse(TimeHistory):
    """Time histories of many designs under one ground motion.

    Arrays, samples before states (the engine's layout); ``batch.history(i)``
    is member ``i`` as a :class:`ResponseHistory`.

    Parameters
    ----------
    designs : list of GainDesign or None
        None entries: the uncontrolled structure.
    models : list of HPAMDModel
        The model of each member.
    evaluation : str
        ``"foh"`` or ``"zoh"``.
    record : GroundMotion
        The ground motion at the sampling period used.
    states : ndarray, shape (N, T, 2 n_dof)
        NaN for an unstable closed loop (m, m/s).
    force : ndarray, shape (N, T), or (N, T, k) for k AMDs
        Actuator forces (N).
    stable : ndarray of bool, shape (N,)
        Spectral radius of the recursion at most ``UNSTABLE_RADIUS``.
    spectral_radius : ndarray, shape (N,)
        Of each member's recursion matrix.
    contact_force : ndarray, optional
        (N, T) forces through the pulley besides the actuator's (end stops,
        N), in the roof acceleration only; None for none.
    """

    def __init__(self, designs: list, models: list, evaluation: str, record: GroundMotion,
                 states: np.ndarray, force: np.ndarray, stable: np.ndarray,
                 spectral_radius: np.ndarray, contact_force: np.ndarray | None = None) -> None:
        super().__init__(record.time, states, force, record.accel, contact_force)
        self.designs = designs
        self.models = models
        self.evaluation = evaluation
        self.record = record
        self.stable = stable
        self.spectral_radius = spectral_radius

    def __len__(self) -> int:
        return len(self.designs)

    def history(self, i: int) -> ResponseHistory:
        """Member ``i`` as a :class:`ResponseHistory`.

        Parameters
        ----------
        i : int
            Index of the member.

        Returns
        -------
        ResponseHistory
        """
        return ResponseHistory(model=self.models[i], design=self.designs[i],
                               evaluation=self.evaluation, record=self.record,
                               states=self.state_history[i], force=self.force[i],
                               extra={"stable": bool(self.stable[i]),
                                      "spectral_radius": float(self.spectral_radius[i])})

    def __getitem__(self, i: int):
        """Member ``i`` as a :class:`~control_design.response_data.Response`."""
        from .response_data import Response  # deferred: python-control for the user's object

        return Response(self.history(i))

    def __iter__(self):
        return (self[i] for i in range(len(self)))


__getattr__ = renamed(__name__, {
    "ResponseSignals": (ResponseHistory, "ResponseHistory"),
    "LimitedHistory": (ResponseHistory, "ResponseHistory (its .limited: LimitedSignals)"),
})
