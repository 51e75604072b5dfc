"""Subset simulation against exact probabilities of analytic limit states in the model's
dimension (SPEC 9; the engine is not involved)."""

import numpy as np
import pytest
from scipy.special import ndtr, ndtri

from tmem import subset
from tmem.irregularity.synthesis import rng_for

#: u's dimension in the default study (254 bins of power in the default band and record).
D = 254
RUNS = 50
N, P0 = 1000, 0.1


def standard_normals(seed: int, n: int, d: int) -> np.ndarray:
    """Level 0: ``n`` standard-normal vectors from ``(seed, i)``, as a study draws them."""
    return np.stack([rng_for(seed, i).standard_normal(d) for i in range(n)])


def linear(beta: float):
    a = np.ones(D) / np.sqrt(D)  # a unit direction shared by every component
    return lambda u: u @ a, beta, float(ndtr(-beta))


def series_system(beta: float):
    """Failure when either of two orthogonal linear states fails:
    P = 1 - (1 - Phi(-beta))^2."""
    a1 = np.zeros(D)
    a1[: D // 2] = 1 / np.sqrt(D // 2)
    a2 = np.zeros(D)
    a2[D // 2 :] = 1 / np.sqrt(D - D // 2)
    return lambda u: np.maximum(u @ a1, u @ a2), beta, float(1 - ndtr(beta) ** 2)


CASES = {
    "linear_1e-3": linear(-ndtri(1e-3)),
    "linear_1e-5": linear(-ndtri(1e-5)),
    "linear_1e-6": linear(-ndtri(1e-6)),
    "series_7e-6": series_system(4.5),
}


@pytest.mark.parametrize("case", list(CASES))
def test_subset_simulation_is_unbiased_and_states_its_scatter(case):
    g, t, exact = CASES[case]
    estimates, covs = [], []
    for run in range(RUNS):
        levels = subset.run(g, standard_normals(10_000 + run, N, D), t, P0, seed=run)
        p, cov = subset.estimate(levels, t, P0)
        estimates.append(p)
        covs.append(cov)
    assert_unbiased_with_its_scatter(estimates, covs, exact)


def assert_unbiased_with_its_scatter(estimates, covs, exact: float) -> None:
    """The issue's criteria over independent runs: the mean within 2 standard errors of
    the exact value, and the observed scatter within a factor 1.5 of the reported CoV."""
    estimates = np.asarray(estimates)
    se = estimates.std(ddof=1) / np.sqrt(len(estimates))
    assert abs(estimates.mean() - exact) < 2 * se, (estimates.mean() / exact, se / exact)
    observed = estimates.std(ddof=1) / estimates.mean()
    assert 1 / 1.5 < observed / np.mean(covs) < 1.5, (observed, np.mean(covs))


def test_every_state_is_its_response_in_its_level_and_reproducible():
    series, t, _ = CASES["series_7e-6"]

    def g(u):  # row by row: a matrix product's bits depend on its shape
        return np.array([series(row[None, :])[0] for row in u])

    u0 = standard_normals(3, N, D)
    levels = subset.run(g, u0, t, P0, seed=3)
    for level in levels:
        np.testing.assert_array_equal(g(level.u), level.y)  # each state is its response
        assert np.all(level.y > level.b)
        seeds = N if level.index == 0 else np.count_nonzero(levels[level.index - 1].y > level.b)
        assert len(level.evaluations) == N - (0 if level.index == 0 else seeds)

    # The same seed, the same levels, whatever the batches evaluate is called with.
    def in_halves(u):
        k = len(u) // 2
        return np.concatenate([g(u[:k]), g(u[k:])])

    again = subset.run(in_halves, u0, t, P0, seed=3)
    assert [lv.b for lv in again] == [lv.b for lv in levels]
    assert subset.estimate(again, t, P0) == subset.estimate(levels, t, P0)


def test_importance_sampling_at_the_design_point_is_unbiased():
    g, t, exact = CASES["linear_1e-6"]
    # The design point of g = a.u - beta is beta a: the shifted normal's estimate.
    a = np.ones(D) / np.sqrt(D)
    p, cov, table = subset.importance_sampling(g, t * a, t, 2000, seed=0)
    assert len(table) == 2000 and cov < 0.1
    assert abs(p - exact) < 3 * cov * p
