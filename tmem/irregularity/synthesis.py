"""Random irregularity profiles from a spectrum (SPEC 6): inverse FFT and trigonometric
series, reproducible from ``(seed, realisation)``.

On ``N = 2^q`` points at spacing ``dx`` (m), ``Delta f = 1 / (N dx)``. Bin ``k`` (frequency
``f_k = k Delta f``) carries the power ``P_k`` of the band ``[f_lo, f_hi]``:

- ``rule="integral"`` (default): ``P_k = int S df`` over ``[f_k - Delta f/2, f_k + Delta f/2]``
  clipped to the band, so ``var(z) = int_band S df`` for every record length;
- ``rule="point"`` (Chen & Zhai 1999, the thesis): ``P_k = S(f_k) Delta f`` inside the band.

``|X_k| = N sqrt(P_k / 2)`` with independent uniform phases on ``[0, 2 pi)``, Hermitian
symmetry, ``z = ifft(X)``: then ``var(z) = sum_k P_k`` exactly (zero mean). The
trigonometric series ``z(x) = sum_k sqrt(2 P_k) cos(2 pi f_k x + theta_k)`` with the same
amplitudes and phases is the same function evaluated directly.

Amplitudes (SPEC 6): ``fixed`` is the above, every realisation with the same bin
amplitudes ``a_k = sqrt(2 P_k)``. ``gaussian`` draws each bin's cosine and sine
coefficients, ``z = sum_k sqrt(P_k) (xi_k cos(2 pi f_k x) + eta_k sin(2 pi f_k x))``,
``xi_k, eta_k ~ N(0, 1)``: amplitude ``sqrt(P_k (xi_k^2 + eta_k^2))`` and phase
``atan2(-eta_k, xi_k)`` in the same sum.

The standard-normal view (SPEC 6, 9): a realisation is a function of a vector ``u`` of
independent standard normals, one per bin of nonzero power (``fixed``: ``theta_k = 2 pi
Phi(u_k)``) or two (``gaussian``: ``xi_k`` then ``eta_k``, bin by bin), drawn from
``(seed, realisation)`` (:func:`normals`) and mapped by :func:`from_normals`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmem.irregularity.spectra import Spectrum, band_powers

METHODS = ("ifft", "trig")
RULES = ("integral", "point")
AMPLITUDES = ("fixed", "gaussian")
#: Largest |u| a uniform maps to (Phi^-1 of 2^-53, the least nonzero uniform, is -8.2):
#: a uniform of exactly 0 maps here, not to -inf.
U_MAX = 38.0


def rng_for(seed: int, realisation: int) -> np.random.Generator:
    """Independent stream of realisation ``realisation`` under base ``seed``."""
    return np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(realisation,)))
    )


def record_size(length: float, dx: float, lambda_max: float) -> int:
    """Points ``N = 2^q`` with ``N dx >= max(length, 2 lambda_max)``."""
    need = max(length, 2.0 * lambda_max) / dx
    return int(2 ** int(np.ceil(np.log2(need - 1e-9))))


def bin_powers(spectrum: Spectrum, band: tuple[float, float], n: int, dx: float, rule: str):
    """``(f_k, P_k)`` for ``k = 0 .. n/2`` (1/m, m^2); zero outside the band."""
    f_lo, f_hi = band
    df = 1.0 / (n * dx)
    f = np.arange(n // 2 + 1) * df
    if rule == "point":
        inside = (f >= f_lo) & (f <= f_hi)
        p = np.where(inside, spectrum.S(np.where(inside, f, f_lo)) * df, 0.0)
    elif rule == "integral":
        lo = np.clip(f - df / 2, f_lo, f_hi)
        hi = np.clip(f + df / 2, f_lo, f_hi)
        p = band_powers(spectrum, lo, hi)
    else:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    p[0] = 0.0
    p[-1] = 0.0  # Nyquist bin: kept empty (the band ends far below it)
    return f, p


def _uniforms(seed: int, realisations, n_bins: int) -> np.ndarray:
    """Uniforms ``[len(realisations), n_bins]`` on ``[0, 1)``, one stream each."""
    return np.stack([rng_for(seed, int(i)).random(n_bins) for i in realisations])


def phases(seed: int, realisations, n_bins: int) -> np.ndarray:
    """Uniform phases ``[len(realisations), n_bins]`` on ``[0, 2 pi)``, one stream each."""
    return 2.0 * np.pi * _uniforms(seed, realisations, n_bins)


def active_bins(p: np.ndarray) -> np.ndarray:
    """Indices of the bins of nonzero power: those ``u`` drives."""
    return np.flatnonzero(p > 0)


def normal_dimension(p: np.ndarray, amplitudes: str) -> int:
    """Length of ``u``: one normal per bin of power (``fixed``), two (``gaussian``)."""
    return len(active_bins(p)) * (1 if _amplitudes(amplitudes) == "fixed" else 2)


def normals(seed: int, realisations, p: np.ndarray, amplitudes: str) -> np.ndarray:
    """Realisation ``i``'s ``u`` (``[len(realisations), d]``) from ``(seed, i)``: for
    ``fixed`` ``Phi^-1`` of the uniforms its phases come from (so :func:`from_normals`
    gives a plain study's profile to round-off), for ``gaussian`` standard normals."""
    from scipy.special import ndtri

    k = active_bins(p)
    if _amplitudes(amplitudes) == "fixed":
        u = ndtri(_uniforms(seed, realisations, len(p))[:, k])
        return np.clip(u, -U_MAX, U_MAX)
    return np.stack([rng_for(seed, int(i)).standard_normal(2 * len(k)) for i in realisations])


def amplitudes_phases(u: np.ndarray, p: np.ndarray, amplitudes: str):
    """Bin amplitudes (m) and phases (rad), ``[len(u), len(p)]``, of the realisations whose
    standard normals are the rows of ``u``."""
    from scipy.special import ndtr

    u = np.atleast_2d(np.asarray(u, dtype=float))
    k = active_bins(p)
    d = normal_dimension(p, amplitudes)
    if u.shape[1] != d:
        raise ValueError(f"u has {u.shape[1]} components; this record needs {d}")
    amp = np.zeros((len(u), len(p)))
    theta = np.zeros((len(u), len(p)))
    if amplitudes == "fixed":
        amp[:, k] = np.sqrt(2.0 * p[k])
        theta[:, k] = 2.0 * np.pi * ndtr(u)
    else:
        xi, eta = u[:, 0::2], u[:, 1::2]
        amp[:, k] = np.sqrt(p[k]) * np.hypot(xi, eta)
        theta[:, k] = np.arctan2(-eta, xi)
    return amp, theta


def _amplitudes(amplitudes: str) -> str:
    if amplitudes not in AMPLITUDES:
        raise ValueError(f"amplitudes must be one of {AMPLITUDES}, got {amplitudes!r}")
    return amplitudes


def fourier_sum(f, amp, theta, n: int, dx: float, method: str) -> np.ndarray:
    """``z[row, j] = sum_k amp_k cos(2 pi f_k x_j + theta_k)`` on ``x_j = j dx``, ``j <
    n``, for each row of ``theta`` (``amp``: one row for all, or one per row)."""
    amp = np.broadcast_to(amp, theta.shape)
    if method == "ifft":
        X = (n / 2.0) * amp * np.exp(1j * theta)  # |X_k| = N sqrt(P_k / 2)
        # One transform per realisation: a batched transform may take another vector
        # path through the FFT library, so a row's bits would depend on the batch.
        return np.stack([np.fft.irfft(row, n=n) for row in X])
    if method == "trig":
        x = dx * np.arange(n)
        out = []
        for a, th in zip(amp, theta):
            k = np.flatnonzero(a > 0)
            out.append(np.cos(2.0 * np.pi * f[k][None, :] * x[:, None] + th[k][None, :]) @ a[k])
        return np.stack(out)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def from_normals(spectrum, band, n: int, dx: float, u, method="ifft", rule="integral",
                 amplitudes="fixed") -> np.ndarray:  # fmt: skip
    """Profiles ``z[len(u), n]`` (m) on ``n`` points of the realisations with standard
    normals ``u`` (rows, of :func:`normal_dimension`)."""
    f, p = bin_powers(spectrum, band, n, dx, rule)
    amp, theta = amplitudes_phases(u, p, _amplitudes(amplitudes))
    return fourier_sum(f, amp, theta, n, dx, method)


@dataclass(frozen=True)
class Profile:
    """A periodic profile ``z`` (m) sampled at ``x0 + i dx``, ``i = 0 .. N-1``.

    Calling it interpolates with the Catmull-Rom cubic: local (four samples, the same
    in every engine), exact for quadratics; at ``dx <= lambda_min / 8`` its error on the
    shortest wave of the band is below 1 % of that wave's amplitude.
    """

    x0: float
    dx: float
    z: np.ndarray

    @property
    def grid(self) -> tuple[float, float, int]:
        """``(x0, dx, n)``: the sample grid, as the batched engine takes it."""
        return self.x0, self.dx, len(self.z)

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(len(self.z))

    def __call__(self, x):
        u = (np.asarray(x, dtype=float) - self.x0) / self.dx
        i = np.floor(u).astype(np.int64)
        t = u - i
        n = len(self.z)
        return catmull_rom(*(self.z[(i + k) % n] for k in (-1, 0, 1, 2)), t)


def catmull_rom(p0, p1, p2, p3, t):
    """The Catmull-Rom cubic through four equally spaced samples, at ``t`` in ``[0, 1)``
    between ``p1`` and ``p2``. Plain arithmetic: the batched engine compiles this same
    function into its kernel (``ti.func``), so both engines interpolate alike."""
    return p1 + 0.5 * t * (
        (p2 - p0) + t * ((2 * p0 - 5 * p1 + 4 * p2 - p3) + t * (3 * (p1 - p2) + p3 - p0))
    )


def synthesise(
    spectrum: Spectrum,
    band: tuple[float, float],
    length: float,
    dx: float,
    seed: int,
    realisations,
    method: str = "ifft",
    rule: str = "integral",
    amplitudes: str = "fixed",
) -> tuple[np.ndarray, np.ndarray]:
    """Profiles of several realisations at once: ``(x, z[len(realisations), N])`` (m) on
    the record of :func:`record_size` (``N dx >= max(length, 2 lambda_max)``).

    ``band`` is in spatial frequency (1/m). Realisation ``i`` depends only on
    ``(seed, i)``, never on the other members of the batch.
    """
    n = record_size(length, dx, 1.0 / band[0])
    return synthesise_record(spectrum, band, n, dx, seed, realisations, method, rule, amplitudes)


def synthesise_record(spectrum, band, n: int, dx: float, seed: int, realisations,
                      method="ifft", rule="integral", amplitudes="fixed"):  # fmt: skip
    """As :func:`synthesise` on exactly ``n`` points (any even ``n``). ``fixed`` draws
    its phases directly (the thesis's method, bit for bit); ``gaussian`` maps the
    realisation's standard normals (:func:`normals`)."""
    realisations = np.atleast_1d(realisations)
    x = dx * np.arange(n)
    if _amplitudes(amplitudes) == "gaussian":
        p = bin_powers(spectrum, band, n, dx, rule)[1]
        u = normals(seed, realisations, p, amplitudes)
        return x, from_normals(spectrum, band, n, dx, u, method, rule, amplitudes)
    f, p = bin_powers(spectrum, band, n, dx, rule)
    theta = phases(seed, realisations, len(f))
    return x, fourier_sum(f, np.sqrt(2.0 * p), theta, n, dx, method)
