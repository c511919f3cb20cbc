"""Parameter studies: batched results against one case at a time, schedulers, resume.

Every comparison is with an independent value: the response engine's
``simulate`` + ``peak_metrics`` one case at a time (no delay), a plain step
loop written here (with delay), or another run of the same study.
"""

import math

import numpy as np
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
import scipy.integrate

from control_design import HPAMDModel, design_controller
from control_design.discretize import foh_matrices, zoh_matrices
from control_design.metrics import peak_metrics
from control_design.response import response_metrics, simulate
from control_design.sweep.run import run_study
from control_design.sweep.spec import Study

#: Relative agreement of the batched engine with one case at a time
#: (round-off of differently ordered sums over ~3,000 steps).
RTOL = 1e-12

SMALL = {
    "study": {"name": "small", "dt": 0.01, "chunk_cases": 8},
    "grid": {"r_paper": [1e-5, 3e-6], "alpha": [1, 4], "delay": [0.0, 0.01]},
    "records": [
        {"kind": "elcentro"},
        {"kind": "elcentro", "pga": 0.2},
        {"kind": "kanai-tajimi", "count": 3, "seed": 11, "s0": 0.004, "duration": 12.0,
         "envelope": {"kind": "amin-ang", "rise": 1.0, "plateau_end": 6.0, "decay": 0.5}},
    ],
}
METRICS = ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri",
           "amd_stroke_peak_m", "actuator_stroke_peak_m", "actuator_force_peak_n",
           "actuator_force_peak_kgf", "hydraulic_power_peak_w")
DRIFTS = tuple(f"drift_{i}_peak_m" for i in range(1, 6))


def small_study(**study_keys) -> Study:
    doc = {k: (dict(v) if isinstance(v, dict) else list(v)) for k, v in SMALL.items()}
    doc["study"] = doc["study"] | study_keys
    return Study.from_dict(doc)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    return run_study(small_study(), out, progress=False)


def _rows(table):
    return table.to_pylist()


def _step_loop_metrics(design, accel, delay_steps):
    """Independent delayed sampled-data loop: a plain Python step loop.

    The command c_k = G D z_k is applied over [t_{k+d}, t_{k+d+1}) (zero-order
    hold); the ground acceleration is a piecewise-linear record (first-order
    hold).  Metrics by their definitions (docs/RESPONSE.md).
    """
    model, dt = design.model, design.dt
    Ad, Bd = zoh_matrices(model.Ac, model.Bc, dt)
    f = foh_matrices(model.Ac, dt)
    g1, g0 = (f.Phi @ model.Ec)[:, 0], ((f.P1 - f.Phi) @ model.Ec)[:, 0]
    K = (design.gain @ design.D)[0]
    T = accel.size
    z = np.zeros((T, 12))
    c = np.zeros(T)
    u = np.zeros(T)  # force acting at t_k
    for k in range(T):
        if k:
            z[k] = Ad @ z[k - 1] + Bd[:, 0] * u[k - 1] + g1 * accel[k] + g0 * accel[k - 1]
        c[k] = K @ z[k]
        u[k] = c[k - delay_steps] if k >= delay_steps else 0.0
    cy, dy = model.output_matrices()
    row = model.output_names.index(model.roof_acceleration_name)
    acc = z @ cy[row] + dy[row, 0] * u + dy[row, 1] * accel
    xs, vs = z[:, 1:6], z[:, 7:12]
    energy = 0.5 * (np.einsum("ti,ij,tj->t", xs, model.Ks, xs)
                    + np.einsum("ti,ij,tj->t", vs, model.Ms, vs))
    stroke = z[:, 0] - z[:, 1]
    x15 = xs[:, ::-1]
    drifts = np.diff(x15, axis=1, prepend=0.0)
    out = {
        "roof_absolute_acceleration_peak_m_s2": np.max(np.abs(acc)),
        "roof_displacement_peak_m": np.max(np.abs(z[:, 1])),
        "sri": scipy.integrate.trapezoid(energy, dx=dt),
        "amd_stroke_peak_m": np.max(np.abs(stroke)),
        "actuator_stroke_peak_m": np.max(np.abs(stroke)) / model.alpha,
        "actuator_force_peak_n": np.max(np.abs(u)),
        "actuator_force_peak_kgf": np.max(np.abs(u)) / 9.80665,
        "hydraulic_power_peak_w": np.max(np.abs(u * (z[:, 6] - z[:, 7]) / model.alpha)),
    }
    out.update({k: np.max(np.abs(drifts[:, i])) for i, k in enumerate(DRIFTS)})
    return out


def _close(a, b, rtol=RTOL):
    return abs(a - b) <= rtol * abs(b)


