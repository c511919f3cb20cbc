"""Earthquake responses of hysteretic buildings under the sampled controller (docs/HYSTERESIS.md).

The controller is today's: every Δt it samples the outputs ``y_k = D z_k``,
computes ``u_k = sat(K_y (y_k + n_k) + Σ_j K_j u_(k-j))`` (the law of
:mod:`control_design.laws`, force limit and sensor noise included), and the
command acts from ``t_k + τ``, held; the ground acceleration is the record
interpolated linearly between samples.  The gain is designed on the model
at its initial stiffness.

Between samples the structure is integrated with a substep ``h = Δt / m``:

* ``"bilinear"`` (:class:`_BilinearPlant`): the building is linear while no
  storey changes between elastic and yielding, so each substep is the exact
  exponential of an augmented linear system (states, held command, storey
  offsets, ground value and slope); a storey that yields or unloads inside a
  substep is found by a cubic Hermite search and located exactly by Newton
  steps on the exact flow, and the substep goes on from there with the new
  stiffness.  The substep only sets how finely yielding is looked for.
* ``"bouc-wen"`` (:class:`_BoucWenPlant`): classical fourth-order
  Runge-Kutta on states, ``z`` and the energy integrals, with the ground
  exact at the stages.

Written by hand: no library integrates hysteretic storeys under a sampled
controller (scipy's ``solve_ivp`` would restart at every sample and every
yield, python-control has no nonlinear stepper, OpenSees is the slow
cross-check of ``tests``), and the bilinear integrator's exactness between
events is what makes it both fast and exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from .actuator import ActuatorLimits
from .histories import ResponseHistory
from .hysteresis import Hysteresis, storey_springs
from .laws import DelayedLaw, delay_split, paper_law
from .validation import check_finite_array

__all__ = ["DEFAULT_SUBSTEPS", "HystereticHistory", "simulate_hysteretic", "storey_forces",
           "DivergenceError", "DIVERGED_DUCTILITY"]

#: Substeps per controller sample (Δt = 10 ms: a 1 ms substep).
DEFAULT_SUBSTEPS = 10
#: A ductility beyond any physical meaning: the run is stopped as diverged.
DIVERGED_DUCTILITY = 1e3
_DIVERGENCE_EVERY = 64  # samples between divergence checks


class DivergenceError(ValueError):
    """A hysteretic response that diverged (non-finite state or absurd ductility)."""


@dataclass
class _Controller:
    """The sampled law: ``u_k = sat(K_y y_k + Σ_j K_j u_(k-j) + G n_k)``."""

    output_gain: np.ndarray  # (k, r)
    command_gains: np.ndarray  # (L, k, k)
    D: np.ndarray  # (r, nz)
    whole: int  # whole samples of delay
    fraction_substeps: int  # substeps of the delay's fraction of a sample (0: none)
    force_limit: np.ndarray  # (k,), inf: none


def _controller(design, law: DelayedLaw | None, limits, substeps: int, dt: float,
                k: int, nz: int) -> _Controller:
    if design is None:  # the uncontrolled building: a controller that sends nothing
        if limits is not None or law is not None:
            raise ValueError("law and limits need a controller (design)")
        return _Controller(np.zeros((k, 1)), np.zeros((0, k, k)), np.zeros((1, nz)), 0, 0,
                           np.full(k, np.inf))
    law = paper_law(design, 0.0) if law is None else law
    if not isinstance(law, DelayedLaw):
        raise ValueError("law must be a DelayedLaw (control_design.laws) or None")
    whole, fraction, _ = delay_split(law.delay, dt)
    frac_sub = fraction * substeps / dt
    if abs(frac_sub - round(frac_sub)) > 1e-6:
        raise ValueError(f"substeps: the delay's fraction of a sample ({fraction:g} s) must "
                         f"be a whole number of substeps (Δt / substeps = "
                         f"{dt / substeps:g} s); choose substeps so that it is")
    force = np.full(k, np.inf)
    if limits is not None:
        items = list(limits) if isinstance(limits, (list, tuple)) else [limits] * k
        if len(items) != k or not all(isinstance(x, ActuatorLimits) for x in items):
            raise ValueError(f"limits must be one ActuatorLimits or one per actuator ({k})")
        for j, item in enumerate(items):
            if item.stroke_m is not None or item.velocity_m_s is not None:
                raise ValueError("limits: a hysteretic building's response models the force "
                                 "limit only (give --force-limit, not the stroke and flow "
                                 f"limits of {item.name!r})")
            force[j] = item.bounds()[0]
    return _Controller(np.asarray(law.output_gain, float), law.command_gain_blocks(),
                       np.asarray(law.D, float), whole, int(round(frac_sub)), force)


class _Structure:
    """The model's matrices and its storeys: what both integrators share."""

    def __init__(self, model, hysteresis: Hysteresis, substeps: int, dt: float) -> None:
        if hysteresis.n_storeys != model.n_floors:
            raise ValueError(f"hysteresis describes {hysteresis.n_storeys} storeys, the "
                             f"building has {model.n_floors}")
        self.model, self.hysteresis = model, hysteresis
        self.k_spring, self.T = storey_springs(model)
        self.dy, self.ratio = hysteresis.per_storey()
        self.k_post = (1.0 - self.ratio) * self.k_spring  # the yielding part k'
        self.q_y = self.k_post * self.dy
        self.n, self.k, self.n_dof = model.n_floors, model.n_amds, model.n_dof
        self.nz = 2 * self.n_dof
        self.h = dt / substeps
        self.m = substeps
        M = model.M
        self.minv_tt = np.linalg.solve(M, self.T.T)  # (n_dof, n): storey forces -> ẍ
        self.ones_m = M @ np.ones(self.n_dof)

    def energy_now(self, x, v, hyst_elastic) -> tuple[float, float]:
        """``(kinetic, strain)`` (J): the strain of the elastic parts and of the hysteretic
        springs' recoverable deformation ``hyst_elastic`` (``d_y z``)."""
        m = self.model
        d = self.T @ x
        strain = 0.5 * (x @ m.K @ x - self.k_post @ d ** 2 + self.k_post @ hyst_elastic ** 2)
        return 0.5 * v @ m.M @ v, float(strain)


