"""The schema of ``conf/``: typed dataclasses registered with Hydra's ConfigStore, so an
unknown key or a value of the wrong type is refused at composition. Each key states its
type here, and where it has them its choices, its valid range and its unit (the field's
``metadata``: :func:`key`); :func:`checked` refuses a value outside them and gives the
typed config (the schema's dataclasses) that :mod:`tmem.build` builds from. Every default
value lives in the YAML files (``None`` marks an optional key that a choice does not
need). What depends on several keys (a mesh shorter than the train, a speed above the
track's critical speed) is checked where it is built.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

from tmem.errors import ConfigError, TmemError
from tmem.irregularity.spectra import COMPONENTS
from tmem.irregularity.synthesis import AMPLITUDES, METHODS, RULES
from tmem.model.contact import TREADS

#: Shortest free rail beyond the outermost wheel at either end of the domain (m).
MIN_MARGIN = 1.0
#: Cars in a train (the contact Newton's cost grows with the cube of the wheels).
MAX_CARS = 16
#: Most pad phases a plan may hold: each keeps a factorisation (about 3 MB at the default
#: mesh), so this bounds memory (57 phases at the defaults).
MAX_PHASES = 1000
#: Longest step that still resolves the wheel on the track (its resonance, 30-100 Hz, at
#: ten steps a period): a plan that needs a longer one to hold its pad phases is refused
#: for its speed, not for its step.
DT_RESOLVED = 1e-3
#: Stiffest and most damped support (per pad, or per metre for mortar and subgrade) and
#: suspension, coupler or linear contact accepted. Real ones stay below 1e10 N/m and
#: 1e6 N s/m (thesis ranges: 20-1300 MN/m, 20-130 kN s/m); the tests take 1e15 N/m as
#: rigid. Below these bounds a spring or damper too stiff for the time step acts as a
#: rigid link (average-acceleration Newmark is unconditionally stable): a primary
#: suspension of 1e15 N/m and one of 1e12 N s/m give the same passage to 1e-7. Beyond
#: them it swamps the rail in double precision: the critical speed drifts by 0.15 % at
#: 1e20 N/m and is lost at 1e30, and Newton fails at a primary of 1e20 N/m or 1e16 N s/m.
#: A discrete pad's damping has a tighter, speed-dependent bound, checked where the
#: model is built (:data:`tmem.model.track.PAD_DAMPING_GAIN`).
SUPPORT_K_MAX = 1e16
SUPPORT_C_MAX = 1e12
#: Largest base seed: seeds are stored as 64-bit integers.
MAX_SEED = 2**63 - 1
#: The keys each realisation of a batch may hold its own value of (``tmem.simulate_batch``'s
#: ``parameters``): the track's supports and the half car's masses and suspension. The
#: mesh, the time step and the speed stay the batch's.
PER_LANE_KEYS = tuple(f"track.{layer}.{v}" for layer in ("pad", "mortar", "subgrade")
                      for v in ("k", "c")) + tuple(
    f"vehicle.{v}" for v in ("mv", "Jv", "mb", "Jb", "mw", "kp", "cp", "ks", "cs"))  # fmt: skip


@dataclass(frozen=True)
class Range:
    """The valid values of a number: ``low`` and ``high`` (None: unbounded), each bound
    open or closed; every finite number where both are None."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def holds(self, x) -> bool:
        if not math.isfinite(x):
            return False
        above = self.low is None or (x > self.low if self.low_open else x >= self.low)
        below = self.high is None or (x < self.high if self.high_open else x <= self.high)
        return above and below

    def text(self, integer: bool = False) -> str:
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            if integer and not (self.low_open or self.high_open):
                return f"in {int(lo)}..{int(hi)}"
            left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"in {left}{lo:g}, {hi:g}{right}"
        if lo is not None:
            return f"{'>' if self.low_open else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.high_open else '<='} {hi:g}"
        return "a finite number"


def key(unit: str = "", *, low=None, high=None, low_open=False, high_open=False, choices=(),
        default=MISSING):  # fmt: skip
    """A schema field with its ``unit``, range (``low``, ``high``, each bound open or
    not; for a list, of each element) or ``choices``."""
    bounded = low is not None or high is not None or unit
    valid = Range(low, high, low_open, high_open) if bounded and not choices else None
    meta = {"unit": unit, "range": valid, "choices": tuple(choices)}
    return field(default=default, metadata=meta)


def positive(unit: str, high=None, default=MISSING):
    """A number > 0 (at most ``high``)."""
    return key(unit, low=0, high=high, low_open=True, default=default)


def nonnegative(unit: str, high=None, default=MISSING):
    """A number >= 0 (at most ``high``)."""
    return key(unit, low=0, high=high, default=default)


def count(low: int, high: int | None = None):
    """A whole number >= ``low`` (at most ``high``)."""
    return key("", low=low, high=high)


def one_of(*choices, default=MISSING):
    return key(choices=choices, default=default)


