import pytest

from control_design import PAPER_CASES, HPAMDModel, design_controller


@pytest.fixture(scope="session")
def paper_designs():
    """The paper's three designs (output feedback, Δt = 0.01 s)."""
    return {a: design_controller(HPAMDModel(alpha=a), r_paper=r) for a, r in PAPER_CASES.items()}