def _energy_forms(st: _Structure, size: int, iu: slice, ig: int) -> np.ndarray:
    """``Q`` (3, size, size) with the input, damped and actuator powers ``Xᵀ Q X``."""
    m = st.model
    n_dof = st.n_dof
    v = slice(n_dof, 2 * n_dof)
    Q = np.zeros((3, size, size))
    Q[0, v, ig] = Q[0, ig, v] = -0.5 * st.ones_m  # -ẋᵀ M 1 ẍ_g
    Q[1, v, v] = m.C  # ẋᵀ C ẋ
    Q[2, v, iu] = 0.5 * m.B  # ẋᵀ B u
    Q[2, iu, v] = 0.5 * m.B.T
    return Q


def _van_loan(A: np.ndarray, Q: np.ndarray, tau: float) -> np.ndarray:
    """``∫_0^τ e^{Aᵀs} Q e^{As} ds`` for each of the stacked ``Q`` (Van Loan, 1978)."""
    size = A.shape[0]
    out = np.empty_like(Q)
    for i, q in enumerate(Q):
        big = np.zeros((2 * size, 2 * size))
        big[:size, :size] = -A.T
        big[:size, size:] = q
        big[size:, size:] = A
        F = scipy.linalg.expm(big * tau)
        out[i] = F[size:, size:].T @ F[:size, size:]
    return out


@dataclass
class _Status:
    """One set of yielding storeys: the augmented system and its substep maps."""

    A: np.ndarray  # (na, na)
    maps: np.ndarray  # (m + 1, na, na): e^{A j h}, j = 0..m
    watch: np.ndarray  # (m 3n, na): the fast check's rows at j = 1..m
    taylor: int  # terms of the Taylor series of a fractional step
    flows: np.ndarray | None  # (3, na, na) Van Loan integrals over h, or None


