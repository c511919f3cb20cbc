"""Synthetic ground motions: Kanai–Tajimi filtered white noise.

The Kanai–Tajimi (KT) model passes a bedrock white noise ``n(t)`` of
two-sided power spectral density ``S0`` through one soil layer, a damped
oscillator of frequency ω_g and damping ζ_g::

    ẍ_f + 2 ζ_g ω_g ẋ_f + ω_g² x_f = -n(t),     ẍ_g = ẍ_f + n = -(2 ζ_g ω_g ẋ_f + ω_g² x_f)

so that the ground acceleration has the two-sided PSD (per rad/s)::

    S(ω) = S0 (ω_g⁴ + 4 ζ_g² ω_g² ω²) / ((ω_g² - ω²)² + 4 ζ_g² ω_g² ω²)

and variance ``π S0 ω_g (1 + 4 ζ_g²) / (2 ζ_g)``.

How the samples are made (why not a library call): the filter is
discretised *exactly* for a white-noise input (Van Loan's matrix exponential
gives the transition matrix and the covariance of the noise integrated over
one step), so the generated sequence is the continuous KT process sampled at
``dt``, whose spectrum is the aliased sum ``Σ_m S(ω + 2πm/dt)``
(:func:`kanai_tajimi_psd_sampled`).  The filtering itself is
``scipy.signal.lfilter``, vectorised over motions; a burn-in lets the zero
initial state decay to 1e-9 before the first kept sample, so the unmodulated
process is stationary.  A deterministic envelope (:data:`ENVELOPES`) then
shapes it in time.

Seeds: motion ``i`` of a generator with seed ``s`` uses
``numpy.random.SeedSequence(s, spawn_key=(i,))``, the ``i``-th child of
``SeedSequence(s)``, so a motion does not depend on how many motions are
generated, in what order or on which worker.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal

from .constants import DEFAULT_DT, STANDARD_GRAVITY
from .records import GroundMotion
from .validation import check_choice, check_nonnegative, check_positive
from .work_limits import check_count, check_magnitude, check_samples

__all__ = [
    "ENVELOPES",
    "KT_DEFAULT_OMEGA_G",
    "KT_DEFAULT_ZETA_G",
    "Envelope",
    "KanaiTajimi",
    "kanai_tajimi_psd",
    "kanai_tajimi_psd_sampled",
    "kanai_tajimi_variance",
]

#: ω_g (rad/s) and ζ_g of Kanai–Tajimi for firm soil as usually quoted
#: (Kanai 1957, Tajimi 1960): the defaults of :class:`KanaiTajimi`.
KT_DEFAULT_OMEGA_G: float = 15.6
KT_DEFAULT_ZETA_G: float = 0.6

#: Envelope shapes: ``"none"`` (stationary) and ``"amin-ang"`` (quadratic
#: rise to ``rise`` s, plateau to ``plateau_end`` s, then ``exp(-decay·(t -
#: plateau_end))``; Amin and Ang 1968).
ENVELOPES = ("none", "amin-ang")

#: Relative size of the initial transient left after the burn-in.
_BURN_IN_DECAY = 1e-9


def kanai_tajimi_psd(omega, s0: float, omega_g: float = KT_DEFAULT_OMEGA_G,
                     zeta_g: float = KT_DEFAULT_ZETA_G) -> np.ndarray:
    """Two-sided KT spectrum ``S(ω)`` in (m/s²)²·s/rad at circular frequencies ``omega``.

    Parameters
    ----------
    omega : array_like
        Circular frequencies (rad/s).
    s0 : float
        Bedrock white-noise intensity ``S0`` ((m/s²)²·s/rad).
    omega_g : float, default 15.6
        Ground filter frequency (rad/s).
    zeta_g : float, default 0.6
        Ground filter damping ratio (dimensionless).

    Returns
    -------
    ndarray
        Spectrum ((m/s²)²·s/rad).
    """
    w2 = np.asarray(omega, dtype=float) ** 2
    wg2 = omega_g ** 2
    c = 4.0 * zeta_g ** 2 * wg2
    return s0 * (wg2 ** 2 + c * w2) / ((wg2 - w2) ** 2 + c * w2)


def kanai_tajimi_psd_sampled(omega, s0: float, dt: float,
                             omega_g: float = KT_DEFAULT_OMEGA_G,
                             zeta_g: float = KT_DEFAULT_ZETA_G,
                             terms: int = 20_000) -> np.ndarray:
    """Spectrum of the KT process sampled at ``dt``: ``Σ_m S(ω + 2πm/dt)``, |ω| ≤ π/dt.

    The aliased terms decay like ``m⁻²``; the sum is truncated at
    ``|m| <= terms`` and the tail is added in closed form from the
    asymptote ``S(ω) ≈ 4 S0 ζ_g² ω_g² / ω²`` (relative error of the tail
    below 1e-8 for the default ``terms``).

    Parameters
    ----------
    omega : array_like
        Circular frequencies (rad/s), ``|omega| <= π/dt``.
    s0 : float
        Bedrock white-noise intensity ``S0`` ((m/s²)²·s/rad).
    dt : float
        Sampling interval (s).
    omega_g : float, default 15.6
        Ground filter frequency (rad/s).
    zeta_g : float, default 0.6
        Ground filter damping ratio (dimensionless).
    terms : int, default 20000
        Aliased terms summed on each side.

    Returns
    -------
    ndarray
        Spectrum ((m/s²)²·s/rad).
    """
    omega = np.asarray(omega, dtype=float)
    ws = 2.0 * np.pi / dt
    m = np.arange(-terms, terms + 1, dtype=float)
    total = kanai_tajimi_psd(omega[..., None] + m * ws, s0, omega_g, zeta_g).sum(axis=-1)
    # Σ_{|m|>M} c/(ω + m ω_s)² ≈ 2 c/(ω_s² M) for |ω| ≪ M ω_s.
    tail = 2.0 * 4.0 * s0 * zeta_g ** 2 * omega_g ** 2 / (ws ** 2 * (terms + 0.5))
    return total + tail


def kanai_tajimi_variance(s0: float, omega_g: float = KT_DEFAULT_OMEGA_G,
                          zeta_g: float = KT_DEFAULT_ZETA_G) -> float:
    """``∫ S(ω) dω`` over the real line: ``π S0 ω_g (1 + 4ζ_g²) / (2ζ_g)``.

    Parameters
    ----------
    s0 : float
        Bedrock white-noise intensity ``S0`` ((m/s²)²·s/rad).
    omega_g : float, default 15.6
        Ground filter frequency (rad/s).
    zeta_g : float, default 0.6
        Ground filter damping ratio (dimensionless).

    Returns
    -------
    float
        Variance of the ground acceleration ((m/s²)²).
    """
    return math.pi * s0 * omega_g * (1.0 + 4.0 * zeta_g ** 2) / (2.0 * zeta_g)


@dataclass(frozen=True)
class Envelope:
    """A deterministic modulating function of time.

    Parameters
    ----------
    kind : {"none", "amin-ang"}
    rise : float
        End of the quadratic rise ``(t/rise)²`` (s), ``"amin-ang"`` only.
    plateau_end : float
        End of the plateau (s), ``>= rise``.
    decay : float
        Exponential decay rate after the plateau (1/s).
    """

    kind: str = "none"
    rise: float = 2.0
    plateau_end: float = 10.0
    decay: float = 0.25

    def __post_init__(self) -> None:
        check_choice("envelope kind", self.kind, ENVELOPES)
        if self.kind == "amin-ang":
            object.__setattr__(self, "rise", check_positive("envelope rise", self.rise))
            end = check_nonnegative("envelope plateau_end", self.plateau_end)
            if end < self.rise:
                raise ValueError(f"envelope plateau_end ({end:g} s) must be >= rise "
                                 f"({self.rise:g} s)")
            object.__setattr__(self, "plateau_end", end)
            object.__setattr__(self, "decay", check_nonnegative("envelope decay", self.decay))

    def __call__(self, t) -> np.ndarray:
        """The envelope at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "none":
            return np.ones_like(t)
        rise = np.clip(t / self.rise, 0.0, 1.0) ** 2
        tail = np.exp(-self.decay * np.clip(t - self.plateau_end, 0.0, None))
        return rise * tail


