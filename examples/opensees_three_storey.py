"""A nonlinear three-storey frame in OpenSees with the HP-AMD's controller FMU in the loop.

    hpamd cosim --opensees examples/opensees_three_storey.py \\
        --structure examples/buildings/three_storey_hysteretic.toml --r 1e-9

``build(ops)`` is what ``hpamd cosim --opensees`` calls (docs/HYSTERESIS.md):
it builds the model with the openseespy interface ``ops`` and names the
nodes the controller senses and the nodes the actuator acts between.  The
frame is examples/buildings/three_storey_hysteretic.toml: 100 t floors,
storeys of 1.79391e8 N/m yielding at 8 mm (Steel01, post-yield ratio 0.05),
Rayleigh damping of 2 % in the first two modes on the initial stiffness, and
the AMD's 3 t mass block on the roof with a pulley block of α = 4 (the
toolbox's structure file gives the gain design the same building).
"""

import numpy as np

MASS = 1.0e5  # kg per floor
SPRING = 1.79391e8  # N/m per storey
YIELD_DRIFT = 0.008  # m
POST_YIELD = 0.05
AMD_MASS, ALPHA = 3000.0, 4.0


def _rayleigh(ratio: float = 0.02) -> tuple[float, float]:
    """a0, a1 of 2 % damping in the first two modes of the floors."""
    K = SPRING * np.array([[2, -1, 0], [-1, 2, -1], [0, -1, 1]], float)
    w = np.sqrt(np.sort(np.linalg.eigvalsh(K / MASS))[:2])
    return tuple(np.linalg.solve([[1 / (2 * w[0]), w[0] / 2], [1 / (2 * w[1]), w[1] / 2]],
                                 [ratio, ratio]))


def build(ops) -> dict:
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ops.node(0, 0.0)
    ops.fix(0, 1)
    for i in (1, 2, 3):  # node i: floor i above the ground
        ops.node(i, 0.0)
        ops.mass(i, MASS)
        ops.uniaxialMaterial("Steel01", i, SPRING * YIELD_DRIFT, SPRING, POST_YIELD)
        ops.element("zeroLength", i, i - 1, i, "-mat", i, "-dir", 1, "-doRayleigh", 1)
    a0, a1 = _rayleigh()
    ops.region(1, "-nodeOnly", 1, 2, 3, "-rayleigh", a0, 0.0, 0.0, 0.0)
    ops.region(2, "-eleOnly", 1, 2, 3, "-rayleigh", 0.0, 0.0, a1, 0.0)
    ops.node(10, 0.0)  # the AMD's mass block, free but for the actuator
    ops.mass(10, AMD_MASS)
    return {"sensors": {"roof_velocity": 3, "amd_velocity": 10},
            "actuators": [{"mass_node": 10, "floor_node": 3, "alpha": ALPHA}],
            "roof_node": 3}