@dataclass
class LayerConfig:
    """A beam layer: give ``area`` and ``inertia``, or a trapezoid (``width_top``,
    ``width_bottom``, ``height``; equal widths for a rectangle). ``I`` is about the
    section's own centroid."""

    rho: float = positive("kg/m^3")
    E: float = positive("Pa")
    nu: float = key("Poisson's ratio", low=-1.0, high=0.5, low_open=True, high_open=True)
    kappa: float = positive("shear coefficient")
    area: float | None = positive("m^2", default=None)
    inertia: float | None = positive("m^4", default=None)
    width_top: float | None = positive("m", default=None)
    width_bottom: float | None = positive("m", default=None)
    height: float | None = positive("m", default=None)


@dataclass
class PadConfig:
    """The rail pads and fastenings, per pad."""

    k: float = positive("N/m per pad", high=SUPPORT_K_MAX)
    c: float = nonnegative("N s/m per pad", high=SUPPORT_C_MAX)
    spacing: float = positive("m")


@dataclass
class ContinuousSupportConfig:
    """A continuous support (the CA mortar, the subgrade), per metre of track; ``width``
    carries its stress."""

    k: float = positive("N/m per metre", high=SUPPORT_K_MAX)
    c: float = nonnegative("N s/m per metre", high=SUPPORT_C_MAX)
    width: float = positive("m")


@dataclass
class MeshConfig:
    """The moving mesh; ``fine_zone``, ``growth`` and ``coarse_length`` shape a graded
    mesh only."""

    grading: str = one_of("uniform", "graded")
    element_length: float = positive("m")
    length: float | None = positive("m")
    margin: float = key("m", low=MIN_MARGIN)
    fine_zone: float = nonnegative("m")
    growth: float = key("ratio of neighbouring elements", low=1.0, high=2.0, low_open=True)
    coarse_length: float = positive("m")


@dataclass
class TrackConfig:
    pads: str = one_of("discrete", "continuous")
    beam: str = one_of("timoshenko", "euler_bernoulli")
    boundary: str = one_of("fixed", "free")
    pad: PadConfig = MISSING
    mortar: ContinuousSupportConfig = MISSING
    subgrade: ContinuousSupportConfig = MISSING
    rail: LayerConfig = MISSING
    slab: LayerConfig = MISSING
    base: LayerConfig = MISSING
    mesh: MeshConfig = MISSING


@dataclass
class ContactConfig:
    law: str = one_of("hertz", "linear")
    tread: str = one_of(*TREADS)
    radius: float = positive("m")
    kc: float = positive("N/m", high=SUPPORT_K_MAX)


@dataclass
class HalfCarConfig:
    type: str = one_of("half_car")
    mv: float = positive("kg")
    Jv: float = positive("kg m^2")
    mb: float = positive("kg")
    Jb: float = positive("kg m^2")
    mw: float = positive("kg")
    kp: float = positive("N/m", high=SUPPORT_K_MAX)
    cp: float = nonnegative("N s/m", high=SUPPORT_C_MAX)
    ks: float = positive("N/m", high=SUPPORT_K_MAX)
    cs: float = nonnegative("N s/m", high=SUPPORT_C_MAX)
    lw: float = positive("m")
    lb: float = positive("m")
    cars: int = count(1, MAX_CARS)
    car_length: float = positive("m")
    coupler_k: float = nonnegative("N/m", high=SUPPORT_K_MAX)
    coupler_c: float = nonnegative("N s/m", high=SUPPORT_C_MAX)
    contact: ContactConfig = MISSING


@dataclass
class MovingLoadConfig:
    type: str = one_of("moving_load")
    positions: list[float] = key("m")
    forces: list[float] = key("N, downward")


#: The irregularity's sources (``irregularity.type``).
IRREGULARITIES = ("none", "chinese", "german_low", "german_high", "fra", "tabulated", "measured")


@dataclass
class IrregularityConfig:
    """Irregularity source; ``band`` is ``[lambda_min, lambda_max]`` in m. A type reads
    only its own keys (``none`` none of them; ``percentile`` for ``chinese`` only)."""

    type: str = one_of(*IRREGULARITIES)
    component: str | None = one_of(*COMPONENTS, default=None)
    percentile: float | None = key("%", low=0.0, high=100.0, low_open=True, high_open=True,
                                   default=None)  # fmt: skip
    track_class: int | None = key("FRA class", low=1, high=6, default=None)
    path: str | None = None
    band: list[float] | None = positive("m", default=None)
    dx: float | None = positive("m", default=None)
    method: str | None = one_of(*METHODS, default=None)
    rule: str | None = one_of(*RULES, default=None)
    amplitudes: str = one_of(*AMPLITUDES, default="fixed")  # runs stored before it: fixed


@dataclass
class SolverConfig:
    dt_max: float = positive("s")
    steps_per_pad: int = count(1, MAX_PHASES)
    newton_tol: float = positive("-")
    newton_max_iter: int = count(1)
    batch_size: int = count(1)
    lanes: int = count(1)
    threads: int = count(0)
    arch: str = one_of("cpu", "cuda", "vulkan")
    precision: str = one_of("f64", "f32")
    # runs stored before the key ran shared; conf: per_dof_type
    diagonals: str = one_of("shared", "per_dof_type", default="shared")


