"""The paper's constants, as printed, and their one conversion to SI.

Table I of Wang, Lee and Chen gives the structure in kgf-based units
(kgf·s²/m, kgf·s/m, kgf/m), roof first.  This module is the single source of
truth for those numbers: every other module takes the SI matrices from here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "STANDARD_GRAVITY",
    "N_STOREYS",
    "TABLE_I_MASS_KGF",
    "TABLE_I_STIFFNESS_KGF",
    "TABLE_I_DAMPING_KGF",
    "TABLE_I_FREQUENCIES_HZ",
    "TABLE_I_DAMPING_RATIOS",
    "TABLE_II",
    "PAPER_CASES",
    "PAPER_NUMBERS",
    "PAPER_AMD_MASS_KG",
    "ACTUATOR_CAPACITY_KGF",
    "ACTUATOR_CAPACITY_N",
    "DEFAULT_DT",
    "PAPER_TIME_SCALE",
    "DEFAULT_COSIM_DELAY",
    "DEFAULT_STEP",
    "REPRODUCE_WORKERS",
    "PSI",
    "GALLON_US",
    "ACTUATOR_DYNAMIC_STROKE_M",
    "ACTUATOR_STATIC_STROKE_M",
    "ACTUATOR_PISTON_AREA_M2",
    "ACTUATOR_SUPPLY_PRESSURE_PA",
    "SERVO_VALVE_RATED_FLOW_M3_S",
    "SERVO_VALVE_RATED_DROP_PA",
    "servo_valve_velocity",
    "ACTUATOR_VELOCITY_LIMIT_M_S",
    "structure_matrices_si",
    "kgf_to_newton",
    "newton_to_kgf",
    "r_paper_to_si",
    "r_si_to_paper",
]

#: Standard gravity (m/s²), the factor between kgf and N.
STANDARD_GRAVITY: float = 9.80665

N_STOREYS: int = 5

# Table I, rows and columns ordered roof (5f) first, as printed.
TABLE_I_MASS_KGF = np.diag([82.02, 84.32, 84.32, 84.32, 84.68])  # kgf·s²/m
TABLE_I_STIFFNESS_KGF = np.array(  # kgf/m
    [
        [513553.3, -525459.0, 12804.06, -24463.4, 112196.0],
        [-525459.0, 1059683.0, -637327.0, 141584.6, -121829.0],
        [12804.06, -637327.0, 1231284.0, -733543.0, 49065.2],
        [-24463.4, 141584.6, -733543.0, 1174386.0, -594433.0],
        [112196.0, -121829.0, 49065.2, -594433.0, 1247133.0],
    ]
)
TABLE_I_DAMPING_KGF = np.array(  # kgf·s/m
    [
        [207.53, -293.99, 112.21, 1.1, -20.68],
        [-293.99, 645.65, -468.21, 78.35, 88.75],
        [112.21, -468.21, 674.68, -387.97, 27.05],
        [1.1, 78.35, -387.97, 660.46, -482.53],
        [-20.68, 88.75, 27.05, -482.53, 754.89],
    ]
)
TABLE_I_FREQUENCIES_HZ = np.array([2.77, 9.75, 17.82, 20.55, 27.02])
TABLE_I_DAMPING_RATIOS = np.array([0.0035, 0.0073, 0.0180, 0.050, 0.050])

#: The paper's m_a for Table II and Figures 4-10 (kg).
PAPER_AMD_MASS_KG: float = 400.0

#: Maximum dynamic load of the MTS 244.11 actuator (section 2.1: 1.5 t), in
#: kgf; ``kgf_to_newton`` gives N.
ACTUATOR_CAPACITY_KGF: float = 1500.0

#: The paper's design cases: alpha -> R as printed (kgf-based units).
PAPER_CASES: dict[int, float] = {1: 1e-5, 2: 1e-6, 4: 6e-7}

#: Table II: alpha -> (frequencies in Hz, damping ratios); alpha None is
#: "without control".
TABLE_II: dict[int | None, tuple[np.ndarray, np.ndarray]] = {
    None: (TABLE_I_FREQUENCIES_HZ, TABLE_I_DAMPING_RATIOS),
    1: (np.array([2.69, 9.72, 17.83, 20.55, 27.03]),
        np.array([4.19, 2.47, 2.68, 5.18, 5.06]) / 100),
    2: (np.array([2.18, 8.81, 17.22, 20.33, 27.00]),
        np.array([9.14, 12.80, 9.62, 6.00, 5.58]) / 100),
    4: (np.array([1.49, 7.91, 16.37, 20.21, 26.93]),
        np.array([27.55, 21.34, 13.46, 5.83, 5.85]) / 100),
}

#: The paper's quoted numbers (section 4), SI or fractions, by topic: the one
#: place they are typed; the report's prose formats them from here.
PAPER_NUMBERS = {
    "alpha4_reduction_roof_absolute_acceleration": 0.70,
    "alpha4_reduction_roof_displacement": 0.73,
    "alpha4_reduction_sri": 0.89,
    "alpha4_amd_stroke_m": 0.0259,
    "alpha4_actuator_stroke_m": 0.0065,
    "alpha4_force_kgf": 800.0,
    "power_w": {1: 799.0, 2: 808.0, 4: 410.0},
    "reduction_sri": {1: 0.20, 2: 0.60, 4: 0.89},
    "u_max_kgf": {1: 200.0, 2: 670.0, 4: 800.0},
}

#: The paper does not state its sampling period; 0.01 s reproduces Table II
#: best (see docs/REPRODUCTION.md, "Choice of the sampling period").
DEFAULT_DT: float = 0.01

#: Time scale of the record in the reproduction of the paper's time-domain
#: figures.  The paper does not state it; its structure is a model for a
#: shaking table, and the record's time axis halved (a 1/4-scale model under
#: equal accelerations) gives its stroke-to-force ratio, stroke and forces
#: (docs/REPRODUCTION.md, "Which ground motion the paper used").
PAPER_TIME_SCALE: float = 0.5

#: The co-simulation's default delay (s): FMI 2.0 co-simulation cannot apply
#: a command before one communication step (1 ms by default) has passed.
DEFAULT_COSIM_DELAY: float = 0.001

#: Processes of ``hpamd reproduce`` (``--workers``, ``reproduce(workers=)``):
#: the report's sections run side by side, two at a time.
REPRODUCE_WORKERS: int = 2

#: The co-simulation's default communication step ``step`` (s), a divisor of
#: :data:`DEFAULT_DT`.
DEFAULT_STEP: float = 0.001


def _scale(value, factor: float):
    scaled = np.asarray(value, dtype=float) * factor
    return float(scaled) if scaled.ndim == 0 else scaled


def kgf_to_newton(force_kgf):
    """Convert a force (or any kgf-based coefficient) from kgf to N.

    Parameters
    ----------
    force_kgf : float or array_like
        In kgf (or a kgf-based coefficient).

    Returns
    -------
    float or ndarray
        In N (times g = 9.80665 m/s²).
    """
    return _scale(force_kgf, STANDARD_GRAVITY)


#: :data:`ACTUATOR_CAPACITY_KGF` in N: the default force limit of every loop,
#: FMU and command that saturates the actuator.
ACTUATOR_CAPACITY_N: float = kgf_to_newton(ACTUATOR_CAPACITY_KGF)


def newton_to_kgf(force_n):
    """Convert a force from N to kgf.

    Parameters
    ----------
    force_n : float or array_like
        In N.

    Returns
    -------
    float or ndarray
        In kgf (divided by g = 9.80665 m/s²).
    """
    return _scale(force_n, 1.0 / STANDARD_GRAVITY)


def r_paper_to_si(r_paper: float) -> float:
    """Convert the control weight R from the paper's units to SI.

    The paper's index J = ZᵀQZ + uᵀRu is an energy in kgf·m with u in kgf.
    In SI, Q scales by g (kgf -> N) and J by g, so with u_N = g·u_kgf the same
    J needs ``R_SI = R_paper / g`` (units 1/N·m per N², i.e. m/N).

    Parameters
    ----------
    r_paper : float
        R as printed in the paper (kgf-based).

    Returns
    -------
    float
        R in SI.
    """
    return float(r_paper) / STANDARD_GRAVITY


def r_si_to_paper(r_si: float) -> float:
    """Inverse of :func:`r_paper_to_si`.

    Parameters
    ----------
    r_si : float
        R in SI.

    Returns
    -------
    float
        R in the paper's kgf-based units (times g).
    """
    return float(r_si) * STANDARD_GRAVITY


def structure_matrices_si() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Table I's (M_s, C_s, K_s) in kg, N·s/m and N/m, roof first.

    Returns fresh copies, so callers may modify them.
    """
    g = STANDARD_GRAVITY
    return (
        TABLE_I_MASS_KGF * g,
        TABLE_I_DAMPING_KGF * g,
        TABLE_I_STIFFNESS_KGF * g,
    )


