"""Results on disk: one parquet file per batch of realisations, written atomically.

Layout of a run directory::

    config.yaml              the resolved config of the run (a resume must match it)
    point.yaml               the job's grid point ({} outside a sweep)
    batches/batch_00000.parquet  one row per realisation: grid point, realisation, seed,
                             metrics
    records/realisation_00000.parquet  time series of each realisation in ``record``
    records/frames_00000.parquet  its layer profiles: one row per frame and node (t, r,
                             rail, slab, base; s, m)
    records/irregularity_00000.parquet  its irregularity samples (x, z; m)
    records/scene.yaml, pads.parquet, spectrum.parquet  what a recording draws around the
                             records: speed, wheels, pads at the frame times, the spectrum
    realisations.parquet     all rows, sorted by realisation (after the run)
    summary.parquet, .csv    one row per statistic (after the run)

Every file appears only complete (written to a temporary name, then renamed) and a
batch's records are written before the batch, so a run killed at any moment loses at
most the batch in flight, and a rerun with the same directory skips the batches already
there (and removes the temporary files of the killed run).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from tmem.errors import TmemError, TmemWarning
from tmem.result import CARBODY, LAYERS, SERIES

#: Keys that may differ between a run and its resume (they do not change the rows; a
#: dotted key is nested): the thread count and the diagonals give the same bits
#: (tests/test_batched.py).
RESUME_FREE = ("hydra", "statistics", "frames", "solver.threads", "solver.diagonals")
#: Keys added to the config after runs were stored, with the value those runs had.
#: A dotted key names a nested one (added where its parent is stored).
LATER_KEYS = {
    "first_realisation": 0,
    "sensitivity": None,
    "sensitivity.outputs": [
        "rail_displacement_max",
        "contact_force_max",
        "wheel_load_reduction_rate",
    ],  # fmt: skip
    "sensitivity.irregularity": False,
    "rare_event": None,
    "irregularity.amplitudes": "fixed",
    "track.mortar.width": 1.275,
    "track.subgrade.width": 1.625,
    "track.mesh.margin": 20.0625,
    "vehicle.cars": 1,
    "vehicle.car_length": 24.175,
    "vehicle.coupler_k": 0.0,
    "vehicle.coupler_c": 0.0,
    "uncertain": {},
}
#: Later keys of one kind of a config group only (``head: (key, value)``).
LATER_KEYS_OF = {"vehicle": ("type", "half_car")}
#: What a recording draws around the records, written once per run under ``records/``.
SCENE_FILES = ("scene.yaml", "pads.parquet", "spectrum.parquet")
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


def remove_temporaries(folder) -> None:
    """Remove the temporaries :func:`atomic_write` left in ``folder`` when killed."""
    for stale in Path(folder).glob(".*.tmp-*"):
        stale.unlink()


class Store:
    """The results of one study in ``run_dir``, at grid ``point``: made for a run with
    :meth:`create`, opened to rebuild the outputs with :meth:`open`."""

    def __init__(self, run_dir, point: dict | None = None):
        self.dir = Path(run_dir)
        self.batches = self.dir / "batches"
        self.records = self.dir / "records"
        self.point = dict(point or {})

    @classmethod
    def create(cls, run_dir, config: dict, point: dict | None = None) -> Store:
        """The store of a run of ``config`` (plain data): refuses (before writing
        anything) a directory that holds results of another config; then makes the
        folders, removes a killed run's temporaries and writes ``config.yaml`` and
        ``point.yaml``."""
        store = cls(run_dir, point)
        check_compatible(store.dir, config)
        for folder in (store.batches, store.records):
            folder.mkdir(parents=True, exist_ok=True)
        for folder in (store.dir, store.batches, store.records):
            remove_temporaries(folder)
        write_config(store.dir, config)
        point_text = _yaml(store.point)
        atomic_write(store.dir / "point.yaml", lambda p: p.write_text(point_text))
        return store

    @classmethod
    def open(cls, run_dir) -> Store:
        """The existing store of ``run_dir``, read only (its point from ``point.yaml``)."""
        return cls(run_dir, read_point(run_dir))

    def batch_path(self, index: int) -> Path:
        return self.batches / f"batch_{index:05d}.parquet"

    def record_path(self, realisation: int) -> Path:
        return self.records / f"realisation_{realisation:05d}.parquet"

    def frames_path(self, realisation: int) -> Path:
        return self.records / f"frames_{realisation:05d}.parquet"

    def finished(self, plan, columns: list[str], record) -> set[int]:
        """Indices of the complete batches of ``plan`` (:class:`BatchPlan`): readable,
        with the expected realisations and ``columns``, and the records of the
        realisations of ``record`` they hold. A damaged batch is named in one warning
        and removed, so that it is computed again."""
        record = set(int(r) for r in record)
        done = set()
        for path in sorted(self.batches.glob("batch_*.parquet")):
            k = int(path.stem.split("_")[1])
            problem = self._problem(path, plan, k, columns, record)
            if problem is None:
                done.add(k)
                continue
            warnings.warn(
                f"{path}: {problem}; computing this batch again", TmemWarning, stacklevel=2
            )
            path.unlink()
        return done

    def _problem(self, path: Path, plan, k: int, columns, record) -> str | None:
        if not 0 <= k < plan.n_batches:
            return f"not a batch of this study ({plan.n_batches} batches)"
        try:
            rows = pd.read_parquet(path)
        except Exception as err:  # any failure to read (truncated, not parquet...) is damage
            return f"damaged, unreadable ({type(err).__name__})"
        if list(rows.columns) != columns:
            return "damaged, its columns are not this study's"
        expected = plan.batch(k)
        if rows["realisation"].tolist() != expected:
            return f"damaged, it should hold realisations {expected[0]}..{expected[-1]}"
        for r in record.intersection(expected):
            try:
                pd.read_parquet(self.record_path(r), columns=["t"])
            except Exception:  # missing or unreadable: the batch is recomputed with it
                return f"the record of realisation {r} is missing or damaged"
        return None

    def write_batch(self, index: int, rows: pd.DataFrame) -> None:
        atomic_write(self.batch_path(index), lambda p: rows.to_parquet(p, index=False))

    def discard(self) -> None:
        """Remove what this store wrote, when it holds no batch (a run that failed before
        its first batch leaves the directory as it found it)."""
        if any(self.batches.glob("batch_*.parquet")):
            return
        for name in ("config.yaml", "point.yaml"):
            (self.dir / name).unlink(missing_ok=True)
        for name in SCENE_FILES:
            (self.records / name).unlink(missing_ok=True)
        for folder in (self.batches, self.records):
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()

    def write_scene(self, scene: dict, pads: pd.DataFrame, spectrum: pd.DataFrame) -> None:
        """What a recording draws around the records: ``scene`` (plain data, SI), the
        pads' moving-frame positions at the frame times (columns ``t, r``) and the
        configured spectrum (columns ``f, S``; empty without one)."""
        yaml_name, pads_name, spectrum_name = SCENE_FILES
        for name, frame in ((pads_name, pads), (spectrum_name, spectrum)):
            atomic_write(self.records / name, lambda p, f=frame: f.to_parquet(p, index=False))
        atomic_write(self.records / yaml_name, lambda p: Path(p).write_text(_yaml(scene)))

    def scene(self) -> tuple[dict, pd.DataFrame, pd.DataFrame] | None:
        """``(scene, pads, spectrum)`` as written by :meth:`write_scene`, or None."""
        yaml_name, pads_name, spectrum_name = (self.records / n for n in SCENE_FILES)
        if not yaml_name.exists():
            return None
        return _load_yaml(yaml_name), _read(pads_name), _read(spectrum_name)

    def write_record(self, realisation: int, result, irregularity=None) -> None:
        """Time series and layer profiles of one recorded realisation (a
        :class:`~tmem.result.Result`) and its ``irregularity = (x, z, under)`` (None:
        smooth rail): the profile's samples ``z`` (m) at ground ``x`` (m) and ``under``
        (m, ``[n_frames, n_nodes]``), the ramped irregularity under each node on the frame
        steps (NaN beyond the profile). The record last, so that a record on disk has
        the rest."""
        n_f, n_nodes = len(result.frame_t), len(result.nodes)
        layers = {name: result.frames[:, i].reshape(-1) for i, name in enumerate(LAYERS)}
        if irregularity is not None:
            x, z, under = irregularity
            samples = pd.DataFrame({"x": x, "z": z})
            atomic_write(self.records / f"irregularity_{realisation:05d}.parquet",
                         lambda p: samples.to_parquet(p, index=False))  # fmt: skip
            layers["irregularity"] = np.asarray(under).reshape(-1)
        profiles = pd.DataFrame(
            {"t": np.repeat(result.frame_t, n_nodes), "r": np.tile(result.nodes, n_f), **layers}
        )
        atomic_write(self.frames_path(realisation), lambda p: profiles.to_parquet(p, index=False))
        columns = {"t": result.t}
        for name in SERIES:
            values = np.asarray(getattr(result, name))
            for j in range(values.shape[1] if values.ndim == 2 else 0):
                columns[f"{name}_{j + 1}"] = values[:, j]
        for name in CARBODY:  # one car: no suffix (as before trains)
            values = np.asarray(getattr(result, name)).reshape(len(result.t), -1)
            n_cars = values.shape[1]
            columns.update({name if n_cars == 1 else f"{name}_{k + 1}": values[:, k]
                            for k in range(n_cars)})  # fmt: skip
        frame = pd.DataFrame(columns)
        atomic_write(self.record_path(realisation), lambda p: frame.to_parquet(p, index=False))

    def recorded(self) -> dict[int, pd.DataFrame]:
        """The stored time series, by realisation."""
        return {int(f.stem.split("_")[1]): _read(f)
                for f in sorted(self.records.glob("realisation_*.parquet"))}  # fmt: skip

    def recorded_extra(self, kind: str) -> dict[int, pd.DataFrame]:
        """The stored ``"frames"`` (layer profiles, columns ``t, r, rail, slab, base``) or
        ``"irregularity"`` (``x, z``) of each record that has them, by realisation."""
        return {int(f.stem.split("_")[1]): _read(f)
                for f in sorted(self.records.glob(f"{kind}_*.parquet"))}  # fmt: skip

    def rows(self) -> pd.DataFrame:
        files = sorted(self.batches.glob("batch_*.parquet"))
        if not files:
            return pd.DataFrame()
        df = pd.concat([_read(f) for f in files], ignore_index=True)
        return df.sort_values("realisation", ignore_index=True)

    def write_results(self, rows: pd.DataFrame, summary: pd.DataFrame) -> None:
        atomic_write(self.dir / "realisations.parquet", lambda p: rows.to_parquet(p, index=False))
        atomic_write(self.dir / "summary.parquet", lambda p: summary.to_parquet(p, index=False))
        atomic_write(self.dir / "summary.csv", lambda p: summary.to_csv(p, index=False))


def _read(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path)
    except Exception as err:  # any failure to read is a damaged file
        raise TmemError(
            f"{path}: damaged ({type(err).__name__}); rerun the study with the same "
            "directory to compute it again"
        ) from None


def check_compatible(
    run_dir: Path, config: dict, results: str = "batches/batch_*.parquet", free=RESUME_FREE
) -> None:
    """Refuse ``run_dir`` if it holds ``results`` (a glob) of a config other than
    ``config`` (plain data; up to the ``free`` keys a resume may change)."""
    run_dir = Path(run_dir)
    if (run_dir / "config.yaml").exists() and any(run_dir.glob(results)):
        stored = _load_yaml(run_dir / "config.yaml")
        if not isinstance(stored, dict) or without(with_later_keys(stored), free) != (
            without(config, free)
        ):
            raise TmemError(
                f"{run_dir}: holds results of a different config; "
                "choose another run directory (hydra.run.dir=...) to start afresh"
            )


def existing_ancestor(path) -> Path:
    """``path`` (absolute) or its nearest ancestor that exists."""
    existing = Path(path).absolute()
    while not existing.exists():
        existing = existing.parent
    return existing


def check_writable(path, key: str) -> None:
    """Refuse a run directory that is a file, lies under a file, or cannot be written."""
    path = Path(path).absolute()
    existing = existing_ancestor(path)
    if not existing.is_dir():
        raise TmemError(f"{key}={str(path)!r}: {existing} is a file, not a directory")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as err:
        raise TmemError(
            f"{key}={str(path)!r}: cannot write in {existing} ({err.strerror})"
        ) from None


def read_point(run_dir) -> dict:
    """The grid point stored in ``run_dir`` (``{}`` if none), as plain data."""
    path = Path(run_dir) / "point.yaml"
    if not path.exists():
        return {}
    point = _load_yaml(path)
    if not isinstance(point, dict):
        raise TmemError(f"{path}: not a grid point (a mapping of keys)")
    return point


def _load_yaml(path: Path):
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise TmemError(f"{path}: not readable YAML ({type(err).__name__})") from None


def metric_columns(rows: pd.DataFrame, point: dict) -> list[str]:
    """The metric columns of a job's rows: neither identifiers nor grid coordinates nor
    the realisations' own inputs (:func:`input_columns`)."""
    inputs = input_columns(rows, point)
    return [c for c in rows.columns if c not in (*ID_COLUMNS, *point, *inputs)]


