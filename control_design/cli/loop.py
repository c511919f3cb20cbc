"""Delay, limits, centring and model-error options of ``hpamd modal`` and ``hpamd simulate``.

``--delay``/``--design`` choose the delayed law, ``--centring`` (or
``--amd-stiffness``/``--amd-damping``) the centring device the gain is
designed with, ``--perturb`` the frame the nominal design is evaluated on,
``--limits`` and ``--noise`` the actuator and the sensors of ``simulate``.
JSON keys: docs/LIMITS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..actuator import LIMIT_PRESETS, ActuatorLimits, limits_from_name
from ..constants import DELAY_LAWS

if TYPE_CHECKING:  # the models load when a command runs, not to parse its options
    from ..gain import GainDesign
    from ..laws import DelayedLaw
    from ..model import HPAMDModel
    from ..perturb import Perturbation

__all__ = ["applied_text", "add_loop_arguments", "LoopSetup", "loop_from_args",
           "centring_from_args", "limits_with_force",
           "loop_json", "single_amd"]


def add_loop_arguments(parser: argparse.ArgumentParser, simulate: bool = False,
                       delay: bool = True, fmu: bool = False) -> None:
    """Add the delay, centring, model-error and limits options.

    ``simulate`` adds ``--limits``, ``--force-limit``, ``--noise``, ``--seed``;
    ``fmu`` (``hpamd fmu build``, ``hpamd cosim``) adds ``--limits`` and
    ``--force-limit`` with the same default (no limit) and meaning;
    ``delay=False`` leaves ``--delay`` to the co-simulation options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    simulate : bool, default False
        Whether to add the options of ``hpamd simulate``.
    delay : bool, default True
        Whether to add ``--delay``.
    fmu : bool, default False
        Whether to add the limits options of the FMU commands.
    """
    g = parser.add_argument_group("delay, centring, model errors and limits")
    if delay:
        cosim_default = "" if simulate else ", and 1 ms for --evaluation cosim"
        g.add_argument("--delay", type=float, default=None, metavar="TAU",
                       help=f"computation/actuation delay τ in s (>= 0; default 0"
                            f"{cosim_default}): the command computed at t_k acts from "
                            f"t_k + τ")
    g.add_argument("--design", choices=DELAY_LAWS, default="paper", dest="law",
                   help="paper: the eq. (18) gain as designed; delay-aware: plus the "
                        "commands in flight, u_k = G (y_k + Σ D Λ_j u_(k-j))")
    g.add_argument("--centring", metavar="HZ[,ZETA]", default=None, dest="centring",
                   help="centring spring (and damper) between mass and roof: the mass "
                        "block alone at HZ with damping ratio ZETA; the gain is "
                        "designed with it")
    # The former spelling, kept for scripts: hidden, warns.
    g.add_argument("--centering", metavar="HZ[,ZETA]", dest="centring",
                   action=DeprecatedAlias, new="--centring", help=argparse.SUPPRESS)
    g.add_argument("--amd-stiffness", type=float, default=None, metavar="K_A",
                   help="centring spring K_a in N/m (instead of --centring)")
    g.add_argument("--amd-damping", type=float, default=None, metavar="C_A",
                   help="centring damper C_a in N·s/m (instead of --centring)")
    g.add_argument("--perturb", metavar="SPEC", default=None,
                   help="evaluate the nominal design on a frame with storey errors: "
                        "k=E,c=E (fractions, e.g. k=0.2,c=-0.2) or one per storey, "
                        "roof first: k=E/E/.../E from the storey just below the roof "
                        "to the storey on the ground")
    if fmu or simulate:
        # One default and meaning everywhere: no limit unless asked for.
        modelled = ("force limit and the structure FMU's end stops at ±7.5 cm of the "
                    "piston (the FMUs have no valve flow limit)" if fmu else
                    "1.5 t, ±7.5 cm, 0.33 m/s at the piston (docs/LIMITS.md)")
        g.add_argument("--limits", choices=tuple(LIMIT_PRESETS), default="none",
                       help=f"actuator limits: mts244 = the MTS 244.11's {modelled}; "
                            "none: no limit (default)")
        g.add_argument("--force-limit", type=float, default=None, metavar="N",
                       help="actuator force saturation in N, in place of the --limits "
                            "preset's (inf for none); default: the preset's, 14709.975 N "
                            "(1.5 t) for mts244, none for none")
    if simulate:
        g.add_argument("--noise", type=float, default=None, metavar="RMS",
                       help="white sensor noise on both velocities, RMS in m/s")
        g.add_argument("--seed", type=int, default=None,
                       help="seed of --noise (default 0)")


class DeprecatedAlias(argparse.Action):
    """An option's former spelling: stores the value and warns once on stderr."""

    def __init__(self, option_strings, dest, new: str, **kwargs) -> None:
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"hpamd: warning: {option_string} is deprecated; use {self.new}",
              file=sys.stderr)
        setattr(namespace, self.dest, values)


