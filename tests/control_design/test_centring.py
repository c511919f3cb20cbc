"""AMD drift under velocity feedback, and centring, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import control_design as cd
from control_design.actuator import MTS244
from control_design.centring import (
    centered_model,
    centering_parameters,
    offset_record,
    parse_centering,
)
from control_design.records import GroundMotion, load_record, resample
from control_design.saturation import simulate_limited

G = 9.80665


@pytest.fixture(scope="module")
def elcentro():
    return resample(load_record(), 0.01)


def _late_slope(t, x, seconds=10.0):
    late = t >= t[-1] - seconds
    return np.polyfit(t[late], x[late], 1)[0]


def test_drift_speed_matches_closed_form(paper_designs):
    # A pure offset a_0 (the ground otherwise at rest) for 40 s: in the steady
    # state u = G_a v_d balances m_a a_0 on the mass, v_d = -α m_a a_0 / G_a.
    a0 = 0.005 * G
    rec = GroundMotion("offset", 0.01, np.full(4001, a0))
    for alpha, d in paper_designs.items():
        resp = cd.simulate(d, rec)
        g_a = d.gain[0, d.outputs.index("amd_velocity")]
        v_closed = -alpha * d.model.mass * a0 / g_a
        assert _late_slope(resp.time, resp.amd_stroke) == pytest.approx(v_closed, rel=1e-6)
        # ...while the frame is at rest (its velocities decay).
        assert abs(resp.state("roof_velocity")[-1]) < 1e-6 * abs(v_closed)


def test_stroke_grows_with_offset_and_is_bounded_with_centring(elcentro):
    a0 = 0.005 * G
    bare = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    ka, ca = centering_parameters(400.0, 0.2, 0.0)
    centred = cd.design_controller(centered_model(bare.model, 0.2), r_paper=6e-7)
    shifted = offset_record(elcentro, a0, pad_seconds=60.0)
    drift = cd.simulate(bare, shifted).amd_stroke
    held = cd.simulate(centred, shifted).amd_stroke
    quake = cd.simulate(bare, elcentro).amd_stroke
    t = shifted.time
    # Velocity feedback: the stroke keeps growing, by v_d per second.
    g_a = bare.gain[0, 1]
    v_d = -4 * 400.0 * a0 / g_a
    assert _late_slope(t, drift) == pytest.approx(v_d, rel=1e-6)
    assert abs(drift[-1]) > 5 * np.abs(quake).max()  # 36 cm against 6.3 cm
    # Centring: the stroke settles at the spring's static -m_a a_0 / K_a.
    assert held[-1] == pytest.approx(-400.0 * a0 / ka, rel=1e-3)
    assert abs(_late_slope(t, held)) < 1e-3 * abs(v_d)
    assert np.abs(held).max() < np.abs(drift).max() / 2


def test_end_stops_hold_the_drift(elcentro):
    # 0.02 g offset: without centring the mass would drift past the ±30 cm
    # of the MTS 244.11 at α = 4; the end stops hold it there.
    bare = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    shifted = offset_record(elcentro, 0.02 * G)
    linear = cd.simulate(bare, shifted)
    assert np.abs(linear.amd_stroke).max() > 4 * MTS244.stroke_m
    limited = simulate_limited(bare, shifted, MTS244)
    assert np.abs(limited.amd_stroke).max() <= 4 * MTS244.stroke_m * (1 + 1e-12)
    assert limited.at_end_stop.any()


def test_centring_parameters_and_parsing():
    ka, ca = centering_parameters(400.0, 0.5, 0.1)
    # The mass on the spring alone: ω² = K/m, ζ = C/(2 m ω).
    assert np.sqrt(ka / 400.0) / (2 * np.pi) == pytest.approx(0.5, rel=1e-14)
    assert ca / (2 * 400.0 * np.sqrt(ka / 400.0)) == pytest.approx(0.1, rel=1e-14)
    m = centered_model(cd.HPAMDModel(alpha=2, coupling="momentum"), stiffness=1e3, damping=5.0)
    assert (m.amd_stiffness, m.amd_damping, m.alpha, m.coupling) == (1e3, 5.0, 2, "momentum")
    assert parse_centering("0.2") == (0.2, 0.0)
    assert parse_centering("0.3, 0.05") == (0.3, 0.05)
    for bad in ("", "a", "0.1,0.2,0.3", "-1"):
        with pytest.raises(ValueError, match="centering"):
            parse_centering(bad)
    with pytest.raises(ValueError, match="not both"):
        centered_model(cd.HPAMDModel(), 0.2, stiffness=1.0)


def test_centred_model_keeps_the_building_floors_and_every_amd():
    # Three storeys, AMDs on floors 2 and 3 (counted down from the roof): each
    # device is a spring K_a = m_a ω² (damper C_a = 2 ζ m_a ω) between the mass and
    # its own floor, so K and C grow by K_a (e_a - e_f)(e_a - e_f)ᵀ, by hand here.
    from control_design.building import AMDSpec, Building, shear_stiffness

    mass = np.diag([3e4, 3e4, 3.5e4])
    stiffness = shear_stiffness([4e7, 5e7, 6e7])
    building = Building(mass=mass, damping=1e-3 * stiffness, stiffness=stiffness,
                        amds=(AMDSpec(floor=2, mass=800.0), AMDSpec(floor=3, mass=500.0,
                                                                    alpha=2.0)),
                        name="three storeys")
    model = cd.HPAMDModel(building=building)
    f, zeta = 0.3, 0.1
    centred = centered_model(model, f, zeta)
    assert centred.building_name == "three storeys"
    assert [a.floor for a in centred.amds] == [2, 3]
    assert [a.alpha for a in centred.amds] == [4.0, 2.0]
    np.testing.assert_array_equal(centred.Ks, model.Ks)
    omega = 2 * np.pi * f
    dK, dC = np.zeros_like(model.K), np.zeros_like(model.C)
    for j, (m_a, floor) in enumerate(((800.0, 2), (500.0, 3))):
        e = np.zeros(model.n_dof)
        e[j], e[model.n_amds + floor - 1] = 1.0, -1.0
        dK += m_a * omega**2 * np.outer(e, e)
        dC += 2 * zeta * m_a * omega * np.outer(e, e)
    # Round-off of the difference: a few ulps of the largest entry.
    for new, old, want in ((centred.K, model.K, dK), (centred.C, model.C, dC)):
        np.testing.assert_allclose(new - old, want, rtol=1e-12,
                                   atol=4 * np.finfo(float).eps * np.abs(old).max())
    # The single AMD of a model keeps its floor too.
    single = centered_model(cd.HPAMDModel(floor=3), stiffness=1e3)
    assert single.amds[0].floor == 3 and single.amd_stiffness == 1e3
