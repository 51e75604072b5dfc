"""``python -m tmem.summarise RUN_DIR``: rebuild summaries, reports and recordings from
the stores: of one job (a run directory) or of a whole sweep (a sweep directory).
``python -m tmem.summarise --merge OUT SHARD_DIR SHARD_DIR ...``: merge the shards of one
grid point (:mod:`tmem.shards`) into the run directory ``OUT``, or independent rare-event
runs (other seeds) into one estimate: :func:`tmem.studies.merge`."""

from __future__ import annotations

import sys

from tmem import studies
from tmem.errors import TmemError

USAGE = (
    "usage: python -m tmem.summarise RUN_DIR   (a job's run directory or a sweep directory)\n"
    "       python -m tmem.summarise --merge OUT SHARD_DIR SHARD_DIR ...   (shards of one study,\n"
    "                                      or rare-event runs of other seeds)"
)


def summarise(run_dir) -> str:
    """Rebuild what ``run_dir`` holds; returns what to print."""
    return studies.summarise(run_dir)


def merged(out, run_dirs) -> str:
    """Merge ``run_dirs`` into ``out``; returns what to print."""
    return studies.merge(out, run_dirs)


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
