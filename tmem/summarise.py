"""``python -m tmem.summarise RUN_DIR``: rebuild summaries, reports and recordings from
the stores: of one job (a run directory) or of a whole sweep (a sweep directory).
``python -m tmem.summarise --merge OUT SHARD_DIR SHARD_DIR ...``: merge the shards of one
grid point (:mod:`tmem.shards`) into the run directory ``OUT``, or independent rare-event
runs (other seeds) into one estimate (:func:`tmem.rare_event.merge_runs`)."""

from __future__ import annotations

import sys
from pathlib import Path

from tmem.errors import TmemError
from tmem.report import console_table
from tmem.scenario import Outputs
from tmem.study import write_outputs
from tmem.sweep import job_dirs, merge_rare_events, rare_event_jobs, write_sweep

USAGE = (
    "usage: python -m tmem.summarise RUN_DIR   (a job's run directory or a sweep directory)\n"
    "       python -m tmem.summarise --merge OUT SHARD_DIR SHARD_DIR ...   (shards of one study,\n"
    "                                      or rare-event runs of other seeds)"
)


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
    if rare_event_jobs(run_dir) and not job_dirs(run_dir):
        return merge_rare_events(run_dir)
    if job_dirs(run_dir):
        table = write_sweep(run_dir, rebuild=True)
        return f"rebuilt {run_dir}/sweep.csv from {len(table)} jobs, and report.md"
    raise TmemError(f"RUN_DIR={str(run_dir)!r}: holds neither a tmem run nor a sweep of runs")


def merged(out, shards) -> str:
    """Merge ``shards`` into ``out``; returns what to print."""
    from tmem.shards import merge

    if all((Path(d) / "rare_event.csv").is_file() for d in shards):
        from tmem.rare_event import merge_runs

        table = merge_runs(out, shards)
        return (
            f"{table.to_string(index=False)}\n\nmerged {len(shards)} runs into {out}/rare_event.csv"
        )

    summary = merge(out, shards)
    table = console_table(summary, Outputs.stored(out).statistics.confidence)
    return f"{table}\n\nmerged {len(shards)} shards into {out} (summary.csv, report.md)"


def main(argv: list[str]) -> int:
    merging = len(argv) >= 3 and argv[0] == "--merge"
    if not merging and (len(argv) != 1 or argv[0].startswith("-")):
        print(USAGE, file=sys.stderr)
        return 2
    try:
        print(merged(argv[1], argv[2:]) if merging else summarise(argv[0]))
    except TmemError as err:
        print(f"tmem: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
