"""Structured configs (the schema of ``conf/``), validation and conversion to the model.

The dataclasses below are registered with Hydra's ConfigStore, so an unknown key or a
value of the wrong type is refused at composition. :func:`build` then checks ranges and
turns the config into SI model objects, raising :class:`~tmem.errors.ConfigError` with
the key, the value and the valid range.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from tmem import irregularity
from tmem.errors import ConfigError, TmemError, TmemWarning
from tmem.grid import stream_seed
from tmem.model import Model
from tmem.model.beam import Section
from tmem.model.contact import TREADS, HertzContact, LinearContact
from tmem.model.dispersion import critical_speed
from tmem.model.track import Support, Track, TrackParams, build_mesh
from tmem.model.vehicle import HalfCarParams, MovingLoads, half_car
from tmem.solve.plan import Plan

PADS = ("discrete", "continuous")
BEAMS = ("timoshenko", "euler_bernoulli")
BOUNDARIES = ("fixed", "free")
ENGINES = ("batched", "reference")
ARCHS = ("cpu", "cuda", "vulkan")
PRECISIONS = ("f64", "f32")
CONTACT_LAWS = ("hertz", "linear")
#: Shortest free rail beyond the outermost wheel at either end of the domain (m).
MIN_MARGIN = 1.0
#: Most pad phases a plan may hold: each keeps a factorisation (about 3 MB at the default
#: mesh), so this bounds memory (57 phases at the defaults).
MAX_PHASES = 1000
#: Stiffest and most damped support accepted (per pad, or per metre for mortar and
#: subgrade). Real supports stay below 1e10 N/m and 1e6 N s/m (thesis ranges: 20-1300
#: MN/m, 20-130 kN s/m); the tests take 1e15 N/m as rigid. Beyond these bounds the
#: support swamps the rail in double precision: the critical speed drifts by 0.15 % at
#: 1e20 N/m and is lost at 1e30 (and the time integration with it).
SUPPORT_K_MAX = 1e16
SUPPORT_C_MAX = 1e12
#: Largest base seed: seeds are stored as 64-bit integers.
MAX_SEED = 2**63 - 1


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
class PadConfig(SupportConfig):
    spacing: float = MISSING


@dataclass
class MeshConfig:
    element_length: float = MISSING
    length: float = MISSING


@dataclass
class TrackConfig:
    pads: str = "discrete"
    beam: str = "timoshenko"
    boundary: str = "fixed"
    pad: PadConfig = field(default_factory=PadConfig)
    mortar: SupportConfig = field(default_factory=SupportConfig)
    subgrade: SupportConfig = field(default_factory=SupportConfig)
    rail: LayerConfig = field(default_factory=LayerConfig)
    slab: LayerConfig = field(default_factory=LayerConfig)
    base: LayerConfig = field(default_factory=LayerConfig)
    mesh: MeshConfig = field(default_factory=MeshConfig)


@dataclass
class ContactConfig:
    law: str = "hertz"
    tread: str = "conical"
    radius: float = 0.46
    kc: float = 1.325e9


@dataclass
class HalfCarConfig:
    type: str = "half_car"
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
    contact: ContactConfig = field(default_factory=ContactConfig)


@dataclass
class MovingLoadConfig:
    type: str = "moving_load"
    positions: list[float] = field(default_factory=lambda: [0.0])
    forces: list[float] = field(default_factory=lambda: [68670.0])


@dataclass
class IrregularityConfig:
    """Irregularity source; ``band`` is ``[lambda_min, lambda_max]`` in m."""

    type: str = "none"
    component: str = "vertical"
    percentile: float = 63.2
    track_class: int = 6
    path: str | None = None
    band: list[float] = field(default_factory=lambda: [2.0, 200.0])
    dx: float = 0.125
    method: str = "ifft"
    rule: str = "integral"


@dataclass
class SolverConfig:
    dt_max: float = MISSING
    newton_tol: float = 1e-8
    newton_max_iter: int = 50
    batch_size: int = 64
    lanes: int = 16
    threads: int = 0
    arch: str = "cpu"
    precision: str = "f64"


@dataclass
class SimulationConfig:
    lead_in: float = 20.0
    travel: float = 150.0
    ramp: float = 10.0
    x_start: float = 0.0


@dataclass
class StatisticsConfig:
    """Across-realisation statistics (SPEC 7); they do not change the stored rows."""

    confidence: float = 0.95
    bootstrap: int = 2000
    unloading_limits: list[float] = field(default_factory=lambda: [0.6, 0.65, 0.8])
    return_periods: list[float] = field(default_factory=lambda: [10.0, 100.0, 1000.0])


@dataclass
class TmemConfig:
    track: TrackConfig = MISSING
    vehicle: Any = MISSING
    irregularity: Any = MISSING
    solver: SolverConfig = MISSING
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    statistics: StatisticsConfig = field(default_factory=StatisticsConfig)
    speed_kmh: float = 200.0
    seed: int = 0
    crn: bool = True
    n_realisations: int = 1
    engine: str = "batched"
    record: list[int] = field(default_factory=lambda: [0])


def register() -> None:
    """Register the schemas with Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="tmem_schema", node=TmemConfig)
    cs.store(group="track", name="track_schema", node=TrackConfig)
    cs.store(group="vehicle", name="half_car_schema", node=HalfCarConfig)
    cs.store(group="vehicle", name="moving_load_schema", node=MovingLoadConfig)
    cs.store(group="irregularity", name="irregularity_schema", node=IrregularityConfig)
    cs.store(group="solver", name="solver_schema", node=SolverConfig)


