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
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import rerun as rr  # noqa: E402
import rerun.blueprint as rrb  # noqa: E402
from tqdm import tqdm  # noqa: E402

from tmem import subset  # noqa: E402
from tmem.errors import ConfigError, TmemError  # noqa: E402
from tmem.irregularity import RandomIrregularity  # noqa: E402
from tmem.metrics import metric_names  # noqa: E402
from tmem.parameters import lane_models  # noqa: E402
from tmem.report import fmt, save_figure, write_text  # noqa: E402
from tmem.stats import wilson_interval  # noqa: E402
from tmem.store import (  # noqa: E402
    RESUME_FREE,
    Store,
    atomic_write,
    check_compatible,
    read_config,
    remove_temporaries,
    write_config,
)
from tmem.store import without as config_without  # noqa: E402
from tmem.studies.plain import refuse_uncertain  # noqa: E402
from tmem.studies.sweep import jobs  # noqa: E402
from tmem.uncertain import normals, parse, values  # noqa: E402
from tmem.viz.recording import (  # noqa: E402
    log_records,
    markdown_table,
    save_recording,
    study_blueprint,
    text_document,
)

#: The config section of the study (``conf/study/rare_event.yaml``).
SECTION = "rare_event"
#: What a run stores as it goes (the interrupted run's message names them).
UNIT = "levels"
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
    "answer",
]
#: The states of an answer: an estimate with its interval; only an upper bound (the
#: levels ended before the threshold); at least 0.5 (the threshold lies on the wrong
#: side of level 0's median: level 0's plain estimate answers it).
ESTIMATE, BOUND, AT_LEAST_HALF = "estimate", "bound", "at least 0.5"


@dataclass(frozen=True)
class Settings:
    """``rare_event.*``, checked: failure is ``sign * metric > sign * threshold``
    (``sign = -1`` for a minimum such as ``contact_force_min``); ``method`` subset
    simulation (``p0``, ``n`` per level, ``max_levels``) or the mixture (``samples``)."""

    metric: str
    threshold: float
    p0: float
    n: int
    max_levels: int
    compare: Path | None
    method: str = "subset"
    samples: int = 0

    @property
    def sign(self) -> float:
        return -1.0 if self.metric.endswith("_min") or "_min_" in self.metric else 1.0

    @property
    def beyond(self) -> str:
        return "below" if self.sign < 0 else "above"

    @property
    def t(self) -> float:
        """The threshold on the response ``y = sign * metric``."""
        return self.sign * self.threshold

    @property
    def head(self) -> str:
        """``P(metric above threshold)``, as the answer names it."""
        return f"P({self.metric} {self.beyond} {self.threshold:g})"

    @classmethod
    def stored(cls, config: dict) -> Settings:
        """The settings of a stored (already checked) config."""
        r = config[SECTION]
        compare = None if r.get("compare") is None else Path(r["compare"])
        return cls(r["metric"], float(r["threshold"]), float(r["p0"]), int(r["n_per_level"]),
                   int(r["max_levels"]), compare, r.get("method", "subset"),
                   int(r.get("samples", 0)))  # fmt: skip

    @classmethod
    def of(cls, scenario) -> Settings:
        """The scenario's ``rare_event`` section checked against its model's metrics and
        its irregularity."""
        r = scenario.config[SECTION]
        names = metric_names(scenario.model.n_wheels, scenario.model.n_cars)
        if r["metric"] not in names:
            raise ConfigError(
                "rare_event.metric", r["metric"], f"must be one of {', '.join(names)}"
            )
        if not np.isfinite(r["threshold"]):
            raise ConfigError("rare_event.threshold", r["threshold"], "must be a finite number")
        if not 0.0 < r["p0"] <= 0.5:
            raise ConfigError("rare_event.p0", r["p0"], "must be in (0, 0.5]")
        seeds = r["n_per_level"] * r["p0"]
        if abs(seeds - round(seeds)) > 1e-9 or round(seeds) < 2:
            raise ConfigError(
                "rare_event.n_per_level",
                r["n_per_level"],
                f"N p0 = {seeds:g} (p0 = {r['p0']:g}) must be a whole number >= 2: the chains "
                "of a level",
            )
        if r["max_levels"] < 1:
            raise ConfigError("rare_event.max_levels", r["max_levels"], "must be >= 1")
        if not isinstance(scenario.irregularity, RandomIrregularity):
            raise ConfigError(
                "irregularity",
                scenario.config["irregularity"]["type"],
                "a rare-event study needs a random irregularity (a spectrum): with none or a "
                "measured profile every passage is the same",
            )
        if r["method"] == "mixture":
            from tmem.studies import importance

            importance.check_scenario(scenario)
        compare = r.get("compare")
        if compare is not None and not (Path(compare) / "realisations.parquet").is_file():
            raise ConfigError(
                "rare_event.compare", compare, "must be a finished study's run directory"
            )
        return cls.stored(scenario.config)