class _BilinearPlant(_Structure):
    """The bilinear building, exact between events (module docstring)."""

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
        self.Q = _energy_forms(self, self.na, self.iu, self.ig) if energy else None
        self._statuses: dict[tuple, _Status] = {}
        self._maps: dict[tuple, tuple] = {}
        # State of the storeys: sign of yielding (0: elastic) and plastic drift.
        self.sign = np.zeros(n)
        self.plastic = np.zeros(n)
        self.dissipated = np.zeros(n)  # Σ q_y |Δp| per storey (J)
        self.onset = np.zeros(n)  # plastic drift where the current yielding began
        self.flow_totals = np.zeros(3)
        self.yielded = np.zeros(n, bool)
        self._current = None
        self.quiet = 0  # segments in a row without a flagged substep
        self._stretches: dict[tuple, _Stretch] = {}
        # The fast check: no event possible in a substep whose end points keep
        # |d - p| below (1 - margin) d_y; a drift between two points exceeds
        # them by at most (ω h)²/8 of its amplitude, ω the fastest mode.
        omega = float(np.max(np.abs(np.linalg.eigvals(model.Ac))))
        self.margin = min(0.5, 2.0 * (omega * self.h) ** 2 + 1e-9)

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
            flows = _van_loan(A, self.Q, self.h) if self.energy else None
            shared = (A, maps, terms, flows)
            self._maps[mask_key] = shared
        A, maps, terms, flows = shared
        n = self.n
        checks = np.concatenate([self.rows[:n], -self.rows[:n],
                                 -self.sign[:, None] * self.rows[n:]])  # (3n, na)
        watch = (checks[None] @ maps[1:]).reshape(-1, self.na)
        return _Status(A, maps, watch, terms, flows)
    def offsets(self) -> np.ndarray:
        """``c``: ``-k' p`` of an elastic storey, ``±q_y`` of a yielding one."""
        self.status()
        return self._offsets

    def flow(self, st: _Status, X: np.ndarray, tau: float) -> np.ndarray:
        """``e^{A τ} X`` by its Taylor series (τ at most a substep)."""
        term, out, A = X, X.copy(), st.A
        for i in range(1, st.taylor + 1):
            term = (A @ term) * (tau / i)
            out += term
        return out

    # --- one segment of a sample: a held command, substeps on the grid -----------
    def advance(self, X: np.ndarray, n_sub: int) -> np.ndarray:
        """``X`` (augmented, at a grid point) after ``n_sub`` substeps, events included."""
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
            j = int(np.argmax(flagged)) // (3 * n) + 1  # in substep j: grid j - 1 to j
            if j > 1:
                if self.energy:
                    self._flows(st, X, j - 1)
                X = st.maps[j - 1] @ X
            X = self._substep_with_events(X, self.h)
            n_sub -= j
        return X

    def _flows(self, st: _Status, X: np.ndarray, count: int) -> None:
        starts = st.maps[:count] @ X  # (count, na)
        self.flow_totals += np.einsum("ja,fab,jb->f", starts, st.flows, starts)

    def _substep_with_events(self, X: np.ndarray, tau: float) -> np.ndarray:
        """``X`` after ``tau`` (<= h) with every yield and unloading located inside it."""
        for _ in range(4 * self.n + 8):  # each pass changes one storey
            st = self.status()
            X[self.ic] = self._offsets
            event = self._first_event(st, X, tau)
            if event is None:
                if self.energy:
                    self.flow_totals += _quadratic(_van_loan(st.A, self.Q, tau), X)
                return self.flow(st, X, tau)
            theta, storey = event
            if theta > 0:
                if self.energy:
                    self.flow_totals += _quadratic(_van_loan(st.A, self.Q, theta), X)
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

    def _first_event(self, st: _Status, X0: np.ndarray, tau: float):
        """``(θ, storey)`` of the first status change within ``(0, τ]``, or None."""
        X1 = self.flow(st, X0, tau)
        r0, r1 = self.rows @ X0, self.rows @ X1
        a0, a1 = self.rows[self.n:] @ (st.A @ X0), self.rows[self.n:] @ (st.A @ X1)
        n, best = self.n, None
        for i in range(n):
            if self.sign[i] == 0:
                e0, e1 = r0[i] - self.plastic[i], r1[i] - self.plastic[i]
                lim = self.dy[i]
                if max(abs(e0), abs(e1)) < (1.0 - self.margin) * lim:
                    continue
                theta = _hermite_crossing(e0, e1, r0[n + i] * tau, r1[n + i] * tau, lim)
                if theta is None:
                    continue
                target = math.copysign(lim, _hermite(e0, e1, r0[n + i] * tau,
                                                     r1[n + i] * tau, theta))

                def g(t, i=i, target=target):
                    Xt = self.flow(st, X0, t)
                    r = self.rows @ Xt
                    return r[i] - self.plastic[i] - target, r[n + i]
            else:
                s = self.sign[i]
                if s * r1[n + i] >= 0.0:
                    continue
                theta = _hermite_crossing(s * r0[n + i], s * r1[n + i], s * a0[i] * tau,
                                          s * a1[i] * tau, 0.0, zero=True)
                if theta is None:
                    theta = 1.0

                def g(t, i=i):
                    Xt = self.flow(st, X0, t)
                    return (self.rows[n + i] @ Xt,
                            float(self.rows[n + i] @ (st.A @ Xt)))
            t = _newton(g, theta * tau, tau)
            if best is None or t < best[0]:
                best = (t, i)
        return best

    # --- bookkeeping ----------------------------------------------------------
    def forces_and_z(self, drifts, sign, plastic) -> tuple[np.ndarray, np.ndarray]:
        """Storey forces (N) and ``z`` for drifts with their yielding signs and plastic drifts."""
        z = np.where(sign != 0, sign, (drifts - plastic) / self.dy)
        return self.ratio * self.k_spring * drifts + self.q_y * z, z

    def storey_force(self, X: np.ndarray) -> np.ndarray:
        """Storey forces (N, storey 1 first) at the augmented state ``X``."""
        return self.forces_and_z(self.T @ X[:self.n_dof], self.sign, self.plastic)[0]

    def hysteretic_variable(self, X: np.ndarray) -> np.ndarray:
        """``z = (d - p)/d_y`` (elastic) or the yielding sign."""
        return self.forces_and_z(self.T @ X[:self.n_dof], self.sign, self.plastic)[1]

    def finish(self, X: np.ndarray) -> None:
        """Close the yielding still under way at the end (its dissipation so far)."""
        d = self.T @ X[:self.n_dof]
        going = self.sign != 0
        p = d - self.sign * self.dy
        self.dissipated[going] += self.q_y[going] * np.abs(p - self.onset)[going]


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
    for _ in range(12):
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
    for _ in range(4):  # from the cubic's guess, quadratic convergence
        value, slope = g(t)
        if slope == 0.0 or not math.isfinite(slope):
            break
        t_new = min(max(t - value / slope, 0.0), tau)
        done = abs(t_new - t) <= 1e-12 * tau
        t = t_new
        if done:
            break
    return t


