"""What every host returns, and the inputs they share."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from control_design.metrics import history_peaks as peak_metrics

__all__ = ["CosimResult", "CosimError", "RECORDED_OUTPUTS", "HOST_SCHEMES"]

#: Structure outputs every host records, in this order (the first two feed
#: the controller).
RECORDED_OUTPUTS = ("roof_velocity", "amd_velocity", "roof_displacement",
                    "roof_absolute_acceleration", "amd_displacement", "amd_stroke")

#: Coupling scheme of each host (see control_design.multirate.SCHEMES).
HOST_SCHEMES = {"fmpy": ("jacobi",), "container": ("jacobi", "gauss-seidel"),
                "libcosim": ("jacobi",), "ecos": ("jacobi",)}


class CosimError(RuntimeError):
    """A co-simulation failed: an FMU returned a non-OK status (its log is in the message)."""


@dataclass
class CosimResult:
    """Time histories on the communication grid ``t_j = t_0 + j h`` and their peaks.

    Attributes
    ----------
    host, scheme : str
    step : float
        Communication step h (s).
    time : ndarray, shape (n + 1,)
    outputs : dict of str -> ndarray, shape (n + 1,)
        The structure's :data:`RECORDED_OUTPUTS` at each communication point.
    force : ndarray, shape (n + 1,) or (n + 1, k)
        Controller output at each communication point (the force the
        structure holds over the following step); one column per AMD for
        several.
    metrics : dict
        :func:`control_design.metrics.history_peaks` of the histories.
    info : dict
        Host-specific details (FMU paths, parameters, timings).
    """

    host: str
    scheme: str
    step: float
    time: np.ndarray
    outputs: dict
    force: np.ndarray
    metrics: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        # The paper's peaks; a pair with several AMDs has no single amd_stroke.
        if not self.metrics and "amd_stroke" in self.outputs:
            self.metrics = peak_metrics(self.outputs["roof_displacement"],
                                        self.outputs["roof_absolute_acceleration"],
                                        self.outputs["amd_stroke"], self.force)
