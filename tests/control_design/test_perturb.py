"""Storey perturbations, evaluation on perturbed frames, sensor noise."""

from __future__ import annotations

import numpy as np
import pytest

import control_design as cd
from control_design.building import AMDSpec, shear_stiffness
from control_design.loops import zoh_closed_loop
from control_design.metrics import peak_metrics, reductions
from control_design.modes import closed_loop_modes
from control_design.perturb import (
    Perturbation,
    drift_transform,
    evaluate_on,
    parse_perturbation,
    perturbed_model,
    sensor_noise,
    storey_scaling,
    zoh_loop,
)
from control_design.records import load_record, resample
from control_design.saturation import simulate_limited
from control_design.studies.robustness import robustness_study


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


def _shear_building(k):
    """Tridiagonal K of a shear building, roof first, springs k_1 (ground) .. k_5."""
    n = len(k)
    K = np.zeros((n, n))
    for storey in range(1, n + 1):
        i = n - storey  # row of x_storey (roof first)
        K[i, i] += k[storey - 1]
        if storey > 1:
            j = i + 1  # x_(storey-1)
            K[j, j] += k[storey - 1]
            K[i, j] -= k[storey - 1]
            K[j, i] -= k[storey - 1]
    return K


def test_storey_scaling_is_exact_for_a_shear_building():
    # Errors roof first, like storey_stiffness (building.shear_stiffness, written
    # apart): entry 0 scales the storey just below the roof, the last the ground's.
    k = np.array([1.0, 2.0, 3.0, 4.0, 5.0]) * 1e6  # roof's storey .. ground storey
    eps = np.array([-0.1, 0.0, 0.1, -0.2, 0.2])
    np.testing.assert_allclose(storey_scaling(shear_stiffness(k), eps),
                               shear_stiffness(k * (1 + eps)), rtol=1e-12, atol=1e-3)
    # The same building by the storey-1-first helper here: the order reversed.
    np.testing.assert_allclose(storey_scaling(_shear_building(k[::-1]), eps),
                               _shear_building((k * (1 + eps))[::-1]), rtol=1e-12,
                               atol=1e-3)
    # Drift of storey 1 is x_1; of storey 5, x_5 - x_4 (x roof first).
    T = drift_transform()
    x = np.array([5.0, 4.0, 3.0, 2.0, 1.0])  # x_5 .. x_1
    np.testing.assert_array_equal(T @ x, [1.0, 1.0, 1.0, 1.0, 1.0])


def test_uniform_scaling_scales_the_whole_matrix():
    m = cd.HPAMDModel()
    np.testing.assert_allclose(storey_scaling(m.Ks, 0.2), 1.2 * m.Ks, rtol=1e-12,
                               atol=1e-9 * np.abs(m.Ks).max())
    p = perturbed_model(m, Perturbation(stiffness=0.2, damping=-0.2))
    # Eigen-frequencies of the frame scale by sqrt(1.2) (same M).
    w0 = np.sort(np.linalg.eigvals(np.linalg.solve(m.Ms, m.Ks)).real)
    w1 = np.sort(np.linalg.eigvals(np.linalg.solve(p.Ms, p.Ks)).real)
    np.testing.assert_allclose(w1, 1.2 * w0, rtol=1e-10)


def test_zero_perturbation_is_nominal(paper_designs, elcentro):
    d = paper_designs[4]
    m = perturbed_model(d.model, Perturbation())
    assert m is d.model and evaluate_on(d, m) is d
    # And through the full matrix path, ε = 0 to round-off.
    explicit = cd.HPAMDModel(alpha=4, structure=(d.model.Ms, storey_scaling(d.model.Cs, 0.0),
                                                 storey_scaling(d.model.Ks, 0.0)))
    e = evaluate_on(d, explicit)
    ref = cd.simulate(d, elcentro)
    got = cd.simulate(e, elcentro)
    scale = np.abs(ref.state_history).max()
    assert np.abs(got.state_history - ref.state_history).max() <= 1e-9 * scale