class _BoucWenPlant(_Structure):
    """The Bouc-Wen building: fourth-order Runge-Kutta per substep."""

    def __init__(self, model, hysteresis, substeps, dt, energy: bool) -> None:
        super().__init__(model, hysteresis, substeps, dt)
        n, nz = self.n, self.nz
        self.iz = slice(nz, nz + n)
        # Energy integrals: input, damped, actuator, then each storey's hysteretic work.
        self.ie = slice(nz + n, nz + 2 * n + 3)
        self.size = nz + 2 * n + 3
        m = model
        self.Ax = m.Ac[self.n_dof:nz]  # (n_dof, nz): the linear accelerations
        self.Bu = m.Bc[self.n_dof:nz]
        self.soft = self.minv_tt * self.k_post[None, :]  # (n_dof, n)
        self.flow_totals = np.zeros(3)
        self.X = np.zeros(self.size)
        self.law = (hysteresis.exponent, hysteresis.beta, hysteresis.gamma)
        self.C, self.B = m.C, m.B

    def _rate(self, X, u, g):
        n_dof, nz = self.n_dof, self.nz
        x, v, z = X[:n_dof], X[n_dof:nz], X[self.iz]
        d, dv = self.T @ x, self.T @ v
        out = np.empty_like(X)
        out[:n_dof] = v
        out[n_dof:nz] = self.Ax @ X[:nz] + self.Bu @ u - g + self.soft @ (d - self.dy * z)
        n_exp, beta, gamma = self.law
        az = np.abs(z)
        out[self.iz] = (dv - beta * np.abs(dv) * az ** (n_exp - 1) * z
                        - gamma * dv * az ** n_exp) / self.dy
        out[self.ie] = np.concatenate(([-(v @ self.ones_m) * g, v @ (self.C @ v),
                                        v @ (self.B @ u)], self.q_y * z * dv))
        return out

    def advance_rk(self, X, n_sub: int, u, g0: float, slope: float) -> np.ndarray:
        h = self.h
        for j in range(n_sub):
            g = g0 + slope * j * h
            k1 = self._rate(X, u, g)
            k2 = self._rate(X + 0.5 * h * k1, u, g + 0.5 * h * slope)
            k3 = self._rate(X + 0.5 * h * k2, u, g + 0.5 * h * slope)
            k4 = self._rate(X + h * k3, u, g + h * slope)
            X = X + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return X

    def storey_force(self, X) -> np.ndarray:
        d = self.T @ X[:self.n_dof]
        return self.ratio * self.k_spring * d + self.q_y * X[self.iz]

    def forces_and_z(self, drifts, z) -> tuple[np.ndarray, np.ndarray]:
        return self.ratio * self.k_spring * drifts + self.q_y * z, z


