"""Sweep aggregation: one table row per grid point, from the jobs' stores.

A sweep directory (``hydra.sweep.dir``) holds one run directory per job. At the end of a
multirun the :class:`SweepSummary` callback writes, next to the jobs::

    sweep.parquet, sweep.csv   one row per grid point: job, grid coordinates, n, and every
                               statistic of every metric as ``<metric>/<statistic>``
    report.md, figures/        headline metrics against the grid, with intervals
    sweep.rrd                  the same for the Rerun viewer

or, for a sensitivity study (a sweep over ``sensitivity.sample``, :mod:`tmem.sobol`),
``samples.csv``, ``sensitivity.csv`` (Sobol indices) and their report instead of the
grid's report and recording.

``python -m tmem.summarise SWEEP_DIR`` rebuilds all of it (and each job's summary, report
and recording) from the stores.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from tmem import sobol
from tmem.errors import TmemError
from tmem.report import varying, write_sensitivity_report, write_sweep_report
from tmem.scenario import Outputs
from tmem.store import Store, atomic_write, read_point
from tmem.viz.recording import write_sweep_recording


def job_dirs(sweep_dir) -> list[Path]:
    """The run directories of a sweep's jobs, in job order."""
    found = [
        p.parent for p in Path(sweep_dir).glob("*/config.yaml") if (p.parent / "batches").is_dir()
    ]
    return sorted(
        found, key=lambda p: (not p.name.isdigit(), int(p.name) if p.name.isdigit() else 0, p.name)
    )


def sweep_table(sweep_dir, rebuild: bool = False) -> tuple[pd.DataFrame, list[str]]:
    """``(table, grid coordinate names)`` of the jobs under ``sweep_dir``. ``rebuild``
    recomputes each job's summary from its batches first."""
    from tmem.study import write_outputs

    jobs = job_dirs(sweep_dir)
    if not jobs:
        raise TmemError(f"{sweep_dir}: no job run directories (*/config.yaml) found")
    rows, params = [], []
    for job in jobs:
        point = read_point(job)
        params += [k for k in point if k not in params]
        path = job / "summary.parquet"
        if rebuild or not path.exists():
            summary = write_outputs(job)
        else:
            summary = pd.read_parquet(path)
        row = {"job": job.name, **point}
        for rec in summary.to_dict("records"):
            row.update({f"{rec['metric']}/{k}": v for k, v in rec.items() if k != "metric"})
        row["n"] = int(summary["n"].max())
        rows.append(row)
    table = pd.DataFrame(rows)
    first = ["job", *params, "n"]
    return table[first + [c for c in table.columns if c not in first]], params


def write_sweep(sweep_dir, rebuild: bool = False) -> pd.DataFrame:
    """Write the sweep table, report and recording in ``sweep_dir``; returns the table."""
    sweep_dir = Path(sweep_dir)
    table, params = sweep_table(sweep_dir, rebuild)
    for name, write in (("sweep.parquet", lambda p: table.to_parquet(p, index=False)),
                        ("sweep.csv", lambda p: table.to_csv(p, index=False))):  # fmt: skip
        atomic_write(sweep_dir / name, write)
    jobs = job_dirs(sweep_dir)
    outputs = Outputs.stored(jobs[0])
    confidence = outputs.statistics.confidence
    if outputs.design is not None:
        write_sensitivity(sweep_dir, table, outputs.design, confidence)
        return table
    write_sweep_report(sweep_dir, table, params)
    rows = {job.name: Store.open(job).rows() for job in jobs}
    write_sweep_recording(sweep_dir, table, params, varying(table, params), rows, confidence)
    return table


def write_sensitivity(sweep_dir: Path, table: pd.DataFrame, design, confidence: float) -> None:
    """``samples.csv`` (each sample's parameters and outputs), ``sensitivity.csv`` (the
    Sobol indices) and the sensitivity report of a sweep over a design's samples."""
    per_sample = sobol.outputs(table, design, confidence)
    values = pd.DataFrame(design.samples()[per_sample["sample"]], columns=list(design.keys))
    samples = pd.concat([per_sample[["sample"]], values, per_sample.drop(columns="sample")], axis=1)
    idx = sobol.indices(per_sample, design, confidence)
    for name, frame in (("samples.csv", samples), ("sensitivity.csv", idx)):
        atomic_write(sweep_dir / name, lambda p, f=frame: f.to_csv(p, index=False))
    write_sensitivity_report(sweep_dir, design, per_sample, idx, confidence)


def rare_event_jobs(sweep_dir) -> list[Path]:
    """The finished rare-event runs of a sweep's jobs, in job order."""
    found = [p.parent for p in Path(sweep_dir).glob("*/rare_event.csv")]
    return sorted(
        found, key=lambda p: (not p.name.isdigit(), int(p.name) if p.name.isdigit() else 0, p.name)
    )


def merge_rare_events(sweep_dir) -> str:
    """Merge a sweep's rare-event jobs (other seeds) into ``sweep_dir/rare_event.csv``;
    returns what to print."""
    from tmem.rare_event import merge_runs

    jobs = rare_event_jobs(sweep_dir)
    table = merge_runs(sweep_dir, jobs)
    last = table.iloc[-1]
    return (
        f"tmem: {len(jobs)} rare-event runs merged: P = {last['probability']:.5g}, CoV "
        f"{last['cov']:.3f}, interval [{last['ci_low']:.5g}, {last['ci_high']:.5g}] in "
        f"{sweep_dir}/rare_event.csv"
    )


class SweepSummary(Callback):
    """Hydra callback: aggregate the jobs when a multirun ends (merge them, for
    rare-event runs of other seeds)."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        sweep_dir = config.hydra.sweep.dir
        if rare_event_jobs(sweep_dir) and not job_dirs(sweep_dir):
            try:
                print(merge_rare_events(sweep_dir))
            except TmemError as err:
                print(f"tmem: the rare-event runs were not merged: {err}")
            return
        table = write_sweep(sweep_dir)
        print(f"tmem: sweep of {len(table)} grid points summarised in {sweep_dir}/sweep.csv")
        if (Path(sweep_dir) / "sensitivity.csv").exists():
            print(f"Sobol indices in {sweep_dir}/sensitivity.csv; read {sweep_dir}/report.md")
        else:
            print(f"open the recording with: rerun {Path(sweep_dir) / 'sweep.rrd'}")
