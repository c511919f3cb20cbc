"""Gain design and modal analysis timings (run on demand: ``make bench``).

Compares, in the same run:

* ``design_controller`` computed anew (its kept designs cleared) and kept, and the
  reduced eq. (18) iteration against the same iteration with the
  literal eq. (18) (explicit 12 x 12 inverses), the obvious alternative;
* ``closed_loop_modes`` against python-control: ``control.feedback`` on the
  sampled plant followed by ``control.damp``.

Goal: gain design ≤ 1 ms median on the 2-core machine.
"""

from __future__ import annotations

import json
import sys
import time

import control
import numpy as np

from control_design import (
    PAPER_CASES,
    HPAMDModel,
    closed_loop_modes,
    design_controller,
    instantaneous_optimal_gain,
)
from control_design.gain import _DESIGNS, eq18_update
from control_design.kept import _KEPT
from control_design.loops import _feedback_closed_loop


def median_time(fn, repeat: int = 200) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def literal_iteration(B1, Q, R, D, lam=1.0, tol=1e-10):
    G = np.zeros((1, D.shape[0]))
    for it in range(1, 10_000):
        Gn = (G + lam * eq18_update(G, B1, Q, R, D)) / (1 + lam)
        if np.max(np.abs(Gn - G)) <= tol * np.max(np.abs(Gn)):
            return Gn, it
        G = Gn
    raise RuntimeError("no convergence")


def _design_anew(model, r_paper):
    # The design computed, not taken from the kept designs and discretisations.
    _DESIGNS.clear()
    _KEPT.clear()
    return design_controller(model, r_paper=r_paper)


def bench_case(alpha: int, r_paper: float) -> dict:
    model = HPAMDModel(alpha=alpha)
    d = design_controller(model, r_paper=r_paper)
    R = np.array([[d.r]])
    row = {"iterations": d.iterations}
    row["design_ms"] = 1e3 * median_time(lambda: _design_anew(model, r_paper))
    # design_controller keeps its designs: asked again, it returns a copy.
    row["kept_design_ms"] = 1e3 * median_time(lambda: design_controller(model, r_paper=r_paper))
    row["iteration_only_ms"] = 1e3 * median_time(
        lambda: instantaneous_optimal_gain(d.B1, model.Q, R, d.D))
    row["iteration_lam10_ms"] = 1e3 * median_time(
        lambda: instantaneous_optimal_gain(d.B1, model.Q, R, d.D, lam=10.0))
    row["literal_eq18_ms"] = 1e3 * median_time(
        lambda: literal_iteration(d.B1, model.Q, R, d.D), repeat=50)
    row["speedup_vs_literal"] = row["literal_eq18_ms"] / row["iteration_only_ms"]
    row["modal_ms"] = 1e3 * median_time(lambda: closed_loop_modes(d, "zoh"))
    row["python_control_damp_ms"] = 1e3 * median_time(
        lambda: control.damp(_feedback_closed_loop(d, "zoh"), doprint=False))
    row["modal_ratio_vs_python_control"] = row["python_control_damp_ms"] / row["modal_ms"]
    return row


def main() -> dict:
    return {f"alpha={a}": bench_case(a, r) for a, r in PAPER_CASES.items()}


if __name__ == "__main__":
    np.seterr(invalid="ignore")  # control.damp divides by |s| = 0 (rigid body)
    res = main()
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        for case, row in res.items():
            print(f"{case}: design {row['design_ms']:.3f} ms median "
                  f"(kept: {row['kept_design_ms']:.3f} ms) "
                  f"(iteration {row['iteration_only_ms']:.3f} ms, {row['iterations']} it; "
                  f"λ=10 {row['iteration_lam10_ms']:.3f} ms); literal eq. (18) "
                  f"{row['literal_eq18_ms']:.3f} ms -> x{row['speedup_vs_literal']:.1f}; "
                  f"modal {row['modal_ms']:.3f} ms vs python-control feedback+damp "
                  f"{row['python_control_damp_ms']:.3f} ms -> "
                  f"x{row['modal_ratio_vs_python_control']:.1f}")