def test_robustness_study_nominal_equals_the_plain_engine(paper_designs, elcentro):
    d = paper_designs[4]
    study = robustness_study(d, elcentro, noise_levels=(0.002,), noise_seeds=2,
                             corner_responses=4)
    nom = study.nominal
    # The nominal row against simulate + response_metrics and the zoh table.
    metrics = cd.response_metrics(cd.simulate(d, elcentro))
    for key in ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri"):
        assert nom[f"reduction_{key}"] == pytest.approx(metrics["reduction"][key], rel=1e-9)
    modal = closed_loop_modes(d, "zoh")
    assert nom["first_mode_damping"] == pytest.approx(modal.damping_ratios[0], rel=1e-9)
    assert nom["least_damping"] == pytest.approx(modal.damping_ratios.min(), rel=1e-9)
    assert len(study.groups["every corner (2^10)"]) == 1024
    assert study.worst("every corner (2^10)")["simulated"] == 4
    # The uniform ±20 % cases against a direct evaluation.
    p = Perturbation(stiffness=-0.2, damping=0.2)
    row = next(r for r in study.groups["uniform K and C"] if r["label"] == p.label())
    m = perturbed_model(d.model, p)
    e = evaluate_on(d, m)
    bare = cd.simulate(None, elcentro, model=cd.HPAMDModel(alpha=4, structure=(m.Ms, m.Cs,
                                                                              m.Ks)))
    red = reductions(peak_metrics(cd.simulate(e, elcentro)), peak_metrics(bare))
    assert row["reduction_sri"] == pytest.approx(red["sri"], rel=1e-9)


