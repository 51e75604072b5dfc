"""Sobol global sensitivity over track parameters: the design and the indices.

A sensitivity study is a sweep over ``sensitivity.sample = 0 .. N (D + 2) - 1``: sample
``j`` is row ``j`` of the Saltelli design (SALib's scrambled Sobol sequence, seeded by the
study's ``seed``) of ``D`` parameters (``sensitivity.parameters``: config key ->
``[low, high]``, uniform; a key set to null is not varied) with ``N =
sensitivity.n_base`` base samples, and it runs ``n_realisations`` realisations at those
parameter values. :func:`apply` writes the sample's values into the config before the
scenario is built (the sample wins over any other value of those keys). The indices are
those of each of ``sensitivity.outputs``.

The irregularity's Monte Carlo noise is handled by common random numbers: realisation
``i`` has the same profile at every sample (``crn=true``), so a sample's output, the mean
over its ``R = n_realisations`` realisations (the reduction rate from those means,
thesis Eq. 7.1), is a deterministic function of the parameters, whose first-order and
total indices SALib estimates (``sobol.analyze``, bootstrap intervals). What is left of
the noise is that the indices are those of the mean over these ``R`` profiles rather than
over all profiles; :func:`indices` reports, per output, the share of the variance across
samples that the realisation-to-realisation scatter within a sample could explain
(``noise_share``), an upper bound since common numbers cancel most of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from scipy.stats import norm

from tmem.errors import ConfigError, TmemError

#: The outputs analysed where a design names none: metrics, the mean of each over a
#: sample's realisations (the reduction rate: thesis Eq. 7.1 from the means).
OUTPUTS = ("rail_displacement_max", "contact_force_max", "wheel_load_reduction_rate")
#: The swept coordinate of a sensitivity study.
SAMPLE_KEY = "sensitivity.sample"
#: Bootstrap resamples of SALib's index intervals.
RESAMPLES = 1000


@dataclass(frozen=True)
class Design:
    """A Saltelli design: ``keys`` (config keys), their uniform ``bounds`` (SI), ``n_base``
    base samples, scrambled under ``seed``; ``n_base (D + 2)`` samples in all; the
    ``outputs`` (metrics) whose indices the study reports."""

    keys: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    n_base: int
    seed: int
    outputs: tuple[str, ...] = OUTPUTS

    @property
    def problem(self) -> dict:
        """SALib's problem definition."""
        return {"num_vars": len(self.keys), "names": list(self.keys),
                "bounds": [list(b) for b in self.bounds]}  # fmt: skip

    @property
    def n_samples(self) -> int:
        return self.n_base * (len(self.keys) + 2)

    def samples(self) -> np.ndarray:
        """The design, ``[n_samples, D]`` (SI): the same for every job of the study."""
        from SALib.sample import sobol

        return sobol.sample(
            self.problem, self.n_base, calc_second_order=False, scramble=True, seed=self.seed
        )


def design(cfg: DictConfig) -> Design | None:
    """The design of ``cfg.sensitivity`` (None outside a sensitivity study), checked
    against the config: each key a real number of the config, bounds increasing."""
    sens = cfg.get("sensitivity")
    if sens is None:
        return None
    n_base = sens.n_base
    if n_base < 2 or n_base & (n_base - 1):
        raise ConfigError("sensitivity.n_base", n_base, "must be a power of two >= 2")
    params = {k: v for k, v in OmegaConf.to_container(sens.parameters).items() if v is not None}
    if not params:
        raise ConfigError("sensitivity.parameters", params, "needs at least one key: [low, high]")
    bounds = []
    for key, bound in params.items():
        where = f"sensitivity.parameters.{key}"
        value = OmegaConf.select(cfg, key, default=None)
        if key.startswith(("sensitivity", "hydra")) or not isinstance(value, float):
            raise ConfigError(where, bound, "the key must name a real number of the config")
        if not (isinstance(bound, list) and len(bound) == 2 and bound[0] < bound[1]):
            raise ConfigError(where, bound, "must be [low, high] with low < high")
        bounds.append((float(bound[0]), float(bound[1])))
    outputs = tuple(sens.outputs)
    if not outputs or len(set(outputs)) < len(outputs):
        raise ConfigError("sensitivity.outputs", list(outputs), "must name metrics, each once")
    out = Design(tuple(params), tuple(bounds), int(n_base), int(cfg.seed), outputs)
    if not 0 <= sens.sample < out.n_samples:
        raise ConfigError(
            SAMPLE_KEY, sens.sample,
            f"must be in 0..{out.n_samples - 1} (n_base (D + 2) = {n_base} x {len(params) + 2})",
        )  # fmt: skip
    return out


