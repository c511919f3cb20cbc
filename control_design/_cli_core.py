"""Subcommands of the control-design core: ``modal``, ``table2``, ``reproduce``."""

from __future__ import annotations

import argparse

from ._cli_limits import add_loop_arguments, loop_from_args, loop_json
from .cli import (
    add_cosim_loop_arguments,
    add_design_arguments,
    design_from_args,
    modal_table_text,
    print_json,
)
from .closed_loop import EVALUATIONS, closed_loop_modes
from .constants import DEFAULT_SAMPLING_PERIOD

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("modal", help="closed-loop modal table of one design")
    add_design_arguments(p)
    p.add_argument("--evaluation", choices=EVALUATIONS + ("cosim",), default="zoh",
                   help="foh: eq. (20), the paper's idealised law; zoh: sampled "
                        "data (default); continuous: the gain in continuous time; "
                        "cosim: the co-simulated loop (--step, --delay, --scheme)")
    add_cosim_loop_arguments(p, delay=False)  # --delay is add_loop_arguments'
    add_loop_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_modal)

    p = sub.add_parser("table2", help="Table II side by side: paper | foh | zoh | continuous")
    p.add_argument("--dt", type=float, default=DEFAULT_SAMPLING_PERIOD)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_table2)

    p = sub.add_parser("reproduce", help="the main job: every table, figure and the report")
    p.add_argument("--out", default="reproduce-out", help="output folder (replaced atomically)")
    p.add_argument("--update-docs", metavar="PATH", default=None,
                   help="also write the report to PATH (e.g. docs/REPRODUCTION.md)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_reproduce)


def _modal(args: argparse.Namespace) -> int:
    design = design_from_args(args)
    if args.evaluation == "cosim":
        from .constants import DEFAULT_COSIM_DELAY
        from .multirate import cosim_law, multirate_modes

        if args.delay is None:
            args.delay = DEFAULT_COSIM_DELAY
        setup = loop_from_args(args, design)
        # The delay-aware law of a co-simulation is made for its effective delay.
        setup.law = cosim_law(design, args.step, setup.delay, args.scheme, args.law)
        modal = multirate_modes(setup.evaluated, args.step, setup.delay, args.scheme,
                                command_gains=setup.law.command_gains)
    else:
        setup = loop_from_args(args, design)
        if setup.law is not None:
            if args.evaluation != "zoh":
                raise ValueError("--delay and --design delay-aware need --evaluation zoh "
                                 "or cosim (a delayed command is sampled data)")
            from .delay import delayed_modes

            modal = delayed_modes(setup.evaluated, setup.law)
            modal.evaluation = "zoh"
        else:
            modal = closed_loop_modes(setup.evaluated, args.evaluation)
    if args.json:
        doc = modal.as_dict()
        if args.evaluation == "cosim":
            doc.update({k: modal.info[k] for k in ("step", "delay", "effective_delay",
                                                   "scheme", "latency_steps")})
        doc.update(gain=design.gain.ravel().tolist(), outputs=design.outputs,
                   iterations=design.iterations, r_si=design.r,
                   alpha=design.model.alpha, mass=design.model.mass,
                   coupling=design.model.coupling, feedback=design.feedback)
        doc.update(loop_json(setup))
        print_json(doc)
    else:
        print(modal_table_text(design, modal))
        if setup.law is not None:
            print(f" delay τ = {setup.delay:g} s, {setup.law_kind} law, command gains "
                  f"{[round(float(g), 6) for g in setup.law.command_gains]}")
        if not setup.perturbation.is_nominal:
            print(f" evaluated on the perturbed frame: {setup.perturbation.label()}")
    return 0


def _table2(args: argparse.Namespace) -> int:
    from .reproduction import table2_cases, table2_markdown

    cases = table2_cases(dt=args.dt)
    if args.json:
        print_json([{"alpha": c.alpha, "r_paper": c.r_paper,
                     "paper": [{"frequency_hz": f, "damping_ratio": z}
                               for f, z in zip(c.paper_frequencies_hz, c.paper_damping_ratios,
                                               strict=True)],
                     **{ev: c.ours[ev].as_dict()["modes"] for ev in EVALUATIONS}}
                    for c in cases])
    else:
        print(table2_markdown(cases, dt=args.dt), end="")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .report import reproduce

    result = reproduce(args.out, docs_path=args.update_docs, progress=not args.quiet)
    print(f"wrote {result}")
    return 0
