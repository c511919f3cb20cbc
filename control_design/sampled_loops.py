"""The sampled-data loops of a control law: the plant held over a step, the
command register with its delay, and the ground's first-order hold.

:func:`register_loop` is the one builder of the zoh loops; :func:`delayed_loop`
applies it once per sample, :func:`sampled_loop` chooses between it and the
paper's first-order hold of eqs. (19)-(22).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .discretize import FOHMatrices, foh_matrices, zoh_matrices
from .kept import kept_discretization
from .laws import DelayedLaw, delay_split, hold_matrices
from .model import HPAMDModel
from .validation import check_choice

__all__ = ["DelayedLoop", "delayed_loop", "sampled_loop", "HOLDS", "ground_hold",
           "register_loop", "step_hold"]


@dataclass(frozen=True)
class DelayedLoop:
    """Closed loop ``ξ_k = A ξ_{k-1} + F_1 w_k + F_0 w_{k-1}``, ``u_k = K ξ_k``.

    ``ξ = [z; u_{k-1}; ...; u_{k-L}]`` (each ``u`` the p actuator forces); the
    first 2 n_dof states are the plant's.  ``A = Phi + Gamma K``: ``Phi`` and
    ``Gamma`` are the open loop ``ξ_k = Phi ξ_{k-1} + Gamma u_{k-1} + ...``
    (the saturating engine of :mod:`control_design.saturation` clips ``u``
    between the two).  ``end_slot`` is the index in ``ξ_{k-1}`` of the first
    of the p commands acting at the end of the step (None: the new command
    ``u_{k-1}`` itself).  ``F1`` and ``F0`` are None for a loop built without
    the ground's hold (``delayed_loop(..., ground=False)``).

    Attributes
    ----------
    A : ndarray, shape (N, N)
        The closed loop's map of ``ξ`` over one sample.
    F1, F0 : ndarray, shape (N, 1), or None
        The ground acceleration's weights ``w_k``, ``w_{k-1}``.
    K : ndarray, shape (p, N)
        Gain from ``ξ`` to the new commands.
    dt : float
        Sampling period (s).
    delay : float
        Loop delay (s).
    n_in_flight : int
        ``L``, the commands in flight (the register's slots).
    Phi, Gamma : ndarray, optional
        The open loop ``ξ_k = Phi ξ_{k-1} + Gamma u_{k-1}``.
    end_slot : int, optional
        See above.
    """

    A: np.ndarray
    F1: np.ndarray | None
    F0: np.ndarray | None
    K: np.ndarray
    dt: float
    delay: float
    n_in_flight: int
    Phi: np.ndarray | None = None
    Gamma: np.ndarray | None = None
    end_slot: int | None = None

    @property
    def n_inputs(self) -> int:
        """Number of actuators p."""
        return int(self.K.shape[0])

    @property
    def first_slot(self) -> int | None:
        """Index of the first of the commands acting as a sample starts (None: the new one)."""
        if not self.n_in_flight:
            return None
        return self.A.shape[0] - self.n_inputs


def ground_hold(model: HPAMDModel, dt: float,
                foh: FOHMatrices | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(F1, F0)``, shape (2 n_dof, 1): the exact first-order hold of a linear record.

    Parameters
    ----------
    model : HPAMDModel
    dt : float
        Sampling period (s).
    foh : FOHMatrices, optional
        The hold's matrices (default ``foh_matrices(A_c, Δt)``), e.g. a
        design's own.

    Returns
    -------
    F1, F0 : ndarray, shape (2 n_dof, 1)
        Weights of ``w[k]`` and ``w[k-1]``.
    """
    f = kept_discretization("foh", model.Ac, None, dt) if foh is None else foh
    return f.Phi @ model.Ec, (f.P1 - f.Phi) @ model.Ec


#: Holds of the command in :func:`sampled_loop`: ``"zoh"`` (held over the
#: sample, the sampled-data loop) or ``"foh"`` (eqs. (19)-(22), the paper's
#: first-order hold of an instantaneous law).
HOLDS = ("zoh", "foh")


def _foh_loop(model: HPAMDModel, dt: float, law: DelayedLaw,
              foh: FOHMatrices | None) -> DelayedLoop:
    # Eqs. (20)-(22): u[k] = G D z[k] enters eq. (3) at both ends of the sample.
    if delay_split(law.delay, dt)[2]:
        raise ValueError("the first-order hold (eq. 20) is an instantaneous law: no delay")
    fohm = foh_matrices(model.Ac, dt) if foh is None else foh
    GD = np.asarray(law.output_gain) @ law.D
    B1, _ = fohm.input_matrices(model.Bc)
    lhs = np.eye(B1.shape[0]) - B1 @ GD
    Au = np.linalg.solve(lhs, fohm.A - fohm.P2 @ model.Bc @ GD)
    E1 = np.linalg.solve(lhs, (fohm.P1 + fohm.P2) @ model.Ec)
    E0 = -np.linalg.solve(lhs, fohm.P2 @ model.Ec)
    return DelayedLoop(A=Au, F1=E1, F0=E0, K=GD, dt=fohm.dt, delay=0.0, n_in_flight=0)


def sampled_loop(model: HPAMDModel, dt: float, law: DelayedLaw, hold: str = "zoh",
                 foh: FOHMatrices | None = None) -> DelayedLoop:
    """The closed loop of ``law`` on ``model`` sampled at ``dt``, by its command hold.

    ``hold="zoh"``: :func:`delayed_loop` (any delay, :func:`register_loop`
    per sample); ``hold="foh"``: eqs.
    (19)-(22), no delay (``Phi`` and ``Gamma`` are then None).  ``foh``: the
    first-order-hold matrices to use (default ``foh_matrices(A_c, Δt)``), e.g.
    a design's own.

    Parameters
    ----------
    model : HPAMDModel
    dt : float
        Sampling period (s).
    law : DelayedLaw
        The control law with its delay.
    hold : {"zoh", "foh"}
        The command's hold (:data:`HOLDS`).
    foh : FOHMatrices, optional
        The first-order-hold matrices.

    Returns
    -------
    DelayedLoop
    """
    check_choice("hold", hold, HOLDS)
    if hold == "foh":
        return _foh_loop(model, dt, law, foh)
    return delayed_loop(model, dt, law, foh)


def step_hold(model: HPAMDModel, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_h, B_h, E_h)``: the plant with its forces and the ground held over one step ``h``.

    One zero-order hold of ``[B_c E_c]`` (the structure FMU's own matrices):
    the co-simulation grid, where the ground acceleration too is held per step.

    Parameters
    ----------
    model : HPAMDModel
    step : float
        The step ``h`` (s).

    Returns
    -------
    A_h : ndarray, shape (2 n_dof, 2 n_dof)
    B_h : ndarray, shape (2 n_dof, p)
    E_h : ndarray, shape (2 n_dof, 1)
    """
    p = model.Bc.shape[1]
    A, BE = zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), step)
    return A, BE[:, :p], BE[:, p:]


def register_loop(hold: tuple, K: np.ndarray, command_gains: np.ndarray, *, whole: int = 0,
                  ratio: int = 1, slots: int | None = None,
                  history: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A sampled-data loop with its command register: the one builder of the zoh loops.

    The plant is held over steps ``h``, ``z_{j+1} = A_d z_j + Γ_a v_{j-m} +
    Γ_b v_{j-m-1}`` (``v_{j-m-1}`` over the start of the step, ``v_{j-m}``
    over the rest; ``v_j`` the controller's latest command); the controller
    samples every ``ratio`` steps, ``v_j = K z_j + Σ_i K_i c_{k-i}``, and holds
    ``v_j = v_{j-1}`` in between.  :func:`delayed_loop` is one step per sample
    (``ratio = 1``, the delay split into ``m`` samples and a fraction);
    :func:`~control_design.multirate.lifted_matrix` is the co-simulation's
    ``ratio = N`` steps of ``h`` with a latency of ``m`` steps.

    Parameters
    ----------
    hold : tuple
        ``(A_d, Γ_a, Γ_b)``; ``Γ_b`` None: ``v_{j-m}`` acts over the whole step.
    K : ndarray, shape (p, n)
        State gain ``G D``.
    command_gains : array_like, shape (L, p, p)
        ``K_i`` on the previous commands ``c_{k-i}``.
    whole : int
        ``m``, whole steps from a sample to its command.
    ratio : int
        Steps per controller period.
    slots : int, optional
        ``R``, the register's slots ``v_{j-1} .. v_{j-R}`` (default: the ``m``
        or ``m + 1`` the plant reads).
    history : int
        ``g``, previous commands ``c_{k-1} .. c_{k-g}`` kept apart from the
        register; 0 (``ratio = 1`` only): they are the register's slots.

    Returns
    -------
    A : ndarray
        The map of ``ξ = [z; v_{j-1} .. v_{j-R}; c_{k-1} .. c_{k-g}]`` over one
        controller period, from a sample step.
    Phi, Gamma, K_s : ndarray
        The sample step's open loop ``ξ⁺ = Phi ξ + Gamma v``, ``v = K_s ξ``.
    """
    Ad, Ga, Gb = hold
    n, p = Ga.shape
    cg = np.asarray(command_gains, float).reshape(-1, p, p)
    used = whole + (Gb is not None)
    R = used if slots is None else slots
    if R < used or (ratio > 1 and R < 1):
        raise ValueError(f"slots: {R} cannot hold the commands of latency {whole} at "
                         f"{ratio} steps per sample")
    if cg.shape[0] > (history if history or ratio > 1 else R):
        raise ValueError(f"command_gains: {cg.shape[0]} gains, the register keeps "
                         f"{history or R} previous commands")
    c0 = n + R * p
    size = c0 + history * p

    def slot(j: int) -> slice:  # v_{j-i} in ξ_j (history: c_{k-i} after the register)
        return slice(n + (j - 1) * p, n + j * p)

    Phi = np.zeros((size, size))
    Gam = np.zeros((size, p))
    Phi[:n, :n] = Ad
    if whole == 0:
        Gam[:n] += Ga
    else:
        Phi[:n, slot(whole)] += Ga
    if Gb is not None:
        Phi[:n, slot(whole + 1)] += Gb
    if R:
        Gam[slot(1)] = np.eye(p)
        for j in range(2, R + 1):
            Phi[slot(j), slot(j - 1)] = np.eye(p)
    Ks = np.zeros((p, size))
    Ks[:, :n] = K
    for i in range(cg.shape[0]):
        Ks[:, slot(i + 1 + R) if history else slot(i + 1)] = cg[i]
    held = Phi.copy()  # between samples the previous commands stay
    held[c0:, c0:] = np.eye(history * p)
    Gs = Gam.copy()
    if history:  # at a sample they shift the new command in
        Gs[slot(R + 1)] = np.eye(p)
        for i in range(2, history + 1):
            Phi[slot(R + i), slot(R + i - 1)] = np.eye(p)
    A = Phi + Gs @ Ks
    if ratio > 1:
        Kh = np.zeros((p, size))
        Kh[:, slot(1)] = np.eye(p)
        step = held + Gam @ Kh
        for _ in range(ratio - 1):
            A = step @ A
    return A, Phi, Gs, Ks


def delayed_loop(model: HPAMDModel, dt: float, law: DelayedLaw,
                 foh: FOHMatrices | None = None, ground: bool = True) -> DelayedLoop:
    """The sampled-data loop of ``law`` with its delay, exact for ZOH commands.

    The zoh builder of :func:`sampled_loop`: the zoh loop (:func:`zoh_closed_loop`,
    no delay), the delayed loops, the saturating engine's open loop and the
    robustness study's loops (:func:`~control_design.perturb.zoh_loop`) all
    come from here, one step of :func:`register_loop` per sample (the
    co-simulation's loop is the same builder over its steps ``h``).  The
    ground acceleration enters by the first-order hold (it is a linearly
    interpolated record); ``foh`` (default: ``foh_matrices(A_c, Δt)``) gives
    the hold's matrices, e.g. a design's own.  ``ground=False`` leaves the
    ground's ``F1``, ``F0`` out (None): a modal table needs the loop alone.

    Parameters
    ----------
    model : HPAMDModel
    dt : float
        Sampling period (s).
    law : DelayedLaw
        The control law with its delay.
    foh : FOHMatrices, optional
        The ground's first-order-hold matrices.
    ground : bool
        Whether to build the ground's ``F1``, ``F0`` (default True).

    Returns
    -------
    DelayedLoop
    """
    m, frac, L = delay_split(law.delay, dt)
    n = model.Ac.shape[0]
    Ad, Ga = hold_matrices(model, dt - frac)
    Gb = None
    if frac > 0:  # u_{k-m-1} over the first τ_f of the sample, u_{k-m} after
        Ef, Gf = hold_matrices(model, frac)
        Ad, Gb = Ad @ Ef, Ad @ Gf
    cg = law.command_gain_blocks()
    if cg.shape[0] != L:
        raise ValueError(f"command_gains must have {L} entries for delay {law.delay:g} s "
                         f"at dt {dt:g} s, got {cg.shape[0]}")
    A, Phi, Gam, K = register_loop((Ad, Ga, Gb), np.asarray(law.output_gain) @ law.D, cg,
                                   whole=m)
    # Ground: exact FOH of a piecewise-linear record, same matrices as zoh.
    F1 = F0 = None
    if ground:
        F1 = np.zeros((A.shape[0], 1))
        F0 = np.zeros((A.shape[0], 1))
        F1[:n], F0[:n] = ground_hold(model, dt, foh)
    return DelayedLoop(A=A, F1=F1, F0=F0, K=K, dt=dt, delay=law.delay,
                       n_in_flight=L, Phi=Phi, Gamma=Gam,
                       end_slot=None if m == 0 else n + (m - 1) * K.shape[0])
