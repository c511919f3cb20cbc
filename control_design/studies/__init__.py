"""Pure computations behind each figure and table of the reproduction."""

from .alpha import CURVE_KEYS, AlphaStudy, alpha_study
from .baselines import BaselineStudy, baseline_study
from .delay import DelaySweep, delay_sweep
from .drift import DriftStudy, drift_study
from .efficiency import (
    DEFAULT_R_GRID,
    FIGURE4_CONFIGS,
    FIGURE7_CONFIGS,
    FIGURE11_CONFIGS,
    Configuration,
    EfficiencyCurve,
    efficiency_curves,
    force_matched_reductions,
)
from .frequency_response import closed_loop_frequency_system, transfer_functions
from .paper_cases import paper_case_designs, paper_case_responses, paper_numbers
from .robustness import (
    NOISE_LEVELS,
    ROBUSTNESS_ERROR,
    RobustnessStudy,
    robustness_study,
)
from .sri_account import SRI_VARIANTS, DampingBound, damping_bound, sri_variants
from .table2 import (
    SWEEP_DTS,
    TABLE2_DAMPING_ATOL,
    TABLE2_FREQUENCY_RTOL,
    Table2Case,
    dt_study,
    table2_cases,
)
from .table2_readings import B1_READINGS, best_reading, table2_readings
from .time_factor import TimeFactorSweep, figure_key_numbers, time_factor_sweep
from .time_scale import Reading, ReadingResult, intersample_roof_accel, readings_study

__all__ = ["AlphaStudy", "alpha_study", "CURVE_KEYS", "BaselineStudy", "baseline_study",
           "DelaySweep", "delay_sweep", "DriftStudy", "drift_study", "Configuration",
           "EfficiencyCurve", "DEFAULT_R_GRID", "FIGURE4_CONFIGS", "FIGURE7_CONFIGS",
           "FIGURE11_CONFIGS", "efficiency_curves", "paper_case_designs",
           "paper_case_responses", "closed_loop_frequency_system", "transfer_functions",
           "force_matched_reductions", "paper_numbers", "RobustnessStudy", "robustness_study",
           "NOISE_LEVELS", "ROBUSTNESS_ERROR", "TABLE2_FREQUENCY_RTOL", "TABLE2_DAMPING_ATOL",
           "Table2Case", "table2_cases", "dt_study", "SWEEP_DTS", "SRI_VARIANTS", "DampingBound",
           "damping_bound", "sri_variants", "B1_READINGS", "best_reading", "table2_readings",
           "Reading", "ReadingResult", "TimeFactorSweep", "figure_key_numbers",
           "intersample_roof_accel", "readings_study", "time_factor_sweep"]
