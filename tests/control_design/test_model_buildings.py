"""The model for any building and several AMDs, against closed forms and conservation laws."""

import warnings

import control
import numpy as np
import pytest
import scipy.linalg
from helpers import shear_structure

from control_design import HPAMDModel, uncontrolled_modes
from control_design.building import AMDSpec, Building
from control_design.signals import state_names


def shear(masses, storey_stiffness):
    return shear_structure(masses, storey_stiffness)


def test_shear_helper_against_two_floors_by_hand():
    # Roof (m2) over the first floor (m1): K = [[k2, -k2], [-k2, k1 + k2]].
    _, _, K = shear([2.0, 3.0], [5.0, 7.0])
    np.testing.assert_array_equal(K, [[5.0, -5.0], [-5.0, 12.0]])


def test_two_storey_shear_building_frequencies_in_closed_form():
    m2, m1, k2, k1 = 8.0e4, 1.0e5, 6.0e7, 9.0e7
    model = HPAMDModel(structure=shear([m2, m1], [k2, k1]))
    # det(K - ω² M) = 0: m1 m2 ω⁴ - (m2 (k1 + k2) + m1 k2) ω² + k1 k2 = 0.
    b = (k1 + k2) / m1 + k2 / m2
    c = k1 * k2 / (m1 * m2)
    w2 = np.array([(b - np.sqrt(b * b - 4 * c)) / 2, (b + np.sqrt(b * b - 4 * c)) / 2])
    modal = uncontrolled_modes(model)
    np.testing.assert_allclose(modal.frequencies_hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(modal.damping_ratios, 0.0, atol=1e-12)


def three_floors():
    return shear([2.0e4, 2.5e4, 2.5e4], [3.0e7, 4.0e7, 5.0e7])


def test_several_amds_matrices_and_names():
    amds = [AMDSpec(floor=1, alpha=4.0, mass=300.0, stiffness=1e4, damping=50.0),
            AMDSpec(floor=3, alpha=2.0, mass=200.0, coupling="momentum")]
    m = HPAMDModel(structure=three_floors(), amds=amds)
    assert (m.n_floors, m.n_amds, m.n_dof) == (3, 2, 5)
    assert m.state_names == state_names(3, 2)
    assert m.input_names == ["actuator_force_1", "actuator_force_2", "ground_acceleration"]
    assert m.default_outputs() == ["roof_velocity", "amd_velocity_1", "floor_1_velocity",
                                   "amd_velocity_2"]
    assert m.B.shape == (5, 2) and m.Bc.shape == (10, 2) and m.Ec.shape == (10, 1)
    # B = [-1/α_j on AMD j; 1 (paper) or 1/α (momentum) on its floor] by hand.
    expect_b = np.zeros((5, 2))
    expect_b[0, 0], expect_b[2, 0] = -0.25, 1.0       # AMD 1 on the roof (row 2)
    expect_b[1, 1], expect_b[4, 1] = -0.5, 0.5        # AMD 2 on the first floor (row 4)
    np.testing.assert_array_equal(m.B, expect_b)
    # The centring spring of AMD 1 couples it to the roof only.
    ms, cs, ks = three_floors()
    expect_k = scipy.linalg.block_diag(np.zeros((2, 2)), ks)
    expect_k[0, 0] += 1e4
    expect_k[2, 2] += 1e4
    expect_k[0, 2] = expect_k[2, 0] = -1e4
    np.testing.assert_array_equal(m.K, expect_k)
    np.testing.assert_array_equal(np.diag(m.M), [300.0, 200.0, *np.diag(ms)])
    with pytest.raises(ValueError, match="single AMD"):
        m.alpha  # noqa: B018
    np.testing.assert_array_equal(m.alphas, [4.0, 2.0])
    plant = m.plant()
    assert plant.input_labels == m.input_names
    assert {"amd_stroke_1", "actuator_stroke_2", "drift_3",
            "roof_absolute_acceleration"} <= set(plant.output_labels)


def test_momentum_coupled_amds_conserve_total_momentum():
    # Free-floating building: momentum-coupled actuators are internal forces,
    # so Σ m_i v_i stays zero for any forces (a conservation law).
    ms, _, _ = three_floors()
    zero = np.zeros((3, 3))
    amds = [AMDSpec(floor=1, alpha=3.0, coupling="momentum"),
            AMDSpec(floor=2, alpha=1.5, mass=150.0, coupling="momentum")]
    m = HPAMDModel(structure=(ms, zero, zero), amds=amds)
    t = np.linspace(0, 1, 1001)
    u = np.vstack([1e3 * np.sin(7 * t), 4e2 * np.cos(19 * t)])
    z = control.forced_response(control.ss(m.Ac, m.Bc, np.eye(10), 0), t, u).states
    momentum = np.diag(m.M) @ z[5:]
    assert np.max(np.abs(momentum)) <= 1e-9 * np.max(np.abs(np.diag(m.M)[:, None] * z[5:]))


def test_single_amd_on_a_lower_floor_follows_section_4_1():
    ka = 2.0e4
    m = HPAMDModel(structure=three_floors(), floor=2, amd_stiffness=ka, alpha=2.0)
    L = np.array([[0.0], [1.0], [0.0]])
    _, _, ks = three_floors()
    expect_k = np.block([[np.array([[ka]]), -ka * L.T], [-ka * L, ks + ka * L @ L.T]])
    np.testing.assert_array_equal(m.K, expect_k)
    np.testing.assert_array_equal(m.B[:, 0], [-0.5, 0.0, 1.0, 0.0])
    assert m.default_outputs() == ["floor_2_velocity", "amd_velocity"]
    np.testing.assert_array_equal(m.stroke_matrix()[0, :4], [1.0, 0.0, -1.0, 0.0])


def test_old_state_names_warn_and_map():
    m = HPAMDModel()
    for old, new in [("x_5", "roof_displacement"), ("v_a", "amd_velocity"),
                     ("x_a", "amd_displacement"), ("v_2", "floor_2_velocity")]:
        with pytest.warns(DeprecationWarning, match=new):
            assert m.state_index(old) == m.state_names.index(new)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert m.state_index("roof_velocity") == 7


def test_building_argument_and_overrides():
    ms, cs, ks = three_floors()
    b = Building(mass=ms, damping=cs, stiffness=ks,
                 amds=(AMDSpec(floor=2, alpha=3.0, mass=250.0),), name="three")
    m = HPAMDModel(building=b)
    assert (m.alpha, m.mass, m.amds[0].floor) == (3.0, 250.0, 2)
    m2 = HPAMDModel(building=b, alpha=1.0, floor=1)
    assert (m2.alpha, m2.mass, m2.amds[0].floor) == (1.0, 250.0, 1)
    bare = Building(mass=ms, damping=cs, stiffness=ks)
    assert HPAMDModel(building=bare).amds == (AMDSpec(),)
    two = Building(mass=ms, damping=cs, stiffness=ks, amds=(AMDSpec(floor=1), AMDSpec(floor=3)))
    assert HPAMDModel(building=two).n_amds == 2
    with pytest.raises(ValueError, match="single AMD"):
        HPAMDModel(building=two, alpha=2.0)
    # The paper's values given explicitly are the defaults, not a conflict.
    assert HPAMDModel(building=two, alpha=4.0, floor=1).amds == two.amds


@pytest.mark.parametrize("kwargs, message", [
    ({"floor": 4}, "floor must be in 1..3"),
    ({"amds": [AMDSpec(floor=1), AMDSpec(floor=7)]}, r"amds\[1\].floor must be in 1..3"),
    ({"amds": [AMDSpec()], "alpha": 2.0}, "leave alpha"),
    ({"amds": []}, "at least one"),
    ({"amds": [object()]}, r"amds\[0\] must be an AMDSpec"),
])
def test_bad_amds(kwargs, message):
    with pytest.raises(ValueError, match=message):
        HPAMDModel(structure=three_floors(), **kwargs)


def test_bad_structures():
    ms, cs, ks = three_floors()
    bad_k = ks.copy()
    bad_k[0, 1] += 1e5
    with pytest.raises(ValueError, match="K_s must be symmetric"):
        HPAMDModel(structure=(ms, cs, bad_k))
    with pytest.raises(ValueError, match="C_s must be 3x3"):
        HPAMDModel(structure=(ms, np.zeros((2, 2)), ks))
    with pytest.raises(ValueError, match="M_s must be positive definite"):
        HPAMDModel(structure=(-ms, cs, ks))
    with pytest.raises(ValueError, match="structure or building"):
        HPAMDModel(structure=(ms, cs, ks), building=Building(ms, cs, ks))


def test_the_paper_as_a_building_is_the_default_model_bit_for_bit():
    from control_design.constants import structure_matrices_si

    paper = Building(*structure_matrices_si(), amds=(AMDSpec(),), name="paper")
    a, b = HPAMDModel(), HPAMDModel(building=paper)
    for name in ("M", "C", "K", "B", "E", "Ac", "Bc", "Ec", "Q"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_a_model_from_arrays_is_held_to_the_floor_limit_of_a_structure_file(tmp_path,
                                                                             monkeypatch):
    from control_design.building_file import validate_building_file

    monkeypatch.setenv("HPAMD_MAX_FLOORS", "3")
    assert HPAMDModel(structure=shear([3e4] * 3, [2e7] * 3)).n_floors == 3
    refusal = "4 floors, over the limit of 3 floors (raise it with HPAMD_MAX_FLOORS=...)"
    with pytest.raises(ValueError) as arrays:
        HPAMDModel(structure=shear([3e4] * 4, [2e7] * 4))
    assert str(arrays.value) == f"structure: {refusal}"
    with pytest.raises(ValueError, match="HPAMD_MAX_FLOORS"):
        HPAMDModel(building=Building(*shear([3e4] * 4, [2e7] * 4)))
    path = tmp_path / "four.toml"
    path.write_text('units = "SI"\nmass = [3e4, 3e4, 3e4, 3e4]\n'
                    'storey_stiffness = [2e7, 2e7, 2e7, 2e7]\n'
                    'damping_ratios = [0.02, 0.02, 0.02, 0.02]\n',
                    encoding="utf-8")
    (problem,) = validate_building_file(path)
    assert problem.endswith(refusal)
    monkeypatch.setenv("HPAMD_MAX_FLOORS", "4")
    assert HPAMDModel(structure=shear([3e4] * 4, [2e7] * 4)).n_floors == 4
    assert validate_building_file(path) == []
