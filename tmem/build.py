"""The physics of a scenario from its checked config (:func:`tmem.config.checked`, the
schema's dataclasses; never a ``DictConfig``): the track, the vehicle and its contact,
the mesh, the time-stepping plan and the irregularity source, all in SI units.

Each key's own range was checked with the schema; what is checked here depends on
several keys or on what they build (a mesh shorter than the train, a speed above the
track's critical speed, a band outside the spectrum's), and raises a one-line
:class:`~tmem.errors.ConfigError` naming the key.
"""

from __future__ import annotations

import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np

from tmem.config import (
    DT_RESOLVED,
    MAX_PHASES,
    MIN_MARGIN,
    HalfCarConfig,
    IrregularityConfig,
    LayerConfig,
    MeshConfig,
    MovingLoadConfig,
    TmemConfig,
    TrackConfig,
)
from tmem.errors import ConfigError, TmemError, TmemWarning
from tmem.irregularity import (
    ChineseSpectrum,
    FraSpectrum,
    GermanSpectrum,
    MeasuredIrregularity,
    MeasuredProfile,
    RandomIrregularity,
    TabulatedSpectrum,
    check_dx,
)
from tmem.model import Model
from tmem.model.beam import Section
from tmem.model.contact import HertzContact, LinearContact
from tmem.model.dispersion import critical_speed
from tmem.model.track import Support, Track, TrackParams, build_mesh, graded_mesh
from tmem.model.vehicle import HalfCarParams, MovingLoads, train
from tmem.solve.plan import Plan


def section(layer: LayerConfig, key: str, euler_bernoulli: bool) -> Section:
    """The beam section of ``layer`` (``key``: its config key, for errors): its area and
    inertia, or those of its trapezoid."""
    if layer.area is not None or layer.inertia is not None:
        missing = "inertia" if layer.inertia is None else "area" if layer.area is None else ""
        if missing:
            raise ConfigError(f"{key}.{missing}", None, "give both area and inertia")
        area, inertia = layer.area, layer.inertia
    else:
        a, b, h = layer.width_top, layer.width_bottom, layer.height
        if None in (a, b, h):
            raise ConfigError(
                key, None, "give area and inertia, or width_top, width_bottom and height (m)"
            )
        area = 0.5 * (a + b) * h
        inertia = h**3 * (a * a + 4 * a * b + b * b) / (36.0 * (a + b))
    E = layer.E
    return Section(layer.rho, area, inertia, E, E / (2.0 * (1.0 + layer.nu)), layer.kappa,
                   euler_bernoulli)  # fmt: skip


def track_params(t: TrackConfig) -> TrackParams:
    """``track.*`` (but the mesh) as :class:`TrackParams`."""
    eb = t.beam == "euler_bernoulli"
    return TrackParams(
        rail=section(t.rail, "track.rail", eb),
        slab=section(t.slab, "track.slab", eb),
        base=section(t.base, "track.base", eb),
        pad=Support(t.pad.k, t.pad.c),
        pad_spacing=t.pad.spacing,
        mortar=Support(t.mortar.k, t.mortar.c),
        subgrade=Support(t.subgrade.k, t.subgrade.c),
        discrete_pads=t.pads == "discrete",
        fixed_ends=t.boundary == "fixed",
        mortar_width=t.mortar.width,
        subgrade_width=t.subgrade.width,
    )


def vehicle(v: HalfCarConfig | MovingLoadConfig):
    """``(Vehicle, contact law)`` or ``(MovingLoads, None)`` from ``vehicle.*``."""
    if isinstance(v, MovingLoadConfig):
        pos, forces = np.asarray(v.positions, dtype=float), np.asarray(v.forces, dtype=float)
        if len(pos) == 0 or len(pos) != len(forces):
            raise ConfigError(
                "vehicle.forces", list(forces), f"needs one force per position ({len(pos)})"
            )
        if len(np.unique(pos)) != len(pos):
            raise ConfigError("vehicle.positions", list(pos), "positions must differ")
        return MovingLoads(pos, forces), None
    if v.lb <= v.lw:
        raise ConfigError("vehicle.lb", v.lb, f"must exceed vehicle.lw = {v.lw} m")
    span = 2.0 * (v.lb + v.lw)
    if v.cars > 1 and v.car_length <= span:
        raise ConfigError(
            "vehicle.car_length", v.car_length,
            f"must exceed the car's wheel span 2 (lb + lw) = {span:g} m",
        )  # fmt: skip
    c = v.contact
    if c.law == "hertz":
        contact = HertzContact.from_wheel(c.radius, c.tread)
    else:
        contact = LinearContact(c.kc)
    params = HalfCarParams(**{f.name: getattr(v, f.name) for f in fields(HalfCarParams)})
    return train(params, v.cars, v.car_length, v.coupler_k, v.coupler_c), contact


