"""The structure FMU's output map against the quantities' definitions, by hand.

A building state is written by name (floor displacements and velocities by
the paper's floor number, each AMD's own), and each output the map makes of
it is compared with its definition: ``drift_i = x_i - x_(i-1)`` (``x_0 = 0``),
``amd_stroke_j = x_aj - x_f(j)``, the roof's displacement, the sensed states.
Each output has at most two non-zero coefficients of ±1, so ``C z`` is the
definition's one subtraction to the bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from control_design import signals
from control_design.building import AMDSpec
from hpamd_fmu.interface import building_interface, output_map

N = 4
#: AMDs on the roof and on the paper's floor 2 (``floor`` counts from the roof).
AMDS = (AMDSpec(floor=1), AMDSpec(floor=3))
FLOOR_OF_AMD = {1: 4, 2: 2}
SENSORS = ("floor_3_displacement", "drift_2", "floor_1_velocity")


@pytest.fixture(scope="module")
def state():
    x = {i: 0.01 * i * i + 0.003 for i in range(1, N + 1)}  # distinct floor displacements
    v = {i: -0.2 * i + 0.05 for i in range(1, N + 1)}
    amd = {1: 0.37, 2: -0.11}
    named = {}
    for i in range(1, N + 1):
        named[signals.floor_signal("displacement", i, N)] = x[i]
        named[signals.floor_signal("velocity", i, N)] = v[i]
    for j in (1, 2):
        named[signals.amd_signal("amd_displacement", j, 2)] = amd[j]
        named[signals.amd_signal("amd_velocity", j, 2)] = 10 * amd[j]
    names = signals.state_names(N, 2)
    assert sorted(names) == sorted(named)
    return np.array([named[n] for n in names]), x, v, amd


def test_each_output_is_its_definition(state):
    z, x, v, amd = state
    omap = output_map(N, AMDS, SENSORS)
    expected = {"roof_displacement": x[N], "floor_3_displacement": x[3],
                "floor_1_velocity": v[1], "roof_velocity": v[N], "floor_2_velocity": v[2],
                "amd_velocity_1": 10 * amd[1], "amd_velocity_2": 10 * amd[2],
                "amd_displacement_1": amd[1], "amd_displacement_2": amd[2],
                **{f"drift_{i}": x[i] - (x[i - 1] if i > 1 else 0.0) for i in range(1, N + 1)},
                **{f"amd_stroke_{j}": amd[j] - x[FLOOR_OF_AMD[j]] for j in (1, 2)}}
    names = [*omap.outputs, *omap.sensed]
    C, acc = omap.matrix(names)
    got = dict(zip(names, C @ z, strict=True))
    assert set(got) - set(expected) == {"roof_absolute_acceleration"}
    for name, value in expected.items():
        assert got[name] == value, name
    # The absolute acceleration: a zero row, derived from the roof velocity's state.
    i = names.index("roof_absolute_acceleration")
    assert not C[i].any()
    assert acc[i] == signals.state_names(N, 2).index("roof_velocity")
    assert [a for k, a in enumerate(acc) if k != i] == [-1] * (len(names) - 1)


def test_the_sensed_states_follow_the_outputs_in_the_controllers_order():
    omap = output_map(N, AMDS, SENSORS)
    assert omap.sensed == ("floor_3_displacement", "floor_1_velocity")  # drift_2 is an output
    assert omap.outputs[:4] == ("roof_velocity", "amd_velocity_1", "floor_2_velocity",
                                "amd_velocity_2")


def test_the_interface_carries_the_map(state):
    z, *_ = state
    interface = building_interface(N, AMDS, SENSORS)
    C, _ = output_map(N, AMDS, SENSORS).matrix(interface.outputs)
    assert np.array_equal(interface.output_states, C)
    assert interface.outputs[-2:] == ("floor_3_displacement", "floor_1_velocity")


def test_an_acceleration_cannot_be_sensed():
    with pytest.raises(ValueError, match="'roof_absolute_acceleration' cannot be sensed"):
        output_map(N, AMDS, ["roof_absolute_acceleration"])
