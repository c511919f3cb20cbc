"""Progress off a terminal: a few plain lines, no carriage returns."""

from __future__ import annotations

from helpers import run_main

from control_design.cli import main
from control_design.progress import PlainProgress, progress_bar
from control_design.report import document


def test_a_bar_off_a_terminal_is_a_few_plain_lines(capsys):
    bar = progress_bar(1000, "cases", unit="case")  # pytest's stderr is not a terminal
    assert isinstance(bar, PlainProgress)
    with bar:
        for _ in range(1000):
            bar.update()
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    # started, 25 %, 50 %, 75 %, done: five lines for a thousand updates.
    assert [line.split(": ", 1)[1].split(" ")[0] for line in lines] == [
        "started,", "25%", "50%", "75%", "done,"]
    assert lines[-1].startswith("cases: done, 1000 case in ")


def test_a_disabled_bar_prints_nothing(capsys):
    bar = progress_bar(10, "x", enabled=False)
    bar.update(10)
    bar.close()
    assert capsys.readouterr().err == ""


def _first(results, out):
    return "a\n"


def _second(results, out):
    return "b\n"


def test_reproduce_reports_each_section_in_plain_lines(tmp_path, capfd, monkeypatch):
    monkeypatch.setattr(document, "SECTIONS", [document.Section(_first),
                                               document.Section(_second)])
    # One worker: the sections one after the other, so the lines in order.
    code, _, err = run_main(main, ["reproduce", "--out", str(tmp_path / "o"), "--workers", "1"],
                            capfd)
    assert code == 0
    assert "\r" not in err
    assert [line for line in err.splitlines() if "section" in line] == [
        "hpamd: reproduce: section 1/2: first",
        next(line for line in err.splitlines() if line.startswith(
            "hpamd: reproduce: section 1/2: first done in ")),
        "hpamd: reproduce: section 2/2: second",
        next(line for line in err.splitlines() if line.startswith(
            "hpamd: reproduce: section 2/2: second done in ")),
    ]
    # Two workers (the default): every section reported once, started before done
    # (the workers write to the process's stderr: capfd, not capsys, sees them).
    code, _, err = run_main(main, ["reproduce", "--out", str(tmp_path / "o")], capfd)
    lines = [line for line in err.splitlines() if "section" in line]
    assert code == 0 and "\r" not in err and len(lines) == 4
    for name in ("1/2: first", "2/2: second"):
        start = lines.index(f"hpamd: reproduce: section {name}")
        assert lines[start + 1:].count(next(x for x in lines if x.startswith(
            f"hpamd: reproduce: section {name} done in "))) == 1
    code, _, err = run_main(main, ["reproduce", "--out", str(tmp_path / "o"), "--quiet"],
                            capfd)
    assert code == 0 and "section" not in err


def test_cosim_reports_its_host(capsys):
    code, _, err = run_main(main, ["cosim", "--duration", "0.5"], capsys)
    assert code == 0, err
    assert "\r" not in err
    assert "hpamd: cosim: running host fmpy (500 steps of 0.001 s)" in err.splitlines()
    assert any(line.startswith("hpamd: cosim: host fmpy done in ") for line in err.splitlines())
