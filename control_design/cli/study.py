"""``hpamd study``: run (or check) a parameter study described by a study file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..files import check_can_create
from ..sweep.size import count_design_points, count_records
from ..work_limits import limit
from .common import CLIError, print_json, warn

__all__ = ["register"]


def register(sub) -> None:
    """Add the command's parser, its options and its handler to ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of ``hpamd``.
    """
    p = sub.add_parser("study", help="parameter studies over designs x ground motions "
                                     "(see docs/STUDIES.md)")
    verbs = p.add_subparsers(dest="study_command", required=True)
    r = verbs.add_parser("run", help="run a study file; resumable into the same output folder")
    r.add_argument("file", help="study file (.toml, or .yaml with PyYAML)")
    r.add_argument("--scheduler", default="local",
                   help="local (in-process, default), processes (a LocalCluster on "
                        "127.0.0.1) or the address of a running dask scheduler "
                        "(tcp://host:8786)")
    r.add_argument("--workers", type=int, default=None,
                   help="worker processes for --scheduler processes (default 2)")
    r.add_argument("--out", default=None,
                   help="output folder (default: <study name>-out); finished cases in "
                        "OUT/chunks are reused")
    r.add_argument("--timeout", type=float, default=None,
                   help="seconds to wait for a scheduler address (default 5)")
    r.add_argument("--no-plot", action="store_true", help="do not write summary.png")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--json", action="store_true", help="print a JSON summary")
    _add_max_cases(r)
    _add_structure(r)
    r.set_defaults(func=_run)

    v = verbs.add_parser("validate", help="check a study file and its records")
    v.add_argument("file", help="study file (.toml, or .yaml with PyYAML)")
    _add_max_cases(v)
    _add_structure(v)
    v.set_defaults(func=_validate)


def _add_structure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--structure", metavar="FILE", default=None,
                   help="structure file (docs/BUILDINGS.md): the study's building when its "
                        "[grid] names none; default: the paper's frame")


def _add_max_cases(p: argparse.ArgumentParser) -> None:
    p.add_argument("--max-cases", type=int, default=None, metavar="N",
                   help=f"refuse a study of more than N cases (default "
                        f"{limit('cases'):g}, or HPAMD_MAX_CASES; docs/WORK_LIMITS.md)")


def _case_count(study) -> str:
    points = count_design_points(study.grid)
    records = sum(count_records(spec, study.base_dir) for spec in study.records) \
        * len(study.grid.get("intensity", [1.0]))
    return f"{points} design points x {records} records = {points * records} cases"


def _run(args: argparse.Namespace) -> int:
    from ..sweep import load_study, run_study  # deferred: see cli/__init__
    from ..sweep.study_table import study_warnings

    study = load_study(args.file, max_cases=args.max_cases, structure=args.structure)
    for text in study_warnings(study):
        warn(text)
    out = args.out if args.out is not None else f"{study.name}-out"
    if Path(out).exists() and not Path(out).is_dir():
        raise CLIError(f"--out {out}: exists and is not a folder")
    check_can_create(Path(out).absolute().parent, "--out")
    if not args.quiet:
        print(f"{study.name}: {_case_count(study)}", file=sys.stderr, flush=True)
    res = run_study(study, out, scheduler=args.scheduler, workers=args.workers,
                    progress=not args.quiet, connect_timeout=args.timeout,
                    plot=not args.no_plot)
    doc = {"study": study.name, "out": str(res.out), "cases": res.n_cases,
           "computed": res.n_computed, "reused": res.n_reused,
           "elapsed_s": res.elapsed, "cases_per_s": res.cases_per_second if res.n_computed
           else None, "files": {k: str(v) for k, v in res.files.items()}}
    if args.json:
        print_json(doc)
    else:
        rate = f", {res.cases_per_second:.0f} cases/s" if res.n_computed else ""
        print(f"{study.name}: {res.n_cases} cases ({res.n_computed} computed, "
              f"{res.n_reused} reused{rate}) -> {res.files['parquet']}")
    return 0


def _validate(args: argparse.Namespace) -> int:
    from ..sweep import load_study
    from ..sweep.study_table import study_warnings

    study = load_study(args.file, max_cases=args.max_cases, structure=args.structure)
    for text in study_warnings(study):
        warn(text)
    records = study.load_records()
    points = study.design_points()
    if not points or not records:  # pragma: no cover - the schema forbids both
        raise CLIError(f"{args.file}: the study has no cases")
    print(f"{args.file}: ok: {len(points)} design points x {len(records)} records = "
          f"{len(points) * len(records)} cases")
    return 0