# --- The MTS 244.11 actuator of section 2.1 (docs/LIMITS.md) ----------------

#: One pound-force per square inch in Pa, and one US gallon in m³ (exact).
PSI: float = 6894.757293168361
GALLON_US: float = 3.785411784e-3

#: Maximum dynamic stroke of the piston, ±7.5 cm (±9 cm static), section 2.1.
ACTUATOR_DYNAMIC_STROKE_M: float = 0.075
ACTUATOR_STATIC_STROKE_M: float = 0.09
#: Effective piston area, 7.5 cm², and working pressure, 3000 psi.
ACTUATOR_PISTON_AREA_M2: float = 7.5e-4
ACTUATOR_SUPPLY_PRESSURE_PA: float = 3000.0 * PSI

#: The servo-valve is not named in the paper: assumed 10 gpm (37.9 L/min) at
#: the 1000 psi valve drop at which servo-valves are rated (docs/LIMITS.md).
SERVO_VALVE_RATED_FLOW_M3_S: float = 10.0 * GALLON_US / 60.0
SERVO_VALVE_RATED_DROP_PA: float = 1000.0 * PSI


def servo_valve_velocity(force_n: float,
                         rated_flow: float = SERVO_VALVE_RATED_FLOW_M3_S,
                         rated_drop: float = SERVO_VALVE_RATED_DROP_PA,
                         supply: float = ACTUATOR_SUPPLY_PRESSURE_PA,
                         area: float = ACTUATOR_PISTON_AREA_M2) -> float:
    """Piston velocity (m/s) a fully open servo-valve sustains at a load force.

    The load-flow law of a critically lapped four-way valve: the flow through
    it is ``Q = Q_r sqrt(Δp / Δp_r)`` with the valve drop
    ``Δp = p_s - |F| / A`` while the actuator does work, so
    ``v = Q / A = (Q_r / A) sqrt((p_s - |F|/A) / Δp_r)``.

    Parameters
    ----------
    force_n : float
        Actuator load force (N).
    rated_flow : float, optional
        Valve's rated flow (m³/s).
    rated_drop : float, optional
        Pressure drop at the rated flow (Pa).
    supply : float, optional
        Supply pressure ``p_s`` (Pa).
    area : float, optional
        Piston area ``A`` (m²).

    Returns
    -------
    float
        Piston velocity (m/s).

    Raises
    ------
    ValueError
        When ``|F| / A`` reaches the supply pressure (the stall force).
    """
    drop = supply - abs(float(force_n)) / area
    if drop <= 0:
        raise ValueError(f"force_n {force_n:g} N is at or above the stall force "
                         f"{supply * area:g} N")
    return rated_flow / area * (drop / rated_drop) ** 0.5


