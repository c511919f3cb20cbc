"""Design, closed loop, modes and responses of buildings other than the paper's, k AMDs.

Every expectation is independent of the toolbox's engines: closed forms,
python-control's own discretisation and feedback, its ``forced_response``,
plain step loops written here.
"""

import control
import numpy as np
import pytest
from helpers import match_poles, shear_structure

import control_design as cd
from control_design.building import AMDSpec
from control_design.laws import delay_aware_law, paper_law
from control_design.loops import closed_loop_initial_state, closed_loop_statespace, delayed_loop
from control_design.metrics import AMD_KEYS, HYDRAULIC_POWER_PEAK, amd_metric_key, peak_metrics
from control_design.multirate import lifted_matrix, multirate_loop, simulate_multirate
from control_design.saturation import simulate_limited


def ten_storeys():
    """10 storeys, two AMDs: on the roof and on the fifth floor (floor 6 from the top)."""
    structure = shear_structure([2.0e4] * 10, [3.0e7] * 10, damping_ratio=0.02)
    return cd.HPAMDModel(structure=structure, amds=[AMDSpec(floor=1, mass=2000.0),
                                                    AMDSpec(floor=6, mass=1500.0, alpha=2.0)])


@pytest.fixture(scope="module")
def design():
    return cd.design_controller(ten_storeys(), r=1e-7)


@pytest.fixture(scope="module")
def record():
    return cd.resample(cd.load_record(), 0.01)


def test_state_feedback_gain_is_the_closed_form_with_several_amds():
    # D = I: eq. (18) is the stationarity of zᵀQz + uᵀRu for z = s + B1 u, whose
    # pointwise minimiser is u = -R⁻¹ B1ᵀ Q z (the instantaneous optimal law).
    model = cd.HPAMDModel(structure=shear_structure([3e4, 3e4, 3.5e4], [4e7, 5e7, 6e7], 0.03),
                          amds=[AMDSpec(floor=1, mass=800.0, stiffness=2e4),
                                AMDSpec(floor=3, alpha=2.0, mass=500.0, stiffness=1e4)])
    r = 2e-7
    d = cd.design_controller(model, r=r, feedback="state", tol=1e-13)
    closed_form = -(d.B1.T @ model.Q) / r
    assert d.gain.shape == (2, 10)
    np.testing.assert_allclose(d.gain, closed_form, rtol=1e-8,
                               atol=1e-8 * np.abs(closed_form).max())


def test_sampled_feedback_poles_equal_python_control(design):
    # python-control discretises the plant and closes u = +G y itself.
    model = design.model
    plant = control.sample_system(control.ss(model.Ac, model.Bc, design.D, 0), design.dt,
                                  method="zoh")
    loop = control.feedback(plant, design.gain, sign=1)
    ours = np.linalg.eigvals(cd.closed_loop_matrix(design, "zoh"))
    assert match_poles(ours, loop.poles()) <= 1e-9


def test_foh_loop_poles_equal_python_control_feedback(design):
    # Eq. (20)'s loop against control.sample_system(..., "foh") + feedback:
    # the same transfer function, so the same poles.
    model = design.model
    plant = control.sample_system(control.ss(model.Ac, model.Bc, design.D, 0), design.dt,
                                  method="foh")
    loop = control.feedback(plant, design.gain, sign=1)
    ours = np.linalg.eigvals(cd.closed_loop_matrix(design, "foh"))
    theirs = loop.poles()
    # python-control's foh realisation has extra states (poles at 0).
    theirs = theirs[np.argsort(np.abs(theirs))][-ours.size:]
    assert match_poles(ours, theirs) <= 1e-9


