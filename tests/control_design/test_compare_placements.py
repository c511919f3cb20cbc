"""examples/compare_placements.py: AMD on the roof or lower, checked against second methods."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg

from control_design.building_file import load_building
from control_design.gain import design_controller
from control_design.metrics import METRIC_KEYS
from control_design.model import HPAMDModel
from control_design.records import load_record

#: The key of the roof displacement peak, whatever its spelling.
ROOF_DISPLACEMENT_PEAK = METRIC_KEYS[1]
REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "examples" / "compare_placements.py"


@pytest.fixture(scope="module")
def rows():
    spec = importlib.util.spec_from_file_location("compare_placements", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main(["--json"]), module


def first_mode(model, design, dt):
    """(Hz, ζ) of the lowest structural pole of u_k = G D z_k held (zoh), by hand."""
    n, p = model.Ac.shape[0], design.gain.shape[0]
    aug = np.zeros((n + p, n + p))
    aug[:n, :n], aug[:n, n:] = model.Ac, model.Bc[:, :p]
    big = scipy.linalg.expm(aug * dt)
    z = np.linalg.eigvals(big[:n, :n] + big[:n, n:] @ design.gain
                          @ model.selection_matrix(design.outputs))
    s = np.log(z.astype(complex)) / dt
    s = s[(s.imag > 0) & (np.abs(s) < np.pi / dt)]
    s = s[np.argmin(np.abs(s))]
    return abs(s) / (2 * np.pi), -s.real / abs(s)


def test_rows_cover_both_buildings_and_placements(rows):
    table, _ = rows
    assert [(r["n_floors"], r["amd_floor"]) for r in table] == [(3, 1), (3, 2), (20, 1), (20, 6)]
    # AMD floor f (1 = roof, counting down) senses floor n + 1 - f (the paper's numbering).
    assert [r["outputs"][0] for r in table] == ["roof_velocity", "floor_2_velocity",
                                                "roof_velocity", "floor_15_velocity"]
    assert all(r["stable"] for r in table)


def test_first_mode_damping_against_a_hand_made_sampled_loop(rows):
    table, module = rows
    for r in table:
        name = {3: "three_storey.toml", 20: "twenty_storey.toml"}[r["n_floors"]]
        model = HPAMDModel(building=load_building(REPO / "examples" / "buildings" / name),
                           floor=r["amd_floor"])
        design = design_controller(model, r=r["r_si"], dt=module.DT)
        hz, zeta = first_mode(model, design, module.DT)
        assert r["first_mode_hz"] == pytest.approx(hz, rel=1e-9)
        assert r["first_mode_damping"] == pytest.approx(zeta, rel=1e-9)


def test_uncontrolled_roof_peak_against_python_control(rows):
    # The bare building as a python-control system under the record interpolated
    # linearly (forced_response's own assumption) on the controller's grid.
    table, module = rows
    record = load_record("elcentro")
    t = np.arange(0.0, record.duration + 1e-9, module.DT)
    w = np.interp(t, np.arange(record.n_samples) * record.dt, record.accel)
    for r in table[::2]:
        name = {3: "three_storey.toml", 20: "twenty_storey.toml"}[r["n_floors"]]
        M, C, K = load_building(REPO / "examples" / "buildings" / name).matrices()
        n = M.shape[0]
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
        roof = control.forced_response(control.ss(A, B, np.eye(2 * n)[:1], 0), t, w).outputs
        assert r["uncontrolled"][ROOF_DISPLACEMENT_PEAK] == \
            pytest.approx(np.max(np.abs(roof)), rel=1e-9)
        # The file's 2 % first-mode damping, uncontrolled, from the same system's poles.
        poles = control.poles(control.ss(A, B, np.eye(2 * n)[:1], 0))
        lowest = poles[np.argmin(np.abs(poles))]
        assert -lowest.real / abs(lowest) == pytest.approx(0.02, rel=1e-9)
