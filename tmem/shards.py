"""One grid point's realisations run as shards on several nodes, merged into one run.

A shard is a study with ``first_realisation`` set: it runs realisations
``first_realisation .. first_realisation + n_realisations - 1`` of the same scenario,
drawing realisation ``i`` from the same stream as a single run would (the stream depends
on the seed, the grid point and ``i`` only), so its rows are the single run's rows.
:func:`merge` checks that the shards are of one study and disjoint, copies their
batches and records into one run directory and writes its summary, report and
recording: the files of one run of all the realisations, bit for bit, but the batch
files (the shards' own) and the recording's bytes (docs/outputs.md, "Shards merged")."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from tmem.errors import TmemError
from tmem.store import (
    RESUME_FREE,
    SCENE_FILES,
    Store,
    atomic_write,
    read_config,
    read_point,
    with_later_keys,
    without,
)

#: Config keys in which the shards of one study differ.
SHARD_KEYS = (*RESUME_FREE, "n_realisations", "first_realisation", "record")


def _study(config: dict) -> dict:
    return without(with_later_keys(config), SHARD_KEYS)


def _copy(src: Path, dst: Path) -> None:
    atomic_write(dst, lambda p: shutil.copyfile(src, p))


def merge(out_dir, shard_dirs) -> pd.DataFrame:
    """Merge the run directories ``shard_dirs`` (shards of one study) into ``out_dir``;
    returns the summary. Refuses shards of different studies or grid points, shards
    that overlap, and unfinished shards, naming the directory."""
    from tmem.study import write_outputs

    shards = [Path(d) for d in shard_dirs]
    if len(shards) < 2:
        raise TmemError("--merge: give the output directory and at least two shard directories")
    for d in shards:
        if not (d / "config.yaml").is_file() or not (d / "batches").is_dir():
            raise TmemError(f"{d}: not a tmem run directory (no config.yaml and batches/)")
    configs = [read_config(d) for d in shards]
    point = read_point(shards[0])
    study = _study(configs[0])
    for d, config in zip(shards[1:], configs[1:]):
        other = _study(config)
        if other != study or read_point(d) != point:
            keys = sorted(k for k in set(study) | set(other) if study.get(k) != other.get(k))
            what = f"differs in {', '.join(keys)}" if keys else "another grid point"
            raise TmemError(f"{d}: not a shard of the study in {shards[0]} ({what})")
    parts = []
    for d, config in zip(shards, configs):
        rows = Store.open(d).rows()
        first = int(config.get("first_realisation", 0))
        n = int(config["n_realisations"])
        if len(rows) != n:
            raise TmemError(f"{d}: holds {len(rows)} of its {n} realisations; rerun its command "
                            "to finish it first")  # fmt: skip
        parts.append((first, n, d))
    parts.sort()
    for (a, na, da), (b, _, db) in zip(parts[:-1], parts[1:]):
        if b < a + na:
            raise TmemError(
                f"{db}: its realisations {b}.. overlap those of {da} ({a}..{a + na - 1})"
            )
    total = sum(n for _, n, _ in parts)
    record = sorted({int(r) for c in configs for r in c.get("record", [])})
    config = {**configs[0], "n_realisations": total, "first_realisation": parts[0][0],
              "record": record}  # fmt: skip
    store = Store.create(out_dir, config, point)
    for old in [*store.batches.glob("batch_*.parquet"), *store.records.glob("*.parquet")]:
        old.unlink()  # a previous merge of the same study: made again from the shards
    k = 0
    for _, _, d in parts:
        for batch in sorted((d / "batches").glob("batch_*.parquet")):
            _copy(batch, store.batch_path(k))
            k += 1
        for record in sorted((d / "records").glob("*_[0-9]*.parquet")):
            _copy(record, store.records / record.name)
    for name in SCENE_FILES:
        source = next((d / "records" / name for _, _, d in parts
                       if (d / "records" / name).exists()), None)  # fmt: skip
        if source is not None:
            _copy(source, store.records / name)
    return write_outputs(out_dir)
