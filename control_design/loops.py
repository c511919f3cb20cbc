"""Closed loops of a design: the sampled-data (zoh), eq. (20) (foh), continuous,
delayed and study-case loops ``z_{k+1} = A z_k + F_1 w_{k+1} + F_0 w_k``.

The loops' builders (holds, command register, delay) are
:mod:`control_design.sampled_loops`, whose names this module exports too.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .constants import DEFAULT_DT, N_STOREYS
from .discretize import foh_matrices
from .gain import GainDesign
from .histories import response_output_map, response_output_names
from .laws import DELAY_LAWS, delay_split, law_for, paper_law
from .model import HPAMDModel
from .sampled_loops import (
    HOLDS,
    DelayedLoop,
    delayed_loop,
    ground_hold,
    register_loop,
    sampled_loop,
    step_hold,
)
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

    Returns
    -------
    A_u : ndarray, shape (2 n_dof, 2 n_dof)
    E_1, E_0 : ndarray, shape (2 n_dof, 1)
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

    Returns
    -------
    A_z : ndarray, shape (2 n_dof, 2 n_dof)
    F_1, F_0 : ndarray, shape (2 n_dof, 1)
    """
    loop = delayed_loop(design.model, design.dt, paper_law(design, 0.0), foh=design.foh)
    return loop.A, loop.F1, loop.F0


def continuous_closed_loop(design: GainDesign) -> np.ndarray:
    """``A_c + B_c G D``: the same gain applied in continuous time.

    Parameters
    ----------
    design : GainDesign

    Returns
    -------
    ndarray, shape (2 n_dof, 2 n_dof)
    """
    return design.model.Ac + design.model.Bc @ design.state_gain


def closed_loop_matrix(design: GainDesign, evaluation: str = DEFAULT_EVALUATION) -> np.ndarray:
    """The closed-loop system matrix of one evaluation (see module docs).

    Parameters
    ----------
    design : GainDesign
    evaluation : {"zoh", "foh", "continuous"}

    Returns
    -------
    ndarray, shape (2 n_dof, 2 n_dof)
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
    outputs of a :class:`~control_design.response.Response` too.

    Parameters
    ----------
    model : HPAMDModel

    Returns
    -------
    list of str
    """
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

    Parameters
    ----------
    design : GainDesign
    evaluation : {"foh", "zoh"}
        ``"foh"`` only without delay.
    delay : float
        Loop delay τ (s), >= 0.
    law : {"paper", "delay-aware"}
        The control law with its delay (:data:`~control_design.laws.DELAY_LAWS`).

    Returns
    -------
    A : ndarray, shape (N, N)
    F1, F0 : ndarray, shape (N,)
    K_act : ndarray, shape (N,) for one actuator, (p, N) for p
        The force acting at each sample from the loop's state.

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
