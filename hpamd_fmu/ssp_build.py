"""``HPAMD.ssp``: the built FMUs of a design as one SSP package (``hpamd fmu build --ssp``).

The package holds the ground motion (when given), the structure and the
controller, in that order, connected by name
(:func:`hpamd_fmu.ssp.connect_by_name`), with every parameter of each FMU
in its parameter set: the design's values, which are the FMUs' start values.
FMI 2.0 FMUs make an SSP 1.0 package, FMI 3.0 FMUs an SSP 2.0 one.
"""

from __future__ import annotations

from pathlib import Path

from .ssp import SSPComponent, write_ssp_package

__all__ = ["SSP_FILE", "COMPONENT_NAMES", "write_hpamd_ssp", "ssp_version_of"]

SSP_FILE = "HPAMD.ssp"
#: The components' names in the package (hosts address ``structure.roof_displacement``).
COMPONENT_NAMES = {"ground": "ground", "structure": "structure", "controller": "controller"}


def ssp_version_of(fmi_version: int) -> str:
    """The SSP version of a package of FMI ``fmi_version`` FMUs.

    Parameters
    ----------
    fmi_version : int
        2 or 3.

    Returns
    -------
    str
        ``"1.0"`` for FMI 2.0, ``"2.0"`` for FMI 3.0.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    return "1.0" if fmi_version == 2 else "2.0"


def write_hpamd_ssp(out, built, *, stop_time: float, ground_fmu=None,
                    description: str = "") -> Path:
    """Write the SSP package of a built pair (and ground motion) to ``out``.

    Parameters
    ----------
    out : path
        The ``.ssp`` file (usually ``<folder>/HPAMD.ssp``).
    built : BuiltFMUs
        The pair (:func:`hpamd_fmu.build.build_fmus`); its step is the package's.
    stop_time : float
        The ``DefaultExperiment`` stop time (s): the record's duration.
    ground_fmu : path, optional
        ``HPAMDGroundMotion.fmu``; without it the structure's
        ``ground_acceleration`` is left for the host to set.
    description : str
        The system's description.

    Returns
    -------
    Path
        The package written.
    """
    components = []
    if ground_fmu is not None:
        components.append(SSPComponent(COMPONENT_NAMES["ground"], Path(ground_fmu)))
    components += [SSPComponent(COMPONENT_NAMES["structure"], Path(built.structure)),
                   SSPComponent(COMPONENT_NAMES["controller"], Path(built.controller))]
    return write_ssp_package(out, components, step=built.step, stop_time=stop_time,
                             version=ssp_version_of(built.fmi_version),
                             description=description or "HP-AMD controlled building")
