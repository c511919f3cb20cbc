"""Over the whole El Centro record the native pair equals the pythonfmu pair and the model.

Three implementations of one loop: the native C FMUs and the pythonfmu FMUs
in the project's fmpy master, and control_design's sampled-data model
(``simulate_multirate``), which shares no code with either FMU's stepping.
"""

from __future__ import annotations

import numpy as np
import pytest

import control_design as cd
from control_design.constants import ACTUATOR_CAPACITY_N as FORCE_LIMIT
from control_design.multirate import (
    cosim_law,
    multirate_loop,
    response_outputs,
    simulate_multirate,
)
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts import run_host

H = 0.001
#: Whole histories, relative to the history's peak: round-off of two orders
#: of the same floating-point operations (measured up to 7e-14).
HISTORY_RTOL = 1e-12
#: A piston stroke El Centro exceeds for α = 4 (6.3 cm of mass stroke against
#: 4 x 1 cm), so that the end stops act.
STROKE = 0.01

CASES = {
    "alpha1-paper": (1, "paper", 0.001, "paper", False),
    "alpha2-paper": (2, "paper", 0.001, "paper", False),
    "alpha4-paper": (4, "paper", 0.001, "paper", False),
    "alpha1-momentum": (1, "momentum", 0.001, "paper", False),
    "alpha2-momentum": (2, "momentum", 0.001, "paper", False),
    "alpha4-momentum": (4, "momentum", 0.001, "paper", False),
    "alpha4-delay-aware": (4, "paper", 0.01, "delay-aware", False),
    "alpha4-limits-on": (4, "paper", 0.01, "delay-aware", True),
}


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1]


def _relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_native_pair_equals_pythonfmu_pair_and_the_model(case, ground, tmp_path):
    alpha, coupling, delay, law_kind, limits = CASES[case]
    design = cd.design_controller(cd.HPAMDModel(alpha, coupling=coupling),
                                  r_paper=cd.PAPER_CASES[alpha])
    gains = cosim_law(design, H, delay, "jacobi").command_gains if law_kind != "paper" else ()
    stroke = STROKE if limits else np.inf
    runs = {}
    for kind in ("native", "python"):
        fmus = build_fmus(design, tmp_path / kind, delay=delay, step=H,
                          force_limit=FORCE_LIMIT, command_gains=gains,
                          end_stops=limits, stroke_limit=STROKE, kind=kind,
                          platforms=["linux64"])
        runs[kind] = run_host("fmpy", fmus.controller, fmus.structure, ground, H)
    loop = multirate_loop(design, H, delay, "jacobi", FORCE_LIMIT,
                          command_gains=gains, stroke_limit=stroke)
    ref = simulate_multirate(loop, ground)
    model = response_outputs(design, ref)
    native, python = runs["native"], runs["python"]
    assert native.time.size == ground.size + 1
    for name, hist in model.items():
        assert _relative(native.outputs[name], hist) <= HISTORY_RTOL, name
        assert _relative(native.outputs[name], python.outputs[name]) <= HISTORY_RTOL, name
    assert _relative(native.force, ref.force) <= HISTORY_RTOL
    assert _relative(native.force, python.force) <= HISTORY_RTOL
    if limits:
        # The stops acted and held the mass block within ±α S; the force
        # reached its limit and stayed within it.
        assert np.count_nonzero(ref.stop_force) > 0
        assert np.max(np.abs(native.outputs["amd_stroke"])) <= alpha * STROKE * (1 + 1e-12)
    assert np.max(np.abs(native.force)) <= FORCE_LIMIT
