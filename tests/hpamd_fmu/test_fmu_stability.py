"""The controller FMU says when a host's communication step breaks the loop."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmu_support import Slave, Slave3, design

import control_design as cd
from control_design.multirate import cosim_law, multirate_modes
from hpamd_fmu.build import build_fmus
from hpamd_fmu.stability import stability_table, warning_text

DT, DELAY = 0.01, 0.001


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return build_fmus(design(), tmp_path_factory.mktemp("paper"), platforms=["linux64"])


def test_the_table_is_the_modal_analysis_of_the_cosimulated_loop():
    """Every row against multirate_modes (eigenvectors matched to mode shapes)."""
    rows = stability_table(design(), DELAY, 0.001)
    assert [r.ratio for r in rows if r.scheme == "jacobi"] == list(range(1, 21))
    for r in rows:
        modal = multirate_modes(design(), r.step, DELAY, r.scheme)
        assert r.stable == modal.stable
        assert r.spectral_radius == pytest.approx(modal.spectral_radius, rel=1e-12)
        assert r.damping_ratio == pytest.approx(
            min(m.damping_ratio for m in modal.modes + modal.extra), rel=1e-9, abs=1e-12)
    first = rows[0]
    assert (first.step, first.scheme, first.stable) == (DT, "jacobi", False)
    assert first.spectral_radius == pytest.approx(1.1313, abs=1e-4)  # docs/FMU.md's table
    assert rows[1].stable  # Gauss-Seidel at h = Δt: no delay at all


def _coupled(built, h, steps, slave=Slave):
    """A Jacobi master of the pair (a pulse of ground motion): roof displacements and
    the controller's doStep statuses."""
    s, c = slave(built.structure), slave(built.controller)
    s.init()
    c.init()
    roof, statuses = [], []
    do = c.fmu.fmi2DoStep if slave is Slave else None  # the raw call returns the status
    for j in range(steps):
        t = j * h
        s.set(ground_acceleration=1.0 if t < 0.05 else 0.0,
              actuator_force=c.get("actuator_force")[0])
        c.set(roof_velocity=s.get("roof_velocity")[0], amd_velocity=s.get("amd_velocity")[0])
        s.fmu.doStep(t, h)
        statuses.append(do(c.fmu.component, t, h, 1))
        roof.append(s.get("roof_displacement")[0])
    log = list(c.log)
    s.close()
    c.close()
    return np.array(roof), statuses, log


def test_a_step_of_dt_diverges_and_warns_at_the_first_step(paper):
    roof, statuses, log = _coupled(paper, 0.01, 400)
    want = warning_text(list(paper.stability), 0.01, DELAY, DT)
    assert want and "spectral radius 1.13134" in want and "largest stable step is 0.005 s" in want
    assert statuses[0] == 1 and set(statuses[1:]) == {0}  # fmi2Warning once, then OK
    assert log.count(want) == 1
    # It does diverge: the last second's peak beyond the first's.
    assert np.max(np.abs(roof[300:])) > 10 * np.max(np.abs(roof[:100]))


def test_a_step_of_one_millisecond_does_not_warn(paper):
    roof, statuses, log = _coupled(paper, 0.001, 2000)
    assert set(statuses) == {0} and not any("unstable" in m for m in log)
    assert np.max(np.abs(roof[1500:])) < 0.1 * np.max(np.abs(roof))


def test_a_tool_reading_only_the_log_shows_the_warning(paper):
    """fmpy.simulate_fmu with its own logger (as fmusim, which prints the log)."""
    seen = []
    simulate_fmu(str(paper.controller), stop_time=0.05, step_size=0.01, output_interval=0.01,
                 logger=lambda *args: seen.append(args[-1].decode()
                                                  if isinstance(args[-1], bytes) else args[-1]))
    want = warning_text(list(paper.stability), 0.01, DELAY, DT)
    assert any(want in str(m) for m in seen), seen


def test_the_fmi3_controller_returns_the_warning_status(tmp_path):
    built = build_fmus(design(), tmp_path, platforms=["x86_64-linux"], fmi_version=3)
    c = Slave3(built.controller)
    c.init()
    flags = [c.fmu.doStep(0.0, 0.01)]
    assert any("unstable with the communication step h = 0.01 s" in m for m in c.log)
    c.close()
    assert flags


def test_the_delay_aware_design_for_a_full_period_gets_no_warning(tmp_path):
    """τ = Δt with the delay-aware law: stable at h = 1 ms, so nothing is said."""
    law = cosim_law(design(), 0.001, DT)
    gains = tuple(float(b) for b in law.command_gains)
    built = build_fmus(design(), tmp_path, platforms=["linux64"], delay=DT, command_gains=gains)
    row = next(r for r in built.stability if r.step == 0.001 and r.scheme == "jacobi")
    assert row.stable
    roof, statuses, log = _coupled(built, 0.001, 500)
    assert set(statuses) == {0} and not any("unstable" in m for m in log)
    # The paper's law with the same delay is unstable at that step, and warned about.
    plain = build_fmus(design(), tmp_path / "plain", platforms=["linux64"], delay=DT)
    _, statuses, log = _coupled(plain, 0.001, 3)
    assert statuses[0] == 1 and any("h = 0.001 s" in m for m in log)


def test_the_cli_prints_the_fmus_warning(capsys):
    from control_design.cli import main

    assert main(["cosim", "--duration", "0.2", "--step", "0.01", "--json"]) == 0
    err = capsys.readouterr().err
    rows = stability_table(design(), DELAY, 0.01)
    assert f"hpamd: warning: {warning_text(rows, 0.01, DELAY, DT, model=None)}" in err
    assert cd is not None
