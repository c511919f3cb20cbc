"""The bilinear building's integrator: exact between yield events (docs/HYSTERESIS.md).

While no storey changes between elastic and yielding the building is linear,
so each substep is the exact exponential of an augmented linear system
(states, held command, storey offsets, ground value and slope).  A substep in
which a storey may yield or unload is searched with a cubic Hermite
interpolant and the event located by Newton steps on the exact flow (its
Taylor series); the substep goes on from there with the new stiffness.  The
substep only sets how finely yielding is looked for.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .hysteresis import DivergenceError
from .kept import arrays_key
from .storey_plants import StoreyStructure, energy_forms, van_loan

__all__ = ["BilinearStoreys"]

#: Buildings whose matrices are kept between responses (the latest first out last).
_KEPT_BUILDINGS = 8
_KEPT: collections.OrderedDict = collections.OrderedDict()


def _kept_matrices(key: tuple) -> tuple[dict, dict, dict]:
    """The status, map and stretch stores of a building, kept across responses."""
    got = _KEPT.get(key)
    if got is None:
        got = ({}, {}, {})
        _KEPT[key] = got
        while len(_KEPT) > _KEPT_BUILDINGS:
            _KEPT.popitem(last=False)
    else:
        _KEPT.move_to_end(key)
    return got


@dataclass
class _Status:
    """One set of yielding storeys: the augmented system and its substep maps."""

    A: np.ndarray  # (na, na)
    maps: np.ndarray  # (m + 1, na, na): e^{A j h}, j = 0..m
    watch: np.ndarray  # (m 3n, na): the fast check's rows at j = 1..m
    seen: np.ndarray  # ((m + 1) 2n, na): drifts and drift rates at j = 0..m
    taylor: int  # terms of the Taylor series of a fractional step
    powers: np.ndarray  # (taylor + 2, na, na): A^k
    rows_powers: np.ndarray  # (taylor + 2, 2n, na): the drift rows of A^k
    flows: np.ndarray | None  # (3, na, na) Van Loan integrals over h, or None


class BilinearStoreys(StoreyStructure):
    """The bilinear building, exact between events (module docstring).

    Parameters
    ----------
    model : HPAMDModel
        A shear building (:func:`control_design.hysteresis.storey_springs`) and its AMDs.
    hysteresis : Hysteresis
        The storeys' law, one entry per storey.
    substeps : int
        Substeps per sample.
    dt : float
        The controller's sampling period Δt (s).
    energy : bool
        Also integrate the energy balance.
    """

    def __init__(self, model, hysteresis, substeps, dt, energy: bool) -> None:
        super().__init__(model, hysteresis, substeps, dt)
        n, k, nz = self.n, self.k, self.nz
        self.iu = slice(nz, nz + k)
        self.ic = slice(nz + k, nz + k + n)
        self.ig = nz + k + n
        self.na = self.ig + 2
        self.energy = energy
        # The augmented system with every storey elastic; a yielding storey
        # removes its k' from the stiffness.
        A = np.zeros((self.na, self.na))
        A[:nz, :nz] = model.Ac
        A[:nz, self.iu] = model.Bc
        A[self.n_dof:nz, self.ic] = -self.minv_tt
        A[self.n_dof:nz, self.ig] = -1.0  # M⁻¹ E = -1: the ground's inertial load
        A[self.ig, self.ig + 1] = 1.0  # ġ = slope
        self.A0 = A
        self.yield_rows = self.minv_tt[:, :, None] * self.k_post[None, :, None] \
            * self.T[None, :, :]  # (n_dof, n, n_dof): storey i's k' term
        rows = np.zeros((2 * n, self.na))
        rows[:n, :self.n_dof] = self.T
        rows[n:, self.n_dof:nz] = self.T
        self.rows = rows
        self.Q = energy_forms(self, self.na, self.iu, self.ig) if energy else None
        # The matrices of each set of yielding storeys, kept for the next response
        # of the same building (a study's cases).
        self._statuses, self._maps, self._stretches = _kept_matrices(
            (arrays_key(model.Ac, model.Bc, model.M), hysteresis, substeps, dt, energy))
        # State of the storeys: sign of yielding (0: elastic) and plastic drift.
        self.sign = np.zeros(n)
        self.plastic = np.zeros(n)
        self.dissipated = np.zeros(n)  # Σ q_y |Δp| per storey (J)
        self.onset = np.zeros(n)  # plastic drift where the current yielding began
        self.flow_totals = np.zeros(3)
        self.yielded = np.zeros(n, bool)
        self._current = None
        self.quiet = 0  # segments in a row without a flagged substep
        # The fast check: no event possible in a substep whose end points keep
        # |d - p| below (1 - margin) d_y; a drift between two points exceeds
        # them by at most (ω h)²/8 of its amplitude, ω the fastest mode (four
        # times that here; the substep it flags is searched exactly).
        omega = float(np.max(np.abs(np.linalg.eigvals(model.Ac))))
        self.margin = min(0.5, 0.5 * (omega * self.h) ** 2 + 1e-9)

    def status(self) -> _Status:
        """The augmented system of the current yielding storeys (kept per set)."""
        if self._current is not None:
            return self._current
        yielding = self.sign != 0
        self._offsets = np.where(yielding, self.sign * self.q_y, -self.k_post * self.plastic)
        key = tuple(self.sign)
        got = self._statuses.get(key)
        if got is None:
            got = self._new_status(yielding)
            self._statuses[key] = got
        # The fast check's bounds: |d - p| of an elastic storey below (1 - margin) d_y,
        # the drift rate of a yielding one not turned back; inf: no check.
        inf = np.full(self.n, np.inf)
        near = (1.0 - self.margin) * self.dy
        bounds = np.concatenate([np.where(yielding, inf, self.plastic + near),
                                 np.where(yielding, inf, near - self.plastic),
                                 np.where(yielding, 0.0, inf)])
        self._bounds = np.tile(bounds, self.m)
        self._current = got
        return got

    def _new_status(self, yielding: np.ndarray) -> _Status:
        mask_key = tuple(yielding)
        shared = self._maps.get(mask_key)
        if shared is None:
            A = self.A0.copy()
            if yielding.any():
                A[self.n_dof:self.nz, :self.n_dof] += self.yield_rows[:, yielding, :].sum(axis=1)
            maps = np.stack([np.eye(self.na)] + [scipy.linalg.expm(A * (j * self.h))
                                                 for j in range(1, self.m + 1)])
            rho = float(np.max(np.abs(np.linalg.eigvals(A)))) * self.h
            terms = 8
            while rho ** terms / math.factorial(terms) > 1e-18 and terms < 40:
                terms += 1
            flows = van_loan(A, self.Q, self.h) if self.energy else None
            shared = (A, maps, terms, flows)
            self._maps[mask_key] = shared
        A, maps, terms, flows = shared
        n = self.n
        checks = np.concatenate([self.rows[:n], -self.rows[:n],
                                 -self.sign[:, None] * self.rows[n:]])  # (3n, na)
        watch = (checks[None] @ maps[1:]).reshape(-1, self.na)
        seen = (self.rows[None] @ maps).reshape(-1, self.na)
        powers = np.empty((terms + 2, self.na, self.na))
        powers[0] = np.eye(self.na)
        for k in range(1, terms + 2):
            powers[k] = A @ powers[k - 1]
        return _Status(A, maps, watch, seen, terms, powers, self.rows[None] @ powers, flows)
    def offsets(self) -> np.ndarray:
        """``c``: ``-k' p`` of an elastic storey, ``±q_y`` of a yielding one."""
        self.status()
        return self._offsets

    def flow(self, st: _Status, X: np.ndarray, tau: float) -> np.ndarray:
        """``e^{A τ} X`` by its Taylor series (τ at most a substep).

        Parameters
        ----------
        st : _Status
            The matrices of the current set of yielding storeys.
        X : ndarray
            The augmented state.
        tau : float
            Time (s), at most a substep.

        Returns
        -------
        ndarray
        """
        return _taylor(tau, st.taylor) @ (st.powers[:st.taylor + 1] @ X)

    # --- one segment of a sample: a held command, substeps on the grid -----------
    def advance(self, X: np.ndarray, n_sub: int) -> np.ndarray:
        """``X`` (augmented, at a grid point) after ``n_sub`` substeps, events included.

        Parameters
        ----------
        X : ndarray
            The augmented state (the held command and ground in it).
        n_sub : int
            Substeps.

        Returns
        -------
        ndarray
        """
        n = self.n
        while n_sub > 0:
            st = self.status()
            X[self.ic] = self._offsets
            rows = 3 * n * n_sub
            # Elastic storeys near yield, yielding storeys whose drift turned back.
            flagged = st.watch[:rows] @ X > self._bounds[:rows]
            if not flagged.any():
                self.quiet += 1
                if self.energy:
                    self._flows(st, X, n_sub)
                return st.maps[n_sub] @ X
            self.quiet = 0
            j = self._first_candidate(st, X, n_sub)  # in substep j: grid j - 1 to j
            if j is None:  # near yield, but no cubic of the drift reaches it
                if self.energy:
                    self._flows(st, X, n_sub)
                return st.maps[n_sub] @ X
            if j > 1:
                if self.energy:
                    self._flows(st, X, j - 1)
                X = st.maps[j - 1] @ X
            X = self._substep_with_events(X, self.h)
            n_sub -= j
        return X

    def _first_candidate(self, st: _Status, X: np.ndarray, n_sub: int) -> int | None:
        """The first substep (1..n_sub) whose drift cubic may change a storey, or None.

        The cubic Hermite interpolant of each storey's drift over each substep
        (values and rates at its ends), on a grid: an elastic storey's reaching
        ±d_y, a yielding storey's drift rate turned back at the substep's end.
        """
        n = self.n
        seen = (st.seen[:(n_sub + 1) * 2 * n] @ X).reshape(n_sub + 1, 2 * n)
        e, rate = seen[:, :n] - self.plastic, seen[:, n:] * self.h
        cubic = (_BASIS[1:, 0, None, None] * e[:-1] + _BASIS[1:, 1, None, None] * rate[:-1]
                 + _BASIS[1:, 2, None, None] * e[1:] + _BASIS[1:, 3, None, None] * rate[1:])
        elastic = self.sign == 0
        events = ((np.abs(cubic) >= self.dy).any(axis=0) & elastic) | \
            ((seen[1:, n:] * self.sign < 0.0) & ~elastic)
        hit = np.flatnonzero(events.any(axis=1))
        return int(hit[0]) + 1 if hit.size else None

    def _flows(self, st: _Status, X: np.ndarray, count: int) -> None:
        starts = st.maps[:count] @ X  # (count, na)
        self.flow_totals += np.einsum("ja,fab,jb->f", starts, st.flows, starts)

    def _substep_with_events(self, X: np.ndarray, tau: float) -> np.ndarray:
        """``X`` after ``tau`` (<= h) with every yield and unloading located inside it."""
        for _ in range(4 * self.n + 8):  # each pass changes one storey
            st = self.status()
            X[self.ic] = self._offsets
            X1 = st.maps[1] @ X if tau == self.h else self.flow(st, X, tau)
            event = self._first_event(st, X, X1, tau)
            if event is None:
                if self.energy:
                    self.flow_totals += _quadratic(
                        st.flows if tau == self.h else van_loan(st.A, self.Q, tau), X)
                return X1
            theta, storey = event
            if theta > 0:
                if self.energy:
                    self.flow_totals += _quadratic(van_loan(st.A, self.Q, theta), X)
                X = self.flow(st, X, theta)
            self._switch(storey, X)
            tau -= theta
            if tau <= 0:
                return X
        raise DivergenceError("the hysteretic integrator found more yield events in one "
                              "substep than the storeys can make: the response diverged")

    def _switch(self, i: int, X: np.ndarray) -> None:
        d = float(self.T[i] @ X[:self.n_dof])
        if self.sign[i] == 0:  # yields: the plastic drift now follows the drift
            self.sign[i] = 1.0 if d - self.plastic[i] > 0 else -1.0
            self.onset[i] = self.plastic[i]
            self.yielded[i] = True
        else:  # unloads: the plastic drift stops where it is
            p = d - self.sign[i] * self.dy[i]
            self.dissipated[i] += self.q_y[i] * abs(p - self.onset[i])
            self.plastic[i] = p
            self.sign[i] = 0.0
        self._current = None

    def _first_event(self, st: _Status, X0: np.ndarray, X1: np.ndarray, tau: float):
        """``(θ, storey)`` of the first status change within ``(0, τ]``, or None
        (``X1``: the state after ``τ`` with no change)."""
        r0, r1 = self.rows @ X0, self.rows @ X1
        n = self.n
        # Candidates, all storeys at once: an elastic storey whose drift's cubic
        # reaches ±d_y on the search grid, a yielding one whose drift rate turned.
        e0, e1 = r0[:n] - self.plastic, r1[:n] - self.plastic
        cubic = _BASIS[1:] @ np.array([e0, r0[n:] * tau, e1, r1[n:] * tau])
        elastic = self.sign == 0
        crossing = elastic & (np.abs(cubic) >= self.dy).any(axis=0)
        turned = ~elastic & (self.sign * r1[n:] < 0.0)
        if not (crossing.any() or turned.any()):
            return None
        if turned.any():
            a0, a1 = self.rows[n:] @ (st.A @ X0), self.rows[n:] @ (st.A @ X1)
        best = None
        # The drift rows of e^{At} X0 for any t: Σ t^k/k! (rows A^k X0), taken once.
        terms = st.taylor
        R0 = st.rows_powers @ X0  # (terms + 2, 2n)
        for i in np.flatnonzero(crossing | turned).tolist():
            if self.sign[i] == 0:
                e0, e1 = r0[i] - self.plastic[i], r1[i] - self.plastic[i]
                lim = self.dy[i]
                theta = _hermite_crossing(e0, e1, r0[n + i] * tau, r1[n + i] * tau, lim)
                if theta is None:
                    continue
                target = math.copysign(lim, _hermite(e0, e1, r0[n + i] * tau,
                                                     r1[n + i] * tau, theta))

                def g(t, i=i, target=target):
                    r = _taylor(t, terms) @ R0[:terms + 1]
                    return r[i] - self.plastic[i] - target, r[n + i]
            else:
                s = self.sign[i]
                theta = _hermite_crossing(s * r0[n + i], s * r1[n + i], s * a0[i] * tau,
                                          s * a1[i] * tau, 0.0, zero=True)
                if theta is None:
                    theta = 1.0

                def g(t, i=i):
                    c = _taylor(t, terms)
                    return c @ R0[:terms + 1, n + i], c @ R0[1:terms + 2, n + i]
            t = _newton(g, theta * tau, tau)
            if best is None or t < best[0]:
                best = (t, i)
        return best

    # --- the actuator's end stops (control_design.hysteretic_limits) -------------
    def invalidate(self) -> None:
        """Forget the current status after the storeys' state was set from outside."""
        self._current = None

    def impact(self, X: np.ndarray, work: float) -> None:
        """An end stop's impact changed the velocities in ``X``: book its ``work`` (J) with
        the actuator's, and unload every yielding storey whose drift it turned back.

        Parameters
        ----------
        X : ndarray
            The state just after the impact (its velocities changed).
        work : float
            The impact's work on the structure (J), booked with the actuator's.
        """
        self.flow_totals[2] += work
        rate = self.T @ X[self.n_dof:self.nz]
        for i in np.flatnonzero((self.sign != 0) & (self.sign * rate < 0)).tolist():
            self._switch(i, X)

    # --- bookkeeping ----------------------------------------------------------
    def forces_and_z(self, drifts, sign, plastic) -> tuple[np.ndarray, np.ndarray]:
        """Storey forces (N) and ``z`` for drifts with their yielding signs and plastic drifts.

        Parameters
        ----------
        drifts : ndarray, shape (..., n)
            Storey drifts (m), storey 1 first.
        sign : ndarray, shape (..., n)
            ±1 for a yielding storey, 0 for an elastic one.
        plastic : ndarray, shape (..., n)
            Plastic drifts (m).

        Returns
        -------
        forces : ndarray
        z : ndarray
        """
        z = np.where(sign != 0, sign, (drifts - plastic) / self.dy)
        return self.ratio * self.k_spring * drifts + self.q_y * z, z

    def storey_force(self, X: np.ndarray) -> np.ndarray:
        """Storey forces (N, storey 1 first) at the augmented state ``X``.

        Parameters
        ----------
        X : ndarray
            The augmented state.

        Returns
        -------
        ndarray, shape (n,)
        """
        return self.forces_and_z(self.T @ X[:self.n_dof], self.sign, self.plastic)[0]

    def hysteretic_variable(self, X: np.ndarray) -> np.ndarray:
        """``z = (d - p)/d_y`` (elastic) or the yielding sign.

        Parameters
        ----------
        X : ndarray
            The augmented state.

        Returns
        -------
        ndarray, shape (n,)
        """
        return self.forces_and_z(self.T @ X[:self.n_dof], self.sign, self.plastic)[1]

    def finish(self, X: np.ndarray) -> None:
        """Close the yielding still under way at the end (its dissipation so far).

        Parameters
        ----------
        X : ndarray
            The augmented state at the end of the record.
        """
        d = self.T @ X[:self.n_dof]
        going = self.sign != 0
        p = d - self.sign * self.dy
        self.dissipated[going] += self.q_y[going] * np.abs(p - self.onset)[going]


