"""Results on disk: one parquet file per batch of realisations, written atomically.

Layout of a run directory::

    config.yaml              the resolved config of the run (a resume must match it)
    point.yaml               the job's grid point ({} outside a sweep)
    batches/batch_00000.parquet  one row per realisation: grid point, realisation, seed,
                             metrics
    records/realisation_00000.parquet  time series of each realisation in ``record``
    realisations.parquet     all rows, sorted by realisation (after the run)
    summary.parquet, .csv    one row per statistic (after the run)

Every file appears only complete (written to a temporary name, then renamed) and a
batch's records are written before the batch, so a run killed at any moment loses at
most the batch in flight, and a rerun with the same directory skips the batches already
there (and removes the temporary files of the killed run).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from tmem.errors import TmemError

#: Keys that may differ between a run and its resume (they do not change the rows).
RESUME_FREE = ("hydra", "statistics")
#: Columns of a row that are not metrics (besides the grid point's keys).
ID_COLUMNS = ("realisation", "seed")


def atomic_write(path, write) -> None:
    """``write(tmp)`` to a hidden temporary beside ``path`` (same suffix, so writers that
    go by it still work), then rename it to ``path``: readers see the old file or the
    whole new one, never a part."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    write(tmp)
    os.replace(tmp, path)


class Store:
    """The results of one study in ``run_dir``."""

    def __init__(self, run_dir, cfg: DictConfig, point: dict | None = None):
        self.dir = Path(run_dir)
        self.batches = self.dir / "batches"
        self.records = self.dir / "records"
        self.point = dict(point or {})
        for folder in (self.batches, self.records):
            folder.mkdir(parents=True, exist_ok=True)
        for folder in (self.dir, self.batches, self.records, self.dir / "figures"):
            for stale in folder.glob(".*.tmp-*"):  # a killed run's temporaries
                stale.unlink()
        cfg_path = self.dir / "config.yaml"
        if cfg_path.exists() and any(self.batches.glob("batch_*.parquet")):
            if _comparable(OmegaConf.load(cfg_path)) != _comparable(cfg):
                raise TmemError(
                    f"{self.dir}: holds results of a different config; "
                    "choose another run directory (hydra.run.dir=...) to start afresh"
                )
        text = OmegaConf.to_yaml(_without(cfg, ("hydra",)))
        atomic_write(cfg_path, lambda p: p.write_text(text))
        point_text = OmegaConf.to_yaml(OmegaConf.create(self.point))
        atomic_write(self.dir / "point.yaml", lambda p: p.write_text(point_text))

    def batch_path(self, index: int) -> Path:
        return self.batches / f"batch_{index:05d}.parquet"

    def has_batch(self, index: int) -> bool:
        return self.batch_path(index).exists()

    def write_batch(self, index: int, rows: pd.DataFrame) -> None:
        atomic_write(self.batch_path(index), lambda p: rows.to_parquet(p, index=False))

    def write_record(self, realisation: int, result) -> None:
        """Time series of one recorded realisation (a :class:`~tmem.result.Result`)."""
        columns = {"t": result.t}
        for name in ("contact_force", "rail_under_wheel", "wheel_displacement", "irregularity"):
            values = np.asarray(getattr(result, name))
            for j in range(values.shape[1] if values.ndim == 2 else 0):
                columns[f"{name}_{j + 1}"] = values[:, j]
        frame = pd.DataFrame(columns)
        path = self.records / f"realisation_{realisation:05d}.parquet"
        atomic_write(path, lambda p: frame.to_parquet(p, index=False))

    def recorded(self) -> dict[int, pd.DataFrame]:
        """The stored time series, by realisation."""
        return {int(f.stem.split("_")[1]): pd.read_parquet(f)
                for f in sorted(self.records.glob("realisation_*.parquet"))}  # fmt: skip

    def rows(self) -> pd.DataFrame:
        files = sorted(self.batches.glob("batch_*.parquet"))
        if not files:
            return pd.DataFrame()
        df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
        return df.sort_values("realisation", ignore_index=True)

    def write_results(self, rows: pd.DataFrame, summary: pd.DataFrame) -> None:
        atomic_write(self.dir / "realisations.parquet", lambda p: rows.to_parquet(p, index=False))
        atomic_write(self.dir / "summary.parquet", lambda p: summary.to_parquet(p, index=False))
        atomic_write(self.dir / "summary.csv", lambda p: summary.to_csv(p, index=False))


def read_point(run_dir) -> dict:
    """The grid point stored in ``run_dir`` (``{}`` if none)."""
    path = Path(run_dir) / "point.yaml"
    return dict(OmegaConf.to_container(OmegaConf.load(path))) if path.exists() else {}


def metric_columns(rows: pd.DataFrame, point: dict) -> list[str]:
    """The metric columns of a job's rows: neither identifiers nor grid coordinates."""
    return [c for c in rows.columns if c not in ID_COLUMNS and c not in point]


def read_config(run_dir) -> DictConfig:
    """The config a run directory was made with."""
    return OmegaConf.load(Path(run_dir) / "config.yaml")


def _comparable(cfg: DictConfig) -> DictConfig:
    """The config without the keys a resume may change."""
    return _without(cfg, RESUME_FREE)


def _without(cfg: DictConfig, keys) -> DictConfig:
    plain = OmegaConf.to_container(cfg, resolve=True)
    for key in keys:
        plain.pop(key, None)
    return OmegaConf.create(plain)
