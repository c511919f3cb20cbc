"""Closed loops of a design: the sampled-data (zoh), eq. (20) (foh), continuous,
delayed and study-case loops ``z_{k+1} = A z_k + F_1 w_{k+1} + F_0 w_k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .constants import DEFAULT_DT, N_STOREYS
from .discretize import FOHMatrices, foh_matrices, zoh_matrices
from .gain import GainDesign
from .histories import response_output_map, response_output_names
from .kept import kept_discretization
from .laws import DELAY_LAWS, DelayedLaw, delay_split, hold_matrices, law_for, paper_law
from .model import HPAMDModel
from .signals import GROUND_ACCELERATION, drift_names
from .validation import check_choice, check_positive

if TYPE_CHECKING:
    import control

__all__ = ["RESPONSE_EVALUATIONS", "DEFAULT_EVALUATION", "recursion_matrices", "EVALUATIONS",
           "foh_closed_loop", "zoh_closed_loop", "continuous_closed_loop", "closed_loop_matrix",
           "closed_loop_statespace", "closed_loop_initial_state", "CLOSED_LOOP_OUTPUTS",
           "closed_loop_output_names",
           "DelayedLoop", "delayed_loop", "sampled_loop", "HOLDS", "ground_hold",
           "register_loop", "step_hold", "loop_matrices"]

from .constants import DEFAULT_EVALUATION, EVALUATIONS, RESPONSE_EVALUATIONS  # noqa: E402,F401


def foh_closed_loop(design: GainDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_u, E_1, E_0)`` of eqs. (20)-(22) for the ground input.

    ``z[k] = A_u z[k-1] + E_1 w[k] + E_0 w[k-1]`` (eq. 19): :func:`sampled_loop`
    with the paper's hold.

    Parameters
    ----------
    design : GainDesign
    """
    loop = sampled_loop(design.model, design.dt, paper_law(design, 0.0), hold="foh",
                        foh=design.foh)
    return loop.A, loop.F1, loop.F0


