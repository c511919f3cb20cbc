"""``HPAMD.ssp`` run as it is in every host that reads SSP, against the multirate model.

The package holds the ground motion, the structure and the controller; a
host gets nothing but the file (no Python-side wiring, no ground fed from a
loop).  Over the whole El Centro record every recorded history equals
``control_design.multirate``'s model under the record resampled by
``control_design.records`` to 1e-12 of its peak, and the fmpy master gives
bit for bit the histories of ``hpamd cosim``'s loop (the pair with the
ground fed from Python), as Ecos and libcosim do over the first seconds.
"""

from __future__ import annotations

import numpy as np
import pytest

import control_design as cd
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.build import build_fmus
from hpamd_fmu.ground_motion import build_ground_motion_fmu
from hpamd_fmu.hosts import CosimError, host_unavailable, run_host
from hpamd_fmu.hosts.ssp_master import SSP_HOSTS, run_ssp
from hpamd_fmu.native import host_platform
from hpamd_fmu.ssp_build import write_hpamd_ssp

H, DELAY = 0.001, 0.001
#: Whole histories relative to their peak (tests/hpamd_fmu/test_native_hosts.py's tolerance).
RTOL = 1e-12


@pytest.fixture(scope="module")
def design():
    return cd.design_controller(cd.HPAMDModel(4, 400.0), r_paper=6e-7, dt=0.01)


@pytest.fixture(scope="module")
def record():
    return cd.load_record("elcentro")


@pytest.fixture(scope="module")
def built(design, record, tmp_path_factory):
    """fmi version -> (pair, package)."""
    out = {}
    for v in (2, 3):
        folder = tmp_path_factory.mktemp(f"system{v}")
        pair = build_fmus(design, folder, delay=DELAY, step=H, fmi_version=v,
                          platforms=[host_platform(v)], stop_time=record.duration)
        ground = build_ground_motion_fmu(folder, cd.resample(record, H).accel, step=H,
                                         stop_time=record.duration, fmi_version=v,
                                         platforms=[host_platform(v)])
        out[v] = pair, write_hpamd_ssp(folder / "HPAMD.ssp", pair, stop_time=record.duration,
                                       ground_fmu=ground)
    return out


@pytest.fixture(scope="module")
def model(design, record):
    ground = cd.resample(record, H).accel[:-1]
    response = simulate_multirate(multirate_loop(design, H, DELAY), ground)
    return ground, response, response_outputs(design, response)


def _skip_unavailable(host):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)


def _assert_equals_the_model(result, model):
    ground, response, outputs = model
    np.testing.assert_array_equal(result.info["ground"], ground)
    assert set(result.outputs) >= {"roof_displacement", "roof_absolute_acceleration",
                                   "amd_stroke", "roof_velocity", "amd_velocity"}
    for name, history in result.outputs.items():
        peak = np.max(np.abs(outputs[name]))
        assert np.max(np.abs(history - outputs[name])) <= RTOL * peak, name
    peak = np.max(np.abs(response.force))
    assert np.max(np.abs(result.force - response.force)) <= RTOL * peak


@pytest.mark.parametrize("host", SSP_HOSTS)
def test_the_package_alone_equals_the_multirate_model_over_el_centro(built, model, host):
    _skip_unavailable(host)
    result = run_ssp(host, built[2][1])
    assert result.host == host and result.info["steps"] == model[0].size == 31180
    _assert_equals_the_model(result, model)


def test_the_fmpy_master_gives_hpamd_cosim_s_histories_bit_for_bit(built, model):
    pair, package = built[2]
    ground = model[0]
    today = run_host("fmpy", pair.controller, pair.structure, ground, H,
                     controller_values={"delay": DELAY})
    result = run_ssp("fmpy", package)
    for name in today.outputs:
        np.testing.assert_array_equal(result.outputs[name], today.outputs[name], err_msg=name)
    np.testing.assert_array_equal(result.force, today.force)
    assert result.metrics == today.metrics


@pytest.mark.parametrize("host", ["ecos", "libcosim"])
def test_ecos_and_libcosim_give_their_own_pair_runs_bit_for_bit(built, model, host):
    _skip_unavailable(host)
    pair, package = built[2]
    ground = model[0][:2000]
    today = run_host(host, pair.controller, pair.structure, ground, H,
                     controller_values={"delay": DELAY})
    result = run_ssp(host, package, duration=2.0)
    for name in today.outputs:
        np.testing.assert_array_equal(result.outputs[name], today.outputs[name], err_msg=name)
    np.testing.assert_array_equal(result.force, today.force)


def test_the_ssp_2_package_with_fmi_3_fmus_runs_in_the_fmpy_master(built, model):
    result = run_ssp("fmpy", built[3][1])
    _assert_equals_the_model(result, model)


def test_hosts_that_cannot_read_the_ssp_2_package_say_so(built):
    package = built[3][1]
    if not host_unavailable("libcosim"):
        with pytest.raises(CosimError, match="holds FMI 3.0 FMUs: libcosim runs FMI 1.0 and "
                                             "2.0 FMUs only"):
            run_ssp("libcosim", package)
    if not host_unavailable("ecos"):
        # Ecos 0.7 reads SSP 1.0 only (measured: "Unsupported SSP version: '2.0'!").
        with pytest.raises(CosimError, match=f"ecos could not load {package}: .*2.0"):
            run_ssp("ecos", package)


def test_a_package_without_a_ground_motion_needs_the_ground(built, model, tmp_path):
    pair = built[2][0]
    package = write_hpamd_ssp(tmp_path / "pair.ssp", pair, stop_time=2.0)
    with pytest.raises(CosimError, match="inputs no component drives: "
                                         "structure.ground_acceleration"):
        run_ssp("fmpy", package)
    result = run_ssp("fmpy", package, ground=model[0][:2000])
    np.testing.assert_array_equal(result.info["ground"], model[0][:2000])


def test_a_ten_storey_package_with_two_amds_runs_as_it_is(tmp_path, record):
    from test_nstorey_pair import DESIGNS

    design = DESIGNS["10-storey"]()
    pair = build_fmus(design, tmp_path, delay=DELAY, step=H, platforms=[host_platform(2)],
                      stop_time=2.0)
    samples = cd.resample(record, H).accel
    ground = build_ground_motion_fmu(tmp_path, samples, step=H, stop_time=2.0,
                                     platforms=[host_platform(2)])
    package = write_hpamd_ssp(tmp_path / "HPAMD.ssp", pair, stop_time=2.0, ground_fmu=ground)
    response = simulate_multirate(multirate_loop(design, H, DELAY), samples[:2000])
    outputs = response_outputs(design, response)
    for host in ("fmpy", "ecos"):
        if host_unavailable(host):
            continue
        result = run_ssp(host, package)
        assert result.force.shape == (2001, 2)
        for name in ("roof_displacement", "amd_stroke_1", "amd_stroke_2"):
            peak = np.max(np.abs(outputs[name]))
            assert np.max(np.abs(result.outputs[name] - outputs[name])) <= RTOL * peak, name
        assert np.max(np.abs(result.force - response.force)) <= RTOL * np.max(
            np.abs(response.force))
