"""The rare-event study's second method (``rare_event.method=mixture``): importance
sampling with a mixture about the family of design points (:mod:`tmem.mixture`,
:mod:`tmem.design_points`), for the unloading rate under Gaussian amplitudes.

A run fits each wheel's frequency response to ``FIT`` recorded passages and a smooth
one (the pads' passing), places a design point at every wheel and every place along
the window (``irregularity.dx`` apart), moves each wheel's points to where the model
(not its linearisation) reaches the threshold (one engine call of ``len(SCALES)`` points
per wheel), and then samples ``rare_event.samples`` passages from the mixture, in
batches, each stored as it finishes. Its run directory holds what a subset run's does
(``config.yaml``, ``rare_event.csv`` with the answer in its last row, ``report.md``,
``figures/``, ``records/``, ``recording.rrd``) and ``mixture/``: ``family.npz`` (the fit)
and ``samples.parquet`` (every sample: component, response, log weight, ``u``); a rerun
continues after the stored samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from tqdm import tqdm  # noqa: E402

from tmem import design_points, mixture, subset  # noqa: E402
from tmem.errors import ConfigError, TmemError  # noqa: E402
from tmem.report import save_figure, write_text  # noqa: E402
from tmem.stats import wilson_interval  # noqa: E402
from tmem.store import (  # noqa: E402
    RESUME_FREE,
    atomic_write,
    check_compatible,
    remove_temporaries,
)
from tmem.studies.rare_event import (  # noqa: E402
    AT_LEAST_HALF,
    CSV_COLUMNS,
    ESTIMATE,
    FAILURE,
    MEDIAN,
    Answer,
    Evaluator,
    Settings,
    open_run,
    record_passages,
    stored_settings,
    write_recording,
)

#: Passages with random profiles the wheels' frequency response is fitted to (besides
#: the smooth one): about 8 times the unknowns' count over a short window's constraints.
FIT = 63
#: Multiples of each wheel's linear design point at which the model is evaluated, to
#: move the wheel's points to the model's own crossing of the threshold.
SCALES = np.linspace(0.7, 1.4, 8)
#: Keys a resume may change (the family and the samples depend on the threshold).
MIXTURE_RESUME_FREE = (*RESUME_FREE, "record", "n_realisations", "rare_event.compare",
                       "rare_event.max_levels", "rare_event.samples")  # fmt: skip
NO_FAILURE = "no failure"
#: The report's figure the recording shows, and its view's name.
FIGURE = ("estimate", "running estimate (log P)")


def check_resumable(run_dir: Path, config: dict) -> None:
    """Refuse a run directory that holds samples of another config."""
    check_compatible(Path(run_dir), config, "mixture/*", MIXTURE_RESUME_FREE)


def check_scenario(scenario) -> None:
    """Refuse what the mixture cannot answer: it needs the unloading rate of a vehicle
    on Gaussian amplitudes (the family is the linear response's)."""
    r = scenario.config["rare_event"]
    if r["metric"] != "unloading_rate":
        raise ConfigError("rare_event.metric", r["metric"],
                          "rare_event.method=mixture answers unloading_rate only")  # fmt: skip
    if not scenario.model.n_wheels:
        raise ConfigError("vehicle.type", "moving_load", "rare_event.method=mixture needs wheels")
    if scenario.irregularity.amplitudes != "gaussian":
        raise ConfigError(
            "irregularity.amplitudes", scenario.irregularity.amplitudes,
            "rare_event.method=mixture needs gaussian: with fixed amplitudes u sets phases, "
            "and no design point is linear in it (use rare_event.method=subset)",
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class Result:
    """A mixture run: ``samples`` (a table per sample: component, ``y``, log weight,
    ``u``, metrics) and ``fit`` (the family: per wheel its fit residual, linear
    ``beta`` and scale; components, passages spent)."""

    settings: Settings
    confidence: float
    samples: pd.DataFrame
    fit: dict

    @property
    def evaluations(self) -> int:
        return int(self.fit["passages"]) + len(self.samples)

    @property
    def answer(self) -> Answer:
        """The estimate; "at least 0.5" where half the fit's plain passages (random
        profiles, :data:`FIT`) fail, the threshold on the wrong side of the median: their
        fraction with its Wilson interval, as subset simulation's level 0 says it (a fit
        stored before it kept them gives the estimate alone)."""
        s = self.settings
        plain = self.fit.get("plain_y")
        if plain is not None and np.mean(plain > s.t) >= 0.5:
            k, n = int(np.count_nonzero(plain > s.t)), len(plain)
            lo, hi = wilson_interval(k, n, self.confidence)
            cov = float(np.sqrt((n - k) / (k * n)))
            return Answer(s.threshold, AT_LEAST_HALF, k / n, cov, lo, hi, self.evaluations)
        p, cov = mixture.estimate(self.samples["y"], self.samples["log_weight"], s.t)
        if p == 0.0:
            return Answer(s.threshold, NO_FAILURE, 0.0, np.inf, 0.0, np.nan, self.evaluations)
        lo, hi = subset.interval(p, cov, self.confidence)
        return Answer(s.threshold, ESTIMATE, p, cov, lo, hi, self.evaluations)

    def table(self) -> pd.DataFrame:
        """One row, the answer, in the columns of a subset run's ``rare_event.csv``."""
        a = self.answer
        row = (0, a.threshold, a.probability, a.cov, a.ci_low, a.ci_high, a.evaluations,
               a.state == ESTIMATE, a.state)  # fmt: skip
        return pd.DataFrame([row], columns=CSV_COLUMNS)

    def picks(self) -> dict:
        """The passages a run records: label -> (what it is, its ``u``)."""
        y, u = self.samples["y"].to_numpy(), np.stack(self.samples["u"].to_numpy())
        median = int(np.argsort(y)[len(y) // 2])
        picks = {MEDIAN: (f"sample {median}, of median {self.settings.metric} among the "
                          "samples", u[median])}  # fmt: skip
        fails = np.flatnonzero(y > self.settings.t)
        if len(fails):
            k = fails[np.argmin(np.linalg.norm(u[fails], axis=1))]
            comp = int(self.samples["component"].iloc[k])
            picks[FAILURE] = (f"the most probable failure: sample {k} (component {comp}), "
                              f"|u| = {np.linalg.norm(u[k]):.3g}", u[k])  # fmt: skip
        return picks

    def save(self, run_dir) -> None:
        table = self.table()
        atomic_write(Path(run_dir) / "rare_event.csv", lambda p: table.to_csv(p, index=False))

    @classmethod
    def load(cls, run_dir) -> Result:
        run_dir = Path(run_dir)
        settings, confidence = stored_settings(run_dir, "mixture")
        samples, fit = _stored(run_dir)
        if samples is None or fit is None:
            raise TmemError(f"{run_dir}: no sample of a mixture run")
        return cls(settings, confidence, samples, fit)

    def row(self) -> dict:
        a = self.answer
        return {"metric": self.settings.metric, "threshold": a.threshold, "answer": a.state,
                "probability": a.probability, "cov": a.cov, "ci_low": a.ci_low,
                "ci_high": a.ci_high, "evaluations": a.evaluations, "levels": 0}  # fmt: skip

    def text(self) -> str:
        a, s = self.answer, self.settings
        if a.state == NO_FAILURE:
            return (f"{s.head}: none of {len(self.samples)} samples failed; raise "
                    "rare_event.samples")  # fmt: skip
        return a.text(s, self.confidence)

    def lines(self, run_dir) -> str:
        return (f"{self.table().to_string(index=False)}\n\n{self.text()}; "
                f"{self.evaluations} evaluations\n"
                f"results in {run_dir} (rare_event.csv, report.md, recording.rrd)\n"
                f"open the recording with: rerun {Path(run_dir) / 'recording.rrd'}")  # fmt: skip


def _paths(run_dir: Path) -> tuple[Path, Path]:
    return run_dir / "mixture" / "family.npz", run_dir / "mixture" / "samples.parquet"


def _stored(run_dir: Path):
    """``(samples, fit)`` stored in ``run_dir`` (None where missing)."""
    family_path, samples_path = _paths(run_dir)
    fit = None
    if family_path.is_file():
        with np.load(family_path) as a:
            fit = {k: a[k] for k in a.files}
    samples = pd.read_parquet(samples_path) if samples_path.is_file() else None
    return samples, fit


def bins_of(scenario) -> design_points.Bins:
    """The bins of power of the scenario's record (``u``'s layout)."""
    x0, length = scenario.profile_span
    f, p = scenario.irregularity.bins(length)
    return design_points.Bins(f, np.sqrt(p), x0)


def fit_family(scenario, evaluate: Evaluator, settings: Settings, progress: bool) -> dict:
    """The family of the scenario's design points at the threshold (module docstring):
    the arrays ``family.npz`` stores."""
    from tmem.study import BatchRunner

    bins = bins_of(scenario)
    irr, seed = scenario.irregularity, evaluate.runner.seed
    u = np.vstack([np.zeros((1, bins.dimension)), irr.normals(evaluate.span[1], seed, range(FIT))])
    size = evaluate.runner.batch_size
    runner = BatchRunner(scenario, size, seed)
    forces, plain = [], []  # each passage's contact forces only, not its whole record
    with tqdm(total=len(u), unit="passage", desc="fit", disable=not progress) as bar:
        for first in range(0, len(u), size):
            labels = list(range(first, min(first + size, len(u))))
            runner.record = labels
            out = runner.run_profiles(labels, evaluate.profiles(u[labels]))
            forces += [out.records[i].contact_force for i in labels]
            plain += [settings.sign * m[settings.metric] for m in out.metrics]
            if first == 0:
                t, static = out.records[0].t, out.records[0].static_contact_force
            bar.update(len(labels))
    model = scenario.model
    # Every passage's wheels pass the same places: one array, seen as each passage's.
    x = model.track.x_start + scenario.plan.speed * t[:, None] + model.wheel_positions[None, :]
    force = np.stack(forces[1:]) - forces[0]
    h, residual = design_points.frequency_response(
        bins, u[1:], np.broadcast_to(x, force.shape), force
    )
    # The places: every irregularity.dx of the wheels' travel over the window.
    every = max(int(round(irr.dx / (scenario.plan.speed * scenario.plan.dt))), 1)
    places = x[::every]
    smooth = ((static - forces[0]) / static)[::every]
    limit = settings.t
    linear = design_points.family(bins, h, places, static, smooth, limit)
    g = -design_points.gradients(bins, h, places) / static[None, :, None]
    beta = (limit - smooth) / np.linalg.norm(g, axis=2)
    centres = linear.mu.reshape(len(places), len(static), bins.dimension)
    nearest = np.argmin(beta, axis=0)
    trial = np.concatenate(
        [[s * centres[nearest[w], w] for s in SCALES] for w in range(len(static))]
    )
    _, table = evaluate(trial)
    y = np.stack([(static[w] - table[f"contact_force_min_{w + 1}"].to_numpy()) / static[w]
                  for w in range(len(static))], axis=1)  # fmt: skip
    y = np.stack([y[w * len(SCALES) : (w + 1) * len(SCALES), w] for w in range(len(static))], 1)
    scale = design_points.scales(SCALES, y, limit)
    return {"h": h, "residual": residual, "places": places, "static": static, "smooth": smooth,
            "beta": beta.min(axis=0), "scale": scale, "limit": np.float64(limit),
            "passages": np.int64(len(u) + len(trial)), "scale_y": y,
            "plain_y": np.array(plain[1:])}  # fmt: skip


def family_of(scenario, fit: dict) -> mixture.Family:
    """The mixture of a stored fit (``family.npz``)."""
    return design_points.family(bins_of(scenario), fit["h"], fit["places"],
                                fit["static"], fit["smooth"], float(fit["limit"]),
                                fit["scale"])  # fmt: skip


def run(scenario, run_dir, progress: bool = True, report: bool = True) -> Result:
    """Run (or resume) the mixture method of ``scenario``'s rare-event study in
    ``run_dir``."""
    run_dir = Path(run_dir)
    settings = Settings.of(scenario)
    evaluate = open_run(scenario, run_dir, settings, "mixture", check_resumable)
    family_path, samples_path = _paths(run_dir)
    done, fit = _stored(run_dir)
    if fit is None:
        fit = fit_family(scenario, evaluate, settings, progress)
        atomic_write(family_path, lambda p: np.savez(p, **fit))
    family = family_of(scenario, fit)
    tables = [] if done is None else [done]

    def keep(batch: pd.DataFrame) -> None:
        tables.append(batch)
        whole = pd.concat(tables, ignore_index=True)
        atomic_write(samples_path, lambda p: whole.to_parquet(p, index=False))

    start = 0 if done is None else len(done)
    with tqdm(total=settings.samples, initial=start, unit="passage", desc="mixture",
              disable=not progress) as bar:  # fmt: skip
        evaluate.bar = bar
        _, _, samples = mixture.run(evaluate, family, settings.t, settings.samples,
                                    seed=evaluate.runner.seed, batch=evaluate.runner.batch_size,
                                    done=done, on_batch=keep)  # fmt: skip
        evaluate.bar = None
    result = Result(settings, scenario.statistics.confidence, samples, fit)
    result.save(run_dir)
    if report:
        record_passages(run_dir, scenario, evaluate, result.picks())
        write_report(run_dir, result, scenario.outputs.description)
        write_recording(run_dir, result, *FIGURE)
    return result


def summarise(run_dir) -> str:
    """Rebuild a finished run's ``rare_event.csv``, report and recording (no engine)."""
    from tmem.scenario import Outputs

    result = Result.load(run_dir)
    result.save(run_dir)
    write_report(run_dir, result, Outputs.stored(run_dir).description)
    write_recording(run_dir, result, *FIGURE)
    return result.lines(run_dir)


def write_report(run_dir, result: Result, description) -> Path:
    """``report.md`` and ``figures/estimate.png`` (the running estimate and its interval
    against the samples) of a mixture run."""
    run_dir = Path(run_dir)
    remove_temporaries(run_dir / "figures")
    s, fit, samples = result.settings, result.fit, result.samples
    conf = f"{100 * result.confidence:g} %"
    wheels = len(fit["beta"])
    n_places = len(fit["places"])
    out = ["# tmem rare-event report", "", *description,
           f"- importance sampling with a mixture about {wheels * n_places} design points "
           f"({wheels} wheels x {n_places} places along the window, irregularity.dx apart); "
           f"{len(samples)} samples", "", f"**{result.text()}**", "",
           "## The family (mixture/family.npz)", "",
           "| wheel | fit residual | linear beta | model's scale |",
           "|---|---|---|---|"]  # fmt: skip
    for w in range(wheels):
        out.append(f"| {w + 1} | {fit['residual'][w]:.3f} | {fit['beta'][w]:.3f} | "
                   f"{fit['scale'][w]:.3f} |")  # fmt: skip
    out += ["", f"Each wheel's frequency response fitted to {FIT} passages and a smooth one "
            "(residual: rms misfit over rms force); each wheel's design points moved by the "
            "scale at which the model itself reaches the threshold. "
            f"{int(fit['passages'])} passages for the family.", ""]  # fmt: skip
    w = np.where(samples["y"] > s.t, np.exp(samples["log_weight"]), 0.0)
    n = np.arange(1, len(w) + 1)
    running = np.cumsum(w) / n
    fig, ax = plt.subplots(figsize=(7.5, 4.2), layout="constrained")
    ok = running > 0
    sd = np.sqrt(np.maximum(np.cumsum(w * w) / n - running**2, 0.0) / np.maximum(n - 1, 1))
    band = [subset.interval(p, c, result.confidence) for p, c in
            zip(running[ok], sd[ok] / np.where(ok, running, 1.0)[ok])]  # fmt: skip
    ax.fill_between(n[ok], [b[0] for b in band], [b[1] for b in band], color="C0", alpha=0.25,
                    lw=0, label=f"{conf} interval")  # fmt: skip
    ax.plot(n[ok], running[ok], color="C0", label="estimate")
    ax.set_yscale("log")
    ax.set_xlabel("samples")
    ax.set_ylabel(s.head)
    ax.legend(fontsize="small")
    save_figure(fig, run_dir / "figures" / "estimate.png")
    out += ["![estimate](figures/estimate.png)", "",
            f"The estimate after each sample, with its {conf} lognormal interval from the "
            "samples' scatter (independent samples).", "",
            "## Recorded passages (recording.rrd)", ""]  # fmt: skip
    out += [f"- record {k}: {text}" for k, (text, _) in sorted(result.picks().items())]
    path = run_dir / "report.md"
    write_text(path, "\n".join(out) + "\n")
    return path


def load(run_dir) -> Result | None:
    run_dir = Path(run_dir)
    return Result.load(run_dir) if (run_dir / "rare_event.csv").is_file() else None
