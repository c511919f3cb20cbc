"""A co-simulation as a member of the time-history family and as python-control's type.

``control_design.Response(result)`` of a co-simulated run (the fmpy master on
the paper's pair, a short stretch of El Centro) is a
``control.TimeResponseData`` whose signals carry ``simulate``'s names, in
``simulate``'s order, and whose rows are the recorded arrays themselves
(compared for equality: nothing is computed on the way).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from fmu_support import built_fmus, design

import control_design as cd
from control_design.histories import TimeHistory
from hpamd_fmu.hosts import CosimResult, run_host

H = 0.001
STEPS = 400


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    fmus = built_fmus(tmp_path_factory)
    ground = cd.resample(cd.load_record("elcentro"), H).accel[:STEPS]
    return run_host("fmpy", fmus.controller, fmus.structure, ground, H), ground


@pytest.fixture(scope="module")
def simulated():
    return cd.simulate(design(), cd.load_record("elcentro"))


def test_a_cosimulation_is_a_time_history(run):
    result, ground = run
    assert isinstance(result, TimeHistory)
    assert result.dt == pytest.approx(H, rel=1e-12)
    assert result.state_history is None  # the FMUs keep their states
    np.testing.assert_array_equal(result.ground, ground)
    # The attributes it always had.
    assert result.host == "fmpy" and result.scheme == "jacobi" and result.step == H
    assert result.time.shape == (STEPS + 1,) and result.force.shape == (STEPS + 1,)
    assert "roof_displacement" in result.outputs and result.metrics


def test_it_converts_with_the_names_of_simulate(run, simulated):
    result, _ = run
    resp = cd.Response(result)
    assert isinstance(resp, control.TimeResponseData)
    assert resp.output_labels == ["roof_displacement", "roof_absolute_acceleration",
                                  "amd_stroke", "actuator_force"]
    assert resp.state_labels == ["amd_displacement", "roof_displacement", "amd_velocity",
                                 "roof_velocity"]
    assert resp.input_labels == simulated.input_labels == ["ground_acceleration"]
    # Each name is one of simulate's, and in simulate's order.
    for mine, theirs in ((resp.output_labels, simulated.output_labels),
                         (resp.state_labels, simulated.state_labels)):
        positions = [theirs.index(name) for name in mine]
        assert positions == sorted(positions)


def test_its_values_are_the_recorded_arrays(run):
    result, ground = run
    resp = cd.Response(result)
    np.testing.assert_array_equal(resp.time, result.time)
    for i, name in enumerate(resp.output_labels):
        source = result.force if name == "actuator_force" else result.outputs[name]
        assert np.array_equal(resp.outputs[i], source), name
    for i, name in enumerate(resp.state_labels):
        assert np.array_equal(resp.states[i], result.outputs[name]), name
        assert np.array_equal(resp.state(name), result.outputs[name])
    np.testing.assert_array_equal(resp.inputs[0, :STEPS], ground)
    assert np.isnan(resp.inputs[0, STEPS])  # no step follows the last point
    assert resp.metrics is result.metrics and resp.host == "fmpy"  # read on the history


def test_several_amds_keep_each_amd_s_names_in_order():
    t = 0.001 * np.arange(4)
    rng = np.random.default_rng(1)
    recorded = {name: rng.standard_normal(4) for name in (
        "floor_2_velocity", "amd_velocity_2", "roof_velocity", "amd_velocity_1",
        "roof_displacement", "roof_absolute_acceleration", "amd_displacement_1",
        "amd_stroke_1", "amd_displacement_2", "amd_stroke_2", "drift_3", "drift_1")}
    force = rng.standard_normal((4, 2))
    result = CosimResult(host="fmpy", scheme="jacobi", step=0.001, time=t, outputs=recorded,
                         force=force)
    resp = cd.Response(result)
    assert resp.output_labels == ["roof_displacement", "roof_absolute_acceleration",
                                  "amd_stroke_1", "amd_stroke_2", "actuator_force_1",
                                  "actuator_force_2", "drift_1", "drift_3"]
    assert resp.state_labels == ["amd_displacement_1", "amd_displacement_2",
                                 "roof_displacement", "amd_velocity_1", "amd_velocity_2",
                                 "roof_velocity", "floor_2_velocity"]
    assert resp.ninputs == 0  # no ground recorded: no input
    np.testing.assert_array_equal(resp.outputs[4:6], force.T)
    np.testing.assert_array_equal(resp.outputs[7], recorded["drift_3"])
    with pytest.raises(ValueError, match="'amd_stroke_1' is not a recorded state"):
        result.state("amd_stroke_1")