def centring_from_args(args: argparse.Namespace, model: HPAMDModel) -> HPAMDModel:
    """``model`` with the centring device of the options (unchanged without).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    model : HPAMDModel
        The model without the device.

    Returns
    -------
    HPAMDModel
    """
    from ..centring import centered_model, parse_centering

    spec = getattr(args, "centring", None)
    ka, ca = getattr(args, "amd_stiffness", None), getattr(args, "amd_damping", None)
    if spec is not None:
        if ka is not None or ca is not None:
            raise ValueError("give --centring or --amd-stiffness/--amd-damping, not both")
        f, zeta = parse_centering(spec)
        return centered_model(model, f, zeta)
    if ka is not None or ca is not None:
        return centered_model(model, stiffness=ka, damping=ca)
    return model


@dataclass
class LoopSetup:
    """What the options describe: the design, the loop it runs in, the plant.

    Attributes
    ----------
    design : GainDesign
        The design on the nominal (centred) model.
    evaluated : GainDesign
        The same gain on the perturbed frame.
    law : DelayedLaw or None
        The discrete law with its delay; None without delay.
    delay : float
        Loop delay (s).
    law_kind : str
        ``"paper"`` or ``"delay-aware"``.
    perturbation : Perturbation
        Relative errors of the frame's storeys.
    limits : ActuatorLimits, optional
        The actuator's limits; None for none.
    """

    design: GainDesign  # designed on the nominal (centred) model
    evaluated: GainDesign  # the same gain on the perturbed frame
    law: DelayedLaw | None  # None: no delay, the plain evaluations
    delay: float
    law_kind: str
    perturbation: Perturbation
    limits: ActuatorLimits | None = None

    @property
    def bare_model(self) -> HPAMDModel:
        """The uncontrolled frame the response is compared with (no centring device)."""
        m = self.evaluated.model  # each AMD on its floor, its centring device removed
        return m.replaced(amds=[dataclasses.replace(a, stiffness=0.0, damping=0.0)
                                for a in m.amds])


def single_amd(model: HPAMDModel, name: str):
    """``model.<name>`` (``alpha``, ``mass``, ...) of its single AMD; None for several
    (their values are in the JSON's ``amds`` list).

    Parameters
    ----------
    model : HPAMDModel
        The model.
    name : str
        The AMD attribute.

    Returns
    -------
    float or None
    """
    return getattr(model, name) if model.n_amds == 1 else None


def limits_with_force(limits: ActuatorLimits | None,
                      force_limit: float | None) -> ActuatorLimits | None:
    """``limits`` with its force replaced by ``--force-limit`` (``None``: unchanged; inf: none).

    Parameters
    ----------
    limits : ActuatorLimits or None
        The limits of ``--limits``.
    force_limit : float or None
        The ``--force-limit`` (N).

    Returns
    -------
    ActuatorLimits or None
    """
    if force_limit is None:
        return limits
    force = None if math.isinf(force_limit) else float(force_limit)
    if limits is None:
        return None if force is None else ActuatorLimits(force_n=force, name="force")
    return dataclasses.replace(limits, force_n=force, name=f"{limits.name}+force")


