"""HP-AMD control toolbox: the high-performance active mass driver of Wang, Lee
and Chen as python-control models, its instantaneous optimal direct output
feedback, closed-loop analysis and earthquake responses.

Everything is SI; the paper's kgf-based values enter through
:mod:`control_design.constants` (``r_paper_to_si``, ``kgf_to_newton``).
"""

from .constants import (
    DEFAULT_SAMPLING_PERIOD,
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
from .exceptions import GainConvergenceError
from .gain import GainDesign, design_controller, instantaneous_optimal_gain
from .loops import (
    EVALUATIONS,
    closed_loop_matrix,
    closed_loop_statespace,
    foh_closed_loop,
    zoh_closed_loop,
)
from .metrics import batch_metrics, peak_metrics, response_metrics
from .model import HPAMDModel
from .modes import (
    ModalAnalysis,
    Mode,
    closed_loop_modes,
    modal_analysis,
    uncontrolled_modes,
)
from .records import GroundMotion, load_record, resample, scale_time, scale_to_pga
from .response import BatchResponse, Response, simulate, simulate_batch

__version__ = "0.1.0"

__all__ = [
    "HPAMDModel",
    "FOHMatrices",
    "foh_matrices",
    "foh_statespace",
    "zoh_matrices",
    "GainDesign",
    "GainConvergenceError",
    "design_controller",
    "instantaneous_optimal_gain",
    "EVALUATIONS",
    "Mode",
    "ModalAnalysis",
    "closed_loop_matrix",
    "closed_loop_modes",
    "closed_loop_statespace",
    "foh_closed_loop",
    "zoh_closed_loop",
    "modal_analysis",
    "uncontrolled_modes",
    "DEFAULT_SAMPLING_PERIOD",
    "PAPER_AMD_MASS_KG",
    "PAPER_CASES",
    "STANDARD_GRAVITY",
    "TABLE_II",
    "kgf_to_newton",
    "newton_to_kgf",
    "r_paper_to_si",
    "r_si_to_paper",
    "GroundMotion",
    "load_record",
    "resample",
    "scale_to_pga",
    "scale_time",
    "Response",
    "BatchResponse",
    "simulate",
    "simulate_batch",
    "peak_metrics",
    "response_metrics",
    "batch_metrics",
]
