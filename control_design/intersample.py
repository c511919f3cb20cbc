"""A zoh response between its samples: the structure under the held command.

:func:`intersample_history` steps the plant exactly over a grid finer than
Δt; :func:`peak_substeps` checks that such a grid divides Δt.  Used by
``hpamd simulate --peak-step`` and the time-scale evidence's 1 ms grid.
"""

from __future__ import annotations

import numpy as np

from .deprecation import renamed
from .discretize import foh_matrices, zoh_matrices
from .histories import ResponseHistory, TimeHistory
from .validation import check_positive
from .work_limits import check_count

__all__ = ["intersample_history", "peak_substeps"]

#: Relative tolerance of "the peak step divides Δt".
_DIVIDES_RTOL = 1e-9


def peak_substeps(dt: float, peak_step: float | None) -> int:
    """``Δt / peak_step`` as an integer (1 for ``None``); ValueError unless it divides Δt.

    Parameters
    ----------
    dt : float
        The sampling period Δt (s).
    peak_step : float or None
        The finer grid's step (s).

    Returns
    -------
    int
    """
    if peak_step is None:
        return 1
    h = check_positive("peak_step", peak_step)
    n = round(dt / h)
    if n < 1 or abs(n * h - dt) > _DIVIDES_RTOL * dt:
        raise ValueError(f"peak_step {peak_step!r} s must divide the sampling period "
                         f"Δt = {dt:g} s")
    return int(n)


def intersample_history(resp: ResponseHistory, substeps: int) -> TimeHistory:
    """The zoh response ``resp`` between its samples, on the grid ``Δt / substeps``.

    Parameters
    ----------
    resp : ResponseHistory or Response
        A zoh response without end stops.
    substeps : int
        Grid points per sample (>= 1).

    Returns
    -------
    TimeHistory
        Arrays of length ``(T-1)·substeps + 1``: ``states`` (n, 2 n_dof),
        ``force`` the command held over each sample (N), ``ground`` the
        record interpolated linearly (m/s²).

    Notes
    -----
    The actuator force acts on the roof directly, so the roof's acceleration
    jumps with every new command and is not smooth between samples; a peak
    read only at the samples can miss the largest values.  Between two
    samples the command is held and the record is linear, so the plant is
    stepped exactly (zero-order hold for the force, first-order hold for the
    ground) from each sample of the response.  Hand-written because the
    co-simulation engine (:mod:`control_design.multirate`) holds the ground
    and delays the command by a step, which is not this loop.  Every
    ``substeps``-th value is the response's own sample.
    """
    if resp.evaluation != "zoh":
        raise ValueError("intersample values need the zoh evaluation (a held command); "
                         f"got {resp.evaluation!r}")
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    if resp.extra.get("contact_force_n") is not None:
        raise ValueError("intersample values of a response with end stops are not "
                         "modelled (the stops act at the samples)")
    m, n = resp.model, int(substeps)
    h = resp.dt / n
    T = resp.state_history.shape[0]
    check_count("steps", (T - 1) * n + 1, f"samples ({(T - 1) * resp.dt:g} s at {h:g} s)",
                f"peak_step {h:g} s")  # before the grid is made
    Ad, Bd = zoh_matrices(m.Ac, m.Bc, h)
    f = foh_matrices(m.Ac, h)
    F1, F0 = (f.Phi @ m.Ec)[:, 0], ((f.P1 - f.Phi) @ m.Ec)[:, 0]
    fine_t = h * np.arange((T - 1) * n + 1)
    w = np.interp(fine_t, resp.time, resp.ground_accel)
    u = np.concatenate([np.repeat(resp.force[:-1], n, axis=0), resp.force[-1:]])
    # One actuator: an outer product; several: forces (T-1, k) x Bdᵀ.
    held = (np.outer(resp.force[:-1], Bd[:, 0]) if m.n_amds == 1
            else resp.force[:-1] @ Bd.T)
    states = np.empty((fine_t.size, Ad.shape[0]))
    states[::n] = resp.state_history
    z = resp.state_history[:-1]
    for j in range(1, n):  # all intervals at once, one substep at a time
        z = (z @ Ad.T + held
             + np.outer(w[j::n][:T - 1], F1) + np.outer(w[j - 1::n][:T - 1], F0))
        states[j::n] = z
    return TimeHistory(time=fine_t, state_history=states, force=u, ground=w)


__getattr__ = renamed(__name__, {
    "IntersampleHistory": (TimeHistory, "control_design.histories.TimeHistory"),
})
