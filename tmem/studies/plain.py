"""A plain study: ``n_realisations`` realisations of one scenario in batches, stored as
they finish (a rerun resumes), then summarised (SPEC 7 statistics with intervals),
reported and recorded (:mod:`tmem.study`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from tmem.errors import ConfigError
from tmem.report import console_table
from tmem.scenario import Outputs, Scenario, Statistics
from tmem.store import Store
from tmem.studies import sweep
from tmem.study import prepare, run_study, write_outputs

#: A plain study has no config section of its own.
SECTION = None
#: What a run stores as it goes (the interrupted run's message names them).
UNIT = "batches"


@dataclass(frozen=True)
class Summary:
    """A study's summary: one row per metric with its statistics (``summary.parquet``),
    the number of realisations, the study's statistics settings (the confidence of the
    intervals, the bootstrap's resamples) and the run directory that holds the rows
    (:meth:`rows`)."""

    table: pd.DataFrame
    n: int
    statistics: Statistics
    run_dir: Path

    @classmethod
    def of(cls, table: pd.DataFrame, statistics: Statistics, run_dir) -> Summary:
        return cls(table, int(table["n"].max()), statistics, Path(run_dir))

    @classmethod
    def load(cls, run_dir) -> Summary:
        """The summary stored in ``run_dir``."""
        table = pd.read_parquet(Path(run_dir) / "summary.parquet")
        return cls.of(table, Outputs.stored(run_dir).statistics, run_dir)

    @property
    def confidence(self) -> float:
        return self.statistics.confidence

    def rows(self) -> pd.DataFrame:
        """One row per realisation (its identifiers and metrics)."""
        return Store.open(self.run_dir).rows()

    def row(self) -> dict:
        """Every statistic of every metric, as ``<metric>/<statistic>``: a point's
        columns in a campaign's or a sweep's table."""
        return sweep.summary_row(self.table)

    def console(self) -> str:
        """The headline metrics with their units and intervals, as the console shows
        them."""
        return console_table(self.table, self.confidence)

    def lines(self, run_dir) -> str:
        """What a finished study prints."""
        return (f"{self.console()}\n\n{self.n} realisations; results in {run_dir} "
                f"(report.md, recording.rrd)\nopen the recording with: rerun "
                f"{Path(run_dir) / 'recording.rrd'}")  # fmt: skip


def scenario(cfg) -> Scenario:
    """The scenario of a composed config (the gate)."""
    return Scenario.from_config(cfg)


def refuse_uncertain(scenario, study: str) -> None:
    """Refuse uncertain inputs in ``study``, which does not draw them yet (a plain study
    and a sweep of plain studies do)."""
    if scenario.uncertain:
        keys = [u.key for u in scenario.uncertain]
        raise ConfigError("uncertain", keys, f"{study} does not draw uncertain inputs yet")


def check(scenario, run_dir, point: dict | None = None) -> None:
    """Everything a study checks before it writes: its size, the run directory."""
    prepare(scenario, run_dir, point)


def run(
    scenario, run_dir, point: dict | None = None, progress: bool = True, report: bool = True
) -> Summary:
    """Run (or resume) the study of ``scenario`` at grid ``point`` in ``run_dir`` (with
    ``report``, its report and recording too)."""
    table = run_study(scenario, run_dir, point, progress, report)
    return Summary.of(table, scenario.statistics, run_dir)


def load(run_dir) -> Summary | None:
    """The summary of the study stored in ``run_dir``, or None before it has one."""
    return Summary.load(run_dir) if (Path(run_dir) / "summary.parquet").is_file() else None


def finished(run_dir, scenario) -> Summary | None:
    """The summary of a study that finished all of ``scenario``'s realisations in
    ``run_dir`` (its config checked by the caller), or None."""
    summary = load(run_dir)
    return summary if summary is not None and summary.n == scenario.n_realisations else None


def row(summary: Summary) -> dict:
    return summary.row()


def summarise(run_dir) -> str:
    """Rebuild a study's summary, report and recording from its batches."""
    outputs = Outputs.stored(run_dir)
    summary = Summary.of(write_outputs(run_dir, outputs), outputs.statistics, run_dir)
    return f"{summary.console()}\n\nrebuilt {run_dir}/summary.csv and report.md"


def merge(out, run_dirs) -> str:
    """Merge the shards of one study (:mod:`tmem.shards`) into the run directory ``out``."""
    from tmem.shards import merge as merge_shards

    table = merge_shards(out, run_dirs)
    summary = Summary.of(table, Outputs.stored(out).statistics, out)
    return (f"{summary.console()}\n\nmerged {len(run_dirs)} shards into {out} "
            "(summary.csv, report.md)")  # fmt: skip


gather = sweep.gather
