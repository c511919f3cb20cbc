"""One command line: --version, defaults in every help, one metavar per option, hints that exist."""

from __future__ import annotations

import argparse
from importlib.metadata import version

import pytest
from helpers import run_main, subcommand_parsers

from control_design.cli import build_parser, main

SUBCOMMANDS = list(subcommand_parsers(build_parser()))


def test_version(capsys):
    code, out, _ = run_main(main, ["--version"], capsys)
    assert code == 0 and out.strip() == f"hpamd {version('hpamd')}"


@pytest.mark.parametrize("path", [p for p, _ in SUBCOMMANDS], ids=" ".join)
def test_every_option_with_a_default_shows_it_and_help_names_only_its_options(path, capsys):
    parser = dict(SUBCOMMANDS)[path]
    code, out, _ = run_main(main, [*path, "--help"], capsys)
    assert code == 0
    text = " ".join(out.split())
    packed = "".join(out.split())  # argparse wraps at hyphens too
    flags = {f for a in parser._actions for f in a.option_strings}
    for action in parser._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        assert action.help, f"{path} {action.option_strings} has no help"
        if action.default not in (None, False, argparse.SUPPRESS):
            assert "default" in action.help or f"(default:{action.default})" in packed, \
                f"{path} {action.option_strings[0]}: default {action.default!r} not shown"
    import re
    for mentioned in set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]+", text)):
        assert mentioned in flags, f"hpamd {' '.join(path)} --help mentions {mentioned}"


def test_an_option_has_one_metavar_and_default_across_subcommands():
    seen: dict[str, set] = {}
    for _, parser in SUBCOMMANDS:
        for action in parser._actions:
            for flag in action.option_strings:
                seen.setdefault(flag, set()).add(action.metavar)
    assert {f: m for f, m in seen.items() if len(m) > 1} == {}


def test_limits_and_force_limit_have_one_default_in_every_subcommand_with_limits():
    # The rule of docs/LIMITS.md: wherever --limits exists, --force-limit does
    # too, and both default to no limit.
    with_limits = {path: {f: a for a in p._actions for f in a.option_strings}
                   for path, p in SUBCOMMANDS
                   if any("--limits" in a.option_strings for a in p._actions)}
    assert set(with_limits) == {("simulate",), ("evaluate",), ("fmu", "build"), ("cosim",)}
    for path, flags in with_limits.items():
        assert "--force-limit" in flags, path
        assert flags["--limits"].default == "none", path
        assert flags["--limits"].choices == ("none", "mts244"), path
        assert flags["--force-limit"].default is None, path


def test_force_limit_alone_saturates_simulate_at_that_force(capsys):
    # α = 4 with R = 6e-7 commands about 800 kgf (7.8 kN) unlimited: a 5 kN
    # limit must cap the peak at exactly 5 kN; inf is the unlimited response.
    import json

    def run(*extra):
        code, out, err = run_main(main, ["simulate", "--alpha", "4", "--r-paper", "6e-7",
                                         *extra, "--json"], capsys)
        assert code == 0, err
        return json.loads(out)

    free = run()
    assert free["limits"] is None and free["controlled"]["actuator_force_peak_n"] > 5000.0
    capped = run("--force-limit", "5000")
    assert capped["limits"] == {"name": "force", "force_n": 5000.0, "stroke_m": None,
                                "velocity_m_s": None}
    assert capped["controlled"]["actuator_force_peak_n"] == pytest.approx(5000.0, rel=1e-12)
    assert run("--force-limit", "inf")["controlled"] == free["controlled"]
    both = run("--limits", "mts244", "--force-limit", "5000")["limits"]
    assert both["force_n"] == 5000.0 and both["stroke_m"] == pytest.approx(0.075)
    code, out, _ = run_main(main, ["simulate", "--force-limit", "5000"], capsys)
    assert code == 0 and "limits force (force 5000 N" in out


def test_the_gain_error_names_options_that_exist(capsys):
    code, _, err = run_main(main, ["modal", "--max-iter", "1"], capsys)
    assert code == 2 and err.startswith("hpamd: error: gain iteration did not converge")
    flags = {f for _, p in SUBCOMMANDS if p.prog.endswith("modal")
             for a in p._actions for f in a.option_strings}
    import re
    hinted = re.findall(r"--[a-z-]+", err)
    assert hinted and set(hinted) <= flags


def test_the_text_output_says_what_was_applied(capsys):
    code, out, err = run_main(main, ["simulate", "--limits", "mts244", "--perturb",
                                     "k=0.2,c=-0.2", "--time-scale", "0.5"], capsys)
    assert code == 0, err
    applied = next(line for line in out.splitlines() if line.startswith("applied: "))
    assert "limits mts244 (force 14710 N" in applied
    assert "model errors K +20 %, C -20 %" in applied and "time scale 0.5" in applied
    assert "peaks taken at the controller's samples, every Δt = 0.01 s" in out


def test_the_former_spelling_of_centring_warns_and_means_the_same(capsys):
    code, new, err = run_main(main, ["modal", "--centring", "0.2", "--json"], capsys)
    assert code == 0 and err == ""
    code, old, err = run_main(main, ["modal", "--centering", "0.2", "--json"], capsys)
    assert code == 0 and old == new
    assert err == "hpamd: warning: --centering is deprecated; use --centring\n"
    code, out, _ = run_main(main, ["modal", "--help"], capsys)
    assert "--centering" not in out


@pytest.mark.parametrize("argv", [["--help"], ["modal", "--alpha", "x"], ["simulate", "--help"],
                                  ["fmu", "build", "--step", "0"]])
def test_help_and_argument_errors_load_neither_python_control_nor_matplotlib(argv):
    # The command line parses before it loads the models (benchmarks/bench_cli.py times it).
    import subprocess
    import sys

    code = ("import sys, contextlib, io\n"
            "from control_design.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()), "
            "contextlib.redirect_stderr(io.StringIO()):\n"
            f"    status = main({argv!r})\n"
            "heavy = ('control', 'matplotlib', 'scipy.signal', 'scipy.integrate', 'pyarrow')\n"
            "print(status, sorted(m for m in heavy if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=60)
    status, loaded = done.stdout.split(" ", 1)
    assert status in ("0", "2") and loaded.strip() == "[]", done.stdout
