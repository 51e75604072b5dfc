"""Importance sampling with a mixture about a family of design points (SPEC 9), a second
estimator of ``P(y > t)`` that shares nothing with subset simulation's levels.

The failure domain of a passage is a union: the wheel may unload at any place along the
window, and each place has its own most probable failure ``mu_j`` (its design point) in
the standard-normal space of ``u``. Sampling from one shifted normal covers one of them
(experiments/rare_event 5c). The mixture

    q(u) = sum_j w_j phi(u - mu_j),   sum_j w_j = 1,

covers all: sample ``i`` picks a component ``j`` with probability ``w_j`` and draws
``u = mu_j + z``, ``z ~ N(0, I)``; its weight is

    phi(u) / q(u) = 1 / sum_j w_j exp(mu_j . u - |mu_j|^2 / 2),

and ``P = mean(1[y > t] phi/q)`` with the CoV of that mean from the samples' scatter
(they are independent: no chain correlation to pay for). The estimate is unbiased for
any family, since ``q > 0`` everywhere; a family close to the true design points makes
it efficient (Au & Beck 2001, "First excursion probabilities for linear systems by very
efficient importance sampling", weight their elementary events by ``P(E_j)`` as ``w_j``
does here). No engine and no config: :mod:`tmem.studies.rare_event` brings both, and
:mod:`tmem.design_points` the model's family.

Random numbers: sample ``i`` draws its component and then its ``z`` from the stream
``(seed, MIXTURE_TAG, i)``, so a run is the same whatever the batch size of
``evaluate``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.special import logsumexp

#: Marks the mixture sampler's streams apart from the realisations' and the chains'.
MIXTURE_TAG = 0x4D58  # "MX"


@dataclass(frozen=True)
class Family:
    """The mixture's components: centres ``mu[J, d]`` and weights ``w[J]`` (summing to
    1)."""

    mu: np.ndarray
    w: np.ndarray

    def __post_init__(self):
        mu, w = np.atleast_2d(np.asarray(self.mu, dtype=float)), np.asarray(self.w, dtype=float)
        if w.shape != (len(mu),) or np.any(w < 0) or not np.isclose(w.sum(), 1.0):
            raise ValueError("a family needs one weight >= 0 per centre, summing to 1")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "w", w / w.sum())

    @classmethod
    def equal(cls, mu) -> Family:
        mu = np.atleast_2d(mu)
        return cls(mu, np.full(len(mu), 1.0 / len(mu)))

    @property
    def dimension(self) -> int:
        return self.mu.shape[1]

    def draw(self, seed: int, samples) -> tuple[np.ndarray, np.ndarray]:
        """``(u[len(samples), d], component[len(samples)])`` of the samples ``samples``."""
        cdf = np.cumsum(self.w)
        u, comp = [], []
        for i in samples:
            rng = np.random.default_rng(
                np.random.SeedSequence(seed, spawn_key=(MIXTURE_TAG, int(i)))
            )
            j = min(int(np.searchsorted(cdf, rng.random(), side="right")), len(cdf) - 1)
            comp.append(j)
            u.append(self.mu[j] + rng.standard_normal(self.dimension))
        return np.stack(u), np.asarray(comp)

    def log_weight(self, u: np.ndarray) -> np.ndarray:
        """``log(phi(u) / q(u))`` of each row of ``u``."""
        half = 0.5 * np.einsum("jd,jd->j", self.mu, self.mu)
        return -logsumexp(np.atleast_2d(u) @ self.mu.T - half, b=self.w, axis=1)


def estimate(y: np.ndarray, log_weight: np.ndarray, t: float) -> tuple[float, float]:
    """``(P(y > t), CoV)`` from the samples' responses and log weights."""
    w = np.where(np.asarray(y) > t, np.exp(log_weight), 0.0)
    p = float(w.mean())
    if p == 0.0 or len(w) < 2:
        return p, np.inf
    return p, float(w.std(ddof=1) / np.sqrt(len(w)) / p)


def run(evaluate, family: Family, t: float, n: int, seed: int = 0, batch: int = 64,
        done: pd.DataFrame | None = None, on_batch=None):  # fmt: skip
    """``(P(y > t), CoV, table)`` from ``n`` samples of ``family``: ``evaluate(u)``
    returns the responses (and optionally a table of the caller's columns) of the rows
    of ``u``, ``batch`` rows a call. ``done``: the table of samples already evaluated
    (a resumed run continues after them); ``on_batch(table)`` after each call.
    ``table`` has per sample its index, component, ``y``, log weight and ``u``."""
    tables = [] if done is None or done.empty else [done]
    start = 0 if done is None else len(done)
    for first in range(start, n, batch):
        samples = np.arange(first, min(first + batch, n))
        u, comp = family.draw(seed, samples)
        out = evaluate(u)
        y, extra = out if isinstance(out, tuple) else (out, None)
        y = np.asarray(y, dtype=float)
        if y.shape != (len(u),) or not np.all(np.isfinite(y)):
            raise ValueError(f"evaluate must return {len(u)} finite responses")
        head = pd.DataFrame({"sample": samples, "component": comp, "y": y,
                             "log_weight": family.log_weight(u), "u": list(u)})  # fmt: skip
        if extra is not None:
            extra = extra.reset_index(drop=True).drop(columns=list(head), errors="ignore")
            head = pd.concat([head, extra], axis=1)
        tables.append(head)
        if on_batch is not None:
            on_batch(head)
    table = pd.concat(tables, ignore_index=True)
    p, cov = estimate(table["y"].to_numpy(), table["log_weight"].to_numpy(), t)
    return p, cov, table
