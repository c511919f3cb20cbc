"""OpenSees as the independent engine: the same yielding shear building in both.

zeroLength storeys with Steel01, lumped masses, Rayleigh damping on the
initial stiffness, Newmark's average acceleration at a small step: the
toolbox's uncontrolled peaks (roof displacement, every drift) and residual
drifts within 1 % of OpenSees at several intensities of El Centro, and in
the elastic limit OpenSees equals the linear model within its integration
error (second order: a step halved quarters the difference).
"""

from __future__ import annotations

import numpy as np
import opensees_support as opensees
import pytest

import control_design as cd
from control_design.building_file import load_building
from control_design.constants import STANDARD_GRAVITY
from control_design.hysteretic_response import simulate_hysteretic
from control_design.records import GroundMotion
from control_design.response import simulate_history

REASON = opensees.unavailable()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenSees: {REASON}")

FRAME = "examples/buildings/paper_frame_hysteretic.toml"


@pytest.fixture(scope="module")
def frame():
    b = load_building(FRAME)
    return b, cd.HPAMDModel(building=b)


def _drifts(model, states):
    return states[:, :model.n_dof] @ model.drift_matrix()[:, :model.n_dof].T


@pytest.mark.slow
@pytest.mark.parametrize("intensity", [0.5, 1.0, 1.5])
def test_uncontrolled_peaks_and_residual_drift_within_one_percent(frame, intensity):
    b, model = frame
    rec = cd.load_record("elcentro")
    rec = cd.scale_to_pga(rec, intensity * rec.pga / STANDARD_GRAVITY)
    ours = simulate_hysteretic(None, rec, b.hysteresis, model=model, dt=0.01)
    theirs = opensees.shear_building(model, b.hysteresis, 0.0005, rec, 0.01)
    assert ours.yielded.any() == (intensity > 0.5)  # the frame's yield drifts: elastic at 0.5
    roof = model.n_amds
    assert np.max(np.abs(ours.state_history[:, roof])) == pytest.approx(
        np.max(np.abs(theirs["states"][:, roof])), rel=0.01)
    peaks_ours = np.max(np.abs(ours.drifts), axis=0)
    peaks_theirs = np.max(np.abs(_drifts(model, theirs["states"])), axis=0)
    np.testing.assert_allclose(peaks_ours, peaks_theirs, rtol=0.01)
    # The building's residual drift (its largest storey's) within 1 %, and every
    # storey's within 1 % of it.
    worst = np.max(np.abs(theirs["residual_drift"]))
    if intensity > 0.5:
        assert np.max(np.abs(ours.residual_drift)) == pytest.approx(worst, rel=0.01)
    np.testing.assert_allclose(ours.residual_drift, theirs["residual_drift"], rtol=0,
                               atol=0.01 * max(worst, 1e-6))


@pytest.mark.slow
def test_residual_drifts_storey_by_storey_converge_to_ours_at_second_order(frame):
    # What remains storey by storey is OpenSees's integration error: a quarter of
    # it when its step halves.
    b, model = frame
    rec = cd.load_record("elcentro")
    ours = simulate_hysteretic(None, rec, b.hysteresis, model=model, dt=0.01)
    errors = [np.abs(opensees.shear_building(model, b.hysteresis, h, rec, 0.01)[
        "residual_drift"] - ours.residual_drift) for h in (0.001, 0.0005)]
    yielded = np.abs(ours.residual_drift) > 1e-5
    assert yielded.sum() >= 2
    np.testing.assert_allclose(errors[0][yielded] / errors[1][yielded], 4.0, rtol=0.15)


def test_elastic_limit_equals_the_linear_model_within_newmark_error(frame):
    b, model = frame
    rec = cd.load_record("elcentro")
    short = GroundMotion(name="first 8 s", dt=rec.dt, accel=rec.accel[:400])
    linear = simulate_history(None, short, model=model, dt=0.01)
    elastic = b.hysteresis.elastic()
    errors = []
    for h in (0.001, 0.0005):
        theirs = opensees.shear_building(model, elastic, h, short, 0.01)
        x = theirs["states"][:, model.n_amds:model.n_dof]
        errors.append(np.max(np.abs(x - linear.structure_displacements))
                      / np.max(np.abs(linear.structure_displacements)))
    assert errors[1] < 1e-3, errors
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15), errors  # second order