@dataclass(frozen=True)
class KanaiTajimi:
    """A seeded generator of Kanai–Tajimi ground motions.

    Parameters
    ----------
    s0 : float
        Two-sided PSD of the bedrock white noise, (m/s²)²·s/rad, > 0.
    omega_g : float
        Soil frequency ω_g (rad/s); default 15.6.
    zeta_g : float
        Soil damping ratio ζ_g; default 0.6.
    duration : float
        Duration (s); a motion has ``floor(duration/dt) + 1`` samples.
    dt : float
        Sampling period (s).
    seed : int
        Root seed (see the module notes).
    envelope : Envelope
        Time modulation (default none).
    pga_g : float, optional
        If given, each motion is scaled to this peak ground acceleration (g)
        after the envelope (its spectral level is then no longer ``s0``).
    name : str
        Prefix of the motions' names.
    """

    s0: float
    omega_g: float = KT_DEFAULT_OMEGA_G
    zeta_g: float = KT_DEFAULT_ZETA_G
    duration: float = 30.0
    dt: float = DEFAULT_DT
    seed: int = 0
    envelope: Envelope = field(default_factory=Envelope)
    pga_g: float | None = None
    name: str = "kanai-tajimi"

    def __post_init__(self) -> None:
        for key in ("s0", "omega_g", "zeta_g", "duration", "dt"):
            object.__setattr__(self, key, check_positive(key, getattr(self, key)))
        if self.pga_g is not None:
            object.__setattr__(self, "pga_g", check_positive("pga_g", self.pga_g))
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) \
                or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not isinstance(self.envelope, Envelope):
            raise ValueError("envelope must be an Envelope")
        # Work limits before any allocation: one motion with its burn-in, and its RMS.
        n = check_samples(f"kanai-tajimi duration = {self.duration:g} s at dt = {self.dt:g} s",
                          self.duration, self.dt)
        if n < 2:
            raise ValueError(f"duration {self.duration:g} s is shorter than dt {self.dt:g} s")
        try:
            rms = math.sqrt(kanai_tajimi_variance(self.s0, self.omega_g, self.zeta_g))
        except OverflowError:
            rms = math.inf
        check_magnitude(f"kanai-tajimi s0 = {self.s0:g}, omega_g = {self.omega_g:g} rad/s, "
                        f"zeta_g = {self.zeta_g:g} (RMS acceleration)", rms)
        check_count("steps", n + self.burn_in, "samples with the burn-in",
                    f"kanai-tajimi omega_g = {self.omega_g:g} rad/s, zeta_g = "
                    f"{self.zeta_g:g}, dt = {self.dt:g} s")

    @property
    def n_samples(self) -> int:
        """Samples per motion."""
        return int(math.floor(self.duration / self.dt + 1e-9)) + 1

    def _filter(self):
        wg, zg = self.omega_g, self.zeta_g
        A = np.array([[0.0, 1.0], [-wg ** 2, -2.0 * zg * wg]])
        B = np.array([[0.0], [-1.0]])
        C = np.array([[-wg ** 2, -2.0 * zg * wg]])
        # Van Loan (1978): expm([[-A, B W Bᵀ], [0, Aᵀ]] dt) = [[., F12], [0, F22]],
        # A_d = F22ᵀ and Q_d = F22ᵀ F12, W = 2π S0 the noise intensity.
        W = 2.0 * np.pi * self.s0
        M = np.zeros((4, 4))
        M[:2, :2], M[:2, 2:], M[2:, 2:] = -A, W * (B @ B.T), A.T
        F = scipy.linalg.expm(M * self.dt)
        Ad = F[2:, 2:].T
        Qd = Ad @ F[:2, 2:]
        Lq = np.linalg.cholesky((Qd + Qd.T) / 2.0)
        num, den = scipy.signal.ss2tf(Ad, Lq, C, np.zeros((1, 2)), input=0)
        num1, _ = scipy.signal.ss2tf(Ad, Lq, C, np.zeros((1, 2)), input=1)
        return (num[0], num1[0]), den, self.burn_in

    @property
    def burn_in(self) -> int:
        """Samples generated and dropped before the first kept one (transient below 1e-9)."""
        wg, zg = self.omega_g, self.zeta_g
        if not math.isfinite(wg * wg * zg):  # beyond float64: no burn-in can be sampled
            return 2 ** 62
        A = np.array([[0.0, 1.0], [-wg ** 2, -2.0 * zg * wg]])
        decay = -float(np.max(np.linalg.eigvals(A).real))  # the slowest pole
        rate = decay * self.dt  # 0 when ω_g is too small to decay within float64
        steps = -math.log(_BURN_IN_DECAY) / rate if rate > 0 else math.inf
        return int(math.ceil(steps)) if math.isfinite(steps) else 2 ** 62

    def generate(self, indices: int | Sequence[int]) -> np.ndarray:
        """Accelerations (m/s²) of motions ``indices``, shape (len(indices), n_samples).

        ``indices`` may be a count ``k`` (motions ``0 .. k-1``).

        Parameters
        ----------
        indices : int or sequence of int
            The motions, or their count.

        Returns
        -------
        ndarray, shape (len(indices), n_samples)
            Ground accelerations (m/s²).
        """
        idx = self._indices(indices)
        (b0, b1), a, burn = self._filter()
        n = self.n_samples
        noise = np.empty((len(idx), 2, burn + n))
        for row, i in enumerate(idx):
            rng = np.random.default_rng(np.random.SeedSequence(int(self.seed),
                                                               spawn_key=(int(i),)))
            noise[row] = rng.standard_normal((2, burn + n))
        y = scipy.signal.lfilter(b0, a, noise[:, 0], axis=-1)
        y += scipy.signal.lfilter(b1, a, noise[:, 1], axis=-1)
        y = y[:, burn:] * self.envelope(self.dt * np.arange(n))
        if self.pga_g is not None:
            y *= self.pga_g * STANDARD_GRAVITY / np.max(np.abs(y), axis=1, keepdims=True)
        return y

    def motion_name(self, i: int) -> str:
        """The name of motion ``i``, with the family's seed.

        Parameters
        ----------
        i : int
            Motion index.

        Returns
        -------
        str
        """
        return f"{self.name} #{int(i)} (seed {self.seed})"

    def _indices(self, indices: int | Sequence[int]) -> list[int]:
        """``indices`` as a list, refused before it is built if it is too much work."""
        count = int(indices) if isinstance(indices, (int, np.integer)) else len(indices)
        check_count("samples", count * (self.burn_in + self.n_samples),
                    f"samples ({count} motions of {self.burn_in} + {self.n_samples})",
                    f"kanai-tajimi: {count} motions")
        idx = list(range(indices)) if isinstance(indices, (int, np.integer)) else list(indices)
        if any(int(i) != i or i < 0 for i in idx):
            raise ValueError(f"motion indices must be non-negative integers, got {idx!r}")
        return idx

    def motions(self, indices: int | Sequence[int]) -> list[GroundMotion]:
        """The motions ``indices`` as :class:`~control_design.records.GroundMotion`.

        Parameters
        ----------
        indices : int or sequence of int
            The motions, or their count.

        Returns
        -------
        list of GroundMotion
        """
        idx = self._indices(indices)
        out = []
        for i, acc in zip(idx, self.generate(idx), strict=True):
            gm = GroundMotion(name=self.motion_name(i), dt=self.dt, accel=acc)
            out.append(gm)
        return out