def _taylor(t: float, terms: int) -> np.ndarray:
    """``t^k / k!``, k = 0..terms."""
    return np.cumprod(np.concatenate(([1.0], t / np.arange(1.0, terms + 1))))


def _quadratic(W: np.ndarray, X: np.ndarray) -> np.ndarray:
    return np.einsum("a,fab,b->f", X, W, X)


def _hermite(y0, y1, m0, m1, t):
    """The cubic Hermite interpolant on [0, 1] (slopes scaled to the interval)."""
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * y1
            + (t3 - t2) * m1)


_GRID = np.linspace(0.0, 1.0, 33)
#: The Hermite basis on the search grid: values = _BASIS @ (y0, m0, y1, m1).
_BASIS = np.column_stack([2 * _GRID ** 3 - 3 * _GRID ** 2 + 1, _GRID ** 3 - 2 * _GRID ** 2 + _GRID,
                          -2 * _GRID ** 3 + 3 * _GRID ** 2, _GRID ** 3 - _GRID ** 2])


def _hermite_crossing(y0, y1, m0, m1, level, zero: bool = False):
    """First ``t`` in (0, 1] where the Hermite cubic reaches ``±level`` (``zero``: 0), or None.

    A guess for Newton's steps on the exact flow: the grid, then bisection.
    """
    vals = _BASIS @ np.array([y0, m0, y1, m1])
    over = vals < 0.0 if zero else np.abs(vals) >= level
    over[0] = False  # the start is valid: a storey that just unloaded sits at ±d_y
    if not over.any():
        return None
    j = int(np.argmax(over))
    lo, hi = _GRID[j - 1], _GRID[j]
    for _ in range(30):  # to about 1e-11 of the substep: Newton then needs one step
        mid = 0.5 * (lo + hi)
        v = _hermite(y0, y1, m0, m1, mid)
        if (v < 0.0) if zero else (abs(v) >= level):
            hi = mid
        else:
            lo = mid
    return hi


def _newton(g, t0: float, tau: float) -> float:
    """Newton steps on the exact flow ``g(t) -> (value, slope)``, kept in [0, τ]."""
    t = min(max(t0, 0.0), tau)
    for _ in range(4):
        value, slope = g(t)
        if slope == 0.0 or not math.isfinite(slope):
            break
        t_new = min(max(t - value / slope, 0.0), tau)
        # Quadratic convergence: a step of 1e-9 τ leaves an error of order 1e-18 τ.
        done = abs(t_new - t) <= 1e-9 * tau
        t = t_new
        if done:
            break
    return t


