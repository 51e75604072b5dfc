"""The schema of ``conf/``: typed dataclasses registered with Hydra's ConfigStore, so an
unknown key or a value of the wrong type is refused at composition. Types only: every
default value lives in the YAML files (``None`` marks an optional key that a choice does
not need). Ranges are checked by :mod:`tmem.scenario`.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from tmem.errors import ConfigError, TmemError


@dataclass
class LayerConfig:
    """A beam layer: give ``area`` and ``inertia``, or a trapezoid (``width_top``,
    ``width_bottom``, ``height``; equal widths for a rectangle). ``I`` is about the
    section's own centroid."""

    rho: float = MISSING
    E: float = MISSING
    nu: float = MISSING
    kappa: float = MISSING
    area: float | None = None
    inertia: float | None = None
    width_top: float | None = None
    width_bottom: float | None = None
    height: float | None = None


@dataclass
class SupportConfig:
    k: float = MISSING
    c: float = MISSING


@dataclass
class ContinuousSupportConfig(SupportConfig):
    width: float = MISSING


@dataclass
class PadConfig(SupportConfig):
    spacing: float = MISSING


@dataclass
class MeshConfig:
    """The moving mesh; ``fine_zone``, ``growth`` and ``coarse_length`` shape a graded
    mesh only."""

    grading: str = MISSING
    element_length: float = MISSING
    length: float | None = MISSING
    margin: float = MISSING
    fine_zone: float = MISSING
    growth: float = MISSING
    coarse_length: float = MISSING


@dataclass
class TrackConfig:
    pads: str = MISSING
    beam: str = MISSING
    boundary: str = MISSING
    pad: PadConfig = MISSING
    mortar: ContinuousSupportConfig = MISSING
    subgrade: ContinuousSupportConfig = MISSING
    rail: LayerConfig = MISSING
    slab: LayerConfig = MISSING
    base: LayerConfig = MISSING
    mesh: MeshConfig = MISSING


@dataclass
class ContactConfig:
    law: str = MISSING
    tread: str = MISSING
    radius: float = MISSING
    kc: float = MISSING


@dataclass
class HalfCarConfig:
    type: str = MISSING
    mv: float = MISSING
    Jv: float = MISSING
    mb: float = MISSING
    Jb: float = MISSING
    mw: float = MISSING
    kp: float = MISSING
    cp: float = MISSING
    ks: float = MISSING
    cs: float = MISSING
    lw: float = MISSING
    lb: float = MISSING
    cars: int = MISSING
    car_length: float = MISSING
    coupler_k: float = MISSING
    coupler_c: float = MISSING
    contact: ContactConfig = MISSING


@dataclass
class MovingLoadConfig:
    type: str = MISSING
    positions: list[float] = MISSING
    forces: list[float] = MISSING


@dataclass
class IrregularityConfig:
    """Irregularity source; ``band`` is ``[lambda_min, lambda_max]`` in m. A type reads
    only its own keys (``none`` none of them; ``percentile`` for ``chinese`` only)."""

    type: str = MISSING
    component: str = MISSING
    percentile: float | None = None
    track_class: int | None = None
    path: str | None = None
    band: list[float] = MISSING
    dx: float = MISSING
    method: str = MISSING
    rule: str = MISSING
    amplitudes: str = "fixed"  # runs stored before the key had fixed amplitudes


@dataclass
class SolverConfig:
    dt_max: float = MISSING
    steps_per_pad: int = MISSING
    newton_tol: float = MISSING
    newton_max_iter: int = MISSING
    batch_size: int = MISSING
    lanes: int = MISSING
    threads: int = MISSING
    arch: str = MISSING
    precision: str = MISSING
    diagonals: str = "shared"  # runs stored before the key ran shared; conf: per_dof_type


@dataclass
class SimulationConfig:
    lead_in: float = MISSING
    travel: float = MISSING
    ramp: float = MISSING
    x_start: float = MISSING


@dataclass
class StatisticsConfig:
    """Across-realisation statistics (SPEC 7); they do not change the stored rows."""

    confidence: float = MISSING
    bootstrap: int = MISSING
    unloading_limits: list[float] = MISSING
    return_periods: list[float] = MISSING


@dataclass
class SensitivityConfig:
    """A Sobol sensitivity study (:mod:`tmem.studies.sobol`): ``parameters`` maps config keys to
    ``[low, high]`` (null: not varied); ``outputs`` are the metrics analysed; ``sample``
    is the design row a job runs."""

    parameters: dict[str, list[float] | None] = MISSING
    outputs: list[str] = MISSING
    n_base: int = MISSING
    sample: int = MISSING