def check_outputs(d: Design, names) -> None:
    """Refuse an output that is not one of the study's metric ``names``."""
    unknown = [o for o in d.outputs if o not in names]
    if unknown:
        valid = f"{', '.join(unknown)} unknown; each must be one of {', '.join(names)}"
        raise ConfigError("sensitivity.outputs", list(d.outputs), valid)


def apply(cfg: DictConfig) -> DictConfig:
    """``cfg`` with the parameters of its sensitivity sample set (a copy); ``cfg`` itself
    outside a sensitivity study."""
    d = design(cfg)
    if d is None:
        return cfg
    values = d.samples()[cfg.sensitivity.sample]
    out = cfg.copy()
    for key, value in zip(d.keys, values):
        OmegaConf.update(out, key, float(value), merge=False)
    return out


def outputs(table: pd.DataFrame, d: Design, confidence: float) -> pd.DataFrame:
    """Per sample (rows of a sweep table, any order): each of ``d.outputs`` over the
    sample's realisations and its standard error ``<output>/se``, the half-width of its
    interval over the normal quantile (for the reduction rate, the bootstrap interval)."""
    z = norm.ppf(0.5 + confidence / 2)
    cols = {"sample": table[SAMPLE_KEY].astype(int), "n": table["n"]}
    for name in d.outputs:
        cols[name] = table[f"{name}/mean"]
        cols[f"{name}/se"] = (table[f"{name}/ci_high"] - table[f"{name}/ci_low"]) / (2 * z)
    return pd.DataFrame(cols).sort_values("sample", ignore_index=True)


def indices(per_sample: pd.DataFrame, d: Design, confidence: float) -> pd.DataFrame:
    """First-order (``S1``) and total (``ST``) Sobol indices of each output with their
    intervals at ``confidence``: one row per output and parameter. Needs every sample."""
    from SALib.analyze import sobol

    have = set(per_sample["sample"])
    missing = sorted(set(range(d.n_samples)) - have)
    if missing:
        raise TmemError(
            f"{len(have)} of {d.n_samples} samples finished (missing {missing[:5]}...): "
            "rerun the study's command to finish it"
        )
    per_sample = per_sample.sort_values("sample")  # SALib reads Y in design order
    # The bootstrap is seeded from the study's seed (+ 1: SALib takes a seed of 0 for none).
    rows = []
    for name in d.outputs:
        y = per_sample[name].to_numpy(dtype=float)
        si = sobol.analyze(d.problem, y, calc_second_order=False, num_resamples=RESAMPLES,
                           conf_level=confidence, seed=d.seed + 1)  # fmt: skip
        se = per_sample[f"{name}/se"].to_numpy(dtype=float)
        noise = np.mean(se**2) / np.var(y) if np.var(y) > 0 else np.nan
        for k, key in enumerate(d.keys):
            rows.append({
                "output": name, "parameter": key,
                "S1": si["S1"][k], "S1_low": si["S1"][k] - si["S1_conf"][k],
                "S1_high": si["S1"][k] + si["S1_conf"][k],
                "ST": si["ST"][k], "ST_low": si["ST"][k] - si["ST_conf"][k],
                "ST_high": si["ST"][k] + si["ST_conf"][k], "noise_share": noise,
            })  # fmt: skip
    return pd.DataFrame(rows)
