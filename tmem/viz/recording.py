"""Rerun recordings (``.rrd``, open with ``rerun FILE``) of a job and of a sweep.

A job's ``recording.rrd`` holds, on the ``time`` timeline (s), the time series of each
recorded realisation under ``records/<i>/`` (contact force per wheel in N, rail and wheel
displacement in m, irregularity in m); on the ``realisation`` timeline each metric's value
per realisation under ``metrics/<name>`` and its running mean with the t-interval under
``running/<name>/{mean,ci_low,ci_high}``; the summary table as a Markdown document.
A sweep's ``sweep.rrd`` holds the headline metrics' mean and interval on the
``grid_point`` timeline. All values in SI units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr

from tmem import stats
from tmem.metrics import HEADLINE
from tmem.result import SERIES
from tmem.store import atomic_write

APPLICATION = "tmem"


def _scalars(rec, path: str, timeline: str, index, values, sequence: bool) -> None:
    time = (rr.TimeColumn(timeline, sequence=np.asarray(index, dtype=np.int64)) if sequence
            else rr.TimeColumn(timeline, duration=np.asarray(index, dtype=float)))  # fmt: skip
    rec.send_columns(path, indexes=[time], columns=rr.Scalars.columns(scalars=values))


def _markdown(frame: pd.DataFrame) -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(f"{v:.6g}" if isinstance(v, float) else str(v)
                                        for v in row) + " |")  # fmt: skip
    return "\n".join(lines)


def _save(path: Path, log) -> Path:
    """Log into a fresh recording and write it to ``path`` atomically."""

    def write(tmp):
        rec = rr.RecordingStream(APPLICATION)
        rec.save(tmp)
        log(rec)
        rec.flush()
        rec.disconnect()

    atomic_write(path, write)
    return path


def write_study_recording(
    run_dir, rows, summary, records: dict, point: dict, confidence: float = 0.95
) -> Path:
    """``recording.rrd`` of one job in ``run_dir`` (running ``confidence`` intervals)."""
    metrics = [m for m in summary["metric"] if m in rows.columns]

    def log(rec):
        for r, frame in sorted(records.items()):
            for name in SERIES:
                for col in (c for c in frame.columns if c.startswith(f"{name}_")):
                    wheel = col.rsplit("_", 1)[1]
                    path = f"records/{r}/{name}/wheel_{wheel}"
                    _scalars(rec, path, "time", frame["t"], frame[col], sequence=False)
        index = rows["realisation"].to_numpy()
        for m in metrics:
            x = rows[m].to_numpy(dtype=float)
            _scalars(rec, f"metrics/{m}", "realisation", index, x, sequence=True)
            if len(x) >= 2:
                k, mean, half = stats.running_interval(x, confidence)
                for name, v in (("mean", mean), ("ci_low", mean - half), ("ci_high", mean + half)):
                    _scalars(rec, f"running/{m}/{name}", "realisation", k, v, sequence=True)
        title = "tmem study" + (f" at {point}" if point else "")
        text = f"# {title}\n\n{_markdown(summary)}"
        rec.log("summary", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)

    return _save(Path(run_dir) / "recording.rrd", log)


def write_sweep_recording(sweep_dir, table: pd.DataFrame, params: list[str]) -> Path:
    """``sweep.rrd``: each headline metric's mean and interval per grid point."""
    names = [m for m in HEADLINE if f"{m}/mean" in table.columns]

    def log(rec):
        index = np.arange(len(table))
        for m in names:
            for stat in ("mean", "ci_low", "ci_high"):
                values = table[f"{m}/{stat}"].to_numpy(dtype=float)
                _scalars(rec, f"sweep/{m}/{stat}", "grid_point", index, values, sequence=True)
        text = "# tmem sweep\n\n" + _markdown(table[["job", *params]])
        rec.log("grid", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)

    return _save(Path(sweep_dir) / "sweep.rrd", log)
