"""Efficiency curves keep their designs: the same as designing afresh."""

import numpy as np

from control_design import HPAMDModel, design_controller
from control_design.studies.efficiency import Configuration, _designs, efficiency_curves


def test_kept_designs_equal_fresh_designs():
    # Exact: the kept design of each R has the gain of design_controller called
    # on its own, and a second run of the curves (designs kept) gives the
    # first run's metrics number for number.
    r_grid = (1e-6, 6e-7)
    _designs.cache_clear()
    config = Configuration("α = 2", alpha=2.0)
    first = efficiency_curves([config], r_grid=r_grid)
    kept = _designs(2.0, config.mass, "output", r_grid, 0.01)
    for r, design in zip(r_grid, kept, strict=True):
        fresh = design_controller(HPAMDModel(alpha=2.0, mass=config.mass), r_paper=r, dt=0.01)
        assert np.array_equal(design.gain, fresh.gain)
    second = efficiency_curves([config], r_grid=r_grid)
    assert _designs.cache_info().hits >= 1
    for key, curve in first.items():
        np.testing.assert_equal(curve.rows(), second[key].rows())
