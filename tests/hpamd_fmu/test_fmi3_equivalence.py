"""Over the whole El Centro record the FMI 3.0 pair equals the FMI 2.0 pair and the model.

The same C core behind two API layers, run by the project's master through
``FMU3Slave`` and ``FMU2Slave``, against control_design's sampled-data model
(``simulate_multirate``), which shares no code with the FMUs' stepping.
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
#: Whole histories, relative to the history's peak (as for the FMI 2.0 pair).
HISTORY_RTOL = 1e-12
#: A piston stroke El Centro exceeds for α = 4, so that the end stops act.
STROKE = 0.01

#: α, delay, law, limits (paper coupling).
CASES = {
    "alpha1": (1, 0.001, "paper", False),
    "alpha2": (2, 0.001, "paper", False),
    "alpha4": (4, 0.001, "paper", False),
    "alpha4-delay-aware-limits-on": (4, 0.01, "delay-aware", True),
}


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1]


def _relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("case", list(CASES))
def test_fmi3_pair_equals_fmi2_pair_and_the_model(case, ground, tmp_path):
    alpha, delay, law_kind, limits = CASES[case]
    design = cd.design_controller(cd.HPAMDModel(alpha), r_paper=cd.PAPER_CASES[alpha])
    gains = cosim_law(design, H, delay, "jacobi").command_gains if law_kind != "paper" else ()
    runs = {}
    for version, folder in ((2, "linux64"), (3, "x86_64-linux")):
        fmus = build_fmus(design, tmp_path / f"fmi{version}", delay=delay,
                          step=H, force_limit=FORCE_LIMIT,
                          command_gains=gains, end_stops=limits, stroke_limit=STROKE,
                          platforms=[folder], fmi_version=version)
        runs[version] = run_host("fmpy", fmus.controller, fmus.structure, ground, H)
    loop = multirate_loop(design, H, delay, "jacobi", FORCE_LIMIT, command_gains=gains,
                          stroke_limit=STROKE if limits else np.inf)
    ref = simulate_multirate(loop, ground)
    model = response_outputs(design, ref)
    fmi3, fmi2 = runs[3], runs[2]
    assert fmi3.time.size == ground.size + 1
    for name, hist in model.items():
        assert _relative(fmi3.outputs[name], hist) <= HISTORY_RTOL, name
        assert _relative(fmi3.outputs[name], fmi2.outputs[name]) <= HISTORY_RTOL, name
    assert _relative(fmi3.force, ref.force) <= HISTORY_RTOL
    assert _relative(fmi3.force, fmi2.force) <= HISTORY_RTOL
    assert np.max(np.abs(fmi3.force)) <= FORCE_LIMIT
    if limits:
        # The stops and the force limit acted (the case tests what it names).
        assert np.count_nonzero(ref.stop_force) > 0
        assert np.max(np.abs(fmi3.outputs["amd_stroke"])) <= alpha * STROKE * (1 + 1e-12)
        assert np.max(np.abs(fmi3.force)) == FORCE_LIMIT
