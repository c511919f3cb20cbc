"""The FMI 3.0 native pair in every host here that runs FMI 3.0, against the model.

fmpy (the project's master on FMU3Slave), the FMU container (FMI 3.0 FMUs
inside an FMI 2.0 container, Jacobi and Gauss-Seidel) and Ecos (from an SSP
file) run it; libcosim loads FMI 1.0 and 2.0 only and is refused in one line.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_support import built_fmus3, design

import control_design as cd
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.hosts import CosimError, host_unavailable, run_host

H = 0.001
#: El Centro's first 4 s: the peaks (near 2 s) and several periods of every mode.
DURATION = 4.0
HISTORY_RTOL = 1e-12

CASES = [("fmpy", "jacobi", 0.001), ("container", "jacobi", 0.001),
         ("container", "gauss-seidel", 0.003), ("ecos", "jacobi", 0.004)]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus3(tmp_path_factory, "native")


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1][:round(DURATION / H)]


def _relative(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("host,scheme,delay", CASES)
def test_host_runs_the_fmi3_pair_like_the_model(fmus, ground, host, scheme, delay):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)
    result = run_host(host, fmus.controller, fmus.structure, ground, H, scheme,
                      {"delay": delay})
    loop = multirate_loop(design(), H, delay, scheme, fmus.force_limit)
    ref = simulate_multirate(loop, ground)
    for name, hist in response_outputs(design(), ref).items():
        assert _relative(result.outputs[name], hist) <= HISTORY_RTOL, name
    assert _relative(result.force, ref.force) <= HISTORY_RTOL
    np.testing.assert_allclose(result.time, H * np.arange(ground.size + 1), rtol=0, atol=1e-12)


def test_libcosim_refuses_fmi3_fmus_by_name(fmus, ground):
    if host_unavailable("libcosim"):
        pytest.skip(host_unavailable("libcosim"))
    with pytest.raises(CosimError, match="is an FMI 3.0 FMU: libcosim runs FMI 1.0 and 2.0"):
        run_host("libcosim", fmus.controller, fmus.structure, ground[:10], H)
