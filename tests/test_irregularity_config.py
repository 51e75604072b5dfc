"""Irregularity config group, the sample() API and its one-line errors."""

import sys

import numpy as np
import pytest

import tmem
import tmem.irregularity as irr
from tmem.build import irregularity_source
from tmem.config import checked
from tmem.errors import ConfigError, TmemError
from tmem.irregularity.spectra import ChineseSpectrum, CsvError


def cfg_for(*overrides):
    return tmem.load_config(list(overrides))


def source_of(cfg):
    """The irregularity source of a composed config, checked as a study checks it."""
    return irregularity_source(checked(cfg).irregularity)


def source(*overrides):
    return source_of(cfg_for(*overrides))


@pytest.mark.parametrize("group", ["chinese", "german_low", "german_high", "fra"])
def test_sample_from_config_is_reproducible(group):
    cfg = cfg_for(f"irregularity={group}", "seed=5")
    x, z = irr.sample(source_of(cfg), 300.0, 0.125, seed=5, realisation=2)
    assert x[1] - x[0] == 0.125 and x[-1] + 0.125 >= 400.0  # N dx >= 2 lambda_max
    _, z2 = irr.sample(source_of(cfg), 300.0, 0.125, seed=5, realisation=2)
    np.testing.assert_array_equal(z, z2)
    assert 1e-4 < z.std() < 2e-2  # m: between 0.1 mm and 20 mm RMS


@pytest.mark.parametrize("amplitudes", ["fixed", "gaussian"])
def test_sample_is_the_profile_the_studies_run(amplitudes):
    """``sample`` and a study's ``profiles`` give one model: the same samples on the same
    record (``profiles`` covers its length plus 1 m), Gaussian amplitudes included. With
    fixed amplitudes every profile of the periodic record has the variance sum a_k^2 / 2
    (Parseval); Gaussian ones scatter about it."""
    src = source("irregularity=chinese", f"irregularity.amplitudes={amplitudes}")
    variances = []
    for i in range(12):
        _, z = irr.sample(src, 301.0, src.dx, seed=3, realisation=i)
        np.testing.assert_array_equal(z, src.profiles(7.0, 300.0, 3, [i])[0].z)
        variances.append(z.var())
    cov = np.std(variances) / np.mean(variances)
    assert cov < 1e-12 if amplitudes == "fixed" else cov > 0.1


def test_sample_from_spectrum_uses_its_valid_band():
    spec = ChineseSpectrum.create()
    x, z = irr.sample(spec, 512.0, 0.125, seed=0, realisation=0)
    assert len(x) == 4096
    np.testing.assert_allclose(z.var(), spec.variance(*spec.valid), rtol=1e-4)


def test_percentile_scales_variance():
    base = irr.sample(source("irregularity=chinese"), 512, 0.125, 0, 0)[1]
    p90 = irr.sample(
        source("irregularity=chinese", "irregularity.percentile=90"), 512, 0.125, 0, 0
    )[1]
    # Same phases, spectrum times -ln(0.1): amplitudes scale by its square root. The two
    # inverse FFTs round differently, by ~1e-16 of the profile's scale on every sample:
    # relative to the scale, not to each sample (a sample near a zero crossing, e.g.
    # -2.3e-7 m against 6e-4 m, would carry 1e-12 relative on some machines).
    expected = base * np.sqrt(-np.log(0.1))
    np.testing.assert_allclose(p90, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))


