"""The root locus of the delayed loops: step control by the followed poles vs every pair.

    python benchmarks/bench_root_locus.py

``track_structural_poles`` takes each followed (structural) pole to its
nearest new pole and halves a step while, of a followed pole's new place and
another pole, either moved more than a third of the distance between the two.
The obvious alternative pairs all poles by an optimal assignment and bounds
the step by the largest move of any pole against the distance between *any*
two poles, which shrinks it wherever two other poles meet or one moves fast
anywhere.  Both run in this script on the delayed loops of the Table II
readings (Δt 10 ms, the four readings of B1, delays 0.1-0.5 Δt, the paper's
three designs), with the eigenvalue problems counted; the modes they pick
must be the same.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linear_sum_assignment
from threadpoolctl import threadpool_limits

from control_design.constants import PAPER_CASES
from control_design.laws import paper_law
from control_design.loops import delayed_loop
from control_design.model import HPAMDModel
from control_design.modes import (
    classify_poles,
    rigid_body_poles,
    structural_dofs,
    structural_shares,
    track_structural_poles,
)
from control_design.studies.table2_readings import B1_READINGS, design_with_b1


def every_pair_locus(path, final_poles, masses, structural, n_modes, max_halvings=12):
    """The continuation whose steps every pair of poles bounds (one eigvals call per κ)."""
    poles0, vec0 = np.linalg.eig(path(0.0))
    share0 = structural_shares(vec0, np.asarray(masses, float), structural)
    upper0, _ = classify_poles(poles0, np.zeros(len(poles0), bool))
    labels = np.full(len(poles0), -1)
    for k, i in enumerate(sorted(upper0, key=lambda i: -share0[i])[:n_modes]):
        labels[i] = k
        labels[int(np.argmin(np.abs(poles0 - np.conj(poles0[i]))))] = k
    current, kappa, step, known = poles0, 0.0, 1.0 / 32, {1.0: final_poles}
    while kappa < 1.0:
        target = min(1.0, kappa + step)
        if target not in known:
            known[target] = np.linalg.eigvals(path(target))
        new = known[target]
        cost = np.abs(current[:, None] - new[None, :])
        rows, cols = linear_sum_assignment(cost)
        gaps = np.abs(new[:, None] - new[None, :])
        gaps = gaps[gaps > 1e-9]
        if gaps.size and cost[rows, cols].max() > gaps.min() / 3 \
                and step > 2.0 ** -max_halvings:
            step /= 2
            continue
        new_labels = np.full(len(new), -1)
        new_labels[cols] = labels[rows]
        labels, current, kappa = new_labels, new, target
        step = min(2 * step, 1.0 / 8)
    return [i for i in range(len(final_poles)) if labels[i] >= 0 and final_poles[i].imag > 0]


def cases(dt: float = 0.01):
    for b1 in B1_READINGS:
        for alpha, r in PAPER_CASES.items():
            design = design_with_b1(HPAMDModel(alpha=alpha), r, dt, b1)
            for fraction in (0.1, 0.2, 0.3, 0.4, 0.5):
                loop = delayed_loop(design.model, dt, paper_law(design, fraction * dt))
                final = np.linalg.eig(loop.A)[0]
                upper, _ = classify_poles(final, rigid_body_poles(final, dt))
                if len(upper) > design.model.n_floors:  # the locus is needed
                    model = design.model

                    def path(kappa, loop=loop):
                        return loop.Phi + loop.Gamma @ (kappa * loop.K)

                    yield (path, final, np.diag(model.M), structural_dofs(model),
                           model.n_floors)


def main() -> None:
    with threadpool_limits(1):
        args = list(cases())
        counted = {"followed poles": 0, "every pair": 0}
        eigvals = np.linalg.eigvals

        def counting(a):
            counted[side] += 1 if np.ndim(a) == 2 else len(a)
            return eigvals(a)

        best, picks = {}, {}
        for _ in range(3):
            for side, fn in (("followed poles", track_structural_poles),
                             ("every pair", every_pair_locus)):
                np.linalg.eigvals = counting
                counted[side] = 0
                start = time.perf_counter()
                picks[side] = [fn(*a) for a in args]
                took = time.perf_counter() - start
                np.linalg.eigvals = eigvals
                best[side] = min(best.get(side, took), took)
        same = picks["followed poles"] == picks["every pair"]
        print(f"{len(args)} delayed loops whose modes need the locus; the same modes: {same}")
        for side in best:
            print(f"  {side}: {1e3 * best[side] / len(args):.2f} ms a locus (best of 3), "
                  f"{counted[side] / len(args):.0f} eigenvalue problems a locus")
        print(f"  ratio every pair / followed poles: time "
              f"x{best['every pair'] / best['followed poles']:.1f}, eigenvalue problems "
              f"x{counted['every pair'] / counted['followed poles']:.1f}")
        if not same:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