def validated(plain: dict, source: str) -> DictConfig:
    """A stored config (plain data) merged into the schema, the statistics range-checked:
    an unknown key or a value of the wrong type raises a one-line
    :class:`~tmem.errors.TmemError` naming ``source`` and the key."""
    vehicles = {"half_car": HalfCarConfig, "moving_load": MovingLoadConfig}
    try:
        cfg = OmegaConf.merge(OmegaConf.structured(TmemConfig), plain)
        schema = vehicles.get(OmegaConf.select(cfg, "vehicle.type"), HalfCarConfig)
        cfg.vehicle = OmegaConf.merge(OmegaConf.structured(schema), cfg.vehicle)
        cfg.irregularity = OmegaConf.merge(
            OmegaConf.structured(IrregularityConfig), cfg.irregularity
        )
        OmegaConf.to_container(cfg, resolve=True)  # every value converted to its type now
    except OmegaConfBaseException as err:
        reason = str(err).splitlines()[0].replace("\\${", "${")
        key = getattr(err, "full_key", None)
        raise TmemError(f"{source}: {key}: {reason}" if key else f"{source}: {reason}") from None
    try:
        check_statistics(cfg)
    except ConfigError as err:
        raise TmemError(f"{source}: {err}") from None
    return cfg


# -- validation helpers ------------------------------------------------------------------
def positive(cfg, key: str, unit: str, allow_zero: bool = False, upper: float | None = None):
    """``cfg[key]`` as a float that must be > 0 (or >= 0) and at most ``upper``; the key
    is dotted from the root."""
    value = _get(cfg, key)
    ok = value >= 0 if allow_zero else value > 0
    if upper is not None:
        ok = ok and value <= upper
    if not np.isfinite(value) or not ok:
        if upper is not None:
            bound = f"in {'[' if allow_zero else '('}0, {upper:g}]"
        else:
            bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(key, value, f"must be {bound} ({unit})")
    return float(value)


def finite(cfg, key: str, unit: str) -> float:
    value = _get(cfg, key)
    if not np.isfinite(value):
        raise ConfigError(key, value, f"must be a finite number ({unit})")
    return float(value)


def choice(cfg, key: str, choices) -> str:
    value = _get(cfg, key)
    if value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(choices)}")
    return value


def _get(cfg, key: str):
    node = cfg
    for part in key.split("."):
        node = node[part]
    if isinstance(node, ListConfig):
        return list(node)
    return node


def _section(cfg, key: str, euler_bernoulli: bool) -> Section:
    rho = positive(cfg, f"{key}.rho", "kg/m^3")
    E = positive(cfg, f"{key}.E", "Pa")
    nu = _get(cfg, f"{key}.nu")
    if not -1.0 < nu < 0.5:
        raise ConfigError(f"{key}.nu", nu, "Poisson's ratio must be in (-1, 0.5)")
    kappa = positive(cfg, f"{key}.kappa", "-")
    layer = _get(cfg, key)
    if layer.area is not None or layer.inertia is not None:
        area = positive(cfg, f"{key}.area", "m^2")
        inertia = positive(cfg, f"{key}.inertia", "m^4")
    else:
        a = positive(cfg, f"{key}.width_top", "m")
        b = positive(cfg, f"{key}.width_bottom", "m")
        h = positive(cfg, f"{key}.height", "m")
        area = 0.5 * (a + b) * h
        inertia = h**3 * (a * a + 4 * a * b + b * b) / (36.0 * (a + b))
    return Section(rho, area, inertia, E, E / (2.0 * (1.0 + nu)), kappa, euler_bernoulli)


def speed(cfg) -> float:
    """Train speed (m/s) from ``speed_kmh``."""
    return positive(cfg, "speed_kmh", "km/h") / 3.6


