"""Two kernels of ``hpamd reproduce``'s studies against their plain formulations, in one run.

    python benchmarks/bench_study_kernels.py [--repeat N]

* The robustness study's 1,049 perturbed frames: ``perturbed_model`` (the
  model on a congruent frame, not validated again, sharing M, B, E, B_c, E_c)
  against the validated construction ``model.replaced(structure=...)`` of the
  same matrices, with the state matrix A_c of each (both need it).
* The drift peaks of a chunk of the α study (32 El Centro responses, 12
  states): ``_drift_peaks`` (contiguous rows of the samples) against
  ``peak(np.diff(floors[..., ::-1], prepend=0), axis=-2)``.

Single-threaded BLAS, best of ``--repeat`` runs; the results of both sides
must be equal to the bit.  Ratios > 1: the fast path is faster.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from control_design.metrics import _drift_peaks, peak
from control_design.model import HPAMDModel
from control_design.perturb import perturbed_model, storey_scaling
from control_design.records import load_record, resample
from control_design.studies.robustness import _perturbation_groups


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, metavar="N",
                        help="runs of each side, best kept (default 5)")
    args = parser.parse_args(argv)
    threadpool_limits(1)
    model = HPAMDModel()
    perts = [p for group in _perturbation_groups(0.2).values() for p in group]

    def validated():
        out = []
        for p in perts:
            eps_k, eps_c = p.for_storeys(model.n_floors)
            m = model if p.is_nominal else model.replaced(structure=(
                model.Ms, storey_scaling(model.Cs, eps_c), storey_scaling(model.Ks, eps_k)))
            out.append(m.Ac)
        return out

    def congruent():
        return [perturbed_model(model, p).Ac for p in perts]

    t_plain, a = _best(validated, args.repeat)
    t_fast, b = _best(congruent, args.repeat)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    print(f"{len(perts)} perturbed frames: validated {t_plain:.3f} s, congruent "
          f"{t_fast:.3f} s, ratio {t_plain / t_fast:.2f}")

    T = resample(load_record(), 0.01).accel.size
    states = np.random.default_rng(0).normal(size=(32, T, 12))
    floors = states[:, :, 1:6]
    t_plain, a = _best(lambda: peak(np.diff(floors[:, :, ::-1], axis=2, prepend=0.0),
                                    axis=-2), args.repeat)
    t_fast, b = _best(lambda: _drift_peaks(floors), args.repeat)
    assert np.array_equal(a, b)
    print(f"drift peaks of 32 x {T} samples: np.diff {1e3 * t_plain:.2f} ms, contiguous "
          f"rows {1e3 * t_fast:.2f} ms, ratio {t_plain / t_fast:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