class HystereticHistory(ResponseHistory):
    """A :class:`~control_design.histories.ResponseHistory` of a hysteretic building.

    Besides the states and actuator forces at the samples (the force acting
    as each sample starts, as :class:`~control_design.histories.LimitedHistory`):

    Attributes
    ----------
    hysteresis : Hysteresis
    substeps : int
    storey_force : ndarray, shape (T, n)
        Storey forces (N), storey 1 (the ground storey) first.
    hysteretic_variable : ndarray, shape (T, n)
        ``z`` of each storey.
    command, controller_force : ndarray or None
        The command before and after the force limit (None uncontrolled).
    dissipated_energy : ndarray, shape (n,)
        Hysteretic energy of each storey over the record (J).
    yielded : ndarray of bool, shape (n,)
        Storeys that yielded (bilinear: entered the plastic branch;
        Bouc-Wen: a drift beyond ``d_y``).
    residual_drift : ndarray, shape (n,)
        ``d - f / k`` at the end: the drift each storey keeps when it
        unloads at its initial stiffness (m); 0 for an elastic storey.
    energy : dict or None
        With ``energy=True``: the energy balance (J) over the record,
        ``input``, ``damped``, ``actuator``, ``hysteretic``, ``kinetic``,
        ``strain`` (at the end).
    """

    def __init__(self, *, hysteresis, substeps, storey_force, hysteretic_variable,
                 command, controller_force, dissipated_energy, yielded, residual_drift,
                 energy, **arrays) -> None:
        super().__init__(**arrays)
        self.hysteresis, self.substeps = hysteresis, substeps
        self.storey_force, self.hysteretic_variable = storey_force, hysteretic_variable
        self.command, self.controller_force = command, controller_force
        self.dissipated_energy, self.yielded = dissipated_energy, yielded
        self.residual_drift, self.energy = residual_drift, energy

    @cached_property
    def roof_abs_accel(self) -> np.ndarray:
        """ẍ_n + ẍ_g (m/s²): the initial-stiffness model's, less the storeys' departure
        from their initial stiffness."""
        m = self.model
        c, d_u, d_w = m.roof_acceleration_terms()
        linear = self.state_history @ c + self.forces @ d_u + d_w * self.ground_accel
        k_spring, T = storey_springs(m)
        departure = self.storey_force - self.drifts * k_spring
        return linear - departure @ np.linalg.solve(m.M, T.T)[m.n_amds]

    @property
    def ductility(self) -> np.ndarray:
        """Peak drift over yield drift per storey, storey 1 first."""
        dy, _ = self.hysteresis.per_storey()
        return np.max(np.abs(self.drifts), axis=0) / dy


