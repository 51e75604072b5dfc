"""Statistics across realisations (SPEC 7): estimates with confidence intervals.

Every function takes per-realisation values (one number per realisation) and returns
plain floats or dicts, so they serve one grid point or a whole sweep alike. The confidence
and the bootstrap's resamples have no defaults here: they are the run's ``statistics.*``.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as st


def _values(x) -> np.ndarray:
    x = np.asarray(x, dtype=float).ravel()
    if x.size < 2:
        raise ValueError(f"need at least 2 realisations, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite")
    return x


def summary(x, confidence: float, quantiles=(0.05, 0.5, 0.95)) -> dict:
    """``n``, ``mean``, ``std`` (ddof 1), ``sem`` and the Student-t interval of the mean
    (``ci_low``, ``ci_high``), plus the requested quantiles (``q05``...)."""
    x = _values(x)
    n = x.size
    mean, std = float(x.mean()), float(x.std(ddof=1))
    sem = std / np.sqrt(n)
    half = float(st.t.ppf(0.5 + confidence / 2, n - 1) * sem)
    out = {"n": n, "mean": mean, "std": std, "sem": sem, "ci_low": mean - half,
           "ci_high": mean + half}  # fmt: skip
    for q in quantiles:
        out[f"q{round(100 * q):02d}"] = float(np.quantile(x, q))
    return out


#: Most resampled values held at once by a bootstrap (32 MB of indices): memory stays
#: bounded at any number of realisations.
BOOT_CHUNK = 2**22


def _resamples(n: int, n_boot: int, seed: int):
    """``n_boot`` resamples of ``n`` indices from the stream ``seed``, in chunks of rows
    of at most :data:`BOOT_CHUNK` values (the same indices as drawing them at once)."""
    rng = np.random.default_rng(seed)
    rows = max(BOOT_CHUNK // n, 1)
    for start in range(0, n_boot, rows):
        yield rng.integers(0, n, size=(min(rows, n_boot - start), n))


def bootstrap_ci(x, *, confidence: float, n_boot: int, statistic=np.mean, seed=0):
    """Percentile bootstrap interval ``(low, high)`` of ``statistic`` over realisations.

    ``statistic`` maps an array ``[..., n]`` to ``[...]`` (resamples along the last axis);
    the resampling stream is ``seed`` alone, so the interval is reproducible.
    """
    x = _values(x)
    boot = np.concatenate([statistic(x[idx], axis=-1) for idx in _resamples(x.size, n_boot, seed)])
    alpha = (1 - confidence) / 2
    return float(np.quantile(boot, alpha)), float(np.quantile(boot, 1 - alpha))


def reduction_rate(max_force, min_force) -> np.ndarray:
    """Thesis Eq. 7.1 over the last axis: ``(P1 - P2) / (P1 + P2)``, ``P1`` and ``P2`` the
    means of the realisations' maximum and minimum contact forces (Eqs. 7.2, 7.3)."""
    p1, p2 = np.mean(max_force, axis=-1), np.mean(min_force, axis=-1)
    return (p1 - p2) / (p1 + p2)


def wheel_load_reduction_rate(max_force, min_force, *, confidence: float, n_boot: int, seed=0):
    """Thesis Eqs. 7.1-7.3: ``P1 = mean max F``, ``P2 = mean min F`` over realisations,
    ``rate = (P1 - P2) / (P1 + P2)``, with a bootstrap interval (realisations resampled
    in pairs). Returns ``{"P1", "P2", "rate", "ci_low", "ci_high"}``."""
    fmax, fmin = _values(max_force), _values(min_force)
    if fmax.size != fmin.size:
        raise ValueError("max_force and min_force need one value per realisation each")
    p1, p2 = fmax.mean(), fmin.mean()
    boot = np.concatenate(
        [reduction_rate(fmax[i], fmin[i]) for i in _resamples(fmax.size, n_boot, seed)]
    )
    alpha = (1 - confidence) / 2
    return {"P1": float(p1), "P2": float(p2), "rate": float(reduction_rate(fmax, fmin)),
            "ci_low": float(np.quantile(boot, alpha)),
            "ci_high": float(np.quantile(boot, 1 - alpha))}  # fmt: skip


