"""Work that hands no python-control object to the user does not import python-control.

Importing python-control (it loads scipy.signal, scipy.stats and pyplot)
costs more than most of what ``hpamd reproduce`` computes.  The studies take
their histories from :func:`~control_design.response.simulate_history` and
their frequency responses and LQR gains from hand-written formulas; each
formula is compared here with python-control's own function, and each light
type with the public one.  The import checks run in a fresh interpreter.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import control
import numpy as np
import pytest

import control_design as cd
from control_design.actuator import ActuatorLimits
from control_design.baselines import _dlqr_gain, lqr_design
from control_design.constants import STANDARD_GRAVITY
from control_design.discretize import zoh_matrices
from control_design.histories import ResponseHistory
from control_design.metrics import peak_metrics
from control_design.records import load_record
from control_design.response import response_metrics, simulate_history
from control_design.response_data import Response
from control_design.saturation import limited_histories, simulate_limited_batch
from control_design.studies.frequency_response import (
    closed_loop_frequency_system,
    discrete_frequency_response,
)
from control_design.studies.paper_cases import paper_case_designs


def _modules_after(code: str) -> set[str]:
    """The modules loaded in a fresh interpreter after running ``code``."""
    script = textwrap.dedent(code) + "\nimport sys\nprint('\\n'.join(sys.modules))\n"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


@pytest.mark.slow
def test_reproduce_does_not_import_python_control(tmp_path):
    # The whole command, every section with its figures, in the interpreter.
    loaded = _modules_after(f"""
        from control_design.cli import main
        assert main(["reproduce", "--out", {str(tmp_path / "out")!r}, "--workers", "1",
                     "--quiet"]) == 0
    """)
    assert "control_design.studies.baselines" in loaded  # the sections did run
    assert (tmp_path / "out" / "REPRODUCTION.md").is_file()
    assert "control" not in loaded
    # Nor scipy.optimize (240 modules): the root loci follow their poles to the
    # nearest ones, its assignment only for poles that stay together.
    assert "control_design.studies.table2_readings" in loaded
    assert "scipy.optimize" not in loaded


def test_commands_that_print_numbers_do_not_import_python_control():
    loaded = _modules_after("""
        import contextlib, io
        from control_design.cli import main
        for argv in (["--help"], ["modal"], ["modal", "--json"], ["simulate"],
                     ["simulate", "--json"], ["simulate", "--limits", "mts244"],
                     ["simulate", "--delay", "0.005"], ["simulate", "--peak-step", "0.001"],
                     ["table2"], ["table2", "--json"]):
            with contextlib.redirect_stdout(io.StringIO()) as out:
                assert main(argv) == 0, argv
            assert out.getvalue(), argv
    """)
    assert "control_design.saturation" in loaded
    assert "control" not in loaded


def test_frequency_response_equals_python_controls():
    # The same systems, python-control's frequency_response: 1e-12 relative.
    omega = 2 * np.pi * np.linspace(0.05, 30.0, 400)
    systems = [closed_loop_frequency_system(None, "zoh", model=cd.HPAMDModel(), dt=0.01)]
    systems += [closed_loop_frequency_system(d, ev) for d in paper_case_designs().values()
                for ev in ("zoh", "foh")]
    for sys_ in systems:
        theirs = control.frequency_response(sys_, omega).complex
        ours = discrete_frequency_response(sys_.A, sys_.B, sys_.C, sys_.D, sys_.dt, omega)
        assert ours.shape == theirs.shape == (2, 1, omega.size)
        assert np.max(np.abs(ours - theirs) / np.abs(theirs)) <= 1e-12


def test_frequency_response_of_a_first_order_lag():
    # Closed form: y[k+1] = a y[k] + b u[k] has H(z) = b / (z - a).
    a, b, dt = 0.9, 0.5, 0.01
    omega = np.array([0.1, 10.0, 300.0])
    z = np.exp(1j * omega * dt)
    out = discrete_frequency_response(np.array([[a]]), np.array([[b]]), np.eye(1),
                                      np.zeros((1, 1)), dt, omega)
    np.testing.assert_allclose(out[0, 0], b / (z - a), rtol=1e-14)


@pytest.mark.parametrize("r_paper", [1.0, 1e-3, 6e-7])
def test_lqr_gain_equals_python_controls_dlqr(r_paper):
    model = cd.HPAMDModel(alpha=4)
    design = lqr_design(model, r_paper=r_paper)
    Ad, Bd = zoh_matrices(model.Ac, model.Bc, design.dt)
    K, _, _ = control.dlqr(Ad, Bd, model.Q, design.r * np.eye(1))
    assert np.max(np.abs(-design.gain - K)) <= 1e-10 * np.max(np.abs(K))
    assert np.max(np.abs(_dlqr_gain(Ad, Bd, model.Q, design.r * np.eye(1)) - K)) <= (
        1e-10 * np.max(np.abs(K)))


def test_a_history_has_the_signals_of_the_exported_loops_forced_response():
    # A second algorithm: python-control's forced_response on the exported loop.
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    record = load_record("elcentro")
    history = simulate_history(design, record)
    assert isinstance(history, ResponseHistory)
    assert not isinstance(history, control.TimeResponseData)
    sys_ = cd.closed_loop_statespace(design)
    x0 = cd.closed_loop_initial_state(design, history.record.accel[0])
    ref = control.forced_response(sys_, T=history.time, U=history.record.accel, X0=x0)
    ours = history.output_history()
    scale = np.abs(ref.outputs).max(axis=1, keepdims=True)
    assert np.all(np.abs(ours - ref.outputs) <= 1e-9 * scale)
    # The public Response made from it: python-control's type, the same arrays and metrics.
    resp = Response(history)
    assert isinstance(resp, control.TimeResponseData) and isinstance(resp, cd.Response)
    assert resp.outputs.shape == ours.shape and resp.states.shape == (12, history.time.size)
    np.testing.assert_array_equal(resp.outputs, cd.simulate(design, record).outputs)
    assert peak_metrics(resp) == peak_metrics(history)
    bare = simulate_history(None, record, model=design.model)
    assert response_metrics(resp, Response(bare)) == response_metrics(history, bare)


def test_limited_histories_and_responses_agree():
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    record = load_record("elcentro")
    # Tighter than the MTS 244.11, so that every limit binds under El Centro.
    limits = ActuatorLimits(force_n=1200 * STANDARD_GRAVITY, velocity_m_s=0.14, stroke_m=0.012)
    history = limited_histories([design], record, limits)[0]
    resp = simulate_limited_batch([design], record, limits)[0]
    assert isinstance(history, ResponseHistory) and not isinstance(history,
                                                                   control.TimeResponseData)
    assert history.limited is not None and resp.history.limited is not None
    assert isinstance(resp, Response) and isinstance(resp, control.TimeResponseData)
    assert history.engine == resp.engine == "step"
    assert history.force_saturated.any() and history.at_end_stop.any()
    for name in ("force", "end_stop_force", "force_saturated", "at_end_stop", "xi"):
        np.testing.assert_array_equal(getattr(history, name), getattr(resp, name))
    np.testing.assert_array_equal(history.actuator_velocity, resp.actuator_velocity)
    # The roof acceleration row of the outputs (one product with the output
    # map) includes the end-stop force, as the signal written out does.
    row = resp.output_labels.index("roof_absolute_acceleration")
    scale = np.abs(history.roof_abs_accel).max()
    assert np.abs(resp.outputs[row] - history.roof_abs_accel).max() <= 1e-12 * scale