def storey_forces(history: HystereticHistory) -> np.ndarray:
    """Storey forces (N), storey 1 first, at the samples: ``history.storey_force``."""
    return history.storey_force


def simulate_hysteretic(design, record, hysteresis: Hysteresis, *, law: DelayedLaw | None = None,
                        limits=None, noise=None, model=None, dt: float | None = None,
                        substeps: int = DEFAULT_SUBSTEPS, energy: bool = False,
                        stretches: bool = True) -> HystereticHistory:
    """Earthquake response of a hysteretic building under the sampled controller.

    Parameters
    ----------
    design : GainDesign or None
        Designed on the building at its initial stiffness; None: the
        uncontrolled building of ``model`` (its AMDs free).
    record : GroundMotion
        Resampled to Δt if needed.
    hysteresis : Hysteresis
        The storeys' law (:mod:`control_design.hysteresis`); the building
        must be a shear building.
    law : DelayedLaw, optional
        Delay and command gains (:func:`control_design.laws.law_for`);
        default: the paper's law without delay.
    limits : ActuatorLimits or sequence of them, optional
        Force limits (the stroke and flow limits are not modelled here).
    noise : array_like, shape (T, r), optional
        Sensor noise on the measured outputs at the samples.
    model : HPAMDModel, optional
        For ``design=None``.
    dt : float, optional
        For ``design=None`` (default 0.01 s).
    substeps : int
        Substeps per sample (docs/HYSTERESIS.md: the convergence study).
    energy : bool
        Also integrate the energy balance (slower).
    stretches : bool
        Bilinear law: take the samples in which no storey can change (and
        the force limit does not bind) many at a time, as one linear
        recursion (the same numbers to round-off); False: sample by sample.

    Returns
    -------
    HystereticHistory

    Raises
    ------
    DivergenceError
        A non-finite state or a ductility above :data:`DIVERGED_DUCTILITY`.
    """
    from .constants import DEFAULT_DT
    from .response import prepare_record

    if not isinstance(hysteresis, Hysteresis):
        raise ValueError("hysteresis must be a control_design.hysteresis.Hysteresis")
    if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    substeps = int(substeps)
    if design is not None:
        model, step = design.model, design.dt
    else:
        if model is None:
            raise ValueError("model is required for the uncontrolled building (design=None)")
        step = DEFAULT_DT if dt is None else float(dt)
    rec = prepare_record(record, step)
    w = rec.accel
    T_len = w.size
    k = model.n_amds
    ctl = _controller(design, law, limits, substeps, step, k, 2 * model.n_dof)
    if noise is not None:
        if design is None:
            raise ValueError("noise needs a controller (design)")
        noise = check_finite_array("noise", noise, ndim=2)
        if noise.shape != (T_len, ctl.D.shape[0]):
            raise ValueError(f"noise must have shape ({T_len}, {ctl.D.shape[0]}) (samples, "
                             f"outputs), got {noise.shape}")
        noise_cmd = noise @ ctl.output_gain.T
    else:
        noise_cmd = None
    cls = _BilinearPlant if hysteresis.model == "bilinear" else _BoucWenPlant
    plant = cls(model, hysteresis, substeps, step, energy)
    return _run(plant, ctl, design, model, rec, noise_cmd, energy,
                stretches and cls is _BilinearPlant and noise is None and not energy)


