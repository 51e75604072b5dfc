"""The one gate between a composed config and the code: a typed, frozen :class:`Scenario`.

    scenario = Scenario.from_config(cfg)

checks every value (:func:`tmem.config.checked`: each key against the schema's type,
choices and range; then what :mod:`tmem.build` checks across keys; a
:class:`~tmem.errors.ConfigError` names the key, the value and the valid range) and
builds the SI objects the rest of the package takes: the model, the time-stepping plan,
the irregularity source (its spectrum or file read once), the solver and statistics
settings. Nothing below this module reads a config. :class:`Outputs` is the part a
study's summary, report and recording need, which a stored config gives without the
model or the irregularity files (``python -m tmem.summarise``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from tmem.build import build, check_ramp, irregularity_source
from tmem.config import (
    SolverConfig,
    StatisticsConfig,
    TmemConfig,
    check_values,
    checked,
    typed,
)
from tmem.errors import ConfigError, TmemError
from tmem.grid import stream_seed
from tmem.irregularity import MeasuredIrregularity, RandomIrregularity
from tmem.model import Model
from tmem.parameters import check_critical_speed, check_damping
from tmem.solve.plan import Plan
from tmem.uncertain import Uncertain, draw, parse

#: A law's quantile the gate checks against the critical speed, and its ``1 -`` quantile
#: (the largest draw) against the damping the mesh resolves (a draw beyond either: one
#: in 1e9 realisations, stopped on its own by its physical bounds).
SOFTEST_QUANTILE = 1e-9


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
    arch: str
    precision: str
    diagonals: str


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
    def of(cls, c: TmemConfig) -> Outputs:
        """The outputs of a checked config (:func:`tmem.config.checked`)."""
        return cls(statistics(c.statistics), describe(c))

    @classmethod
    def stored(cls, run_dir) -> Outputs:
        """The outputs of the config stored in ``run_dir`` (checked against the schema's
        types; of its values only ``statistics.*``, which a rebuild may change: the
        others were checked when the study ran, and interpolations stay text)."""
        from tmem.config import validated
        from tmem.store import read_config

        path = Path(run_dir) / "config.yaml"
        cfg = validated(read_config(run_dir), str(path))
        try:
            c = typed(cfg)
            check_values(c.statistics, "statistics.")
            return cls.of(c)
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
    engine: str
    n_realisations: int
    first_realisation: int
    seed: int
    crn: bool
    record: tuple[int, ...]
    frames: int
    config: dict
    uncertain: tuple[Uncertain, ...] = ()

    @classmethod
    def from_config(cls, cfg: DictConfig) -> Scenario:
        """Check ``cfg`` (a composed config) and build its scenario; a key that no part of
        tmem reads is refused (:func:`tmem.config.check_keys`). A study kind that sets
        values of the config (a Sobol sample's parameters) sets them before:
        :func:`tmem.studies.scenario`."""
        c = checked(cfg)
        model, plan = build(c)
        irr = irregularity_source(c.irregularity)
        n, first, record = c.n_realisations, c.first_realisation, tuple(c.record)
        if any(not first <= r < first + n for r in record):
            shard = "; a shard records its own, record=[] for none" if first else ""
            raise ConfigError(
                "record", list(record),
                f"each must be a realisation of the study, {first}..{first + n - 1}{shard}",
            )  # fmt: skip
        if model.n_wheels and irr is not None:
            check_ramp(plan)
        uncertain = parse(c.uncertain)
        if any(u.key.startswith("vehicle.") for u in uncertain) and model.vehicle is None:
            raise ConfigError("uncertain.vehicle", c.uncertain["vehicle"],
                              "the vehicle is moving loads, with no such keys")  # fmt: skip
        softest = {u.key: float(u.distribution.ppf(SOFTEST_QUANTILE))
                   for u in uncertain if u.key.startswith("track.")}  # fmt: skip
        if softest:  # (the nominal track's the build checked)
            check_critical_speed(model.track.params, plan.speed, softest, "uncertain.",
                                 f"its {SOFTEST_QUANTILE:g} quantile")  # fmt: skip
        largest = {u.key: float(u.distribution.ppf(1 - SOFTEST_QUANTILE)) for u in uncertain
                   if u.key.startswith("track.") and u.key.endswith(".c")}  # fmt: skip
        check_damping(model, plan.speed, largest, "uncertain.",
                      f"its 1 - {SOFTEST_QUANTILE:g} quantile")  # fmt: skip
        scenario = cls(
            model=model,
            plan=plan,
            irregularity=irr,
            solver=solver(c.solver),
            outputs=Outputs.of(c),
            engine=c.engine,
            n_realisations=n,
            first_realisation=first,
            seed=c.seed,
            crn=c.crn,
            record=record,
            frames=c.frames,
            config=OmegaConf.to_container(cfg, resolve=True),
            uncertain=uncertain,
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

    def parameters(self, seed: int, realisations):
        """Each realisation's own values of the uncertain keys, a row per realisation
        (None: nothing uncertain): drawn from ``(seed, i)`` with its profile."""
        return draw(self.uncertain, seed, realisations) if self.uncertain else None

    def profile(self, realisation: int):
        """The profile of one realisation outside a sweep (stream ``(seed, realisation)``
        under common random numbers)."""
        return self.profiles(self.stream({}), [realisation])[0]


# -- solver, statistics, description -----------------------------------------------------
def solver(s: SolverConfig) -> Solver:
    """``solver.*``."""
    return Solver(**{name: getattr(s, name) for name in Solver.__dataclass_fields__})


def statistics(s: StatisticsConfig) -> Statistics:
    """``statistics.*``."""
    return Statistics(
        float(s.confidence),
        int(s.bootstrap),
        tuple(float(x) for x in s.unloading_limits),
        tuple(float(x) for x in s.return_periods),
    )


def describe(c: TmemConfig) -> tuple[str, ...]:
    """The scenario of ``c`` in a few Markdown bullet lines (for reports)."""
    t, irr = c.track, c.irregularity
    spectrum = irr.type + (f", {irr.percentile:g} %" if irr.type == "chinese" else "")
    if irr.amplitudes == "gaussian":
        spectrum += ", Gaussian amplitudes"
    laws = parse(c.uncertain)
    uncertain = [f"- uncertain, each realisation its own: {u.text()}" for u in laws]
    drawn = {u.key for u in laws}

    def value(layer: str, v: str, unit: str) -> str:
        """A support value as the report states it (an uncertain one by its law, below)."""
        x = getattr(getattr(t, layer), v)
        return "uncertain" if f"track.{layer}.{v}" in drawn else f"{x:.4g} {unit}"

    return (
        f"- speed {c.speed_kmh:g} km/h; seed {c.seed}, "
        f"common random numbers {'on' if c.crn else 'off'}",
        f"- pads {t.pads}, k1 = {value('pad', 'k', 'N/m')}, c1 = {value('pad', 'c', 'N s/m')}; "
        f"mortar k2 = {value('mortar', 'k', 'N/m^2')}, c2 = {value('mortar', 'c', 'N s/m^2')}; "
        f"subgrade k3 = {value('subgrade', 'k', 'N/m^2')}, "
        f"c3 = {value('subgrade', 'c', 'N s/m^2')}",
        f"- irregularity: {spectrum}; {c.simulation.travel:g} m recorded after "
        f"{c.simulation.lead_in:g} m lead-in",
        *uncertain,
    )