@dataclass(frozen=True)
class Answer:
    """``P(metric beyond threshold)`` per passage in one of three states (``ESTIMATE``,
    ``BOUND``: ``probability`` NaN, ``ci_low`` 0 and ``ci_high`` the upper bound,
    ``AT_LEAST_HALF``: an estimate >= 0.5, level 0's plain fraction with its Wilson
    interval or the mixture's), with its CoV and interval (within [0, 1]) at the run's
    confidence, and the evaluations it took."""

    threshold: float
    state: str
    probability: float
    cov: float
    ci_low: float
    ci_high: float
    evaluations: int

    def text(self, settings: Settings, confidence: float, emphasis: str = "") -> str:
        """The answer in one line (``emphasis`` around the probability, ``**`` in
        Markdown)."""
        e, conf = emphasis, f"{100 * confidence:g} %"
        head = f"P({settings.metric} {settings.beyond} {self.threshold:g})"
        if self.state == BOUND:
            return (f"{e}{head} < {fmt(self.ci_high)}{e} per passage (upper {conf} bound): "
                    f"{settings.max_levels} levels did not reach it; raise "
                    "rare_event.max_levels to go on")  # fmt: skip
        text = (f"{e}{head} = {fmt(self.probability)}{e} per passage, CoV {self.cov:.3f}, "
                f"{conf} interval [{fmt(self.ci_low)}, {fmt(self.ci_high)}]")  # fmt: skip
        if self.state == AT_LEAST_HALF:
            text += (
                f": at least 0.5, the threshold is on the wrong side of the median of "
                f"{settings.metric} (a plain study answers it)"
            )
        return text


def stored_settings(run_dir, method: str) -> tuple[Settings, float]:
    """The settings and the confidence of the rare-event run of ``method`` stored in
    ``run_dir``; a :class:`TmemError` that says what the folder holds where it is not
    one."""
    config = read_config(run_dir)
    if config.get(SECTION) is None:
        raise TmemError(
            f"{run_dir}: not a rare-event run (its config.yaml has no {SECTION} section); "
            "tmem.studies.of_run(RUN).load(RUN) reads a run of any kind"
        )
    stored = config[SECTION].get("method", "subset")
    if stored != method:
        raise TmemError(
            f"{run_dir}: a run of rare_event.method={stored}, not {method}; "
            "tmem.studies.rare_event.load(RUN) reads either method's"
        )
    return Settings.stored(config), float(config["statistics"]["confidence"])


@dataclass(frozen=True)
class Failure:
    """An evaluated failure: where in the run (level, chain, step) and its ``u``."""

    level: int
    chain: int
    step: int
    u: np.ndarray

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.u))