def loop_from_args(args: argparse.Namespace, design: GainDesign) -> LoopSetup:
    """Build the :class:`LoopSetup` of the options for a designed gain.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    design : GainDesign
        The designed gain.

    Returns
    -------
    LoopSetup
    """
    from ..laws import law_for
    from ..perturb import Perturbation, evaluate_on, parse_perturbation, perturbed_model

    delay = 0.0 if args.delay is None else float(args.delay)
    if delay < 0:
        raise ValueError(f"delay must be non-negative, got {delay}")
    try:  # a per-storey list has one value per storey of the building
        pert = Perturbation() if args.perturb is None else parse_perturbation(
            args.perturb, design.model.n_floors)
    except ValueError as exc:
        raise ValueError(f"--perturb: {exc}") from None
    evaluated = evaluate_on(design, perturbed_model(design.model, pert))
    use_law = delay > 0 or args.law != "paper"
    law = law_for(design, delay, args.law) if use_law else None
    limits = limits_with_force(limits_from_name(getattr(args, "limits", None) or "none"),
                               getattr(args, "force_limit", None))
    return LoopSetup(design=design, evaluated=evaluated, law=law, delay=delay,
                     law_kind=args.law, perturbation=pert, limits=limits)


def applied_text(setup: LoopSetup, time_scale: float, noise: float | None = None) -> str:
    """One line: the delay, law, centring, model errors, limits, noise and time scale applied.

    Parameters
    ----------
    setup : LoopSetup
        The loop of the options.
    time_scale : float
        The record's time scale (dimensionless).
    noise : float, optional
        RMS of the sensor noise (m/s).

    Returns
    -------
    str
    """
    m = setup.design.model
    parts = [f"delay {setup.delay:g} s" + (f" ({setup.law_kind} law)" if setup.law else ""),
             "centring " + ("; ".join(f"K_a = {a.stiffness:g} N/m, C_a = {a.damping:g} N·s/m"
                                      for a in m.amds if a.stiffness or a.damping) or "none"),
             "model errors " + ("none" if setup.perturbation.is_nominal
                                else setup.perturbation.label()),
             "limits " + ("none" if setup.limits is None else
                          f"{setup.limits.name} ({_limits_text(setup.limits)})")]
    if noise is not None:
        parts.append(f"sensor noise {noise:g} m/s RMS")
    parts.append(f"time scale {time_scale:g}")
    return "applied: " + ", ".join(parts)


def _limits_text(limits: ActuatorLimits) -> str:
    items = [("force", limits.force_n, "N"), ("stroke", limits.stroke_m, "m"),
             ("velocity", limits.velocity_m_s, "m/s")]
    return ", ".join(f"{k} {v:g} {u}" for k, v, u in items if v is not None) or "none"


def loop_json(setup: LoopSetup) -> dict:
    """The JSON keys every command adds for the options (docs/LIMITS.md).

    Parameters
    ----------
    setup : LoopSetup
        The loop of the options.

    Returns
    -------
    dict
    """
    m = setup.design.model
    doc = {
        "delay_s": setup.delay,
        "design_law": setup.law_kind,
        # One number per command in flight; a k x k matrix each for k actuators.
        "command_gains": [] if setup.law is None else
        np.asarray(setup.law.command_gains, float).tolist(),
        "centring": {"amd_stiffness_n_m": single_amd(m, "amd_stiffness"),
                      "amd_damping_n_s_m": single_amd(m, "amd_damping")},
        # One value per storey of this building (a uniform error fits any).
        "perturbation": dict(zip(("stiffness", "damping"),
                                 (v.tolist() for v in setup.perturbation.for_storeys(m.n_floors)),
                                 strict=True)),
    }
    return doc
