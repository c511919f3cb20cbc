"""Bad input: a ValueError naming the parameter."""

import numpy as np
import pytest

from control_design import (
    HPAMDModel,
    design_controller,
    foh_matrices,
    instantaneous_optimal_gain,
    modal_analysis,
    zoh_matrices,
)


@pytest.mark.parametrize("kwargs, name", [
    ({"mass": 0}, "mass"), ({"mass": -5}, "mass"), ({"mass": float("nan")}, "mass"),
    ({"alpha": 0}, "alpha"), ({"alpha": -1}, "alpha"), ({"alpha": float("inf")}, "alpha"),
    ({"coupling": "other"}, "coupling"), ({"amd_stiffness": -1}, "amd_stiffness"),
    ({"amd_damping": float("nan")}, "amd_damping"),
])
def test_model_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        HPAMDModel(**kwargs)


def _structure():
    m = HPAMDModel()
    return m.Ms.copy(), m.Cs.copy(), m.Ks.copy()


@pytest.mark.parametrize("index, mutate, message", [
    (2, lambda k: k + np.triu(np.ones((5, 5)), 1), "K_s must be symmetric"),
    (0, lambda m: -m, "M_s must be positive definite"),
    (2, lambda k: k - 1e9 * np.eye(5), "K_s must be positive semidefinite"),
    (1, lambda c: c[:4, :4], "C_s must be 5x5"),
    (1, lambda c: np.where(np.eye(5) > 0, np.nan, c), "C_s contains NaN"),
])
def test_structure_matrices(index, mutate, message):
    s = list(_structure())
    s[index] = mutate(s[index])
    with pytest.raises(ValueError, match=message):
        HPAMDModel(structure=tuple(s))


@pytest.mark.parametrize("kwargs, name", [
    ({"r": 0}, "r must be positive"), ({"r": -1e-8}, "r must be positive"),
    ({"r_paper": float("nan")}, "r_paper must be finite"),
    ({"r_paper": 6e-7, "dt": 0}, "dt must be positive"),
    ({"r_paper": 6e-7, "dt": -0.01}, "dt must be positive"),
    ({"r_paper": 6e-7, "lam": 0}, "lam must be positive"),
    ({"r_paper": 6e-7, "tol": -1}, "tol must be positive"),
    ({"r_paper": 6e-7, "feedback": "modal"}, "feedback"),
    ({"r_paper": 6e-7, "outputs": ["floor_9_velocity"]},
     "outputs: unknown signal 'floor_9_velocity'"),
    ({"r_paper": 6e-7, "outputs": []}, "outputs must name"),
    ({"r_paper": 6e-7, "outputs": ["roof_velocity", "roof_velocity"]},
     "outputs must not repeat"),
    ({}, "exactly one of r"), ({"r": 1e-8, "r_paper": 1e-7}, "exactly one of r"),
    ({"r_paper": 6e-7, "max_iter": 0}, "max_iter"),
    ({"r_paper": 6e-7, "discretization": "tustin"}, "discretization"),
])
def test_design_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        design_controller(HPAMDModel(), **kwargs)


def test_gain_matrices():
    m = HPAMDModel()
    d = design_controller(m, r_paper=6e-7)
    B1, Q, D = d.B1, m.Q, d.D
    with pytest.raises(ValueError, match="R must be positive definite"):
        instantaneous_optimal_gain(B1, Q, [[-1.0]], D)
    with pytest.raises(ValueError, match="Q must be positive semidefinite"):
        instantaneous_optimal_gain(B1, -Q, [[1e-8]], D)
    with pytest.raises(ValueError, match="Q must be symmetric"):
        instantaneous_optimal_gain(B1, Q + np.triu(Q, 1), [[1e-8]], D)
    with pytest.raises(ValueError, match="Q must be 12x12"):
        instantaneous_optimal_gain(B1, Q[:6, :6], [[1e-8]], D)
    with pytest.raises(ValueError, match="D must have 12 columns"):
        instantaneous_optimal_gain(B1, Q, [[1e-8]], D[:, :6])
    with pytest.raises(ValueError, match="D must have full row rank"):
        instantaneous_optimal_gain(B1, Q, [[1e-8]], np.vstack([D, D]))
    with pytest.raises(ValueError, match="B1 contains NaN"):
        instantaneous_optimal_gain(B1 * np.nan, Q, [[1e-8]], D)
    with pytest.raises(ValueError, match="R must be 1x1"):
        instantaneous_optimal_gain(B1, Q, np.eye(2), D)


def test_discretisation_inputs():
    with pytest.raises(ValueError, match="Ac must be square"):
        foh_matrices(np.ones((2, 3)), 0.01)
    with pytest.raises(ValueError, match="Ac contains NaN or Inf"):
        foh_matrices([[np.inf]], 0.01)
    with pytest.raises(ValueError, match="dt must be positive"):
        foh_matrices([[1.0]], 0.0)
    with pytest.raises(ValueError, match="terms must be an integer"):
        foh_matrices([[1.0]], 0.01, method="series", terms=2)
    with pytest.raises(ValueError, match="method"):
        foh_matrices([[1.0]], 0.01, method="bilinear")
    with pytest.raises(ValueError, match="Bc must have 1 rows"):
        zoh_matrices([[1.0]], np.ones((2, 1)), 0.01)
    with pytest.raises(ValueError, match="A must be at least 12x12"):
        modal_analysis(np.eye(4), 0.01, np.ones(6))
