"""HP-AMD control toolbox: the high-performance active mass driver of Wang, Lee
and Chen as python-control models, its instantaneous optimal direct output
feedback, closed-loop analysis and earthquake responses.

Everything is SI; the paper's kgf-based values enter through
:mod:`control_design.constants` (``r_paper_to_si``, ``kgf_to_newton``).

The public names are listed once, in ``__init__.pyi``, and load on first use
(:func:`control_design.lazy.attach_stub`): importing one module of the
package, e.g. ``control_design.metrics`` from an FMU host, does not load
python-control with all the others.
"""

from __future__ import annotations

from .lazy import attach_stub

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
