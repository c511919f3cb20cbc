"""Closed loops of a design: the sampled-data (zoh), eq. (20) (foh), continuous,
delayed and study-case loops ``z_{k+1} = A z_k + F_1 w_{k+1} + F_0 w_k``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .constants import DEFAULT_DT, N_STOREYS
from .discretize import FOHMatrices, foh_matrices, zoh_matrices
from .gain import GainDesign
from .laws import DELAY_LAWS, DelayedLaw, delay_split, hold_matrices, law_for, paper_law
from .metrics import N_OUT, OUT_ACC, OUT_DRIFT, OUT_FORCE, OUT_RELVEL, OUT_ROOF, OUT_STROKE
from .model import HPAMDModel
from .validation import (
    check_choice,
    check_positive,
)

__all__ = ["RESPONSE_EVALUATIONS", "DEFAULT_EVALUATION", "recursion_matrices", "EVALUATIONS",
           "foh_closed_loop", "zoh_closed_loop", "continuous_closed_loop", "closed_loop_matrix",
           "closed_loop_statespace", "closed_loop_initial_state", "CLOSED_LOOP_OUTPUTS",
           "DelayedLoop", "delayed_loop", "LoopSystem",
           "loop_matrices", "loop_system", "stack_systems"]



from .constants import DEFAULT_EVALUATION, EVALUATIONS, RESPONSE_EVALUATIONS  # noqa: E402,F401


def foh_closed_loop(design: GainDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_u, E_1, E_0)`` of eqs. (20)-(22) for the ground input.

    ``z[k] = A_u z[k-1] + E_1 w[k] + E_0 w[k-1]`` (eq. 19).
    """
    fohm, model = design.foh, design.model
    GD = design.state_gain
    B1, _ = fohm.input_matrices(model.Bc)
    lhs = np.eye(B1.shape[0]) - B1 @ GD
    Au = np.linalg.solve(lhs, fohm.A - fohm.P2 @ model.Bc @ GD)
    E1 = np.linalg.solve(lhs, (fohm.P1 + fohm.P2) @ model.Ec)
    E0 = -np.linalg.solve(lhs, fohm.P2 @ model.Ec)
    return Au, E1, E0