def test_tabulated_spectrum_reproduces_chinese(tmp_path):
    spec = ChineseSpectrum.create()
    f = np.geomspace(0.005, 0.5, 400)
    path = tmp_path / "psd.csv"
    path.write_text("f,S\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(f, spec.S(f))))
    cfg = cfg_for("irregularity=tabulated", f"irregularity.path={path}")
    tab = source_of(cfg).spectrum
    ff = np.geomspace(0.006, 0.45, 50)
    # Log-log interpolation of a piecewise power law: exact away from the breakpoints,
    # within the 400-point table's resolution at them.
    np.testing.assert_allclose(tab.S(ff), spec.S(ff), rtol=2e-3)


def test_measured_profile_is_deterministic(tmp_path):
    path = tmp_path / "profile.csv"
    x = np.arange(0, 300.0, 0.25)
    path.write_text("x,z\n" + "".join(f"{a},{1e-3 * np.sin(a / 7)}\n" for a in x))
    cfg = cfg_for("irregularity=measured", f"irregularity.path={path}")
    xs, zs = irr.sample(source_of(cfg), 100.0, 0.5, seed=0, realisation=9)
    np.testing.assert_allclose(zs, 1e-3 * np.sin(xs / 7), atol=1e-8)
    with pytest.raises(TmemError, match="covers"):
        irr.MeasuredProfile.from_csv(path)(np.array([400.0]))
    # As the engines take it: resampled at irregularity.dx over the run, the same for
    # every realisation. Off the file's points, its linear interpolation errs by at most
    # h^2 / 8 max|z''| (h = 0.25 m) and the cubic on the samples by dx^3 / 6 max|z'''|.
    prof = source_of(cfg).profiles(5.0, 100.0, 0, [0, 1])
    assert prof[0] is prof[1] and prof[0].dx == cfg.irregularity.dx
    xr = np.linspace(5.0, 105.0, 1001)
    bound = 1e-3 * (0.25**2 / 8 / 7**2 + cfg.irregularity.dx**3 / 6 / 7**3)
    assert np.max(np.abs(prof[0](xr) - 1e-3 * np.sin(xr / 7))) < bound
    with pytest.raises(ConfigError, match=r"irregularity.path=.*covers x = 0..299.75 m"):
        source_of(cfg).profiles(0.0, 400.0, 0, [0])


@pytest.mark.parametrize(
    "overrides, key, valid",
    [
        (
            ["irregularity=chinese", "irregularity.percentile=0"],
            "irregularity.percentile",
            "(0, 100)",
        ),
        (
            ["irregularity=chinese", "irregularity.percentile=100"],
            "irregularity.percentile",
            "(0, 100)",
        ),
        (["irregularity=chinese", "irregularity.type=swiss"], "irregularity.type", "chinese"),
        (["irregularity=chinese", "irregularity.band=[1,200]"], "irregularity.band", "2-200 m"),
        (["irregularity=german_low", "irregularity.band=[2,1000]"], "irregularity.band", "1-300 m"),
        (["irregularity=fra", "irregularity.track_class=7"], "irregularity.track_class", "1..6"),
        (["irregularity=chinese", "irregularity.dx=0.5"], "irregularity.dx", "lambda_min / 8"),
    ],
)
def test_bad_irregularity_config(overrides, key, valid):
    cfg = cfg_for(*overrides)
    with pytest.raises(ConfigError) as err:
        source_of(cfg)
    msg = str(err.value)
    assert key in msg and valid in msg and "\n" not in msg


CSV_CASES = [
    ("psd.csv", "f,S\n0.01,1e-6\n0.02,abc\n", "tabulated", ":3: not a number"),
    ("psd.csv", "f,S\n0.01,1e-6\n0.02,-1e-7\n", "tabulated", ":3: S must be > 0"),
    ("psd.csv", "f,S\n0.02,1e-6\n0.01,1e-7\n", "tabulated", ":3: f must increase"),
    ("prof.csv", "x,z\n0,0\n1,0.001\n0.5,0\n", "measured", ":4: x must increase"),
    ("prof.csv", "x;z\n0;0\n", "measured", ":1: header must be 'x,z'"),
    ("prof.csv", b"\x7fELF\x02\x01\x01\x00\xd0\xff\xfe", "measured", "not a readable text CSV"),
]


@pytest.mark.parametrize("name, text, kind, message", CSV_CASES)
def test_malformed_csv_names_file_and_line(tmp_path, name, text, kind, message):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    cfg = cfg_for(f"irregularity={kind}", f"irregularity.path={path}")
    with pytest.raises(CsvError) as err:
        source_of(cfg)
    assert str(path) in str(err.value) and message in str(err.value)


def test_cli_reports_irregularity_errors_in_one_line(tmp_path, refused):
    """Through the command line's check, in this process (conftest.refused)."""
    for args, expect in [
        (["irregularity=measured", f"irregularity.path={tmp_path}/missing.csv"], "file not found"),
        (["irregularity=chinese", "irregularity.percentile=150"], "irregularity.percentile"),
        (["irregularity=swiss"], "Could not find 'irregularity/swiss'"),
        (["irregularity=measured", f"irregularity.path={sys.executable}"], "not a readable text"),
    ]:
        code, out = refused([*args, f"hydra.run.dir={tmp_path}"])
        assert code == 2
        assert len(out.err.strip().splitlines()) == 1 and expect in out.err