def build(c: TmemConfig) -> tuple[Model, Plan]:
    """The model and its time-stepping plan (speed, track, vehicle, mesh, simulation
    window, time step)."""
    V = c.speed_kmh / 3.6
    params = track_params(c.track)
    v_cr = critical_speed(params)
    if not v_cr > 0.0:
        raise TmemError(
            f"track: the critical speed computed from track.* is {v_cr} m/s; a layer's "
            "rho, E, area or inertia is outside its physical range"
        )
    if V >= v_cr:
        raise ConfigError(
            "speed_kmh", c.speed_kmh,
            f"must be below the track's critical speed, {v_cr * 3.6:.0f} km/h "
            "(least phase velocity of the smeared, undamped track)",
        )  # fmt: skip
    body, contact = vehicle(c.vehicle)
    positions = body.wheel_positions if contact is not None else body.positions
    span = float(positions.max() - positions.min())
    reach = max(abs(positions.min()), abs(positions.max()))
    m = c.track.mesh
    length = 2.0 * (reach + m.margin) if m.length is None else m.length
    needed = 2.0 * (reach + MIN_MARGIN)
    if length < needed:
        raise ConfigError(
            "track.mesh.length", length,
            f"the domain is shorter than the vehicle (wheels span {span:g} m about r = 0): "
            f"must be >= {needed:g} m",
        )  # fmt: skip
    nodes = mesh(m, positions, length, params.pad_spacing)
    track = Track(params, nodes, V, c.simulation.x_start)
    model = (
        Model(track, vehicle=body, contact=contact)
        if contact is not None
        else Model(track, loads=body)
    )
    for name, (c_max, why) in model.damping_limits(V).items():
        value = getattr(c.track, name).c
        if value > c_max:
            unit = "N s/m per pad" if name == "pad" else "N s/m per metre"
            raise ConfigError(
                f"track.{name}.c", value, f"must be <= {c_max:.3g} {unit} at "
                f"{c.speed_kmh:g} km/h: {why} (docs/configuration.md, valid ranges)",
            )  # fmt: skip
    s = c.simulation
    plan = Plan.build(V, params.pad_spacing, c.solver.dt_max, s.lead_in, s.travel, s.ramp,
                      params.discrete_pads, c.solver.steps_per_pad)  # fmt: skip
    if plan.n_phases > MAX_PHASES:
        period = params.pad_spacing / V
        if period / MAX_PHASES > DT_RESOLVED:  # no step that resolves the wheel would do
            slowest = params.pad_spacing / (MAX_PHASES * c.solver.dt_max) * 3.6
            raise ConfigError(
                "speed_kmh", c.speed_kmh,
                f"too slow: a pad period lasts T_p = {period:.4g} s, {plan.n_phases} steps "
                f"of solver.dt_max = {c.solver.dt_max:g} s, more than the {MAX_PHASES} pad "
                f"phases the plan can hold: must be >= {slowest:.4g} km/h",
            )  # fmt: skip
        raise ConfigError(
            "solver.dt_max", c.solver.dt_max,
            f"needs {plan.n_phases} pad phases of T_p = {period:.4g} s, more than the "
            f"{MAX_PHASES} the plan can hold: must be >= {period / MAX_PHASES:.3g} s",
        )  # fmt: skip
    return model, plan


def mesh(m: MeshConfig, anchors, length: float, pad_spacing: float) -> np.ndarray:
    """Node coordinates (m) of ``track.mesh`` with a node at every anchor (wheel or load)."""
    le = m.element_length
    if le > pad_spacing:
        raise ConfigError(
            "track.mesh.element_length", le, f"must be <= track.pad.spacing = {pad_spacing} m"
        )
    if m.grading == "uniform":
        return build_mesh(anchors, length, le)
    if not le <= m.coarse_length <= pad_spacing:
        raise ConfigError(
            "track.mesh.coarse_length", m.coarse_length,
            f"must be in [track.mesh.element_length, track.pad.spacing] = [{le:g}, "
            f"{pad_spacing:g}] m (an element holds at most one pad)",
        )  # fmt: skip
    return graded_mesh(anchors, length, le, m.fine_zone, m.growth, float(m.coarse_length))


