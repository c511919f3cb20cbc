"""The command line and the API share every default (the API's signatures are the reference)."""

from __future__ import annotations

import inspect

import pytest
from helpers import subcommand_parsers

from control_design import HPAMDModel
from control_design.cli import build_parser
from control_design.gain import DesignOptions
from control_design.records import load_record
from control_design.report import reproduce
from control_design.response import simulate


def _defaults(function) -> dict:
    return {name: p.default for name, p in inspect.signature(function).parameters.items()
            if p.default is not inspect.Parameter.empty}


MODEL = _defaults(HPAMDModel.__init__)
DESIGN = DesignOptions()
#: Option -> the API's default for it.
API_DEFAULTS = {
    "--alpha": MODEL["alpha"], "--mass": MODEL["mass"], "--coupling": MODEL["coupling"],
    "--dt": DESIGN.dt, "--feedback": DESIGN.feedback, "--lam": DESIGN.lam,
    "--tol": DESIGN.tol, "--max-iter": DESIGN.max_iter,
}
SUBCOMMANDS = dict(subcommand_parsers(build_parser()))


@pytest.mark.parametrize("flag", list(API_DEFAULTS))
def test_design_options_default_to_the_api(flag):
    seen = {path: a.default for path, p in SUBCOMMANDS.items() for a in p._actions
            if flag in a.option_strings}
    assert seen, flag
    assert set(seen.values()) == {API_DEFAULTS[flag]}, seen


def test_command_defaults_are_the_functions_defaults():
    def default(path, dest):
        return next(a.default for a in SUBCOMMANDS[path]._actions if a.dest == dest)

    assert default(("reproduce",), "workers") == _defaults(reproduce)["workers"]
    assert default(("reproduce",), "time_scale") == _defaults(reproduce)["time_scale"]
    assert default(("simulate",), "evaluation") == _defaults(simulate)["evaluation"]
    assert default(("simulate",), "time_scale") == _defaults(load_record)["time_scale"]
    from hpamd_fmu.build import DEFAULT_STEP

    assert default(("cosim",), "step") == default(("fmu", "build"), "step") == DEFAULT_STEP
