"""A catalogue of bad and oversized input: every one refused cleanly.

Each command-line case runs ``hpamd`` in-process and asserts exit status 2,
exactly one line ``hpamd: error: ...`` (the last line of stderr, no
traceback, no Python warning) and that the line names the cause: the
option or study key, the value, and the file and line where there is one.
Each API case asserts the exception type and the same naming.

Work limits are checked before the work starts: the refusals of oversized
input run under :mod:`tracemalloc` and must not allocate more than a few
megabytes (the work they refuse would take gigabytes), and the work itself
(the gain design of a command, the grid's points, the synthetic motions,
the parser of a file refused for its nesting) is replaced by a function
that fails the test if it is called.  How long the refusals take is measured
by ``tools/stress_refusals.py``, not here.
"""

from __future__ import annotations

import json
import math
import tomllib
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import yaml  # PyYAML comes with Dask (the study extra)

import control_design as cd
import control_design.gain as gain_module
from control_design.cli import main
from control_design.records import read_at2, read_two_column
from control_design.sweep import Study
from control_design.synthetic import Envelope, KanaiTajimi

#: Peak traced allocation allowed for a refusal of oversized work (bytes).
#: The refused work needs at least 100x more (stated with each case).
REFUSAL_PEAK_BYTES = 64 * 2 ** 20

GOOD_STUDY = """\
[study]
name = "catalogue"

[grid]
r_paper = [1e-6]
alpha = [4]

[[records]]
kind = "elcentro"
"""

AT2_HEAD = "PEER NGA\nevent, station\nACCELERATION TIME SERIES IN UNITS OF G\n"

#: Record files (name -> text) and the fragment the reader's message must hold.
RECORD_FILES = {
    "empty.csv": ("", ["empty.csv", "no data"]),
    "header_only.csv": ("time_s,accel_g\n", ["header_only.csv", "no data"]),
    "one_row.csv": ("time_s,accel_g\n0,0.1\n", ["one_row.csv", "no data"]),
    "three_cols.csv": ("time_s,accel_g\n0,0.1,3\n0.02,0.2,4\n",
                       ["three_cols.csv", "line 2", "2 columns"]),
    "word.csv": ("time_s,accel_g\n0,0.1\n0.02,abc\n", ["word.csv", "line 3", "abc"]),
    "nan.csv": ("time_s,accel_g\n0,0.1\n0.02,nan\n", ["nan.csv", "line 3", "not finite"]),
    "inf.csv": ("time_s,accel_g\n0,0.1\n0.02,inf\n", ["inf.csv", "line 3", "not finite"]),
    "minus_inf.csv": ("time_s,accel_g\n0,-inf\n0.02,0.1\n",
                      ["minus_inf.csv", "line 2", "not finite"]),
    "overflow_value.csv": ("time_s,accel_g\n0,0.1\n0.02,1e309\n",
                           ["overflow_value.csv", "line 3", "not finite"]),
    "nan_time.csv": ("time_s,accel_g\nnan,0.1\n0.02,0.2\n",
                     ["nan_time.csv", "line 2", "not finite"]),
    "decreasing.csv": ("time_s,accel_g\n0,0.1\n0.02,0.2\n0.01,0.3\n",
                       ["decreasing.csv", "line 4", "does not increase"]),
    "repeated_time.csv": ("time_s,accel_g\n0,0.1\n0,0.2\n",
                          ["repeated_time.csv", "line 3", "does not increase"]),
    "nonuniform.csv": ("time_s,accel_g\n0,0.1\n0.02,0.2\n0.04,0.3\n0.07,0.1\n",
                       ["nonuniform.csv", "line 5", "non-uniform"]),
    "no_units.csv": ("0,0.1\n0.02,0.2\n", ["no_units.csv", "units"]),
    "bad_units.csv": ("time_s,accel_furlongs\n0,0.1\n0.02,0.2\n", ["bad_units.csv", "units"]),
    "binary.csv": ("\udcff\udcfe\x00\x01", ["binary.csv", "not a text file"]),
    # 1e6 s steps: 2e8 samples at the controller's 0.01 s.
    "million_s_step.csv": ("time_s,accel_g\n0,0.1\n1e6,0.2\n2e6,0.1\n",
                           ["million_s_step.csv", "samples", "limit", "HPAMD_MAX_STEPS"]),
    # A step of 1e308 s: the duration overflows.
    "huge_step.csv": ("time_s,accel_g\n0,0.1\n1e308,0.2\n",
                      ["huge_step.csv", "limit"]),
    "span_overflow.csv": ("time_s,accel_g\n-1e308,0.1\n1e308,0.2\n",
                          ["span_overflow.csv", "line 3"]),
    # 1e307 g: finite samples whose response overflows.
    "g1e307.csv": ("time_s,accel_g\n0,1e307\n0.02,-1e307\n0.04,0.5\n",
                   ["g1e307.csv", "line 2", "limit"]),
    "at2_short_header.AT2": ("PEER\nx\n", ["at2_short_header.AT2", "no data"]),
    "at2_bad_spec.AT2": (AT2_HEAD + "four thousand points\n0.1 0.2\n",
                         ["at2_bad_spec.AT2", "line 4", "NPTS"]),
    "at2_dt_nan.AT2": (AT2_HEAD + "NPTS=    2, DT= nan SEC\n0.1 0.2\n",
                       ["at2_dt_nan.AT2", "line 4", "NPTS"]),
    "at2_dt_zero.AT2": (AT2_HEAD + "NPTS=    2, DT= 0 SEC\n0.1 0.2\n",
                        ["at2_dt_zero.AT2", "line 4", "DT"]),
    "at2_dt_1e308.AT2": (AT2_HEAD + "NPTS=    3, DT= 1e308 SEC\n0.1 0.2 0.1\n",
                         ["at2_dt_1e308.AT2", "line 4", "DT"]),
    "at2_dt_1e400.AT2": (AT2_HEAD + "NPTS=    3, DT= 1e400 SEC\n0.1 0.2 0.1\n",
                         ["at2_dt_1e400.AT2", "line 4", "not finite"]),
    "at2_one_sample.AT2": (AT2_HEAD + "NPTS=    1, DT= .01 SEC\n0.1\n",
                           ["at2_one_sample.AT2", "line 5", "2 samples"]),
    "at2_count.AT2": (AT2_HEAD + "NPTS=    3, DT= .01 SEC\n0.1 0.2\n",
                      ["at2_count.AT2", "line 5", "NPTS = 3"]),
    "at2_npts_huge.AT2": (AT2_HEAD + "NPTS= 99999999999999999999, DT= .01 SEC\n0.1 0.2\n",
                          ["at2_npts_huge.AT2", "line 4", "NPTS"]),
    "at2_nan_sample.AT2": (AT2_HEAD + "NPTS=    2, DT= .01 SEC\n0.1 NaN\n",
                           ["at2_nan_sample.AT2", "line 5", "not finite"]),
    "at2_word_sample.AT2": (AT2_HEAD + "NPTS=    2, DT= .01 SEC\n0.1\nzero\n",
                            ["at2_word_sample.AT2", "line 6", "zero"]),
    "at2_units.AT2": ("PEER\nx\nACCELERATION IN FURLONGS\nNPTS=    2, DT= .01 SEC\n0.1 0.2\n",
                      ["at2_units.AT2", "line 3", "units"]),
    "at2_1e307g.AT2": (AT2_HEAD + "NPTS=    2, DT= .01 SEC\n1e307 -1e307\n",
                       ["at2_1e307g.AT2", "line 5", "limit"]),
    # Python's float() reads "1_0" as ten: not a plain decimal number.
    "underscore.csv": ("time_s,accel_g\n0,0.1\n0.02,1_0\n",
                       ["underscore.csv", "line 3", "plain decimal", "1_0"]),
    "underscore_time.csv": ("time_s,accel_g\n0,0.1\n0.0_2,0.2\n",
                            ["underscore_time.csv", "line 3", "plain decimal"]),
    "at2_underscore.AT2": (AT2_HEAD + "NPTS=    2, DT= .01 SEC\n0.1 2_0\n",
                           ["at2_underscore.AT2", "line 5", "plain decimal"]),
    "hex.csv": ("time_s,accel_g\n0,0.1\n0.02,0x10\n", ["hex.csv", "line 3", "0x10"]),
}


def _write(folder, name, text):
    path = folder / name
    # Lone surrogates stand for bytes that are not UTF-8 (binary.csv, latin1.toml).
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad-input")
    for name, (text, _) in RECORD_FILES.items():
        _write(folder, name, text)
    (folder / "empty_folder").mkdir()
    (folder / "not_a_study.txt").write_text("hello\n", encoding="utf-8")
    return folder


# --- the command line ---------------------------------------------------------------

def run_cli(capsys, argv, *, limited=False):
    """Run ``hpamd argv``; return (exit status, stdout, stderr, peak traced bytes)."""
    peak = 0
    if limited:
        tracemalloc.start()
    try:
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    finally:
        if limited:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
    out, err = capsys.readouterr()
    return code, out, err, peak


def forbid(monkeypatch, *targets):
    """Make each (object, attribute) fail the test if it is called: work after a limit."""
    for owner, name in targets:
        def called(*args, _name=name, **kwargs):
            raise AssertionError(f"{_name} was called: the work started before the limit "
                                 f"check")
        monkeypatch.setattr(owner, name, called)


def assert_refused(code, err, fragments):
    assert code == 2, err
    assert "Traceback" not in err, err
    assert "Warning" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("hpamd: error: ")]
    assert len(errors) == 1 and lines[-1] == errors[0], err
    for fragment in fragments:
        assert fragment in errors[0], (fragment, errors[0])