def check_ramp(plan: Plan) -> None:
    """The irregularity must be fully in before the run ends, and its start-up impact
    not recorded: refuse a ramp as long as the run, or no ramp and no lead-in; warn when
    the recording starts during the ramp."""
    run = plan.lead_in + plan.travel
    if plan.ramp >= run:
        raise ConfigError(
            "simulation.ramp", plan.ramp,
            f"must be < simulation.lead_in + simulation.travel = {run:g} m: the "
            "irregularity would never be fully in",
        )  # fmt: skip
    if plan.ramp == 0.0 and plan.lead_in == 0.0:
        raise ConfigError(
            "simulation.ramp", 0.0,
            "must be > 0 when simulation.lead_in = 0: the irregularity would step in at "
            "t = 0 and its impact be recorded (give a ramp, e.g. 10 m, or a lead-in)",
        )  # fmt: skip
    if plan.ramp > plan.lead_in:
        warnings.warn(
            f"simulation.ramp={plan.ramp:g} m exceeds simulation.lead_in={plan.lead_in:g} m: "
            f"the first {plan.ramp - plan.lead_in:g} m recorded see the irregularity "
            "still ramping in",
            TmemWarning,
            stacklevel=4,
        )


# -- the irregularity --------------------------------------------------------------------
def irregularity_source(irr: IrregularityConfig):
    """The configured irregularity (``irregularity.*``): a :class:`RandomIrregularity`, a
    :class:`MeasuredIrregularity`, or None for ``none``."""
    kind = irr.type
    if kind == "none":
        return None
    if kind in ("tabulated", "measured"):
        if not irr.path:
            raise ConfigError("irregularity.path", irr.path, "a CSV file is required")
        if not Path(irr.path).is_file():
            raise ConfigError("irregularity.path", irr.path, "file not found")
    needed = ("dx",) if kind == "measured" else ("band", "dx", "method", "rule", "component")
    for name in needed:
        if getattr(irr, name) is None:
            raise ConfigError(f"irregularity.{name}", None, f"irregularity.type={kind} needs it")
    if kind == "measured":
        return MeasuredIrregularity(MeasuredProfile.from_csv(irr.path), irr.dx)
    spectrum = TabulatedSpectrum.from_csv(irr.path) if kind == "tabulated" else _spectrum(irr)
    lam = list(irr.band)
    if len(lam) != 2 or not 0 < lam[0] < lam[1]:
        raise ConfigError(
            "irregularity.band", lam, "must be [lambda_min, lambda_max] m, 0 < min < max"
        )
    f_lo, f_hi = 1.0 / lam[1], 1.0 / lam[0]
    v_lo, v_hi = spectrum.valid
    if f_lo < v_lo * (1 - 1e-9) or f_hi > v_hi * (1 + 1e-9):
        raise ConfigError(
            "irregularity.band", lam,
            f"{spectrum.name} is valid for wavelengths {1 / v_hi:g}-{1 / v_lo:g} m",
        )  # fmt: skip
    dx = check_dx(irr.dx, f_hi)
    return RandomIrregularity(spectrum, (f_lo, f_hi), dx, irr.method, irr.rule, irr.amplitudes)


def _spectrum(irr: IrregularityConfig):
    """The standard spectrum of ``irregularity.type`` (not tabulated)."""
    if irr.type == "chinese":
        if irr.percentile is None:
            raise ConfigError("irregularity.percentile", None, "in (0, 100) % for chinese")
        return ChineseSpectrum.create(irr.component, float(irr.percentile))
    if irr.type == "fra":
        if irr.track_class is None:
            raise ConfigError("irregularity.track_class", None, "must be 1..6 for fra")
        if irr.component not in ("vertical", "alignment"):
            raise ConfigError(
                "irregularity.component", irr.component, "FRA spectra: vertical or alignment"
            )
        return FraSpectrum.create(int(irr.track_class), irr.component)
    return GermanSpectrum.create(irr.type.split("_")[1], irr.component)