@dataclass
class SimulationConfig:
    lead_in: float = nonnegative("m")
    travel: float = positive("m")
    ramp: float = nonnegative("m")
    x_start: float = key("m")


@dataclass
class StatisticsConfig:
    """Across-realisation statistics (SPEC 7); they do not change the stored rows."""

    confidence: float = key("-", low=0.0, high=1.0, low_open=True, high_open=True)
    bootstrap: int = key("resamples", low=100)
    unloading_limits: list[float] = key("-", low=0.0, high=1.0, low_open=True)
    return_periods: list[float] = key("realisations", low=1.0, low_open=True)


@dataclass
class SensitivityConfig:
    """A Sobol sensitivity study (:mod:`tmem.studies.sobol`): ``parameters`` maps config keys to
    ``[low, high]`` (uniform) or a law as ``uncertain:`` states one (null: not varied);
    ``outputs`` are the metrics analysed; ``sample`` is the design row a job runs;
    ``irregularity``: the profiles are a factor too."""

    parameters: dict[str, Any] = MISSING
    outputs: list[str] = MISSING
    n_base: int = MISSING
    sample: int = MISSING
    irregularity: bool = False


@dataclass
class RareEventConfig:
    """A rare-event study (:mod:`tmem.studies.rare_event`): ``P(metric beyond threshold)`` by
    subset simulation (``p0``, ``n_per_level``, ``max_levels``) or by importance sampling
    with a mixture about the design points (``samples``; :mod:`tmem.studies.importance`);
    ``compare`` is the run directory of a plain study to draw over."""

    metric: str = MISSING
    threshold: float = MISSING
    p0: float = MISSING
    n_per_level: int = MISSING
    max_levels: int = MISSING
    compare: str | None = None
    # runs stored before the keys were subset simulation's
    method: str = one_of("subset", "mixture", default="subset")
    samples: int = key("passages", low=2, default=2000)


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
    speed_kmh: float = positive("km/h")
    seed: int = key("", low=0, high=MAX_SEED)
    crn: bool = MISSING
    n_realisations: int = count(1)
    first_realisation: int = count(0)
    engine: str = one_of("batched", "reference")
    record: list[int] = MISSING
    frames: int = count(0)
    sensitivity: SensitivityConfig | None = None
    rare_event: RareEventConfig | None = None
    uncertain: dict[str, Any] = field(default_factory=dict)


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


def check_key(name: str, value) -> None:
    """``value`` of the dotted key ``name`` (a half car's, under ``vehicle``) within its
    choices or range, as :func:`checked` checks it."""
    _check_value(name, value, _metadata(name))


def key_range(name: str) -> Range:
    """The valid range of the dotted key ``name`` (a number's)."""
    return _metadata(name)["range"]


def _metadata(name: str) -> dict:
    schema, (*path, last) = TmemConfig, name.split(".")
    for part in path:
        schema = _schema_of(typing.get_type_hints(schema)[part], {"type": "half_car"})
    return next(f.metadata for f in dataclasses.fields(schema) if f.name == last)


def checked(cfg) -> TmemConfig:
    """The typed config of ``cfg`` (a composed or :func:`validated` config): every key
    read by some part of tmem (:func:`check_keys`), every value given (a ``???`` left
    is refused), and each within its choices or range (:func:`key`). Raises a one-line
    :class:`~tmem.errors.ConfigError` naming the key, its value and what is valid."""
    check_keys(cfg)
    out = typed(cfg)
    check_values(out)
    return out


def typed(cfg) -> TmemConfig:
    """The schema's dataclasses holding ``cfg``'s values, unchecked (a ``???`` left is
    refused)."""
    try:
        return OmegaConf.to_object(cfg)
    except MissingMandatoryValue as err:
        raise ConfigError(err.full_key, "???", "a value is required") from None


def check_values(node, prefix: str = "") -> None:
    """Each value of ``node`` (a schema dataclass at the dotted key ``prefix``) within its
    choices or range."""
    for f in dataclasses.fields(node):
        value, name = getattr(node, f.name), f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            check_values(value, f"{name}.")
        elif value is not None:
            _check_value(name, value, f.metadata)


def _check_value(name: str, value, meta) -> None:
    """One key's value against its choices or range (a list: each element)."""
    if meta.get("choices") and value not in meta["choices"]:
        raise ConfigError(name, value, f"must be one of {', '.join(meta['choices'])}")
    valid = meta.get("range")
    if valid is None:
        return
    many = isinstance(value, list)
    bad = [x for x in (value if many else [value]) if not valid.holds(x)]
    if bad:
        integer = all(isinstance(x, int) and not isinstance(x, bool) for x in bad)
        unit = f" ({meta['unit']})" if meta["unit"] else ""
        # A bound's text says nothing of infinity: say it where the value is not finite.
        bounded = valid.low is not None or valid.high is not None
        finite = "" if all(map(math.isfinite, bad)) or not bounded else "a finite number "
        text = f"{'each ' if many else ''}must be {finite}{valid.text(integer)}{unit}"
        raise ConfigError(name, value, text)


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
