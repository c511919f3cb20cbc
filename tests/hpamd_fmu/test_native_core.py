"""The C core's numerics against scipy, and the parameter file read by both kinds."""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg

import control_design as cd
from hpamd_fmu import controller_law, structure
from hpamd_fmu.native import C_DIR
from hpamd_fmu.resource import format_parameter_file, parse_parameter_file


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    lib = tmp_path_factory.mktemp("core") / "core.so"
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC",
                    str(C_DIR / "hpamd_common.c"), "-o", str(lib), "-lm"], check=True,
                   capture_output=True, timeout=120)
    so = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    so.hpamd_expm.argtypes = [ctypes.c_int, dp, dp]
    so.hpamd_solve.argtypes = [ctypes.c_int, dp, ctypes.c_int, dp]
    so.hpamd_num.argtypes = [ctypes.c_char_p, ctypes.c_double]
    so.hpamd_num.restype = ctypes.c_char_p
    return so


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2, 0.05, 1.0])
def test_c_expm_matches_scipy(core, h):
    model = cd.HPAMDModel(4, 400)
    aug = np.zeros((14, 14))
    aug[:12, :12] = model.Ac
    aug[:12, 12:13], aug[:12, 13:] = model.Bc, model.Ec
    a = np.ascontiguousarray(aug * h)
    out = np.zeros_like(a)
    assert core.hpamd_expm(14, _ptr(a), _ptr(out)) == 0
    ref = scipy.linalg.expm(a)
    assert np.max(np.abs(out - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_c_expm_refuses_a_non_finite_result(core):
    a = np.array([[1e300, 0.0], [0.0, 1.0]])
    out = np.zeros_like(a)
    assert core.hpamd_expm(2, _ptr(a), _ptr(out)) == -1
    a = np.array([[np.nan, 0.0], [0.0, 1.0]])
    assert core.hpamd_expm(2, _ptr(a), _ptr(out)) == -1


def test_c_solve_matches_numpy(core):
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    b = rng.normal(size=(6, 4))
    x = np.ascontiguousarray(b.copy())
    assert core.hpamd_solve(6, _ptr(np.ascontiguousarray(a.copy())), 4, _ptr(x)) == 0
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-12)
    singular = np.zeros((3, 3))
    assert core.hpamd_solve(3, _ptr(singular), 1, _ptr(np.zeros(3))) == -1


@pytest.mark.parametrize("x", [0.003, 0.01, 14709.975, 1 / 3, -2.5e-310, 1e300])
def test_c_numbers_in_messages_are_the_shortest_exact_ones(core, x):
    buf = ctypes.create_string_buffer(32)
    text = core.hpamd_num(buf, x).decode()
    # Exact, and as short as Python's repr (C may add one character: "1e+300").
    assert float(text) == x and len(text) <= len(repr(x)) + 1


def test_the_parameter_file_reads_back_exactly_in_every_reader(tmp_path):
    entries = {"alpha": 4.0, "force_limit": float("inf"), "gain": -74660.94290953084,
               "tiny": 5e-324, "Ms": [[1 / 3, 2.0], [0.1, -0.0]], "coupling": "momentum"}
    text = format_parameter_file("HPAMDStructure", entries, guid="{x}")
    path = tmp_path / "p.txt"
    path.write_text(text)
    for parsed in (parse_parameter_file(text), controller_law.read_parameter_file(str(path)),
                   structure.read_parameter_file(str(path))):
        assert parsed["model"] == "HPAMDStructure" and parsed["guid"] == "{x}"
        assert parsed["coupling"] == "momentum"
        assert parsed["alpha"] == [4.0] and parsed["force_limit"] == [float("inf")]
        assert parsed["gain"] == [-74660.94290953084] and parsed["tiny"] == [5e-324]
        assert parsed["Ms"] == [1 / 3, 2.0, 0.1, -0.0]
    with pytest.raises(ValueError, match="the parameter file holds no NaN"):
        format_parameter_file("HPAMDController", {"x": float("nan")})
    with pytest.raises(ValueError, match="line 4: 'bad': not numbers"):
        parse_parameter_file("# c\nformat 1\nmodel M\nbad 0x1p+0 x\n", "p.txt")
