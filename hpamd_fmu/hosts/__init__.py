"""Co-simulation hosts of the HP-AMD FMUs: same inputs, same result object.

* ``fmpy``: :class:`~hpamd_fmu.hosts.fmpy_master.FMPyMaster`, the project's
  fixed-step Jacobi master on fmpy's ``FMU2Slave``;
* ``container``: Renault's FMU container run by ``fmpy.simulate_fmu``
  (Jacobi or Gauss-Seidel);
* ``libcosim``: the Open Simulation Platform's libcosim (Jacobi);
* ``ecos``: Ecos (``ecospy``), a native C++ engine, from an SSP description
  (Jacobi).

:func:`run_host` dispatches by name; :func:`hpamd_fmu.hosts.ssp_master.run_ssp`
runs an SSP package (``HPAMD.ssp``) as it is in the fmpy master, Ecos or libcosim.
"""

from __future__ import annotations

import numpy as np

from ._common import HOST_SCHEMES, RECORDED_OUTPUTS, CosimError, CosimResult
from .container import container_available, run_container
from .ecos import ecos_available, run_ecos
from .libcosim import libcosim_available, run_libcosim

__all__ = ["CosimResult", "CosimError", "RECORDED_OUTPUTS", "HOST_SCHEMES", "HOSTS",
           "run_host", "host_unavailable"]

HOSTS = tuple(HOST_SCHEMES)


def host_unavailable(host: str) -> str | None:
    """Why ``host`` cannot run on this machine (None: it can).

    Parameters
    ----------
    host : {"fmpy", "container", "libcosim", "ecos"}

    Returns
    -------
    str or None
        The reason, naming the package to install.
    """
    if host == "fmpy":
        return None
    if host == "container":
        return container_available()
    if host == "libcosim":
        return libcosim_available()
    if host == "ecos":
        return ecos_available()
    raise ValueError(f"host must be one of {', '.join(HOSTS)}; got {host!r}")


def run_host(host: str, controller_fmu, structure_fmu, ground, step: float,
             scheme: str = "jacobi", controller_values=None) -> CosimResult:
    """Co-simulate with one host.

    Parameters
    ----------
    host : {"fmpy", "container", "libcosim", "ecos"}
    controller_fmu, structure_fmu : path
    ground : array_like, shape (n,)
        Ground acceleration ``w_j`` (m/s²) held over ``[t_j, t_{j+1})``.
    step : float
        Communication step h (s).
    scheme : str
        ``"jacobi"``, or ``"gauss-seidel"`` for the container.
    controller_values : dict, optional
        Controller parameters (e.g. ``{"delay": 0.001}``).

    Returns
    -------
    CosimResult
        The recorded histories, the ground acceleration played among them.
    """
    if host not in HOST_SCHEMES:
        raise ValueError(f"host must be one of {', '.join(HOSTS)}; got {host!r}")
    if scheme not in HOST_SCHEMES[host]:
        raise ValueError(f"host {host!r} supports scheme(s) {', '.join(HOST_SCHEMES[host])}; "
                         f"got {scheme!r}")
    if host == "fmpy":
        from .fmpy_master import FMPyMaster

        result = FMPyMaster(controller_fmu, structure_fmu, controller_values).run(ground, step)
    elif host == "container":
        result = run_container(controller_fmu, structure_fmu, ground, step, scheme,
                               controller_values)
    elif host == "ecos":
        result = run_ecos(controller_fmu, structure_fmu, ground, step, controller_values)
    else:
        result = run_libcosim(controller_fmu, structure_fmu, ground, step, controller_values)
    if result.ground is None:  # the record the host played: the result's input
        result.ground = np.asarray(ground, dtype=float)
    return result
