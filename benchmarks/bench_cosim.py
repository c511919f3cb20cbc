"""Cost per coupled step of each co-simulation host (``python benchmarks/bench_cosim.py``).

Three pairs of FMUs, built here:

* ``toy``: a one-state plant (inputs u, w; output y) and a proportional
  controller, the smallest pythonfmu pair: the hosts' own overhead;
* ``hpamd-python``: the HP-AMD structure and controller FMUs of ``hpamd fmu
  build --kind python`` (pythonfmu);
* ``hpamd-native``: the same pair as native C FMUs (``--kind native``).

Hosts, each timed over the same number of coupled steps (best of
``--repeat`` runs, wall clock):

* ``fmpy-plain``: a plain Python loop over fmpy's ``FMU2Slave`` wrappers
  (``setReal([...], [...])``, ``doStep``, ``getReal``);
* ``fmpy-master``: this project's master (:func:`hpamd_fmu.hosts.fmpy_master.jacobi_pair_loop`);
* ``container``: Renault's FMU container stepping both FMUs in C, driven by a
  loop that sets the external input and calls ``doStep`` (the cheapest way
  to drive it); ``container-simulate_fmu``: the same container run by
  ``fmpy.simulate_fmu`` (what ``hpamd cosim --host container`` does);
* ``libcosim``: libcosimpy stepping one step at a time with an override
  manipulator and a last-value observer (the ``--host libcosim`` loop);
* ``ecos``: Ecos (ecospy) from an SSP file, one ``step`` per step from
  Python with the outputs read by name (the ``--host ecos`` loop; HP-AMD
  pairs only);
* ``numpy``: the same loop without FMUs (toy: the two update equations in
  Python; hpamd: :func:`control_design.multirate.simulate_multirate`).

The ratio fmpy-master / container is printed for each pair, and the ratio
pythonfmu pair / native pair for each host (all measured in the same run).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import control_design as cd  # noqa: E402
from control_design.multirate import multirate_loop, simulate_multirate  # noqa: E402
from hpamd_fmu.build import build_fmus  # noqa: E402
from hpamd_fmu.hosts import host_unavailable  # noqa: E402
from hpamd_fmu.hosts._common import RECORDED_OUTPUTS  # noqa: E402
from hpamd_fmu.hosts.fmpy_master import Instance, PairWiring, jacobi_pair_loop  # noqa: E402

H = 0.001

_TOY_PLANT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class HPAMDBenchToyPlant(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.w = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("w", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = 0.99 * self.y + step_size * (self.u + self.w)
        return True
'''

_TOY_CONTROLLER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class HPAMDBenchToyController(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.u = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.input))
        self.register_variable(Real("u", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.u = -2.0 * self.y
        return True
'''


def build_toy(folder: Path) -> dict:
    from pythonfmu import FmuBuilder

    paths = {}
    saved = list(sys.path)
    for key, name, source in (("plant", "hpamd_bench_toy_plant", _TOY_PLANT),
                              ("controller", "hpamd_bench_toy_controller", _TOY_CONTROLLER)):
        script = folder / f"{name}.py"
        script.write_text(textwrap.dedent(source))
        paths[key] = FmuBuilder.build_FMU(script, dest=folder / f"{name}.fmu")
        sys.modules.pop(name, None)
    sys.path[:] = saved
    return {"plant": paths["plant"], "controller": paths["controller"],
            "plant_in": ["u", "w"], "plant_out": ["y"], "ctrl_in": ["y"], "ctrl_out": ["u"],
            "ground": "w", "ctrl_values": {}}


def build_hpamd(folder: Path, kind: str) -> dict:
    design = cd.design_controller(cd.HPAMDModel(4, 400), r_paper=6e-7, dt=0.01)
    built = build_fmus(design, folder, kind=kind, platforms=["linux64"])
    return {"plant": built.structure, "controller": built.controller,
            "plant_in": ["actuator_force", "ground_acceleration"],
            "plant_out": list(RECORDED_OUTPUTS), "ctrl_in": ["roof_velocity", "amd_velocity"],
            "ctrl_out": ["actuator_force"], "ground": "ground_acceleration",
            "ctrl_values": {"step": H}, "design": design,
            "force_limit": built.force_limit}


def _pair(spec):
    plant = Instance(spec["plant"], "plant", logging=False)
    ctrl = Instance(spec["controller"], "controller", logging=False)
    plant.initialize(0.0, {})
    ctrl.initialize(0.0, spec["ctrl_values"])
    return plant, ctrl


def time_fmpy_plain(spec, w) -> float:
    plant, ctrl = _pair(spec)
    try:
        p, c = plant.slave, ctrl.slave
        p_in, p_out = list(plant.vrs(spec["plant_in"])), list(plant.vrs(spec["plant_out"]))
        c_in, c_out = list(ctrl.vrs(spec["ctrl_in"])), list(ctrl.vrs(spec["ctrl_out"]))
        nci = len(c_in)
        u = [0.0]
        y = [0.0] * len(p_out)
        start = time.perf_counter()
        for j in range(w.size):
            p.setReal(p_in, u + [w[j]])
            c.setReal(c_in, y[:nci])
            p.doStep(j * H, H)
            c.doStep(j * H, H)
            y = p.getReal(p_out)
            u = c.getReal(c_out)
        return time.perf_counter() - start
    finally:
        ctrl.free()
        plant.free()


def time_fmpy_master(spec, w) -> float:
    plant, ctrl = _pair(spec)
    try:
        wiring = PairWiring(spec["plant_in"], spec["plant_out"], spec["ctrl_in"],
                            spec["ctrl_out"])
        _, _, wall = jacobi_pair_loop(plant, ctrl, wiring, w[:, None], H)
        return wall
    finally:
        ctrl.free()
        plant.free()


def _container(spec, folder: Path) -> Path:
    import shutil

    from fmu_manipulation_toolbox.assembly import AssemblyNode

    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    work = Path(tempfile.mkdtemp(dir=folder))
    p, c = work / "plant.fmu", work / "controller.fmu"
    shutil.copy(spec["plant"], p)
    shutil.copy(spec["controller"], c)
    node = AssemblyNode("loop.fmu", step_size=H, auto_link=False, auto_input=False,
                        auto_output=False)
    node.add_fmu("plant.fmu")
    node.add_fmu("controller.fmu")
    node.add_input(spec["ground"], "plant.fmu", spec["ground"])
    for name in spec["ctrl_in"]:
        node.add_link("plant.fmu", name, "controller.fmu", name)
    for name in spec["ctrl_out"]:
        node.add_link("controller.fmu", name, "plant.fmu", name)
    for name in spec["plant_out"]:
        node.add_output("plant.fmu", name, name)
    for name, value in spec["ctrl_values"].items():
        node.add_start_value("controller.fmu", name, repr(value))
    node.make_fmu(work)
    return work / "loop.fmu"


def time_container(spec, w, folder) -> float:
    inst = Instance(_container(spec, folder), "container", logging=False)
    try:
        inst.initialize(0.0, {})
        vr = inst.vrs([spec["ground"]])
        buf = np.ascontiguousarray(w)
        set_real, do_step, comp = inst.set_real, inst.do_step, inst.component
        pv, base = vr.ctypes.data, buf.ctypes.data
        start = time.perf_counter()
        for j in range(w.size):
            if set_real(comp, pv, 1, base + 8 * j) | do_step(comp, j * H, H, 1):
                raise RuntimeError("container step failed")
        return time.perf_counter() - start
    finally:
        inst.free()


def time_container_simulate(spec, w, folder) -> float:
    import fmpy

    fmu = _container(spec, folder)
    sig = np.zeros(w.size + 1, dtype=[("time", float), (spec["ground"], float)])
    sig["time"] = H * np.arange(w.size + 1)
    sig[spec["ground"]][:-1] = w
    start = time.perf_counter()
    fmpy.simulate_fmu(str(fmu), stop_time=w.size * H, output_interval=H, input=sig,
                      output=spec["plant_out"][:1], logger=lambda *a: None)
    return time.perf_counter() - start


def time_libcosim(spec, w) -> float:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=round(H * 1e9))
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=str(spec["plant"]), instance_name="p"))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(spec["controller"]), instance_name="c"))
    vr = {i: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for i in (p, c)}
    for name in spec["ctrl_in"]:
        ex.connect_real_variables(p, vr[p][name], c, vr[c][name])
    for name in spec["ctrl_out"]:
        ex.connect_real_variables(c, vr[c][name], p, vr[p][name])
    for name, value in spec["ctrl_values"].items():
        ex.real_initial_value(c, vr[c][name], value)
    man = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=man)
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    g, outs = [vr[p][spec["ground"]]], [vr[p][n] for n in spec["plant_out"]]
    start = time.perf_counter()
    for j in range(w.size):
        man.slave_real_values(p, g, [float(w[j])])
        ex.step()
        obs.last_real_values(p, outs)
    return time.perf_counter() - start


def time_ecos(spec, w) -> float | None:
    if "design" not in spec:
        return None
    from hpamd_fmu.hosts.ecos import run_ecos

    return run_ecos(spec["controller"], spec["plant"], w, H).info["wall_time_s"]


def time_numpy(spec, w) -> float:
    if "design" in spec:
        loop = multirate_loop(spec["design"], H, H, force_limit=spec["force_limit"])
        start = time.perf_counter()
        simulate_multirate(loop, w)
        return time.perf_counter() - start
    y = np.zeros(1)
    u = np.zeros(1)
    start = time.perf_counter()
    for j in range(w.size):
        y_new = 0.99 * y + H * (u + w[j])
        u = -2.0 * y
        y = y_new
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="coupled steps per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per host (best kept)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    w = rng.normal(size=args.steps)
    results = {}
    with tempfile.TemporaryDirectory(prefix="hpamd_bench_") as tmp:
        tmp = Path(tmp)
        (tmp / "toy").mkdir()
        pairs = {"toy": build_toy(tmp / "toy"),
                 "hpamd-python": build_hpamd(tmp / "hpamd-python", "python"),
                 "hpamd-native": build_hpamd(tmp / "hpamd-native", "native")}
        hosts = {"fmpy-plain": time_fmpy_plain, "fmpy-master": time_fmpy_master,
                 "container": lambda s, x: time_container(s, x, tmp),
                 "container-simulate_fmu": lambda s, x: time_container_simulate(s, x, tmp),
                 "libcosim": time_libcosim, "ecos": time_ecos, "numpy": time_numpy}
        skip = {"container": host_unavailable("container"),
                "container-simulate_fmu": host_unavailable("container"),
                "libcosim": host_unavailable("libcosim"), "ecos": host_unavailable("ecos")}
        for pair, spec in pairs.items():
            results[pair] = {}
            for host, fn in hosts.items():
                if skip.get(host):
                    results[pair][host] = None
                    continue
                n = args.steps if host not in ("libcosim", "ecos") else max(1, args.steps // 10)
                times = [fn(spec, w[:n]) for _ in range(args.repeat)]
                results[pair][host] = None if None in times else 1e6 * min(times) / n
            r = results[pair]
            if r.get("container"):
                r["ratio_master_to_container"] = r["fmpy-master"] / r["container"]
        py, nat = results["hpamd-python"], results["hpamd-native"]
        results["ratio_python_to_native"] = {
            host: py[host] / nat[host] for host in hosts
            if host != "numpy" and py.get(host) and nat.get(host)}
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(f"cost per coupled step (µs), h = {H:g} s, {args.steps} steps, best of {args.repeat}")
    names = ["fmpy-plain", "fmpy-master", "container", "container-simulate_fmu", "libcosim",
             "ecos", "numpy"]
    columns = [p for p in results if p in pairs]
    print(f"{'host':26s}" + "".join(f"{p:>14s}" for p in columns))
    for name in names:
        row = [results[p][name] for p in columns]
        print(f"{name:26s}" + "".join(f"{x:14.2f}" if x is not None else f"{'n/a':>14s}"
                                      for x in row))
    for p in columns:
        r = results[p]
        if r.get("ratio_master_to_container"):
            print(f"{p}: fmpy-master / container = {r['ratio_master_to_container']:.2f}")
    for host, ratio in results["ratio_python_to_native"].items():
        print(f"pythonfmu pair / native pair, {host}: {ratio:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
