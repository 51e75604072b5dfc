"""Random profiles reproduce their spectrum's variance and PSD, reproducibly (SPEC 6)."""

import numpy as np
import pytest
from scipy.signal import welch

from tmem.irregularity.spectra import CHINESE, ChineseSpectrum, GermanSpectrum
from tmem.irregularity.synthesis import (
    Profile,
    bin_powers,
    from_normals,
    normal_dimension,
    normals,
    rng_for,
    synthesise,
    synthesise_record,
)

DX = 0.125
BAND = (0.005, 0.5)


def chinese_band_integral(f_lo, f_hi, component="vertical"):
    """Exact int S df of the piecewise power law (m^2), by hand."""
    coeffs, breaks = CHINESE[component]
    edges = [f_lo, *[b for b in breaks if f_lo < b < f_hi], f_hi]
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        seg = int(np.searchsorted(breaks, 0.5 * (a + b)))
        A, k = coeffs[seg]
        total += A * (b ** (1 - k) - a ** (1 - k)) / (1 - k)
    return total * 1e-6


@pytest.mark.parametrize("record", [256, 512, 1024, 2048])
def test_integral_rule_variance_equals_band_integral(record):
    spec = ChineseSpectrum.create()
    _, z = synthesise_record(spec, BAND, int(record / DX), DX, 0, range(8))
    target = chinese_band_integral(*BAND)
    # var(z) = sum_k P_k exactly and sum_k P_k = band integral up to quadrature (1e-6):
    # 1 % (issue) whatever the record length.
    np.testing.assert_allclose(z.var(axis=1), target, rtol=1e-2)
    np.testing.assert_allclose(z.var(axis=1), target, rtol=1e-5)


@pytest.mark.parametrize("record, bias", [(256, -0.37), (512, 0.006), (1024, -0.155)])
def test_point_rule_variance_is_its_sum_and_biased(record, bias):
    spec = ChineseSpectrum.create()
    n = int(record / DX)
    f, p = bin_powers(spec, BAND, n, DX, "point")
    df = 1 / (n * DX)
    inside = (f >= BAND[0]) & (f <= BAND[1])
    np.testing.assert_allclose(p.sum(), np.sum(spec.S(f[inside])) * df, rtol=1e-12)
    _, z = synthesise_record(spec, BAND, n, DX, 0, range(4), rule="point")
    np.testing.assert_allclose(z.var(axis=1), p.sum(), rtol=1e-10)
    # SPEC 6: the point rule's bias against the band integral depends on the length.
    assert z.var(axis=1)[0] / chinese_band_integral(*BAND) - 1 == pytest.approx(bias, abs=0.005)


SPECTRA = [
    ChineseSpectrum.create(),
    ChineseSpectrum.create("vertical", 90.0),
    GermanSpectrum.create("low"),
    GermanSpectrum.create("high"),
]


@pytest.mark.parametrize("amplitudes", ["fixed", "gaussian"])
@pytest.mark.parametrize("spec", SPECTRA, ids=lambda s: s.name)
def test_welch_estimate_matches_spectrum(spec, amplitudes):
    # 200 records of 8192 m, Welch with 2048 m Hann segments: 1400 averages per bin.
    _, z = synthesise_record(spec, BAND, 65536, DX, 7, range(200), amplitudes=amplitudes)
    f, psd = welch(z, fs=1 / DX, nperseg=16384, axis=-1)
    psd = psd.mean(axis=0)
    edges = np.geomspace(*BAND, 11)
    for a, b in zip(edges[:-1], edges[1:]):
        m = (f >= a) & (f < b)
        err = psd[m].mean() / spec.S(f[m]).mean() - 1
        # 10 % (issue); seen: within 3 %, the lowest band losing Hann leakage past f_lo.
        assert abs(err) < 0.10, (spec.name, a, b, err)