def zoh_closed_loop(design: GainDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled-data loop ``z[k] = A_z z[k-1] + F_1 w[k] + F_0 w[k-1]``.

    The command ``u[k-1] = G D z[k-1]`` is held over the interval while the
    ground acceleration, a linearly interpolated record, enters by the exact
    first-order hold of the same matrices: :func:`delayed_loop` of the
    paper's law without delay.
    """
    loop = delayed_loop(design.model, design.dt, paper_law(design, 0.0), foh=design.foh)
    return loop.A, loop.F1, loop.F0


def continuous_closed_loop(design: GainDesign) -> np.ndarray:
    """``A_c + B_c G D``: the same gain applied in continuous time."""
    return design.model.Ac + design.model.Bc @ design.state_gain


def closed_loop_matrix(design: GainDesign, evaluation: str = DEFAULT_EVALUATION) -> np.ndarray:
    """The closed-loop system matrix of one evaluation (see module docs)."""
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
    check_choice("evaluation", evaluation, EVALUATIONS)
    model = design.model
    plant = control.ss(model.Ac, model.Bc, design.D, 0)
    if evaluation != "continuous":
        plant = control.sample_system(plant, design.dt, method=evaluation)
    return control.feedback(plant, design.gain, sign=1)


#: Outputs of :func:`closed_loop_statespace`, the FMUs' names (SI units).
CLOSED_LOOP_OUTPUTS = ("roof_displacement", "roof_absolute_acceleration", "amd_stroke",
                       "actuator_stroke", "actuator_force",
                       *(f"drift_{i}" for i in range(1, N_STOREYS + 1)))


def closed_loop_statespace(design: GainDesign,
                           evaluation: str = DEFAULT_EVALUATION) -> control.StateSpace:
    """The sampled closed loop from the ground acceleration to the physical signals.

    A discrete python-control ``StateSpace`` (``dt`` = the design's Δt) with
    input ``ground_acceleration`` (m/s²) and outputs
    :data:`CLOSED_LOOP_OUTPUTS`: ``roof_displacement`` (m, relative to the
    ground), ``roof_absolute_acceleration`` (m/s²), ``amd_stroke`` x_a - x_5
    (m), ``actuator_stroke`` (x_a - x_5)/α (m), ``actuator_force`` (N) and the
    inter-storey drifts ``drift_1`` (ground-1f) .. ``drift_5`` (4f-roof) (m).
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
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign")
    model = design.model
    A, F1, F0, K = recursion_matrices(design, evaluation)
    n = A.shape[0]
    cy, dy = model.output_matrices()
    row = model.output_names.index("roof_abs_accel")
    i_a, i_5 = model.state_index("x_a"), model.state_index("x_5")
    unit = np.eye(n)
    floors = [np.zeros(n)] + [unit[model.state_index(f"x_{i}")]
                              for i in range(1, N_STOREYS + 1)]
    stroke = unit[i_a] - unit[i_5]
    Cz = np.vstack([unit[i_5], cy[row] + dy[row, 0] * K, stroke, stroke / model.alpha, K,
                    *(floors[i] - floors[i - 1] for i in range(1, N_STOREYS + 1))])
    Dw = np.zeros((Cz.shape[0], 1))
    Dw[1, 0] = dy[row, 1]
    F1, F0 = F1.reshape(n, 1), F0.reshape(n, 1)
    return control.ss(A, A @ F1 + F0, Cz, Cz @ F1 + Dw, design.dt,
                      inputs=["ground_acceleration"], outputs=list(CLOSED_LOOP_OUTPUTS),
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
    ndarray, shape (12,)
    """
    check_choice("evaluation", evaluation, RESPONSE_EVALUATIONS)
    F1 = recursion_matrices(design, evaluation)[1]
    return -F1 * float(ground_acceleration_0)


@dataclass(frozen=True)
class DelayedLoop:
    """Closed loop ``ξ_k = A ξ_{k-1} + F_1 w_k + F_0 w_{k-1}``, ``u_k = K ξ_k``.

    ``ξ = [z; u_{k-1}; ...; u_{k-L}]``; the first 12 states are the plant's.
    ``A = Phi + Gamma K``: ``Phi`` and ``Gamma`` are the open loop
    ``ξ_k = Phi ξ_{k-1} + Gamma u_{k-1} + ...`` (the saturating engine of
    :mod:`control_design.saturation` clips ``u`` between the two).
    ``end_slot`` is the index in ``ξ_{k-1}`` of the command acting at the end
    of the step (None: the new command ``u_{k-1}`` itself).
    """

    A: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    K: np.ndarray
    dt: float
    delay: float
    n_in_flight: int
    Phi: np.ndarray | None = None
    Gamma: np.ndarray | None = None
    end_slot: int | None = None


def delayed_loop(model: HPAMDModel, dt: float, law: DelayedLaw,
                 foh: FOHMatrices | None = None) -> DelayedLoop:
    """The sampled-data loop of ``law`` with its delay, exact for ZOH commands.

    The one builder of the sampled-data loops: the zoh loop (:func:`zoh_closed_loop`,
    no delay), the delayed loops and the saturating engine's open loop all come
    from here.  The ground acceleration enters by the first-order hold (it is a
    linearly interpolated record); ``foh`` (default: ``foh_matrices(A_c, Δt)``)
    gives the hold's matrices, e.g. a design's own.
    """
    m, frac, L = delay_split(law.delay, dt)
    n = model.Ac.shape[0]
    N = n + L
    Ad, Ga = hold_matrices(model, dt - frac)
    if frac > 0:
        Ef, Gf = hold_matrices(model, frac)
        Ad, Gb = Ad @ Ef, Ad @ Gf
    else:
        Ad = zoh_matrices(model.Ac, model.Bc, dt)[0]
        Gb = None
    K = np.zeros((1, N))
    K[0, :n] = (np.asarray(law.output_gain) @ law.D)[0]
    cg = np.asarray(law.command_gains, float).ravel()
    if cg.size != L:
        raise ValueError(f"command_gains must have {L} entries for delay {law.delay:g} s "
                         f"at dt {dt:g} s, got {cg.size}")
    K[0, n:] = cg
    Phi = np.zeros((N, N))
    Gam = np.zeros((N, 1))
    Phi[:n, :n] = Ad

    def slot(j: int) -> int:  # index of u_{k-j} in ξ_k
        return n + j - 1

    if m == 0:
        Gam[:n] += Ga
    else:
        Phi[:n, [slot(m)]] += Ga
    if Gb is not None:
        Phi[:n, [slot(m + 1)]] += Gb
    if L:
        Gam[n, 0] = 1.0
        for j in range(2, L + 1):
            Phi[slot(j), slot(j - 1)] = 1.0
    # Ground: exact FOH of a piecewise-linear record, same matrices as zoh.
    f = foh_matrices(model.Ac, dt) if foh is None else foh
    F1 = np.zeros((N, 1))
    F0 = np.zeros((N, 1))
    F1[:n] = f.Phi @ model.Ec
    F0[:n] = (f.P1 - f.Phi) @ model.Ec
    # u_k = K ξ_k, hence ξ_{k+1} = (Φ + Γ K) ξ_k + ground terms.
    return DelayedLoop(A=Phi + Gam @ K, F1=F1, F0=F0, K=K, dt=dt, delay=law.delay,
                       n_in_flight=L, Phi=Phi, Gamma=Gam,
                       end_slot=None if m == 0 else slot(m))





#: Evaluations with a time-domain recursion (``"continuous"`` has none).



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
    A : ndarray, shape (12, 12)
    F1, F0 : ndarray, shape (12,)
    K : ndarray, shape (12,)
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
        K = np.zeros(A.shape[0])
    else:
        if not isinstance(design, GainDesign):
            raise ValueError("design must be a GainDesign or None")
        if design.gain.shape[0] != 1:
            raise ValueError("responses support one actuator (p = 1)")
        loop = foh_closed_loop if evaluation == "foh" else zoh_closed_loop
        A, F1, F0 = loop(design)
        K = design.state_gain[0]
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
    K_act = np.zeros(loop.A.shape[0])
    K_act[-1] = 1.0  # u_{k-L}
    return loop.A, loop.F1[:, 0], loop.F0[:, 0], K_act


@dataclass(frozen=True)
class LoopSystem:
    """One closed loop, reduced to what the batch engine needs (picklable arrays).

    Attributes
    ----------
    A : ndarray, shape (N, N)
    F1, F0 : ndarray, shape (N,)
    outputs : ndarray, shape (N, 10)
        Columns: roof displacement, roof absolute acceleration (without the
        ground term), AMD stroke, force, AMD relative velocity, drifts 1-5.
    accel_ground : float
        Coefficient of ``w`` in the roof absolute acceleration.
    energy : ndarray, shape (N, N)
        ``½ blockdiag(K_s, M_s)`` on the frame's states, zero elsewhere:
        ``sᵀ energy s`` is the frame's strain plus kinetic energy.
    alpha : float
    controlled : bool
    """

    A: np.ndarray
    F1: np.ndarray
    F0: np.ndarray
    outputs: np.ndarray
    accel_ground: float
    energy: np.ndarray
    alpha: float
    controlled: bool

    @property
    def order(self) -> int:
        return self.A.shape[0]


def loop_system(
    design: GainDesign | None,
    evaluation: str,
    delay: float = 0.0,
    law: str = "paper",
    model: HPAMDModel | None = None,
    dt: float | None = None,
) -> LoopSystem:
    """The :class:`LoopSystem` of a design (``None``: the uncontrolled frame of ``model``).

    See :func:`loop_matrices` for ``delay`` and ``law``.
    """
    if design is None:
        if delay:
            raise ValueError("the uncontrolled structure has no loop delay")
        A, F1, F0, Kout = recursion_matrices(None, evaluation, model=model, dt=dt)
    else:
        model = design.model
        A, F1, F0, Kout = loop_matrices(design, evaluation, delay, law)
    N = A.shape[0]
    n = 2 * model.n_dof
    cy, dy = model.output_matrices()
    row = model.output_names.index("roof_abs_accel")
    C = np.zeros((N, N_OUT))
    i_a, i_5 = model.state_index("x_a"), model.state_index("x_5")
    v_a, v_5 = model.state_index("v_a"), model.state_index("v_5")
    C[i_5, OUT_ROOF] = 1.0
    C[:n, OUT_ACC] = cy[row]
    C[:, OUT_ACC] += dy[row, 0] * Kout
    C[i_a, OUT_STROKE], C[i_5, OUT_STROKE] = 1.0, -1.0
    C[:, OUT_FORCE] = Kout
    C[v_a, OUT_RELVEL], C[v_5, OUT_RELVEL] = 1.0, -1.0
    for storey in range(1, N_STOREYS + 1):
        C[model.state_index(f"x_{storey}"), OUT_DRIFT + storey - 1] = 1.0
        if storey > 1:
            C[model.state_index(f"x_{storey - 1}"), OUT_DRIFT + storey - 1] = -1.0
    energy = np.zeros((N, N))
    xs = [model.state_index(f"x_{i}") for i in range(N_STOREYS, 0, -1)]
    vs = [model.state_index(f"v_{i}") for i in range(N_STOREYS, 0, -1)]
    energy[np.ix_(xs, xs)] = 0.5 * model.Ks
    energy[np.ix_(vs, vs)] = 0.5 * model.Ms
    return LoopSystem(A=A, F1=F1, F0=F0, outputs=C, accel_ground=float(dy[row, 1]),
                      energy=energy, alpha=float(model.alpha),
                      controlled=design is not None)


def stack_systems(systems: list[LoopSystem]) -> dict:
    """Arrays of systems of one order, stacked along a leading axis (for a chunk)."""
    orders = {s.order for s in systems}
    if len(orders) != 1:
        raise ValueError(f"systems of one chunk must share their order, got {sorted(orders)}")
    return {
        "A": np.stack([s.A for s in systems]),
        "F1": np.stack([s.F1 for s in systems]),
        "F0": np.stack([s.F0 for s in systems]),
        "outputs": np.stack([s.outputs for s in systems]),
        "accel_ground": np.array([s.accel_ground for s in systems]),
        "energy": np.stack([s.energy for s in systems]),
        "alpha": np.array([s.alpha for s in systems]),
        "controlled": np.array([s.controlled for s in systems]),
    }