def wilson_interval(k: int, n: int, confidence: float) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n``."""
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    z = st.norm.ppf(0.5 + confidence / 2)
    p = k / n
    den = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    low = 0.0 if k == 0 else max(centre - half, 0.0)
    high = 1.0 if k == n else min(centre + half, 1.0)
    return float(low), float(high)


def exceedance(values, limits, confidence: float) -> list[dict]:
    """Fraction of realisations with ``value > limit`` per limit, with its Wilson
    interval (e.g. unloading rate above 0.6 / 0.65 / 0.8)."""
    x = np.asarray(values, dtype=float).ravel()
    out = []
    for limit in limits:
        k = int(np.count_nonzero(x > limit))
        lo, hi = wilson_interval(k, x.size, confidence)
        out.append({"limit": float(limit), "fraction": k / x.size, "ci_low": lo, "ci_high": hi})
    return out


def gev_fit(maxima, return_periods) -> dict:
    """GEV fit (maximum likelihood, ``scipy.stats.genextreme``: shape ``c``, SciPy's sign
    convention) of per-realisation maxima and the return levels: the value exceeded by
    one realisation in ``T`` on average (the ``1 - 1/T`` quantile).

    The fit runs on the standardised maxima ``z = (x - mean) / std`` from two starts,
    SciPy's own and the Gumbel moment estimate (``c = 0``, ``scale = sqrt(6) / pi``), and
    keeps the likelier: on raw contact forces (78 kN +- 0.8 kN) SciPy stopped at
    ``c = -5`` (a 100-realisation return level of 6.6e10 N), and on standardised ones its
    own start can stall at ``loc = 0``."""
    x = _values(maxima)
    mean, std = x.mean(), x.std()
    if std == 0:
        raise ValueError("maxima are all equal: no GEV fit")
    z = (x - mean) / std
    gumbel = np.sqrt(6.0) / np.pi
    starts = [st.genextreme.fit(z),
              st.genextreme.fit(z, 0.0, loc=-np.euler_gamma * gumbel, scale=gumbel)]  # fmt: skip
    c, loc, scale = max(starts, key=lambda p: st.genextreme.logpdf(z, *p).sum())
    loc, scale = mean + std * loc, std * scale
    levels = {f"return_level_{T:g}": float(st.genextreme.ppf(1 - 1 / T, c, loc, scale))
              for T in return_periods}  # fmt: skip
    return {"c": float(c), "loc": float(loc), "scale": float(scale), **levels}


def running_interval(x, confidence: float):
    """``(N, mean, half_width)`` of the mean of the first ``N`` realisations and its
    t-interval, for every ``N = 2 .. n`` (arrays). Sums are taken about ``x[0]``, so a
    large offset (78 kN +- 0.8 kN) costs no precision in the variance."""
    x = _values(x)
    d = x - x[0]
    N = np.arange(2, x.size + 1)
    s1, s2 = np.cumsum(d)[1:], np.cumsum(d * d)[1:]
    var = np.maximum(s2 - s1 * s1 / N, 0.0) / (N - 1)
    half = st.t.ppf(0.5 + confidence / 2, N - 1) * np.sqrt(var / N)
    return N, x[0] + s1 / N, half


def convergence_table(x, confidence: float, sizes=None) -> list[dict]:
    """Estimate of the mean and its t-interval half-width using the first ``N``
    realisations, for increasing ``N`` (default: powers of two up to all)."""
    N, mean, half = running_interval(x, confidence)
    n = N[-1]
    if sizes is None:
        sizes = [2**k for k in range(1, int(np.log2(n)) + 1)]
        if sizes[-1] != n:
            sizes.append(n)
    return [{"n": int(s), "mean": float(mean[s - 2]), "half_width": float(half[s - 2])}
            for s in sizes]  # fmt: skip


def is_maximum(metric: str) -> bool:
    """Whether a metric is a per-realisation maximum (GEV-fitted): ``*_max`` and
    ``*_max_j``. The unloading rate is not: lift-off caps it at 1, an atom the continuous
    GEV cannot fit (its exceedance fractions say more)."""
    return metric.endswith("_max") or "_max_" in metric


#: Fewest realisations for a GEV fit: with fewer, three parameters by maximum likelihood
#: give return levels off by orders of magnitude (seen at 12 realisations).
GEV_MIN_N = 50


def metric_table(
    rows: dict[str, np.ndarray],
    *,
    confidence: float,
    n_boot: int,
    unloading_limits,
    return_periods,
    ranges: dict | None = None,
) -> list[dict]:
    """Every SPEC 7 statistic of one scenario, one dict per row of its summary.

    ``rows`` maps metric name to its per-realisation values. Per metric: :func:`summary`
    (t-interval ``ci_low``/``ci_high``), the bootstrap interval of the mean
    (``boot_low``/``boot_high``) and, for maxima with at least ``GEV_MIN_N`` distinct
    realisations, the GEV fit (``gev_c``, ``gev_loc``, ``gev_scale``,
    ``return_level_T``). Then the wheel-load reduction rate (``mean`` = rate, bootstrap
    interval) and, per limit, the fraction of realisations with unloading rate above it
    (Wilson interval). With one realisation only ``n`` and ``mean`` are given.
    ``ranges``: ``(low, high)`` (None: unbounded) of the values a metric can take, by
    name: its t-interval is cut to it (the mean lies there, so coverage holds; the
    bootstrap's interval of a mean lies there already).
    """
    out = []
    for name, values in rows.items():
        x = np.asarray(values, dtype=float)
        if x.size < 2:
            out.append({"metric": name, "n": x.size, "mean": float(x[0])})
            continue
        row = {"metric": name, **summary(x, confidence)}
        low, high = (ranges or {}).get(name, (None, None))
        row["ci_low"] = row["ci_low"] if low is None else max(row["ci_low"], low)
        row["ci_high"] = row["ci_high"] if high is None else min(row["ci_high"], high)
        row["boot_low"], row["boot_high"] = bootstrap_ci(x, confidence=confidence, n_boot=n_boot)
        if is_maximum(name) and x.size >= GEV_MIN_N and np.ptp(x) > 0:
            gev = gev_fit(x, return_periods)
            row.update({"gev_c": gev.pop("c"), "gev_loc": gev.pop("loc"),
                        "gev_scale": gev.pop("scale"), **gev})  # fmt: skip
        out.append(row)
    n = len(next(iter(rows.values()))) if rows else 0
    if n >= 2 and {"contact_force_max", "contact_force_min"} <= rows.keys():
        r = wheel_load_reduction_rate(
            rows["contact_force_max"],
            rows["contact_force_min"],
            confidence=confidence,
            n_boot=n_boot,
        )
        out.append({"metric": "wheel_load_reduction_rate", "n": n, "mean": r["rate"],
                    "ci_low": r["ci_low"], "ci_high": r["ci_high"],
                    "boot_low": r["ci_low"], "boot_high": r["ci_high"]})  # fmt: skip
    if n >= 1 and "unloading_rate" in rows:
        for e in exceedance(rows["unloading_rate"], unloading_limits, confidence):
            out.append({"metric": f"unloading_rate_above_{e['limit']:g}", "n": n,
                        "mean": e["fraction"], "ci_low": e["ci_low"],
                        "ci_high": e["ci_high"]})  # fmt: skip
    return out
