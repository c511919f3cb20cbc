"""HP-AMD control toolbox: the high-performance active mass driver of Wang, Lee
and Chen as python-control models, its instantaneous optimal direct output
feedback, closed-loop analysis and earthquake responses.

Everything is SI; the paper's kgf-based values enter through
:mod:`control_design.constants` (``r_paper_to_si``, ``kgf_to_newton``).

The names below load on first use (PEP 562): importing one module of the
package, e.g. ``control_design.metrics`` from an FMU host, does not load
python-control with all the others.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the same names, for static tools
    from .constants import (
        DEFAULT_DT,
        PAPER_AMD_MASS_KG,
        PAPER_CASES,
        STANDARD_GRAVITY,
        TABLE_II,
        kgf_to_newton,
        newton_to_kgf,
        r_paper_to_si,
        r_si_to_paper,
    )
    from .discretize import FOHMatrices, foh_matrices, foh_statespace, zoh_matrices
    from .evaluation import evaluate
    from .exceptions import GainConvergenceError
    from .gain import GainDesign, design_controller, instantaneous_optimal_gain
    from .hysteresis import Hysteresis
    from .hysteretic_response import simulate_hysteretic
    from .loops import (
        EVALUATIONS,
        closed_loop_initial_state,
        closed_loop_matrix,
        closed_loop_statespace,
        foh_closed_loop,
        zoh_closed_loop,
    )
    from .metrics import peak_metrics
    from .model import HPAMDModel
    from .modes import ModalAnalysis, Mode, closed_loop_modes, modal_analysis, uncontrolled_modes
    from .records import GroundMotion, load_record, resample, scale_time, scale_to_pga
    from .response import (
        BatchResponse,
        Response,
        batch_metrics,
        response_metrics,
        simulate,
        simulate_batch,
    )

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {
    "HPAMDModel": "model",
    "FOHMatrices": "discretize",
    "foh_matrices": "discretize",
    "foh_statespace": "discretize",
    "zoh_matrices": "discretize",
    "GainDesign": "gain",
    "GainConvergenceError": "exceptions",
    "design_controller": "gain",
    "instantaneous_optimal_gain": "gain",
    "EVALUATIONS": "loops",
    "Mode": "modes",
    "ModalAnalysis": "modes",
    "closed_loop_matrix": "loops",
    "closed_loop_modes": "modes",
    "closed_loop_statespace": "loops",
    "closed_loop_initial_state": "loops",
    "foh_closed_loop": "loops",
    "zoh_closed_loop": "loops",
    "modal_analysis": "modes",
    "uncontrolled_modes": "modes",
    "DEFAULT_DT": "constants",
    "PAPER_AMD_MASS_KG": "constants",
    "PAPER_CASES": "constants",
    "STANDARD_GRAVITY": "constants",
    "TABLE_II": "constants",
    "kgf_to_newton": "constants",
    "newton_to_kgf": "constants",
    "r_paper_to_si": "constants",
    "r_si_to_paper": "constants",
    "GroundMotion": "records",
    "load_record": "records",
    "resample": "records",
    "scale_to_pga": "records",
    "scale_time": "records",
    "Response": "response",
    "BatchResponse": "response",
    "simulate": "response",
    "simulate_batch": "response",
    "peak_metrics": "metrics",
    "response_metrics": "response",
    "batch_metrics": "response",
    "Hysteresis": "hysteresis",
    "simulate_hysteretic": "hysteretic_response",
    "evaluate": "evaluation",
}

__all__ = ["HPAMDModel", "FOHMatrices", "foh_matrices", "foh_statespace", "zoh_matrices",
           "GainDesign", "GainConvergenceError", "design_controller", "instantaneous_optimal_gain",
           "EVALUATIONS", "Mode", "ModalAnalysis", "closed_loop_matrix", "closed_loop_modes",
           "closed_loop_statespace", "closed_loop_initial_state", "foh_closed_loop",
           "zoh_closed_loop", "modal_analysis",
           "uncontrolled_modes", "DEFAULT_DT", "PAPER_AMD_MASS_KG", "PAPER_CASES",
           "STANDARD_GRAVITY", "TABLE_II", "kgf_to_newton", "newton_to_kgf", "r_paper_to_si",
           "r_si_to_paper", "GroundMotion", "load_record", "resample", "scale_to_pga", "scale_time",
           "Response",
           "BatchResponse", "simulate", "simulate_batch", "peak_metrics", "response_metrics",
           "batch_metrics", "Hysteresis", "simulate_hysteretic", "evaluate"]


def __getattr__(name: str):
    # Deferred on purpose: python-control and scipy load with the first
    # public name used, not with every submodule import.
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
