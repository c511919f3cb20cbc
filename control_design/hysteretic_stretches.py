"""Linear stretches of the bilinear building's sampled loop, many samples at a time.

While no storey can change (and the force limit does not bind) the sampled
loop is linear: :func:`try_stretch` takes up to :data:`STRETCH_MAX` samples as
one recursion ``ξ_(k+1) = A ξ_k + F1 w_(k+1) + F0 w_k`` (powers and a
Toeplitz product), with the fast yield check of every substep, and keeps the
samples before the first that the check flags.  The same numbers as sample
by sample, to round-off (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["STRETCH_MAX", "STRETCH_AFTER", "LinearStretch", "stretch", "try_stretch"]

#: Samples of one linear stretch at most, and quiet segments before one is tried.
STRETCH_MAX = 48
STRETCH_AFTER = 4


@dataclass
class LinearStretch:
    """The closed loop over one sample while no storey changes, as a linear recursion.

    ``ξ = [z; c; u_(k-1) .. u_(k-L)]``: ``ξ_(k+1) = A ξ_k + F1 w_(k+1) + F0 w_k``;
    the fast check's values over the sample are ``watch ξ_k + watch_w0 w_k +
    watch_w1 w_(k+1)`` and the command ``u_k = sent ξ_k``.

    Parameters
    ----------
    A, F1, F0 : ndarray
        The recursion.
    watch, watch_w0, watch_w1 : ndarray
        The fast check's rows on ``ξ_k``, ``w_k`` and ``w_(k+1)``.
    sent : ndarray
        The command's rows on ``ξ_k``.
    powers : ndarray, shape (STRETCH_MAX + 1, dim, dim)
        ``A^j``.
    toeplitz : ndarray, shape (STRETCH_MAX, STRETCH_MAX, dim)
        ``A^(i-c) (A F1 + F0)`` for ``c <= i``.
    """

    A: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    watch: np.ndarray
    watch_w0: np.ndarray
    watch_w1: np.ndarray
    sent: np.ndarray
    powers: np.ndarray  # (STRETCH_MAX + 1, dim, dim): A^j
    toeplitz: np.ndarray  # (STRETCH_MAX, STRETCH_MAX, dim): A^(i-c) (A F1 + F0), c <= i


def stretch(plant, ctl, dt: float) -> LinearStretch:
    """The :class:`LinearStretch` of the plant's current yielding storeys under ``ctl``.

    Parameters
    ----------
    plant : BilinearStoreys
        The building, its current set of yielding storeys.
    ctl : object
        The sampled controller of :func:`~control_design.hysteretic_response.simulate_hysteretic`
        (its gains, delay and force limit).
    dt : float
        Sampling period Δt (s).

    Returns
    -------
    LinearStretch
    """
    st = plant.status()
    key = (ctl.key, tuple(plant.sign))
    got = plant._stretches.get(key)
    if got is not None:
        return got
    nz, n, k, m = plant.nz, plant.n, plant.k, plant.m
    L = ctl.command_gains.shape[0]
    dim = nz + n + L * k
    KD = ctl.output_gain @ ctl.D
    frac, whole = ctl.fraction_substeps, ctl.whole

    def one(xi, w0, w1):
        # The step path's sample with the force limit not binding: linear in (ξ, w).
        z, c = xi[:nz], xi[nz:nz + n]
        hist = xi[nz + n:].reshape(L, k)
        u = KD @ z + sum((g @ hist[j] for j, g in enumerate(ctl.command_gains)),
                         np.zeros(k))
        after = u if whole == 0 else hist[whole - 1]
        X = np.concatenate([z, after if not frac else hist[whole], c,
                            [w0, (w1 - w0) / dt]])
        if frac:
            seen = [st.watch[:frac * 3 * n] @ X]
            X = st.maps[frac] @ X
            X[plant.iu] = after
            seen.append(st.watch[:(m - frac) * 3 * n] @ X)
            X = st.maps[m - frac] @ X
            seen = np.concatenate(seen)
        else:
            seen = st.watch[:m * 3 * n] @ X
            X = st.maps[m] @ X
        nxt = np.concatenate([X[:nz], c, u, hist[:-1].ravel()]) if L else \
            np.concatenate([X[:nz], c])
        return nxt, seen, u

    eye = np.eye(dim)
    cols = [one(eye[i], 0.0, 0.0) for i in range(dim)]
    A = np.column_stack([c[0] for c in cols])
    watch = np.column_stack([c[1] for c in cols])
    sent = np.column_stack([c[2] for c in cols])
    zero = np.zeros(dim)
    F0, w0_seen, _ = one(zero, 1.0, 0.0)
    F1, w1_seen, _ = one(zero, 0.0, 1.0)
    powers = np.empty((STRETCH_MAX + 1, dim, dim))
    powers[0] = np.eye(dim)
    for j in range(1, STRETCH_MAX + 1):
        powers[j] = A @ powers[j - 1]
    drive = powers[:STRETCH_MAX] @ (A @ F1 + F0)  # (B, dim): A^i b
    idx = np.arange(STRETCH_MAX)
    lag = idx[:, None] - idx[None, :]
    toeplitz = np.where((lag >= 0)[:, :, None], drive[np.clip(lag, 0, None)], 0.0)
    got = LinearStretch(A, F1, F0, watch, w0_seen, w1_seen, sent, powers, toeplitz)
    plant._stretches[key] = got
    return got


def try_stretch(plant, ctl, sx: LinearStretch, xi0, w_seg, bounds):
    """``(accepted, ξ_1..ξ_accepted, u at the accepted starts)`` of a stretch from ``ξ0``.

    Parameters
    ----------
    plant : BilinearStoreys
        The building.
    ctl : object
        The sampled controller.
    sx : LinearStretch
        The stretch's recursion (:func:`stretch`).
    xi0 : ndarray
        ``ξ`` at the first sample.
    w_seg : ndarray, shape (B + 1,)
        Ground acceleration at the stretch's samples (m/s²).
    bounds : ndarray
        The fast check's bounds: beyond them a storey may change.

    Returns
    -------
    accepted : int
        Samples taken before the first that fails the check or saturates.
    xi : ndarray, shape (accepted, dim)
    u : ndarray, shape (accepted, k)
    """
    B = w_seg.size - 1
    eta0 = xi0 - sx.F1 * w_seg[0]
    eta = sx.powers[1:B + 1] @ eta0 + np.einsum("icd,c->id", sx.toeplitz[:B, :B], w_seg[:B])
    xi = eta + sx.F1[None, :] * w_seg[1:, None]
    starts = np.vstack([xi0[None], xi[:-1]])
    values = starts @ sx.watch.T + w_seg[:-1, None] * sx.watch_w0 + w_seg[1:, None] * sx.watch_w1
    u = starts @ sx.sent.T
    bad = (values > bounds).any(axis=1) | (np.abs(u) > ctl.force_limit).any(axis=1)
    accepted = int(np.argmax(bad)) if bad.any() else B
    return accepted, xi[:accepted], u[:accepted]


