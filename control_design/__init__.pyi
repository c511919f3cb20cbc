"""The public names of :mod:`control_design`, each loaded on first use (``lazy.attach_stub``)."""

from .constants import DEFAULT_DT as DEFAULT_DT
from .constants import PAPER_AMD_MASS_KG as PAPER_AMD_MASS_KG
from .constants import PAPER_CASES as PAPER_CASES
from .constants import STANDARD_GRAVITY as STANDARD_GRAVITY
from .constants import TABLE_II as TABLE_II
from .constants import kgf_to_newton as kgf_to_newton
from .constants import newton_to_kgf as newton_to_kgf
from .constants import r_paper_to_si as r_paper_to_si
from .constants import r_si_to_paper as r_si_to_paper
from .discretize import FOHMatrices as FOHMatrices
from .discretize import foh_matrices as foh_matrices
from .discretize import foh_statespace as foh_statespace
from .discretize import zoh_matrices as zoh_matrices
from .evaluation import evaluate as evaluate
from .exceptions import (
    GainConvergenceError as GainConvergenceError,
)
from .gain import GainDesign as GainDesign
from .gain import design_controller as design_controller
from .gain import instantaneous_optimal_gain as instantaneous_optimal_gain
from .histories import BatchResponse as BatchResponse
from .histories import ResponseHistory as ResponseHistory
from .histories import TimeHistory as TimeHistory
from .hysteresis import Hysteresis as Hysteresis
from .hysteretic_response import simulate_hysteretic as simulate_hysteretic
from .loops import EVALUATIONS as EVALUATIONS
from .loops import closed_loop_initial_state as closed_loop_initial_state
from .loops import closed_loop_matrix as closed_loop_matrix
from .loops import closed_loop_statespace as closed_loop_statespace
from .loops import foh_closed_loop as foh_closed_loop
from .loops import zoh_closed_loop as zoh_closed_loop
from .metrics import (
    peak_metrics as peak_metrics,
)
from .model import (
    HPAMDModel as HPAMDModel,
)
from .modes import ModalAnalysis as ModalAnalysis
from .modes import Mode as Mode
from .modes import closed_loop_modes as closed_loop_modes
from .modes import modal_analysis as modal_analysis
from .modes import uncontrolled_modes as uncontrolled_modes
from .records import GroundMotion as GroundMotion
from .records import as_record as as_record
from .records import load_record as load_record
from .records import resample as resample
from .records import scale_time as scale_time
from .records import scale_to_pga as scale_to_pga
from .response import batch_metrics as batch_metrics
from .response import response_metrics as response_metrics
from .response import simulate as simulate
from .response import simulate_batch as simulate_batch
from .response import simulate_history as simulate_history
from .response_data import (
    Response as Response,
)
