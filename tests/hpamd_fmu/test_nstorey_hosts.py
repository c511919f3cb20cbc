"""Every host runs the pairs of other buildings, wired from the FMUs' variables.

The 3-storey pair senses three signals (roof, AMD and floor-2 velocity); the
10-storey pair has two AMDs (two forces, four sensors).  Each host (the
project's fmpy master, the FMU container with Jacobi and Gauss-Seidel,
libcosim, Ecos) connects every controller input to the structure output of
the same name and every ``actuator_force_j`` back; the histories of the
native FMI 2.0 pairs equal ``control_design.multirate``'s model of the scheme
to the tolerance every host meets for the paper's native pair
(tests/hpamd_fmu/test_native_hosts.py).  The two-AMD pair also runs as
pythonfmu FMUs (container, libcosim) and native FMI 3.0 FMUs (container
Gauss-Seidel, Ecos), to the paper's tolerances of those kinds.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_nstorey_pair import DESIGNS

import control_design as cd
from control_design.metrics import AMD_KEYS, amd_metric_key, history_peaks, metric_keys
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts import host_unavailable, run_host
from hpamd_fmu.hosts._common import loop_wiring

H = 0.001
DELAY = 0.002
#: El Centro's first 4 s: the peaks (near 2 s) and several periods of every mode.
DURATION = 4.0
#: Whole histories relative to their peak, as for the paper's native pair on every host
#: (tests/hpamd_fmu/test_native_hosts.py, test_fmi3_hosts.py) ...
HISTORY_RTOL = 1e-12
#: ... and for the paper's pythonfmu pair (tests/hpamd_fmu/test_fmu_hosts.py).
PYTHON_HISTORY_RTOL = 1e-9

CASES = [("fmpy", "jacobi"), ("container", "jacobi"), ("container", "gauss-seidel"),
         ("libcosim", "jacobi"), ("ecos", "jacobi")]


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1][:round(DURATION / H)]


_PAIRS: dict = {}
#: FMU kinds and FMI versions beyond the native FMI 2.0 pair.
BUILDS = {"native": dict(kind="native", platforms=["linux64"]),
          "python": dict(kind="python", platforms=["linux64"]),
          "native-fmi3": dict(kind="native", fmi_version=3, platforms=["x86_64-linux"])}


def built_pair(tmp_path_factory, building, build="native"):
    """The design and its pair of ``build`` (this machine's binary), once per module."""
    key = (building, build)
    if key not in _PAIRS:
        design = DESIGNS[building]()
        fmus = build_fmus(design, tmp_path_factory.mktemp(f"{building}-{build}"), delay=DELAY,
                          step=H, **BUILDS[build])
        _PAIRS[key] = design, fmus
    return _PAIRS[key]


def model_peaks(design, outputs: dict, force) -> dict:
    """The co-simulation's peaks of ``control_design.multirate``'s histories ``outputs``
    and ``force``, each AMD's under its key (:func:`amd_metric_key`)."""
    k = design.model.n_amds
    force = np.asarray(force).reshape(len(force), -1)
    expected = {}
    for j in range(1, k + 1):
        sfx = "" if k == 1 else f"_{j}"
        peaks = history_peaks(outputs["roof_displacement"], outputs["roof_absolute_acceleration"],
                              outputs[f"amd_stroke{sfx}"], force[:, j - 1])
        expected.update({amd_metric_key(key, j, k) if key in AMD_KEYS else key: value
                         for key, value in peaks.items()})
    return expected


def _relative(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


def test_the_wiring_is_read_from_the_fmus(tmp_path_factory):
    design, fmus = built_pair(tmp_path_factory, "10-storey")
    wiring = loop_wiring(fmus.controller, fmus.structure)
    # Independent: the design's sensors and one force per AMD.
    assert list(wiring.sensors) == list(design.outputs)
    assert list(wiring.forces) == ["actuator_force_1", "actuator_force_2"]
    for name in ("roof_displacement", "roof_absolute_acceleration", "amd_stroke_1",
                 "amd_stroke_2", "amd_displacement_1", "amd_displacement_2"):
        assert name in wiring.recorded


@pytest.mark.slow
@pytest.mark.parametrize("host,scheme", CASES)
@pytest.mark.parametrize("building", list(DESIGNS))
def test_host_runs_the_pair_of_any_building_like_the_model(tmp_path_factory, ground, building,
                                                           host, scheme):
    _check_host(tmp_path_factory, ground, building, host, scheme, "native", HISTORY_RTOL)


@pytest.mark.slow
@pytest.mark.parametrize("build,host,scheme,rtol", [
    ("python", "container", "jacobi", PYTHON_HISTORY_RTOL),
    ("python", "libcosim", "jacobi", PYTHON_HISTORY_RTOL),
    ("native-fmi3", "container", "gauss-seidel", HISTORY_RTOL),
    ("native-fmi3", "ecos", "jacobi", HISTORY_RTOL)])
def test_other_kinds_of_the_two_amd_pair_on_other_hosts(tmp_path_factory, ground, build, host,
                                                        scheme, rtol):
    _check_host(tmp_path_factory, ground, "10-storey", host, scheme, build, rtol)


def _check_host(tmp_path_factory, ground, building, host, scheme, build, rtol):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)
    design, fmus = built_pair(tmp_path_factory, building, build)
    result = run_host(host, fmus.controller, fmus.structure, ground, H, scheme,
                      {"delay": DELAY})
    ref = simulate_multirate(multirate_loop(design, H, DELAY, scheme), ground)
    outputs = response_outputs(design, ref)
    for name, hist in outputs.items():
        assert _relative(result.outputs[name], hist) <= rtol, name
    k = design.model.n_amds
    force = np.asarray(result.force).reshape(ground.size + 1, -1)
    ref_force = np.asarray(ref.force).reshape(ground.size + 1, -1)
    assert force.shape == ref_force.shape == (ground.size + 1, k)
    for j in range(k):
        assert _relative(force[:, j], ref_force[:, j]) <= rtol, j
    # Each AMD's peaks under its own keys: the peaks of the model's histories.
    expected = model_peaks(design, outputs, ref.force)
    assert set(result.metrics) == set(expected) and set(expected) <= set(metric_keys(k))
    for key, value in expected.items():
        assert result.metrics[key] == pytest.approx(value, rel=rtol), key
    np.testing.assert_allclose(result.time, H * np.arange(ground.size + 1), rtol=0, atol=1e-12)
