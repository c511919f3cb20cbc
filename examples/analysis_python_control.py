"""An HP-AMD analysis with python-control and the toolbox's public API.

Design the paper's α = 4 controller, print its closed-loop modal table,
compute the frequency response of the roof acceleration with python-control,
and simulate the El Centro 1940 response against the uncontrolled frame.

Run:  ``python examples/analysis_python_control.py [--fast] [--out DIR]``

``--fast`` uses a coarse frequency grid (the test suite runs it so); ``--out``
saves a figure (matplotlib's Agg backend, no display needed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")  # a script: no display needed, before pyplot is imported

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import control_design as cd  # noqa: E402
from control_design.records import load_record  # noqa: E402
from control_design.response import response_metrics, simulate  # noqa: E402
from control_design.studies.frequency_response import closed_loop_frequency_system  # noqa: E402


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="coarse frequency grid")
    parser.add_argument("--out", type=Path, default=None, help="folder for the figure")
    args = parser.parse_args(argv)

    # 1. The model as a python-control system, and the paper's design.
    model = cd.HPAMDModel(alpha=4, mass=400)
    plant = model.plant()
    print(f"plant: {plant.nstates} states, inputs {plant.input_labels}")
    design = cd.design_controller(model, r_paper=6e-7, dt=0.01)
    print(f"gain on (roof velocity, AMD velocity): {design.gain.ravel()} N·s/m")

    # 2. Closed-loop modal table (Table II's quantities), zoh evaluation.
    modal = cd.closed_loop_modes(design, "zoh")
    print("\n mode  frequency (Hz)  damping (%)")
    for i, mode in enumerate(modal.modes, 1):
        print(f" {i:4d}  {mode.frequency_hz:14.2f}  {100 * mode.damping_ratio:11.2f}")
    # The same poles from python-control's own sampled plant and feedback.
    poles = control.poles(cd.closed_loop_statespace(design, "zoh"))
    print(f" spectral radius {np.max(np.abs(poles)):.4f} (python-control: sample_system + "
          "feedback)")

    # 3. Frequency response of the roof absolute acceleration to the ground
    #    acceleration, with and without control.
    f = np.linspace(0.1, 30, 60 if args.fast else 1500)
    closed = closed_loop_frequency_system(design, "zoh")
    bare = closed_loop_frequency_system(None, "zoh", model=model)
    mag_c = np.abs(control.frequency_response(closed, 2 * np.pi * f).complex[0, 0])
    mag_b = np.abs(control.frequency_response(bare, 2 * np.pi * f).complex[0, 0])
    print(f"\npeak |roof accel / ground accel|: uncontrolled {mag_b.max():.1f}, "
          f"controlled {mag_c.max():.1f}")

    # 4. The El Centro response and its metrics.
    record = load_record("elcentro")
    resp = simulate(design, record, "zoh")
    metrics = response_metrics(resp)
    c, r = metrics["controlled"], metrics["reduction"]
    print(f"\nEl Centro 1940 N-S ({resp.state_history.shape[0]} steps at {resp.dt:g} s):")
    print(f"  roof acceleration {c['roof_absolute_acceleration_peak_m_s2']:.2f} m/s² "
          f"(−{100 * r['roof_absolute_acceleration_peak_m_s2']:.0f} %), roof displacement "
          f"{100 * c['roof_displacement_peak_m']:.2f} cm "
          f"(−{100 * r['roof_displacement_peak_m']:.0f} %), "
          f"SRI −{100 * r['sri']:.0f} %")
    print(f"  peak force {c['actuator_force_peak_kgf']:.0f} kgf, AMD stroke "
          f"{100 * c['amd_stroke_peak_m']:.2f} cm, power {c['hydraulic_power_peak_w']:.0f} W")

    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7), layout="constrained")
        ax1.semilogy(f, mag_b, color="0.6", label="uncontrolled")
        ax1.semilogy(f, mag_c, label="α = 4, R = 6e-7")
        ax1.set_xlabel("frequency (Hz)")
        ax1.set_ylabel("|ẍ_5 + ẍ_g| / |ẍ_g| (–)")
        ax1.legend()
        ax1.grid(True, which="both", alpha=0.3)
        bare_resp = simulate(None, record, model=model)
        ax2.plot(bare_resp.time, bare_resp.roof_abs_accel, color="0.6", lw=0.8,
                 label="uncontrolled")
        ax2.plot(resp.time, resp.roof_abs_accel, lw=0.8, label="α = 4, R = 6e-7")
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("roof absolute acceleration (m/s²)")
        ax2.legend()
        ax2.grid(True, alpha=0.3)
        fig.savefig(args.out / "analysis_python_control.png", dpi=100)
        plt.close(fig)
        print(f"\nwrote {args.out / 'analysis_python_control.png'}")
    return metrics


if __name__ == "__main__":
    main()