def test_closed_loop_modes_one_rigid_body_pole_per_amd(design):
    modal = cd.closed_loop_modes(design)
    # Velocity feedback leaves each AMD's position free: k poles at z = 1.
    assert len(modal.rigid_body) == 2
    assert len(modal.modes) == 10
    assert np.all(np.diff(modal.frequencies_hz) > 0)
    # The structural modes are python-control's closed-loop poles too.
    poles = np.linalg.eigvals(cd.closed_loop_matrix(design, "zoh"))
    for mode in modal.modes:
        assert np.min(np.abs(poles - mode.z)) <= 1e-12


def test_forced_response_on_the_exported_loop_equals_simulate(design, record):
    sys = closed_loop_statespace(design)
    resp = cd.simulate(design, record)
    assert sys.output_labels == resp.output_labels
    assert {"amd_stroke_2", "actuator_force_1", "drift_10"} <= set(sys.output_labels)
    out = control.forced_response(sys, resp.time, resp.ground_accel,
                                  closed_loop_initial_state(design, resp.ground_accel[0]))
    scale = np.abs(resp.outputs).max(axis=1, keepdims=True)
    assert np.max(np.abs(out.outputs - resp.outputs) / scale) <= 1e-9


def test_response_layout_and_metrics_of_several_amds(design, record):
    resp = cd.simulate(design, record)
    T = record.accel.size
    assert resp.outputs.shape == (18, T) and resp.states.shape == (24, T)
    assert resp.force.shape == (T, 2)
    m = peak_metrics(resp)
    # Each AMD's peaks from its own histories, read by name from the response.
    for j, name in ((1, "amd_stroke_1"), (2, "amd_stroke_2")):
        assert m[amd_metric_key(AMD_KEYS[0], j, 2)] == np.max(np.abs(resp.outputs[name]))
    z = resp.state_history
    model = design.model
    force2 = z @ design.state_gain[1]
    np.testing.assert_allclose(resp.force[:, 1], force2, rtol=0,
                               atol=1e-12 * np.abs(force2).max())
    relv = z[:, model.state_index("amd_velocity_2")] - z[:, model.state_index("floor_5_velocity")]
    power = np.max(np.abs(force2 * relv / 2.0))
    assert m[amd_metric_key(HYDRAULIC_POWER_PEAK, 2, 2)] == pytest.approx(power, rel=1e-12)
    drifts = np.diff(z[:, [model.state_index(f"floor_{i}_displacement") for i in range(1, 10)]
                       + [model.state_index("roof_displacement")]], axis=1, prepend=0.0)
    np.testing.assert_allclose(m["drift_peaks_m"], np.abs(drifts).max(axis=0), rtol=1e-12)


def _plain_force_limited_loop(design, w, F):
    """Reference: the zoh loop with each command clipped to ±F_j, one sample at a time."""
    model = design.model
    Ad, Bd = cd.zoh_matrices(model.Ac, model.Bc, design.dt)
    f = cd.foh_matrices(model.Ac, design.dt)
    F1, F0 = (f.Phi @ model.Ec)[:, 0], ((f.P1 - f.Phi) @ model.Ec)[:, 0]
    K = design.state_gain
    z = np.zeros((w.size, Ad.shape[0]))
    for k in range(1, w.size):
        u = np.clip(K @ z[k - 1], -F, F)
        z[k] = Ad @ z[k - 1] + Bd @ u + F1 * w[k] + F0 * w[k - 1]
    return z


def test_force_limits_per_actuator(design, record):
    from control_design.actuator import ActuatorLimits

    linear = cd.simulate(design, record)
    peaks = np.abs(linear.force).max(axis=0)
    F = 0.5 * peaks  # both actuators saturate
    limits = [ActuatorLimits(force_n=F[0]), ActuatorLimits(force_n=F[1])]
    resp = simulate_limited(design, record, limits)
    assert resp.engine == "step"
    assert np.all(np.abs(resp.force) <= F * (1 + 1e-12))
    ref = _plain_force_limited_loop(design, record.accel, F)
    assert np.abs(resp.state_history - ref).max() <= 1e-9 * np.abs(ref).max()
    huge = ActuatorLimits(force_n=1e12, stroke_m=1e6, velocity_m_s=1e6)
    step = simulate_limited(design, record, huge, engine="step")
    assert np.abs(step.state_history - linear.state_history).max() <= (
        1e-9 * np.abs(linear.state_history).max())


