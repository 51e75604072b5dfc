"""A rare-event study: ``P(metric beyond threshold)`` per passage by subset simulation
(SPEC 9) on the batched (or reference) engine, resumable level by level.

Level 0 runs the study's realisations ``0 .. N - 1`` (their ``u`` from ``(seed, i)``, so
for ``fixed`` amplitudes the plain study's profiles); later levels grow chains in
``u``-space (:mod:`tmem.subset`), one engine call per chain step with every chain's
candidate. The run directory holds::

    config.yaml              the resolved config (a resume must match it)
    levels/level_XX.npz      each finished level's states (u, responses) and move scales
    levels/level_XX.parquet  each finished level's evaluations (chain, step, accepted,
                             metrics): a rerun continues after the last one
    rare_event.csv           one row per level; the last is the answer at the threshold
    samples.parquet          every evaluation, with its u (list column)
    report.md, figures/      the exceedance curve, the levels, the chains' acceptance
    records/, recording.rrd  the most probable failure and a median realisation
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from tmem import subset
from tmem.errors import ConfigError, TmemError
from tmem.scenario import RareEvent
from tmem.stats import wilson_interval
from tmem.store import (
    RESUME_FREE,
    atomic_write,
    check_compatible,
    remove_temporaries,
    write_config,
)
from tmem.store import without as config_without

#: Keys a resume may change besides those of a study: the threshold (the levels do not
#: depend on it: :func:`answering`), more levels, another comparison.
RARE_RESUME_FREE = (
    *RESUME_FREE,
    "rare_event.threshold",
    "rare_event.max_levels",
    "rare_event.compare",
    "record",
    "n_realisations",
)
#: Labels of the two recorded passages.
FAILURE, MEDIAN = 1, 2
CSV_COLUMNS = [
    "level",
    "threshold",
    "probability",
    "cov",
    "ci_low",
    "ci_high",
    "evaluations",
    "reached",
]


class Evaluator:
    """The engine as subset simulation calls it: standard-normal vectors ``u`` (rows) to
    responses ``y = sign * metric`` and the metrics of each passage."""

    def __init__(self, scenario, settings: RareEvent, seed: int):
        from tmem.study import BatchRunner

        self.scenario, self.settings = scenario, settings
        self.span = scenario.profile_span
        self.runner = BatchRunner(scenario, min(scenario.solver.batch_size, settings.n), seed)
        self.runner.record = []
        self.bar = None

    @property
    def dimension(self) -> int:
        return self.scenario.irregularity.dimension(self.span[1])

    def level0(self) -> np.ndarray:
        """``u`` of realisations ``0 .. N - 1``, from ``(seed, i)``."""
        irr = self.scenario.irregularity
        return irr.normals(self.span[1], self.runner.seed, range(self.settings.n))

    def profiles(self, u):
        return self.scenario.irregularity.from_normals(*self.span, u)

    def __call__(self, u):
        size, rows = self.runner.batch_size, []
        for i in range(0, len(u), size):
            profiles = self.profiles(u[i : i + size])
            rows += self.runner.run_profiles(range(len(profiles)), profiles).metrics
            if self.bar is not None:
                self.bar.update(len(profiles))
        table = pd.DataFrame(rows)
        values = table[self.settings.metric].to_numpy(dtype=float)
        if not np.all(np.isfinite(values)):
            raise TmemError(f"metric {self.settings.metric} is not finite for a passage")
        return self.settings.sign * values, table


# -- the store of levels ------------------------------------------------------------------
def _level_paths(run_dir: Path, index: int) -> tuple[Path, Path]:
    stem = run_dir / "levels" / f"level_{index:02d}"
    return stem.with_suffix(".npz"), stem.with_suffix(".parquet")


def save_level(run_dir: Path, level: subset.Level) -> None:
    """The level's states and evaluations: the evaluations first, so a level whose
    ``.npz`` is on disk is whole."""
    npz, table = _level_paths(run_dir, level.index)
    evaluations = level.evaluations.copy()
    evaluations["u"] = list(level.candidates)
    atomic_write(table, lambda p: evaluations.to_parquet(p, index=False))
    arrays = dict(
        u=level.u,
        y=level.y,
        chain=level.chain,
        step=level.step,
        sigmas=level.sigmas,
        b=level.b,
        next_sigma=level.next_sigma,
    )
    atomic_write(npz, lambda p: np.savez(p, **arrays))


def load_levels(run_dir: Path) -> list[subset.Level]:
    """The finished levels stored in ``run_dir``, in order (a damaged one ends them)."""
    levels = []
    while True:
        npz, table = _level_paths(run_dir, len(levels))
        if not npz.exists():
            return levels
        try:
            with np.load(npz) as a:
                arrays = {k: a[k] for k in a.files}
            evaluations = pd.read_parquet(table)
        except (OSError, ValueError) as err:
            raise TmemError(
                f"{npz}: damaged ({type(err).__name__}); delete it and rerun to compute "
                "the level again"
            ) from None
        candidates = np.stack(evaluations.pop("u").to_numpy())
        levels.append(
            subset.Level(
                len(levels),
                float(arrays["b"]),
                arrays["u"],
                arrays["y"],
                arrays["chain"],
                arrays["step"],
                evaluations,
                candidates,
                arrays["sigmas"],
                float(arrays["next_sigma"]),
            )
        )


def check_resumable(run_dir: Path, config: dict) -> None:
    """Refuse a run directory that holds levels of another config."""
    check_compatible(run_dir, config, "levels/level_*.npz", RARE_RESUME_FREE)


# -- the study ----------------------------------------------------------------------------
def result_table(levels, settings: RareEvent, confidence: float) -> pd.DataFrame:
    """One row per level: the threshold it reached (in the metric's unit), ``P`` of
    exceeding it, CoV, interval, cumulative evaluations; the last row is the answer at
    the threshold, ``reached`` False where ``max_levels`` ended first (then its
    ``ci_high`` bounds the probability)."""
    p0, t, sign = settings.p0, settings.t, settings.sign
    rows, evaluations = [], 0
    for i, lv in enumerate(levels):
        evaluations += len(lv.evaluations)
        last = i + 1 == len(levels)
        b = t if last else subset.next_threshold(lv, p0)
        p, cov = subset.estimate(levels[: i + 1], b, p0)
        lo, hi = subset.interval(p, cov, confidence)
        done = subset.reached(lv, t, p0) if last else True
        if last and not done:
            # Too few samples beyond t: bound P by the upper bounds of reaching the last
            # level and of its fraction beyond t.
            k = int(np.count_nonzero(lv.y > t))
            reach, cov2 = subset.reach(levels[:i], p0)
            upper = subset.interval(reach, np.sqrt(cov2), confidence)[1] if i else 1.0
            hi = upper * wilson_interval(k, lv.n, confidence)[1]
        rows.append((i, sign * b, p, cov, lo, hi, evaluations, done))
    return pd.DataFrame(rows, columns=CSV_COLUMNS)


def run_rare_event(scenario, run_dir, progress: bool = True):
    """Run (or resume) the rare-event study of ``scenario`` (its ``rare_event``) in
    ``run_dir``; returns its table (:func:`result_table`)."""
    run_dir = Path(run_dir)
    settings = scenario.rare_event
    config = config_without(scenario.config, ("hydra",))
    check_resumable(run_dir, config)
    (run_dir / "levels").mkdir(parents=True, exist_ok=True)
    remove_temporaries(run_dir / "levels")
    write_config(run_dir, config)
    evaluate = Evaluator(scenario, settings, scenario.stream({}))
    levels = answering(load_levels(run_dir), settings)

    @contextmanager
    def level_bar(index, b, total):
        """A progress bar for one level, fed by the evaluator's batches."""
        desc = f"level {index}"
        if index:
            desc += f", {settings.metric} {settings.beyond} {settings.sign * b:.4g}"
        with tqdm(total=total, unit="passage", desc=desc, disable=not progress) as bar:
            evaluate.bar = bar
            try:
                yield
            finally:
                evaluate.bar = None

    def on_level(level):
        if level.index == 0:
            check_median(level, settings)
        save_level(run_dir, level)

    if levels:
        check_median(levels[0], settings)
    levels = subset.run(
        evaluate,
        None if levels else evaluate.level0(),
        settings.t,
        settings.p0,
        settings.max_levels,
        evaluate.runner.seed,
        levels,
        on_level,
        level_bar,
    )
    confidence = scenario.statistics.confidence
    table = result_table(levels, settings, confidence)
    atomic_write(run_dir / "rare_event.csv", lambda p: table.to_csv(p, index=False))
    samples = pd.concat(
        [lv.evaluations.assign(u=list(lv.candidates)) for lv in levels], ignore_index=True
    )
    atomic_write(run_dir / "samples.parquet", lambda p: samples.to_parquet(p, index=False))
    write_outputs(run_dir, scenario, settings, levels, table, evaluate)
    return table


def answering(levels: list, settings) -> list:
    """The stored levels up to the first that reached the threshold (all if none did):
    the levels do not depend on the threshold, so a run continued with a higher one
    keeps them, and one with a lower one answers from fewer."""
    for i, level in enumerate(levels):
        if subset.reached(level, settings.t, settings.p0):
            return levels[: i + 1]
    return levels


def check_median(level0: subset.Level, settings: RareEvent) -> None:
    """Refuse a threshold on the wrong side of the median: the answer is then >= 0.5."""
    p = level0.fraction_above(settings.t)
    if p >= 0.5:
        raise ConfigError(
            "rare_event.threshold",
            settings.threshold,
            f"is on the wrong side of the median of {settings.metric}: {100 * p:.1f} % of "
            f"level 0's {level0.n} passages are {settings.beyond} it, so P >= 0.5 (a plain "
            "study answers that)",
        )


def most_probable_failure(levels, t: float):
    """``(level, chain, step, u)`` of the evaluated failure (``y > t``) of smallest
    ``|u|``, or None."""
    best = None
    for lv in levels:
        fails = np.flatnonzero(lv.evaluations["y"].to_numpy() > t)
        if len(fails):
            norms = np.linalg.norm(lv.candidates[fails], axis=1)
            k = fails[np.argmin(norms)]
            if best is None or norms.min() < best[0]:
                row = lv.evaluations.iloc[k]
                best = (
                    norms.min(),
                    lv.index,
                    int(row["chain"]),
                    int(row["step"]),
                    lv.candidates[k],
                )
    return None if best is None else best[1:]


def write_outputs(run_dir: Path, scenario, settings, levels, table, evaluate) -> None:
    """The report, its figures and the recording of a finished run."""
    from tmem.report import write_rare_event_report
    from tmem.viz.recording import write_rare_event_recording

    curve = subset.exceedance_curve(levels, settings.p0)
    curve["threshold"] = settings.sign * curve.pop("y")
    failure = most_probable_failure(levels, settings.t)
    level0 = levels[0].evaluations
    median = int(np.argsort(level0["y"].to_numpy())[len(level0) // 2])
    picks = {
        MEDIAN: (
            f"realisation {median} of level 0, of median {settings.metric}",
            levels[0].candidates[median],
        )
    }
    if failure is not None:
        lv, chain, step, u = failure
        picks[FAILURE] = (
            f"the most probable failure: level {lv}, chain {chain}, step {step}, "
            f"|u| = {np.linalg.norm(u):.3g}",
            u,
        )
    record_passages(run_dir, scenario, evaluate, picks)
    compare = compare_curves(settings)
    write_rare_event_report(
        run_dir, scenario, settings, levels, table, curve, compare, picks, evaluate.dimension
    )
    write_rare_event_recording(run_dir, table, settings, picks)


def record_passages(run_dir: Path, scenario, evaluate: Evaluator, picks: dict) -> None:
    """Integrate the picked passages again, recorded, into ``run_dir/records``."""
    from tmem.store import Store
    from tmem.study import BatchRunner, scene

    store = Store(run_dir)
    store.records.mkdir(exist_ok=True)
    remove_temporaries(store.records)
    labels = sorted(picks)
    runner = BatchRunner(scenario, len(labels), evaluate.runner.seed)
    runner.record = labels
    profiles = evaluate.profiles(np.stack([picks[k][1] for k in labels]))
    out = runner.run_profiles(labels, profiles)
    store.write_scene(*scene(scenario))
    for label, profile in zip(labels, profiles):
        store.write_record(label, out.records[label], runner.irregularity_of(profile))


def compare_curves(settings: RareEvent):
    """The plain Monte Carlo exceedance of ``rare_event.compare`` (empirical, Wilson
    interval) and the GEV tail fitted to it, or None."""
    if settings.compare is None:
        return None
    import scipy.stats as st

    from tmem import stats

    x = pd.read_parquet(settings.compare / "realisations.parquet")[settings.metric].to_numpy()
    y = np.sort(settings.sign * x)
    n = len(y)
    k = n - np.arange(n) - 1  # passages strictly above y[i] (no ties in continuous metrics)
    keep = (k > 0) & (np.arange(n) >= n // 2)
    wil = np.array([stats.wilson_interval(int(j), n) for j in k[keep]])
    mc = pd.DataFrame(
        {
            "threshold": settings.sign * y[keep],
            "probability": k[keep] / n,
            "ci_low": wil[:, 0],
            "ci_high": wil[:, 1],
        }
    )
    fit = stats.gev_fit(y)
    t = np.linspace(np.median(y), settings.t, 100)
    p = st.genextreme.sf(t, fit["c"], fit["loc"], fit["scale"])
    gev = pd.DataFrame({"threshold": settings.sign * t, "probability": p})
    return {"mc": mc, "gev": gev, "n": n, "dir": str(settings.compare)}


def merge_runs(out, run_dirs) -> pd.DataFrame:
    """Combine independent rare-event runs of one scenario and threshold (other seeds) into
    one estimate, written to ``out/rare_event.csv``: one row per run and the combined
    row, ``P = mean P_i`` with variance ``sum (P_i CoV_i)^2 / k^2``."""
    from tmem.store import read_config

    out, run_dirs = Path(out), [Path(d) for d in run_dirs]
    rows, studies = [], []
    for d in run_dirs:
        path = d / "rare_event.csv"
        if not path.is_file():
            raise TmemError(f"{d}: not a finished rare-event run (no rare_event.csv)")
        last = pd.read_csv(path).iloc[-1]
        if not last["reached"]:
            raise TmemError(f"{d}: did not reach its threshold; a bound cannot be merged")
        config = read_config(d)
        studies.append(config_without(config, (*RARE_RESUME_FREE, "seed")))
        rows.append({"run": str(d), "seed": config["seed"], **last.to_dict()})
    if len({r["threshold"] for r in rows}) > 1 or any(s != studies[0] for s in studies[1:]):
        raise TmemError("the runs differ in more than their seeds: not one estimate")
    seeds = [r["seed"] for r in rows]
    if len(set(seeds)) < len(seeds):
        raise TmemError(f"the runs share seeds {seeds}: they are not independent")
    confidence = read_config(run_dirs[0])["statistics"]["confidence"]
    table = pd.DataFrame(rows)
    k = len(table)
    p = float(table["probability"].mean())
    sd = float(np.sqrt(np.sum((table["probability"] * table["cov"]) ** 2)) / k)
    cov = sd / p if p > 0 else np.inf
    lo, hi = subset.interval(p, cov, confidence)
    combined = {"run": "combined", "seed": -1, "level": table["level"].max(),
                "threshold": table["threshold"].iloc[0], "probability": p, "cov": cov,
                "ci_low": lo, "ci_high": hi, "evaluations": int(table["evaluations"].sum()),
                "reached": True}  # fmt: skip
    table = pd.concat([table, pd.DataFrame([combined])], ignore_index=True)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "rare_event.csv", lambda q: table.to_csv(q, index=False))
    return table
