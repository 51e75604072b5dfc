"""Grid points of a sweep and their random streams.

A job's grid point is the set of config overrides it was started with (the sweep's
parameters and any other command-line override), less the keys that only say how many
realisations to run, how to reduce them or which stream to draw. With common random
numbers (``crn=true``, the default) realisation ``i`` draws from ``(seed, i)`` at every grid
point; with ``crn=false`` a point draws from ``(stream_seed(seed, point), i)``, a seed
hashed from the point, so points are statistically independent.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf

#: Override keys (and key prefixes) that are not coordinates of a grid point: they say
#: how many realisations, which stream, how to reduce or how to run, not what is simulated.
NOT_GRID = ("hydra", "sweep", "n_realisations", "first_realisation", "seed", "crn", "record",
            "statistics", "solver.batch_size", "solver.lanes", "solver.threads",
            "solver.diagonals")  # fmt: skip


def _not_grid(key: str) -> bool:
    key = key.lstrip("+~").replace("/", ".")
    return any(key == k or key.startswith(f"{k}.") for k in NOT_GRID)


def grid_point(overrides: list[str], cfg: DictConfig) -> dict:
    """``{key: value}`` of the grid coordinates among a job's ``overrides``: the resolved
    value for a config value, the option name for a config group (``irregularity``)."""
    point = {}
    for o in OverridesParser.create().parse_overrides(list(overrides)):
        key = o.key_or_group
        if _not_grid(key) or o.is_delete():
            continue
        value = OmegaConf.select(cfg, key)
        if isinstance(value, DictConfig) or value is None:
            value = o.value()  # a group's option, or a mapping given whole (a law)
        if not isinstance(value, (int, float, str, bool)):
            plain = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
            value = json.dumps(plain)
        point[key] = value
    return point


def stream_seed(seed: int, point: dict, crn: bool) -> int:
    """The seed realisation streams of ``point`` are drawn under: ``seed`` with common
    random numbers, else a 64-bit seed hashed from ``(seed, point)``."""
    if crn:
        return int(seed)
    text = json.dumps({k: str(v) for k, v in sorted(point.items())})
    digest = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")
    return int(np.random.SeedSequence([int(seed), digest]).generate_state(1, np.uint64)[0])
