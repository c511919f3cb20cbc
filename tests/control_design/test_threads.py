"""BLAS threads: limited inside the toolbox's calls, the caller's setting restored."""

from __future__ import annotations

import pytest
from threadpoolctl import ThreadpoolController

import control_design as cd
from control_design.records import load_record
from control_design.threads import BLAS_THREADS_VARIABLE, limited_blas_threads


def _blas_threads() -> list[int]:
    return [lib.get_num_threads()
            for lib in ThreadpoolController().select(user_api="blas").lib_controllers]


def test_a_limit_inside_and_the_callers_threads_after():
    controller = ThreadpoolController()
    with controller.limit(limits=2, user_api="blas"):
        assert set(_blas_threads()) == {2}
        with limited_blas_threads():
            assert set(_blas_threads()) == {1}
            with limited_blas_threads():  # nested: still one
                assert set(_blas_threads()) == {1}
            assert set(_blas_threads()) == {1}
        assert set(_blas_threads()) == {2}


def test_simulate_leaves_the_users_threads_as_they_were():
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    with ThreadpoolController().limit(limits=2, user_api="blas"):
        cd.simulate(design, load_record("elcentro"))
        assert set(_blas_threads()) == {2}


def test_the_variable_sets_the_threads_or_leaves_them(monkeypatch):
    with ThreadpoolController().limit(limits=2, user_api="blas"):
        monkeypatch.setenv(BLAS_THREADS_VARIABLE, "default")
        with limited_blas_threads():
            assert set(_blas_threads()) == {2}
        monkeypatch.setenv(BLAS_THREADS_VARIABLE, "3")
        with limited_blas_threads():
            assert set(_blas_threads()) == {3}
        assert set(_blas_threads()) == {2}
        monkeypatch.setenv(BLAS_THREADS_VARIABLE, "many")
        with pytest.raises(ValueError, match=BLAS_THREADS_VARIABLE), limited_blas_threads():
            pass
