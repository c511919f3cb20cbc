"""The summary figure's percentiles: computed from the results table, not in the plot."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pyarrow as pa
import pytest

from control_design.sweep.results import arrow_array, reduction_percentiles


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


@pytest.mark.parametrize("values, type_name", [
    (["k1", "Gebäude", "", "x" * 300], "string"),
    ([True, False, True, True, False, False, True, False, True], "bool"),
    (np.array([3, -1, 0, 2**40]), "int64"),
    (np.array([1.5, np.nan, -0.0, np.inf, 5e-324]), "double"),
    ([0.25, 1.0], "double"),
    ([], "double"),
])
def test_arrow_array_equals_pyarrows_own_constructor(values, type_name):
    # The reference is pa.array itself (what the tables were built with);
    # the type inferred as pa.array infers it.
    ours, theirs = arrow_array(values), pa.array(values, pa.type_for_alias(type_name))
    assert ours.type == theirs.type and len(ours) == len(theirs)
    assert ours.null_count == 0
    if type_name == "double":  # NaN: compare the bits
        assert ours.to_numpy().tobytes() == np.asarray(values, dtype=float).tobytes()
    else:
        assert ours.to_pylist() == theirs.to_pylist()


def test_a_chunk_is_made_and_written_without_importing_pandas(tmp_path):
    # pa.array would import pandas where it is installed (0.85 s in a study's
    # client while the workers wait): chunk tables are built from buffers.
    code = textwrap.dedent(f"""
        import sys
        import numpy as np
        from control_design.sweep.results import chunk_table, write_parquet
        table = chunk_table(["a", "b"], {{"x": np.array([1.0, np.nan])}})
        write_parquet(table, __import__("pathlib").Path({str(tmp_path)!r}) / "c.parquet")
        print("pandas" in sys.modules)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "False"
