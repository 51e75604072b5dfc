"""A Sobol sensitivity study (``+study=sobol``, ``python -m tmem.sensitivity``) over track
parameters: the design, the indices, the study kind.

A sensitivity study is a sweep over ``sensitivity.sample = 0 .. N (D + 2) - 1``: sample
``j`` is row ``j`` of the Saltelli design (SALib's scrambled Sobol sequence, seeded by the
study's ``seed``) of ``D`` parameters (``sensitivity.parameters``: config key ->
``[low, high]``, uniform, or one law of ``uncertain:``'s, e.g. ``{lognormal: {median,
cov}}``, its design coordinate in [0, 1) mapped by the law's inverse CDF; a key set to
null is not varied) with ``N =
sensitivity.n_base`` base samples, and it runs ``n_realisations`` realisations at those
parameter values. :func:`apply` writes the sample's values into the config before the
scenario is built (the sample wins over any other value of those keys: :func:`scenario`).
The indices are those of each of ``sensitivity.outputs``. A sample is a plain study that
writes no report of its own; at the end of the multirun :func:`gather` writes the
samples' outputs, the indices and the report (``samples.csv``, ``sensitivity.csv``,
``report.md``).

With ``sensitivity.irregularity: true`` the profiles are a factor too: the design's
coordinate of the irregularity picks each sample's realisations (``apply`` sets
``first_realisation``), realisation ``r`` of every sample is replicate ``r`` of the
whole design, and the indices are those of one passage, pooled over the replicates
(:func:`replicates`): a parameter's share is stated against the irregularity's.

Otherwise the irregularity's Monte Carlo noise is handled by common random numbers:
realisation ``i`` has the same profile at every sample (``crn=true``), so a sample's
output, the mean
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
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402
from scipy.stats import norm  # noqa: E402

from tmem.config import validated  # noqa: E402
from tmem.errors import ConfigError, TmemError  # noqa: E402
from tmem.metrics import metric_names  # noqa: E402
from tmem.report import figure_grid, save_figure, write_text  # noqa: E402
from tmem.scenario import Outputs, Scenario, Statistics  # noqa: E402
from tmem.stats import reduction_rate  # noqa: E402
from tmem.store import Store, atomic_write, read_config, remove_temporaries  # noqa: E402
from tmem.studies import plain  # noqa: E402
from tmem.studies.sweep import job_dirs, write_table  # noqa: E402
from tmem.study import run_shared, write_outputs  # noqa: E402
from tmem.uncertain import Uncertain, law_of  # noqa: E402

#: The swept coordinate of a sensitivity study.
SAMPLE_KEY = "sensitivity.sample"
#: The factor of the irregularity (``sensitivity.irregularity: true``): its coordinate
#: ``x`` in [0, 1) picks the sample's profiles, realisations ``floor(x PROFILE_SETS) R``
#: onwards (distinct for the design's points; realisation ``i`` draws from ``(seed, i)``).
IRREGULARITY = "irregularity"
PROFILE_SETS = 2**30


@dataclass(frozen=True)
class Design:
    """A Saltelli design: ``keys`` (config keys), the ``bounds`` of their design
    coordinates (SI: a uniform key's; [0, 1] for a key with a law), ``n_base`` base
    samples, scrambled under ``seed``; ``n_base (D + 2)`` samples in all; the ``outputs``
    (metrics, ``sensitivity.outputs``) whose indices the study reports; ``laws``: per key
    its :class:`~tmem.uncertain.Uncertain` law, or None where it is uniform over its
    bounds (empty: all uniform)."""

    keys: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    n_base: int
    seed: int
    outputs: tuple[str, ...] = ()
    irregularity: bool = False
    laws: tuple[Uncertain | None, ...] = ()

    @property
    def factors(self) -> tuple[str, ...]:
        """The factors: the keys, then the irregularity if it is one."""
        return (*self.keys, IRREGULARITY) if self.irregularity else self.keys

    @property
    def problem(self) -> dict:
        """SALib's problem definition."""
        bounds = [list(b) for b in self.bounds] + [[0.0, 1.0]] * self.irregularity
        return {"num_vars": len(self.factors), "names": list(self.factors), "bounds": bounds}

    @property
    def n_samples(self) -> int:
        return self.n_base * (len(self.factors) + 2)

    def samples(self) -> np.ndarray:
        """The design, ``[n_samples, D]`` (SI): the same for every job of the study."""
        from SALib.sample import sobol

        out = sobol.sample(
            self.problem, self.n_base, calc_second_order=False, scramble=True, seed=self.seed
        )
        for k, law in enumerate(self.laws):
            if law is not None:
                out[:, k] = law.distribution.ppf(out[:, k])
        return out

    def text(self, k: int) -> str:
        """Factor ``k``'s law in one phrase (for reports)."""
        law = self.laws[k] if self.laws else None
        return (
            law.text()
            if law
            else f"{self.keys[k]} uniform ({self.bounds[k][0]:.4g}, {self.bounds[k][1]:.4g})"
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
    bounds, laws = [], []
    for key, bound in params.items():
        where = f"sensitivity.parameters.{key}"
        value = OmegaConf.select(cfg, key, default=None)
        if key.startswith(("sensitivity", "hydra")) or not isinstance(value, float):
            raise ConfigError(where, bound, "the key must name a real number of the config")
        if isinstance(bound, dict):
            laws.append(law_of(where, key, bound))
            bounds.append((0.0, 1.0))
            continue
        if not (isinstance(bound, list) and len(bound) == 2 and bound[0] < bound[1]):
            raise ConfigError(where, bound, "must be [low, high] with low < high, or a law")
        bounds.append((float(bound[0]), float(bound[1])))
        laws.append(None)
    outputs = tuple(sens.outputs)
    if not outputs or len(set(outputs)) < len(outputs):
        raise ConfigError("sensitivity.outputs", list(outputs), "must name metrics, each once")
    irregularity = bool(sens.irregularity)
    laws = tuple(laws) if any(laws) else ()
    out = Design(tuple(params), tuple(bounds), int(n_base), int(cfg.seed), outputs, irregularity,
                 laws)  # fmt: skip
    if not 0 <= sens.sample < out.n_samples:
        d = len(out.factors)
        raise ConfigError(
            SAMPLE_KEY, sens.sample,
            f"must be in 0..{out.n_samples - 1} (n_base (D + 2) = {n_base} x {d + 2})",
        )  # fmt: skip
    return out


def check_outputs(d: Design, names) -> None:
    """Refuse an output that is not one of the study's metric ``names``."""
    unknown = [o for o in d.outputs if o not in names]
    if unknown:
        valid = f"{', '.join(unknown)} unknown; each must be one of {', '.join(names)}"
        raise ConfigError("sensitivity.outputs", list(d.outputs), valid)


def apply(cfg: DictConfig) -> DictConfig:
    """``cfg`` with the parameters of its sensitivity sample set (a copy; with the
    irregularity a factor, its ``first_realisation`` too); ``cfg`` itself outside a
    sensitivity study."""
    d = design(cfg)
    if d is None:
        return cfg
    values = d.samples()[cfg.sensitivity.sample]
    out = cfg.copy()
    for key, value in zip(d.keys, values):
        OmegaConf.update(out, key, float(value), merge=False)
    if d.irregularity:
        out.first_realisation = int(values[-1] * PROFILE_SETS) * int(cfg.n_realisations)
    return out


def replicates(rows: dict, d: Design) -> pd.DataFrame:
    """With the irregularity a factor: the design's outputs per realisation, each of a
    sample's ``R`` realisations (in order) a replicate of the whole design, its profile
    the one the design's irregularity coordinate picks for it. ``rows``: sample ->
    its realisations' rows. One row per replicate and sample (the reduction rate is
    each realisation's own, Eq. 7.1 of its forces)."""
    frames = []
    for sample, r in rows.items():
        r = r.sort_values("realisation")
        out = pd.DataFrame({"replicate": np.arange(len(r)), "sample": sample})
        for name in d.outputs:
            if name == "wheel_load_reduction_rate":
                high, low = (r[f"contact_force_{e}"].to_numpy()[:, None] for e in ("max", "min"))
                out[name] = reduction_rate(high, low)  # Eq. 7.1 of each passage alone
            else:
                out[name] = r[name].to_numpy()
        frames.append(out)
    return pd.concat(frames, ignore_index=True)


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


def indices(per_sample: pd.DataFrame, d: Design, confidence: float, resamples: int) -> pd.DataFrame:
    """First-order (``S1``) and total (``ST``) Sobol indices of each output with their
    intervals at ``confidence`` (SALib's bootstrap of ``resamples`` over the base
    samples: the study's ``statistics.bootstrap``): one row per output and factor.
    Needs every sample. ``per_sample`` may hold replicates of the design
    (:func:`replicates`, a ``replicate`` column): they are pooled, each replicate's
    base samples more base samples of one design (SALib reads the outputs in groups of
    ``D + 2``, one base sample each)."""
    from SALib.analyze import sobol

    have = set(per_sample["sample"])
    missing = sorted(set(range(d.n_samples)) - have)
    if missing:
        raise TmemError(
            f"{len(have)} of {d.n_samples} samples finished (missing {missing[:5]}...): "
            "rerun the study's command to finish it"
        )
    order = [c for c in ("replicate", "sample") if c in per_sample]
    per_sample = per_sample.sort_values(order)  # SALib reads Y in design order
    # The bootstrap is seeded from the study's seed (+ 1: SALib takes a seed of 0 for none).
    rows = []
    for name in d.outputs:
        y = per_sample[name].to_numpy(dtype=float)
        si = sobol.analyze(d.problem, y, calc_second_order=False, num_resamples=resamples,
                           conf_level=confidence, seed=d.seed + 1)  # fmt: skip
        se = per_sample.get(f"{name}/se", pd.Series(np.nan)).to_numpy(dtype=float)
        noise = np.mean(se**2) / np.var(y) if np.var(y) > 0 else np.nan
        for k, key in enumerate(d.factors):
            rows.append({
                "output": name, "parameter": key,
                "S1": si["S1"][k], "S1_low": si["S1"][k] - si["S1_conf"][k],
                "S1_high": si["S1"][k] + si["S1_conf"][k],
                "ST": si["ST"][k], "ST_low": si["ST"][k] - si["ST_conf"][k],
                "ST_high": si["ST"][k] + si["ST_conf"][k], "noise_share": noise,
            })  # fmt: skip
    return pd.DataFrame(rows)


# -- the study kind ----------------------------------------------------------------------
#: The config section of the study (``conf/study/sobol.yaml``).
SECTION = "sensitivity"
UNIT = plain.UNIT
merge = plain.merge


@dataclass(frozen=True)
class Sample:
    """A finished sample of the design: its index and its study's summary."""

    sample: int
    summary: plain.Summary

    @property
    def n(self) -> int:
        return self.summary.n

    def lines(self, run_dir) -> str:
        return f"tmem: {self.n} realisations of {SAMPLE_KEY}={self.sample} in {run_dir}"


def scenario(cfg: DictConfig) -> Scenario:
    """The scenario of a sample: the config at the sample's parameters (:func:`apply`),
    its outputs checked against the model's metrics."""
    out = Scenario.from_config(apply(cfg))
    names = metric_names(out.model.n_wheels, out.model.n_cars)
    # the reduction rate of the summary (thesis Eq. 7.1, from the means)
    names += ["wheel_load_reduction_rate"] if out.model.n_wheels else []
    check_outputs(design(cfg), names)
    return out


def check(scenario: Scenario, run_dir, point: dict | None = None) -> None:
    """Everything a sample checks before it writes: a plain study's checks."""
    plain.refuse_uncertain(scenario, "a Sobol study")
    plain.check(scenario, run_dir, point)


def run(
    scenario, run_dir, point: dict | None = None, progress: bool = True, report: bool = False
) -> Sample:
    """Run (or resume) one sample of the design: :func:`run_together` of one (its grid
    point is its sample's, whatever ``point`` says)."""
    return run_together([(scenario, run_dir)], progress)[0]


def run_together(items, progress: bool = True, report: bool = False) -> list[Sample]:
    """Run (or resume) samples ``items`` (``[(scenario, run_dir)]``), each a plain study
    without a report (the design reports as a whole, whatever ``report`` asks), in
    shared engine batches (:func:`tmem.study.run_shared`: those of one engine shape,
    e.g. at one speed, as blocks of one batch): a sample's numbers are the same alone or
    beside others. Each is stored at its grid point ``{sensitivity.sample: j}``, as a
    job of the multirun over the samples is (its rows, its profiles' stream)."""
    points = [{SAMPLE_KEY: int(scenario.config[SECTION]["sample"])} for scenario, _ in items]
    tables = run_shared([(*item, point) for item, point in zip(items, points)], progress)
    return [Sample(int(scenario.config[SECTION]["sample"]),
                   plain.Summary.of(table, scenario.statistics, run_dir))
            for (scenario, run_dir), table in zip(items, tables)]  # fmt: skip


def load(run_dir) -> Sample | None:
    """The sample stored in ``run_dir`` once it has a summary, or None."""
    done = plain.load(run_dir)
    return None if done is None else Sample(int(read_config(run_dir)[SECTION]["sample"]), done)


def finished(run_dir, scenario) -> Sample | None:
    """A sample that finished all its realisations in ``run_dir``, or None."""
    done = plain.finished(run_dir, scenario)
    return None if done is None else Sample(int(scenario.config[SECTION]["sample"]), done)


def row(sample: Sample) -> dict:
    """The sample's columns in a campaign's table: its index, ``n`` and its summary's
    (what :func:`outputs` reads, as from a sweep's table)."""
    return {SAMPLE_KEY: sample.sample, "n": sample.n, **sample.summary.row()}


def summarise(run_dir) -> str:
    """Rebuild a sample's summary from its batches (no report of its own)."""
    outputs = Outputs.stored(run_dir)
    write_outputs(run_dir, outputs, report=False)
    return f"rebuilt {run_dir}/summary.csv"


def stored_design(run_dir) -> Design:
    """The design of the sample stored in ``run_dir``."""
    path = Path(run_dir) / "config.yaml"
    return design(validated(read_config(run_dir), str(path)))


def gather(sweep_dir, rebuild: bool = False) -> str:
    """The end of the multirun over the design's samples: the table, the indices and the
    report; returns what to print."""
    table, _ = write_table(sweep_dir, rebuild, report=False)
    first = job_dirs(sweep_dir)[0]
    write_sensitivity(
        Path(sweep_dir), table, stored_design(first), Outputs.stored(first).statistics
    )
    return (
        f"tmem: sweep of {len(table)} grid points summarised in {sweep_dir}/sweep.csv\n"
        f"Sobol indices in {sweep_dir}/sensitivity.csv; read {sweep_dir}/report.md"
    )


def write_sensitivity(sweep_dir: Path, table: pd.DataFrame, design, statistics: Statistics) -> None:
    """``samples.csv`` (each sample's parameters and outputs), ``sensitivity.csv`` (the
    Sobol indices) and the sensitivity report of a sweep over a design's samples, at the
    samples' ``statistics.*``; with the irregularity a factor, the indices are those of
    one passage (:func:`replicates` of the samples' rows)."""
    confidence = statistics.confidence
    per_sample = outputs(table, design, confidence)
    values = pd.DataFrame(design.samples()[per_sample["sample"]], columns=list(design.factors))
    samples = pd.concat([per_sample[["sample"]], values, per_sample.drop(columns="sample")], axis=1)
    if design.irregularity:
        rows = {int(read_config(job)[SECTION]["sample"]): Store.open(job).rows()
                for job in job_dirs(sweep_dir)}  # fmt: skip
        idx = indices(replicates(rows, design), design, confidence, statistics.bootstrap)
    else:
        idx = indices(per_sample, design, confidence, statistics.bootstrap)
    for name, frame in (("samples.csv", samples), ("sensitivity.csv", idx)):
        atomic_write(sweep_dir / name, lambda p, f=frame: f.to_csv(p, index=False))
    write_report(sweep_dir, design, per_sample, idx, confidence)


def write_report(sweep_dir, design, per_sample: pd.DataFrame, idx: pd.DataFrame,
                             confidence: float) -> Path:  # fmt: skip
    """``report.md``, ``figures/sensitivity.png`` (indices with intervals) and
    ``figures/samples.png`` (each output against each parameter) of a sensitivity study:
    ``per_sample`` from :func:`outputs`, ``idx`` from :func:`indices`."""
    sweep_dir = Path(sweep_dir)
    remove_temporaries(sweep_dir / "figures")
    keys, outputs = list(design.factors), list(idx["output"].unique())
    level = f"{100 * confidence:g} %"
    r = int(per_sample["n"].min())
    if design.irregularity:
        what = (f"each of {r} realisations a replicate of the design, with the irregularity "
                "a factor (a sample's profiles are its own, picked by the design), so the "
                "indices are those of one passage, pooled over the replicates")  # fmt: skip
    else:
        what = (f"each the mean over {r} realisations with common random numbers (the same "
                "profiles at every sample)")  # fmt: skip
    out = ["# tmem sensitivity report", "",
           f"Sobol indices of {len(keys)} factors (each drawn from its law below) from "
           f"{design.n_samples} samples (N = {design.n_base} base samples of the Saltelli "
           f"design, seed {design.seed}), {what}. S1: first-order index; ST: total index; "
           f"[{level} bootstrap interval].", "",
           "| factor | law (SI) |", "|---|---|"]  # fmt: skip
    out += [f"| `{k}` | {design.text(j)} |" for j, k in enumerate(design.keys)]
    out += [f"| `{IRREGULARITY}` | the profiles |"] * design.irregularity
    for name in outputs:
        rows = idx[idx["output"] == name].sort_values("ST", ascending=False)
        out += ["", f"## {name}", "", "| factor | S1 | ST |", "|---|---|---|"]
        for r in rows.itertuples():
            out.append(f"| `{r.parameter}` | {r.S1:.3f} [{r.S1_low:.3f}, {r.S1_high:.3f}] | "
                       f"{r.ST:.3f} [{r.ST_low:.3f}, {r.ST_high:.3f}] |")  # fmt: skip
        share = rows["noise_share"].iloc[0]
        out += ["", f"Sum of S1: {rows['S1'].sum():.3f}."]
        if not design.irregularity:
            out[-1] += (" Within-sample scatter of the mean (standard error squared) / "
                        f"variance across samples: {share:.2g}.")  # fmt: skip
    fig, axes = figure_grid(len(outputs))
    y = np.arange(len(keys))
    for ax, name in zip(axes, outputs):
        rows = idx[idx["output"] == name].set_index("parameter").loc[keys]
        for shift, (s, colour) in zip((-0.2, 0.2), (("S1", "tab:blue"), ("ST", "tab:orange"))):
            err = [rows[s] - rows[f"{s}_low"], rows[f"{s}_high"] - rows[s]]
            ax.barh(y + shift, rows[s], 0.4, xerr=err, color=colour, label=s, capsize=2)
        ax.set_yticks(y, keys)
        ax.invert_yaxis()
        ax.set_xlabel("Sobol index")
        ax.set_title(name, fontsize=9)
    axes[0].legend(fontsize=8)
    save_figure(fig, sweep_dir / "figures" / "sensitivity.png")
    fig, axes = plt.subplots(len(outputs), len(keys), figsize=(2.2 * len(keys),
                             2.0 * len(outputs)), squeeze=False, layout="constrained")  # fmt: skip
    values = design.samples()[per_sample["sample"].to_numpy()]
    for i, name in enumerate(outputs):
        for j, key in enumerate(keys):
            ax = axes[i, j]
            ax.plot(values[:, j], per_sample[name], ".", ms=2, alpha=0.5)
            ax.tick_params(labelsize=6)
            if i == len(outputs) - 1:
                ax.set_xlabel(key, fontsize=7)
            if j == 0:
                ax.set_ylabel(name, fontsize=7)
    save_figure(fig, sweep_dir / "figures" / "samples.png")
    out += ["", "![indices](figures/sensitivity.png)", "",
            "Each sample's output against each parameter:", "", "![samples](figures/samples.png)",
            "", "Every index in `sensitivity.csv`; every sample in `samples.csv`.", ""]  # fmt: skip
    path = sweep_dir / "report.md"
    write_text(path, "\n".join(out))
    return path
