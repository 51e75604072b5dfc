"""Uncertain inputs (SPEC 10): a per-lane key's law, and each realisation's values drawn
with its profile.

``uncertain:`` maps a key of ``PER_LANE_KEYS`` (nested as the key is) to one law:
``uniform: [low, high]``, ``normal: {mean, sd}`` (truncated to the key's valid range) or
``lognormal: {median, cov}`` (``sigma = sqrt(ln(1 + cov^2))``). A realisation's value is
``x = F^-1(Phi(z))`` of one standard-normal component ``z`` per key, in the order the
keys are given; realisation ``i``'s ``z`` come from ``(seed, i)`` in a stream of their
own (:func:`normals`), so its profile is the one it has without them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from scipy.special import ndtr

from tmem.config import PER_LANE_KEYS, check_key, key_range
from tmem.errors import ConfigError

#: The laws and the values each takes.
LAWS = {"uniform": "[low, high]", "normal": "{mean, sd}", "lognormal": "{median, cov}"}
#: Probability beyond a normal's truncation below which it is the normal itself (below
#: a double's resolution of a probability near 1; scipy's ``truncnorm`` loses digits far
#: in its tails, 3e-7 relative at 7 sd, where ``norm`` does not).
TRUNCATION_NEGLIGIBLE = 1e-17
#: ``spawn_key`` index of a realisation's stream of parameter normals (its profile's is
#: ``(realisation,)``: :func:`tmem.irregularity.synthesis.rng_for`).
PARAMETER_STREAM = 1


@dataclass(frozen=True)
class Uncertain:
    """One uncertain key: its ``law`` (a key of ``LAWS``) with ``values`` (SI)."""

    key: str
    law: str
    values: tuple[float, ...]

    @property
    def distribution(self):
        """The law as a frozen :mod:`scipy.stats` distribution."""
        if self.law == "uniform":
            low, high = self.values
            return stats.uniform(loc=low, scale=high - low)
        if self.law == "lognormal":
            median, cov = self.values
            return stats.lognorm(s=np.sqrt(np.log1p(cov * cov)), scale=median)
        mean, sd = self.values
        valid = key_range(self.key)
        low = -np.inf if valid.low is None else (valid.low - mean) / sd
        high = np.inf if valid.high is None else (valid.high - mean) / sd
        if ndtr(low) + ndtr(-high) < TRUNCATION_NEGLIGIBLE:
            return stats.norm(loc=mean, scale=sd)  # the same law, and exact in its tails
        return stats.truncnorm(low, high, loc=mean, scale=sd)

    def text(self) -> str:
        """The law in one phrase (for reports)."""
        names = {"uniform": ("low", "high"), "normal": ("mean", "sd"),
                 "lognormal": ("median", "CoV")}[self.law]  # fmt: skip
        values = ", ".join(f"{n} {v:.4g}" for n, v in zip(names, self.values))
        return f"{self.key} {self.law} ({values})"


def parse(mapping: dict) -> tuple[Uncertain, ...]:
    """The uncertain keys of ``uncertain:`` (a nested mapping), each checked: a per-lane
    key, one law with its values, within the key's range and a positive spread; raises a
    one-line :class:`~tmem.errors.ConfigError` naming ``uncertain.KEY``."""
    out = []
    for key, law in _leaves(mapping or {}, ""):
        name = f"uncertain.{key}"
        if key not in PER_LANE_KEYS:
            raise ConfigError(
                name, law, f"not a per-realisation key; one of {', '.join(PER_LANE_KEYS)}"
            )
        out.append(law_of(name, key, law))
    return tuple(out)


def law_of(name: str, key: str, law) -> Uncertain:
    """The law ``law`` (``{uniform: [low, high]}``, ...) of config key ``key``, checked
    (within the key's range, a positive spread); errors name ``name``."""
    if not isinstance(law, dict) or len(law) != 1 or next(iter(law)) not in LAWS:
        choices = "; ".join(f"{k}: {v}" for k, v in LAWS.items())
        raise ConfigError(name, law, f"needs one law: {choices}")
    ((kind, given),) = law.items()
    return Uncertain(key, kind, _values(f"{name}.{kind}", kind, given, key))


def _leaves(node: dict, prefix: str):
    """``(dotted key, law)`` of a nested mapping: a per-lane key, a node naming a law, or
    not a mapping, ends a key."""
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not set(v) & set(LAWS) and key not in PER_LANE_KEYS:
            yield from _leaves(v, f"{key}.")
        else:
            yield key, v


def _values(name: str, law: str, given, key: str) -> tuple[float, ...]:
    """A law's values, checked."""
    fields = {"uniform": None, "normal": ("mean", "sd"), "lognormal": ("median", "cov")}[law]
    if fields is None:
        ok = isinstance(given, (list, tuple)) and len(given) == 2
        values = tuple(given) if ok else ()
    else:
        ok = isinstance(given, dict) and set(given) == set(fields)
        values = tuple(given[f] for f in fields) if ok else ()
    if not ok or not all(isinstance(v, (int, float)) and np.isfinite(v) for v in values):
        raise ConfigError(name, given, f"needs {LAWS[law]}, numbers")
    values = tuple(float(v) for v in values)
    location = values[:1] if law != "uniform" else values
    for v in location:
        try:
            check_key(key, v)
        except ConfigError as err:
            raise ConfigError(name, given, f"{key} {err.valid}") from None
    if law == "uniform" and not values[0] < values[1]:
        raise ConfigError(name, given, "needs low < high")
    if law != "uniform" and not values[1] > 0:
        raise ConfigError(name, given, f"its {fields[1]} must be > 0")
    return values


def normals(seed: int, realisations, m: int) -> np.ndarray:
    """The ``m`` parameter normals ``z`` of each realisation, ``[len(realisations), m]``,
    from ``(seed, i)``'s stream ``PARAMETER_STREAM``."""
    rows = [np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        seed, spawn_key=(int(i), PARAMETER_STREAM)))).standard_normal(m)
        for i in realisations]  # fmt: skip
    return np.array(rows).reshape(len(rows), m)


def values(uncertain: tuple[Uncertain, ...], z: np.ndarray) -> pd.DataFrame:
    """The values (a column per key) of the normals ``z`` ``[n, len(uncertain)]``:
    ``x = F^-1(Phi(z))``, the upper tail as ``x = S^-1(Phi(-z))`` (``S = 1 - F``), so
    that ``Phi(z)`` rounding to 1 loses no digit of a tail value (a rare event's)."""
    out = {}
    for j, u in enumerate(uncertain):
        law, zj = u.distribution, np.asarray(z[:, j], dtype=float)
        out[u.key] = np.where(zj <= 0.0, law.ppf(ndtr(np.minimum(zj, 0.0))),
                              law.isf(ndtr(-np.maximum(zj, 0.0))))  # fmt: skip
    return pd.DataFrame(out)


def draw(uncertain: tuple[Uncertain, ...], seed: int, realisations) -> pd.DataFrame:
    """Each realisation's values (a row per realisation)."""
    return values(uncertain, normals(seed, realisations, len(uncertain)))