@pytest.mark.parametrize("delay", [0.004, 0.01, 0.017])
def test_delayed_loop_of_k_forces_equals_the_cosimulated_lifted_map(design, delay):
    # The delayed loop built two ways: one step over Δt with the delay split
    # exactly, and the product of the co-simulation's one-step maps, h = 1 ms.
    law = delay_aware_law(design, delay)
    assert law.command_gains.shape[1:] == (2, 2)
    ours = np.linalg.eigvals(delayed_loop(design.model, design.dt, paper_law(design, delay)).A)
    theirs = np.linalg.eigvals(lifted_matrix(multirate_loop(design, 0.001, delay)))
    # The register's poles at z = 0 are spread by round-off (a nilpotent block):
    # compare the poles above 0.1, as for one AMD.
    ours, theirs = ours[np.abs(ours) > 0.1], theirs[np.abs(theirs) > 0.1]
    assert match_poles(ours, theirs) <= 1e-9


def test_multirate_step_loop_of_k_forces_by_hand(design):
    # simulate_multirate against the same loop written out: h = Δt, latency 1.
    loop = multirate_loop(design, design.dt, design.dt)
    rng = np.random.default_rng(3)
    w = rng.normal(size=200)
    res = simulate_multirate(loop, w)
    z = np.zeros((w.size + 1, loop.A.shape[0]))
    held = np.zeros(2)
    for j in range(w.size):
        command = loop.K @ z[j]
        z[j + 1] = loop.A @ z[j] + loop.B @ held + loop.E[:, 0] * w[j]
        held = command
    np.testing.assert_allclose(res.states, z, rtol=0, atol=1e-12 * np.abs(z).max())


@pytest.mark.parametrize("limit", [None, 100])
def test_engines_by_size_agree(record, monkeypatch, limit):
    # A 70-storey shear building (142 states): simulate lifts it by default
    # and steps it under a size limit of 100; both give the step loop's states.
    import control_design.lifted as lifted_module
    import control_design.response as response_module
    from control_design.lifted import lifted_recursion, step_recursion
    from control_design.loops import recursion_matrices

    if limit is not None:
        for module in (lifted_module, response_module):
            monkeypatch.setattr(module, "LIFTED_MAX_STATES", limit)
    model = cd.HPAMDModel(structure=shear_structure([1.0e5] * 70, [2.0e8] * 70, 0.02),
                          mass=5.0e4)
    d = cd.design_controller(model, r=1e-9)
    A, F1, F0, _ = recursion_matrices(d, "zoh")
    lifts = A.shape[0] <= lifted_module.LIFTED_MAX_STATES
    assert A.shape[0] == 142 and lifts == (limit is None)
    w = record.accel[:800]
    lifted, stepped = lifted_recursion(A, F1, F0, w), step_recursion(A, F1, F0, w)
    assert np.abs(lifted - stepped).max() <= 1e-9 * np.abs(stepped).max()
    resp = cd.simulate(d, cd.GroundMotion("part", record.dt, w))
    # Which engine ran: the kept loop has lifted operators or none.
    assert (response_module._loop_of(d, "zoh", None, d.dt)[5] is not None) == lifts
    # Stepped: the step loop's own numbers; lifted: round-off of the engine.
    tolerance = 1e-12 if limit is not None else 1e-9
    assert np.abs(resp.state_history - stepped).max() <= tolerance * np.abs(stepped).max()