#: Samples of one linear stretch at most, and quiet segments before one is tried.
STRETCH_MAX = 48
_STRETCH_AFTER = 4


@dataclass
class _Stretch:
    """The closed loop over one sample while no storey changes, as a linear recursion.

    ``ξ = [z; c; u_(k-1) .. u_(k-L)]``: ``ξ_(k+1) = A ξ_k + F1 w_(k+1) + F0 w_k``;
    the fast check's values over the sample are ``watch ξ_k + watch_w0 w_k +
    watch_w1 w_(k+1)`` and the command ``u_k = sent ξ_k``.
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


def _stretch(plant: _BilinearPlant, ctl: _Controller, dt: float) -> _Stretch:
    st = plant.status()
    key = tuple(plant.sign)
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
    got = _Stretch(A, F1, F0, watch, w0_seen, w1_seen, sent, powers, toeplitz)
    plant._stretches[key] = got
    return got


def _try_stretch(plant, ctl, sx: _Stretch, xi0, w_seg, bounds):
    """``(accepted, ξ_1..ξ_accepted, u at the accepted starts)`` of a stretch from ``ξ0``."""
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


def _run(plant, ctl, design, model, rec, noise_cmd, energy: bool,
         stretches: bool) -> HystereticHistory:
    w = rec.accel
    T_len, dt = w.size, rec.dt
    k, n, nz, m = plant.k, plant.n, plant.nz, plant.m
    states = np.zeros((T_len, nz))
    sent = np.zeros((T_len, k))  # the saturated commands u_k
    commands = np.zeros((T_len, k))
    bilinear = isinstance(plant, _BilinearPlant)
    X = np.zeros(plant.na if bilinear else plant.size)
    # Per sample: the bilinear storeys' signs and plastic drifts, Bouc-Wen's z.
    signs = np.zeros((T_len, n)) if bilinear else None
    plastic = np.zeros((T_len, n)) if bilinear else None
    zvar = None if bilinear else np.zeros((T_len, n))
    zero = np.zeros(k)
    KD = ctl.output_gain @ ctl.D  # (k, nz)
    gains = list(enumerate(ctl.command_gains, 1))
    L = len(gains)
    limited = bool(np.any(np.isfinite(ctl.force_limit)))
    lo, hi = -ctl.force_limit, ctl.force_limit
    frac, whole = ctl.fraction_substeps, ctl.whole
    size = 8
    step = 0
    while step < T_len:
        z = X[:nz]
        states[step] = z
        if bilinear:
            signs[step] = plant.sign
            plastic[step] = plant.plastic
        else:
            zvar[step] = X[plant.iz]
        if stretches and plant.quiet >= _STRETCH_AFTER and step < T_len - 1:
            sx = _stretch(plant, ctl, dt)
            hist = [sent[step - j] if step >= j else zero for j in range(1, L + 1)]
            xi0 = np.concatenate([z, plant._offsets] + hist)
            B = min(size, T_len - 1 - step)
            took, xi, u = _try_stretch(plant, ctl, sx, xi0, w[step:step + B + 1],
                                       plant._bounds)
            if took:
                states[step + 1:step + took + 1] = xi[:, :nz]
                sent[step:step + took] = commands[step:step + took] = u
                signs[step + 1:step + took + 1] = plant.sign
                plastic[step + 1:step + took + 1] = plant.plastic
                X[:nz] = xi[-1, :nz]
                step += took
                _check_divergence(plant, X, step * dt)
                size = min(STRETCH_MAX, 2 * size if took == B else max(8, 2 * took))
                if took == B:
                    continue
            plant.quiet = 0  # cut short: a few samples one by one first
            z = X[:nz]
        uc = KD @ z
        for j, gain in gains:
            if step >= j:
                uc = uc + gain @ sent[step - j]
        if noise_cmd is not None:
            uc = uc + noise_cmd[step]
        commands[step] = uc
        sent[step] = np.minimum(np.maximum(uc, lo), hi) if limited else uc
        if step == T_len - 1:
            break
        late = step - whole
        after = sent[late] if late >= 0 else zero
        if frac:
            before = sent[late - 1] if late >= 1 else zero
            segments = ((before, frac), (after, m - frac))
        else:
            segments = ((after, m),)
        slope = (w[step + 1] - w[step]) / dt
        g = w[step]
        for u, count in segments:
            if count == 0:
                continue
            if bilinear:
                X[plant.iu] = u
                X[plant.ig] = g
                X[plant.ig + 1] = slope
                X = plant.advance(X, count)
            else:
                X = plant.advance_rk(X, count, u, g, slope)
            g = g + slope * count * plant.h
        if step % _DIVERGENCE_EVERY == 0 or step == T_len - 2:
            _check_divergence(plant, X, (step + 1) * dt)
        step += 1
    # The command acting as each sample starts: the oldest one in flight.
    first = np.arange(T_len) - whole - (1 if frac else 0)
    acting_at_start = np.where((first >= 0)[:, None], sent[np.clip(first, 0, None)], 0.0)
    drifts = states[:, :plant.n_dof] @ plant.T.T
    if bilinear:
        forces, zvar = plant.forces_and_z(drifts, signs, plastic)
        plant.finish(X)
        dissipated = plant.dissipated.copy()
        yielded = plant.yielded.copy()
        flows = plant.flow_totals
    else:
        forces, _ = plant.forces_and_z(drifts, zvar)
        integrals = X[plant.ie]
        flows = integrals[:3]
        dissipated = integrals[3:] - 0.5 * plant.k_post * (plant.dy * zvar[-1]) ** 2
        yielded = np.max(np.abs(drifts), axis=0) > plant.dy
    residual = drifts[-1] - forces[-1] / plant.k_spring
    balance = None
    if energy:
        kinetic, strain = plant.energy_now(states[-1, :plant.n_dof], states[-1, plant.n_dof:],
                                           plant.dy * zvar[-1])
        balance = {"input": float(flows[0]), "damped": float(flows[1]),
                   "actuator": float(flows[2]), "hysteretic": float(np.sum(dissipated)),
                   "kinetic": kinetic, "strain": strain}
    per_amd = (lambda a: a[:, 0]) if k == 1 else (lambda a: a)
    controlled = design is not None
    return HystereticHistory(
        model=model, design=design, evaluation="zoh", record=rec, states=states,
        force=per_amd(acting_at_start),
        extra={"stable": True, "engine": f"hysteretic-{plant.hysteresis.model}"},
        hysteresis=plant.hysteresis, substeps=m, storey_force=forces,
        hysteretic_variable=zvar, command=per_amd(commands) if controlled else None,
        controller_force=per_amd(sent) if controlled else None,
        dissipated_energy=dissipated, yielded=yielded, residual_drift=residual,
        energy=balance)


def _check_divergence(plant, X, t: float) -> None:
    if not np.all(np.isfinite(X)):
        raise DivergenceError(f"the hysteretic response diverged: a non-finite state at "
                              f"t = {t:.3f} s")
    mu = np.abs(plant.T @ X[:plant.n_dof]) / plant.dy
    if np.max(mu) > DIVERGED_DUCTILITY:
        i = int(np.argmax(mu))
        raise DivergenceError(f"the hysteretic response diverged: storey {i + 1} (1 = ground "
                              f"storey) reached a ductility of {mu[i]:.3g} at t = {t:.3f} s "
                              f"(over {DIVERGED_DUCTILITY:g})")