#: (argv, fragments the error must contain); LIMIT marks a refusal of oversized work.
LIMIT = "limit"
CLI_CASES = [
    # design options, shared by modal, simulate, fmu build and cosim
    (["modal", "--alpha", "nan"], ["--alpha", "nan"]),
    (["modal", "--alpha", "inf"], ["--alpha", "inf"]),
    (["modal", "--alpha", "-inf"], ["--alpha", "-inf"]),
    (["modal", "--alpha", "0"], ["--alpha", "positive"]),
    (["modal", "--alpha", "-4"], ["--alpha", "-4"]),
    (["modal", "--alpha", "four"], ["--alpha", "four"]),
    (["modal", "--alpha", "1e400"], ["--alpha", "1e400"]),
    (["modal", "--alpha", "1_0"], ["--alpha", "plain decimal", "1_0"]),
    (["simulate", "--pga", "0_3"], ["--pga", "plain decimal"]),
    (["modal", "--max-iter", "1_000"], ["--max-iter", "1_000"]),
    (["simulate", "--peak-step", "1e-6"], ["--peak-step", "1e-06", LIMIT, "HPAMD_MAX_STEPS"]),
    (["simulate", "--peak-step", "1e-9"], ["--peak-step", "1e-09", LIMIT, "HPAMD_MAX_STEPS"]),
    (["simulate", "--peak-step", "1e-300"], ["--peak-step", LIMIT, "HPAMD_MAX_STEPS"]),
    (["modal", "--mass", "1e-300", "--r-paper", "6e-7"], ["model", "not finite", "--alpha"]),
    (["modal", "--perturb", "k=1e300"], ["model", "not finite", "--perturb"]),
    (["modal", "--alpha", "3"], ["--r-paper", "--r"]),
    (["modal", "--mass", "nan"], ["--mass", "nan"]),
    (["modal", "--mass", "0"], ["--mass", "positive"]),
    (["modal", "--mass", "-400"], ["--mass", "-400"]),
    (["modal", "--r-paper", "nan"], ["--r-paper", "nan"]),
    (["modal", "--r-paper", "-6e-7"], ["--r-paper", "-6e-7"]),
    (["modal", "--r-paper", "0"], ["--r-paper", "positive"]),
    (["modal", "--r-paper", "inf"], ["--r-paper", "inf"]),
    (["modal", "--r", "-1e-7"], ["--r", "-1e-7"]),
    (["modal", "--r", "nan"], ["--r", "nan"]),
    (["modal", "--r", "1e-7", "--r-paper", "1e-6"], ["--r-paper", "--r"]),
    (["modal", "--dt", "nan"], ["--dt", "nan"]),
    (["modal", "--dt", "0"], ["--dt", "positive"]),
    (["modal", "--dt", "-0.01"], ["--dt", "-0.01"]),
    (["modal", "--dt", "1e300"], ["--dt", "1e+300"]),
    (["modal", "--dt", "inf"], ["--dt", "inf"]),
    (["modal", "--dt", "1e-7"], ["--dt", "1e-07", "over the", "HPAMD_MAX_SAMPLE_RATE_HZ"]),
    (["table2", "--dt", "1e-300"], ["--dt", "1e-300", "HPAMD_MAX_SAMPLE_RATE_HZ"]),
    (["modal", "--mass", "1e-320"], ["model", "mass", "not finite"]),
    (["modal", "--amd-stiffness", "1e308"], ["dt", "not finite", "stiffnesses"]),
    (["modal", "--centring", "1e300"], ["modal", "too large to compute"]),
    (["modal", "--lam", "nan"], ["--lam", "nan"]),
    (["modal", "--lam", "0"], ["--lam", "positive"]),
    (["modal", "--lam", "-1"], ["--lam", "-1"]),
    (["modal", "--tol", "nan"], ["--tol", "nan"]),
    (["modal", "--tol", "0"], ["--tol", "positive"]),
    (["modal", "--tol", "-1e-10"], ["--tol", "-1e-10"]),
    (["modal", "--feedback", "full"], ["--feedback", "full"]),
    (["modal", "--coupling", "loose"], ["--coupling", "loose"]),
    # modal: evaluation, delay, co-simulation loop, centring, perturbation
    (["modal", "--evaluation", "exact"], ["--evaluation", "exact"]),
    (["modal", "--delay", "nan"], ["--delay", "nan"]),
    (["modal", "--delay", "nan", "--json"], ["--delay", "nan"]),
    (["modal", "--delay", "inf"], ["--delay", "inf"]),
    (["modal", "--delay", "-0.01"], ["--delay", "-0.01"]),
    (["modal", "--delay", "-1e-3"], ["--delay", "-1e-3"]),
    (["modal", "--delay", "1e300"], ["--delay", "1e+300", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    (["modal", "--delay", "1000"], ["--delay", "1000", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    (["modal", "--delay", "10"], ["--delay", "10", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    (["modal", "--delay", "0.01", "--evaluation", "foh"], ["--delay", "--evaluation"]),
    (["modal", "--evaluation", "cosim", "--step", "1e-7"],
     ["--step", "1e-07", LIMIT, "HPAMD_MAX_SUBSTEPS"]),
    (["modal", "--evaluation", "cosim", "--step", "nan"], ["--step", "nan"]),
    (["modal", "--evaluation", "cosim", "--step", "0"], ["--step", "positive"]),
    (["modal", "--evaluation", "cosim", "--step", "0.003"], ["step", "0.003", "divide"]),
    (["modal", "--evaluation", "cosim", "--delay", "1000"],
     ["--delay", "1000", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    (["modal", "--scheme", "seidel"], ["--scheme", "seidel"]),
    (["modal", "--design", "smart"], ["--design", "smart"]),
    (["modal", "--centring", "fast"], ["--centring", "fast"]),
    (["modal", "--centring", "nan"], ["--centring", "nan"]),
    (["modal", "--centring", "0.2,nan"], ["--centring", "nan"]),
    (["modal", "--centring", "-0.2"], ["--centring", "-0.2"]),
    (["modal", "--amd-stiffness", "nan"], ["--amd-stiffness", "nan"]),
    (["modal", "--amd-stiffness", "-1"], ["--amd-stiffness", "-1"]),
    (["modal", "--amd-damping", "inf"], ["--amd-damping", "inf"]),
    (["modal", "--centring", "0.2", "--amd-stiffness", "5"], ["--centring",
                                                               "--amd-stiffness"]),
    (["modal", "--perturb", "k=nan"], ["--perturb", "nan"]),
    (["modal", "--perturb", "x=0.1"], ["--perturb", "x"]),
    (["modal", "--perturb", "k=0.1/0.2"], ["--perturb"]),
    (["modal", "--perturb", "k=-1"], ["--perturb", "-1"]),
    (["modal", "--perturb", "k=inf"], ["--perturb", "inf"]),
    # table2
    (["table2", "--dt", "nan"], ["--dt", "nan"]),
    (["table2", "--dt", "0"], ["--dt", "positive"]),
    (["table2", "--dt", "-6e-3"], ["--dt", "-6e-3"]),
    (["table2", "--dt", "1e300"], ["--dt", "1e+300"]),
    # simulate
    (["simulate", "--dt", "1e-9"], ["--dt", "1e-09", LIMIT, "HPAMD_MAX_STEPS"]),
    (["simulate", "--dt", "1e-7"], ["--dt", "1e-07", LIMIT, "HPAMD_MAX_STEPS"]),
    (["simulate", "--dt", "1e300"], ["--dt", "1e+300"]),
    (["simulate", "--dt", "100"], ["--dt", "100", "record"]),
    (["simulate", "--evaluation", "continuous"], ["--evaluation", "continuous"]),
    (["simulate", "--record", "no-such-record.csv"], ["--record", "no-such-record.csv"]),
    (["simulate", "--record", ""], ["--record"]),
    (["simulate", "--units", "furlongs"], ["--units", "furlongs"]),
    (["simulate", "--units", "cm/s2"], ["--record", "units", "cm/s2"]),
    (["simulate", "--pga", "nan"], ["--pga", "nan"]),
    (["simulate", "--pga", "0"], ["--pga", "positive"]),
    (["simulate", "--pga", "-0.3"], ["--pga", "-0.3"]),
    (["simulate", "--pga", "inf"], ["--pga", "inf"]),
    (["simulate", "--pga", "1e300"], ["--pga", "1e+300", LIMIT]),
    (["simulate", "--pga", "5e-324"], ["--pga", "5e-324"]),
    (["simulate", "--noise", "nan"], ["--noise", "nan"]),
    (["simulate", "--noise", "-0.01"], ["--noise", "-0.01"]),
    (["simulate", "--noise", "inf"], ["--noise", "inf"]),
    (["simulate", "--noise", "1e300"], ["--noise", "1e+300", "not finite", "sri"]),
    (["simulate", "--noise", "0.01", "--seed", "-1"], ["--seed", "-1"]),
    (["simulate", "--noise", "0.01", "--seed", "1.5"], ["--seed", "1.5"]),
    (["simulate", "--seed", "3"], ["--seed", "--noise"]),
    (["simulate", "--history", ""], ["--history"]),
    (["simulate", "--delay", "nan"], ["--delay", "nan"]),
    (["simulate", "--delay", "1000"], ["--delay", "1000", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    (["simulate", "--delay", "0.01", "--evaluation", "foh"], ["--delay", "--evaluation"]),
    (["simulate", "--limits", "mts"], ["--limits", "mts"]),
    (["simulate", "--alpha", "nan"], ["--alpha", "nan"]),
    (["simulate", "--r-paper", "-6e-7"], ["--r-paper", "-6e-7"]),
    (["simulate", "--mass", "inf"], ["--mass", "inf"]),
    # fmu build (refused before anything is built)
    (["fmu", "build", "--step", "nan"], ["--step", "nan"]),
    (["fmu", "build", "--step", "0"], ["--step", "positive"]),
    (["fmu", "build", "--step", "1e-9"], ["--step", "1e-09", LIMIT, "HPAMD_MAX_SUBSTEPS"]),
    (["fmu", "build", "--delay", "nan"], ["--delay", "nan"]),
    (["fmu", "build", "--delay", "-1"], ["--delay", "-1"]),
    (["fmu", "build", "--force-limit", "nan"], ["--force-limit", "nan"]),
    (["fmu", "build", "--force-limit", "-1"], ["--force-limit", "-1"]),
    (["fmu", "build", "--force-limit", "0"], ["--force-limit", "positive"]),
    (["fmu", "build", "--alpha", "nan"], ["--alpha", "nan"]),
    (["fmu", "build", "--out", ""], ["--out"]),
    # cosim (refused before the FMUs are built)
    (["cosim", "--step", "1e-9"], ["--step", "1e-09", LIMIT]),
    (["cosim", "--step", "nan"], ["--step", "nan"]),
    (["cosim", "--step", "-0.001"], ["--step", "-0.001"]),
    (["cosim", "--delay", "inf"], ["--delay", "inf"]),
    (["cosim", "--duration", "nan"], ["--duration", "nan"]),
    (["cosim", "--duration", "-1"], ["--duration", "-1"]),
    (["cosim", "--duration", "0"], ["--duration", "positive"]),
    (["cosim", "--host", "simulink"], ["--host", "simulink"]),
    (["cosim", "--record", "no-such-record.AT2"], ["--record", "no-such-record.AT2"]),
    (["cosim", "--fmus", "no-such-folder"], ["no-such-folder"]),
    (["cosim", "--force-limit", "inf", "--limits", "mts244", "--alpha", "-1"], ["--alpha"]),
    # study run / validate: options
    (["study", "run", "no-such-study.toml"], ["no-such-study.toml"]),
    (["study", "validate", "no-such-study.toml"], ["no-such-study.toml"]),
    (["study", "frobnicate"], ["frobnicate"]),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES,
                         ids=[" ".join(a) for a, _ in CLI_CASES])
def test_cli_refuses(capsys, tmp_path, monkeypatch, argv, fragments):
    monkeypatch.chdir(tmp_path)  # nothing may be written; nothing is found by accident
    limited = LIMIT in fragments
    if limited:  # refused before the gain is designed
        forbid(monkeypatch, (gain_module, "design_controller"))
    code, _, err, peak = run_cli(capsys, argv, limited=limited)
    assert_refused(code, err, fragments)
    if limited:
        assert peak < REFUSAL_PEAK_BYTES, f"{peak / 2 ** 20:.0f} MiB traced"
    assert not any(tmp_path.iterdir()), list(tmp_path.iterdir())


@pytest.mark.parametrize("name", sorted(RECORD_FILES))
def test_simulate_refuses_record_file(capsys, files, monkeypatch, name):
    forbid(monkeypatch, (gain_module, "design_controller"))  # the record is refused first
    code, _, err, peak = run_cli(capsys, ["simulate", "--record", files / name], limited=True)
    assert_refused(code, err, RECORD_FILES[name][1])
    assert peak < REFUSAL_PEAK_BYTES


@pytest.mark.parametrize("name", sorted(RECORD_FILES))
def test_reader_refuses_record_file(files, name):
    # The reader refuses the file, or (a long record) resample refuses the work it
    # asks for; either way one line naming the file.
    reader = read_at2 if name.endswith(".AT2") else read_two_column
    with pytest.raises(ValueError) as info:
        cd.resample(reader(files / name), 0.01)
    message = str(info.value)
    assert "\n" not in message and name in message, message


def test_record_file_size_is_limited(capsys, tmp_path, monkeypatch):
    # 2 MiB of valid rows against a limit of 1 MiB: refused from its size.
    monkeypatch.setenv("HPAMD_MAX_RECORD_MB", "1")
    path = tmp_path / "long.csv"
    rows = "".join(f"{k * 0.001:.3f},0.1\n" for k in range(200_000))
    path.write_text("time_s,accel_g\n" + rows, encoding="utf-8")
    assert path.stat().st_size > 2 ** 20
    code, _, err, peak = run_cli(capsys, ["simulate", "--record", path], limited=True)
    assert_refused(code, err, ["long.csv", "MB", LIMIT, "HPAMD_MAX_RECORD_MB"])
    assert peak < REFUSAL_PEAK_BYTES  # the file's 2 MiB were not read
    with pytest.raises(ValueError, match="HPAMD_MAX_RECORD_MB"):
        read_two_column(path)


def test_a_bad_limit_setting_is_named(capsys, monkeypatch):
    monkeypatch.setenv("HPAMD_MAX_STEPS", "lots")
    code, _, err, _ = run_cli(capsys, ["simulate"])
    assert_refused(code, err, ["HPAMD_MAX_STEPS", "lots"])


def test_raising_the_limit_lets_the_work_through(capsys, monkeypatch):
    # El Centro at 0.01 s is 3,119 steps: refused under a limit of 1,000, run under 10,000.
    monkeypatch.setenv("HPAMD_MAX_STEPS", "1000")
    code, _, err, _ = run_cli(capsys, ["simulate", "--json"])
    assert_refused(code, err, ["3119", "1000", "HPAMD_MAX_STEPS"])
    monkeypatch.setenv("HPAMD_MAX_STEPS", "10000")
    code, out, err, _ = run_cli(capsys, ["simulate", "--json"])
    assert code == 0, err


# --- study files ----------------------------------------------------------------------

def study_text(edit=None, append=""):
    text = GOOD_STUDY if edit is None else GOOD_STUDY.replace(*edit)
    return text + append


KT = '\n[[records]]\nkind = "kanai-tajimi"\nseed = 1\ns0 = 0.01\n'

#: (file name, text, fragments the error must contain)
STUDY_CASES = [
    ("top.toml", study_text(append="\n[extra]\nx = 1\n"), ["top.toml:11", "extra"]),
    ("name.toml", study_text(('name = "catalogue"', "name = 3")), ["name.toml:2", "name"]),
    ("name_empty.toml", study_text(('name = "catalogue"', 'name = " "')), ["name"]),
    # The name makes the default --out, <name>-out: a plain name, never a path.
    ("name_parent.toml", study_text(('name = "catalogue"', 'name = "../x"')),
     ["name_parent.toml:2", "[study] name", "plain name", "../x"]),
    ("name_absolute.toml", study_text(('name = "catalogue"', 'name = "/tmp/x"')),
     ["name_absolute.toml:2", "[study] name", "plain name"]),
    ("name_dotdot.toml", study_text(('name = "catalogue"', 'name = ".."')),
     ["name_dotdot.toml:2", "[study] name", "plain name"]),
    ("name_backslash.toml", study_text(('name = "catalogue"', 'name = "a\\\\b"')),
     ["name_backslash.toml:2", "[study] name", "plain name"]),
    ("name_nested.toml", study_text(('name = "catalogue"', 'name = "a/b"')),
     ["name_nested.toml:2", "[study] name", "plain name"]),
    ("name_nul.toml", study_text(('name = "catalogue"', 'name = "a\\u0000b"')),
     ["name_nul.toml:2", "[study] name", "plain name"]),
    ("description.toml", study_text(('name = "catalogue"', 'name = "c"\ndescription = 1')),
     ["description.toml:3", "description"]),
    ("evaluation.toml", study_text(('name = "catalogue"', 'name = "c"\nevaluation = "x"')),
     ["evaluation.toml:3", "evaluation"]),
    ("feedback.toml", study_text(('name = "catalogue"', 'name = "c"\nfeedback = "full"')),
     ["feedback.toml:3", "feedback"]),
    ("dt_nan.toml", study_text(('name = "catalogue"', 'name = "c"\ndt = nan')),
     ["dt_nan.toml:3", "dt", "finite"]),
    ("dt_inf.toml", study_text(('name = "catalogue"', 'name = "c"\ndt = inf')),
     ["dt_inf.toml:3", "dt", "finite"]),
    ("dt_neg.toml", study_text(('name = "catalogue"', 'name = "c"\ndt = -0.01')),
     ["dt_neg.toml:3", "dt", "positive"]),
    ("dt_small.toml", study_text(('name = "catalogue"', 'name = "c"\ndt = 1e-9')),
     ["dt_small.toml", "dt", LIMIT, "HPAMD_MAX_STEPS"]),
    ("dt_text.toml", study_text(('name = "catalogue"', 'name = "c"\ndt = "0.01"')),
     ["dt_text.toml:3", "dt"]),
    ("lam.toml", study_text(('name = "catalogue"', 'name = "c"\nlam = -inf')),
     ["lam.toml:3", "lam"]),
    ("tol.toml", study_text(('name = "catalogue"', 'name = "c"\ntol = 0')),
     ["tol.toml:3", "tol"]),
    ("chunk.toml", study_text(('name = "catalogue"', 'name = "c"\nchunk_cases = 0')),
     ["chunk.toml:3", "chunk_cases"]),
    ("chunk_float.toml", study_text(('name = "catalogue"', 'name = "c"\nchunk_cases = 1.5')),
     ["chunk_float.toml:3", "chunk_cases"]),
    ("study_key.toml", study_text(('name = "catalogue"', 'name = "c"\nspeed = 1')),
     ["study_key.toml:3", "speed"]),
    ("no_grid.toml", '[[records]]\nkind = "elcentro"\n', ["no_grid.toml", "[grid]"]),
    ("grid_key.toml", study_text(("alpha = [4]", "alpha = [4]\nbeta = [1]")),
     ["grid_key.toml:7", "beta"]),
    ("both_r.toml", study_text(("alpha = [4]", "alpha = [4]\nr = [1e-7]")),
     ["both_r.toml", "r_paper"]),
    ("r_nan.toml", study_text(("r_paper = [1e-6]", "r_paper = [nan]")),
     ["r_nan.toml:5", "r_paper", "finite"]),
    ("r_inf.toml", study_text(("r_paper = [1e-6]", "r_paper = inf")),
     ["r_inf.toml:5", "r_paper", "finite"]),
    ("r_neg.toml", study_text(("r_paper = [1e-6]", "r_paper = [-6e-7]")),
     ["r_neg.toml:5", "r_paper", "positive"]),
    ("r_empty.toml", study_text(("r_paper = [1e-6]", "r_paper = []")),
     ["r_empty.toml:5", "r_paper", "empty"]),
    ("r_repeat.toml", study_text(("r_paper = [1e-6]", "r_paper = [1e-6, 1e-6]")),
     ["r_repeat.toml:5", "r_paper", "repeats"]),
    ("r_text.toml", study_text(("r_paper = [1e-6]", 'r_paper = ["small"]')),
     ["r_text.toml:5", "r_paper"]),
    ("num_huge.toml", study_text(("r_paper = [1e-6]", "r_paper = {geomspace = [1e-7, 1e-5], "
                                                      "num = 1000000000}")),
     ["num_huge.toml:5", "r_paper", "num", LIMIT, "--max-cases"]),
    ("num_zero.toml", study_text(("r_paper = [1e-6]", "r_paper = {geomspace = [1e-7, 1e-5], "
                                                      "num = 0}")),
     ["num_zero.toml:5", "num", "positive"]),
    ("num_float.toml", study_text(("r_paper = [1e-6]", "r_paper = {linspace = [1e-7, 1e-5], "
                                                       "num = 2.5}")),
     ["num_float.toml:5", "num"]),
    ("geom_neg.toml", study_text(("r_paper = [1e-6]", "r_paper = {geomspace = [-1e-7, 1e-5], "
                                                      "num = 3}")),
     ["geom_neg.toml:5", "geomspace", "positive"]),
    ("geom_nan.toml", study_text(("r_paper = [1e-6]", "r_paper = {geomspace = [nan, 1e-5], "
                                                      "num = 3}")),
     ["geom_nan.toml:5", "geomspace", "finite"]),
    ("range_key.toml", study_text(("r_paper = [1e-6]", "r_paper = {logspace = [1, 2], "
                                                       "num = 3}")),
     ["range_key.toml:5", "logspace"]),
    ("range_ends.toml", study_text(("r_paper = [1e-6]", "r_paper = {linspace = [1e-7], "
                                                        "num = 3}")),
     ["range_ends.toml:5", "linspace"]),
    ("alpha_missing.toml", study_text(("alpha = [4]\n", "")), ["alpha_missing.toml", "alpha"]),
    ("alpha_zero.toml", study_text(("alpha = [4]", "alpha = [0]")),
     ["alpha_zero.toml:6", "alpha", "positive"]),
    ("alpha_nan.toml", study_text(("alpha = [4]", "alpha = nan")),
     ["alpha_nan.toml:6", "alpha", "finite"]),
    ("alpha_bool.toml", study_text(("alpha = [4]", "alpha = true")),
     ["alpha_bool.toml:6", "alpha"]),
    ("mass_inf.toml", study_text(("alpha = [4]", "alpha = [4]\nmass = [inf]")),
     ["mass_inf.toml:7", "mass", "finite"]),
    ("delay_neg.toml", study_text(("alpha = [4]", "alpha = [4]\ndelay = [-0.01]")),
     ["delay_neg.toml:7", "delay", "non-negative"]),
    ("delay_nan.toml", study_text(("alpha = [4]", "alpha = [4]\ndelay = [nan]")),
     ["delay_nan.toml:7", "delay", "finite"]),
    ("delay_huge.toml", study_text(("alpha = [4]", "alpha = [4]\ndelay = [1000]")),
     ["delay_huge.toml:7", "delay", LIMIT, "HPAMD_MAX_DELAY_SAMPLES"]),
    ("coupling.toml", study_text(("alpha = [4]", 'alpha = [4]\ncoupling = ["loose"]')),
     ["coupling.toml:7", "coupling", "loose"]),
    ("law.toml", study_text(("alpha = [4]", 'alpha = [4]\nlaw = ["smart"]')),
     ["law.toml:7", "law", "smart"]),
    ("law_number.toml", study_text(("alpha = [4]", "alpha = [4]\nlaw = [1]")),
     ["law_number.toml:7", "law"]),
    ("cube.toml", study_text(("alpha = [4]", "alpha = {linspace = [1, 4], num = 1000}\n"
                                             "mass = {linspace = [100, 400], num = 1000}\n"
                                             "delay = {linspace = [0, 0.01], num = 1000}")),
     ["cube.toml", "1000000000", "cases", LIMIT, "--max-cases"]),
    ("million.toml", study_text(("alpha = [4]", "alpha = {linspace = [1, 4], num = 1000}\n"
                                                "mass = {linspace = [100, 400], num = 1000}")),
     ["million.toml", "1000000", "cases", LIMIT, "--max-cases"]),
    ("no_records.toml", '[grid]\nr_paper = 1e-6\nalpha = 4\n', ["no_records.toml",
                                                                "[[records]]"]),
    ("records_table.toml", '[grid]\nr_paper = 1e-6\nalpha = 4\n[records]\nkind = "elcentro"\n',
     ["records_table.toml", "records"]),
    ("kind_missing.toml", study_text(('kind = "elcentro"', 'pga = 0.3')),
     ["kind_missing.toml", "kind"]),
    ("kind_bad.toml", study_text(('kind = "elcentro"', 'kind = "taft"')),
     ["kind_bad.toml:9", "kind", "taft"]),
    ("record_key.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\nscale = 2')),
     ["record_key.toml:10", "scale"]),
    ("pga_nan.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\npga = nan')),
     ["pga_nan.toml:10", "pga", "finite"]),
    ("pga_zero.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\npga = [0.3, 0]')),
     ["pga_zero.toml:10", "pga", "positive"]),
    ("pga_text.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\npga = "big"')),
     ["pga_text.toml:10", "pga"]),
    ("pga_huge.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\npga = 1e300')),
     ["pga_huge.toml:10", "pga", LIMIT]),
    ("pga_tiny.toml", study_text(('kind = "elcentro"', 'kind = "elcentro"\npga = 5e-324')),
     ["pga_tiny.toml:8", "pga"]),
    ("file_nopath.toml", study_text(('kind = "elcentro"', 'kind = "file"')),
     ["file_nopath.toml", "path"]),
    ("file_both.toml", study_text(('kind = "elcentro"', 'kind = "file"\npath = "a"\n'
                                                        'paths = ["b"]')),
     ["file_both.toml", "path"]),
    ("file_missing.toml", study_text(('kind = "elcentro"', 'kind = "file"\npath = "nope.csv"')),
     ["file_missing.toml:8", "nope.csv"]),
    ("file_units.toml", study_text(('kind = "elcentro"', 'kind = "file"\npath = "nan.csv"\n'
                                                         'units = "furlongs"')),
     ["file_units.toml:11", "units", "furlongs"]),
    ("file_nan.toml", study_text(('kind = "elcentro"', 'kind = "file"\npath = "nan.csv"')),
     ["file_nan.toml:8", "nan.csv", "line 3", "not finite"]),
    ("file_overflow.toml", study_text(('kind = "elcentro"', 'kind = "file"\n'
                                                            'path = "huge_step.csv"')),
     ["file_overflow.toml:8", "huge_step.csv", LIMIT]),
    ("file_at2_dt.toml", study_text(('kind = "elcentro"', 'kind = "file"\n'
                                                          'path = "at2_dt_1e308.AT2"')),
     ["file_at2_dt.toml:8", "at2_dt_1e308.AT2", "line 4"]),
    ("file_steps.toml", study_text(('kind = "elcentro"', 'kind = "file"\n'
                                                         'path = "million_s_step.csv"')),
     ["file_steps.toml:8", "million_s_step.csv", LIMIT]),
    ("folder_missing.toml", study_text(('kind = "elcentro"', 'kind = "folder"\n'
                                                             'path = "nowhere"')),
     ["folder_missing.toml:8", "nowhere"]),
    ("folder_empty.toml", study_text(('kind = "elcentro"', 'kind = "folder"\n'
                                                           'path = "empty_folder"')),
     ["folder_empty.toml:8", "empty_folder", "*.at2"]),
    ("folder_pattern.toml", study_text(('kind = "elcentro"', 'kind = "folder"\npath = "."\n'
                                                             'pattern = ""')),
     ["folder_pattern.toml:11", "pattern"]),
    ("kt_count.toml", study_text(append=KT), ["kt_count.toml:11", "count"]),
    ("kt_count_zero.toml", study_text(append=KT + "count = 0\n"),
     ["kt_count_zero.toml:15", "count", "positive"]),
    ("kt_count_float.toml", study_text(append=KT + "count = 1.5\n"),
     ["kt_count_float.toml:15", "count", "integer"]),
    ("kt_count_huge.toml", study_text(append=KT + "count = 1000000000\n"),
     ["kt_count_huge.toml", "count", "1000000000", LIMIT, "--max-cases"]),
    ("kt_duration_huge.toml", study_text(append=KT + "count = 1\nduration = 1e9\n"),
     ["kt_duration_huge.toml", "duration", LIMIT, "HPAMD_MAX_STEPS"]),
    ("kt_dt_small.toml", study_text(append=KT + "count = 1\ndt = 1e-9\n"),
     ["kt_dt_small.toml", "dt", LIMIT, "HPAMD_MAX_STEPS"]),
    ("kt_samples.toml", study_text(append=KT + "count = 100000\nduration = 100\n"),
     ["kt_samples.toml", "samples", LIMIT, "HPAMD_MAX_SAMPLES"]),
    ("kt_seed.toml", study_text(append=KT.replace("seed = 1\n", "") + "count = 1\n"),
     ["kt_seed.toml:11", "seed"]),
    ("kt_seed_neg.toml", study_text(append=KT.replace("seed = 1", "seed = -1") + "count = 1\n"),
     ["kt_seed_neg.toml:13", "seed", "non-negative"]),
    ("kt_s0_nan.toml", study_text(append=KT.replace("s0 = 0.01", "s0 = nan") + "count = 1\n"),
     ["kt_s0_nan.toml:14", "s0", "finite"]),
    ("kt_s0_huge.toml", study_text(append=KT.replace("s0 = 0.01", "s0 = 1e300")
                                   + "count = 1\n"),
     ["kt_s0_huge.toml", "s0", LIMIT]),
    ("kt_omega.toml", study_text(append=KT + "count = 1\nomega_g = inf\n"),
     ["kt_omega.toml:16", "omega_g", "finite"]),
    ("kt_zeta.toml", study_text(append=KT + "count = 1\nzeta_g = 0\n"),
     ["kt_zeta.toml:16", "zeta_g", "positive"]),
    ("kt_pga_list.toml", study_text(append=KT + "count = 1\npga = [0.1, 0.2]\n"),
     ["kt_pga_list.toml:16", "pga"]),
    ("kt_envelope.toml", study_text(append=KT + "count = 1\nenvelope = 3\n"),
     ["kt_envelope.toml:16", "envelope"]),
    ("kt_env_kind.toml", study_text(append=KT + 'count = 1\nenvelope = {kind = "boxcar"}\n'),
     ["kt_env_kind.toml:16", "envelope", "boxcar"]),
    ("kt_env_rise.toml", study_text(append=KT + "count = 1\nenvelope = {rise = -2}\n"),
     ["kt_env_rise.toml:16", "rise"]),
    ("kt_env_plateau.toml", study_text(append=KT + "count = 1\n"
                                       "envelope = {rise = 5, plateau_end = 1}\n"),
     ["kt_env_plateau.toml:16", "plateau_end"]),
    ("kt_env_decay.toml", study_text(append=KT + "count = 1\nenvelope = {decay = nan}\n"),
     ["kt_env_decay.toml:16", "decay"]),
    ("kt_name.toml", study_text(append=KT + 'count = 1\nname = ""\n'),
     ["kt_name.toml:16", "name"]),
    ("metrics.toml", study_text(append='\n[metrics]\nnames = ["sri", "srii"]\n'),
     ["metrics.toml:12", "srii"]),
    ("metrics_empty.toml", study_text(append="\n[metrics]\nnames = []\n"),
     ["metrics_empty.toml:12", "names"]),
    ("metrics_key.toml", study_text(append="\n[metrics]\nlist = []\n"),
     ["metrics_key.toml:12", "list"]),
    ("syntax.toml", "[grid\nalpha = 4\n", ["syntax.toml", "TOML", "line 1"]),
    ("deep.toml", "a = " + "[" * 50_000 + "]" * 50_000 + "\n",
     ["deep.toml", "line 1", "nest", LIMIT]),
    ("deep_tables.toml", "a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n",
     ["deep_tables.toml", "line 1", "nest", LIMIT]),
    ("latin1.toml", "name = '\udce9'\n", ["latin1.toml", "UTF-8"]),
    ("study.txt", "[grid]\n", ["study.txt", ".toml"]),
    ("bomb.yaml", "\n".join(["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
                            + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]"
                               for i in range(1, 9)] + ["grid: *a8"]) + "\n",
     ["bomb.yaml", "alias", LIMIT]),
    ("syntax.yaml", "grid: [1, 2\n", ["syntax.yaml", "YAML", "line"]),
    ("python.yaml", "grid: !!python/object/apply:os.system ['true']\n",
     ["python.yaml", "line 1"]),
    ("list.yaml", "- 1\n- 2\n", ["list.yaml", "table"]),
    ("deep.yaml", "a: " + "[" * 5000 + "]" * 5000 + "\n", ["deep.yaml", "nest", LIMIT]),
]


@pytest.mark.parametrize("verb", ["validate", "run"])
@pytest.mark.parametrize("name, text, fragments", STUDY_CASES,
                         ids=[c[0] for c in STUDY_CASES])
def test_study_file_refused(capsys, files, tmp_path, monkeypatch, verb, name, text,
                            fragments):
    path = _write(files, name, text)
    if LIMIT in fragments:  # neither the grid nor the motions are made
        forbid(monkeypatch, (Study, "design_points"), (KanaiTajimi, "generate"))
        if name.startswith(("deep", "bomb")):  # nor is the document built
            forbid(monkeypatch, (tomllib, "loads"), (yaml, "safe_load"))
    out = tmp_path / "out"
    argv = ["study", verb, path] + (["--out", out, "--quiet", "--no-plot"]
                                    if verb == "run" else [])
    code, _, err, peak = run_cli(capsys, argv, limited=LIMIT in fragments)
    assert_refused(code, err, fragments)
    assert peak < REFUSAL_PEAK_BYTES
    assert not out.exists()  # refused before anything is written


def test_study_file_size_is_limited(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("HPAMD_MAX_STUDY_KB", "4")
    path = _write(tmp_path, "big.toml", GOOD_STUDY + "#" * 8192 + "\n")
    code, _, err, _ = run_cli(capsys, ["study", "validate", path])
    assert_refused(code, err, ["big.toml", "KB", LIMIT, "HPAMD_MAX_STUDY_KB"])


def test_max_cases_lets_a_study_through(capsys, tmp_path):
    # 3 design points x 1 record; refused at --max-cases 2, accepted at 3.
    path = _write(tmp_path, "three.toml", study_text(("r_paper = [1e-6]",
                                                      "r_paper = [1e-6, 2e-6, 3e-6]")))
    code, _, err, _ = run_cli(capsys, ["study", "validate", path, "--max-cases", "2"])
    assert_refused(code, err, ["3 cases", "limit of 2 cases", "--max-cases"])
    code, out, err, _ = run_cli(capsys, ["study", "validate", path, "--max-cases", "3"])
    assert code == 0, err
    assert "3 cases" in out


STUDY_OPTION_CASES = [
    (["--timeout", "nan", "--scheduler", "tcp://127.0.0.1:1"], ["--timeout", "nan"]),
    (["--timeout", "-1", "--scheduler", "tcp://127.0.0.1:1"], ["--timeout", "-1"]),
    (["--timeout", "inf", "--scheduler", "tcp://127.0.0.1:1"], ["--timeout", "inf"]),
    (["--timeout", "0", "--scheduler", "tcp://127.0.0.1:1"], ["--timeout", "positive"]),
    (["--timeout", "2"], ["--timeout", "--scheduler"]),
    (["--scheduler", "bogus"], ["--scheduler", "bogus"]),
    (["--scheduler", ""], ["--scheduler"]),
    (["--scheduler", "tcp://"], ["--scheduler", "tcp://"]),
    (["--workers", "0", "--scheduler", "processes"], ["--workers", "0"]),
    (["--workers", "-2", "--scheduler", "processes"], ["--workers", "-2"]),
    (["--workers", "two", "--scheduler", "processes"], ["--workers", "two"]),
    (["--workers", "3"], ["--workers", "--scheduler"]),
    (["--workers", "3", "--scheduler", "local"], ["--workers", "--scheduler"]),
    (["--max-cases", "0"], ["--max-cases", "0"]),
    (["--max-cases", "-5"], ["--max-cases", "-5"]),
    (["--max-cases", "many"], ["--max-cases", "many"]),
    (["--out", ""], ["--out"]),
]


@pytest.mark.parametrize("options, fragments", STUDY_OPTION_CASES,
                         ids=[" ".join(o) for o, _ in STUDY_OPTION_CASES])
def test_study_run_option_refused(capsys, tmp_path, options, fragments):
    path = _write(tmp_path, "good.toml", GOOD_STUDY)
    out = tmp_path / "out"
    argv = ["study", "run", path, "--quiet", "--no-plot"]
    if "--out" not in options:
        argv += ["--out", out]
    code, _, err, _ = run_cli(capsys, argv + options)
    assert_refused(code, err, fragments)
    assert not out.exists()


@pytest.mark.parametrize("command", [["study", "run", "good.toml", "--quiet"], ["reproduce"],
                                     ["fmu", "build"]], ids=lambda c: " ".join(c[:2]))
def test_an_out_that_is_a_user_file_is_refused_and_kept(capsys, tmp_path, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, "good.toml", GOOD_STUDY)
    user_file = _write(tmp_path, "notes.txt", "mine\n")
    code, _, err, _ = run_cli(capsys, command + ["--out", user_file])
    assert_refused(code, err, ["notes.txt"])
    assert user_file.read_text(encoding="utf-8") == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.toml", "notes.txt"]


# --- the API ----------------------------------------------------------------------

def _elcentro():
    return cd.load_record("elcentro")


def _design():
    return cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)


NAN, INF = math.nan, math.inf

#: (id, callable, exception type, fragments of the message)
API_CASES = [
    ("model alpha nan", lambda: cd.HPAMDModel(alpha=NAN), ValueError, ["alpha"]),
    ("model alpha 0", lambda: cd.HPAMDModel(alpha=0), ValueError, ["alpha"]),
    ("model mass inf", lambda: cd.HPAMDModel(mass=INF), ValueError, ["mass"]),
    ("model mass -1", lambda: cd.HPAMDModel(mass=-1), ValueError, ["mass"]),
    ("model coupling", lambda: cd.HPAMDModel(coupling="loose"), ValueError, ["coupling"]),
    ("design r nan", lambda: cd.design_controller(cd.HPAMDModel(), r=NAN), ValueError,
     ["r"]),
    ("design r_paper -1", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=-1),
     ValueError, ["r"]),
    ("design dt nan", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, dt=NAN),
     ValueError, ["dt"]),
    ("design dt 0", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, dt=0),
     ValueError, ["dt"]),
    ("design dt 1e300", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7,
                                                     dt=1e300), ValueError, ["dt", "1e+300"]),
    ("design dt 1e-7", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, dt=1e-7),
     ValueError, ["dt", "1e-07", "HPAMD_MAX_SAMPLE_RATE_HZ"]),
    ("model mass subnormal", lambda: cd.HPAMDModel(mass=1e-320), ValueError,
     ["mass", "not finite"]),
    ("design lam nan", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, lam=NAN),
     ValueError, ["lam"]),
    ("design tol -1", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7, tol=-1),
     ValueError, ["tol"]),
    ("design feedback", lambda: cd.design_controller(cd.HPAMDModel(), r_paper=6e-7,
                                                     feedback="full"),
     ValueError, ["feedback"]),
    ("motion dt nan", lambda: cd.GroundMotion("m", NAN, [0.0, 1.0]), ValueError, ["dt"]),
    ("motion dt 0", lambda: cd.GroundMotion("m", 0.0, [0.0, 1.0]), ValueError, ["dt"]),
    ("motion accel nan", lambda: cd.GroundMotion("m", 0.01, [0.0, NAN]), ValueError,
     ["accel"]),
    ("motion accel inf", lambda: cd.GroundMotion("m", 0.01, [INF, 0.0]), ValueError,
     ["accel"]),
    ("motion one sample", lambda: cd.GroundMotion("m", 0.01, [1.0]), ValueError,
     ["accel", "2 samples"]),
    ("motion 2-d", lambda: cd.GroundMotion("m", 0.01, [[1.0, 2.0]]), ValueError, ["accel"]),
    ("motion duration overflow", lambda: cd.GroundMotion("m", 1e308, [0.0, 1.0, 0.0]),
     ValueError, ["dt", "duration"]),
    ("motion accel huge", lambda: cd.GroundMotion("m", 0.01, [0.0, 1e307]), ValueError,
     ["accel", "limit"]),
    ("resample dt nan", lambda: cd.resample(_elcentro(), NAN), ValueError, ["dt"]),
    ("resample dt -1", lambda: cd.resample(_elcentro(), -1), ValueError, ["dt"]),
    ("resample dt 1e-9", lambda: cd.resample(_elcentro(), 1e-9), ValueError,
     ["dt", LIMIT, "HPAMD_MAX_STEPS"]),
    ("resample dt long", lambda: cd.resample(_elcentro(), 100.0), ValueError,
     ["dt", "longer"]),
    ("resample not a record", lambda: cd.resample([0.0, 1.0], 0.01), ValueError,
     ["record"]),
    ("scale pga nan", lambda: cd.scale_to_pga(_elcentro(), NAN), ValueError, ["pga"]),
    ("scale pga 0", lambda: cd.scale_to_pga(_elcentro(), 0), ValueError, ["pga"]),
    ("scale pga 5e-324", lambda: cd.scale_to_pga(_elcentro(), 5e-324), ValueError,
     ["pga", "5e-324"]),
    ("scale pga 1e-320", lambda: cd.scale_to_pga(_elcentro(), 1e-320), ValueError,
     ["pga", "1e-320"]),
    ("scale pga 1e300", lambda: cd.scale_to_pga(_elcentro(), 1e300), ValueError,
     ["pga", LIMIT]),
    ("scale zero record", lambda: cd.scale_to_pga(cd.GroundMotion("z", 0.01, [0.0, 0.0]),
                                                  0.3), ValueError, ["zero"]),
    ("load unknown", lambda: cd.load_record("taft"), ValueError, ["taft"]),
    ("load units", lambda: cd.load_record("elcentro", units="furlongs"), ValueError,
     ["units"]),
    ("modes evaluation", lambda: cd.closed_loop_modes(_design(), "exact"), ValueError,
     ["evaluation"]),
    ("simulate evaluation", lambda: cd.simulate(_design(), _elcentro(), "exact"),
     ValueError, ["evaluation"]),
    ("simulate not a record", lambda: cd.simulate(_design(), [0.0, 1.0]), ValueError,
     ["record"]),
    ("kt s0 nan", lambda: KanaiTajimi(s0=NAN), ValueError, ["s0"]),
    ("kt s0 huge", lambda: KanaiTajimi(s0=1e300), ValueError, ["s0"]),
    ("kt omega inf", lambda: KanaiTajimi(s0=1.0, omega_g=INF), ValueError, ["omega_g"]),
    ("kt zeta 0", lambda: KanaiTajimi(s0=1.0, zeta_g=0.0), ValueError, ["zeta_g"]),
    ("kt duration huge", lambda: KanaiTajimi(s0=1.0, duration=1e9), ValueError,
     ["duration", LIMIT, "HPAMD_MAX_STEPS"]),
    ("kt dt tiny", lambda: KanaiTajimi(s0=1.0, dt=1e-9), ValueError,
     ["dt", LIMIT, "HPAMD_MAX_STEPS"]),
    ("kt seed -1", lambda: KanaiTajimi(s0=1.0, seed=-1), ValueError, ["seed"]),
    ("kt seed float", lambda: KanaiTajimi(s0=1.0, seed=1.5), ValueError, ["seed"]),
    ("kt count huge", lambda: KanaiTajimi(s0=1.0).generate(10 ** 9), ValueError,
     ["motions", LIMIT, "HPAMD_MAX_SAMPLES"]),
    ("kt index -1", lambda: KanaiTajimi(s0=1.0).generate([-1]), ValueError, ["indices"]),
    ("envelope kind", lambda: Envelope(kind="boxcar"), ValueError, ["envelope"]),
    ("envelope rise nan", lambda: Envelope(kind="amin-ang", rise=NAN), ValueError,
     ["rise"]),
    ("envelope plateau", lambda: Envelope(kind="amin-ang", rise=5, plateau_end=1),
     ValueError, ["plateau_end"]),
]


@pytest.mark.parametrize("call, exc, fragments", [c[1:] for c in API_CASES],
                         ids=[c[0] for c in API_CASES])
def test_api_refuses(call, exc, fragments):
    limited = LIMIT in fragments
    if limited:
        tracemalloc.start()
    try:
        with pytest.raises(exc) as info:
            call()
    finally:
        if limited:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert peak < REFUSAL_PEAK_BYTES, f"{peak / 2 ** 20:.0f} MiB traced"
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_the_catalogue_is_large_enough():
    cli = len(CLI_CASES) + 2 * len(RECORD_FILES) + 2 * len(STUDY_CASES) \
        + len(STUDY_OPTION_CASES)
    assert cli + len(API_CASES) >= 150


def test_good_inputs_still_pass(capsys, tmp_path):
    # The counterpart of the catalogue: the values next to the refused ones work.
    for argv in (["modal", "--r-paper", "6e-7", "--delay", "0.01", "--json"],
                 ["modal", "--alpha", "4", "--dt", "0.005", "--json"],
                 ["table2", "--dt", "0.01", "--json"]):
        code, out, err, _ = run_cli(capsys, argv)
        assert code == 0, (argv, err)
    path = _write(tmp_path, "good.toml", GOOD_STUDY)
    code, out, err, _ = run_cli(capsys, ["study", "validate", path])
    assert code == 0, err
    assert "1 cases" in out or "1 case" in out
    rec = cd.scale_to_pga(_elcentro(), 0.5)
    assert rec.pga / cd.STANDARD_GRAVITY == pytest.approx(0.5, rel=1e-12)
    assert np.all(np.isfinite(rec.accel))


# --- sizes of buildings, before any matrix or design --------------------------------

def shear_file(folder, n, *, mass=1000.0, stiffness=2e6, name=None, keys="full"):
    """A uniform shear building of ``n`` floors (SI), roof first, with its AMD."""
    path = folder / (name or f"shear{n}.toml")
    lines = [f'name = "shear {n}"', f"mass = [{', '.join([repr(mass)] * n)}]"]
    if keys == "full":
        lines += [f"storey_stiffness = [{', '.join([repr(stiffness)] * n)}]",
                  f"damping_ratios = [{', '.join(['0.02'] * n)}]"]
    lines += ["[amd]", "floor = 1", "alpha = 4.0", "mass = 40.0"]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


#: (argv, the structure file's floors, fragments): refused before the design.
STRUCTURE_SIZE_CASES = [
    (["modal", "--r-paper", "6e-7"], 3000, ["3000 floors", "limit of 500", "HPAMD_MAX_FLOORS"]),
    (["simulate", "--r-paper", "6e-7"], 3000, ["3000 floors", LIMIT, "HPAMD_MAX_FLOORS"]),
    (["fmu", "build", "--r-paper", "6e-7"], 3000, ["3000 floors", LIMIT, "HPAMD_MAX_FLOORS"]),
    (["cosim", "--r-paper", "6e-7"], 3000, ["3000 floors", LIMIT, "HPAMD_MAX_FLOORS"]),
    (["study", "validate"], 3000, ["3000 floors", LIMIT, "HPAMD_MAX_FLOORS"]),
    (["modal", "--r-paper", "6e-7"], 100_000, ["100000 floors", LIMIT, "HPAMD_MAX_FLOORS"]),
    # Within the toolbox's limit, over the FMUs' fixed 60 degrees of freedom.
    (["fmu", "build", "--r-paper", "6e-7"], 500, ["--structure", "501 degrees of freedom",
                                                  "maximum of 60", "HPAMD_MAX_DOF"]),
    (["cosim", "--r-paper", "6e-7"], 500, ["501 degrees of freedom", "maximum of 60"]),
    (["fmu", "build", "--r-paper", "6e-7"], 60, ["61 degrees of freedom", "maximum of 60"]),
]


@pytest.mark.parametrize("argv, floors, fragments", STRUCTURE_SIZE_CASES,
                         ids=[f"{' '.join(a[:2])} {n} floors" for a, n, _ in
                              STRUCTURE_SIZE_CASES])
def test_a_building_too_large_is_refused_before_the_design(capsys, tmp_path, monkeypatch,
                                                           argv, floors, fragments):
    monkeypatch.chdir(tmp_path)
    path = shear_file(tmp_path, floors, keys="mass" if floors > 3000 else "full")
    # Neither the gain nor the building's matrices (diag of the masses) are made.
    forbid(monkeypatch, (gain_module, "design_controller"))
    if floors > 500:
        forbid(monkeypatch, (np, "diag"))
    if argv[0] == "study":
        study = _write(tmp_path, "tall.toml", study_text(
            ("alpha = [4]", f'alpha = [4]\nbuilding = ["{path.name}"]')))
        argv = argv + [study]
    else:
        argv = argv + ["--structure", path.name, "--out", "fmus"] if argv[0] == "fmu" else \
            argv + ["--structure", path.name]
    code, _, err, peak = run_cli(capsys, argv, limited=floors <= 3000)
    assert_refused(code, err, fragments)
    assert peak < REFUSAL_PEAK_BYTES
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [path.name] + (["tall.toml"] if argv[0] == "study" else []))


def test_matrix_memory_limit_of_a_building(capsys, tmp_path, monkeypatch):
    # 400 floors within the floors limit; their three matrices (3.84 MB) over 1 MB.
    monkeypatch.setenv("HPAMD_MAX_MATRIX_MB", "1")
    path = shear_file(tmp_path, 400)
    forbid(monkeypatch, (gain_module, "design_controller"), (np, "diag"))
    code, _, err, _ = run_cli(capsys, ["modal", "--r-paper", "6e-7", "--structure", path])
    assert_refused(code, err, ["shear400.toml", "3.84 MB", "limit of 1 MB",
                               "HPAMD_MAX_MATRIX_MB"])


def test_a_study_whose_loops_exceed_the_matrix_memory_is_refused(capsys, tmp_path,
                                                                  monkeypatch):
    # 1,000 design points of a 200-floor building: 3 x 1000 x 403² float64 = 3.9 GB.
    path = shear_file(tmp_path, 200)
    study = _write(tmp_path, "loops.toml", study_text(
        ("alpha = [4]", f'alpha = {{linspace = [1, 4], num = 10}}\nbuilding = ["{path.name}"]'),
    ).replace("r_paper = [1e-6]", "r_paper = {geomspace = [1e-7, 1e-5], num = 100}"))
    forbid(monkeypatch, (Study, "design_points"), (gain_module, "design_controller"))
    for verb in ("validate", "run"):
        out = tmp_path / "out"
        extra = ["--out", out, "--quiet"] if verb == "run" else []
        code, _, err, peak = run_cli(capsys, ["study", verb, study] + extra, limited=True)
        expected = 3 * 1000 * (2 * 201 + 1) ** 2 * 8 / 1e6
        assert_refused(code, err, ["loops.toml", "[grid]", f"{expected:g} MB",
                                   "1000 design points", "HPAMD_MAX_MATRIX_MB"])
        assert peak < REFUSAL_PEAK_BYTES
        assert not out.exists()


def test_the_peak_grid_is_limited_in_the_api_too():
    from control_design.intersample import intersample_history

    resp = cd.simulate(_design(), _elcentro())
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as info:
            intersample_history(resp, 10 ** 6)  # 3.1e9 samples of 12 states: 300 GB
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "HPAMD_MAX_STEPS" in str(info.value) and "peak_step" in str(info.value)
    assert peak < REFUSAL_PEAK_BYTES


# --- results that cannot be poisoned ----------------------------------------------------

def _chunk_files(out):
    return sorted((out / "chunks").glob("chunk-*.parquet"))


def _edit_chunk(path, edit):
    """Rewrite a chunk file as a user (or a disk) might: the values, the keys, the checksum."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    metric = "roof_displacement_peak_m"
    values = table.column(metric).to_numpy().copy()
    meta = table.schema.metadata
    if edit == "nan":
        values[0] = np.nan
    elif edit == "finite":
        values[0] *= 1.5
    elif edit == "tiny":
        values[0] = np.nextafter(values[0], np.inf)  # one unit in the last place
    table = table.set_column(table.column_names.index(metric), metric, pa.array(values))
    table = table.replace_schema_metadata(meta)  # the stored checksum, now stale
    if edit == "no checksum":
        table = table.replace_schema_metadata(None)
    elif edit == "forged":  # a NaN with a checksum made for it: caught as non-finite
        from control_design.sweep.results import chunk_table

        values[0] = np.nan
        cols = {k: table.column(k).to_numpy() for k in table.column_names if k != "case_key"}
        table = chunk_table(table.column("case_key").to_pylist(), cols | {metric: values})
    pq.write_table(table, path)


@pytest.mark.parametrize("edit", ["nan", "finite", "tiny", "no checksum"])
def test_an_edited_chunk_is_computed_again_and_said_so(capsys, tmp_path, edit):
    path = _write(tmp_path, "good.toml", GOOD_STUDY)
    out = tmp_path / "out"
    argv = ["study", "run", path, "--out", out, "--quiet", "--no-plot", "--json"]
    code, first, err, _ = run_cli(capsys, argv)
    assert code == 0, err
    clean = (out / "results.csv").read_bytes()
    chunks = _chunk_files(out)  # the controlled case's and the bare frame's
    for chunk in chunks:
        _edit_chunk(chunk, edit)
    code, again, err, _ = run_cli(capsys, argv)
    assert code == 0, err
    notes = [ln for ln in err.splitlines() if ln.startswith("hpamd: note: ")]
    assert len(notes) == len(chunks), err
    for chunk, note in zip(chunks, notes, strict=True):
        assert chunk.name in note and "checksum" in note and "computed again" in note
    # Every case computed again: the table equals the first run's byte for byte,
    # and the new chunks match their checksums (a third run reuses them silently).
    doc = json.loads(again)
    assert doc["reused"] == 0 and doc["computed"] == json.loads(first)["computed"]
    assert (out / "results.csv").read_bytes() == clean
    code, third, err, _ = run_cli(capsys, argv)
    assert code == 0 and "note" not in err, err
    assert json.loads(third)["computed"] == 0


def test_a_forged_non_finite_chunk_is_an_error_naming_the_case(capsys, tmp_path):
    path = _write(tmp_path, "good.toml", GOOD_STUDY)
    out = tmp_path / "out"
    argv = ["study", "run", path, "--out", out, "--quiet", "--no-plot"]
    assert run_cli(capsys, argv)[0] == 0
    before = (out / "results.csv").read_bytes()
    for chunk in _chunk_files(out):
        _edit_chunk(chunk, "forged")
    code, _, err, _ = run_cli(capsys, argv)
    assert_refused(code, err, ["roof_displacement_peak_m", "not finite", "El Centro"])
    assert (out / "results.csv").read_bytes() == before  # nothing replaced


# --- output folders that stay where the user said -----------------------------------------

def test_a_study_name_does_not_steer_the_default_output(capsys, tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for name in ("../escaped", str(tmp_path / "absolute")):
        path = _write(work, "s.toml", study_text(('name = "catalogue"', f'name = "{name}"')))
        code, _, err, _ = run_cli(capsys, ["study", "run", path, "--quiet", "--no-plot"])
        assert_refused(code, err, ["s.toml:2", "[study] name", "plain name"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]
    assert sorted(p.name for p in work.iterdir()) == ["s.toml"]


@pytest.fixture
def fast_reproduce(monkeypatch):
    """``hpamd reproduce`` with one section that writes a figure (the real run takes minutes)."""
    from control_design.report import document

    def sections(parts, out, progress, workers, time_scale):
        (out / "figures").mkdir()
        (out / "figures" / "fig1.png").write_bytes(b"png")
        return ["# Reproduction\n"]

    monkeypatch.setattr(document, "_run_sections", sections)


@pytest.fixture
def fast_builds(monkeypatch):
    """``hpamd fmu build`` whose two FMUs are written as text (the real build compiles C)."""
    from hpamd_fmu import build

    def fmu(out, *args, **kwargs):
        out.write_text("fmu", encoding="utf-8")
        return out, ()

    monkeypatch.setattr(build, "_controller", fmu)
    monkeypatch.setattr(build, "_structure", fmu)


#: Each output kind: (argv writing it into folder W, its lock path, its temporaries'
#: names a user may also have, the links a run must refuse), all relative to W.
OUTPUT_KINDS = {
    "reproduce": (["reproduce", "--out", "rep", "--quiet", "--workers", "1"], ".rep.lock",
                  [".rep.mine.tmp", ".rep.mine.old"], ["rep"]),
    "study": (["study", "run", "good.toml", "--out", "st", "--quiet", "--no-plot"],
              ".st.lock", ["st/.results.csv.mine.tmp", "st/chunks/.chunk-0.parquet.mine.tmp"],
              ["st/chunks", "st/results.csv"]),
    "fmu build": (["fmu", "build", "--out", "fm"], ".fm.lock",
                  ["fm/.HPAMDController.fmu.mine.tmp", "fm/.HPAMDStructure.fmu.mine.tmp"],
                  ["fm/HPAMDController.fmu"]),
    "history": (["simulate", "--history", "h.csv"], None, [".h.csv.mine.tmp"], ["h.csv"]),
    "docs": (["reproduce", "--out", "rep", "--quiet", "--workers", "1", "--update-docs",
              "docs/R.md"], "docs/.figures.lock",
             ["docs/.R.md.mine.tmp", "docs/figures/.fig1.png.mine.tmp"],
             ["docs/figures", "docs/R.md"]),
}


def _prepare_kind(tmp_path, monkeypatch, kind):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, "good.toml", GOOD_STUDY)
    (tmp_path / "docs").mkdir()
    return OUTPUT_KINDS[kind]


def _tree(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


@pytest.mark.parametrize("kind", sorted(OUTPUT_KINDS))
def test_a_users_files_named_like_temporaries_survive_two_runs(capsys, tmp_path, monkeypatch,
                                                               fast_reproduce, fast_builds,
                                                               kind):
    argv, _, theirs, _ = _prepare_kind(tmp_path, monkeypatch, kind)
    code, _, err, _ = run_cli(capsys, argv)  # the first run makes the folders
    assert code == 0, err
    for name in theirs:  # then a user's files of the temporaries' own patterns
        path = tmp_path / name
        if name.endswith(".old"):
            path.mkdir()
            (path / "keep.txt").write_text("mine", encoding="utf-8")
        else:
            path.write_text("mine", encoding="utf-8")
    code, _, err, _ = run_cli(capsys, argv)  # replaces its outputs, and removes its .old
    assert code == 0, err
    for name in theirs:
        path = tmp_path / name
        kept = path / "keep.txt" if name.endswith(".old") else path
        assert kept.read_text(encoding="utf-8") == "mine", name
    # Nothing of the toolbox's own is left: every hidden temporary is the user's.
    leftovers = [n for n in _tree(tmp_path)
                 if any(part.startswith(".") and part.endswith((".tmp", ".old", ".lock"))
                        for part in n.split("/"))
                 and not any(n == t or n.startswith(f"{t}/") for t in theirs)]
    assert leftovers == []


@pytest.mark.parametrize("kind", sorted(k for k, v in OUTPUT_KINDS.items() if v[1]))
def test_a_link_named_like_the_lock_is_refused_not_followed(capsys, tmp_path, monkeypatch,
                                                            fast_reproduce, fast_builds, kind):
    argv, lock, _, _ = _prepare_kind(tmp_path, monkeypatch, kind)
    target = tmp_path / "elsewhere" / "created-by-the-lock"
    target.parent.mkdir()
    link = tmp_path / lock
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(target)
    before = _tree(tmp_path)
    code, _, err, _ = run_cli(capsys, argv)
    assert_refused(code, err, [link.name, "symbolic link"])
    assert not target.exists() and link.is_symlink()
    if kind != "docs":  # the docs are written after the report, whose folder is new
        assert _tree(tmp_path) == before


@pytest.mark.parametrize("kind, link", [(k, ln) for k, v in sorted(OUTPUT_KINDS.items())
                                        for ln in v[3]])
def test_a_link_where_an_output_goes_is_refused_not_followed(capsys, tmp_path, monkeypatch,
                                                             fast_reproduce, fast_builds, kind,
                                                             link):
    argv, _, _, _ = _prepare_kind(tmp_path, monkeypatch, kind)
    code, _, err, _ = run_cli(capsys, argv)  # a first run: the outputs are the toolbox's
    assert code == 0, err
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "precious.txt").write_text("mine", encoding="utf-8")
    path = tmp_path / link
    if path.is_dir():
        import shutil

        shutil.rmtree(path)
    else:
        path.unlink()
    path.symlink_to(target)
    code, _, err, _ = run_cli(capsys, argv)
    assert_refused(code, err, [path.name, "symbolic link" if kind != "reproduce" else "not a"])
    assert _tree(target) == ["precious.txt"]
    assert (target / "precious.txt").read_text(encoding="utf-8") == "mine"


def test_a_users_file_named_like_the_lock_is_refused_and_kept(capsys, tmp_path, monkeypatch,
                                                              fast_builds):
    monkeypatch.chdir(tmp_path)
    lock = _write(tmp_path, ".fm.lock", "my notes\n")
    code, _, err, _ = run_cli(capsys, ["fmu", "build", "--out", "fm"])
    assert_refused(code, err, [".fm.lock", "not written by hpamd"])
    assert lock.read_text(encoding="utf-8") == "my notes\n"
    assert not (tmp_path / "fm").exists()


def test_a_linked_manifest_owns_nothing(capsys, tmp_path, monkeypatch, fast_builds):
    # A manifest that is a link to a document listing a user's FMU as the toolbox's:
    # read as listing nothing, so the user's FMU is refused, not replaced.
    from control_design.files import MANIFEST_NAME

    monkeypatch.chdir(tmp_path)
    (tmp_path / "fm").mkdir()
    theirs = _write(tmp_path / "fm", "HPAMDController.fmu", "their own")
    forged = _write(tmp_path, "forged.json", json.dumps(
        {"files": ["HPAMDController.fmu", "HPAMDStructure.fmu"]}))
    (tmp_path / "fm" / MANIFEST_NAME).symlink_to(forged)
    code, _, err, _ = run_cli(capsys, ["fmu", "build", "--out", "fm"])
    assert_refused(code, err, ["HPAMDController.fmu", "not written by hpamd"])
    assert theirs.read_text(encoding="utf-8") == "their own"
    assert json.loads(forged.read_text(encoding="utf-8"))["files"][0] == "HPAMDController.fmu"


# --- messages ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [["study", "run", "good.toml", "--quiet", "--out"],
                                  ["reproduce", "--out"], ["fmu", "build", "--out"]],
                         ids=lambda a: " ".join(a[:2]))
def test_an_out_under_a_users_file_names_the_option(capsys, tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, "good.toml", GOOD_STUDY)
    _write(tmp_path, "notes.txt", "mine\n")
    forbid(monkeypatch, (gain_module, "design_controller"))
    code, _, err, _ = run_cli(capsys, argv + ["notes.txt/out"])
    assert_refused(code, err, ["--out", "notes.txt", "is a file"])
    assert "Errno" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.toml", "notes.txt"]


def test_a_manifest_that_is_a_folder_is_named(capsys, tmp_path, monkeypatch, fast_builds):
    from control_design.files import MANIFEST_NAME

    monkeypatch.chdir(tmp_path)
    (tmp_path / "fm" / MANIFEST_NAME).mkdir(parents=True)
    code, _, err, _ = run_cli(capsys, ["fmu", "build", "--out", "fm"])
    assert_refused(code, err, [MANIFEST_NAME, "is a folder"])
    assert "Errno" not in err


def test_fmu_build_json_lists_every_written_file_by_role(capsys, tmp_path, monkeypatch,
                                                          fast_builds):
    monkeypatch.chdir(tmp_path)
    code, out, err, _ = run_cli(capsys, ["fmu", "build", "--out", "fm", "--json"])
    assert code == 0, err
    doc = json.loads(out)
    files = {role: Path(p).resolve() for role, p in doc["files"].items()}
    written = {p.resolve() for p in (tmp_path / "fm").iterdir()}
    assert set(files.values()) == written  # every file, none twice, nothing else
    assert files["controller_fmu"].name == "HPAMDController.fmu"
    assert files["structure_fmu"].name == "HPAMDStructure.fmu"
    assert doc["structure"] is None  # the structure *file* (none given), as elsewhere
    assert doc["warnings"] == []


# --- plausibility: warnings, not refusals -------------------------------------------------

def _warnings(err):
    return [ln[len("hpamd: warning: "):] for ln in err.splitlines()
            if ln.startswith("hpamd: warning: ")]


def test_modes_above_the_nyquist_frequency_are_warned_about(capsys, tmp_path):
    # A frame typed in tonnes (1 t per floor read as 1 kg): a uniform shear building's
    # modes are w_j = 2 sqrt(k/m) sin((2j-1) pi / (2(2n+1))), the highest far above
    # the 50 Hz Nyquist frequency of dt = 0.01 s.
    n, m, k = 5, 1.0, 2e7
    path = shear_file(tmp_path, n, mass=m, stiffness=k)
    code, out, err, _ = run_cli(capsys, ["modal", "--structure", path, "--r-paper", "6e-7",
                                         "--mass", "0.04", "--json"])
    assert code == 0, err
    top = 2 * math.sqrt(k / m) * math.sin((2 * n - 1) * math.pi / (2 * (2 * n + 1)))
    (nyquist,) = [w for w in _warnings(err) if "Nyquist" in w]
    assert "5 of its 5 modes" in nyquist and "50 Hz" in nyquist
    assert f"highest {top / (2 * math.pi):.4g} Hz" in nyquist
    assert json.loads(out)["warnings"] == _warnings(err)


#: (argv, fragments of one warning): accepted (exit 0), warned about on stderr and in JSON.
WARNING_CASES = [
    (["modal", "--dt", "10"], ["--dt = 10 s", "above 0.1 s"]),
    (["modal", "--dt", "10"], ["closed loop is unstable"]),
    (["modal", "--dt", "10"], ["Nyquist", "0.05 Hz"]),
    (["simulate", "--pga", "40"], ["--pga = 40 g", "above 3 g"]),
    (["modal", "--alpha", "1e300", "--r-paper", "6e-7"], ["alpha = 1e+300", "above 100"]),
    (["modal", "--alpha", "0.05", "--r-paper", "1e-3"], ["alpha = 0.05", "below 0.1"]),
    (["modal", "--mass", "2e7", "--r-paper", "6e-7"], ["mass = 2e+07 kg", "above 1e+07"]),
]


@pytest.mark.parametrize("argv, fragments", WARNING_CASES, ids=[" ".join(a) + f" {f[0]}"
                                                                 for a, f in WARNING_CASES])
def test_implausible_input_is_warned_about(capsys, argv, fragments):
    code, out, err, _ = run_cli(capsys, argv + ["--json"])
    assert code == 0, err
    found = [w for w in _warnings(err) if all(f in w for f in fragments)]
    assert len(found) == 1, err
    assert found[0] in json.loads(out)["warnings"]


def test_the_paper_frame_gives_no_warning(capsys):
    for argv in (["modal", "--json"], ["simulate", "--json"], ["simulate", "--pga", "3",
                                                               "--json"]):
        code, out, err, _ = run_cli(capsys, argv)
        assert code == 0 and err == "" and json.loads(out)["warnings"] == [], (argv, err)


# --- kept designs that cannot be poisoned ---------------------------------------------------

def test_a_kept_design_changed_after_it_was_kept_is_designed_again():
    # A design kept by the gain's store, then its kept gain overwritten in place (as a
    # caller holding the kept arrays could): the next request designs again and returns
    # the gain of a fresh design, never the changed one.
    from control_design.kept import KeptResults

    store = gain_module._DESIGNS
    model = cd.HPAMDModel(alpha=2.5)
    first = cd.design_controller(model, r_paper=7e-7)
    (key,) = [k for k, v in store._values.items() if np.array_equal(v.gain, first.gain)]
    store._values[key].gain[...] = 0.0  # the kept copy, poisoned
    before = store.mismatches
    again = cd.design_controller(cd.HPAMDModel(alpha=2.5), r_paper=7e-7)
    assert store.mismatches == before + 1
    np.testing.assert_array_equal(again.gain, first.gain)  # designed anew, bit for bit
    # The store in general: a changed array is never returned.
    kept = KeptResults(1 << 20)
    value = (np.arange(4.0), np.eye(2))
    kept.put(("k", 1.0), value)
    assert kept.get(("k", 1.0)) is value
    value[1][0, 1] = 1e-300
    assert kept.get(("k", 1.0)) is None and len(kept) == 0 and kept.nbytes == 0


#: (study file edit, fragments of one warning of ``study validate`` and ``study run``).
STUDY_WARNING_CASES = [
    (('kind = "elcentro"', 'kind = "elcentro"\npga = [0.4, 5]'), ["#1 pga = 5 g", "above 3 g"]),
    (('name = "catalogue"', 'name = "catalogue"\ndt = 0.2'), ["[study] dt = 0.2 s",
                                                             "above 0.1 s"]),
    (("alpha = [4]", "alpha = [4, 500]"), ["[grid] alpha = 500", "above 100"]),
    (('name = "catalogue"', 'name = "catalogue"\ndt = 0.05'), ["'paper'", "Nyquist", "10 Hz",
                                                              "[study] dt"]),
]


@pytest.mark.parametrize("edit, fragments", STUDY_WARNING_CASES,
                         ids=[f[0] for _, f in STUDY_WARNING_CASES])
def test_implausible_study_values_are_warned_about(capsys, tmp_path, edit, fragments):
    path = _write(tmp_path, "w.toml", study_text(edit))
    code, _, err, _ = run_cli(capsys, ["study", "validate", path])
    assert code == 0, err
    assert len([w for w in _warnings(err) if all(f in w for f in fragments)]) == 1, err
    assert all(w.startswith(str(path)) for w in _warnings(err))