def zoh_closed_loop(design: GainDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled-data loop ``z[k] = A_z z[k-1] + F_1 w[k] + F_0 w[k-1]``.

    The command ``u[k-1] = G D z[k-1]`` is held over the interval while the
    ground acceleration, a linearly interpolated record, enters by the exact
    first-order hold of the same matrices: :func:`delayed_loop` of the
    paper's law without delay.

    Parameters
    ----------
    design : GainDesign
    """
    loop = delayed_loop(design.model, design.dt, paper_law(design, 0.0), foh=design.foh)
    return loop.A, loop.F1, loop.F0


def continuous_closed_loop(design: GainDesign) -> np.ndarray:
    """``A_c + B_c G D``: the same gain applied in continuous time."""
    return design.model.Ac + design.model.Bc @ design.state_gain


def closed_loop_matrix(design: GainDesign, evaluation: str = DEFAULT_EVALUATION) -> np.ndarray:
    """The closed-loop system matrix of one evaluation (see module docs).

    Parameters
    ----------
    design : GainDesign
    evaluation : {"zoh", "foh", "continuous"}
    """
    check_choice("evaluation", evaluation, EVALUATIONS)
    if evaluation == "foh":
        return foh_closed_loop(design)[0]
    if evaluation == "zoh":
        return zoh_closed_loop(design)[0]
    return continuous_closed_loop(design)


def _feedback_closed_loop(design: GainDesign, evaluation: str = "foh") -> control.StateSpace:
    """The loop of the fed-back outputs, closed by ``control.feedback``: a pole cross-check.

    The plant is discretised by ``control.sample_system`` (``"foh"`` or
    ``"zoh"``) or kept continuous, restricted to the fed-back outputs (its
    only input is the actuator force, its outputs the fed-back signals), and
    closed with ``control.feedback(plant, G, sign=+1)``.  Its poles cross-check
    :func:`closed_loop_matrix`; for the earthquake response use
    :func:`closed_loop_statespace`.
    """
    import control  # deferred: only the python-control objects need it

    check_choice("evaluation", evaluation, EVALUATIONS)
    model = design.model
    plant = control.ss(model.Ac, model.Bc, design.D, 0)
    if evaluation != "continuous":
        plant = control.sample_system(plant, design.dt, method=evaluation)
    return control.feedback(plant, design.gain, sign=1)


#: Outputs of :func:`closed_loop_statespace` for the paper's frame (one AMD, five
#: floors), the FMUs' names (SI units); :func:`closed_loop_output_names` for any model.
CLOSED_LOOP_OUTPUTS = ("roof_displacement", "roof_absolute_acceleration", "amd_stroke",
                       "actuator_stroke", "actuator_force", *drift_names(N_STOREYS))


def closed_loop_output_names(model: HPAMDModel) -> list[str]:
    """Outputs of :func:`closed_loop_statespace` of ``model``: roof displacement and
    absolute acceleration, each AMD's ``amd_stroke``, ``actuator_stroke`` and
    ``actuator_force``, then the storey drifts ``drift_1`` .. ``drift_n``; the
    outputs of a :class:`~control_design.response.Response` too."""
    return response_output_names(model)


def closed_loop_statespace(design: GainDesign,
                           evaluation: str = DEFAULT_EVALUATION) -> control.StateSpace:
    """The sampled closed loop from the ground acceleration to the physical signals.

    A discrete python-control ``StateSpace`` (``dt`` = the design's Δt) with
    input ``ground_acceleration`` (m/s²) and outputs
    :func:`closed_loop_output_names` (:data:`CLOSED_LOOP_OUTPUTS` for the
    paper): ``roof_displacement`` (m, relative to the ground),
    ``roof_absolute_acceleration`` (m/s²), ``amd_stroke[_j]`` x_a - x_f (m),
    ``actuator_stroke[_j]`` (x_a - x_f)/α (m), ``actuator_force[_j]`` (N) and
    the inter-storey drifts ``drift_1`` (ground-1f) .. ``drift_n`` (m).
    ``control.forced_response(sys, T, record, X0)`` on the record sampled at
    Δt, with ``X0 = closed_loop_initial_state(design, record[0])`` (the
    structure at rest), gives :func:`~control_design.response.simulate`'s
    histories; ``X0 = 0`` does too when the record starts at zero.

    The ground acceleration enters as in :func:`recursion_matrices`, by the
    first-order hold ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]``; the states
    are ``ξ[k] = z[k] - F1 w[k]`` (python-control's form of a held input), so
    ``ξ[k+1] = A ξ[k] + (A F1 + F0) w[k]`` and ``y = C ξ + (C F1 + D) w``.

    Parameters
    ----------
    design : GainDesign
    evaluation : {"zoh", "foh"}
        ``"zoh"`` (default, as ``simulate`` and ``hpamd simulate``): the
        command held over the sample; ``"foh"``: eq. (19)-(22).

    Returns
    -------
    control.StateSpace
    """
    import control  # deferred: only the python-control objects need it

    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign")
    model = design.model
    A, F1, F0, K = recursion_matrices(design, evaluation)
    n = A.shape[0]
    Cz, Du, dw = response_output_map(model)
    Cz, Dw = Cz + Du @ K.reshape(model.n_amds, n), dw[:, None]  # u = K z
    F1, F0 = F1.reshape(n, 1), F0.reshape(n, 1)
    return control.ss(A, A @ F1 + F0, Cz, Cz @ F1 + Dw, design.dt,
                      inputs=[GROUND_ACCELERATION], outputs=closed_loop_output_names(model),
                      states=[f"xi_{name}" for name in model.state_names],
                      name=f"closed_loop_{evaluation}")


def closed_loop_initial_state(design: GainDesign, ground_acceleration_0: float,
                              evaluation: str = DEFAULT_EVALUATION) -> np.ndarray:
    """The state of :func:`closed_loop_statespace` for the structure at rest, ``-F1 w[0]``.

    Parameters
    ----------
    design : GainDesign
    ground_acceleration_0 : float
        The record's first sample (m/s²).
    evaluation : {"zoh", "foh"}

    Returns
    -------
    ndarray, shape (2 n_dof,)
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    F1 = recursion_matrices(design, evaluation)[1]
    return -F1 * float(ground_acceleration_0)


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

    ``foh`` (default ``foh_matrices(A_c, Δt)``) gives the hold's matrices,
    e.g. a design's own.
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
    """
    check_choice("hold", hold, HOLDS)
    if hold == "foh":
        return _foh_loop(model, dt, law, foh)
    return delayed_loop(model, dt, law, foh)


def step_hold(model: HPAMDModel, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_h, B_h, E_h)``: the plant with its forces and the ground held over one step ``h``.

    One zero-order hold of ``[B_c E_c]`` (the structure FMU's own matrices):
    the co-simulation grid, where the ground acceleration too is held per step.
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


def recursion_matrices(
    design: GainDesign | None,
    evaluation: str = DEFAULT_EVALUATION,
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, F1, F0, K)`` of ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]``, ``u = K z``.

    Parameters
    ----------
    design : GainDesign or None
        The controller; ``None`` for the uncontrolled structure (``K = 0``).
    evaluation : {"foh", "zoh"}
    model : HPAMDModel, optional
        Required when ``design`` is None.
    dt : float, optional
        Sampling period for ``design=None`` (default 0.01 s).

    Returns
    -------
    A : ndarray, shape (2 n_dof, 2 n_dof)
    F1, F0 : ndarray, shape (2 n_dof,)
    K : ndarray, shape (2 n_dof,) for one actuator, (p, 2 n_dof) for p
        ``G D`` (zero without control).
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    if design is None:
        if not isinstance(model, HPAMDModel):
            raise ValueError("model is required (an HPAMDModel) when design is None")
        step = check_positive("dt", DEFAULT_DT if dt is None else dt)
        fohm = foh_matrices(model.Ac, step)
        # G = 0: eq. (19) with A_u = A; the zoh loop is the same recursion.
        A = fohm.A
        F1 = (fohm.P1 + fohm.P2) @ model.Ec
        F0 = -fohm.P2 @ model.Ec
        p = model.n_amds
        K = np.zeros(A.shape[0]) if p == 1 else np.zeros((p, A.shape[0]))
    else:
        if not isinstance(design, GainDesign):
            raise ValueError("design must be a GainDesign or None")
        loop = foh_closed_loop if evaluation == "foh" else zoh_closed_loop
        A, F1, F0 = loop(design)
        K = design.state_gain
        K = K[0] if K.shape[0] == 1 else K
    return A, F1[:, 0], F0[:, 0], np.array(K, dtype=float)


def loop_matrices(
    design: GainDesign,
    evaluation: str,
    delay: float = 0.0,
    law: str = "paper",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, F1, F0, K_act)`` of a closed loop, ``K_act s[k]`` the force acting at sample k.

    ``delay = 0``: :func:`control_design.loops.recursion_matrices`.
    ``delay > 0`` (``evaluation="zoh"`` only): the sampled-data loop of
    :func:`control_design.loops.delayed_loop` with ``law``, whose state
    ``s = [z; u_{k-1}; ...; u_{k-L}]`` carries the ``L`` commands in flight;
    at the sample instant ``t_k`` the actuator applies ``u_{k-L}`` (for
    ``τ = mΔt + τ_f``: ``L = m`` if ``τ_f = 0``, else ``m + 1``), the last
    slot.

    Notes
    -----
    The gain is the same for every delay (eq. 18 does not see it); the
    ``"delay-aware"`` law adds the effect of the commands in flight.
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    check_choice("law", law, DELAY_LAWS)

    if delay < 0:
        raise ValueError(f"delay must be non-negative, got {delay!r}")
    if delay_split(delay, design.dt)[2] == 0:
        return recursion_matrices(design, evaluation)
    if evaluation != "zoh":
        raise ValueError("a loop delay needs the sampled-data evaluation 'zoh' (eq. 20, "
                         "'foh', is an instantaneous law)")
    loop = delayed_loop(design.model, design.dt, law_for(design, delay, law))
    p = loop.n_inputs
    K_act = np.zeros((p, loop.A.shape[0]))
    K_act[:, loop.first_slot:] = np.eye(p)  # u_{k-L}
    return loop.A, loop.F1[:, 0], loop.F0[:, 0], K_act[0] if p == 1 else K_act
