"""``python -m tmem.summarise RUN_DIR``: rebuild summaries, reports and recordings from
the stores: of one job (a run directory) or of a whole sweep (a sweep directory)."""

from __future__ import annotations

import sys
from pathlib import Path

from tmem.errors import TmemError
from tmem.report import console_table
from tmem.scenario import Outputs
from tmem.study import write_outputs
from tmem.sweep import job_dirs, write_sweep

USAGE = "usage: python -m tmem.summarise RUN_DIR   (a job's run directory or a sweep directory)"


def summarise(run_dir) -> str:
    """Rebuild what ``run_dir`` holds; returns what to print."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise TmemError(f"RUN_DIR={str(run_dir)!r}: not a directory")
    if (run_dir / "config.yaml").exists() and (run_dir / "batches").is_dir():
        outputs = Outputs.stored(run_dir)
        summary = write_outputs(run_dir, outputs)
        table = console_table(summary, outputs.statistics.confidence)
        return f"{table}\n\nrebuilt {run_dir}/summary.csv and report.md"
    if job_dirs(run_dir):
        table = write_sweep(run_dir, rebuild=True)
        return f"rebuilt {run_dir}/sweep.csv from {len(table)} jobs, and report.md"
    raise TmemError(f"RUN_DIR={str(run_dir)!r}: holds neither a tmem run nor a sweep of runs")


def main(argv: list[str]) -> int:
    if len(argv) != 1 or argv[0].startswith("-"):
        print(USAGE, file=sys.stderr)
        return 2
    try:
        print(summarise(argv[0]))
    except TmemError as err:
        print(f"tmem: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