def test_zoh_loop_equals_closed_loop_module(paper_designs):
    d = paper_designs[2]
    A, F1, F0 = zoh_loop(d.model, d.state_gain[0], d.dt)
    Az, F1z, F0z = zoh_closed_loop(d)
    np.testing.assert_allclose(A, Az, rtol=0, atol=1e-12 * np.abs(Az).max())
    np.testing.assert_allclose(F1, F1z[:, 0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(F0, F0z[:, 0], rtol=0, atol=1e-14)


def test_sensor_noise_superposition_equals_step_loop(paper_designs, elcentro):
    # The linear path adds the noise response by superposition; the step
    # loop (engine="step", limits that never bind) feeds it in sample by sample.
    from control_design.actuator import ActuatorLimits

    d = paper_designs[4]
    noise = sensor_noise(elcentro.n_samples, 0.003, 2, seed=7)
    assert noise.std() == pytest.approx(0.003, rel=0.03)
    lin = simulate_limited(d, elcentro, None, noise=noise)
    huge = ActuatorLimits(force_n=1e12, stroke_m=1e6, velocity_m_s=1e6)
    step = simulate_limited(d, elcentro, huge, noise=noise, engine="step")
    scale = np.abs(step.state_history).max()
    assert np.abs(lin.state_history - step.state_history).max() <= 1e-9 * scale
    assert np.abs(lin.force - step.force).max() <= 1e-9 * np.abs(step.force).max()
    # Noise-free, the command is K z; with noise it adds G n.
    np.testing.assert_allclose(lin.command, lin.xi @ d.state_gain[0] + noise @ d.gain[0],
                               rtol=0, atol=1e-9 * np.abs(lin.command).max())


def test_parse_perturbation():
    p = parse_perturbation("k=0.2,c=-0.1")
    assert p.stiffness == (0.2,) * 5 and p.damping == (-0.1,) * 5
    p = parse_perturbation("k=0.1/0/0/0/-0.2")
    assert p.stiffness == (0.1, 0, 0, 0, -0.2) and p.damping == (0.0,) * 5
    # Roof first: on a shear building the roof's storey is 10 % stiffer, the
    # ground storey 20 % softer (shear_stiffness builds the expected matrix).
    k = np.array([1.0, 2.0, 3.0, 4.0, 5.0]) * 1e7
    m = cd.HPAMDModel(structure=(np.eye(5) * 1e4, np.zeros((5, 5)), shear_stiffness(k)))
    frame = perturbed_model(m, p)
    np.testing.assert_allclose(frame.Ks, shear_stiffness(k * [1.1, 1, 1, 1, 0.8]),
                               rtol=1e-12, atol=1e-4)
    assert frame.amds == m.amds
    for bad in ("x=1", "k", "k=a", "k=0.1/0.2"):
        with pytest.raises(ValueError, match="perturb|stiffness"):
            parse_perturbation(bad)
    with pytest.raises(ValueError, match="stiffness must be > -1"):
        Perturbation(stiffness=-1.0)


def test_loop_without_the_ground_hold_is_the_same_loop():
    # Exact: the loop alone (for a modal table) is the loop of the full build,
    # without the ground's F1, F0; for a perturbed frame and a delayed law too.
    from control_design.laws import paper_law
    from control_design.loops import delayed_loop

    d = cd.design_controller(cd.HPAMDModel(alpha=4.0), r_paper=6e-7)
    model = perturbed_model(d.model, Perturbation(stiffness=(0.2, 0, 0, 0, -0.2)))
    full, alone = zoh_loop(model, d.state_gain[0], d.dt), zoh_loop(model, d.state_gain[0], d.dt,
                                                                     ground=False)
    assert np.array_equal(alone[0], full[0]) and alone[1:] == (None, None)
    law = paper_law(d, 0.3 * d.dt)
    a, b = delayed_loop(model, d.dt, law), delayed_loop(model, d.dt, law, ground=False)
    for name in ("A", "Phi", "Gamma", "K"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert b.F1 is None and b.F0 is None and a.F1.shape == (13, 1)


@pytest.mark.parametrize("model", [
    cd.HPAMDModel(alpha=2.0, coupling="momentum", amd_damping=50.0, amd_stiffness=1e3),
    cd.HPAMDModel(amds=[AMDSpec(alpha=4.0, mass=300.0, floor=1),
                        AMDSpec(alpha=2.0, mass=200.0, floor=3, coupling="momentum")]),
], ids=["one AMD with its own spring", "two AMDs"])
def test_perturbed_model_equals_the_validated_construction(model):
    # The perturbed frame skips the validation of its (congruent) matrices and
    # shares what C_s and K_s do not enter: every matrix must equal, to the
    # bit, the model built and validated from the same perturbed matrices.
    p = Perturbation(stiffness=(0.2, -0.1, 0.0, 0.3, -0.2), damping=-0.2)
    fast = perturbed_model(model, p)
    eps_k, eps_c = p.for_storeys(model.n_floors)
    plain = cd.HPAMDModel(structure=(model.Ms, storey_scaling(model.Cs, eps_c),
                                     storey_scaling(model.Ks, eps_k)), amds=model.amds)
    for name in ("Ms", "Cs", "Ks", "M", "C", "K", "E", "B", "L", "alphas", "Ac", "Bc", "Ec",
                 "Q"):
        assert np.array_equal(getattr(fast, name), getattr(plain, name)), name
    for a, b in zip(fast.output_matrices(), plain.output_matrices(), strict=True):
        assert np.array_equal(a, b)
    assert (fast.amds, fast.output_names, repr(fast)) == (plain.amds, plain.output_names,
                                                           repr(plain))
    # Shared values, not shared arrays: the nominal model's stay as they were.
    fast.M[0, 0] = -1.0
    assert model.M[0, 0] == model.amds[0].mass


@pytest.mark.filterwarnings("ignore:(overflow|invalid value):RuntimeWarning")
def test_perturbed_model_of_a_frame_beyond_float_range_is_refused():
    model = cd.HPAMDModel()
    with pytest.raises(ValueError, match="not finite"):
        perturbed_model(model, Perturbation(stiffness=1e308, damping=0.0))