@pytest.mark.parametrize("amplitudes", ["fixed", "gaussian"])
def test_trigonometric_series_equals_ifft(amplitudes):
    spec = ChineseSpectrum.create()
    x, z_fft = synthesise(spec, BAND, 400.0, DX, 3, range(20), amplitudes=amplitudes)
    x2, z_trig = synthesise(spec, BAND, 400.0, DX, 3, range(20), "trig", amplitudes=amplitudes)
    np.testing.assert_array_equal(x, x2)
    # Same amplitudes and phases, summed directly: the same function to round-off, hence
    # the same variance and PSD.
    assert np.max(np.abs(z_trig - z_fft)) < 1e-10 * z_fft.std()
    if amplitudes == "fixed":
        np.testing.assert_allclose(z_trig.var(axis=1), chinese_band_integral(*BAND), rtol=1e-2)
    f, p_fft = welch(z_fft, fs=1 / DX, nperseg=1024)
    _, p_trig = welch(z_trig, fs=1 / DX, nperseg=1024)
    np.testing.assert_allclose(p_trig.mean(0), p_fft.mean(0), rtol=1e-6, atol=1e-20)


def test_realisation_alone_equals_member_of_batch():
    spec = GermanSpectrum.create("low")
    _, batch = synthesise(spec, BAND, 512.0, DX, 11, range(64))
    for i in (0, 17, 63):
        _, alone = synthesise(spec, BAND, 512.0, DX, 11, [i])
        np.testing.assert_array_equal(alone[0], batch[i])
    _, shuffled = synthesise(spec, BAND, 512.0, DX, 11, [63, 5, 17])
    np.testing.assert_array_equal(shuffled[2], batch[17])


def test_different_realisations_are_uncorrelated():
    spec = ChineseSpectrum.create()
    _, z = synthesise(spec, BAND, 2048.0, DX, 0, range(201))
    corr = np.array([np.corrcoef(z[i], z[i + 1])[0, 1] for i in range(200)])
    # Independent streams: the mean correlation over 200 pairs is 0 within 0.05.
    assert abs(corr.mean()) < 0.05
    # A different base seed gives a different profile for the same index.
    _, other = synthesise(spec, BAND, 2048.0, DX, 1, [0])
    assert not np.allclose(other[0], z[0])


def test_profile_interpolates_between_samples():
    dx = 0.125
    x = dx * np.arange(4096)
    lam = 8 * dx  # the shortest wave of the default band at the default spacing
    prof = Profile(0.0, dx, np.sin(2 * np.pi * x / lam))
    xs = np.linspace(3.0, 40.0, 5001)
    np.testing.assert_allclose(prof(x[:50]), np.sin(2 * np.pi * x[:50] / lam), atol=1e-12)
    # Catmull-Rom at 8 samples per wavelength: < 1 % of the amplitude (seen 0.1 %).
    assert np.max(np.abs(prof(xs) - np.sin(2 * np.pi * xs / lam))) < 1e-2
    # Periodic beyond the record.
    np.testing.assert_allclose(prof(xs + 4096 * dx), prof(xs), atol=1e-12)


def test_fixed_amplitudes_are_the_thesis_method_bit_for_bit():
    # Chen & Zhai written out here: uniform phases from (seed, i), |X_k| = N sqrt(P_k / 2).
    spec = ChineseSpectrum.create()
    n = 4096
    f, p = bin_powers(spec, BAND, n, DX, "integral")
    _, z = synthesise_record(spec, BAND, n, DX, 5, [0, 9])
    for row, i in zip(z, [0, 9]):
        theta = 2.0 * np.pi * rng_for(5, i).random(len(f))
        X = (n / 2.0) * np.sqrt(2.0 * p) * np.exp(1j * theta)
        np.testing.assert_array_equal(row, np.fft.irfft(X, n=n))


