"""A study: ``n_realisations`` of one scenario in batches, stored as they finish, then
summarised (SPEC 7 statistics), reported and recorded."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from tmem import stats
from tmem.errors import ConfigError, ConvergenceError, TmemError
from tmem.metrics import metric_names, unphysical, value_range
from tmem.parameters import lane_models
from tmem.scenario import Outputs, Scenario, Solver, Statistics
from tmem.store import ID_COLUMNS, Store, check_compatible, existing_ancestor, metric_columns

#: Bytes per stored value while a study is summarised: float64, held about four times
#: over (the batches read, their concatenation, the sorted rows, the written table).
SUMMARY_BYTES_PER_VALUE = 4 * 8
#: Disk taken by one batch file beyond its rows, and by a row in the batch file and again
#: in ``realisations.parquet`` (parquet with 25 columns, measured: 17 KB and 240 B).
BATCH_FILE_BYTES = 16 * 1024
ROW_DISK_BYTES = 2 * 256


@dataclass(frozen=True)
class BatchPlan:
    """Realisations ``first .. first + n - 1`` in consecutive batches of ``size``, made on
    demand."""

    n: int
    size: int
    first: int = 0

    @property
    def n_batches(self) -> int:
        return -(-self.n // self.size)

    def batch(self, k: int) -> list[int]:
        start = self.first + k * self.size
        return list(range(start, min(start + self.size, self.first + self.n)))

    def count(self, batches) -> int:
        """Realisations in the batches ``batches`` (indices)."""
        return sum(min(self.size, self.n - k * self.size) for k in batches)


@contextmanager
def newton_keys(solver: Solver):
    """Name the config keys that govern Newton when it does not converge."""
    try:
        yield
    except ConvergenceError as err:
        raise ConvergenceError(
            f"solver.newton_max_iter={solver.newton_max_iter}: {err}; raise it, or "
            "lower solver.dt_max"
        ) from None


#: The last batched engine built, kept for the next scenario of its shape: Taichi compiles
#: the kernels of every new engine anew (2-10 s on 2 cores), and a sweep's points or a
#: sensitivity study's samples differ in values only (``BatchedEngine.load``).
_LAST_ENGINE: dict = {}


def batched_engine(scenario: Scenario, n: int, record, profile, models=None, per_block=False):
    """A :class:`~tmem.solve.batched.BatchedEngine` of ``scenario`` for ``n`` realisations
    at a time (at most ``solver.batch_size``) on the sample grid of ``profile`` (None:
    smooth): the last one built, holding this scenario's model (``models``: one per
    realisation of the next run, each lane its own; ``per_block``: each block's lanes
    one model, held once), if it has the same shape and settings (it may record other
    realisations, as many). Valid until the next call (which may hand it to another
    scenario). The engine's kind is the caller's choice, never the batch's: a
    realisation's numbers must not depend on which others share its batch."""
    from tmem.solve.batched import BatchedEngine

    s = scenario.solver
    settings = dict(
        batch_size=-(-min(s.batch_size, n) // s.lanes) * s.lanes,  # whole blocks, as built
        lanes=s.lanes,
        threads=s.threads or None,
        arch=s.arch,
        precision=s.precision,
        diagonals=s.diagonals,
        newton_tol=s.newton_tol,
        max_iter=s.newton_max_iter,
        record=tuple(sorted(set(record))),
        frames=scenario.frames,
        profile_grid=None if profile is None else profile.grid,
        per_lane=models is not None,
        per_block=per_block,
    )
    # The engine serves any realisations to record, as many as it was built with.
    key = (scenario.plan, tuple({**settings, "record": len(settings["record"])}.items()))
    engine = _LAST_ENGINE.get(key)
    if engine is not None:
        try:
            if models is not None:
                engine.load(models)
            elif engine.model is not scenario.model:
                engine.load(scenario.model)
            engine.set_record(settings["record"])
            return engine
        except ValueError:
            pass
    close_engine()
    model = scenario.model if models is None else models
    _LAST_ENGINE[key] = BatchedEngine(model, scenario.plan, **settings)
    return _LAST_ENGINE[key]


def close_engine() -> None:
    """Free the engine that :func:`batched_engine` keeps for the next scenario of its
    shape (its fields; the next engine then starts a fresh Taichi program:
    :func:`tmem.solve.runtime.init_taichi`)."""
    for old in _LAST_ENGINE.values():
        old.close()
    _LAST_ENGINE.clear()


def reference_engine(scenario: Scenario, model=None):
    """A :class:`~tmem.solve.reference.ReferenceEngine` of the scenario (of ``model``, one
    of its realisations' own, if given)."""
    from tmem.solve.reference import ReferenceEngine

    s = scenario.solver
    model = scenario.model if model is None else model
    return ReferenceEngine(model, scenario.plan, s.newton_tol, s.newton_max_iter)


class BatchRunner:
    """One engine for a scenario (``scenario.engine``), reused for every batch of
    realisations.

    Realisation ``i`` draws its profile from ``(seed, i)``; ``seed`` defaults to the
    stream of the scenario outside a sweep (see :func:`tmem.grid.stream_seed`). The
    batched engine integrates a batch at once; the reference engine runs its
    realisations one after another, with the same rows and records."""

    def __init__(self, scenario: Scenario, batch_size: int | None = None, seed: int | None = None):
        self.scenario = scenario
        self.seed = scenario.stream({}) if seed is None else int(seed)
        # An engine no larger than the study: 16 realisations need not integrate 64 lanes.
        n = max(scenario.n_realisations, 1)
        self.batch_size = int(batch_size or min(scenario.solver.batch_size, n))
        self.record = list(scenario.record)
        self.engine = None  # the reference engine (the batched one: batched_engine)

    def run(self, realisations, models=None):
        """Integrate up to ``batch_size`` realisations: a :class:`BatchOutput`
        (``models``: one per realisation, see :meth:`run_profiles`; by default each
        realisation's own if some key is uncertain)."""
        realisations = [int(r) for r in realisations]
        profiles = self.scenario.profiles(self.seed, realisations)
        table = self.parameters(realisations)
        if models is None and table is not None:
            models = lane_models(self.scenario, table, len(realisations))
        return self.run_profiles(realisations, profiles, models, inputs=table)

    def parameters(self, realisations):
        """The realisations' own values of the uncertain keys (None: none uncertain)."""
        return self.scenario.parameters(self.seed, realisations)

    def run_profiles(self, labels, profiles, models=None, per_block=False, inputs=None):
        """Integrate up to ``batch_size`` realisations on the given ``profiles``
        (:class:`~tmem.irregularity.Profile`), named ``labels`` (those in ``record`` are
        recorded); ``models``: each realisation's own model (its own parameters,
        :func:`tmem.parameters.lane_models`), or None for the scenario's; ``per_block``:
        the models are a block's each (see :func:`batched_engine`). A realisation whose
        state left physical bounds is refused (:func:`check_physical`; ``inputs``: the
        realisations' own values, a table, to name them)."""
        labels = [int(r) for r in labels]
        with newton_keys(self.scenario.solver):
            if self.scenario.engine == "reference":
                out = self._run_reference(labels, profiles, models)
            else:
                engine = batched_engine(
                    self.scenario, self.batch_size, self.record, profiles[0], models, per_block
                )
                out = engine.run(labels, profiles)
        check_physical(self.scenario, labels, out.metrics, inputs)
        return out

    def run_all(self, realisations, models=None):
        """Any number of realisations, in batches: one :class:`BatchOutput`."""
        from tmem.solve.batched import BatchOutput

        realisations = [int(r) for r in realisations]
        size = self.batch_size
        outs = [
            self.run(realisations[i : i + size], None if models is None else models[i : i + size])
            for i in range(0, len(realisations), size)
        ]
        return BatchOutput(
            [m for out in outs for m in out.metrics],
            {r: res for out in outs for r, res in out.records.items()},
        )

    def _run_reference(self, realisations, profs, models=None):
        from tmem.solve.batched import BatchOutput

        if self.engine is None:
            self.engine = reference_engine(self.scenario)
        frames = self.scenario.frames
        engines = ([self.engine] * len(realisations) if models is None
                   else [reference_engine(self.scenario, m) for m in models])  # fmt: skip
        results = {r: e.run(p, frames if r in self.record else 0)
                   for r, p, e in zip(realisations, profs, engines)}  # fmt: skip
        return BatchOutput(
            [res.metrics for res in results.values()],
            {r: res for r, res in results.items() if r in self.record},
        )

    def irregularity(self, realisation: int):
        """``(x, z, under)`` of one realisation (None: smooth rail): its profile's samples
        ``z`` (m) at ground ``x`` (m), and ``under`` (m, ``[n_frames, n_nodes]``), the
        ramped irregularity under each node at the frame times (NaN where the profile,
        which covers the wheels' path, does not reach)."""
        return self.irregularity_of(self.scenario.profiles(self.seed, [realisation])[0])

    def irregularity_of(self, profile):
        """As :meth:`irregularity` for a given profile (None: smooth rail)."""
        if profile is None or not self.scenario.model.n_wheels:  # moving loads ignore it
            return None
        plan, track = self.scenario.plan, self.scenario.model.track
        t = plan.time(plan.recorded_steps[plan.frame_steps(self.scenario.frames)])
        x = track.x_start + track.nodes[None, :] + plan.speed * t[:, None]
        x_last = profile.x0 + profile.dx * (len(profile.z) - 1)
        inside = (x >= profile.x0) & (x <= x_last)
        under = np.full(x.shape, np.nan)
        under[inside] = profile(x[inside])
        return profile.x, profile.z, plan.ramp_weight(t)[:, None] * under

    def columns(self, point: dict) -> list[str]:
        """The columns of a stored row: grid coordinates, identifiers, metrics."""
        model = self.scenario.model
        inputs = [u.key for u in self.scenario.uncertain]
        return [*point, *ID_COLUMNS, *inputs, *metric_names(model.n_wheels, model.n_cars)]


def check_physical(scenario: Scenario, labels, metrics, inputs=None) -> None:
    """Refuse the first realisation (of ``labels``, with its ``metrics``) whose state
    left physical bounds (:func:`tmem.metrics.unphysical`), in one line that names it,
    the values beyond and its own inputs (``inputs``: a table of them, or None)."""
    model = scenario.model
    static = -model.f_static.sum() / max(len(model.wheel_positions), 1)
    for i, (label, m) in enumerate(zip(labels, metrics)):
        bad = unphysical(m, static)
        if not bad:
            continue
        own = "" if inputs is None else ", ".join(
            f"{k} = {v:.4g}" for k, v in inputs.iloc[i].items()
        )  # fmt: skip
        raise TmemError(
            f"realisation {label}{f' ({own})' if own else ''} left the model's physical "
            f"bounds: {'; '.join(bad)}. The discretisation does not resolve these inputs: "
            "keep them in the ranges of docs/configuration.md"
        )


def check_capacity(scenario: Scenario, run_dir, n_columns: int) -> None:
    """Refuse a study whose rows cannot be summarised in this machine's memory, or
    stored on the disk of ``run_dir``."""
    n = scenario.n_realisations
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    need = n * n_columns * SUMMARY_BYTES_PER_VALUE
    if need > memory / 2:
        most = int(memory / 2 / (n_columns * SUMMARY_BYTES_PER_VALUE))
        raise ConfigError(
            "n_realisations",
            n,
            f"summarising {n} realisations needs about {need / 2**30:.0f} GiB, more than "
            f"half of this machine's {memory / 2**30:.0f} GiB of memory: at most {most} here",
        )
    plan = BatchPlan(n, scenario.solver.batch_size)
    disk_need = plan.n_batches * BATCH_FILE_BYTES + n * ROW_DISK_BYTES
    existing = existing_ancestor(run_dir)
    free = shutil.disk_usage(existing).free
    if disk_need > free:
        raise ConfigError(
            "n_realisations",
            n,
            f"its results need about {disk_need / 2**30:.1f} GiB on disk, more than the "
            f"{free / 2**30:.1f} GiB free under {existing}",
        )


def prepare(scenario: Scenario, run_dir, point: dict | None = None) -> BatchRunner:
    """Every check a study makes before it writes anything beyond those of the scenario:
    a key both uncertain and set to a value (a grid's: the value would not be used), the
    size of the study, the run directory. Returns the runner."""
    point = dict(point or {})
    for u in scenario.uncertain:
        if u.key in point:
            both = f"is uncertain (uncertain.{u.key}): set it one way, not both"
            raise ConfigError(u.key, point[u.key], both)
    runner = BatchRunner(scenario, seed=scenario.stream(point))
    check_capacity(scenario, run_dir, len(runner.columns(point)))
    check_compatible(Path(run_dir), scenario.config)
    return runner


def scene(scenario: Scenario) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """What a recording draws around the records (:meth:`Store.write_scene`): speed (m/s),
    start position, lead-in and wheel (or load) positions (m), the pads' moving-frame
    positions at the frame times, and the configured spectrum over its band."""
    from tmem.irregularity import RandomIrregularity

    model, plan = scenario.model, scenario.plan
    track = model.track
    scene = {
        "speed": float(plan.speed),
        "x_start": float(track.x_start),
        "lead_in": float(plan.lead_in),
        "wheel_positions": [float(r) for r in model.wheel_positions],
        "vehicle": "half car" if model.vehicle is not None else "moving loads",
        "description": list(scenario.outputs.description),
    }
    times = plan.time(plan.recorded_steps[plan.frame_steps(scenario.frames)])
    pads = [(t, r) for t in times for r in track.pad_positions(t)]
    if not track.params.discrete_pads:
        pads = []
    pads = pd.DataFrame(pads, columns=["t", "r"], dtype=float)
    irr = scenario.irregularity
    spectrum = pd.DataFrame(columns=["f", "S"], dtype=float)
    if isinstance(irr, RandomIrregularity) and model.n_wheels:
        f = np.geomspace(*irr.band, 256)
        spectrum = pd.DataFrame({"f": f, "S": irr.spectrum.S(f)})
        scene["spectrum"] = irr.spectrum.name
    return scene, pads, spectrum


def summary_table(rows: pd.DataFrame, point: dict, statistics: Statistics) -> pd.DataFrame:
    """One row per statistic of the job's metrics (:func:`tmem.stats.metric_table`)."""
    values = {}
    for name in metric_columns(rows, point):
        x = rows[name].to_numpy(dtype=float)
        if not np.all(np.isfinite(x)):
            bad = rows.loc[~np.isfinite(x), "realisation"].tolist()
            raise TmemError(f"metric {name} is not finite for realisations {bad[:5]}")
        values[name] = x
    table = stats.metric_table(
        values,
        confidence=statistics.confidence,
        n_boot=statistics.bootstrap,
        unloading_limits=list(statistics.unloading_limits),
        return_periods=list(statistics.return_periods),
        ranges={name: value_range(name) for name in values},
    )
    return pd.DataFrame(table)


def start_study(scenario: Scenario, run_dir, point: dict | None = None):
    """``(runner, store, plan, done)`` of a study about to run (or resume) at grid
    ``point`` in ``run_dir``: everything checked (:func:`prepare`), then its store made
    (config written, a killed run's temporaries gone, the records' scene), its
    :class:`BatchPlan` and the indices of its finished batches."""
    point = dict(point or {})
    runner = prepare(scenario, run_dir, point)
    store = Store.create(run_dir, scenario.config, point)
    plan = BatchPlan(
        scenario.n_realisations, scenario.solver.batch_size, scenario.first_realisation
    )
    done = store.finished(plan, runner.columns(point), runner.record)
    if runner.record:
        store.write_scene(*scene(scenario))
    return runner, store, plan, done


def run_study(
    scenario: Scenario,
    run_dir,
    point: dict | None = None,
    progress: bool = True,
    report: bool = True,
):
    """Run (or resume) the study of ``scenario`` at grid ``point`` in ``run_dir``; returns
    the summary table. Everything is checked before anything is written to ``run_dir``,
    and a run that fails before its first batch is stored leaves ``run_dir`` as it was.
    ``report``: write the report and the recording too."""
    runner, store, plan, done = start_study(scenario, run_dir, point)
    bar = tqdm(
        total=plan.n,
        initial=plan.count(done),
        unit="realisation",
        disable=not progress,
        desc="tmem",
    )
    try:
        with bar:
            for k in range(plan.n_batches):
                if k in done:
                    continue
                realisations = plan.batch(k)
                store_batch(store, runner, k, realisations, runner.run(realisations))
                bar.update(len(realisations))
    except TmemError:
        store.discard()
        raise
    return write_outputs(run_dir, scenario.outputs, report)


def run_shared(items, progress: bool = True) -> list[pd.DataFrame]:
    """Run (or resume) the studies ``items`` (``[(scenario, run_dir, point)]``, each
    stored as :func:`run_study` stores it at its grid ``point``, without a report) in
    shared engine batches: those of one engine shape (plan and solver settings) pack
    their batches, each padded to whole blocks with copies of its last realisation, into
    engine batches of ``solver.batch_size`` lanes, a block holding its study's model
    once (``BatchedEngine(per_block=True)``). A study's numbers are the same whichever
    studies share its batches, or none (a study alone runs the same way). Studies that
    record realisations fill batches of their own (the engine records by realisation
    index). Studies with uncertain inputs (a model per realisation) run by
    :func:`run_study`. Returns each study's summary table."""
    for scenario, run_dir, _ in items:
        if scenario.uncertain:
            raise ValueError(f"{run_dir}: a study with uncertain inputs runs by run_study")
    from tmem.solve.batched import BatchOutput

    started = [(scenario, *start_study(scenario, run_dir, point))
               for scenario, run_dir, point in items]  # fmt: skip
    units = [(s, runner, store, k, plan.batch(k)) for s, runner, store, plan, done in started
             for k in range(plan.n_batches) if k not in done]  # fmt: skip
    # An engine batch of solver.batch_size lanes, or fewer where a shape has fewer.
    capacity = {}
    for s, *_, realisations in units:
        need = capacity.get(_shape(s), 0) + _blocks(s, len(realisations))
        capacity[_shape(s)] = min(need, _capacity(s))
    bar = tqdm(total=sum(plan.n for *_, plan, _ in started),
               initial=sum(plan.count(done) for *_, plan, done in started),
               unit="realisation", disable=not progress, desc="tmem")  # fmt: skip
    try:
        with bar:
            for batch in _shared_batches(units):
                labels, profiles, models, parts = [], [], [], []
                for s, runner, _, _, realisations in batch:
                    own = s.profiles(runner.seed, realisations)
                    n, pad = len(realisations), -len(realisations) % s.solver.lanes
                    labels += [*realisations, *[realisations[-1]] * pad]
                    profiles += [*own, *[own[-1]] * pad]
                    models += [s.model] * (n + pad)
                    parts.append(n + pad)
                s, runner = batch[0][:2]
                engine = BatchRunner(s, batch_size=capacity[_shape(s)], seed=runner.seed)
                out = engine.run_profiles(labels, profiles, models, per_block=True)
                start = 0
                for (_, runner, store, k, realisations), size in zip(batch, parts):
                    n = len(realisations)
                    records = {r: out.records[r] for r in realisations if r in out.records}
                    own = BatchOutput(out.metrics[start : start + n], records)
                    store_batch(store, runner, k, realisations, own)
                    start += size
                    bar.update(n)
    except TmemError:
        for _, _, store, _, _ in started:
            store.discard()
        raise
    return [write_outputs(run_dir, s.outputs, report=False) for s, run_dir, _ in items]


def _blocks(scenario: Scenario, n: int) -> int:
    """Lanes of ``n`` realisations in whole blocks."""
    return -(-n // scenario.solver.lanes) * scenario.solver.lanes


def _capacity(scenario: Scenario) -> int:
    """Lanes of a full engine batch: ``solver.batch_size`` in whole blocks."""
    return _blocks(scenario, scenario.solver.batch_size)


def _shape(scenario: Scenario):
    """What studies sharing an engine batch have in common: plan and engine settings."""
    return scenario.plan, scenario.solver, scenario.frames


def _shared_batches(units):
    """The engine batches of :func:`run_shared`'s ``units`` (``(scenario, runner,
    store, k, realisations)``): consecutive units of one engine shape, in order, as
    many as fill ``solver.batch_size`` lanes in whole blocks; a unit that records
    realisations only beside units of its own study."""
    batch, used = [], 0
    for unit in units:
        s, runner, store = unit[:3]
        size = _blocks(s, len(unit[-1]))
        if batch:
            first, first_runner, first_store = batch[0][:3]
            same = _shape(first) == _shape(s)
            alone = (runner.record or first_runner.record) and store is not first_store
            if not same or alone or used + size > _capacity(first):
                yield batch
                batch, used = [], 0
        batch.append(unit)
        used += size
    if batch:
        yield batch


def store_batch(store: Store, runner: BatchRunner, k: int, realisations, out) -> None:
    """Store batch ``k`` of a study: the records and rows of ``out`` (a
    :class:`BatchOutput` of ``realisations``, integrated by ``runner``), each row with
    the store's grid point, its identifiers and its uncertain inputs."""
    for r, result in out.records.items():
        store.write_record(r, result, runner.irregularity(r))
    rows = pd.DataFrame(out.metrics)
    inputs = runner.parameters(realisations)
    if inputs is not None:
        rows = pd.concat([inputs, rows], axis=1)
    rows.insert(0, "seed", runner.seed)
    rows.insert(0, "realisation", realisations)
    for i, (key, value) in enumerate(store.point.items()):
        rows.insert(i, key, value)
    store.write_batch(k, rows)


def write_outputs(run_dir, outputs: Outputs | None = None, report: bool = True) -> pd.DataFrame:
    """Summary, report and recording (with ``report``) of the stored rows of ``run_dir``
    (by its stored config unless ``outputs`` is given); returns the summary. Rebuilds
    everything but the batches and the stored config."""
    from tmem.report import write_study_report
    from tmem.viz.recording import write_study_recording

    outputs = Outputs.stored(run_dir) if outputs is None else outputs
    store = Store.open(run_dir)
    point = store.point
    rows = store.rows()
    if rows.empty:
        raise TmemError(f"{run_dir}: no finished batch to summarise")
    summary = summary_table(rows, point, outputs.statistics)
    store.write_results(rows, summary)
    if report:
        records = store.recorded()
        write_study_report(run_dir, rows, summary, point, outputs, records)
        confidence = outputs.statistics.confidence
        write_study_recording(run_dir, rows, summary, point, confidence)
    return summary