class Evaluator:
    """The engine as subset simulation calls it: standard-normal vectors ``u`` (rows) to
    responses ``y = sign * metric`` and the metrics of each passage. ``u`` holds the
    irregularity's components, then one per uncertain input (SPEC 10), so the chains
    move a passage's parameters with its profile."""

    def __init__(self, scenario, settings: Settings, seed: int):
        from tmem.study import BatchRunner

        self.scenario, self.settings = scenario, settings
        self.span = scenario.profile_span
        self.runner = BatchRunner(scenario, min(scenario.solver.batch_size, settings.n), seed)
        self.runner.record = []
        self.bar = None

    @property
    def dimension(self) -> int:
        """Components of ``u``: the irregularity's and the uncertain inputs'."""
        return self.scenario.irregularity.dimension(self.span[1]) + len(self.scenario.uncertain)

    def level0(self) -> np.ndarray:
        """``u`` of realisations ``0 .. N - 1``, from ``(seed, i)``: the profiles and the
        parameters of a plain study's first ``N``."""
        irr, n = self.scenario.irregularity, range(self.settings.n)
        u = irr.normals(self.span[1], self.runner.seed, n)
        m = len(self.scenario.uncertain)
        return np.hstack([u, normals(self.runner.seed, n, m)]) if m else u

    def profiles(self, u):
        """The profiles of the passages ``u`` (rows)."""
        return self.scenario.irregularity.from_normals(*self.span, self._split(u)[0])

    def parameters(self, u) -> pd.DataFrame | None:
        """The uncertain inputs' values of the passages ``u`` (rows; None: none)."""
        z = self._split(u)[1]
        return values(self.scenario.uncertain, z) if z.shape[1] else None

    def models(self, u):
        """Each passage's own model (None: the scenario's)."""
        table = self.parameters(u)
        return None if table is None else lane_models(self.scenario, table, len(table))

    def _split(self, u):
        u = np.atleast_2d(u)
        d = u.shape[1] - len(self.scenario.uncertain)
        return u[:, :d], u[:, d:]

    def __call__(self, u):
        size, rows = self.runner.batch_size, []
        for i in range(0, len(u), size):
            block = u[i : i + size]
            profiles = self.profiles(block)
            rows += self.runner.run_profiles(
                range(len(profiles)), profiles, self.models(block)
            ).metrics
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


