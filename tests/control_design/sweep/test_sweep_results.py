"""The summary figure's percentiles: computed from the results table, not in the plot."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from control_design.sweep.results import reduction_percentiles


def test_reduction_percentiles_per_alpha_and_r_leave_unstable_designs_out():
    # Two α, two R; at (α = 1, R = 1e-6) three records, one unstable (NaN).
    table = pa.table({
        "alpha": [1.0, 1.0, 1.0, 1.0, 2.0],
        "r_paper": [1e-6, 1e-6, 1e-6, 1e-5, 1e-6],
        "reduction_sri": [0.2, 0.6, np.nan, 0.5, 0.3],
        "reduction_roof_displacement_peak_m": [0.1, 0.3, 0.9, 0.4, 0.2],
    })
    out = reduction_percentiles(table)
    assert list(out) == ["reduction_sri", "reduction_roof_displacement_peak_m"]
    rs, med, p84 = out["reduction_sri"][1.0]
    assert list(rs) == [1e-6, 1e-5]
    # median of {0.2, 0.6} = 0.4; 84th percentile (linear) = 0.2 + 0.84 * 0.4
    assert med == pytest.approx([0.4, 0.5], rel=1e-12)
    assert p84 == pytest.approx([0.2 + 0.84 * 0.4, 0.5], rel=1e-12)
    rs, med, _ = out["reduction_roof_displacement_peak_m"][1.0]
    assert med == pytest.approx([0.3, 0.4], rel=1e-12)  # median of {0.1, 0.3, 0.9}
    assert out["reduction_sri"][2.0][1] == pytest.approx([0.3], rel=1e-12)
