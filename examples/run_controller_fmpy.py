"""Run the controller FMU alone with fmpy: a velocity sine in, the force out.

    hpamd fmu build --out fmus
    python examples/run_controller_fmpy.py fmus/HPAMDController.fmu

``fmpy.simulate_fmu`` sets the inputs at each communication point and calls
``doStep``; the output printed at t is the command in effect at t: the
sample of the last multiple of Δt = 10 ms, applied one delay (here one
communication step of 1 ms) later, held.
"""

import sys

import numpy as np
from fmpy import simulate_fmu

fmu = sys.argv[1] if len(sys.argv) > 1 else "fmus/HPAMDController.fmu"
h = 0.001
t = np.arange(0.0, 0.1 + h / 2, h)
signal = np.zeros(t.size, dtype=[("time", float), ("roof_velocity", float),
                                 ("amd_velocity", float)])
signal["time"] = t
signal["roof_velocity"] = 0.05 * np.sin(2 * np.pi * 2.0 * t)  # m/s
result = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=signal,
                      start_values={"step": h, "delay": 0.001},
                      output=["actuator_force"])
for time, force in zip(result["time"][::5], result["actuator_force"][::5], strict=True):
    print(f"t = {time:6.3f} s   actuator_force = {force:10.2f} N")
