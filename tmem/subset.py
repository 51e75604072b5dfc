"""Subset simulation (Au & Beck 2001; SPEC 9) in the standard-normal space of ``u``.

Failure is ``y(u) > t`` for a scalar response ``y`` (the caller signs a metric so that
its failure side is above). Level 0 is plain Monte Carlo with ``N`` samples; level ``i``'s
threshold ``b_i`` is the ``(1 - p0)`` quantile of level ``i - 1``'s responses, and its
``N p0`` seeds (the samples above it) grow Markov chains whose states stay above ``b_i``,
until a level has at least ``N p0`` samples beyond ``t``:
``P = p0^m * N_t / N`` at level ``m``. (A chain repeats a state when it rejects a move,
so responses tie; where a tie falls on the quantile, every state of the tied value is a
seed and their fraction replaces ``p0`` in the product.)

The move is the preconditioned Crank-Nicolson proposal ``v = rho u + sqrt(1 - rho^2) xi``,
``xi ~ N(0, I)``, accepted when ``y(v) > b_i``: it keeps the standard normal invariant in
any dimension, so its acceptance does not fall with the few hundred to thousand
components of ``u``. ``sigma = sqrt(1 - rho^2)`` adapts between chain steps towards an
acceptance of 0.44 (Papaioannou et al. 2015). All chains of a level advance together:
one call of ``evaluate`` per chain step, with every chain's candidate.

Random numbers: chain ``j`` of level ``i`` draws its ``xi`` in order from the stream
``(seed, STREAM_TAG, i, j)``, step after step, so a run is the same whatever the batch
size of ``evaluate``; level 0's ``u`` is the caller's (a study's realisations
``0 .. N - 1``). No engine and no config: :mod:`tmem.studies.rare_event` brings both.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.special import ndtri

#: Marks the chains' streams apart from the realisations' ``(seed, i)``.
STREAM_TAG = 0x5353  # "SS"
#: Target acceptance rate of the adaptive move, and the move's first scale.
TARGET_ACCEPTANCE = 0.44
FIRST_SIGMA = 0.6


@dataclass
class Level:
    """One level: its threshold ``b`` (``-inf`` at level 0), its ``N`` states (``u``,
    ``y``, the chain and step that reached each), the evaluations it made (a table:
    ``chain, step, accepted, y`` and the caller's columns, with ``u`` in ``candidates``),
    the move's scale after each step, and ``next_sigma`` to start the next level with."""

    index: int
    b: float
    u: np.ndarray
    y: np.ndarray
    chain: np.ndarray
    step: np.ndarray
    evaluations: pd.DataFrame
    candidates: np.ndarray
    sigmas: np.ndarray = field(default_factory=lambda: np.zeros(0))
    next_sigma: float = FIRST_SIGMA

    @property
    def n(self) -> int:
        return len(self.y)

    def fraction_above(self, t: float) -> float:
        return float(np.mean(self.y > t))

    def gamma(self, t: float) -> float:
        """Au & Beck's correlation factor ``gamma`` of the indicator ``y > t`` over the
        level's chains (0 at level 0: independent samples)."""
        if self.index == 0:
            return 0.0
        ind = (self.y > t).astype(float)
        p = ind.mean()
        r0 = p * (1.0 - p)
        if r0 == 0.0:
            return 0.0
        chains = [
            ind[self.chain == j][np.argsort(self.step[self.chain == j])]
            for j in np.unique(self.chain)
        ]
        n_s = max(len(c) for c in chains)
        gamma = 0.0
        for k in range(1, n_s):
            pairs = [c[:-k] * c[k:] for c in chains if len(c) > k]
            n_pairs = sum(len(x) for x in pairs)
            rho = (sum(x.sum() for x in pairs) / n_pairs - p * p) / r0
            gamma += 2.0 * (n_pairs / self.n) * rho
        return gamma

    def cov2(self, t: float) -> float:
        """Squared CoV of the level's estimate of ``P(y > t | y > b)``."""
        p = self.fraction_above(t)
        if p == 0.0:
            return np.inf
        return (1.0 - p) / (self.n * p) * (1.0 + self.gamma(t))


def chain_lengths(n: int, n_seeds: int) -> np.ndarray:
    """States per chain: ``n`` shared as evenly as ``n_seeds`` chains allow."""
    return n // n_seeds + (np.arange(n_seeds) < n % n_seeds)


def _generator(seed: int, key: tuple) -> np.random.Generator:
    key = tuple(int(k) for k in key)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=key)))


