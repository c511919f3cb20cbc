"""The python-control adapter: one response as a ``control.TimeResponseData``.

``Response(history)`` wraps a :class:`~control_design.histories.ResponseHistory`
(what the engines return) in python-control's type, with the toolbox's named
signals: input ``ground_acceleration``, outputs
:func:`~control_design.histories.response_output_names` (``roof_displacement``,
``roof_absolute_acceleration``, each AMD's ``amd_stroke``, ``actuator_stroke``
and ``actuator_force``, the storey drifts), states the model's
:attr:`~control_design.model.HPAMDModel.state_names`, in python-control's
layout (``outputs`` (outputs, T), ``states`` (states, T)).  The physical
histories are read from the history it holds (:attr:`Response.history`),
samples first: ``resp.force``, ``resp.amd_stroke``, ``resp.drifts``,
``resp.state_history`` (T, states), ...

This module imports python-control; :mod:`control_design.histories` does not.
"""

from __future__ import annotations

import warnings

import control
import numpy as np

from .deprecation import renamed
from .exceptions import extra_hint
from .histories import BatchResponse, ResponseHistory, response_output_names

__all__ = ["Response", "BatchResponse", "response_output_names"]


class Response(control.TimeResponseData):
    """One earthquake time history, a ``control.TimeResponseData`` with named signals.

    Parameters
    ----------
    history : ResponseHistory or TimeHistory
        The response's arrays (:func:`~control_design.response.simulate_history`,
        :func:`~control_design.saturation.limited_histories`, a batch member),
        or any member of the family with named signals
        (:meth:`~control_design.histories.TimeHistory.named_signals`: a
        co-simulation's ``hpamd_fmu.hosts.CosimResult``).
    **arrays
        Instead of ``history``: the parameters of
        :class:`~control_design.histories.ResponseHistory` (``model``,
        ``design``, ``evaluation``, ``record``, ``states``, ``force``,
        ``extra``).

    Attributes
    ----------
    history : ResponseHistory or TimeHistory
        The arrays and physical signals; every attribute of it (``model``,
        ``design``, ``record``, ``force`` in N, ``roof_abs_accel`` in m/s²,
        ``amd_stroke`` in m, ``drifts`` in m, ``power`` in W, the saturating
        engine's ``force_saturated``, ...) reads on the response too.
    """

    def __init__(self, history: ResponseHistory | None = None, /, **arrays) -> None:
        if history is None:
            history = ResponseHistory(**arrays)
        elif arrays:
            raise TypeError("Response takes a ResponseHistory or its parameters, not both")
        self.history = history
        signals = history.named_signals()
        super().__init__(
            history.time, signals["outputs"], inputs=signals["inputs"],
            output_labels=signals["output_labels"], input_labels=signals["input_labels"],
            title=signals["title"], sysname="hpamd", issiso=False)
        # The states as a view of the history's (python-control's constructor
        # copies them, a strided copy as large as the response itself).
        if signals["states"] is not None:
            self.x = signals["states"]
            self.nstates = self.x.shape[0]
            self.state_labels = list(signals["state_labels"])

    def __getattr__(self, name: str):
        # The physical signals live on the history (composition, not inheritance).
        history = self.__dict__.get("history")
        if history is None or name.startswith("__"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(history, name)

    def to_time_response(self) -> Response:
        """Deprecated: the response is a ``control.TimeResponseData`` already."""
        warnings.warn("Response.to_time_response() is deprecated: a Response is a "
                      "control.TimeResponseData", DeprecationWarning, stacklevel=2)
        return self

    def to_pandas(self):
        """The response as a ``pandas.DataFrame`` (python-control's), one column per signal.

        Needs the ``pandas`` extra; without it an ``ImportError`` names it.

        Returns
        -------
        pandas.DataFrame
        """
        try:
            import pandas  # noqa: F401 - deferred on purpose: the optional extra
        except ImportError:
            raise ImportError(f"Response.to_pandas() needs pandas: {extra_hint('pandas')}"
                              ) from None
        return super().to_pandas()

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
        return self.history.state(name)


__getattr__ = renamed(__name__, {
    "LimitedResponse": (Response, "Response (its .limited: LimitedSignals)"),
})
