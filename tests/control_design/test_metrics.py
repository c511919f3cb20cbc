"""Metrics against closed forms, conservation laws and hand arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import control_design as cd
from control_design.constants import STANDARD_GRAVITY
from control_design.lifted import lifted_recursion
from control_design.loops import recursion_matrices
from control_design.metrics import (
    METRIC_KEYS,
    PEAK_KEYS,
    peak_metrics,
    reductions,
    structural_response_index,
)
from control_design.records import GroundMotion, load_record, resample
from control_design.response import batch_metrics, response_metrics, simulate
from control_design.response_data import Response


@pytest.fixture(scope="module")
def design():
    return cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7, feedback="state")


def test_sri_of_a_free_decay_equals_the_discrete_lyapunov_sum(design):
    # Σ_k z[k]ᵀ Q z[k] = z0ᵀ P z0 with P = Aᵀ P A + Q (stable A, free decay),
    # so the trapezoidal integral is Δt (z0ᵀ P z0 - e[0]/2 - e[T]/2), e[T] ≈ 0.
    # K_a = 0 leaves x_a unweighted, so even state feedback keeps its pole
    # at z = 1; x_a feeds nothing back (its column of A is a unit vector), so
    # the sum is taken on the stable remainder of the state.
    A, F1, F0, _ = recursion_matrices(design, "zoh")
    np.testing.assert_allclose(A[1:, 0], 0.0, atol=1e-15)  # round-off of expm
    rest = A[1:, 1:]
    assert np.max(np.abs(np.linalg.eigvals(rest))) < 0.999
    model = design.model
    Q = np.zeros((11, 11))
    Q[:5, :5], Q[6:, 6:] = 0.5 * model.Ks, 0.5 * model.Ms
    P = scipy.linalg.solve_discrete_lyapunov(rest.T, Q)
    z0 = np.zeros(12)
    z0[1:6] = [0.01, 0.008, 0.006, 0.004, 0.002]
    T = 20000
    states = lifted_recursion(A, F1, F0, np.zeros(T), z0=z0)
    rec = GroundMotion("rest", design.dt, np.zeros(T))
    resp = Response(model=model, design=design, evaluation="zoh", record=rec,
                    states=states, force=states @ design.state_gain[0])
    expected = design.dt * (z0[1:] @ P @ z0[1:] - 0.5 * z0[1:] @ Q @ z0[1:])
    assert structural_response_index(resp) == pytest.approx(expected, rel=1e-9)


def test_step_ground_acceleration_reaches_the_static_solution():
    # A constant ground acceleration a0 on the bare frame: at the end of the
    # decay it sits at the static deflection x = -K_s⁻¹ M_s 1 a0 and moves
    # with the ground (roof absolute acceleration a0); drifts are the
    # differences of x.
    a0 = 0.3 * STANDARD_GRAVITY
    model = cd.HPAMDModel()
    rec = GroundMotion("step", 0.01, np.full(60000, a0))
    resp = simulate(None, rec, model=model)
    static = -np.linalg.solve(model.Ks, model.Ms @ np.ones(5)) * a0
    np.testing.assert_allclose(resp.structure_displacements[-1], static, rtol=1e-6)
    assert resp.roof_abs_accel[-1] == pytest.approx(a0, rel=1e-6)
    x_bottom_up = static[::-1]
    drifts = np.diff(x_bottom_up, prepend=0.0)
    np.testing.assert_allclose(resp.drifts[-1], drifts, rtol=1e-5)


def test_peaks_and_units_by_hand(design):
    resp = simulate(design, resample(load_record(), design.dt))
    m = peak_metrics(resp)
    assert set(m) == set(PEAK_KEYS)
    idx = design.model.state_index
    z = resp.state_history
    stroke = z[:, idx("amd_displacement")] - z[:, idx("roof_displacement")]
    rel_v = z[:, idx("amd_velocity")] - z[:, idx("roof_velocity")]
    u = z @ design.state_gain[0]
    assert m["amd_stroke_peak_m"] == pytest.approx(np.max(np.abs(stroke)), rel=1e-12)
    assert m["actuator_stroke_peak_m"] == pytest.approx(np.max(np.abs(stroke)) / 4, rel=1e-12)
    assert m["actuator_force_peak_n"] == pytest.approx(np.max(np.abs(u)), rel=1e-12)
    assert m["actuator_force_peak_kgf"] * 9.80665 == pytest.approx(m["actuator_force_peak_n"],
                                                                  rel=1e-12)
    assert m["hydraulic_power_peak_w"] == pytest.approx(np.max(np.abs(u * rel_v / 4)), rel=1e-12)


def test_mass_block_momentum_balance(design):
    # Newton on the mass block (no damper, no spring, no ground motion): the
    # only force on it is the pulley's -u/α, so its momentum changes by
    # -u/α Δt over each sample: checks the force history against the states.
    A, F1, F0, _ = recursion_matrices(design, "zoh")
    z0 = np.zeros(12)
    z0[1:6] = 0.01
    states = lifted_recursion(A, F1, F0, np.zeros(3000), z0=z0)
    u = states @ design.state_gain[0]
    va = states[:, design.model.state_index("amd_velocity")]
    # zoh: u[k] is held over [k, k+1); the block's velocity change over a
    # sample is exactly -u[k]/(α m_a) Δt (no other force on it).
    dv = -u[:-1] / (4 * design.model.mass) * design.dt
    np.testing.assert_allclose(np.diff(va), dv, rtol=1e-9, atol=1e-12 * np.max(np.abs(va)))


def test_reductions_arithmetic():
    c = dict.fromkeys(PEAK_KEYS, None) | {"roof_absolute_acceleration_peak_m_s2": 3.0,
                                           "roof_displacement_peak_m": 0.01, "sri": 10.0,
                                           "actuator_force_peak_n": 5.0, "drift_peaks_m": [1, 2]}
    u = dict.fromkeys(PEAK_KEYS, None) | {"roof_absolute_acceleration_peak_m_s2": 10.0,
                                           "roof_displacement_peak_m": 0.04, "sri": 100.0,
                                           "drift_peaks_m": [2, 8]}
    r = reductions(c, u)
    assert r["roof_absolute_acceleration_peak_m_s2"] == pytest.approx(0.7)
    assert r["roof_displacement_peak_m"] == pytest.approx(0.75)
    assert r["sri"] == pytest.approx(0.9)
    assert r["drift_peaks_m"] == [pytest.approx(0.5), pytest.approx(0.75)]
    assert r["actuator_force_peak_n"] is None


def test_response_metrics_structure(design):
    rec = resample(load_record(), design.dt)
    m = response_metrics(simulate(design, rec))
    assert set(m) == {"controlled", "uncontrolled", "reduction"}
    for part in m.values():
        assert set(part) == set(PEAK_KEYS)
    for key in METRIC_KEYS[3:]:
        assert m["uncontrolled"][key] is None
        assert m["reduction"][key] is None
    # Control reduces every structural peak of this strong design.
    for key in METRIC_KEYS[:3]:
        assert 0 < m["reduction"][key] < 1


def test_batch_metrics_equal_single(design):
    rec = load_record()
    ds = [cd.design_controller(cd.HPAMDModel(alpha=a), r_paper=r)
          for a, r in cd.PAPER_CASES.items()]
    done = []
    batch = batch_metrics(ds, rec, chunk_size=2, progress=done.append)
    assert done == [2, 1]
    for d, m in zip(ds, batch, strict=True):
        single = peak_metrics(simulate(d, rec))
        for key in METRIC_KEYS:
            assert m[key] == pytest.approx(single[key], rel=1e-12)
    with pytest.raises(ValueError, match="chunk_size"):
        batch_metrics(ds, rec, chunk_size=0)


def test_metrics_of_responses_equal_each_response_alone():
    # Exact: the chunked, vectorised metrics of many responses are each one's
    # peak_metrics: limited responses of both couplings (stepped ones with
    # end-stop forces in the roof acceleration, and linear ones), in chunks that
    # do not divide the batch, and responses without limits, the bare frame
    # among them.
    from control_design.actuator import MTS244
    from control_design.metrics import peak_metrics, peak_metrics_of_responses
    from control_design.saturation import simulate_limited_batch

    rec = resample(load_record(), 0.01)
    designs = [cd.design_controller(cd.HPAMDModel(alpha=a, coupling=c), r_paper=r)
               for a, r in ((1.0, 1e-5), (4.0, 4e-7), (8.0, 1e-7)) for c in ("paper", "momentum")]
    limited = simulate_limited_batch(designs, rec, MTS244)
    assert {r.engine for r in limited} == {"step", "linear"}
    free = [simulate(d, rec) for d in designs[:2]] + [simulate(None, rec, model=cd.HPAMDModel())]
    for responses in (limited, free):
        alone = [peak_metrics(r) for r in responses]
        for chunk in (4, 32):
            assert peak_metrics_of_responses(responses, chunk=chunk) == alone


def test_trapezoids_are_scipys_to_the_bit():
    # numpy's trapezoid (the SRI) and the account's running integral against
    # scipy.integrate, which the toolbox no longer imports: identical floats.
    import scipy.integrate

    from control_design.metrics import sri_of_energy
    from control_design.studies.sri_account import cumulative_trapezoid

    rng = np.random.default_rng(7)
    energy = rng.standard_normal((5, 3119)) ** 2
    assert np.array_equal(sri_of_energy(energy, 0.01),
                          scipy.integrate.trapezoid(energy, dx=0.01, axis=-1))
    y = rng.standard_normal(3119)
    assert np.array_equal(cumulative_trapezoid(y, 0.005),
                          scipy.integrate.cumulative_trapezoid(y, dx=0.005, initial=0.0))


@pytest.mark.parametrize("n_floors", [1, 2, 5, 7])
def test_drift_peaks_equal_the_plain_differences(n_floors):
    # The drift peaks are taken along contiguous rows; they must be the plain
    # formulation's numbers to the bit: np.diff of the floors (storey 1 from
    # the ground) and the largest magnitude over the samples, NaN and -0 kept.
    from control_design.metrics import _drift_peaks

    rng = np.random.default_rng(n_floors)
    states = rng.normal(size=(3, 400, 2 * (n_floors + 1)))
    states[1, 17, 1] = np.nan
    states[2, :, 1:1 + n_floors] *= 1e-3
    states[2, 5] = -0.0
    floors = states[:, :, 1:1 + n_floors]  # roof first, after the AMD
    plain = np.max(np.abs(np.diff(floors[:, :, ::-1], axis=2, prepend=0.0)), axis=1)
    assert np.array_equal(_drift_peaks(floors), plain, equal_nan=True)
    # And by hand for one storey of one response: x_2 - x_1, x_1 the lowest floor.
    if n_floors >= 2:
        x1, x2 = states[0, :, n_floors], states[0, :, n_floors - 1]
        assert _drift_peaks(floors)[0, 1] == np.max(np.abs(x2 - x1))