def track_params(cfg) -> TrackParams:
    pads = choice(cfg, "track.pads", PADS)
    eb = choice(cfg, "track.beam", BEAMS) == "euler_bernoulli"
    boundary = choice(cfg, "track.boundary", BOUNDARIES)

    def support(key: str, unit: str) -> Support:
        return Support(
            positive(cfg, f"{key}.k", f"N/m {unit}", upper=SUPPORT_K_MAX),
            positive(cfg, f"{key}.c", f"N s/m {unit}", allow_zero=True, upper=SUPPORT_C_MAX),
        )

    return TrackParams(
        rail=_section(cfg, "track.rail", eb),
        slab=_section(cfg, "track.slab", eb),
        base=_section(cfg, "track.base", eb),
        pad=support("track.pad", "per pad"),
        pad_spacing=positive(cfg, "track.pad.spacing", "m"),
        mortar=support("track.mortar", "per metre"),
        subgrade=support("track.subgrade", "per metre"),
        discrete_pads=pads == "discrete",
        fixed_ends=boundary == "fixed",
    )


def vehicle(cfg):
    """``(Vehicle, contact law)`` or ``(MovingLoads, None)`` from ``cfg.vehicle``."""
    kind = choice(cfg, "vehicle.type", ("half_car", "moving_load"))
    if kind == "moving_load":
        pos = np.asarray(_get(cfg, "vehicle.positions"), dtype=float)
        forces = np.asarray(_get(cfg, "vehicle.forces"), dtype=float)
        if len(pos) == 0 or len(pos) != len(forces):
            raise ConfigError(
                "vehicle.forces", list(forces), f"needs one force per position ({len(pos)})"
            )
        if len(np.unique(pos)) != len(pos):
            raise ConfigError("vehicle.positions", list(pos), "positions must differ")
        return MovingLoads(pos, forces), None
    names = ("mv", "Jv", "mb", "Jb", "mw", "kp", "ks", "lw", "lb")
    units = ("kg", "kg m^2", "kg", "kg m^2", "kg", "N/m", "N/m", "m", "m")
    values = {n: positive(cfg, f"vehicle.{n}", u) for n, u in zip(names, units)}
    for n in ("cp", "cs"):
        values[n] = positive(cfg, f"vehicle.{n}", "N s/m", allow_zero=True)
    if values["lb"] <= values["lw"]:
        raise ConfigError("vehicle.lb", values["lb"], f"must exceed vehicle.lw = {values['lw']} m")
    law = choice(cfg, "vehicle.contact.law", CONTACT_LAWS)
    if law == "hertz":
        tread = choice(cfg, "vehicle.contact.tread", tuple(TREADS))
        contact = HertzContact.from_wheel(positive(cfg, "vehicle.contact.radius", "m"), tread)
    else:
        contact = LinearContact(positive(cfg, "vehicle.contact.kc", "N/m"))
    return half_car(HalfCarParams(**values)), contact


