"""``hpamd simulate`` on a structure file with ``[hysteresis]``: the yielding building's response.

The gain is designed on the building at its initial stiffness (JSON
``gain_model``); the loop options keep their meaning, the actuator's force,
stroke and flow limits (``--limits``, ``--force-limit``) included
(docs/HYSTERESIS.md).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from .common import CLIError

__all__ = ["structure_hysteresis", "HystereticRun", "hysteretic_run", "hysteretic_lines",
           "add_substeps_argument"]


def add_substeps_argument(parser: argparse.ArgumentParser) -> None:
    """``--substeps M``: the hysteretic integrator's substeps per controller sample.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    """
    from ..hysteretic_response import DEFAULT_SUBSTEPS

    parser.add_argument("--substeps", type=int, default=DEFAULT_SUBSTEPS, metavar="M",
                        help="a structure file with [hysteresis]: substeps of the "
                             "integrator per sample, Δt / M (docs/HYSTERESIS.md)")


def structure_hysteresis(args: argparse.Namespace):
    """The ``[hysteresis]`` of ``--structure`` (None: a linear building or no file).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    Hysteresis or None
    """
    path = getattr(args, "structure", None)
    if path is None:
        return None
    from ..building_file import load_building

    return load_building(path).hysteresis


@dataclass
class HystereticRun:
    """A hysteretic building's response, its uncontrolled one and their metrics.

    Attributes
    ----------
    response : HystereticHistory
        The controlled building.
    uncontrolled : HystereticHistory
        The same building with its AMDs free.
    metrics : dict
        :func:`~control_design.hysteretic_response.hysteretic_response_metrics`.
    json : dict
        What ``--json`` adds: the law, substeps, the gain's model, the engine.
    """

    response: object
    uncontrolled: object
    metrics: dict
    json: dict


def hysteretic_run(args: argparse.Namespace, setup, record, hysteresis,
                   noise=None) -> HystereticRun:
    """The responses ``hpamd simulate`` reports for a hysteretic building.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``--evaluation``, ``--peak-step``, ``--substeps``).
    setup : LoopSetup
        The command's loop (:func:`control_design.cli.loop.loop_from_args`):
        the evaluated design, its law and limits, the bare model.
    record : GroundMotion
        The ground motion.
    hysteresis : Hysteresis
        The storeys' law.
    noise : ndarray, optional
        Sensor noise at the samples.

    Returns
    -------
    HystereticRun

    Raises
    ------
    CLIError
        An option a hysteretic building does not take, or a diverging run.
    """
    from ..hysteretic_response import (
        DivergenceError,
        hysteretic_response_metrics,
        simulate_hysteretic,
    )

    if getattr(args, "evaluation", "zoh") != "zoh":
        raise CLIError("--evaluation: a hysteretic building runs the sampled-data loop "
                       "(zoh) only")
    if getattr(args, "peak_step", None) is not None:
        raise CLIError("--peak-step: a hysteretic building's peaks are taken at the samples")
    substeps = getattr(args, "substeps", None)
    kwargs = {} if substeps is None else {"substeps": substeps}
    try:
        resp = simulate_hysteretic(setup.evaluated, record, hysteresis, law=setup.law,
                                   limits=setup.limits, noise=noise, **kwargs)
        bare = simulate_hysteretic(None, resp.record, hysteresis, model=setup.bare_model,
                                   dt=setup.design.dt, **kwargs)
    except DivergenceError as exc:
        raise CLIError(str(exc)) from None
    except ValueError as exc:
        text = str(exc)
        for prefix, flag in (("limits:", "--limits"), ("substeps", "--substeps")):
            if text.startswith(prefix):
                raise CLIError(f"{flag}: {text.removeprefix(prefix).lstrip(': ')}") from None
        raise
    doc = {"hysteresis": hysteresis.as_dict(), "substeps": resp.substeps,
           "gain_model": "initial stiffness",
           "engine": resp.extra["engine"]}
    return HystereticRun(resp, bare, hysteretic_response_metrics(resp, bare), doc)


def hysteretic_lines(run: HystereticRun) -> list[str]:
    """The text lines ``hpamd simulate`` adds for a hysteretic building.

    Parameters
    ----------
    run : HystereticRun
        The responses and their metrics.

    Returns
    -------
    list of str
    """
    c, u = run.metrics["controlled"], run.metrics["uncontrolled"]

    def row(label, key, scale=1.0, fmt="{:.2f}"):
        return (f" {label}: " + ", ".join(fmt.format(scale * v) for v in c[key])
                + "  (uncontrolled " + ", ".join(fmt.format(scale * v) for v in u[key]) + ")")

    return [f" hysteresis {run.json['hysteresis']['model']}, {run.json['substeps']} substeps "
            f"per sample; gain designed on the initial stiffness",
            row("ductility, storey 1..n", "ductility"),
            row("hysteretic energy, storey 1..n (J)", "hysteretic_energy_j", fmt="{:.1f}"),
            row("residual drift, storey 1..n (mm)", "residual_drift_m", 1e3),
            f" yielded storeys: {c['yielded_storeys']} (uncontrolled {u['yielded_storeys']})"]
