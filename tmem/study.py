"""A study: ``n_realisations`` of one scenario in batches, stored as they finish, then
summarised (SPEC 7 statistics), reported and recorded."""

from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import DictConfig
from tqdm import tqdm

from tmem import stats
from tmem.config import build
from tmem.errors import TmemError
from tmem.grid import stream_seed
from tmem.irregularity import profiles
from tmem.store import Store, metric_columns, read_config, read_point


class BatchRunner:
    """One batched engine for a scenario, reused for every batch of realisations.

    Realisation ``i`` draws its profile from ``(seed, i)``; ``seed`` defaults to the
    stream of ``cfg`` outside a sweep (see :func:`tmem.grid.stream_seed`)."""

    def __init__(self, cfg: DictConfig, batch_size: int | None = None, seed: int | None = None):
        self.cfg = cfg
        self.seed = stream_seed(cfg.seed, {}, cfg.crn) if seed is None else int(seed)
        self.model, self.plan = build(cfg)
        self.batch_size = int(batch_size or cfg.solver.batch_size)
        r = self.model.wheel_positions
        self.x0 = float(cfg.simulation.x_start) + r.min()
        self.length = r.max() - r.min() + self.plan.speed * self.plan.time(self.plan.n_steps) + 1
        self.engine = None
        # Validate the irregularity (files, band, spacing) before any work starts.
        profiles(cfg, self.length, self.seed, [0], x0=self.x0)

    def run(self, realisations):
        """Integrate up to ``batch_size`` realisations: a :class:`BatchOutput`."""
        from tmem import _batched_engine

        cfg = self.cfg
        profs = profiles(cfg, self.length, self.seed, realisations, x0=self.x0)
        if self.engine is None:
            self.engine = _batched_engine(
                cfg, self.model, self.plan, self.batch_size, list(cfg.record), profs[0]
            )
        return self.engine.run(realisations, profs)


def batches(n: int, size: int) -> list[list[int]]:
    """Realisation indices ``0 .. n-1`` in consecutive batches of ``size``."""
    return [list(range(s, min(s + size, n))) for s in range(0, n, size)]


def summarise(rows: pd.DataFrame, point: dict, cfg: DictConfig) -> pd.DataFrame:
    """One row per statistic of the job's metrics (:func:`tmem.stats.metric_table`)."""
    values = {}
    for name in metric_columns(rows, point):
        x = rows[name].to_numpy(dtype=float)
        if not np.all(np.isfinite(x)):
            bad = rows.loc[~np.isfinite(x), "realisation"].tolist()
            raise TmemError(f"metric {name} is not finite for realisations {bad[:5]}")
        values[name] = x
    s = cfg.statistics
    table = stats.metric_table(
        values,
        confidence=float(s.confidence),
        n_boot=int(s.bootstrap),
        unloading_limits=list(s.unloading_limits),
        return_periods=list(s.return_periods),
    )
    return pd.DataFrame(table)


def run_study(cfg: DictConfig, run_dir, point: dict | None = None, progress: bool = True):
    """Run (or resume) the study of ``cfg`` at grid ``point`` in ``run_dir``; returns the
    summary table. The config is validated before anything is written to ``run_dir``."""
    point = dict(point or {})
    seed = stream_seed(cfg.seed, point, cfg.crn)
    runner = BatchRunner(cfg, seed=seed)
    store = Store(run_dir, cfg, point)
    todo = [
        (k, b)
        for k, b in enumerate(batches(int(cfg.n_realisations), int(cfg.solver.batch_size)))
        if not store.has_batch(k)
    ]
    done = int(cfg.n_realisations) - sum(len(b) for _, b in todo)
    bar = tqdm(
        total=int(cfg.n_realisations),
        initial=done,
        unit="realisation",
        disable=not progress,
        desc="tmem",
    )
    with bar:
        for k, realisations in todo:
            out = runner.run(realisations)
            for r, result in out.records.items():
                store.write_record(r, result)
            rows = pd.DataFrame(out.metrics)
            rows.insert(0, "seed", seed)
            rows.insert(0, "realisation", realisations)
            for i, (key, value) in enumerate(point.items()):
                rows.insert(i, key, value)
            store.write_batch(k, rows)
            bar.update(len(realisations))
    return finish(run_dir, cfg)


def finish(run_dir, cfg: DictConfig | None = None) -> pd.DataFrame:
    """Summarise, report and record the stored rows of ``run_dir`` (its own config unless
    ``cfg`` is given); returns the summary. Rebuilds everything but the batches."""
    from tmem.report import write_study_report
    from tmem.viz.recording import write_study_recording

    cfg = read_config(run_dir) if cfg is None else cfg
    point = read_point(run_dir)
    store = Store(run_dir, cfg, point)
    rows = store.rows()
    if rows.empty:
        raise TmemError(f"{run_dir}: no finished batch to summarise")
    summary = summarise(rows, point, cfg)
    store.write_results(rows, summary)
    records = store.recorded()
    write_study_report(run_dir, rows, summary, point, cfg, records)
    write_study_recording(run_dir, rows, summary, records, point, cfg.statistics.confidence)
    return summary
