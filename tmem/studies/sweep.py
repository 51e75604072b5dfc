"""A sweep: a Hydra multirun of plain studies, one job per grid point, and the table of
its points. A sweep directory (``hydra.sweep.dir``) holds one run directory per job; at
the end of the multirun (:class:`tmem.sweep.SweepSummary`) it gets, next to the jobs::

    sweep.parquet, sweep.csv   one row per grid point: job, grid coordinates, n, and every
                               statistic of every metric as ``<metric>/<statistic>``
    report.md, figures/        headline metrics against the grid, with intervals
    sweep.rrd                  the same for the Rerun viewer

``python -m tmem.summarise SWEEP_DIR`` rebuilds all of it (and each job's summary, report
and recording) from the stores.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from tmem.errors import TmemError
from tmem.report import varying, write_sweep_report
from tmem.scenario import Outputs
from tmem.store import Store, atomic_write, read_point
from tmem.viz.recording import write_sweep_recording


def jobs(sweep_dir, holding: str) -> list[Path]:
    """The run directories under ``sweep_dir`` that hold ``holding`` (a file or folder
    name), in job order (Hydra's job numbers, then other names)."""
    found = [p.parent for p in Path(sweep_dir).glob(f"*/{holding}")]
    return sorted(
        found, key=lambda p: (not p.name.isdigit(), int(p.name) if p.name.isdigit() else 0, p.name)
    )


def job_dirs(sweep_dir) -> list[Path]:
    """The run directories of a sweep's study jobs (their batches stored), in job order."""
    return [p for p in jobs(sweep_dir, "batches") if (p / "config.yaml").is_file()]


def summary_row(summary: pd.DataFrame) -> dict:
    """Every statistic of every metric of a summary (one row per metric), as
    ``<metric>/<statistic>``: a job's columns in a sweep's or a campaign's table."""
    out = {}
    for rec in summary.to_dict("records"):
        out.update({f"{rec['metric']}/{k}": v for k, v in rec.items() if k != "metric"})
    return out


def sweep_table(
    sweep_dir, rebuild: bool = False, report: bool = True
) -> tuple[pd.DataFrame, list[str]]:
    """``(table, grid coordinate names)`` of the jobs under ``sweep_dir``. ``rebuild``
    recomputes each job's summary from its batches first (and its report, with
    ``report``)."""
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
            summary = write_outputs(job, report=report)
        else:
            summary = pd.read_parquet(path)
        row = {"job": job.name, **point, **summary_row(summary)}
        row["n"] = int(summary["n"].max())
        rows.append(row)
    table = pd.DataFrame(rows)
    first = ["job", *params, "n"]
    return table[first + [c for c in table.columns if c not in first]], params


def write_table(
    sweep_dir, rebuild: bool = False, report: bool = True
) -> tuple[pd.DataFrame, list[str]]:
    """Write the sweep table (``sweep.parquet``, ``sweep.csv``) of the jobs under
    ``sweep_dir`` (:func:`sweep_table`); returns it with its grid coordinates' names."""
    sweep_dir = Path(sweep_dir)
    table, params = sweep_table(sweep_dir, rebuild, report)
    for name, write in (("sweep.parquet", lambda p: table.to_parquet(p, index=False)),
                        ("sweep.csv", lambda p: table.to_csv(p, index=False))):  # fmt: skip
        atomic_write(sweep_dir / name, write)
    return table, params


def write_sweep(sweep_dir, rebuild: bool = False) -> pd.DataFrame:
    """Write the sweep table, report and recording in ``sweep_dir``; returns the table."""
    sweep_dir = Path(sweep_dir)
    table, params = write_table(sweep_dir, rebuild)
    jobs = job_dirs(sweep_dir)
    confidence = Outputs.stored(jobs[0]).statistics.confidence
    write_sweep_report(sweep_dir, table, params)
    rows = {job.name: Store.open(job).rows() for job in jobs}
    write_sweep_recording(sweep_dir, table, params, varying(table, params), rows, confidence)
    return table


def gather(sweep_dir, rebuild: bool = False) -> str:
    """The end of a multirun of plain studies: the sweep's table, report and recording;
    returns what to print. ``rebuild``: each job's summary from its batches first."""
    table = write_sweep(sweep_dir, rebuild)
    return (f"tmem: sweep of {len(table)} grid points summarised in {sweep_dir}/sweep.csv\n"
            f"open the recording with: rerun {Path(sweep_dir) / 'sweep.rrd'}")  # fmt: skip