def build(cfg: DictConfig) -> tuple[Model, Plan]:
    """Validate ``cfg`` and build the model and its time-stepping plan."""
    choice(cfg, "engine", ENGINES)
    V = speed(cfg)
    params = track_params(cfg)
    v_cr = critical_speed(params)
    if not v_cr > 0.0:
        raise TmemError(
            f"track: the critical speed computed from track.* is {v_cr} m/s; a layer's "
            "rho, E, area or inertia is outside its physical range"
        )
    if V >= v_cr:
        raise ConfigError(
            "speed_kmh",
            cfg.speed_kmh,
            f"must be below the track's critical speed, {v_cr * 3.6:.0f} km/h "
            "(least phase velocity of the smeared, undamped track)",
        )
    body, contact = vehicle(cfg)
    positions = body.wheel_positions if contact is not None else body.positions
    length = positive(cfg, "track.mesh.length", "m")
    span = float(positions.max() - positions.min())
    needed = 2.0 * (max(abs(positions.min()), abs(positions.max())) + MIN_MARGIN)
    if length < needed:
        raise ConfigError(
            "track.mesh.length",
            length,
            f"the domain is shorter than the vehicle (wheels span {span:g} m about r = 0): "
            f"must be >= {needed:g} m",
        )
    le = positive(cfg, "track.mesh.element_length", "m")
    if le > params.pad_spacing:
        raise ConfigError(
            "track.mesh.element_length",
            le,
            f"must be <= track.pad.spacing = {params.pad_spacing} m",
        )
    x_start = finite(cfg, "simulation.x_start", "m")
    track = Track(params, build_mesh(positions, length, le), V, x_start)
    model = (
        Model(track, vehicle=body, contact=contact)
        if contact is not None
        else Model(track, loads=body)
    )
    plan = Plan.build(
        V,
        params.pad_spacing,
        positive(cfg, "solver.dt_max", "s"),
        positive(cfg, "simulation.lead_in", "m", allow_zero=True),
        positive(cfg, "simulation.travel", "m"),
        positive(cfg, "simulation.ramp", "m", allow_zero=True),
        params.discrete_pads,
    )
    if plan.n_phases > MAX_PHASES:
        period = params.pad_spacing / V
        raise ConfigError(
            "solver.dt_max",
            cfg.solver.dt_max,
            f"needs {plan.n_phases} pad phases of T_p = {period:.4g} s, more than the "
            f"{MAX_PHASES} the plan can hold: must be >= {period / MAX_PHASES:.3g} s",
        )
    positive(cfg, "solver.newton_tol", "-")
    if cfg.solver.newton_max_iter < 1:
        raise ConfigError("solver.newton_max_iter", cfg.solver.newton_max_iter, "must be >= 1")
    if cfg.n_realisations < 1:
        raise ConfigError("n_realisations", cfg.n_realisations, "must be >= 1")
    solver = cfg.solver
    for key, low in (("batch_size", 1), ("lanes", 1), ("threads", 0)):
        if solver[key] < low:
            raise ConfigError(f"solver.{key}", solver[key], f"must be >= {low}")
    choice(cfg, "solver.arch", ARCHS)
    choice(cfg, "solver.precision", PRECISIONS)
    if not 0 <= cfg.seed <= MAX_SEED:
        raise ConfigError("seed", cfg.seed, f"must be in 0..{MAX_SEED} (2^63 - 1)")
    n = int(cfg.n_realisations)
    if any(not 0 <= r < n for r in cfg.record):
        raise ConfigError(
            "record", list(cfg.record), f"each must be a realisation of the study, 0..{n - 1}"
        )
    if contact is not None and cfg.irregularity.type != "none":
        check_ramp(plan)
    check_statistics(cfg)
    return model, plan


def check_ramp(plan: Plan) -> None:
    """The irregularity must be fully in before the run ends, and its start-up impact
    not recorded: refuse a ramp as long as the run, or no ramp and no lead-in; warn when
    the recording starts during the ramp."""
    run = plan.lead_in + plan.travel
    if plan.ramp >= run:
        raise ConfigError(
            "simulation.ramp",
            plan.ramp,
            f"must be < simulation.lead_in + simulation.travel = {run:g} m: the "
            "irregularity would never be fully in",
        )
    if plan.ramp == 0.0 and plan.lead_in == 0.0:
        raise ConfigError(
            "simulation.ramp",
            0.0,
            "must be > 0 when simulation.lead_in = 0: the irregularity would step in at "
            "t = 0 and its impact be recorded (give a ramp, e.g. 10 m, or a lead-in)",
        )
    if plan.ramp > plan.lead_in:
        warnings.warn(
            f"simulation.ramp={plan.ramp:g} m exceeds simulation.lead_in={plan.lead_in:g} m: "
            f"the first {plan.ramp - plan.lead_in:g} m recorded see the irregularity "
            "still ramping in",
            TmemWarning,
            stacklevel=3,
        )


def check_statistics(cfg) -> None:
    """Range checks of ``cfg.statistics``."""
    s = cfg.statistics
    if not 0.0 < s.confidence < 1.0:
        raise ConfigError("statistics.confidence", s.confidence, "must be in (0, 1)")
    if s.bootstrap < 100:
        raise ConfigError("statistics.bootstrap", s.bootstrap, "must be >= 100 resamples")
    for limit in s.unloading_limits:
        if not 0.0 < limit <= 1.0:
            raise ConfigError(
                "statistics.unloading_limits", list(s.unloading_limits), "each in (0, 1]"
            )
    for period in s.return_periods:
        if not period > 1.0:
            raise ConfigError(
                "statistics.return_periods", list(s.return_periods), "each > 1 (realisations)"
            )


def run_profiles(cfg, model: Model, plan: Plan, seed: int, realisations) -> list:
    """The configured irregularity of each realisation (a :class:`Profile` ``z(x)``, or
    None), covering every ground position a wheel reaches during the run."""
    r = model.wheel_positions
    x0 = model.track.x_start + r.min()
    length = r.max() - r.min() + plan.speed * plan.time(plan.n_steps)
    return irregularity.profiles(cfg, length, seed, realisations, x0=x0)


def irregularity_profile(cfg, realisation: int, plan: Plan, model: Model):
    """The profile of one realisation outside a sweep (stream ``(cfg.seed, realisation)``
    under common random numbers)."""
    seed = stream_seed(cfg.seed, {}, cfg.crn)
    return run_profiles(cfg, model, plan, seed, [realisation])[0]
