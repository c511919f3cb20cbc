"""The exported closed loop: ground acceleration in, physical signals out, python-control's way.

``control.forced_response`` on :func:`closed_loop_statespace` with the El
Centro record is compared with :func:`simulate` (the lifted recursion, a
different algorithm); the positive-feedback convention u = +G·y is checked
with ``control.feedback(..., sign=+1)`` against the toolbox's closed-loop
matrix.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from helpers import match_poles

import control_design as cd
from control_design.loops import CLOSED_LOOP_OUTPUTS
from control_design.metrics import peak_metrics
from control_design.records import load_record

DESIGN = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)

#: closed_loop_statespace output -> simulate's peak key (or drift storey index).
PEAK_OF = {"roof_displacement": "roof_displacement_peak_m",
           "roof_absolute_acceleration": "roof_absolute_acceleration_peak_m_s2",
           "amd_stroke": "amd_stroke_peak_m", "actuator_stroke": "actuator_stroke_peak_m",
           "actuator_force": "actuator_force_peak_n"}


@pytest.mark.parametrize("evaluation", ["zoh", "foh"])
def test_forced_response_of_the_exported_loop_gives_simulates_peaks(evaluation):
    record = load_record("elcentro")
    resp = cd.simulate(DESIGN, record, evaluation)
    sys = cd.closed_loop_statespace(DESIGN, evaluation)
    assert sys.isdtime(strict=True) and sys.dt == DESIGN.dt
    assert sys.input_labels == ["ground_acceleration"]
    assert sys.output_labels == list(CLOSED_LOOP_OUTPUTS)
    x0 = cd.closed_loop_initial_state(DESIGN, resp.record.accel[0], evaluation)
    out = control.forced_response(sys, T=resp.time, U=resp.record.accel, X0=x0)
    peaks = peak_metrics(resp)
    for name, key in PEAK_OF.items():
        ours = np.max(np.abs(out.outputs[sys.output_labels.index(name)]))
        assert ours == pytest.approx(peaks[key], rel=1e-9), name
    for i in range(1, 6):
        ours = np.max(np.abs(out.outputs[sys.output_labels.index(f"drift_{i}")]))
        assert ours == pytest.approx(peaks["drift_peaks_m"][i - 1], rel=1e-9)
    # The histories themselves, not only their peaks.
    force = out.outputs[sys.output_labels.index("actuator_force")]
    np.testing.assert_allclose(force, resp.force, rtol=0, atol=1e-9 * np.abs(resp.force).max())


def test_the_api_and_the_cli_share_the_default_evaluation():
    # hpamd modal and simulate default to zoh; so do the API's functions.
    zoh = cd.closed_loop_modes(DESIGN, "zoh").modes[0].frequency_hz
    assert cd.closed_loop_modes(DESIGN).modes[0].frequency_hz == zoh
    np.testing.assert_array_equal(cd.closed_loop_matrix(DESIGN),
                                  cd.closed_loop_matrix(DESIGN, "zoh"))
    from control_design.cli import build_parser
    args = build_parser().parse_args(["modal"])
    assert args.evaluation == "zoh"
    args = build_parser().parse_args(["simulate"])
    assert args.evaluation == "zoh"


def test_the_positive_feedback_example_of_the_docs():
    # The README's example: the law is u = +G y, so python-control's feedback
    # needs sign=+1 (its default, -1, closes an unstable loop here).
    model, design = DESIGN.model, DESIGN
    plant = control.ss(model.Ac, model.Bc, design.D, 0)          # u -> fed-back outputs
    sampled = control.sample_system(plant, design.dt, method="zoh")
    loop = control.feedback(sampled, design.gain, sign=+1)
    # Stable but for the AMD's position, a rigid-body pole at z = 1 (not fed back).
    radii = np.sort(np.abs(loop.poles()))
    assert radii[-1] == pytest.approx(1.0, abs=1e-9) and radii[-2] < 1
    assert match_poles(loop.poles(), np.linalg.eigvals(cd.closed_loop_matrix(design))) < 1e-9
    wrong = control.feedback(sampled, design.gain)
    assert np.max(np.abs(wrong.poles())) > 1


def test_the_readme_python_api_examples_run_and_agree_with_simulate():
    # The README's Python API blocks, run as written, in one namespace.
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 3
    ns: dict = {}
    for block in blocks:
        exec(block, ns)  # noqa: S102 - the documentation's own code
    radii = np.sort(np.abs(ns["loop"].poles()))
    assert radii[-2] < 1
    resp = cd.simulate(ns["design"], ns["record"])
    assert np.max(np.abs(ns["roof"])) == pytest.approx(
        peak_metrics(resp)["roof_absolute_acceleration_peak_m_s2"], rel=1e-9)


def test_a_response_in_python_controls_layout_and_as_a_dataframe():
    pytest.importorskip("pandas")
    record = load_record("elcentro")
    resp = cd.simulate(DESIGN, record)
    data = resp
    assert isinstance(data, control.TimeResponseData)
    assert data.output_labels == list(CLOSED_LOOP_OUTPUTS)
    assert data.outputs.shape == (len(CLOSED_LOOP_OUTPUTS), resp.time.size)
    assert data.states.shape == (12, resp.time.size)
    # The same histories as the exported loop's forced response (a second algorithm).
    sys = cd.closed_loop_statespace(DESIGN)
    x0 = cd.closed_loop_initial_state(DESIGN, resp.record.accel[0])
    ref = control.forced_response(sys, T=resp.time, U=resp.record.accel, X0=x0)
    ours, theirs = np.asarray(data.outputs), np.asarray(ref.outputs)
    scale = np.abs(theirs).max(axis=1, keepdims=True)
    assert np.all(np.abs(ours - theirs) <= 1e-9 * scale)
    frame = resp.to_pandas()
    assert frame["roof_absolute_acceleration"].abs().max() == pytest.approx(
        peak_metrics(resp)["roof_absolute_acceleration_peak_m_s2"], rel=1e-12)
    assert frame["time"].iloc[-1] == pytest.approx(resp.time[-1])
