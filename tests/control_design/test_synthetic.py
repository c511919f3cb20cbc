"""Kanai–Tajimi generator: spectrum against the closed form, variance, seeds, envelope."""

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from control_design.constants import STANDARD_GRAVITY
from control_design.synthetic import (
    Envelope,
    KanaiTajimi,
    kanai_tajimi_psd,
    kanai_tajimi_psd_sampled,
    kanai_tajimi_variance,
)

S0, DT = 0.01, 0.01
N_MOTIONS, DURATION, NPERSEG = 40, 200.0, 1024


@pytest.fixture(scope="module")
def stationary():
    gen = KanaiTajimi(s0=S0, duration=DURATION, dt=DT, seed=7)
    return gen.generate(N_MOTIONS)


def test_closed_form_variance_is_the_integral_of_the_spectrum():
    # Independent check of the closed form by quadrature over the real line.
    val, err = scipy.integrate.quad(lambda w: kanai_tajimi_psd(w, S0), -np.inf, np.inf,
                                    limit=400)
    assert kanai_tajimi_variance(S0) == pytest.approx(val, rel=1e-8)


def test_psd_matches_the_sampled_kanai_tajimi_spectrum(stationary):
    # Welch estimate with non-overlapping Hann segments: every bin is a mean
    # of K = motions x segments nearly independent chi²(2)/2 variables, so
    # its relative standard deviation is 1/sqrt(K).  Tolerance: 5 sigma per
    # bin (the seed is fixed, so the test is deterministic), and 5 sigma of
    # the mean over bins for the overall level.  Bins 0, 1 (mean removal and
    # leakage from DC) and the Nyquist bin (a real-valued chi²(1) bin) are
    # left out.
    f, pxx = scipy.signal.welch(stationary, fs=1 / DT, window="hann", nperseg=NPERSEG,
                                noverlap=0, axis=-1)
    k = N_MOTIONS * (stationary.shape[1] // NPERSEG)
    sigma = 1 / np.sqrt(k)
    estimate = pxx.mean(axis=0) / (4 * np.pi)  # one-sided per Hz -> two-sided per rad/s
    reference = kanai_tajimi_psd_sampled(2 * np.pi * f, S0, DT)
    ratio = (estimate / reference)[2:-1]
    assert np.max(np.abs(ratio - 1)) < 5 * sigma
    assert abs(ratio.mean() - 1) < 5 * sigma / np.sqrt(ratio.size)
    # The aliasing correction matters at this dt: without it the highest
    # bins would be off by far more than the tolerance.
    plain = kanai_tajimi_psd(2 * np.pi * f, S0)[2:-1]
    assert np.max(np.abs(estimate[2:-1] / plain - 1)) > 10 * sigma


def test_variance_matches_the_closed_form(stationary):
    # The sample variance of a correlated process: its standard error is
    # estimated from the spread between motions (40 independent motions).
    per_motion = stationary.var(axis=1)
    se = per_motion.std(ddof=1) / np.sqrt(per_motion.size)
    # The sampled process has exactly the continuous variance (sampling does
    # not change the marginal distribution).
    assert abs(per_motion.mean() - kanai_tajimi_variance(S0)) < 5 * se


def test_seeded_motions_are_reproducible_and_independent_of_the_batch():
    gen = KanaiTajimi(s0=S0, duration=10.0, seed=3)
    all5 = gen.generate(5)
    # Same seed, other order and subset: bit-for-bit the same motions.
    again = gen.generate([4, 1])
    np.testing.assert_array_equal(again[0], all5[4])
    np.testing.assert_array_equal(again[1], all5[1])
    other = KanaiTajimi(s0=S0, duration=10.0, seed=4).generate(1)
    assert np.max(np.abs(other[0] - all5[0])) > 0.1 * np.std(all5[0])


def test_envelope_and_pga_scaling():
    env = Envelope(kind="amin-ang", rise=2.0, plateau_end=10.0, decay=0.5)
    t = np.array([0.0, 1.0, 2.0, 5.0, 10.0, 12.0])
    expected = np.array([0.0, 0.25, 1.0, 1.0, 1.0, np.exp(-1.0)])
    np.testing.assert_allclose(env(t), expected, rtol=1e-15)
    gen = KanaiTajimi(s0=S0, duration=20.0, seed=1, envelope=env, pga_g=0.3)
    motions = gen.motions(3)
    for m in motions:
        assert m.pga == pytest.approx(0.3 * STANDARD_GRAVITY, rel=1e-14)
        assert m.accel[0] == 0.0  # the envelope starts at zero
        assert m.n_samples == 2001 and m.dt == 0.01


@pytest.mark.parametrize("kwargs, match", [
    ({"s0": -1.0}, "s0"),
    ({"s0": 1.0, "zeta_g": 0.0}, "zeta_g"),
    ({"s0": 1.0, "seed": -2}, "seed"),
    ({"s0": 1.0, "duration": 0.001}, "duration"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        KanaiTajimi(**kwargs)


def test_bad_envelope():
    with pytest.raises(ValueError, match="plateau_end"):
        Envelope(kind="amin-ang", rise=5.0, plateau_end=2.0)
    with pytest.raises(ValueError, match="envelope kind"):
        Envelope(kind="boxcar")
