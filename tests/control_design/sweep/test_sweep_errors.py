"""Bad study input: each an error naming the file, line and key; nothing written."""

import socket
import time

import pytest

from control_design.cli import main
from control_design.exceptions import StudyError
from control_design.sweep.load import load_study, validate_study
from control_design.sweep.run import run_study
from control_design.sweep.schedulers import SchedulerError

GOOD = """\
[study]
name = "bad-input"

[grid]
r_paper = [1e-6]
alpha = [4]

[[records]]
kind = "elcentro"
"""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_good_file_is_valid(tmp_path):
    assert validate_study(write(tmp_path, GOOD)) == []


@pytest.mark.parametrize("edit, line, fragment", [
    # unknown key in a table: the key, its line
    (("alpha = [4]", "alpha = [4]\nalfa = [2]"), 7, "[grid] alfa: unknown key 'alfa'"),
    (('name = "bad-input"', 'name = "bad-input"\nchunks = 3'), 3, "unknown key 'chunks'"),
    # unknown values
    (("alpha = [4]", 'alpha = [4]\ncoupling = ["papr"]'), 7, "unknown coupling 'papr'"),
    (('kind = "elcentro"', 'kind = "elcentro-1940"'), 9, "unknown record kind"),
    (('name = "bad-input"', 'name = "bad-input"\nevaluation = "exact"'), 3,
     "[study] evaluation: must be one of"),
    (("alpha = [4]", "alpha = [4, -1]"), 6, "must be positive, got -1"),
    (("r_paper = [1e-6]", "r_paper = {geomspace = [1e-6, 1e-7]}"), 5,
     "exactly one of geomspace, linspace and num"),
    (('kind = "elcentro"', 'kind = "elcentro"\npga = "big"'), 10, "[[records]] #1 pga"),
    (('name = "bad-input"', 'name = "bad-input"\nevaluation = "foh"\n[grid.x]'), None, None),
])
def test_bad_keys_and_values_are_named_with_their_line(tmp_path, edit, line, fragment):
    path = write(tmp_path, GOOD.replace(*edit))
    problems = validate_study(path)
    assert problems, "expected a problem"
    if fragment is None:
        return
    hit = [p for p in problems if fragment in p]
    assert hit, problems
    assert hit[0].startswith(f"{path}:{line}: ")


def test_several_problems_are_all_listed(tmp_path):
    text = GOOD.replace("alpha = [4]", "alpha = [0]\nmass = [-5]").replace(
        'kind = "elcentro"', 'kind = "elcentro"\nscale = 2')
    with pytest.raises(StudyError) as info:
        load_study(write(tmp_path, text))
    assert len(info.value.problems) == 3
    assert "alpha" in str(info.value) and "mass" in str(info.value) and "scale" in str(
        info.value)


def test_unknown_metric_and_missing_sections(tmp_path):
    p = validate_study(write(tmp_path, GOOD + '\n[metrics]\nnames = ["sri", "srii"]\n'))
    assert any("unknown metric 'srii'" in x and ":12:" in x for x in p), p
    # A study file written with a former metric name is told the new one.
    p = validate_study(write(tmp_path, GOOD + '\n[metrics]\nnames = ["force_peak_n"]\n'))
    assert any("unknown metric 'force_peak_n' (renamed 'actuator_force_peak_n')" in x
               for x in p), p
    p = validate_study(write(tmp_path, '[grid]\nr = [1e-7]\nalpha = 2\n'))
    assert any("at least one [[records]]" in x for x in p), p
    p = validate_study(write(tmp_path, '[[records]]\nkind = "elcentro"\n'))
    assert any("[grid] table" in x for x in p), p


def test_delay_needs_the_zoh_evaluation(tmp_path):
    text = GOOD.replace('name = "bad-input"', 'name = "bad-input"\nevaluation = "foh"')
    text = text.replace("alpha = [4]", "alpha = [4]\ndelay = [0.0, 0.01]")
    p = validate_study(write(tmp_path, text))
    assert any("[grid] delay" in x and "zoh" in x and ":8:" in x for x in p), p


def test_toml_syntax_error_names_the_line(tmp_path):
    p = validate_study(write(tmp_path, GOOD.replace("alpha = [4]", "alpha = [4")))
    assert len(p) == 1 and "TOML syntax" in p[0] and "line" in p[0]


def test_yaml_study_file_reports_lines(tmp_path):
    text = ("grid:\n  r_paper: [1.0e-6]\n  alpha: [4]\n  alfa: 3\n"
            "records:\n  - kind: elcentro\n")
    p = validate_study(write(tmp_path, text, "study.yaml"))
    assert len(p) == 1 and p[0].startswith(f"{tmp_path / 'study.yaml'}:4: ")


def test_missing_record_file_and_folder(tmp_path):
    text = GOOD + '\n[[records]]\nkind = "file"\npath = "nowhere/a.AT2"\n' \
                  '\n[[records]]\nkind = "folder"\npath = "empty"\n'
    (tmp_path / "empty").mkdir()
    study = load_study(write(tmp_path, text))
    out = tmp_path / "out"
    with pytest.raises(StudyError) as info:
        run_study(study, out, progress=False)
    msg = str(info.value)
    assert "nowhere/a.AT2" in msg and "does not exist" in msg and ":11:" in msg
    assert "no file in" in msg and ":15:" in msg
    assert not out.exists()


def test_malformed_record_names_the_record_file_and_line(tmp_path):
    (tmp_path / "bad.csv").write_text("time,accel_g\n0,0\n0.01,abc\n", encoding="utf-8")
    text = GOOD + '\n[[records]]\nkind = "file"\npath = "bad.csv"\n'
    with pytest.raises(StudyError, match=r"bad\.csv, line 3: not a number"):
        load_study(write(tmp_path, text)).load_records()


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path):
    study = load_study(write(tmp_path, GOOD))
    address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "out"
    t0 = time.monotonic()
    with pytest.raises(SchedulerError, match=address):
        run_study(study, out, scheduler=address, progress=False, connect_timeout=2.0)
    assert time.monotonic() - t0 < 10.0
    assert not out.exists()


def test_bad_scheduler_name():
    from control_design.sweep.schedulers import check_scheduler

    with pytest.raises(ValueError, match="neither 'local', 'processes'"):
        check_scheduler("proceses please")


def test_cli_errors_are_one_line_with_exit_2(tmp_path, capsys):
    path = write(tmp_path, GOOD.replace("alpha = [4]", "alpha = [4]\nalfa = 1"))
    assert main(["study", "run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpamd: error: invalid study") and "alfa" in err[0]
    assert not (tmp_path / "o").exists()
    good = write(tmp_path, GOOD, "good.toml")
    address = f"127.0.0.1:{_closed_port()}"
    assert main(["study", "run", str(good), "--scheduler", address, "--timeout", "1",
                 "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and address in err[0] and "unreachable" in err[0]
    assert not (tmp_path / "o").exists()


def test_cli_run_and_validate(tmp_path, capsys):
    good = write(tmp_path, GOOD)
    assert main(["study", "validate", str(good)]) == 0
    assert "1 design points x 1 records = 1 cases" in capsys.readouterr().out
    out = tmp_path / "run"
    assert main(["study", "run", str(good), "--out", str(out), "--quiet", "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    assert doc["cases"] == 1 and doc["computed"] == 2 and doc["reused"] == 0
    assert (out / "results.parquet").is_file() and (out / "results.csv").is_file()