# -- the result ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Result:
    """A rare-event run's levels read as answers: :meth:`probability` at any threshold
    along the exceedance curve, :attr:`answer` at the run's own, :meth:`table` (one row
    per level, the answer last), the most probable :attr:`failure`. Saved as
    ``rare_event.csv`` and ``samples.parquet`` beside the stored levels, from which
    :meth:`load` rebuilds it."""

    settings: Settings
    confidence: float
    levels: tuple

    def probability(self, threshold: float) -> Answer:
        """``P(metric beyond threshold)`` from the levels up to the first with ``N p0``
        states beyond it; a bound where none has; level 0's fraction where that is at
        least 0.5."""
        s, conf = self.settings, self.confidence
        t = s.sign * threshold
        levels = answering(list(self.levels), t, s.p0)
        evaluations = sum(len(lv.evaluations) for lv in levels)
        p, cov = subset.estimate(levels, t, s.p0)
        lo, hi = subset.interval(p, cov, conf)
        first = self.levels[0]
        if first.fraction_above(t) >= 0.5:  # level 0 is plain Monte Carlo: Wilson's
            lo, hi = wilson_interval(int(np.count_nonzero(first.y > t)), first.n, conf)
            return Answer(threshold, AT_LEAST_HALF, p, cov, lo, hi, evaluations)
        if subset.reached(levels[-1], t, s.p0):
            return Answer(threshold, ESTIMATE, p, cov, lo, hi, evaluations)
        return Answer(threshold, BOUND, np.nan, np.nan, 0.0, self._bound(levels, t), evaluations)

    def _bound(self, levels, t: float) -> float:
        """Too few samples beyond ``t``: the upper bounds of reaching the last level and
        of its fraction beyond ``t``, multiplied."""
        *below, last = levels
        k = int(np.count_nonzero(last.y > t))
        reach, cov2 = subset.reach(below, self.settings.p0)
        upper = subset.interval(reach, np.sqrt(cov2), self.confidence)[1] if below else 1.0
        return upper * wilson_interval(k, last.n, self.confidence)[1]

    @property
    def answer(self) -> Answer:
        return self.probability(self.settings.threshold)

    def table(self) -> pd.DataFrame:
        """One row per level: the threshold it reached (in the metric's unit), ``P`` of
        exceeding it, CoV, interval, cumulative evaluations; the last row is the answer
        at the threshold (``reached`` False for a bound, whose ``ci_high`` bounds P, and
        ``probability`` the levels' estimate there)."""
        s, levels = self.settings, list(self.levels)
        rows, evaluations = [], 0
        for i, lv in enumerate(levels):
            evaluations += len(lv.evaluations)
            last = i + 1 == len(levels)
            b = s.t if last else subset.next_threshold(lv, s.p0)
            p, cov = subset.estimate(levels[: i + 1], b, s.p0)
            lo, hi = subset.interval(p, cov, self.confidence)
            state = ESTIMATE
            if last:
                answer = self.answer
                state, hi = answer.state, answer.ci_high if answer.state == BOUND else hi
            rows.append((i, s.sign * b, p, cov, lo, hi, evaluations, state != BOUND, state))
        return pd.DataFrame(rows, columns=CSV_COLUMNS)

    @property
    def failure(self) -> Failure | None:
        """The evaluated failure (beyond the threshold) of smallest ``|u|``; None where no
        evaluated passage failed (a run that ended in a bound may have none)."""
        best = None
        for lv in self.levels:
            fails = np.flatnonzero(lv.evaluations["y"].to_numpy() > self.settings.t)
            if len(fails):
                norms = np.linalg.norm(lv.candidates[fails], axis=1)
                k = fails[np.argmin(norms)]
                if best is None or norms.min() < best.norm:
                    row = lv.evaluations.iloc[k]
                    best = Failure(lv.index, int(row["chain"]), int(row["step"]), lv.candidates[k])
        return best

    @property
    def median(self) -> int:
        """The index of level 0's evaluation of median response."""
        y = self.levels[0].evaluations["y"].to_numpy()
        return int(np.argsort(y)[len(y) // 2])

    def curve(self) -> pd.DataFrame:
        """The exceedance curve (``threshold`` in the metric's unit, ``probability``,
        ``cov``, ``level``) from level 0's median to the largest response reached."""
        curve = subset.exceedance_curve(list(self.levels), self.settings.p0)
        curve["threshold"] = self.settings.sign * curve.pop("y")
        return curve

    def picks(self) -> dict:
        """The passages a run records: label -> (what it is, its ``u``)."""
        m = self.settings.metric
        picks = {MEDIAN: (f"realisation {self.median} of level 0, of median {m}",
                          self.levels[0].candidates[self.median])}  # fmt: skip
        f = self.failure
        if f is not None:
            picks[FAILURE] = (f"the most probable failure: level {f.level}, chain {f.chain}, "
                              f"step {f.step}, |u| = {f.norm:.3g}", f.u)  # fmt: skip
        return picks

    def save(self, run_dir) -> None:
        """``rare_event.csv`` (:meth:`table`) and ``samples.parquet`` (every evaluation,
        with its ``u``) in ``run_dir``; the levels are stored as they finish."""
        run_dir = Path(run_dir)
        table = self.table()
        atomic_write(run_dir / "rare_event.csv", lambda p: table.to_csv(p, index=False))
        samples = pd.concat([lv.evaluations.assign(u=list(lv.candidates)) for lv in self.levels],
                            ignore_index=True)  # fmt: skip
        atomic_write(run_dir / "samples.parquet", lambda p: samples.to_parquet(p, index=False))

    @classmethod
    def load(cls, run_dir) -> Result:
        """The result of the subset run stored in ``run_dir`` (its config and levels)."""
        settings, confidence = stored_settings(run_dir, "subset")
        levels = answering(load_levels(Path(run_dir)), settings.t, settings.p0)
        if not levels:
            raise TmemError(f"{run_dir}: no finished level of a rare-event run")
        return cls(settings, confidence, tuple(levels))

    def row(self) -> dict:
        """The answer as a point's columns in a campaign's table."""
        a = self.answer
        return {"metric": self.settings.metric, "threshold": a.threshold, "answer": a.state,
                "probability": a.probability, "cov": a.cov, "ci_low": a.ci_low,
                "ci_high": a.ci_high, "evaluations": a.evaluations,
                "levels": len(self.levels)}  # fmt: skip

    def lines(self, run_dir) -> str:
        """What a finished run prints: the levels and the answer."""
        return (f"{self.table().to_string(index=False)}\n\n"
                f"{self.answer.text(self.settings, self.confidence)}; "
                f"{self.answer.evaluations} evaluations\n"
                f"results in {run_dir} (rare_event.csv, report.md, recording.rrd)\n"
                f"open the recording with: rerun {Path(run_dir) / 'recording.rrd'}")  # fmt: skip


def answering(levels: list, t: float, p0: float) -> list:
    """The levels up to the first that reached ``t`` (a response threshold; all if none
    did): the levels do not depend on the threshold, so a run continued with a higher one
    keeps them, and one with a lower one answers from fewer."""
    for i, level in enumerate(levels):
        if subset.reached(level, t, p0):
            return levels[: i + 1]
    return levels


# -- the study ----------------------------------------------------------------------------
def scenario(cfg):
    """The scenario of a composed config (the gate); the settings are checked by
    :func:`check` and :func:`run`."""
    from tmem.scenario import Scenario

    return Scenario.from_config(cfg)


def check(scenario, run_dir, point: dict | None = None) -> None:
    """Everything a run checks before it writes: the settings, the run directory."""
    config = config_without(scenario.config, ("hydra",))
    if Settings.of(scenario).method == "mixture":
        from tmem.studies import importance

        refuse_uncertain(scenario, "a mixture run (rare_event.method=mixture)")
        importance.check_resumable(Path(run_dir), config)
    else:
        check_resumable(Path(run_dir), config)


def run(
    scenario, run_dir, point: dict | None = None, progress: bool = True, report: bool = True
) -> Result:
    """Run (or resume) the rare-event study of ``scenario`` in ``run_dir``: levels until
    the threshold is reached (or ``max_levels``), saved as they finish; then the result
    and, with ``report``, the two passages recorded, the report and the recording."""
    run_dir = Path(run_dir)
    settings = Settings.of(scenario)
    if settings.method == "mixture":
        from tmem.studies import importance

        return importance.run(scenario, run_dir, progress, report)
    evaluate = open_run(scenario, run_dir, settings, "levels", check_resumable)
    levels = answering(load_levels(run_dir), settings.t, settings.p0)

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

    levels = subset.run(
        evaluate,
        None if levels else evaluate.level0(),
        settings.t,
        settings.p0,
        settings.max_levels,
        evaluate.runner.seed,
        levels,
        lambda level: save_level(run_dir, level),
        level_bar,
    )
    result = Result(settings, scenario.statistics.confidence, tuple(levels))
    result.save(run_dir)
    if not report:  # the passages recorded, the report and the recording: left out
        return result
    record_passages(run_dir, scenario, evaluate, result.picks())
    amplitudes = scenario.irregularity.amplitudes
    write_report(run_dir, result, scenario.outputs.description, amplitudes, evaluate.dimension,
                 scenario.uncertain)  # fmt: skip
    write_recording(run_dir, result)
    return result


def _method(run_dir) -> str:
    return read_config(run_dir)[SECTION].get("method", "subset")


def open_run(scenario, run_dir: Path, settings: Settings, folder: str, check) -> Evaluator:
    """Start (or resume) a run of either method in ``run_dir``: the directory checked
    against the scenario's config (``check(run_dir, config)``), ``folder`` made (its
    unfinished files removed), the config stored; the engine as the method calls it."""
    config = config_without(scenario.config, ("hydra",))
    check(run_dir, config)
    (run_dir / folder).mkdir(parents=True, exist_ok=True)
    remove_temporaries(run_dir / folder)
    write_config(run_dir, config)
    return Evaluator(scenario, settings, scenario.stream({}))


def load(run_dir) -> Result | None:
    """The result of the run that finished in ``run_dir`` (either method's), or None."""
    if not (Path(run_dir) / "rare_event.csv").is_file():
        return None
    if _method(run_dir) == "mixture":
        from tmem.studies import importance

        return importance.Result.load(run_dir)
    return Result.load(run_dir)


def finished(run_dir, scenario) -> Result | None:
    """The result of a run that finished in ``run_dir`` (its config checked by the
    caller), or None."""
    return load(run_dir)


def row(result: Result) -> dict:
    return result.row()


def summarise(run_dir) -> str:
    """Rebuild a finished run's ``rare_event.csv``, report and recording from its stored
    levels and records (no engine)."""
    from tmem.scenario import Outputs

    if _method(run_dir) == "mixture":
        from tmem.studies import importance

        return importance.summarise(run_dir)
    result = Result.load(run_dir)
    result.save(run_dir)
    dimension = len(result.levels[0].u[0])
    config = read_config(run_dir)
    amplitudes = config["irregularity"].get("amplitudes", "fixed")
    uncertain = parse(config.get("uncertain") or {})
    write_report(run_dir, result, Outputs.stored(run_dir).description, amplitudes, dimension,
                 uncertain)  # fmt: skip
    write_recording(run_dir, result)
    return result.lines(run_dir)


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
    u = np.stack([picks[k][1] for k in labels])
    profiles = evaluate.profiles(u)
    out = runner.run_profiles(labels, profiles, evaluate.models(u))
    store.write_scene(*scene(scenario))
    for label, profile in zip(labels, profiles):
        store.write_record(label, out.records[label], runner.irregularity_of(profile))


def compare_curves(settings: Settings, confidence: float):
    """The plain Monte Carlo exceedance of ``rare_event.compare`` (empirical, Wilson
    interval at ``confidence``) and the GEV tail fitted to it, or None."""
    if settings.compare is None:
        return None
    import scipy.stats as st

    from tmem import stats

    x = pd.read_parquet(settings.compare / "realisations.parquet")[settings.metric].to_numpy()
    y = np.sort(settings.sign * x)
    n = len(y)
    k = n - np.arange(n) - 1  # passages strictly above y[i] (no ties in continuous metrics)
    keep = (k > 0) & (np.arange(n) >= n // 2)
    wil = np.array([stats.wilson_interval(int(j), n, confidence) for j in k[keep]])
    mc = pd.DataFrame(
        {
            "threshold": settings.sign * y[keep],
            "probability": k[keep] / n,
            "ci_low": wil[:, 0],
            "ci_high": wil[:, 1],
        }
    )
    fit = stats.gev_fit(y, return_periods=())
    t = np.linspace(np.median(y), settings.t, 100)
    p = st.genextreme.sf(t, fit["c"], fit["loc"], fit["scale"])
    gev = pd.DataFrame({"threshold": settings.sign * t, "probability": p})
    return {"mc": mc, "gev": gev, "n": n, "dir": str(settings.compare)}


# -- the report and the recording -------------------------------------------------------
def design_point(failure: Failure | None, uncertain) -> list[str]:
    """The report's lines on the uncertain inputs' values at the most probable failure
    (the design point in parameter space; none without uncertain inputs)."""
    if failure is None or not uncertain:
        return []
    z = failure.u[-len(uncertain) :]
    x = values(uncertain, z[None]).iloc[0]
    lines = ["The most probable failure's uncertain inputs (the design point in parameter "
             "space; z: its standard-normal coordinate):", ""]  # fmt: skip
    lines += [f"- `{u.key}` = {x[u.key]:.4g} (z = {zj:+.2f}; {u.text()})"
              for u, zj in zip(uncertain, z)]  # fmt: skip
    return [*lines, ""]


def write_report(
    run_dir, result: Result, description, amplitudes: str, dimension: int, uncertain=()
) -> Path:
    """``report.md`` and ``figures/{exceedance,levels}.png`` of a rare-event run:
    ``description`` (the scenario's lines), the irregularity's ``amplitudes``, the
    ``dimension`` of ``u`` and the ``uncertain`` inputs (its last components), whose
    values at the most probable failure it names."""
    run_dir = Path(run_dir)
    remove_temporaries(run_dir / "figures")
    settings, levels, confidence = result.settings, result.levels, result.confidence
    table, curve, picks = result.table(), result.curve(), result.picks()
    compare = compare_curves(settings, confidence)
    conf = f"{100 * confidence:g} %"
    last = table.iloc[-1]
    m, beyond, t = settings.metric, settings.beyond, settings.threshold
    answer = result.answer.text(settings, confidence, "**")
    out = [
        "# tmem rare-event report",
        "",
        *description,
        f"- irregularity amplitudes {amplitudes}; u has {dimension} standard-normal components"
        + (f", the last {len(uncertain)} the uncertain inputs'" if uncertain else ""),
        f"- subset simulation: N = {settings.n} per level, p0 = {settings.p0:g}, "
        f"{int(last['evaluations'])} evaluations in {len(levels)} levels",
        "",
        answer,
        "",
        *design_point(result.failure, uncertain),
        f"## Levels ({conf} lognormal intervals from Au & Beck's CoV)",
        "",
        "| level | threshold | P(beyond) | CoV | interval | evaluations | acceptance |",
        "|---|---|---|---|---|---|---|",
    ]
    for row, lv in zip(table.itertuples(index=False), levels):
        acc = "" if lv.index == 0 else f"{lv.evaluations['accepted'].mean():.2f}"
        out.append(
            f"| {row.level} | {fmt(row.threshold)} | {fmt(row.probability)} | "
            f"{row.cov:.3f} | [{fmt(row.ci_low)}, {fmt(row.ci_high)}] | "
            f"{row.evaluations} | {acc} |"
        )
    out += [
        "",
        "The last row is the answer at the threshold. Every evaluation, with its u: "
        "`samples.parquet`; the rows: `rare_event.csv`.",
        "",
    ]

    fig, ax = plt.subplots(figsize=(7.5, 4.6), layout="constrained")
    lo, hi = probability_band(curve, confidence)
    ax.fill_between(
        curve["threshold"], lo, hi, color="C0", alpha=0.25, lw=0, label=f"{conf} interval"
    )
    ax.plot(curve["threshold"], curve["probability"], color="C0", label="subset simulation")
    if compare is not None:
        mc = compare["mc"]
        ax.fill_between(
            mc["threshold"],
            mc["ci_low"].clip(lower=1e-300),
            mc["ci_high"],
            color="0.6",
            alpha=0.3,
            lw=0,
        )
        ax.step(
            mc["threshold"],
            mc["probability"],
            color="0.3",
            where="post",
            label=f"plain Monte Carlo ({compare['n']} passages)",
        )
        if compare["gev"] is not None:
            gev = compare["gev"]
            ax.plot(
                gev["threshold"],
                gev["probability"],
                color="C3",
                ls="--",
                label="GEV fit of the plain study",
            )
    for b in table["threshold"].iloc[:-1]:
        ax.axvline(b, color="0.8", lw=0.6)
    ax.axvline(t, color="k", lw=0.8, ls=":", label=f"threshold {t:g}")
    ax.set_yscale("log")
    # The subset curve sets the scale: a GEV tail that ends below it would squash it.
    ax.set_ylim(0.1 * np.nanmin(np.where(lo > 0, lo, curve["probability"])), 1.5)
    ax.set_xlabel(m)
    ax.set_ylabel(f"P({m} {'<' if settings.sign < 0 else '>'} x)")
    ax.legend(fontsize="small")
    save_figure(fig, run_dir / "figures" / "exceedance.png")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained")
    a1.bar(table["level"], np.diff(table["evaluations"], prepend=0), color="0.6")
    a1.set_xlabel("level")
    a1.set_ylabel("evaluations")
    for lv in levels[1:]:
        acc = lv.evaluations.groupby("step")["accepted"].mean()
        a2.plot(acc.index, acc.to_numpy(), marker="o", ms=3, label=f"level {lv.index}")
    a2.set_xlabel("chain step")
    a2.set_ylabel("acceptance rate")
    if len(levels) > 1:
        a2.legend(fontsize="small", ncols=2)
    save_figure(fig, run_dir / "figures" / "levels.png")
    out += [
        "![exceedance](figures/exceedance.png)",
        "",
        f"The curve P({m} {beyond} x) for every x from the median to the largest value "
        "reached, from the levels' samples; grey lines: the levels' thresholds.",
        "",
        "![levels](figures/levels.png)",
        "",
        "## Recorded passages (recording.rrd)",
        "",
    ]
    out += [f"- record {k}: {text}" for k, (text, _) in sorted(picks.items())]
    path = run_dir / "report.md"
    write_text(path, "\n".join(out) + "\n")
    return path


def probability_band(curve: pd.DataFrame, confidence: float):
    """Lognormal interval of each point of an exceedance curve (its ``probability`` and
    ``cov`` columns)."""
    band = [subset.interval(p, c, confidence) for p, c in zip(curve["probability"], curve["cov"])]
    return np.array([b[0] for b in band]), np.array([b[1] for b in band])


def write_recording(run_dir, result, figure: str = "exceedance",
                    title: str = "exceedance curve (log P)") -> Path:  # fmt: skip
    """``recording.rrd`` of a rare-event run (``result``: either method's): its recorded
    passages (``picks``: label -> (description, u)), opening on the most probable
    failure, the report's figure ``figure`` (its view named ``title``: the exceedance
    curve of subset simulation, the mixture's running estimate) and the answer
    (``summary``)."""
    run_dir = Path(run_dir)
    settings, table, picks = result.settings, result.table(), result.picks()
    store = Store.open(run_dir)
    records = store.recorded()
    frames = store.recorded_extra("frames")
    samples = store.recorded_extra("irregularity")
    scene = store.scene()
    path = run_dir / "figures" / f"{figure}.png"

    def log(rec):
        labels = {k: f"record {k}" for k in records}
        log_records(rec, records, frames, samples, scene, labels)
        rec.log(figure, rr.EncodedImage(path=path), static=True)
        lines = [f"# P({settings.metric} {settings.beyond} {settings.threshold:g})", ""]
        if scene is not None:
            lines += [*scene[0]["description"], ""]
        lines += [markdown_table(table), ""]
        lines += [f"- record {k}: {text}" for k, (text, _) in sorted(picks.items())]
        rec.log("summary", text_document("\n".join(lines)), static=True)

    recorded = sorted(records)
    opening = picks[recorded[0]][0].split(":")[0] if recorded else None
    curve = rrb.Spatial2DView(origin=figure, name=title)
    blueprint = study_blueprint(recorded, frames, samples, [], scene, opening, [curve])
    return save_recording(run_dir / "recording.rrd", log, blueprint)


# -- runs of other seeds -----------------------------------------------------------------
def merge_runs(out, run_dirs) -> pd.DataFrame:
    """Combine independent rare-event runs of one scenario and threshold (other seeds) into
    one estimate, written to ``out/rare_event.csv``: one row per run and the combined
    row, ``P = mean P_i`` with variance ``sum (P_i CoV_i)^2 / k^2``."""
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


def gather(sweep_dir, rebuild: bool = False) -> str:
    """The end of a multirun over seeds: its finished runs merged into one estimate in
    ``sweep_dir/rare_event.csv``; returns what to print."""
    runs = jobs(sweep_dir, "rare_event.csv")
    last = merge_runs(sweep_dir, runs).iloc[-1]
    return (
        f"tmem: {len(runs)} rare-event runs merged: P = {last['probability']:.5g}, CoV "
        f"{last['cov']:.3f}, interval [{last['ci_low']:.5g}, {last['ci_high']:.5g}] in "
        f"{sweep_dir}/rare_event.csv"
    )


def merge(out, run_dirs) -> str:
    """Merge runs of other seeds into one estimate in ``out``; returns what to print."""
    table = merge_runs(out, run_dirs)
    runs = f"merged {len(run_dirs)} runs into {out}/rare_event.csv"
    return f"{table.to_string(index=False)}\n\n{runs}"
