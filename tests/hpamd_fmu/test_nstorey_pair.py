"""FMU pairs of other buildings: 3 storeys with one AMD, 10 storeys with two.

The co-simulated pair (the project's fmpy master; native FMI 2.0 and 3.0,
pythonfmu FMI 2.0) is compared over the whole El Centro record with

* ``control_design.multirate``, the toolbox's model of the co-simulated loop;
* an independent loop written here: the exact zero-order hold of each
  communication step by ``scipy.linalg.expm`` of the augmented matrix, the
  controller sampled every Δt and applied after the co-simulation's latency,
  as the FMI 2.0 co-simulation defines it (the paper's law).
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
import scipy.linalg
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from test_native_build import assert_linux_binary_is_portable, needs_zig

import control_design as cd
from control_design.building import AMDSpec
from control_design.multirate import (
    cosim_law,
    multirate_loop,
    response_outputs,
    simulate_multirate,
)
from hpamd_fmu.build import build_fmus
from hpamd_fmu.hosts import run_host
from hpamd_fmu.interface import fmu_interface

H = 0.001
DELAY = 0.002
#: Whole histories relative to their peak: round-off of different orders of
#: the same operations (the paper's pair: up to 7e-14).
HISTORY_RTOL = 1e-12


def shear_building(n: int, mass: float, stiffness: float, zeta: float = 0.02):
    """(M_s, C_s, K_s), roof first, of a uniform shear building, Rayleigh damping
    ``zeta`` in its first two modes."""
    M = np.diag([mass] * n)
    K = np.zeros((n, n))
    for i in range(n):  # storey i: below floor i (roof first), the last on the ground
        K[i, i] += stiffness
        if i + 1 < n:
            K[i + 1, i + 1] += stiffness
            K[i, i + 1] -= stiffness
            K[i + 1, i] -= stiffness
    w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:2])
    a1 = 2 * zeta / (w[0] + w[1])
    return M, a1 * w[0] * w[1] * M + a1 * K, K


def three_storey():
    model = cd.HPAMDModel(alpha=3.0, mass=800.0, structure=shear_building(3, 1e5, 1e8))
    # A third sensor beyond the default two: floor 2's velocity.
    return cd.design_controller(model, r_paper=6e-7, dt=0.01,
                                outputs=["roof_velocity", "amd_velocity", "floor_2_velocity"])


def ten_storey():
    model = cd.HPAMDModel(structure=shear_building(10, 2e5, 2.5e8),
                          amds=[AMDSpec(floor=1, alpha=4.0, mass=2000.0),
                                AMDSpec(floor=4, alpha=2.0, mass=1500.0, coupling="momentum")])
    return cd.design_controller(model, r_paper=6e-7, dt=0.01)


DESIGNS = {"3-storey": three_storey, "10-storey": ten_storey}
BUILDS = {"native": dict(kind="native"), "python": dict(kind="python"),
          "native-fmi3": dict(kind="native", fmi_version=3)}


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1]


@pytest.fixture(scope="module")
def designs():
    return {name: make() for name, make in DESIGNS.items()}


_PAIRS = {}


def pair(designs, tmp_path_factory, building, build):
    key = (building, build)
    if key not in _PAIRS:
        folder = tmp_path_factory.mktemp(f"{building}-{build}")
        _PAIRS[key] = build_fmus(designs[building], folder, delay=DELAY, step=H,
                                 platforms=None if build == "native" and building == "10-storey"
                                 else ["linux64" if "fmi3" not in build else "x86_64-linux"],
                                 **BUILDS[build])
    return _PAIRS[key]


def step_loop(design, ground):
    """The co-simulated loop, independently: exact hold per step, sampled law, latency."""
    model = design.model
    nz, k = model.Ac.shape[0], model.n_amds
    aug = np.zeros((nz + k + 1, nz + k + 1))
    aug[:nz, :nz], aug[:nz, nz:nz + k], aug[:nz, nz + k:] = model.Ac, model.Bc, model.Ec
    F = scipy.linalg.expm(aug * H)
    A, B, E = F[:nz, :nz], F[:nz, nz:nz + k], F[:nz, nz + k]
    D = model.selection_matrix(design.outputs)
    ratio = round(design.dt / H)
    latency = max(1, math.ceil(DELAY / H - 1e-9))
    z = np.zeros((ground.size + 1, nz))
    forces = np.zeros((ground.size + 1, k))
    pending, held = [], np.zeros(k)
    for j in range(ground.size + 1):
        if j % ratio == 0:
            pending.append((j + latency, design.gain @ (D @ z[j])))
        while pending and pending[0][0] <= j:
            held = pending.pop(0)[1]
        forces[j] = held
        if j < ground.size:
            z[j + 1] = A @ z[j] + B @ held + E * ground[j]
    return z, forces


def _relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _assert_equals_the_multirate_model(design, result, ground, command_gains=()):
    ref = simulate_multirate(multirate_loop(design, H, DELAY, command_gains=command_gains),
                             ground)
    for name, hist in response_outputs(design, ref).items():
        assert _relative(result.outputs[name], hist) <= HISTORY_RTOL, name
    assert _relative(result.force, ref.force) <= HISTORY_RTOL


@pytest.mark.slow
@pytest.mark.parametrize("build", list(BUILDS))
@pytest.mark.parametrize("building", list(DESIGNS))
def test_cosimulated_pair_equals_the_sampled_data_loop(designs, tmp_path_factory, ground,
                                                       building, build):
    design = designs[building]
    fmus = pair(designs, tmp_path_factory, building, build)
    result = run_host("fmpy", fmus.controller, fmus.structure, ground, H)
    model = design.model
    z, forces = step_loop(design, ground)
    force = result.force if result.force.ndim == 2 else result.force[:, None]
    assert force.shape == forces.shape == (ground.size + 1, model.n_amds)
    for j in range(model.n_amds):
        assert _relative(force[:, j], forces[:, j]) <= HISTORY_RTOL
    names = model.state_names
    for name in result.outputs:
        if name in names:
            assert _relative(result.outputs[name], z[:, names.index(name)]) <= HISTORY_RTOL, name
    for j, amd in enumerate(model.amds):
        sfx = "" if model.n_amds == 1 else f"_{j + 1}"
        floor = model.n_amds + amd.floor - 1
        stroke = z[:, j] - z[:, floor]
        assert _relative(result.outputs[f"amd_stroke{sfx}"], stroke) <= HISTORY_RTOL
    _assert_equals_the_multirate_model(design, result, ground)


@pytest.mark.slow
@pytest.mark.parametrize("building", list(DESIGNS))
def test_the_delay_aware_law_with_k_by_k_command_gains(designs, ground, tmp_path, building):
    # The command gains of the delay-aware law (k x k per delay: two AMDs couple).
    design = designs[building]
    gains = cosim_law(design, H, DELAY, "jacobi").command_gains
    assert np.count_nonzero(gains) > 0
    fmus = build_fmus(design, tmp_path, delay=DELAY, step=H, command_gains=gains,
                      platforms=["linux64"])
    result = run_host("fmpy", fmus.controller, fmus.structure, ground, H)
    _assert_equals_the_multirate_model(design, result, ground, gains)


@pytest.mark.slow
def test_a_state_feedback_pair_senses_every_state(designs, ground, tmp_path):
    model = designs["3-storey"].model
    design = cd.design_controller(model, r_paper=6e-7, dt=0.01, feedback="state")
    fmus = build_fmus(design, tmp_path, delay=DELAY, step=H, kind="python")
    md = read_model_description(str(fmus.controller))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == model.state_names
    result = run_host("fmpy", fmus.controller, fmus.structure, ground, H)
    _assert_equals_the_multirate_model(design, result, ground)


@pytest.mark.parametrize("building", list(DESIGNS))
def test_the_pairs_validate_and_name_the_building(designs, tmp_path_factory, building):
    fmus = pair(designs, tmp_path_factory, building, "native")
    design = designs[building]
    interface = fmu_interface(design.model, design.outputs)
    for path, part in ((fmus.controller, interface.controller),
                       (fmus.structure, interface.structure)):
        assert validate_fmu(str(path)) == []
        md = read_model_description(str(path))
        assert [(v.name, v.valueReference) for v in md.modelVariables] == [
            (v.name, v.value_reference) for v in part.variables]
    md = read_model_description(str(fmus.controller))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == list(design.outputs)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    k = design.model.n_amds
    assert outputs == (["actuator_force"] if k == 1 else
                       [f"actuator_force_{j}" for j in range(1, k + 1)])
    start = {v.name: v.start for v in md.modelVariables}
    gains = design.gain
    for j in range(k):
        for i, sensor in enumerate(design.outputs):
            name = f"gain_{sensor}" if k == 1 else f"gain_{j + 1}_{sensor}"
            assert float(start[name]) == gains[j, i]
    s_md = read_model_description(str(fmus.structure))
    s_out = {v.name for v in s_md.modelVariables if v.causality == "output"}
    n = design.model.n_floors
    assert {f"drift_{i}" for i in range(1, n + 1)} <= s_out
    assert set(design.outputs) <= s_out


@needs_zig
def test_the_ten_storey_native_binaries_are_portable(designs, tmp_path_factory):
    fmus = pair(designs, tmp_path_factory, "10-storey", "native")
    for path, model in ((fmus.controller, "Controller"), (fmus.structure, "Structure")):
        with zipfile.ZipFile(path) as z:
            for folder, machine in (("linux64", "EM_X86_64"), ("aarch64-linux", "EM_AARCH64")):
                assert_linux_binary_is_portable(
                    z.read(f"binaries/{folder}/HPAMD{model}.so"), machine)


def test_a_building_beyond_the_core_s_sizes_is_refused_by_name():
    from hpamd_fmu.interface import MAX_AMDS, MAX_DOF, building_interface

    building_interface(MAX_DOF - 4, [AMDSpec(floor=f) for f in (1, 2, 3, 4)])  # 56 + 4: fits
    with pytest.raises(ValueError, match=f"at most {MAX_DOF} degrees of freedom"):
        building_interface(MAX_DOF - 3, [AMDSpec(floor=f) for f in (1, 2, 3, 4)])
    with pytest.raises(ValueError, match=f"{MAX_AMDS} AMDs"):
        building_interface(20, [AMDSpec(floor=f) for f in range(1, MAX_AMDS + 2)])


def test_unknown_sensors_and_end_stops_of_several_amds_are_refused(designs, tmp_path):
    design = designs["10-storey"]
    with pytest.raises(ValueError, match="'floor_12_velocity' cannot be sensed"):
        fmu_interface(design.model, ["roof_velocity", "floor_12_velocity"])
    with pytest.raises(ValueError, match="'roof_absolute_acceleration' cannot be sensed"):
        fmu_interface(design.model, ["roof_absolute_acceleration"])
    with pytest.raises(ValueError, match="end_stops are modelled for one AMD, the model has 2"):
        build_fmus(design, tmp_path, end_stops=True, kind="python")


def test_fmu_build_on_the_command_line_takes_state_feedback(tmp_path):
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "control_design", "fmu", "build", "--json",
                          "--feedback", "state", "--kind", "python", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    model = cd.HPAMDModel()
    design = cd.design_controller(model, r_paper=cd.PAPER_CASES[4], feedback="state")
    assert doc["sensors"] == model.state_names
    assert doc["gain"] == design.gain.ravel().tolist()