@dataclass
class RareEventConfig:
    """A rare-event study (:mod:`tmem.studies.rare_event`): ``P(metric beyond threshold)`` by
    subset simulation; ``compare`` is the run directory of a plain study to draw over."""

    metric: str = MISSING
    threshold: float = MISSING
    p0: float = MISSING
    n_per_level: int = MISSING
    max_levels: int = MISSING
    compare: str | None = None


@dataclass
class TmemConfig:
    """The whole config. ``vehicle`` is a :class:`HalfCarConfig` or a
    :class:`MovingLoadConfig` (by its ``type``; each group option names its schema)."""

    track: TrackConfig = MISSING
    vehicle: Any = MISSING
    irregularity: IrregularityConfig = MISSING
    solver: SolverConfig = MISSING
    simulation: SimulationConfig = MISSING
    statistics: StatisticsConfig = MISSING
    speed_kmh: float = MISSING
    seed: int = MISSING
    crn: bool = MISSING
    n_realisations: int = MISSING
    first_realisation: int = MISSING
    engine: str = MISSING
    record: list[int] = MISSING
    frames: int = MISSING
    sensitivity: SensitivityConfig | None = None
    rare_event: RareEventConfig | None = None


def register() -> None:
    """Register the schemas with Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="tmem_schema", node=TmemConfig)
    cs.store(group="track", name="track_schema", node=TrackConfig)
    cs.store(group="vehicle", name="half_car_schema", node=HalfCarConfig)
    cs.store(group="vehicle", name="moving_load_schema", node=MovingLoadConfig)
    cs.store(group="irregularity", name="irregularity_schema", node=IrregularityConfig)
    cs.store(group="solver", name="solver_schema", node=SolverConfig)


#: The schema of ``vehicle`` by its ``type``.
VEHICLES = {"half_car": HalfCarConfig, "moving_load": MovingLoadConfig}


def check_keys(cfg) -> None:
    """Refuse a key that no part of tmem reads (one added with ``+`` on the command line,
    ``+speed=300`` for ``speed_kmh=300``): a :class:`~tmem.errors.ConfigError` naming the
    key and the valid keys at its level. Hydra's own node (``hydra``) is not checked."""
    plain = OmegaConf.to_container(cfg) if isinstance(cfg, DictConfig) else cfg
    _check_node({k: v for k, v in plain.items() if k != "hydra"}, TmemConfig, "")


def _check_node(node: dict, schema, prefix: str) -> None:
    hints = typing.get_type_hints(schema)
    for key, value in node.items():
        if key not in hints:
            level = prefix.rstrip(".") or "the config"
            raise ConfigError(
                f"{prefix}{key}", value,
                f"no part of tmem reads this key; valid keys of {level}: {', '.join(hints)}",
            )  # fmt: skip
        sub = _schema_of(hints[key], value)
        if sub is not None and isinstance(value, dict):
            _check_node(value, sub, f"{prefix}{key}.")


def _schema_of(hint, value):
    """The dataclass a value of type ``hint`` is checked against (None: a leaf or a free
    mapping such as ``sensitivity.parameters``)."""
    if hint is Any and isinstance(value, dict):  # vehicle: by its type
        return VEHICLES.get(value.get("type"), HalfCarConfig)
    options = typing.get_args(hint) or (hint,)  # X | None: X
    return next((t for t in options if dataclasses.is_dataclass(t)), None)


def validated(plain: dict, source: str) -> DictConfig:
    """A stored config (plain data) merged into the schema: an unknown key or a value of
    the wrong type raises a one-line :class:`~tmem.errors.TmemError` naming ``source``
    and the key."""
    try:
        cfg = OmegaConf.merge(OmegaConf.structured(TmemConfig), plain)
        schema = VEHICLES.get(OmegaConf.select(cfg, "vehicle.type"), HalfCarConfig)
        cfg.vehicle = OmegaConf.merge(OmegaConf.structured(schema), cfg.vehicle)
        OmegaConf.to_container(cfg, resolve=True)  # every value converted to its type now
    except OmegaConfBaseException as err:
        reason = str(err).splitlines()[0].replace("\\${", "${")
        key = getattr(err, "full_key", None)
        raise TmemError(f"{source}: {key}: {reason}" if key else f"{source}: {reason}") from None
    return cfg
