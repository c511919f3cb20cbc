"""The toolbox's own response of a co-simulated hysteretic building (``hpamd cosim``).

A structure FMU with yielding storeys holds its inputs over each
communication step and integrates with one substep per step; the toolbox's
:func:`control_design.hysteretic_response.simulate_hysteretic` with the
ground held per substep (``held_ground=True``), ``Δt / h`` substeps and the
law made for the co-simulation's effective delay is the same loop, computed
by other code.  :func:`sample_agreement` compares the two at the samples.
"""

from __future__ import annotations

import zipfile

import numpy as np

from control_design.ground_motion import GroundMotion

from .hosts._common import cosim_metrics
from .resource import RESOURCE_FILE, parse_parameter_file

__all__ = ["hysteretic_reference", "sample_agreement", "hysteretic_comparison",
           "storeys_mismatch"]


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

    Returns
    -------
    HystereticHistory
        At the samples, ``Δt / h`` substeps per sample.
    """
    from control_design.hysteretic_response import simulate_hysteretic
    from control_design.laws import law_for
    from control_design.multirate import multirate_loop

    substeps = round(design.dt / step)
    if substeps < 1 or abs(substeps * step - design.dt) > 1e-9 * design.dt:
        raise ValueError(f"step: {step:g} s does not divide dt {design.dt:g} s")
    tau = multirate_loop(design, step, delay, scheme).effective_delay
    record = GroundMotion("co-simulation ground", step, np.asarray(ground, dtype=float))
    return simulate_hysteretic(design, record, hysteresis, law=law_for(design, tau, law),
                               limits=limits, substeps=substeps, held_ground=True)


def sample_agreement(outputs: dict, force, reference, step: float) -> dict:
    """Largest difference of each co-simulated history at the samples, over its peak.

    Parameters
    ----------
    outputs : dict of str -> ndarray
        The recorded structure outputs at every communication point
        (:class:`hpamd_fmu.hosts.CosimResult`).
    force : ndarray
        The controller's force at every communication point.
    reference : HystereticHistory
        :func:`hysteretic_reference` of the same loop.
    step : float
        The communication step h (s).

    Returns
    -------
    dict of str -> float
        Per history the reference has (states, drifts, storey forces, the
        roof's absolute acceleration) and ``actuator_force``: the largest
        difference at the samples over the reference's peak.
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


def hysteretic_comparison(design, hysteresis, result, ground, step: float, delay: float,
                          scheme: str = "jacobi", law: str = "paper", limits=None
                          ) -> tuple[dict, dict, dict]:
    """A co-simulation of a hysteretic building beside the toolbox's own response.

    Parameters
    ----------
    design, hysteresis, ground, step, delay, scheme, law, limits
        As :func:`hysteretic_reference` (``ground``: what the co-simulation played).
    result : CosimResult
        The co-simulation: its recorded outputs, force and peaks.

    Returns
    -------
    reference : dict
        The toolbox's peaks (the keys of ``result.metrics`` it has), at the samples.
    sampled : dict
        The co-simulation's peaks at the samples, the same keys.
    extras : dict
        For the JSON: the law (``hysteresis``), each storey's ductility from
        the FMU (storey 1 first), the agreement of every history at the
        samples and its largest value.
    """
    from control_design.hysteretic_response import hysteretic_peak_metrics

    ref = hysteretic_reference(design, hysteresis, ground, step, delay, scheme, law, limits)
    peaks = hysteretic_peak_metrics(ref)
    reference = {key: peaks[key] for key in result.metrics if peaks.get(key) is not None}
    every = round(design.dt / step)
    sampled = cosim_metrics({key: v[::every] for key, v in result.outputs.items()},
                            result.force[::every], design.model.n_amds)
    agreement = sample_agreement(result.outputs, result.force, ref, step)
    n = design.model.n_floors
    extras = {"hysteresis": hysteresis.as_dict(),
              "ductility": [float(result.outputs[f"ductility_{i}"][-1])
                            if f"ductility_{i}" in result.outputs else None
                            for i in range(1, n + 1)],
              "hysteretic_model_agreement": agreement,
              "hysteretic_model_agreement_max": max(agreement.values())}
    return reference, {key: sampled[key] for key in reference}, extras


def storeys_mismatch(structure_fmu, model, hysteresis) -> str | None:
    """The first storey entry of the structure FMU's parameter file that differs.

    Parameters
    ----------
    structure_fmu : path
        A built ``HPAMDStructure.fmu``.
    model : HPAMDModel
        The building it should hold.
    hysteresis : Hysteresis
        The storeys' laws it should hold.

    Returns
    -------
    str or None
        The resource entry that differs (``yield_drift``, ...), None if all agree.
    """
    from .structure_resource import hysteresis_entries

    with zipfile.ZipFile(structure_fmu) as z:
        found = parse_parameter_file(z.read(f"resources/{RESOURCE_FILE}").decode("utf-8"))
    for key, value in hysteresis_entries(model, hysteresis).items():
        same = (found.get(key) == value if isinstance(value, str)
                else np.array_equal(np.ravel(found.get(key, [])), np.ravel(value)))
        if not same:
            return key
    return None
