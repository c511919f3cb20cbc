"""The HTML page shipped as ``documentation/index.html`` in every FMU."""

from __future__ import annotations

import html

from .resource import RESOURCE_FILE
from .variables import variables_of

__all__ = ["documentation_html"]


def documentation_html(model: str, kind: str, starts: dict, step: float, fmi_version=2,
                       interface=None) -> str:
    """The FMU's ``documentation/index.html``: stepping, errors and variables.

    Parameters
    ----------
    model : str
        ``"HPAMDController"`` or ``"HPAMDStructure"``.
    kind : str
        ``"native"`` or ``"python"``.
    starts : dict
        Variable name -> start value as written in the model description.
    step : float
        The DefaultExperiment step, s.
    fmi_version : int
        2 or 3.
    interface : FMUInterface, optional
        The build's interface; default the paper's pair.

    Returns
    -------
    str
        The HTML page.
    """
    rows = []
    for v in variables_of(model, interface):
        start = starts.get(v.name, "0" if v.causality == "input" else "")
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            v.name, v.causality, v.variability, v.unit or "", start, v.description))
            + "</tr>")
    fmi, status = f"FMI {fmi_version}.0", f"fmi{fmi_version}"
    structure = getattr(interface, "structure", None)
    storeys = ("\n<li>Yielding storeys: one substep of the toolbox's hysteretic integrator "
               "per step up to the build's step (docs/FMU.md, \"Yielding buildings\"); a "
               "step whose storey passes a ductility of 1000 is refused.</li>"
               if model == "HPAMDStructure" and getattr(structure, "storey_outputs", ())
               else "")
    refusal = f"refused steps are {status}{'Error' if fmi_version == 3 else 'Discard'}"
    runs = (f"any {fmi} co-simulation host: no Python needed (C, libc and libm only)"
            if kind == "native" else
            "a host with Python: pythonfmu FMUs run inside the host's Python interpreter")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model}</title></head>
<body>
<h1>{model}</h1>
<p>Part of the HP-AMD toolbox (high-performance active mass driver of Wang, Lee and Chen).
{fmi} co-simulation; kind: {kind}; runs in {runs}.</p>
<h2>Stepping</h2>
<ul>
<li>DefaultExperiment step: {step!r} s (the build's communication step).</li>
<li>Inputs are held over each communication step; no output depends on an input of the
same step (every output's <code>dependencies</code> is empty): a value computed from inputs
set at t appears at t + h.</li>
<li>HPAMDController: any step h that divides <code>dt</code> works, also one that
changes during the run, as long as no step passes a sample instant; another step is refused
with {status}Error and a logged message naming both values.  The command of the sample at
t<sub>k</sub> acts from the first communication point at least max(h, delay) later.</li>
<li>HPAMDStructure: any positive finite step (exact zero-order hold for that step).</li>{storeys}
</ul>
<h2>Errors</h2>
<p>Bad parameters are refused at {status}ExitInitializationMode with {status}Error and a logged
message naming each; a fixed parameter set after initialisation, a bad tunable value
(kept at its last good value), a non-finite input, an unknown value reference and a
corrupt or foreign serialized state are {status}Error with a message (the python kind logs
the same messages; its setters return OK, {refusal}).  The force is always
finite and within &plusmn;force_limit.</p>
<h2>Variables</h2>
<table border="1"><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th>
<th>start</th><th>description</th></tr>
{chr(10).join(rows)}
</table>
<p>Parameters come from <code>resources/{RESOURCE_FILE}</code>, written at build time.</p>
</body></html>
"""
