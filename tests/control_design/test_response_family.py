"""One time-history container, one python-control adapter, former names deprecated."""

from __future__ import annotations

import importlib
import subprocess
import sys

import control
import numpy as np
import pytest

import control_design as cd
from control_design.histories import BatchResponse, ResponseHistory, TimeHistory
from control_design.intersample import intersample_history
from control_design.multirate import multirate_loop, simulate_multirate
from control_design.records import load_record
from control_design.response import simulate_batch, simulate_history
from control_design.response_data import Response

DESIGN = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
RECORD = load_record("elcentro")


def test_every_time_history_is_one_container():
    history = simulate_history(DESIGN, RECORD)
    batch = simulate_batch([DESIGN, None], RECORD, model=DESIGN.model)
    fine = intersample_history(history, 4)
    cosim = simulate_multirate(multirate_loop(DESIGN, 0.005, 0.005), RECORD.accel[:200])
    for item in (history, batch, fine, cosim):
        assert isinstance(item, TimeHistory)
    assert isinstance(batch, BatchResponse) and isinstance(batch.history(1), ResponseHistory)
    # The grids: sample times k·dt of each container (a closed form).
    np.testing.assert_allclose(fine.time, 0.0025 * np.arange(fine.time.size), rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(cosim.time, 0.005 * np.arange(201), rtol=0, atol=1e-12)
    assert fine.dt == pytest.approx(0.0025, rel=1e-12)


def test_the_adapter_holds_the_history_and_is_python_controls_type():
    history = simulate_history(DESIGN, RECORD)
    resp = Response(history)
    assert isinstance(resp, control.TimeResponseData)
    assert not isinstance(resp, ResponseHistory) and not issubclass(Response, ResponseHistory)
    assert resp.history is history
    # The physical signals read through the adapter, samples first ...
    assert resp.force is history.force and resp.model is history.model
    assert resp.state_history.shape == (history.time.size, 12)
    # ... python-control's arrays in its layout (states, T), the two transposed.
    np.testing.assert_array_equal(resp.states, history.state_history.T)
    with pytest.raises(AttributeError, match="state_history"):
        history.states  # noqa: B018 - the transposed name is not offered on the container
    # Each output row against its signal written out (a second computation).
    for name, signal in (("roof_displacement", history.roof_displacement),
                         ("roof_absolute_acceleration", history.roof_abs_accel),
                         ("amd_stroke", history.amd_stroke),
                         ("actuator_stroke", history.actuator_stroke),
                         ("actuator_force", history.force),
                         ("drift_3", history.drifts[:, 2])):
        row = resp.outputs[resp.output_labels.index(name)]
        assert np.abs(row - signal).max() <= 1e-12 * np.abs(signal).max(), name
    assert cd.simulate(DESIGN, RECORD).title == resp.title


def test_the_histories_module_does_not_load_python_control_or_the_adapter():
    code = ("import sys, control_design.histories, control_design.response; "
            "print(sorted(m for m in ('control', 'control_design.response_data') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "[]"


FORMER_NAMES = [
    ("control_design.histories", "ResponseSignals", ResponseHistory),
    ("control_design.histories", "LimitedHistory", ResponseHistory),
    ("control_design.saturation", "LimitedHistory", ResponseHistory),
    ("control_design.saturation", "LimitedResponse", Response),
    ("control_design.response_data", "LimitedResponse", Response),
    ("control_design.intersample", "IntersampleHistory", TimeHistory),
    ("control_design.multirate", "MultirateResponse", TimeHistory),
    ("control_design.response", "Response", Response),
]


@pytest.mark.parametrize(("module", "name", "now"), FORMER_NAMES,
                         ids=[f"{m}.{n}" for m, n, _ in FORMER_NAMES])
def test_former_names_still_import_with_a_deprecation_warning(module, name, now):
    mod = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=now.__name__):
        value = getattr(mod, name)
    assert value is now
    with pytest.warns(DeprecationWarning):
        exec(f"from {module} import {name}", {})  # noqa: S102 - the import statement itself
    with pytest.raises(AttributeError):
        getattr(mod, name + "_unknown")


def test_former_conversions_warn_and_give_the_adapter():
    history = simulate_history(DESIGN, RECORD)
    with pytest.warns(DeprecationWarning, match="Response"):
        resp = history.to_time_response()
    assert isinstance(resp, Response) and resp.history is history
    with pytest.warns(DeprecationWarning, match="TimeResponseData"):
        assert resp.to_time_response() is resp


def test_the_former_constructor_keywords_still_build_a_response():
    history = simulate_history(DESIGN, RECORD)
    resp = Response(model=history.model, design=history.design, evaluation="zoh",
                    record=history.record, states=history.state_history, force=history.force)
    np.testing.assert_array_equal(resp.outputs, Response(history).outputs)
    with pytest.raises(TypeError, match="not both"):
        Response(history, model=history.model)


def test_a_design_changed_in_place_is_simulated_with_its_new_gain():
    # The loop of the last designs is kept between calls; a new gain must
    # not reuse it.  Reference: python-control's forced_response (a second
    # algorithm) on the changed design's exported loop.
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    before = cd.simulate(design, RECORD)
    design.gain = design.gain * 0.5
    after = cd.simulate(design, RECORD)
    sys_ = cd.closed_loop_statespace(design)
    x0 = cd.closed_loop_initial_state(design, after.record.accel[0])
    ref = control.forced_response(sys_, T=after.time, U=after.record.accel, X0=x0).outputs
    scale = np.abs(ref).max(axis=1, keepdims=True)
    assert np.all(np.abs(after.outputs - ref) <= 1e-9 * scale)
    assert np.abs(before.outputs - ref).max() > 1e-3 * scale.max()
