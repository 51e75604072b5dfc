"""Statistics across realisations: intervals that cover and shrink as they should."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats as st

from tmem import stats

#: The tests' confidence and bootstrap resamples (a study takes its statistics.*).
CONF, BOOT = 0.95, 2000
SETTINGS = {"confidence": CONF, "n_boot": BOOT, "return_periods": (10, 100, 1000)}


def test_t_interval_shrinks_like_one_over_sqrt_n():
    rng = np.random.default_rng(0)
    x = rng.normal(5.0, 2.0, 4096)
    rows = stats.convergence_table(x, CONF)
    widths = {r["n"]: r["half_width"] for r in rows}
    # Quadrupling N halves the half-width (sample std noise: 10 % at these sizes).
    for n in (64, 256, 1024):
        assert widths[4 * n] / widths[n] == pytest.approx(0.5, rel=0.1)
    assert rows[-1]["n"] == 4096


def test_t_interval_and_bootstrap_cover_true_mean_at_95_percent():
    rng = np.random.default_rng(1)
    true_mean = 1.0  # exponential(1): skewed, as extreme-value metrics are
    hits_t = hits_b = 0
    repeats = 400
    for i in range(repeats):
        x = rng.exponential(1.0, 60)
        s = stats.summary(x, CONF)
        hits_t += s["ci_low"] <= true_mean <= s["ci_high"]
        lo, hi = stats.bootstrap_ci(x, confidence=CONF, n_boot=1000, seed=i)
        hits_b += lo <= true_mean <= hi
    # Binomial noise of 400 repeats at p = 0.95 is 1.1 %: +-4 % is about 3.5 sigma;
    # the percentile bootstrap undercovers a little at n = 60.
    assert 0.91 <= hits_t / repeats <= 0.99
    assert 0.90 <= hits_b / repeats <= 0.99


def test_reduction_rate_reproduces_thesis_table_7_1():
    # Thesis Table 7.1: P1 = 74.68 kN, P2 = 63.44 kN -> 0.0814.
    out = stats.wheel_load_reduction_rate(
        [74.68e3] * 3, [63.44e3] * 3, confidence=CONF, n_boot=BOOT
    )
    assert out["rate"] == pytest.approx(0.0814, abs=5e-5)
    assert out["ci_low"] == pytest.approx(out["rate"]) == pytest.approx(out["ci_high"])


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (17, 250)])
def test_wilson_interval_matches_scipy(k, n):
    ref = st.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = stats.wilson_interval(k, n, CONF)
    assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)


def test_exceedance_counts_strictly_above():
    rates = [0.1, 0.5, 0.61, 0.7, 0.9]
    out = stats.exceedance(rates, [0.6, 0.65, 0.8], CONF)
    assert [o["fraction"] for o in out] == [0.6, 0.4, 0.2]


@pytest.mark.parametrize("c, loc, scale", [(-0.1, 80e3, 3e3), (0.07, 78e3, 770.0)])
def test_gev_fit_recovers_return_levels(c, loc, scale):
    """The second case is the default study's maximum contact force (loc/scale ~ 100),
    where a fit on the raw values failed (return level 6.6e10 N)."""
    x = st.genextreme.rvs(c, loc, scale, size=4000, random_state=2)
    fit = stats.gev_fit(x, return_periods=(10, 100))
    for T in (10, 100):
        true = st.genextreme.ppf(1 - 1 / T, c, loc, scale)
        # 4000 samples: return levels within 1 % (sampling error ~0.3-0.6 %).
        assert fit[f"return_level_{T}"] == pytest.approx(true, rel=1e-2)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="at least 2"):
        stats.summary([1.0], CONF)
    with pytest.raises(ValueError, match="finite"):
        stats.summary([1.0, np.nan], CONF)


def test_metric_table_gives_every_statistic_of_a_scenario():
    rng = np.random.default_rng(3)
    n = 200
    fmax = 80e3 + 5e3 * rng.gumbel(size=n)
    fmin = 60e3 - 4e3 * rng.gumbel(size=n)
    rate = (68670.0 - fmin) / 68670.0
    rows = {"contact_force_max": fmax, "contact_force_min": fmin, "unloading_rate": rate}
    table = {
        r["metric"]: r for r in stats.metric_table(rows, **SETTINGS, unloading_limits=(0.1, 0.2))
    }
    fm = table["contact_force_max"]
    assert fm["mean"] == pytest.approx(fmax.mean(), rel=1e-14)
    assert fm["boot_low"] < fm["mean"] < fm["boot_high"]
    gev = stats.gev_fit(fmax, return_periods=(10, 100, 1000))
    assert fm["return_level_100"] == pytest.approx(gev["return_level_100"], rel=1e-12)
    # GEV only for maxima: not for minima, nor for the unloading rate (an atom at 1).
    assert "gev_c" not in table["contact_force_min"] and "gev_c" not in table["unloading_rate"]
    red = stats.wheel_load_reduction_rate(fmax, fmin, confidence=CONF, n_boot=BOOT)
    assert table["wheel_load_reduction_rate"]["mean"] == pytest.approx(red["rate"], rel=1e-14)
    assert table["wheel_load_reduction_rate"]["ci_low"] == pytest.approx(red["ci_low"])
    above = table["unloading_rate_above_0.1"]
    assert above["mean"] == np.count_nonzero(rate > 0.1) / n
    assert (above["ci_low"], above["ci_high"]) == stats.wilson_interval(
        int(np.count_nonzero(rate > 0.1)), n, CONF
    )
    # Too few realisations for a GEV fit: no return levels rather than wild ones.
    small = {
        r["metric"]: r
        for r in stats.metric_table(
            {"contact_force_max": fmax[:20]}, **SETTINGS, unloading_limits=()
        )
    }
    assert "return_level_100" not in small["contact_force_max"]


def test_running_interval_equals_the_summary_of_each_prefix():
    """Large offset, small spread (contact forces): the shifted sums lose nothing."""
    x = 78e3 + 800.0 * np.random.default_rng(5).standard_normal(300)
    N, mean, half = stats.running_interval(x, CONF)
    for n in (2, 3, 17, 300):
        s = stats.summary(x[:n], CONF)
        assert mean[n - 2] == pytest.approx(s["mean"], rel=1e-14)
        # Round-off of two summation orders (seen 8e-14 over all prefixes).
        assert half[n - 2] == pytest.approx(s["ci_high"] - s["mean"], rel=1e-12)


def test_bootstrap_in_chunks_draws_the_same_resamples(monkeypatch):
    """Resamples are drawn in chunks to bound memory at any number of realisations; the
    chunking changes no number."""
    x = np.random.default_rng(4).normal(size=3000)
    y = x + np.random.default_rng(5).normal(size=3000)
    whole = (
        stats.bootstrap_ci(x, confidence=CONF, n_boot=500),
        stats.wheel_load_reduction_rate(x + 9, y + 5, confidence=CONF, n_boot=BOOT),
    )
    monkeypatch.setattr(stats, "BOOT_CHUNK", 7 * x.size)
    assert (
        stats.bootstrap_ci(x, confidence=CONF, n_boot=500),
        stats.wheel_load_reduction_rate(x + 9, y + 5, confidence=CONF, n_boot=BOOT),
    ) == whole


def test_a_metric_that_cannot_be_negative_has_an_interval_that_cannot_either():
    """A few realisations of a skewed, non-negative metric: the t-interval of the mean
    reaches below 0, and the summary cuts it at the metric's range (a contact force is
    never a pull; the unloading rate is at most 1); a metric without a sign by definition
    keeps its t-interval."""
    from tmem.scenario import Statistics
    from tmem.study import summary_table

    force = np.array([1e3, 2e3, 1.5e3, 1e3, 5e6])  # one passage far off the rest
    rate = 1 - force / 1e3  # the unloading rate of these minima, P0 = 1 kN
    assert stats.summary(force, 0.95)["ci_low"] < 0 and stats.summary(rate, 0.95)["ci_high"] > 1
    rows = pd.DataFrame({"realisation": range(5), "contact_force_max": force,
                         "unloading_rate": rate, "pad_force_max": -force})  # fmt: skip
    table = summary_table(rows, {}, Statistics(0.95, 200, (0.6,), (10,))).set_index("metric")
    assert table.loc["contact_force_max", "ci_low"] == 0.0
    assert table.loc["contact_force_max", "ci_high"] == stats.summary(force, 0.95)["ci_high"]
    assert table.loc["unloading_rate", "ci_high"] == 1.0
    assert table.loc["pad_force_max", "ci_high"] == stats.summary(-force, 0.95)["ci_high"] > 0
