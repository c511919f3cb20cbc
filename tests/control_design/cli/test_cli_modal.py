"""The ``hpamd`` CLI of the core: modal, table2, bad input (in process, one end-to-end run)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import run_main

from control_design import HPAMDModel, closed_loop_modes, design_controller
from control_design.cli import main


def test_modal_json_matches_api(capsys):
    assert main(["modal", "--alpha", "4", "--mass", "400", "--r-paper", "6e-7",
                 "--evaluation", "foh", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    d = design_controller(HPAMDModel(alpha=4, mass=400), r_paper=6e-7)
    ref = closed_loop_modes(d, "foh")
    assert [m["frequency_hz"] for m in doc["modes"]] == pytest.approx(ref.frequencies_hz.tolist())
    assert [m["damping_ratio"] for m in doc["modes"]] == pytest.approx(ref.damping_ratios.tolist())
    # Damping is a ratio: the paper's 27.55 % must read 0.2755-ish, not 27.55.
    assert 0.2 < doc["modes"][0]["damping_ratio"] < 0.35
    assert doc["gain"] == pytest.approx(d.gain.ravel().tolist())
    assert doc["iterations"] == d.iterations
    assert doc["stable"] is True and doc["spectral_radius"] == pytest.approx(1.0)


def test_r_si_and_state_feedback(capsys):
    assert main(["modal", "--r", str(6e-7 / 9.80665), "--feedback", "state", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    d = design_controller(HPAMDModel(alpha=4), r_paper=6e-7, feedback="state")
    np.testing.assert_allclose(doc["gain"], d.gain.ravel(), rtol=1e-12)


@pytest.mark.slow
def test_console_entry_point_end_to_end():
    # The one spawned run: ``python -m control_design`` as a user runs it.
    out = subprocess.run([sys.executable, "-m", "control_design", "modal", "--alpha", "2",
                          "--r-paper", "1e-6", "--coupling", "momentum"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "frequency (Hz)" in out.stdout and "stable: yes" in out.stdout


def test_table2_text(capsys):
    code, out, _ = run_main(main, ["table2"], capsys)
    assert code == 0 and "27.55" in out


@pytest.mark.parametrize("args, needle", [
    (["modal", "--alpha", "-4"], "--alpha: must be positive"),
    (["modal", "--mass", "0"], "--mass: must be positive"),
    (["modal", "--r-paper", "-1"], "--r-paper: must be positive"),
    (["modal", "--r", "0"], "--r: must be positive"),
    (["modal", "--dt", "0"], "--dt: must be positive"),
    (["modal", "--lam", "0"], "--lam: must be positive"),
    (["modal", "--alpha", "nan"], "--alpha: must be a number, got 'nan'"),
    (["modal", "--alpha", "3"], "--r-paper or --r is required"),
    (["modal", "--evaluation", "bogus"], "invalid choice"),
    (["modal", "--alpha", "abc"], "--alpha: must be a number"),
    (["modal", "--alpha", "4", "--r-paper", "1e-12"], "did not converge"),
])
def test_bad_input_one_line_no_traceback(args, needle, capsys):
    code, _, err = run_main(main, args, capsys)
    assert code == 2
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
