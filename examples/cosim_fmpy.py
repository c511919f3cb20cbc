"""Co-simulate the controller and structure FMUs with fmpy under El Centro.

    hpamd fmu build --out fmus
    python examples/cosim_fmpy.py fmus

The project's fixed-step Jacobi master (on fmpy's ``FMU2Slave``) steps both
FMUs with h = 1 ms and feeds the ground acceleration; the result is compared
with the same sampled-data loop computed by ``control_design.multirate``.
The same run from the command line: ``hpamd cosim --fmus fmus``.
"""

import sys
from pathlib import Path

import control_design as cd
from control_design.metrics import history_peaks as peak_metrics
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from control_design.records import load_record, resample
from hpamd_fmu.hosts.fmpy_master import FMPyMaster

folder = Path(sys.argv[1] if len(sys.argv) > 1 else "fmus")
h, delay = 0.001, 0.001
ground = resample(load_record("elcentro"), h).accel[:-1]   # w_j held over [t_j, t_j + h)

master = FMPyMaster(folder / "HPAMDController.fmu", folder / "HPAMDStructure.fmu",
                    controller_values={"delay": delay})
result = master.run(ground, h)

# The same loop without FMUs (the FMUs were built for this design).
design = cd.design_controller(cd.HPAMDModel(4, 400), r_paper=6e-7, dt=0.01)
loop = multirate_loop(design, h, delay, force_limit=cd.kgf_to_newton(1500))
ref = simulate_multirate(loop, ground)
out = response_outputs(design, ref)
model = peak_metrics(out["roof_displacement"], out["roof_absolute_acceleration"],
                     out["amd_stroke"], ref.force)
print(f"{result.info['steps']} coupled steps, {result.info['us_per_step']:.1f} µs each")
for key, value in result.metrics.items():
    print(f"{key:26s} {value:12.6g}   model {model[key]:12.6g}")
