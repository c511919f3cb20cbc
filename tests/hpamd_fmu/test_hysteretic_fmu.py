"""The native structure FMU of a building whose storeys yield (bilinear and Bouc-Wen).

The co-simulated pair (the project's fmpy master; FMI 2.0 and 3.0) over the
first 3 s of El Centro at 1.5 times its intensity, where two storeys of the
paper's frame made hysteretic yield, is compared at the samples with
``control_design.hysteretic_response.simulate_hysteretic``, the toolbox's
own integrators in Python, with the ground held over each substep as the
FMU holds its input and the law made for the co-simulation's delay.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from helpers import run_main
from test_native_trust import Folder, _line, _refused, _tampered

import control_design as cd
from control_design.building_file import load_building
from control_design.cli import main
from control_design.hysteresis import Hysteresis
from control_design.hysteretic_response import simulate_hysteretic
from control_design.laws import law_for
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.build import BuildError, build_fmus
from hpamd_fmu.hosts import run_host

H, DELAY, SECONDS, INTENSITY = 0.001, 0.001, 3.0, 1.5
#: The required agreement of the co-simulated pair with the toolbox's response
#: (measured over these 3 s: 1.1e-12 bilinear, 1.7e-14 Bouc-Wen, of the peaks).
RTOL = 1e-9
LAWS = ("bilinear", "bouc-wen")
VERSIONS = (2, 3)
FRAME = Path(__file__).parents[2] / "examples" / "buildings" / "paper_frame_hysteretic.toml"


@pytest.fixture(scope="module")
def setup():
    building = load_building(FRAME)
    design = cd.design_controller(cd.HPAMDModel(building=building), r_paper=6e-7, dt=0.01)
    bilinear = building.hysteresis
    laws = {"bilinear": bilinear,
            "bouc-wen": Hysteresis("bouc-wen", bilinear.yield_drift, bilinear.post_yield_ratio,
                                   exponent=2.0, beta=0.5, gamma=0.5)}
    ground = INTENSITY * cd.resample(cd.load_record("elcentro"), H).accel[:round(SECONDS / H)]
    return design, laws, ground


_BUILT: dict = {}


def built(setup, tmp_path_factory, law, version=2):
    key = (law, version)
    if key not in _BUILT:
        design, laws, _ = setup
        hysteresis = laws[law] if isinstance(law, str) else law
        _BUILT[key] = build_fmus(design, tmp_path_factory.mktemp("hysteretic"), delay=DELAY,
                                 step=H, fmi_version=version, hysteresis=hysteresis,
                                 platforms=["linux64" if version == 2 else "x86_64-linux"])
    return _BUILT[key]


_RUNS: dict = {}


def cosim(setup, tmp_path_factory, law, version=2):
    key = (law, version)
    if key not in _RUNS:
        fmus = built(setup, tmp_path_factory, law, version)
        _RUNS[key] = run_host("fmpy", fmus.controller, fmus.structure, setup[2], H)
    return _RUNS[key]


@pytest.fixture(scope="module")
def references(setup):
    design, laws, ground = setup
    tau = multirate_loop(design, H, DELAY).effective_delay
    record = cd.GroundMotion("El Centro, first 3 s", H, ground)
    return {law: simulate_hysteretic(design, record, laws[law], law=law_for(design, tau),
                                     substeps=round(design.dt / H), held_ground=True)
            for law in LAWS}


def _relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("law", LAWS)
def test_the_pair_equals_the_toolbox_hysteretic_response(setup, references, tmp_path_factory,
                                                         law, version):
    design, _, _ = setup
    ref = references[law]
    assert ref.yielded.any() and max(ref.ductility) > 1.1  # the storeys do yield
    result = cosim(setup, tmp_path_factory, law, version)
    every, n = round(design.dt / H), ref.time.size

    def at_samples(name):
        return result.outputs[name][::every][:n]

    names = design.model.state_names
    for name in ("roof_velocity", "amd_velocity", "roof_displacement", "amd_displacement"):
        assert _relative(at_samples(name), ref.state_history[:, names.index(name)]) <= RTOL
    for i in range(1, design.model.n_floors + 1):
        assert _relative(at_samples(f"drift_{i}"), ref.drifts[:, i - 1]) <= RTOL, i
        assert _relative(at_samples(f"storey_force_{i}"), ref.storey_force[:, i - 1]) <= RTOL
    assert _relative(at_samples("roof_absolute_acceleration"), ref.roof_abs_accel) <= RTOL
    assert _relative(np.ravel(result.force)[::every][:n], ref.force) <= RTOL
    # Ductility: the peak |drift| over every communication point, over the yield drift.
    dy, _ = ref.hysteresis.per_storey()
    for i in range(1, design.model.n_floors + 1):
        peak = np.max(np.abs(result.outputs[f"drift_{i}"])) / dy[i - 1]
        assert result.outputs[f"ductility_{i}"][-1] == pytest.approx(peak, rel=1e-15)
        assert peak >= ref.ductility[i - 1] * (1 - RTOL)
    # The energy each storey dissipated, at the reference's last sample.
    energy = [result.outputs[f"hysteretic_energy_{i}"][(n - 1) * every]
              for i in range(1, design.model.n_floors + 1)]
    assert max(energy) > 0
    np.testing.assert_allclose(energy, ref.dissipated_energy, rtol=0,
                               atol=RTOL * max(ref.dissipated_energy))


def _drive(slave, ground, forces, start, stop):
    """Step the structure alone from sample ``start`` to ``stop`` with given inputs."""
    out = []
    names = ["roof_displacement", "drift_2", "storey_force_2", "storey_force_3",
             "roof_absolute_acceleration"]
    for j in range(start, stop):
        slave.fmu.setReal([slave.vr["actuator_force"], slave.vr["ground_acceleration"]],
                          [float(forces[j]), float(ground[j])])
        slave.fmu.doStep(j * H, H)
        out.append(slave.fmu.getReal([slave.vr[n] for n in names]))
    return np.array(out)


@pytest.mark.parametrize("law", LAWS)
def test_a_state_saved_while_a_storey_yields_continues_bit_for_bit(setup, references,
                                                                   tmp_path_factory, law):
    _, _, ground = setup
    fmus = built(setup, tmp_path_factory, law)
    forces = np.ravel(cosim(setup, tmp_path_factory, law).force)
    z = references[law].hysteretic_variable
    # The first sample where storey 2 or 3 is deep in its plastic branch (|z| within
    # 5 % of its largest: 1 for the bilinear law).
    plastic = np.max(np.abs(z[:, 1:3]), axis=1)
    sample = int(np.argmax(plastic >= 0.95 * plastic.max()))
    assert plastic.max() > 0.8 and 0 < sample < z.shape[0] - 50
    mid = 10 * sample
    a = Folder(fmus.structure).start()
    _drive(a, ground, forces, 0, mid)
    blob = a.serialized()
    first = _drive(a, ground, forces, mid, mid + 300)
    b = Folder(fmus.structure).start()
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    again = _drive(b, ground, forces, mid, mid + 300)
    assert np.array_equal(first, again)
    # The continuation is the co-simulation's own (same inputs, same states).
    assert np.array_equal(first[:, 0], cosim(setup, tmp_path_factory, law)
                          .outputs["roof_displacement"][mid + 1:mid + 301])
    for s in (a, b):
        s.fmu.terminate()
        s.fmu.freeInstance()


def test_a_state_of_another_hysteretic_build_is_refused(setup, tmp_path_factory):
    bilinear = Folder(built(setup, tmp_path_factory, "bilinear").structure).start()
    bouc_wen = Folder(built(setup, tmp_path_factory, "bouc-wen").structure).start()
    foreign = bouc_wen.serialized()
    assert len(foreign) == len(bilinear.serialized())
    with pytest.raises(FMICallException):
        bilinear.fmu.deSerializeFMUstate(foreign)
    assert any("another build" in m for m in bilinear.log + bouc_wen.log)
    for s in (bilinear, bouc_wen):
        s.fmu.terminate()
        s.fmu.freeInstance()


@pytest.mark.parametrize("case,edit,message", [
    ("negative yield drift", _line("yield_drift", " ".join([(-0.008).hex()] + [(0.008).hex()] * 4)),
     "yield_drift of storey 1 must be positive"),
    ("ratio of 1", _line("post_yield_ratio", " ".join([(0.1).hex()] * 4 + [(1.0).hex()])),
     "post_yield_ratio of storey 5 must lie in [0, 1)"),
    ("unknown law", _line("hysteresis", "steel02"), "must be 'bilinear' or 'bouc-wen'"),
    ("springs of another frame", lambda b: re.sub(
        r"^storey_stiffness (\S+)", lambda m: f"storey_stiffness {(2 * float.fromhex(m[1])).hex()}",
        b, count=1, flags=re.M), "are not the frame's stiffness"),
    ("decimal number", _line("spectral_radius", "170,5"), "spectral_radius"),
    ("bouc-wen shape", _line("bouc_wen", " ".join(x.hex() for x in (0.5, 0.5, 0.5))),
     "exponent must be finite and >= 1"),
])
def test_a_bad_hysteresis_resource_is_refused(setup, tmp_path_factory, tmp_path, case, edit,
                                             message):
    fmu = built(setup, tmp_path_factory, "bilinear").structure
    log = _refused(fmu, _tampered(fmu, tmp_path, edit))
    assert any(message in m for m in log), (case, log)


def test_the_elastic_limit_equals_the_linear_structure(setup, tmp_path_factory):
    # Yield drifts of 8 km: the bilinear storeys never yield, and the exact
    # exponential of the augmented system is the linear structure's hold.
    design, laws, ground = setup
    elastic = run_host("fmpy", *_pair(built(setup, tmp_path_factory, laws["bilinear"]
                                            .elastic(1e6))), ground, H)
    linear_fmus = build_fmus(design, tmp_path_factory.mktemp("linear"), delay=DELAY, step=H,
                             platforms=["linux64"])
    linear = run_host("fmpy", linear_fmus.controller, linear_fmus.structure, ground, H)
    for name, hist in linear.outputs.items():
        assert _relative(elastic.outputs[name], hist) <= RTOL, name
    assert _relative(elastic.force, linear.force) <= RTOL
    # The run state adds nine values per storey: sign, plastic drift, z, peak drift, the
    # plastic drift where its yielding began, the energy and the three outputs.
    sizes = [len(Folder(f).start().serialized()) for f in
             (linear_fmus.structure, built(setup, tmp_path_factory, "bilinear").structure)]
    assert sizes[1] - sizes[0] == 8 * 9 * design.model.n_floors


def _pair(fmus):
    return fmus.controller, fmus.structure


def test_the_python_kind_and_end_stops_are_refused(setup, tmp_path):
    design, laws, _ = setup
    with pytest.raises(BuildError, match="native FMU only"):
        build_fmus(design, tmp_path, kind="python", hysteresis=laws["bilinear"])
    with pytest.raises(BuildError, match="end_stops are not modelled"):
        build_fmus(design, tmp_path, end_stops=True, hysteresis=laws["bilinear"])
    assert not any(tmp_path.iterdir())


def test_cli_builds_the_hysteretic_pair_and_cosimulates_it(tmp_path, capsys):
    # The frame at 1.5 times El Centro: its second and third storeys yield in 2 s.
    frame = tmp_path / "frame.toml"
    frame.write_text(FRAME.read_text(encoding="utf-8").replace(
        "yield_drift = [0.008, 0.008, 0.008, 0.008, 0.008]",
        "yield_drift = [0.005, 0.005, 0.005, 0.005, 0.005]"), encoding="utf-8")
    design = ["--structure", str(frame), "--r-paper", "6e-7"]
    code, out, err = run_main(main, ["fmu", "build", *design, "--out", str(tmp_path / "fmus"),
                                     "--json"], capsys)
    assert code == 0, err
    names = [v.name for v in read_model_description(json.loads(out)["structure_fmu"])
             .modelVariables]
    assert names[-15:] == [f"{q}_{i}" for q in ("storey_force", "ductility",
                                                "hysteretic_energy") for i in range(5, 0, -1)]
    code, out, err = run_main(main, ["cosim", *design, "--fmus", str(tmp_path / "fmus"),
                                     "--duration", "2", "--quiet", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["hysteresis"]["model"] == "bilinear" and max(doc["ductility"]) > 1.0
    assert doc["hysteretic_model_agreement_max"] <= RTOL
    assert max(doc["relative_difference"].values()) <= RTOL
    # FMUs built for other storeys are refused, naming what differs.
    other = tmp_path / "other.toml"
    other.write_text(frame.read_text(encoding="utf-8").replace(
        "post_yield_ratio = [0.1,", "post_yield_ratio = [0.2,"), encoding="utf-8")
    code, _, err = run_main(main, ["cosim", "--structure", str(other), "--r-paper", "6e-7",
                                   "--fmus", str(tmp_path / "fmus"), "--quiet"], capsys)
    assert code == 2 and "post_yield_ratio differs" in err and err.count("\n") == 1


def test_the_ssp_package_carries_the_hysteretic_structure(tmp_path, capsys):
    design = ["--structure", str(FRAME), "--r-paper", "6e-7"]
    code, out, err = run_main(main, ["fmu", "build", *design, "--out", str(tmp_path / "p"),
                                     "--ssp", "--json"], capsys)
    assert code == 0, err
    package = json.loads(out)["ssp"]
    code, out, err = run_main(main, ["cosim", *design, "--ssp", package, "--duration", "2",
                                     "--quiet", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["hysteresis"]["model"] == "bilinear"
    assert doc["hysteretic_model_agreement_max"] <= RTOL


@pytest.mark.parametrize("version", VERSIONS)
def test_the_hysteretic_structure_validates_and_says_what_it_is(setup, tmp_path_factory,
                                                                version):
    fmus = built(setup, tmp_path_factory, "bouc-wen", version)
    assert validate_fmu(str(fmus.structure)) == []
    md = read_model_description(str(fmus.structure))
    assert "yielding storeys" in md.description
    units = {v.name: v.declaredType or v.unit for v in md.modelVariables}
    assert units["storey_force_1"] == "N" and units["ductility_5"] == "1"


@pytest.fixture(scope="module")
def sanitized(setup, tmp_path_factory):
    """The structure's C sources (the same for every law) and the C host, built once
    with AddressSanitizer and UBSan."""
    from test_native_sanitizers import FLAGS, ROOT, _cc

    cc = _cc()
    work = tmp_path_factory.mktemp("asan")
    with zipfile.ZipFile(built(setup, tmp_path_factory, "bilinear").structure) as z:
        z.extractall(work / "fmu")
    src = work / "fmu" / "sources"
    run = subprocess.run([cc, "-std=c99", "-shared", "-fPIC", *FLAGS, "-I", str(src)]
                         + sorted(str(p) for p in src.glob("*.c"))
                         + ["-o", str(work / "HPAMDStructure.so"), "-lm"],
                         capture_output=True, text=True, timeout=600)
    if run.returncode != 0:
        pytest.skip(f"the compiler cannot build with the sanitizers: {run.stderr[-300:]}")
    subprocess.run([cc, "-std=c99", *FLAGS, "-o", str(work / "fmu_host"),
                    str(ROOT / "examples/c_host/fmu_host.c"), "-ldl", "-lm"],
                   check=True, capture_output=True, timeout=300)
    return work


@pytest.mark.slow
@pytest.mark.parametrize("law", LAWS)
def test_the_yielding_storeys_are_clean_under_the_sanitizers(setup, sanitized,
                                                             tmp_path_factory, tmp_path, law):
    # The sanitized structure (leaks included) in the C host, coupled to the controller
    # over the first 3 s at 1.5 times El Centro.
    from test_native_sanitizers import _ENV, _clean

    fmus = built(setup, tmp_path_factory, law)
    dirs, guids = {}, {}
    for fmu in (fmus.controller, fmus.structure):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp_path / fmu.stem)
        guids[fmu.stem] = read_model_description(str(fmu)).guid
        dirs[fmu.stem] = tmp_path / fmu.stem
    shutil.copy(sanitized / "HPAMDStructure.so",
                dirs["HPAMDStructure"] / "binaries" / "linux64" / "HPAMDStructure.so")
    run = subprocess.run([str(sanitized / "fmu_host"), "--loop", str(dirs["HPAMDController"]),
                          guids["HPAMDController"], str(dirs["HPAMDStructure"]),
                          guids["HPAMDStructure"], str(H)],
                         input="\n".join(map(repr, setup[2].tolist())) + "\n",
                         capture_output=True, text=True, env={**os.environ, **_ENV},
                         timeout=1200)
    _clean(run)
    assert len(run.stdout.splitlines()) == setup[2].size


def test_the_python_kind_of_fmi3_has_the_native_hysteretic_structure(setup, tmp_path):
    # FMI 3.0's python kind: the pythonfmu3 controller and the native structure.
    design, laws, _ = setup
    fmus = build_fmus(design, tmp_path, kind="python", fmi_version=3, step=H,
                      hysteresis=laws["bilinear"], platforms=["x86_64-linux"])
    names = [v.name for v in read_model_description(str(fmus.structure)).modelVariables]
    assert "storey_force_1" in names and "hysteretic_energy_5" in names


def test_the_held_ground_response_of_an_elastic_building_is_the_multirate_model(setup):
    # The toolbox's hysteretic response with the ground held per substep, in the elastic
    # limit, against the linear co-simulated loop of control_design.multirate.
    design, laws, ground = setup
    tau = multirate_loop(design, H, DELAY).effective_delay
    ours = simulate_hysteretic(design, cd.GroundMotion("El Centro", H, ground),
                               laws["bilinear"].elastic(1e6), law=law_for(design, tau),
                               substeps=round(design.dt / H), held_ground=True)
    linear = simulate_multirate(multirate_loop(design, H, DELAY), ground)
    outputs = response_outputs(design, linear)
    n = ours.time.size
    names = design.model.state_names
    for name in ("roof_displacement", "roof_velocity", "amd_stroke"):
        ref = outputs[name][::10][:n]
        got = (ours.state_history[:, names.index(name)] if name in names
               else np.ravel(ours.amd_stroke))
        assert _relative(got, ref) <= RTOL, name