@pytest.mark.parametrize("amplitudes", ["fixed", "gaussian"])
def test_a_realisation_is_the_map_of_its_standard_normals(amplitudes):
    spec = ChineseSpectrum.create()
    n = 4096  # 512 m: the default study's record
    f, p = bin_powers(spec, BAND, n, DX, "integral")
    d = normal_dimension(p, amplitudes)
    # One normal per bin of power (fixed) or two: 254 bins in the default band and record.
    assert (
        d
        == (1 if amplitudes == "fixed" else 2) * np.count_nonzero(p)
        == (254 if amplitudes == "fixed" else 508)
    )
    u = normals(3, [4, 0, 11], p, amplitudes)
    assert u.shape == (3, d)
    _, z = synthesise_record(spec, BAND, n, DX, 3, [4, 0, 11], amplitudes=amplitudes)
    mapped = from_normals(spec, BAND, n, DX, u, amplitudes=amplitudes)
    if amplitudes == "fixed":
        # theta = 2 pi Phi(Phi^-1(U)): U to round-off, so the profile to round-off.
        assert np.max(np.abs(mapped - z)) < 1e-12 * z.std()
    else:
        np.testing.assert_array_equal(mapped, z)
    # The map itself: a unit step in one u component moves one bin only.
    v = u[:1].copy()
    v[0, 0] += 1.0
    delta = np.fft.rfft(from_normals(spec, BAND, n, DX, v, amplitudes=amplitudes)[0] - mapped[0])
    moved = np.flatnonzero(np.abs(delta) > 1e-9 * np.abs(delta).max())
    np.testing.assert_array_equal(moved, [np.flatnonzero(p)[0]])


def test_gaussian_amplitudes_give_a_gaussian_marginal_and_fixed_a_thinner_one():
    spec = ChineseSpectrum.create()
    n, m = 4096, 20000
    _, p = bin_powers(spec, BAND, n, DX, "integral")
    kurt = {}
    for amplitudes in ("fixed", "gaussian"):
        # One point per realisation (x = 0): m independent values of the one-point marginal.
        z0 = synthesise_record(spec, BAND, n, DX, 2, range(m), amplitudes=amplitudes)[1][:, 0]
        kurt[amplitudes] = np.mean(z0**4) / np.mean(z0**2) ** 2
    se = np.sqrt(24.0 / m)  # standard error of the sample kurtosis of a normal: 0.035
    assert abs(kurt["gaussian"] - 3.0) < 3 * se
    # Random phases on fixed amplitudes a_k: kurtosis 3 - 1.5 sum a^4 / (sum a^2)^2 exactly
    # (2.56 here, seen 2.59; gaussian seen 3.03: the longest waves carry most of the variance).
    a2 = 2.0 * p
    exact = 3.0 - 1.5 * np.sum(a2**2) / np.sum(a2) ** 2
    assert exact < 3.0 - 3 * se
    assert abs(kurt["fixed"] - exact) < 3 * se


def test_gaussian_variance_scatters_about_the_band_integral():
    spec = ChineseSpectrum.create()
    n, m = 4096, 2000
    _, p = bin_powers(spec, BAND, n, DX, "integral")
    var = synthesise_record(spec, BAND, n, DX, 4, range(m), amplitudes="gaussian")[1].var(axis=1)
    # var(z) = sum_k P_k (xi_k^2 + eta_k^2) / 2: mean sum P_k (the band integral), standard
    # deviation sqrt(sum P_k^2) (each (xi^2 + eta^2) / 2 is exponential with variance 1).
    sd = np.sqrt(np.sum(p**2))
    assert abs(var.mean() - p.sum()) < 3 * sd / np.sqrt(m)
    assert var.std() / sd == pytest.approx(1.0, abs=0.1)
    np.testing.assert_allclose(p.sum(), chinese_band_integral(*BAND), rtol=1e-5)
    _, fixed = synthesise_record(spec, BAND, n, DX, 4, range(8))
    np.testing.assert_allclose(fixed.var(axis=1), p.sum(), rtol=1e-10)