def test_table_shape_and_columns(local_run):
    t = local_run.table
    assert t.num_rows == 8 * 5 == local_run.n_cases
    for col in ("r_paper", "r_si", "alpha", "mass_kg", "delay_s", "coupling", "law",
                "record_name", "record_id", "spectral_radius", "stable", *METRICS, *DRIFTS,
                "uncontrolled_sri", "reduction_sri",
                "reduction_roof_absolute_acceleration_peak_m_s2"):
        assert col in t.column_names, col
    # Parquet and CSV hold the same table; the summary plot was written.
    from_parquet = pq.read_table(local_run.files["parquet"])
    assert from_parquet.equals(t)
    csv = pcsv.read_csv(local_run.files["csv"])
    np.testing.assert_array_equal(csv.column("sri").to_numpy(zero_copy_only=False),
                                  t.column("sri").to_numpy(zero_copy_only=False))
    assert local_run.files["summary"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_batched_equals_the_response_engine_one_case_at_a_time(local_run):
    study = small_study()
    records = {r.record_id: r.motion for r in study.load_records()}
    checked = 0
    for row in _rows(local_run.table):
        if row["delay_s"] != 0.0:
            continue
        design = design_controller(HPAMDModel(alpha=row["alpha"], mass=row["mass_kg"]),
                                   r_paper=row["r_paper"])
        resp = simulate(design, records[row["record_id"]], "zoh")
        ref = response_metrics(resp)
        for key in METRICS:
            assert _close(row[key], ref["controlled"][key]), (key, row[key])
        for i, key in enumerate(DRIFTS):
            assert _close(row[key], ref["controlled"]["drift_peaks_m"][i])
        for key in ("roof_absolute_acceleration_peak_m_s2", "roof_displacement_peak_m", "sri"):
            assert _close(row[f"uncontrolled_{key}"], ref["uncontrolled"][key])
            # Reductions are 1 - c/u: compare their absolute difference.
            assert abs(row[f"reduction_{key}"] - ref["reduction"][key]) <= 1e-12
        checked += 1
    assert checked == 4 * 5


def test_delayed_cases_equal_a_plain_step_loop(local_run):
    study = small_study()
    records = {r.record_id: r.motion for r in study.load_records()}
    checked = 0
    for row in _rows(local_run.table):
        if row["delay_s"] == 0.0:
            continue
        design = design_controller(HPAMDModel(alpha=row["alpha"], mass=row["mass_kg"]),
                                   r_paper=row["r_paper"])
        ref = _step_loop_metrics(design, records[row["record_id"]].accel, 1)
        if not row["stable"]:
            assert all(math.isnan(row[k]) for k in METRICS)
            continue
        for key in (*METRICS, *DRIFTS):
            assert _close(row[key], ref[key]), (key, row[key], ref[key])
        checked += 1
    assert checked == 4 * 5


def test_uncontrolled_baseline_equals_peak_metrics(local_run):
    # The bare frame under each record, independent of the design's α and m_a.
    study = small_study()
    by_id = {r.record_id: r.motion for r in study.load_records()}
    for row in _rows(local_run.table)[:5]:
        ref = peak_metrics(simulate(None, by_id[row["record_id"]], "zoh",
                                    model=HPAMDModel(alpha=1.0, mass=100.0)))
        assert _close(row["uncontrolled_sri"], ref["sri"])


def test_unstable_points_are_flagged_and_nan(tmp_path):
    # α = 1 with R = 6e-7 at Δt = 0.01 s is unstable (spectral radius 1.94),
    # and so is α = 4, R = 6e-7 with one sample of delay (1.13).
    doc = {"grid": {"r_paper": [6e-7], "alpha": [1, 4], "delay": [0.0, 0.01]},
           "records": [{"kind": "elcentro"}]}
    res = run_study(Study.from_dict(doc), tmp_path, progress=False, plot=False)
    rows = {(r["alpha"], r["delay_s"]): r for r in _rows(res.table)}
    record = Study.from_dict(doc).load_records()[0].motion
    for (alpha, delay), row in rows.items():
        assert row["stable"] == (row["spectral_radius"] <= 1 + 1e-6)
        if delay == 0.0:  # the response engine's own verdict
            d = design_controller(HPAMDModel(alpha=alpha), r_paper=6e-7)
            if row["stable"]:
                assert simulate(d, record).extra["stable"]
            else:
                with pytest.raises(ValueError, match="unstable"):
                    simulate(d, record)
        if not row["stable"]:
            assert math.isnan(row["sri"]) and math.isnan(row["reduction_sri"])
        else:
            assert row["sri"] > 0
    assert [rows[k]["stable"] for k in sorted(rows)] == [False, False, True, False]
    assert res.n_computed == 1 + 1  # the stable case and the record's baseline


def _metric_arrays(table):
    return {c: table.column(c).to_numpy(zero_copy_only=False) for c in table.column_names}


def _assert_tables_identical(a, b):
    assert a.column_names == b.column_names
    ca, cb = _metric_arrays(a), _metric_arrays(b)
    for c in a.column_names:
        if ca[c].dtype.kind == "f":
            # Bit for bit: the same function of the same inputs, whatever the
            # worker or chunk (NaN where unstable on both sides).
            np.testing.assert_array_equal(ca[c], cb[c], err_msg=c)
        else:
            assert list(ca[c]) == list(cb[c]), c


@pytest.mark.slow
def test_processes_and_cluster_address_give_identical_results(local_run, tmp_path):
    from distributed import LocalCluster

    procs = run_study(small_study(), tmp_path / "procs", scheduler="processes", workers=2,
                      progress=False, plot=False)
    _assert_tables_identical(local_run.table, procs.table)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        remote = run_study(small_study(), tmp_path / "remote",
                           scheduler=cluster.scheduler_address, progress=False, plot=False)
    _assert_tables_identical(local_run.table, remote.table)


def test_resume_after_an_interruption(local_run, tmp_path):
    out = tmp_path / "resumed"

    def interrupt(written):
        if written == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(small_study(), out, progress=False, on_chunk=interrupt)
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert len(chunks) == 2
    assert not (out / "results.parquet").exists()  # nothing half-written
    kept = sum(pq.read_metadata(f).num_rows for f in chunks)
    res = run_study(small_study(), out, progress=False)
    assert res.n_reused == kept
    assert res.n_reused + res.n_computed == local_run.n_reused + local_run.n_computed
    _assert_tables_identical(local_run.table, res.table)
    # Another chunking reuses the same cases (keys are per case).
    again = run_study(small_study(chunk_cases=3), out, progress=False, plot=False)
    assert again.n_computed == 0
    _assert_tables_identical(local_run.table, again.table)


def test_synthetic_records_are_reproducible():
    a = small_study().load_records()
    b = small_study().load_records()
    assert [r.record_id for r in a] == [r.record_id for r in b]
    assert len({r.record_id for r in a}) == 5


@pytest.mark.parametrize("delay, law", [(0.013, "paper"), (0.013, "delay-aware"),
                                        (0.01, "delay-aware")])
def test_fractional_delay_and_delay_aware_law_equal_the_core_loop(tmp_path, delay, law):
    # Independent path: the core's delayed_loop simulated by the response
    # engine's own lifted_recursion (one record), metrics from its states.
    from control_design.laws import delay_aware_law, paper_law
    from control_design.lifted import lifted_recursion
    from control_design.loops import delayed_loop

    doc = {"study": {"dt": 0.005}, "grid": {"r_paper": [1e-6], "alpha": [4],
                                             "delay": [delay], "law": [law]},
           "records": [{"kind": "kanai-tajimi", "count": 2, "seed": 5, "s0": 0.004,
                        "duration": 8.0}]}
    study = Study.from_dict(doc)
    res = run_study(study, tmp_path, progress=False, plot=False)
    design = design_controller(HPAMDModel(alpha=4), r_paper=1e-6, dt=0.005)
    make = paper_law if law == "paper" else delay_aware_law
    loop = delayed_loop(design.model, 0.005, make(design, delay))
    model = design.model
    cy, dy = model.output_matrices()
    row_acc = model.output_names.index(model.roof_acceleration_name)
    for row, rec in zip(_rows(res.table), study.load_records(), strict=True):
        assert row["stable"]
        w = rec.motion.accel
        s = lifted_recursion(loop.A, loop.F1[:, 0], loop.F0[:, 0], w)
        z, u = s[:, :12], s[:, -1]  # the force acting at t_k: the oldest command
        acc = z @ cy[row_acc] + dy[row_acc, 0] * u + dy[row_acc, 1] * w
        xs, vs = z[:, 1:6], z[:, 7:12]
        energy = 0.5 * (np.einsum("ti,ij,tj->t", xs, model.Ks, xs)
                        + np.einsum("ti,ij,tj->t", vs, model.Ms, vs))
        ref = {"roof_absolute_acceleration_peak_m_s2": np.max(np.abs(acc)),
               "sri": scipy.integrate.trapezoid(energy, dx=0.005),
               "actuator_force_peak_n": np.max(np.abs(u)),
               "hydraulic_power_peak_w": np.max(np.abs(u * (z[:, 6] - z[:, 7]))) / 4}
        for key, value in ref.items():
            assert _close(row[key], value), (key, row[key], value)


def test_read_results_returns_the_written_table(local_run):
    # Independent reader: the CSV file written beside the Parquet one, parsed
    # with the standard library.
    import csv

    from control_design.sweep import read_results

    table = read_results(local_run.out)
    with open(local_run.files["csv"], newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert table.num_rows == len(rows) == local_run.n_cases
    assert table.column_names == list(rows[0])
    for key in ("roof_absolute_acceleration_peak_m_s2", "sri", "reduction_sri"):
        np.testing.assert_allclose(table.column(key).to_numpy(zero_copy_only=False),
                                   [float(r[key]) for r in rows], rtol=1e-12)
