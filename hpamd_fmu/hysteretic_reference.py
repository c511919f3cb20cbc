"""The toolbox's own response of a co-simulated hysteretic building (``hpamd cosim``).

A structure FMU with yielding storeys holds its inputs over each
communication step and integrates with one substep per step; the toolbox's
:func:`control_design.hysteretic_response.simulate_hysteretic` with the
ground held per substep (``ground="held"``), ``Δt / h`` substeps and the
law made for the co-simulation's effective delay is the same loop, computed
by other code.  :func:`sample_agreement` compares the two at the samples.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hysteretic_reference", "sample_agreement"]


def hysteretic_reference(design, hysteresis, ground, step: float, delay: float,
                         scheme: str = "jacobi", law: str = "paper", limits=None):
    """:class:`~control_design.hysteretic_response.HystereticHistory` of the co-simulated loop.

    Parameters
    ----------
    design : GainDesign
        The gains on the building the structure FMU holds.
    hysteresis : Hysteresis
    ground : array_like
        Ground acceleration held over each communication step (m/s²).
    step, delay : float
        Communication step h and the controller's delay τ (s); h must divide Δt.
    scheme : {"jacobi", "gauss-seidel"}
    law : {"paper", "delay-aware"}
    limits : ActuatorLimits or sequence, optional
        The force limit.
    """
    from control_design.ground_motion import GroundMotion
    from control_design.hysteretic_response import simulate_hysteretic
    from control_design.laws import law_for
    from control_design.multirate import multirate_loop

    substeps = round(design.dt / step)
    if substeps < 1 or abs(substeps * step - design.dt) > 1e-9 * design.dt:
        raise ValueError(f"step: {step:g} s does not divide dt {design.dt:g} s")
    tau = multirate_loop(design, step, delay, scheme).effective_delay
    record = GroundMotion("co-simulation ground", step, np.asarray(ground, dtype=float))
    return simulate_hysteretic(design, record, hysteresis, law=law_for(design, tau, law),
                               limits=limits, substeps=substeps, ground="held")


def sample_agreement(outputs: dict, force, reference, step: float) -> dict:
    """Largest difference of each co-simulated history at the samples, over its peak.

    ``outputs``: the recorded structure outputs at every communication point
    (:class:`hpamd_fmu.hosts.CosimResult`), ``force`` the controller's;
    ``reference`` the :func:`hysteretic_reference`.  Keys: the outputs the
    reference has (states, drifts, storey forces, the roof's absolute
    acceleration) and ``actuator_force``.
    """
    every = round(reference.dt / step)
    n = reference.time.size
    names = reference.model.state_names
    ours = {"roof_absolute_acceleration": reference.roof_abs_accel,
            "actuator_force": np.reshape(reference.force, (n, -1))}
    for name in outputs:
        if name in names:
            ours[name] = reference.state_history[:, names.index(name)]
        for kind, hist in (("drift_", reference.drifts), ("storey_force_",
                                                          reference.storey_force)):
            if name.startswith(kind) and name[len(kind):].isdigit():
                ours[name] = hist[:, int(name[len(kind):]) - 1]
    theirs = dict(outputs, actuator_force=np.reshape(force, (np.shape(force)[0], -1)))
    out = {}
    for name, ref in ours.items():
        if name not in theirs:
            continue
        got = np.asarray(theirs[name])[::every][:n]
        ref = np.reshape(ref, got.shape)
        peak = float(np.max(np.abs(ref)))
        diff = float(np.max(np.abs(got - ref)))
        out[name] = diff / peak if peak else diff
    return out
