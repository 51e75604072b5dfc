"""The mixture importance sampler against exact probabilities of analytic limit states in
the model's dimension (SPEC 9; the engine is not involved): the cases of
tests/test_subset.py and a union of many half-spaces, as a passage's failure is a union
over the places along the window."""

import numpy as np
import pandas as pd
import pytest
from scipy.special import ndtr, ndtri
from test_subset import CASES, RUNS, D, assert_unbiased_with_its_scatter

from tmem import mixture


def union(k: int, p_each: float):
    """Failure when any of ``k`` orthogonal linear states fails (``u_j > beta``, the
    first ``k`` axes): ``P = 1 - (1 - Phi(-beta))^k``; its design points ``beta e_j``."""
    beta = -ndtri(p_each)
    exact = float(-np.expm1(k * np.log1p(-ndtr(-beta))))
    mu = np.zeros((k, D))
    mu[np.arange(k), np.arange(k)] = beta
    return (lambda u: np.max(u[:, :k], axis=1)), beta, exact, mu


def design_points(case: str) -> np.ndarray:
    """The design points of the cases of tests/test_subset.py: ``beta a`` for the linear
    states, one per branch of the series system."""
    _, beta, _ = CASES[case]
    if case.startswith("linear"):
        return beta * np.ones((1, D)) / np.sqrt(D)
    a = np.zeros((2, D))
    a[0, : D // 2] = 1 / np.sqrt(D // 2)
    a[1, D // 2 :] = 1 / np.sqrt(D - D // 2)
    return beta * a


SAMPLES = 400
STUDIES = {
    **{c: (*CASES[c], design_points(c)) for c in ("linear_1e-6", "series_7e-6")},
    # One component per place along a window: 127 places, 1e-6 in all.
    "union_127": union(127, 1e-6 / 127),
}


@pytest.mark.parametrize("case", list(STUDIES))
def test_mixture_sampling_is_unbiased_and_states_its_scatter(case):
    g, t, exact, mu = STUDIES[case]
    family = mixture.Family.equal(mu)
    estimates, covs = [], []
    for run in range(RUNS):
        p, cov, _ = mixture.run(g, family, t, SAMPLES, seed=run, batch=100)
        estimates.append(p)
        covs.append(cov)
    assert_unbiased_with_its_scatter(estimates, covs, exact)


def test_a_family_off_the_design_points_stays_unbiased():
    """Centres at 0.8 of the design points' distance, and one centre for the two branches
    of the series system (its other branch reached only by the mixture's tails): the
    estimate is unbiased for any family, only less efficient."""
    g, t, exact, mu = STUDIES["linear_1e-6"]
    p, cov, _ = mixture.run(g, mixture.Family.equal(0.8 * mu), t, 4000, seed=7)
    assert abs(p - exact) < 3 * cov * p and cov < 0.2
    g, t, exact, mu = STUDIES["series_7e-6"]
    half = mixture.Family(mu, np.array([0.9, 0.1]))
    p, cov, _ = mixture.run(g, half, t, 4000, seed=8)
    assert abs(p - exact) < 3 * cov * p


def test_samples_are_the_same_in_any_batch_and_resume_where_they_stopped():
    g, t, _, mu = STUDIES["union_127"]
    family = mixture.Family.equal(mu)
    whole = mixture.run(g, family, t, 50, seed=3, batch=50)
    small = mixture.run(g, family, t, 50, seed=3, batch=7)
    assert whole[:2] == small[:2]
    np.testing.assert_array_equal(np.stack(whole[2]["u"]), np.stack(small[2]["u"]))
    part = mixture.run(g, family, t, 20, seed=3, batch=7)[2]
    resumed = mixture.run(g, family, t, 50, seed=3, batch=7, done=part)
    assert resumed[:2] == whole[:2]


def test_weights_are_the_exact_density_ratio():
    """``phi(u) / q(u)`` against the densities computed directly (two components)."""
    mu = np.array([[1.0, 0.0, 2.0], [0.0, -1.0, 0.5]])
    family = mixture.Family(mu, np.array([0.3, 0.7]))
    u = np.random.default_rng(0).standard_normal((5, 3))

    def phi(x):
        return np.exp(-0.5 * np.sum(x * x, axis=-1)) / (2 * np.pi) ** 1.5

    q = 0.3 * phi(u - mu[0]) + 0.7 * phi(u - mu[1])
    np.testing.assert_allclose(np.exp(family.log_weight(u)), phi(u) / q, rtol=1e-12)


def test_a_threshold_below_the_median_is_answered_at_least_half_within_0_1():
    """A threshold on the wrong side of the median (``threshold=-0.1`` of the unloading
    rate): the fit's plain passages say "at least 0.5", their fraction with its Wilson
    interval, as subset simulation's level 0 does; and any estimate's interval stays in
    [0, 1] (a lognormal one reached 1.0126 at P = 0.99559)."""
    from tmem import subset
    from tmem.stats import wilson_interval
    from tmem.studies import importance
    from tmem.studies.rare_event import AT_LEAST_HALF, Settings

    rng = np.random.default_rng(1)
    plain, y = rng.normal(0.3, 0.1, 63), rng.normal(0.3, 0.1, 200)
    samples = pd.DataFrame({"y": y, "log_weight": np.zeros_like(y)})
    settings = Settings("unloading_rate", -0.1, 0.1, 1000, 8, None, "mixture", 200)
    fit = {"passages": 64 + 200, "plain_y": plain}
    answer = importance.Result(settings, 0.95, samples, fit).answer
    assert answer.state == AT_LEAST_HALF and answer.probability == np.mean(plain > -0.1)
    assert (answer.ci_low, answer.ci_high) == wilson_interval(63, 63, 0.95)
    assert 0 <= answer.ci_low <= answer.probability <= answer.ci_high <= 1
    assert subset.interval(0.99559, 0.0085, 0.95)[1] == 1.0


def test_the_fit_in_blocks_is_one_least_squares_of_all_rows(monkeypatch):
    """The frequency response fitted block by block (a tall-skinny QR, memory bounded)
    equals LAPACK's least squares of all the rows at once (``np.linalg.lstsq``) to
    round-off, and recovers the response of a linear model from noisy passages."""
    from tmem import design_points as dp

    rng = np.random.default_rng(3)
    bins = dp.Bins(np.linspace(0.01, 0.4, 30), rng.uniform(1e-4, 1e-3, 30), 2.0)
    h_true = rng.normal(0, 1e8, (2, 30)) + 1j * rng.normal(0, 1e8, (2, 30))
    u = rng.standard_normal((7, 60))
    x = np.sort(rng.uniform(0, 60, (7, 900, 2)), axis=1)
    rows = [[dp._regressors(bins, u[p], x[p, :, w]) for p in range(7)] for w in range(2)]
    coef_true = np.concatenate([h_true.real, h_true.imag], axis=1)
    force = np.stack([np.stack([rows[w][p] @ coef_true[w] for w in range(2)], axis=1)
                      for p in range(7)]) + rng.normal(0, 50.0, (7, 900, 2))  # fmt: skip
    monkeypatch.setattr(dp, "FIT_ROWS", 100)  # 9 blocks a passage
    h, residual = dp.frequency_response(bins, u, x, force)
    for w in range(2):
        a, b = np.vstack(rows[w]), force[:, :, w].ravel()
        coef = np.linalg.lstsq(a, b, rcond=None)[0]
        np.testing.assert_allclose(h[w], coef[:30] + 1j * coef[30:], rtol=1e-9)
        misfit = np.sqrt(np.mean((a @ coef - b) ** 2) / np.mean(b**2))
        assert residual[w] == pytest.approx(misfit, rel=1e-9)
        np.testing.assert_allclose(h[w], h_true[w], rtol=0.05)