def input_columns(rows: pd.DataFrame, point: dict) -> list[str]:
    """The columns of a job's rows that hold each realisation's own input values (of its
    uncertain keys): named by a dotted config key (``track.subgrade.k``; no metric's name
    has a dot) that is no grid coordinate."""
    return [c for c in rows.columns if "." in c and c not in point]


def read_config(run_dir) -> dict:
    """The config a run directory was made with, as plain data. Loaded literally: an
    interpolation (``${oc.env:...}``) found in it stays text and is never resolved
    (stored configs are written resolved, so none is expected)."""
    path = Path(run_dir) / "config.yaml"
    plain = _load_yaml(path)
    if not isinstance(plain, dict):
        raise TmemError(f"{path}: not a config (a mapping of keys)")
    return _literal(plain)


def _literal(node):
    """``node`` with every ``${`` escaped, so OmegaConf reads it as text."""
    if isinstance(node, dict):
        return {k: _literal(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_literal(v) for v in node]
    return node.replace("${", "\\${") if isinstance(node, str) else node


def write_config(run_dir, config: dict) -> None:
    """``run_dir/config.yaml``: the resolved ``config`` (plain data) less Hydra's keys."""
    text = _yaml(without(config, ("hydra",)))
    atomic_write(Path(run_dir) / "config.yaml", lambda p: p.write_text(text))


def with_later_keys(config: dict) -> dict:
    """A stored ``config`` with the keys added since (:data:`LATER_KEYS`) at the values its
    run had, where it lacks them."""
    out = dict(config)
    for key, value in LATER_KEYS.items():
        out = _with_key(out, key, value)
    return out


def _with_key(config: dict, key: str, value) -> dict:
    """``config`` with the dotted ``key`` set to ``value`` where it is missing and its
    parent exists (and is of the kind :data:`LATER_KEYS_OF` names)."""
    head, _, rest = key.partition(".")
    if not rest:
        return {head: value, **config}
    inner = config.get(head)
    kind = LATER_KEYS_OF.get(head)
    if not isinstance(inner, dict) or (kind and inner.get(kind[0]) != kind[1]):
        return config
    return {**config, head: _with_key(inner, rest, value)}


def without(config: dict, keys) -> dict:
    """``config`` (plain data) less ``keys``; a dotted key names a nested one."""
    out = dict(config)
    for key in keys:
        head, _, rest = key.partition(".")
        if not rest:
            out.pop(head, None)
        elif isinstance(out.get(head), dict):
            out[head] = without(out[head], [rest])
    return out


def _yaml(data: dict) -> str:
    return yaml.safe_dump(data, sort_keys=False)