#: Piston velocity limit (m/s): what the valve sustains while the actuator
#: delivers its full rated 1.5 t, so that the force and velocity limits hold
#: together (a rectangle inside the valve's load-flow parabola): 0.331 m/s.
ACTUATOR_VELOCITY_LIMIT_M_S: float = servo_valve_velocity(ACTUATOR_CAPACITY_KGF
                                                          * STANDARD_GRAVITY)


# Names of choices, here so that the command line builds its parser without
# loading the models (python-control, scipy): each module re-exports its own.
#: Feedback kinds of a design (``gain``).
FEEDBACKS = ("output", "state")
#: Couplings of the AMD to the roof (``model``).
COUPLINGS = ("paper", "momentum")
#: Control laws with a delay (``laws``).
DELAY_LAWS = ("paper", "delay-aware")
#: Closed-loop evaluations (``loops``).
EVALUATIONS = ("foh", "zoh", "continuous")
#: Evaluations of earthquake responses (``loops``).
RESPONSE_EVALUATIONS = ("foh", "zoh")
#: The default evaluation of responses and modes: it matches Table II best.
DEFAULT_EVALUATION = "zoh"
#: Named study schedulers; any other value is a scheduler address (``sweep.schedulers``).
SCHEDULERS = ("local", "processes")
