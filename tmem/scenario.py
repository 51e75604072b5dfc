"""The one gate between a composed config and the code: a typed, frozen :class:`Scenario`.

    scenario = Scenario.from_config(cfg)

checks every value (a :class:`~tmem.errors.ConfigError` names the key, the value and the
valid range) and builds the SI objects the rest of the package takes: the model, the
time-stepping plan, the irregularity source (its spectrum or file read once), the solver
and statistics settings. Nothing below this module reads a config. :class:`Outputs` is
the part a study's summary, report and recording need, which a stored config gives
without the model or the irregularity files (``python -m tmem.summarise``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np
from omegaconf import DictConfig, ListConfig, OmegaConf

from tmem.config import check_keys
from tmem.errors import ConfigError, TmemError, TmemWarning
from tmem.grid import stream_seed
from tmem.irregularity import (
    COMPONENTS,
    ChineseSpectrum,
    FraSpectrum,
    GermanSpectrum,
    MeasuredIrregularity,
    MeasuredProfile,
    RandomIrregularity,
    TabulatedSpectrum,
    check_dx,
)
from tmem.irregularity.synthesis import AMPLITUDES, METHODS, RULES
from tmem.model import Model
from tmem.model.beam import Section
from tmem.model.contact import TREADS, HertzContact, LinearContact
from tmem.model.dispersion import critical_speed
from tmem.model.track import Support, Track, TrackParams, build_mesh, graded_mesh
from tmem.model.vehicle import HalfCarParams, MovingLoads, train
from tmem.solve.plan import Plan

Engine = Literal["batched", "reference"]
Arch = Literal["cpu", "cuda", "vulkan"]
Precision = Literal["f64", "f32"]
Diagonals = Literal["shared", "per_dof_type"]
Pads = Literal["discrete", "continuous"]
Beam = Literal["timoshenko", "euler_bernoulli"]
Boundary = Literal["fixed", "free"]
Grading = Literal["uniform", "graded"]
ContactLaw = Literal["hertz", "linear"]
VehicleType = Literal["half_car", "moving_load"]
IrregularityType = Literal[
    "none", "chinese", "german_low", "german_high", "fra", "tabulated", "measured"
]
#: Shortest free rail beyond the outermost wheel at either end of the domain (m).
MIN_MARGIN = 1.0
#: Cars in a train (the contact Newton's cost grows with the cube of the wheels).
MAX_CARS = 16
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


@dataclass(frozen=True)
class Solver:
    """``solver.*``: longest time step (s) and fewest steps per pad period, Newton
    tolerance (-) and iterations, and how the batched engine runs (realisations per
    batch and per vector block, CPU threads, 0 = all; device; precision of state and
    matrices; band diagonals shared by every row or each DOF type's own, the same bits)."""

    dt_max: float
    steps_per_pad: int
    newton_tol: float
    newton_max_iter: int
    batch_size: int
    lanes: int
    threads: int
    arch: Arch
    precision: Precision
    diagonals: Diagonals


@dataclass(frozen=True)
class Statistics:
    """``statistics.*``: across-realisation statistics (SPEC 7); they never change the
    stored rows."""

    confidence: float
    bootstrap: int
    unloading_limits: tuple[float, ...]
    return_periods: tuple[float, ...]


@dataclass(frozen=True)
class Outputs:
    """What a study's summary, report and recording need from its scenario: the
    statistics and the scenario in a few Markdown lines."""

    statistics: Statistics
    description: tuple[str, ...]

    @classmethod
    def from_config(cls, cfg) -> Outputs:
        return cls(statistics(cfg), describe(cfg))

    @classmethod
    def stored(cls, run_dir) -> Outputs:
        """The outputs of the config stored in ``run_dir`` (checked against the schema)."""
        from tmem.config import validated
        from tmem.store import read_config

        path = Path(run_dir) / "config.yaml"
        cfg = validated(read_config(run_dir), str(path))
        try:
            return cls.from_config(cfg)
        except ConfigError as err:
            raise TmemError(f"{path}: {err}") from None


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated study scenario in SI units.

    ``irregularity``: a :class:`~tmem.irregularity.RandomIrregularity`, a
    :class:`~tmem.irregularity.MeasuredIrregularity`, or None (smooth rail). ``record``:
    the realisations whose full time series are kept, with ``frames`` layer profiles
    each over the window. The study runs realisations ``first_realisation`` to
    ``first_realisation + n_realisations - 1`` (a shard of a larger study when the first
    is not 0); ``record`` lists some of them. ``config``: the composed config as
    plain data (what a run directory stores and a resume must match).
    """

    model: Model
    plan: Plan
    irregularity: RandomIrregularity | MeasuredIrregularity | None
    solver: Solver
    outputs: Outputs
    engine: Engine
    n_realisations: int
    first_realisation: int
    seed: int
    crn: bool
    record: tuple[int, ...]
    frames: int
    config: dict

    @classmethod
    def from_config(cls, cfg: DictConfig) -> Scenario:
        """Check ``cfg`` (a composed config) and build its scenario; a key that no part of
        tmem reads is refused (:func:`tmem.config.check_keys`). A study kind that sets
        values of the config (a Sobol sample's parameters) sets them before:
        :func:`tmem.studies.scenario`."""
        check_keys(cfg)
        engine = choice(cfg, "engine", get_args(Engine))
        model, plan = build(cfg)
        irr = irregularity_source(cfg)
        n = count(cfg, "n_realisations", 1)
        first = count(cfg, "first_realisation", 0)
        seed = _get(cfg, "seed")
        if not 0 <= seed <= MAX_SEED:
            raise ConfigError("seed", seed, f"must be in 0..{MAX_SEED} (2^63 - 1)")
        record = tuple(int(r) for r in _get(cfg, "record"))
        if any(not first <= r < first + n for r in record):
            shard = "; a shard records its own, record=[] for none" if first else ""
            raise ConfigError(
                "record", list(record),
                f"each must be a realisation of the study, {first}..{first + n - 1}{shard}",
            )  # fmt: skip
        if model.n_wheels and irr is not None:
            check_ramp(plan)
        scenario = cls(
            model=model,
            plan=plan,
            irregularity=irr,
            solver=solver(cfg, plan),
            outputs=Outputs.from_config(cfg),
            engine=engine,
            n_realisations=n,
            first_realisation=first,
            seed=int(seed),
            crn=bool(cfg.crn),
            record=record,
            frames=count(cfg, "frames", 0),
            config=OmegaConf.to_container(cfg, resolve=True),
        )
        scenario.profiles(scenario.seed, [])  # the irregularity covers the run
        return scenario

    @property
    def statistics(self) -> Statistics:
        return self.outputs.statistics

    def stream(self, point: dict) -> int:
        """The seed of the realisation streams at grid ``point`` (see
        :func:`tmem.grid.stream_seed`)."""
        return stream_seed(self.seed, point, self.crn)

    def profiles(self, seed: int, realisations) -> list:
        """The irregularity of each realisation (a :class:`~tmem.irregularity.Profile`,
        or None), covering every ground position a wheel reaches during the run."""
        realisations = [int(r) for r in realisations]
        if self.irregularity is None:
            return [None] * len(realisations)
        return self.irregularity.profiles(*self.profile_span, seed, realisations)

    @property
    def profile_span(self) -> tuple[float, float]:
        """``(x0, length)`` (m): the ground every wheel passes over during the run."""
        r = self.model.wheel_positions
        x0 = self.model.track.x_start + r.min()
        return x0, r.max() - r.min() + self.plan.speed * self.plan.time(self.plan.n_steps)

    def profile(self, realisation: int):
        """The profile of one realisation outside a sweep (stream ``(seed, realisation)``
        under common random numbers)."""
        return self.profiles(self.stream({}), [realisation])[0]


# -- reading and checking values ---------------------------------------------------------
def _get(cfg, key: str):
    node = cfg
    for part in key.split("."):
        node = node[part]
    if isinstance(node, ListConfig):
        return list(node)
    return node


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


def count(cfg, key: str, low: int) -> int:
    value = _get(cfg, key)
    if value < low:
        raise ConfigError(key, value, f"must be >= {low}")
    return int(value)


def choice(cfg, key: str, choices) -> str:
    value = _get(cfg, key)
    if value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(choices)}")
    return value


# -- the model ---------------------------------------------------------------------------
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


def track_params(cfg) -> TrackParams:
    """``track.*`` (but the mesh) as :class:`TrackParams`."""
    pads = choice(cfg, "track.pads", get_args(Pads))
    eb = choice(cfg, "track.beam", get_args(Beam)) == "euler_bernoulli"
    boundary = choice(cfg, "track.boundary", get_args(Boundary))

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
        mortar_width=positive(cfg, "track.mortar.width", "m"),
        subgrade_width=positive(cfg, "track.subgrade.width", "m"),
    )


def vehicle(cfg):
    """``(Vehicle, contact law)`` or ``(MovingLoads, None)`` from ``cfg.vehicle``."""
    kind = choice(cfg, "vehicle.type", get_args(VehicleType))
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
    cars = count(cfg, "vehicle.cars", 1)
    if cars > MAX_CARS:
        raise ConfigError("vehicle.cars", cars, f"must be in 1..{MAX_CARS}")
    car_length = positive(cfg, "vehicle.car_length", "m")
    span = 2.0 * (values["lb"] + values["lw"])
    if cars > 1 and car_length <= span:
        raise ConfigError(
            "vehicle.car_length",
            car_length,
            f"must exceed the car's wheel span 2 (lb + lw) = {span:g} m",
        )
    coupler = [positive(cfg, f"vehicle.coupler_{n}", u, allow_zero=True)
               for n, u in (("k", "N/m"), ("c", "N s/m"))]  # fmt: skip
    law = choice(cfg, "vehicle.contact.law", get_args(ContactLaw))
    if law == "hertz":
        tread = choice(cfg, "vehicle.contact.tread", tuple(TREADS))
        contact = HertzContact.from_wheel(positive(cfg, "vehicle.contact.radius", "m"), tread)
    else:
        contact = LinearContact(positive(cfg, "vehicle.contact.kc", "N/m"))
    return train(HalfCarParams(**values), cars, car_length, *coupler), contact


def build(cfg) -> tuple[Model, Plan]:
    """The model and its time-stepping plan from ``cfg`` (speed, track, vehicle, mesh,
    simulation window, time step), checked."""
    V = positive(cfg, "speed_kmh", "km/h") / 3.6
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
    span = float(positions.max() - positions.min())
    reach = max(abs(positions.min()), abs(positions.max()))
    margin = positive(cfg, "track.mesh.margin", "m")
    if margin < MIN_MARGIN:
        raise ConfigError("track.mesh.margin", margin, f"must be >= {MIN_MARGIN:g} m")
    if _get(cfg, "track.mesh.length") is None:
        length = 2.0 * (reach + margin)
    else:
        length = positive(cfg, "track.mesh.length", "m")
    needed = 2.0 * (reach + MIN_MARGIN)
    if length < needed:
        raise ConfigError(
            "track.mesh.length",
            length,
            f"the domain is shorter than the vehicle (wheels span {span:g} m about r = 0): "
            f"must be >= {needed:g} m",
        )
    nodes = mesh(cfg, positions, length, params.pad_spacing)
    x_start = finite(cfg, "simulation.x_start", "m")
    track = Track(params, nodes, V, x_start)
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
        count(cfg, "solver.steps_per_pad", 1),
    )
    if cfg.solver.steps_per_pad > MAX_PHASES:
        raise ConfigError(
            "solver.steps_per_pad", cfg.solver.steps_per_pad, f"must be in 1..{MAX_PHASES}"
        )
    if plan.n_phases > MAX_PHASES:
        period = params.pad_spacing / V
        raise ConfigError(
            "solver.dt_max",
            cfg.solver.dt_max,
            f"needs {plan.n_phases} pad phases of T_p = {period:.4g} s, more than the "
            f"{MAX_PHASES} the plan can hold: must be >= {period / MAX_PHASES:.3g} s",
        )
    return model, plan


def mesh(cfg, anchors, length: float, pad_spacing: float) -> np.ndarray:
    """Node coordinates (m) of ``track.mesh`` with a node at every anchor (wheel or load)."""
    le = positive(cfg, "track.mesh.element_length", "m")
    if le > pad_spacing:
        raise ConfigError(
            "track.mesh.element_length", le, f"must be <= track.pad.spacing = {pad_spacing} m"
        )
    if choice(cfg, "track.mesh.grading", get_args(Grading)) == "uniform":
        return build_mesh(anchors, length, le)
    zone = positive(cfg, "track.mesh.fine_zone", "m", allow_zero=True)
    growth = _get(cfg, "track.mesh.growth")
    if not 1.0 < growth <= 2.0:
        raise ConfigError("track.mesh.growth", growth, "must be in (1, 2]")
    coarse = _get(cfg, "track.mesh.coarse_length")
    if not le <= coarse <= pad_spacing:
        raise ConfigError(
            "track.mesh.coarse_length",
            coarse,
            f"must be in [track.mesh.element_length, track.pad.spacing] = [{le:g}, "
            f"{pad_spacing:g}] m (an element holds at most one pad)",
        )
    return graded_mesh(anchors, length, le, zone, growth, float(coarse))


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
            stacklevel=4,
        )


# -- solver, statistics, description -----------------------------------------------------
def solver(cfg, plan: Plan) -> Solver:
    """``solver.*`` (``dt_max`` was checked with the plan)."""
    return Solver(
        dt_max=float(cfg.solver.dt_max),
        steps_per_pad=int(cfg.solver.steps_per_pad),
        newton_tol=positive(cfg, "solver.newton_tol", "-"),
        newton_max_iter=count(cfg, "solver.newton_max_iter", 1),
        batch_size=count(cfg, "solver.batch_size", 1),
        lanes=count(cfg, "solver.lanes", 1),
        threads=count(cfg, "solver.threads", 0),
        arch=choice(cfg, "solver.arch", get_args(Arch)),
        precision=choice(cfg, "solver.precision", get_args(Precision)),
        diagonals=choice(cfg, "solver.diagonals", get_args(Diagonals)),
    )


def statistics(cfg) -> Statistics:
    """``statistics.*``, range-checked."""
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
    return Statistics(
        float(s.confidence),
        int(s.bootstrap),
        tuple(float(x) for x in s.unloading_limits),
        tuple(float(x) for x in s.return_periods),
    )


def describe(cfg) -> tuple[str, ...]:
    """The scenario of ``cfg`` in a few Markdown bullet lines (for reports)."""
    t, irr = cfg.track, cfg.irregularity
    spectrum = irr.type + (f", {irr.percentile:g} %" if irr.type == "chinese" else "")
    if irr.get("amplitudes") == "gaussian":
        spectrum += ", Gaussian amplitudes"
    return (
        f"- speed {cfg.speed_kmh:g} km/h; seed {cfg.seed}, "
        f"common random numbers {'on' if cfg.crn else 'off'}",
        f"- pads {t.pads}, k1 = {t.pad.k:.4g} N/m, c1 = {t.pad.c:.4g} N s/m; "
        f"mortar k2 = {t.mortar.k:.4g} N/m^2, c2 = {t.mortar.c:.4g} N s/m^2; "
        f"subgrade k3 = {t.subgrade.k:.4g} N/m^2, c3 = {t.subgrade.c:.4g} N s/m^2",
        f"- irregularity: {spectrum}; {cfg.simulation.travel:g} m recorded after "
        f"{cfg.simulation.lead_in:g} m lead-in",
    )


# -- the irregularity --------------------------------------------------------------------
def irregularity_source(cfg):
    """The configured irregularity (``cfg.irregularity``, or that node itself): a
    :class:`RandomIrregularity`, a :class:`MeasuredIrregularity`, or None for ``none``."""
    root = cfg if "irregularity" in cfg else {"irregularity": cfg}
    irr = root["irregularity"]
    kind = choice(root, "irregularity.type", get_args(IrregularityType))
    if kind == "none":
        return None
    if kind in ("tabulated", "measured"):
        if not irr.path:
            raise ConfigError("irregularity.path", irr.path, "a CSV file is required")
        if not Path(irr.path).is_file():
            raise ConfigError("irregularity.path", irr.path, "file not found")
    if kind == "measured":
        dx = positive(root, "irregularity.dx", "m")
        return MeasuredIrregularity(MeasuredProfile.from_csv(irr.path), dx)
    if kind == "tabulated":
        spectrum = TabulatedSpectrum.from_csv(irr.path)
    else:
        spectrum = _spectrum(irr, kind)
    lam = list(irr.band)
    if len(lam) != 2 or not 0 < lam[0] < lam[1]:
        raise ConfigError(
            "irregularity.band", lam, "must be [lambda_min, lambda_max] m, 0 < min < max"
        )
    f_lo, f_hi = 1.0 / lam[1], 1.0 / lam[0]
    v_lo, v_hi = spectrum.valid
    if f_lo < v_lo * (1 - 1e-9) or f_hi > v_hi * (1 + 1e-9):
        raise ConfigError(
            "irregularity.band",
            lam,
            f"{spectrum.name} is valid for wavelengths {1 / v_hi:g}-{1 / v_lo:g} m",
        )
    if irr.method not in METHODS:
        raise ConfigError("irregularity.method", irr.method, f"must be one of {', '.join(METHODS)}")
    if irr.rule not in RULES:
        raise ConfigError("irregularity.rule", irr.rule, f"must be one of {', '.join(RULES)}")
    amplitudes = irr.get("amplitudes", "fixed")
    if amplitudes not in AMPLITUDES:
        raise ConfigError(
            "irregularity.amplitudes", amplitudes, f"must be one of {', '.join(AMPLITUDES)}"
        )
    dx = check_dx(irr.dx, f_hi)
    return RandomIrregularity(spectrum, (f_lo, f_hi), dx, irr.method, irr.rule, amplitudes)


def _spectrum(irr, kind: str):
    if irr.component not in COMPONENTS:
        raise ConfigError(
            "irregularity.component", irr.component, f"must be one of {', '.join(COMPONENTS)}"
        )
    if kind == "chinese":
        if not 0.0 < irr.percentile < 100.0:
            raise ConfigError("irregularity.percentile", irr.percentile, "must be in (0, 100) %")
        return ChineseSpectrum.create(irr.component, float(irr.percentile))
    if kind == "fra":
        if irr.track_class not in range(1, 7):
            raise ConfigError("irregularity.track_class", irr.track_class, "must be 1..6")
        if irr.component not in ("vertical", "alignment"):
            raise ConfigError(
                "irregularity.component", irr.component, "FRA spectra: vertical or alignment"
            )
        return FraSpectrum.create(int(irr.track_class), irr.component)
    return GermanSpectrum.create(kind.split("_")[1], irr.component)