def test_sensors_by_name_strokes_and_drifts_satisfy_eq18():
    # Sensors beyond the states: an AMD stroke and a storey drift.  The gain
    # is a fixed point of eq. (18) evaluated literally (explicit inverses).
    from control_design.gain import eq18_update

    model = ten_storeys()
    names = ["roof_velocity", "amd_velocity_1", "amd_stroke_2", "drift_3"]
    D = model.selection_matrix(names)
    z = np.random.default_rng(5).normal(size=D.shape[1])
    np.testing.assert_array_equal(D[2] @ z, z[1] - z[model.state_index("floor_5_displacement")])
    np.testing.assert_array_equal(D[3] @ z, z[model.state_index("floor_3_displacement")]
                                  - z[model.state_index("floor_2_displacement")])
    d = cd.design_controller(model, r=1e-7, outputs=names, tol=1e-12)
    G = eq18_update(d.gain, d.B1, model.Q, d.r * np.eye(2), d.D)
    np.testing.assert_allclose(d.gain, G, rtol=1e-8, atol=1e-8 * np.abs(G).max())
    with pytest.raises(ValueError, match="unknown signal 'amd_stroke_3'"):
        model.selection_matrix(["amd_stroke_3"])


@pytest.mark.parametrize("substeps", [7, 27])
def test_delay_aware_law_of_k_forces_against_a_fine_grid(design, substeps):
    # The plant on a 20x finer grid, both commands sampled every 20 steps and
    # applied `substeps` fine steps later, the law's k x k command gains on
    # the commands still in flight: against the delayed loop over Δt.
    model = design.model
    N, h = 20, design.dt / 20
    law = delay_aware_law(design, substeps * h)
    loop = delayed_loop(model, design.dt, law)
    L = law.command_gains.shape[0]
    Ah, Bh = cd.zoh_matrices(model.Ac, model.Bc, h)
    z0 = np.random.default_rng(3).normal(scale=1e-3, size=24)
    xi = np.concatenate([z0, np.zeros(2 * L)])
    coarse = [xi[:24].copy()]
    for _ in range(30):
        xi = loop.A @ xi
        coarse.append(xi[:24].copy())
    z, applied, history, pending, fine = z0.copy(), np.zeros(2), [], [], [z0.copy()]
    for j in range(30 * N):
        if j % N == 0:
            past = (history[::-1] + [np.zeros(2)] * L)[:L]
            u = law.output_gain @ (design.D @ z) + sum(
                (Kj @ uj for Kj, uj in zip(law.command_gains, past, strict=True)), np.zeros(2))
            history.append(u)
            pending.append((j + substeps, u))
        while pending and pending[0][0] <= j:
            applied = pending.pop(0)[1]
        z = Ah @ z + Bh @ applied
        if (j + 1) % N == 0:
            fine.append(z.copy())
    coarse, fine = np.array(coarse), np.array(fine)
    assert np.max(np.abs(coarse - fine)) <= 1e-10 * np.max(np.abs(fine))


def test_reductions_of_several_amds_carry_the_same_keys_as_the_metrics(design, record):
    # Every dict of response_metrics has each AMD's suffixed keys; the uncontrolled
    # roof displacement is checked against python-control's forced_response of the
    # bare frame (the free AMD masses do not load it), the reduction against it.
    from control_design.metrics import METRIC_KEYS, metric_keys
    from control_design.response import response_metrics

    m = response_metrics(cd.simulate(design, record, "zoh"))
    want = set(metric_keys(2)) | {"drift_peaks_m"}
    for part in ("controlled", "uncontrolled", "reduction"):
        assert set(m[part]) == want, part
    frame = control.forced_response(design.model.uncontrolled_structure(), record.time,
                                    record.accel)
    bare_roof = float(np.max(np.abs(frame.outputs[0])))
    assert m["uncontrolled"][METRIC_KEYS[1]] == pytest.approx(bare_roof, rel=1e-6)
    roof = METRIC_KEYS[1]
    assert m["reduction"][roof] == pytest.approx(1 - m["controlled"][roof] / bare_roof,
                                                 rel=1e-6)
    for j in (1, 2):
        for key in AMD_KEYS:
            assert m["reduction"][amd_metric_key(key, j, 2)] is None  # no AMD force bare