def stream(seed: int, level: int, chain: int) -> np.random.Generator:
    """The move's normals of chain ``chain`` at level ``level``."""
    return _generator(seed, (STREAM_TAG, level, chain))


def _evaluate(evaluate, u):
    out = evaluate(u)
    y, table = out if isinstance(out, tuple) else (out, None)
    y = np.asarray(y, dtype=float)
    if y.shape != (len(u),) or not np.all(np.isfinite(y)):
        raise ValueError(f"evaluate must return {len(u)} finite responses")
    table = pd.DataFrame(index=range(len(u))) if table is None else table.reset_index(drop=True)
    return y, table


def _table(level, chain, step, accepted, y, extra: pd.DataFrame) -> pd.DataFrame:
    head = pd.DataFrame(
        {"level": level, "chain": chain, "step": step, "accepted": accepted, "y": y}
    )
    return pd.concat([head, extra.drop(columns=list(head), errors="ignore")], axis=1)


def first_level(evaluate, u0: np.ndarray) -> Level:
    """Level 0: plain Monte Carlo on the rows of ``u0``."""
    y, extra = _evaluate(evaluate, u0)
    n = len(u0)
    idx = np.arange(n)
    table = _table(0, idx, 0, True, y, extra)
    return Level(0, -np.inf, u0, y, idx, np.zeros(n, int), table, u0)


def next_threshold(level: Level, p0: float) -> float:
    """``b``: between the ``N p0``-th largest response of ``level`` and the next smaller
    distinct one, so at least ``N p0`` states lie above it (more where responses tie)."""
    ys = np.sort(level.y)[::-1]
    v = ys[int(round(level.n * p0)) - 1]
    lower = ys[ys < v]
    if not len(lower):
        raise ValueError(f"level {level.index}: every state has the response {v}: no chain moved")
    return 0.5 * (v + lower[0])


def grow_level(evaluate, previous: Level, p0: float, seed: int) -> Level:
    """The next level: seeds of ``previous`` above its ``(1 - p0)`` quantile, grown into
    chains by the adaptive pCN move."""
    n = previous.n
    b = next_threshold(previous, p0)
    n_seeds = int(np.count_nonzero(previous.y > b))
    order = np.argsort(-previous.y, kind="stable")[:n_seeds]
    lengths = chain_lengths(n, n_seeds)
    index = previous.index + 1
    streams = [stream(seed, index, j) for j in range(n_seeds)]
    cur_u, cur_y = previous.u[order].copy(), previous.y[order].copy()
    states_u, states_y = [[u.copy()] for u in cur_u], [[y] for y in cur_y]
    sigma, sigmas, tables, cands = previous.next_sigma, [], [], []
    lam = sigma
    for s in range(1, int(lengths.max())):
        active = np.flatnonzero(lengths > s)
        xi = np.stack([streams[j].standard_normal(cur_u.shape[1]) for j in active])
        rho = np.sqrt(1.0 - sigma**2)
        v = rho * cur_u[active] + sigma * xi
        y, extra = _evaluate(evaluate, v)
        accepted = y > b
        for j, a, vj, yj in zip(active, accepted, v, y):
            if a:
                cur_u[j], cur_y[j] = vj, yj
            states_u[j].append(cur_u[j].copy())
            states_y[j].append(cur_y[j])
        tables.append(_table(index, active, s, accepted, y, extra))
        cands.append(v)
        sigmas.append(sigma)
        # Adapt towards the target acceptance (Papaioannou et al. 2015, eq. 24).
        lam *= np.exp((accepted.mean() - TARGET_ACCEPTANCE) / np.sqrt(s))
        sigma = float(min(1.0, lam))
    chain = np.concatenate([np.full(len(x), j) for j, x in enumerate(states_y)])
    step = np.concatenate([np.arange(len(x)) for x in states_y])
    u = np.concatenate([np.stack(x) for x in states_u])
    return Level(
        index,
        b,
        u,
        np.concatenate([np.asarray(x) for x in states_y]),
        chain,
        step,
        pd.concat(tables, ignore_index=True),
        np.concatenate(cands),
        np.asarray(sigmas),
        sigma,
    )


def reached(level: Level, t: float, p0: float) -> bool:
    """Whether ``level`` has at least ``N p0`` samples beyond ``t``: the last level."""
    return np.count_nonzero(level.y > t) >= int(round(level.n * p0))


def reach(levels: list[Level], p0: float) -> tuple[float, float]:
    """``P(y > b)`` at the threshold ``b`` of the level after ``levels``, and its CoV^2:
    the product of each level's fraction above the next threshold (``p0`` but for ties)."""
    p, cov2 = 1.0, 0.0
    for lv in levels:
        b = next_threshold(lv, p0)
        p *= lv.fraction_above(b)
        cov2 += lv.cov2(b)
    return p, cov2


