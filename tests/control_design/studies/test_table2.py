"""Table II of the paper, reproduced within the tolerances of docs/REPRODUCTION.md."""

import numpy as np
import pytest

from control_design import TABLE_II, closed_loop_modes
from control_design.report.table2 import table2_markdown
from control_design.studies.table2 import (
    TABLE2_DAMPING_ATOL,
    TABLE2_FREQUENCY_RTOL,
    dt_study,
    table2_cases,
)


@pytest.mark.parametrize("alpha", [1, 2, 4])
def test_table_ii_zoh_reproduced(paper_designs, alpha):
    modal = closed_loop_modes(paper_designs[alpha], "zoh")
    f, z = TABLE_II[alpha]
    np.testing.assert_allclose(modal.frequencies_hz, f, rtol=TABLE2_FREQUENCY_RTOL)
    np.testing.assert_allclose(modal.damping_ratios, z, atol=TABLE2_DAMPING_ATOL)


def test_quoted_figures_alpha4(paper_designs):
    # A second implementation: the specification quotes 1.53 Hz / 28.1 % for this case
    # (zoh, Δt = 0.01 s), measured with its author's own code before ours
    # existed; ours agrees to the precision quoted.
    m1 = closed_loop_modes(paper_designs[4], "zoh").modes[0]
    assert m1.frequency_hz == pytest.approx(1.53, abs=0.005)
    assert m1.damping_ratio == pytest.approx(0.281, abs=0.0005)  # 28.1 ± 0.05 %


def test_zoh_closer_than_foh_and_0p01_best_band():
    rows = dt_study(dts=(0.005, 0.01, 0.02))
    by = {(r["dt"], r["evaluation"]): r for r in rows}
    # Against the paper's Table II: zoh beats eq. (20) at Δt = 0.01 s ...
    assert by[0.01, "zoh"]["damping_rms_abs"] < by[0.01, "foh"]["damping_rms_abs"]
    assert by[0.01, "zoh"]["freq_rms_rel"] < by[0.01, "foh"]["freq_rms_rel"]
    # ... and 0.01 s beats its neighbours by a wide margin.
    for dt in (0.005, 0.02):
        assert by[0.01, "zoh"]["damping_rms_abs"] < 0.5 * by[dt, "zoh"]["damping_rms_abs"]


def test_markdown_table_has_every_row():
    text = table2_markdown(table2_cases(), 0.01)
    assert text.count("\n| ") == 2 + 4 * 5 - 1  # header rows + 20 mode rows
    assert "1.49 / 27.55" in text  # the paper's α = 4 mode 1, as printed


def _within_table2(modal, alpha) -> bool:
    f, z = TABLE_II[alpha]
    return bool(np.all(np.abs(modal.frequencies_hz / f - 1) <= TABLE2_FREQUENCY_RTOL)
                and np.all(np.abs(modal.damping_ratios - z) <= TABLE2_DAMPING_ATOL))


def test_tolerances_reject_other_readings(paper_designs):
    # The tolerances are not so loose that any reading passes: eq. (20), the
    # momentum coupling, an unconverted R and Δt = 5 or 20 ms each fail them
    # for at least one α.
    from control_design import HPAMDModel, design_controller

    assert all(_within_table2(closed_loop_modes(d, "zoh"), a) for a, d in paper_designs.items())
    assert not all(_within_table2(closed_loop_modes(d, "foh"), a)
                   for a, d in paper_designs.items())
    readings = {
        "momentum": lambda a, r: design_controller(HPAMDModel(alpha=a, coupling="momentum"),
                                                   r_paper=r),
        "R not converted": lambda a, r: design_controller(HPAMDModel(alpha=a), r=r),
        "dt 5 ms": lambda a, r: design_controller(HPAMDModel(alpha=a), r_paper=r, dt=0.005),
        "dt 20 ms": lambda a, r: design_controller(HPAMDModel(alpha=a), r_paper=r, dt=0.02),
    }
    for name, make in readings.items():
        ok = [_within_table2(closed_loop_modes(make(a, r), "zoh"), a)
              for a, r in {1: 1e-5, 2: 1e-6, 4: 6e-7}.items()]
        assert not all(ok), name