def estimate(levels: list[Level], t: float, p0: float) -> tuple[float, float]:
    """``(P(y > t), CoV)`` from the levels so far, at the last level's conditional
    fraction beyond ``t``."""
    p, cov2 = reach(levels[:-1], p0)
    return p * levels[-1].fraction_above(t), float(np.sqrt(cov2 + levels[-1].cov2(t)))


def interval(p: float, cov: float, confidence: float) -> tuple[float, float]:
    """A lognormal interval of ``p`` with coefficient of variation ``cov``, its upper end
    at most 1: a probability's interval stays in [0, 1] (cutting it there keeps its
    coverage, since P lies in [0, 1]); near 1 a plain fraction's Wilson interval is
    the better one (:func:`tmem.stats.wilson_interval`)."""
    if not (p > 0 and np.isfinite(cov)):
        return 0.0, np.nan
    z = ndtri(0.5 + confidence / 2.0)
    s = np.sqrt(np.log1p(cov**2))
    return p * np.exp(-z * s), min(p * np.exp(z * s), 1.0)


def exceedance_curve(levels: list[Level], p0: float, points: int = 200) -> pd.DataFrame:
    """``P(y > t')`` (and its CoV) for ``t'`` from level 0's median to the last level's
    largest response: on ``[b_i, b_(i+1))`` from level ``i``'s samples."""
    rows = []
    for i, lv in enumerate(levels):
        lo = np.median(lv.y) if i == 0 else lv.b
        hi = next_threshold(lv, p0) if i + 1 < len(levels) else np.max(lv.y)
        p, cov2 = reach(levels[:i], p0)
        for t in np.linspace(lo, hi, points // len(levels), endpoint=i + 1 == len(levels)):
            frac = lv.fraction_above(t)
            if frac == 0.0:
                continue
            rows.append((t, p * frac, float(np.sqrt(cov2 + lv.cov2(t))), i))
    return pd.DataFrame(rows, columns=["y", "probability", "cov", "level"])


def run(
    evaluate,
    u0,
    t: float,
    p0: float = 0.1,
    max_levels: int = 8,
    seed: int = 0,
    levels=None,
    on_level=None,
    level_progress=None,
) -> list[Level]:
    """Subset simulation of ``P(y > t)`` from level 0 on ``u0`` (``[N, d]``), or
    continuing the finished ``levels``. ``on_level(level)`` as each ends;
    ``level_progress(index, b, evaluations)``, a context manager around each level.
    Returns the levels: the last one reached ``t`` (:func:`reached`) or is level
    ``max_levels - 1``."""
    levels = list(levels or [])
    progress = level_progress or (lambda *_: nullcontext())
    while not levels or (not reached(levels[-1], t, p0) and len(levels) < max_levels):
        if not levels:
            with progress(0, -np.inf, len(u0)):
                level = first_level(evaluate, u0)
        else:
            b = next_threshold(levels[-1], p0)
            n_new = levels[-1].n - int(np.count_nonzero(levels[-1].y > b))
            with progress(len(levels), b, n_new):
                level = grow_level(evaluate, levels[-1], p0, seed)
        if on_level is not None:
            on_level(level)
        levels.append(level)
    return levels


#: Marks the importance sampler's streams.
IS_TAG = 0x4953  # "IS"


def importance_sampling(evaluate, mu: np.ndarray, t: float, n: int, seed: int = 0):
    """``(P(y > t), CoV, table)`` by importance sampling with the standard normal shifted
    to ``mu`` (SPEC 9): ``P = mean(1[y > t] exp(-mu.u + |mu|^2 / 2))``, ``u = mu + z``,
    ``z`` of sample ``i`` from ``(seed, IS_TAG, i)``; ``table`` has each sample's ``y``
    and weight."""
    mu = np.asarray(mu, dtype=float)
    u = mu + np.stack([_generator(seed, (IS_TAG, i)).standard_normal(len(mu)) for i in range(n)])
    y, extra = _evaluate(evaluate, u)
    w = np.where(y > t, np.exp(-(u @ mu) + 0.5 * (mu @ mu)), 0.0)
    p = float(w.mean())
    cov = float(w.std(ddof=1) / np.sqrt(n) / p) if p > 0 else np.inf
    table = pd.concat([pd.DataFrame({"sample": np.arange(n), "y": y, "weight": w}),
                       extra.drop(columns=["y"], errors="ignore")], axis=1)  # fmt: skip
    return p, cov, table
