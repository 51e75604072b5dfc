"""A study end to end: batches stored as they finish, resumed, summarised."""

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shapes import STUDY, TINY

import tmem
import tmem.summarise
from tmem.errors import TmemError, TmemWarning
from tmem.grid import grid_point, stream_seed
from tmem.scenario import Scenario
from tmem.study import (
    BatchPlan,
    BatchRunner,
    batched_engine,
    close_engine,
    run_study,
    write_outputs,
)


@pytest.mark.slow(reason="65 s; the damaged-batch test resumes in the default run")
def test_study_stores_batches_and_resumes(tmp_path):
    cfg = tmem.load_config([*TINY, "n_realisations=6"])
    summary = run_study(Scenario.from_config(cfg), tmp_path, progress=False)
    batches = sorted((tmp_path / "batches").glob("batch_*.parquet"))
    assert [b.name for b in batches] == ["batch_00000.parquet", "batch_00001.parquet"]
    rows = pd.read_parquet(tmp_path / "realisations.parquet")
    assert rows["realisation"].tolist() == [0, 1, 2, 3, 4, 5]
    assert (rows["seed"] == 0).all()
    assert rows["contact_force_max"].nunique() == 6  # independent profiles
    row = summary.set_index("metric").loc["contact_force_max"]
    values = rows["contact_force_max"]
    assert row["mean"] == pytest.approx(values.mean())
    assert row["ci_low"] < row["mean"] < row["ci_high"]
    assert (tmp_path / "summary.csv").exists() and (tmp_path / "config.yaml").exists()
    # Resume after losing the second batch: only it is recomputed, the rows are the same.
    batches[1].unlink()
    mtime = batches[0].stat().st_mtime_ns
    run_study(Scenario.from_config(cfg), tmp_path, progress=False)
    assert batches[0].stat().st_mtime_ns == mtime
    again = pd.read_parquet(tmp_path / "realisations.parquet")
    pd.testing.assert_frame_equal(again, rows)
    # A realisation's numbers do not depend on the batch it ran in.
    single = tmem.simulate_batch(cfg, [5]).metrics[0]
    assert single["contact_force_max"] == rows.loc[5, "contact_force_max"]


def test_simulate_batch_takes_any_number_of_realisations():
    """More realisations than ``solver.batch_size``: batched internally, each number the
    same as that realisation alone."""
    cfg = tmem.load_config([*TINY, "n_realisations=10", "record=[9]"])
    out = tmem.simulate_batch(cfg, range(10))  # batches of 4: 9 alone in the third
    assert len(out.metrics) == 10 and sorted(out.records) == [9]
    assert out.metrics[9] == tmem.simulate_batch(cfg, range(6, 10)).metrics[3]


def measured_csv(path):
    x = np.arange(-20.0, 60.0, 0.1)
    z = 2e-3 * np.sin(2 * np.pi * x / 3.1) + 1e-3 * np.cos(2 * np.pi * x / 7.3)
    path.write_text("x,z\n" + "".join(f"{a:.3f},{b:.6e}\n" for a, b in zip(x, z)))
    return path


@pytest.mark.parametrize("irregularity", ["chinese", "measured"])
def test_study_rows_agree_between_engines(tmp_path, irregularity):
    """engine=reference runs the study's realisations one by one through the full Newton
    of the reference engine: the same rows as the batched engine, to 1e-9 (their agreement
    on every metric, tests/test_batched.py), and the same records."""
    extra = [f"irregularity={irregularity}", "n_realisations=2", "record=[1]"]
    if irregularity == "measured":
        extra.append(f"irregularity.path={measured_csv(tmp_path / 'profile.csv')}")
    rows = {}
    for engine in ("batched", "reference"):
        cfg = tmem.load_config([*TINY, *extra, f"engine={engine}"])
        run_study(Scenario.from_config(cfg), tmp_path / engine, progress=False)
        rows[engine] = pd.read_parquet(tmp_path / engine / "realisations.parquet")
    batched, reference = rows["batched"], rows["reference"]
    assert list(batched.columns) == list(reference.columns)
    metrics = [c for c in batched.columns if c not in ("realisation", "seed")]
    for name in metrics:
        np.testing.assert_allclose(reference[name], batched[name], rtol=1e-9, atol=1e-15)
    if irregularity == "measured":  # the same profile in every realisation
        assert batched["contact_force_max"].nunique() == 1
    records = [pd.read_parquet(tmp_path / e / "records" / "realisation_00001.parquet")
               for e in ("batched", "reference")]  # fmt: skip
    # Relative to the force's scale: it crosses zero where a wheel lifts off.
    force = records[0]["contact_force_1"]
    np.testing.assert_allclose(records[1]["contact_force_1"], force, rtol=1e-9,
                               atol=1e-9 * force.abs().max())  # fmt: skip


def test_damaged_batch_is_named_and_computed_again(tmp_path):
    cfg = tmem.load_config([*TINY, "n_realisations=10", "record=[9]"])
    run_study(Scenario.from_config(cfg), tmp_path, progress=False)
    clean = pd.read_parquet(tmp_path / "realisations.parquet")
    first, second, last = (tmp_path / "batches" / f"batch_0000{k}.parquet" for k in range(3))
    data = first.read_bytes()
    first.write_bytes(data[: len(data) // 2])  # truncated: no parquet footer
    pd.read_parquet(second).iloc[:2].to_parquet(second)  # readable, rows missing
    (tmp_path / "records" / "realisation_00009.parquet").write_bytes(b"")  # its record lost
    kept = tmp_path / "batches" / "batch_00003.parquet"  # not a batch of this study
    kept.write_bytes(data)
    with pytest.warns(TmemWarning) as caught:
        run_study(Scenario.from_config(cfg), tmp_path, progress=False)
    messages = [str(w.message) for w in caught]
    assert any(str(first) in m and "unreadable (ArrowInvalid)" in m for m in messages)
    assert any(str(second) in m and "realisations 4..7" in m for m in messages)
    assert any(str(last) in m and "record of realisation 9" in m for m in messages)
    assert any(str(kept) in m and "not a batch of this study" in m for m in messages)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "realisations.parquet"), clean)
    # Summarising a damaged store says which file, in one line.
    first.write_bytes(b"PAR1")
    with pytest.raises(TmemError, match=r"batch_00000.parquet: damaged \(ArrowInvalid\)"):
        write_outputs(tmp_path)


def test_engine_kept_for_the_next_scenario_takes_any_vehicle_and_support():
    """A model of another vehicle or train length after a one-car model in one process
    gives what it gives in an engine of its own (a fresh Taichi program, as in a new
    process): the engine kept for the next scenario of its key (plan, settings, profile
    grid) is rebuilt, not handed a model it cannot hold. Each case's kept engine is a
    one-car one built on the case's profile grid, never run. Another support type
    changes the plan's pad phases, so the key: a new engine holds its model."""

    def scenario(*extra):
        return Scenario.from_config(tmem.load_config([*TINY, "irregularity=chinese", *extra]))

    one_car = scenario()
    cases = {
        # The train of tests/test_batched.py (its engine's shape: compiled once).
        "three cars": scenario("vehicle.cars=3", "vehicle.coupler_k=2e6", "vehicle.coupler_c=2e4"),
        "moving loads": scenario("vehicle=moving_load", "vehicle.positions=[0,2.5]",
                                 "vehicle.forces=[70e3,60e3]"),
    }  # fmt: skip
    for name, case in cases.items():
        close_engine()
        fresh = tmem.simulate(case).metrics
        batched_engine(one_car, 1, [0], case.profile(0))
        assert tmem.simulate(case).metrics == fresh, name
    pads = scenario("track.pads=continuous", "track.beam=euler_bernoulli")
    kept = batched_engine(one_car, 1, [0], pads.profile(0))
    engine = batched_engine(pads, 1, [0], pads.profile(0))
    assert engine is not kept and engine.model is pads.model


def test_batch_plan_is_lazy():
    plan = BatchPlan(10**12, 64)  # nothing is built for the batches not asked for
    assert plan.n_batches == 15625000000 and plan.batch(3) == list(range(192, 256))
    assert BatchPlan(10, 4).batch(2) == [8, 9] and BatchPlan(10, 4).count({0, 2}) == 6


def test_engine_is_no_larger_than_the_study():
    # 3 realisations in batches of 64: an engine of 64 would integrate 61 idle lanes.
    small = Scenario.from_config(tmem.load_config(["n_realisations=3", "solver.batch_size=64"]))
    large = Scenario.from_config(tmem.load_config(["n_realisations=100", "solver.batch_size=64"]))
    assert BatchRunner(small).batch_size == 3 and BatchRunner(large).batch_size == 64
    assert BatchRunner(small, batch_size=8).batch_size == 8


def experiment(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "tmem.experiment", *args],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


def rrd_entities(path) -> str:
    """What ``rerun rrd print`` shows of a recording, after ``rerun rrd verify`` passed."""
    rerun = Path(sys.executable).parent / "rerun"
    verify = subprocess.run([rerun, "rrd", "verify", path], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    return subprocess.run([rerun, "rrd", "print", path], capture_output=True, text=True).stdout


def test_default_study_command_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "tmem.experiment", *STUDY, "n_realisations=3",
         "simulation.ramp=1.25", f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    # A questionable input is run, with one line saying why it is questionable.
    warning = [line for line in proc.stderr.splitlines() if line.startswith("tmem: warning:")]
    assert warning == [
        "tmem: warning: simulation.ramp=1.25 m exceeds simulation.lead_in=1 m: the first "
        "0.25 m recorded see the irregularity still ramping in"
    ]
    # Only tmem's files: no Hydra .hydra/ or log.
    assert not (tmp_path / ".hydra").exists() and not (tmp_path / "experiment.log").exists()
    assert "contact_force_max" in proc.stdout and "95 % confidence interval" in proc.stdout
    for metric, unit in (("rail_displacement_max", "m"), ("subgrade_stress_max", "Pa")):
        assert re.search(rf"^{metric}\s+{re.escape(unit)}\s", proc.stdout, re.M), metric
    rows = pd.read_parquet(tmp_path / "realisations.parquet")
    assert len(rows) == 3 and np.isfinite(rows["unloading_rate"]).all()
    summary = pd.read_csv(tmp_path / "summary.csv").set_index("metric")
    assert summary.loc["rail_displacement_max", "mean"] == pytest.approx(
        rows["rail_displacement_max"].mean(), rel=1e-12
    )
    assert "wheel_load_reduction_rate" in summary.index
    report = (tmp_path / "report.md").read_text()
    assert "## Metrics" in report and "figures/histograms.png" in report
    assert all((tmp_path / "figures" / f).stat().st_size > 0
               for f in ("histograms.png", "convergence.png", "realisation_00000.png"))  # fmt: skip
    record = pd.read_parquet(tmp_path / "records" / "realisation_00000.parquet")
    assert list(record.columns[:3]) == ["t", "contact_force_1", "contact_force_2"]
    entities = rrd_entities(tmp_path / "recording.rrd")
    for path in ("records/0/contact_force", "metrics/contact_force_max",
                 "running/contact_force_max", "track/0/layers/rail"):  # fmt: skip
        assert path in entities


def test_grid_point_is_the_physical_overrides():
    cfg = tmem.load_config(
        ["track.subgrade.k=2e7", "irregularity=german_low", "solver.dt_max=1e-4"]
    )
    overrides = ["track.subgrade.k=2e7", "irregularity=german_low", "+sweep=subgrade",
                 "n_realisations=8", "seed=3", "solver.lanes=4", "solver.dt_max=1e-4",
                 "hydra.sweep.dir=x"]  # fmt: skip
    point = grid_point(overrides, cfg)
    assert point == {"track.subgrade.k": 2e7, "irregularity": "german_low",
                     "solver.dt_max": 1e-4}  # fmt: skip
    # Independent streams: a seed per point, reproducible, distinct between points.
    assert stream_seed(3, point, crn=True) == 3
    other = {**point, "track.subgrade.k": 4e7}
    assert stream_seed(3, point, False) == stream_seed(3, dict(point), False)
    assert stream_seed(3, point, False) != stream_seed(3, other, False)


SWEEPS = ["subgrade", "subgrade_damping", "pad_stiffness", "pad_damping", "mortar_stiffness",
          "mortar_damping", "speed", "percentile", "spectrum"]  # fmt: skip


@pytest.mark.parametrize("name", SWEEPS)
def test_sweep_configs_compose(name):
    cfg = tmem.load_config([f"+sweep={name}"])
    assert cfg.speed_kmh == 200.0  # the sweep only sets Hydra's grid


TWO_POINTS = ["+sweep=subgrade", 'hydra.sweeper.params={track.subgrade.k:"20e6,60e6"}', *TINY,
              "n_realisations=3"]  # fmt: skip


LAUNCHER_REASON = "a sweep of its own, 40-60 s; the basic launcher's runs by default"


@pytest.fixture(scope="module")
def basic_sweep(tmp_path_factory):
    """The two-point sweep on Hydra's basic launcher, run once for the tests that read it
    (each run compiles its engine: 30-40 s)."""
    path = tmp_path_factory.mktemp("sweep")
    proc = experiment(*TWO_POINTS, "hydra/launcher=basic", f"hydra.sweep.dir={path}")
    assert proc.returncode == 0, proc.stderr
    return path


@pytest.mark.xdist_group("basic_sweep")  # one worker runs the module fixture once
@pytest.mark.parametrize(
    "launcher",
    [
        "basic",
        *(
            pytest.param(n, marks=pytest.mark.slow(reason=LAUNCHER_REASON))
            for n in ("joblib", "submitit_local")
        ),
    ],  # fmt: skip
)
def test_two_point_sweep_runs_one_study_per_point(tmp_path, launcher, request):
    if launcher == "basic":
        tmp_path = request.getfixturevalue("basic_sweep")
    else:
        proc = experiment(*TWO_POINTS, f"hydra/launcher={launcher}", f"hydra.sweep.dir={tmp_path}")
        assert proc.returncode == 0, proc.stderr
    soft, stiff = (pd.read_parquet(tmp_path / j / "realisations.parquet") for j in ("0", "1"))
    assert len(soft) == len(stiff) == 3
    assert (soft["track.subgrade.k"] == 20e6).all() and (stiff["track.subgrade.k"] == 60e6).all()
    # A softer subgrade deflects the base more, realisation by realisation (same profiles).
    assert (soft["base_displacement_max"] > stiff["base_displacement_max"]).all()
    # The callback's sweep table: one row per grid point with every statistic of the jobs.
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert table["job"].tolist() == [0, 1] and table["track.subgrade.k"].tolist() == [20e6, 60e6]
    job = pd.read_csv(tmp_path / "1" / "summary.csv").set_index("metric")
    assert table.loc[1, "base_displacement_max/ci_high"] == pytest.approx(
        job.loc["base_displacement_max", "ci_high"], rel=1e-12
    )
    assert table.loc[0, "base_displacement_max/mean"] == pytest.approx(
        soft["base_displacement_max"].mean(), rel=1e-12
    )
    assert "track.subgrade.k" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "figures" / "sweep.png").stat().st_size > 0
    assert "sweep/base_displacement_max/all" in rrd_entities(tmp_path / "sweep.rrd")


@pytest.mark.xdist_group("basic_sweep")
def test_summarise_rebuilds_the_sweep_table_from_the_stores(basic_sweep, capsys):
    tmp_path = basic_sweep
    before = pd.read_parquet(tmp_path / "sweep.parquet")
    # The same command again resumes every job (nothing left to compute).
    mtime = (tmp_path / "1" / "batches" / "batch_00000.parquet").stat().st_mtime_ns
    again = experiment(*TWO_POINTS, f"hydra.sweep.dir={tmp_path}")
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "1" / "batches" / "batch_00000.parquet").stat().st_mtime_ns == mtime
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "sweep.parquet"), before)
    for name in ("sweep.parquet", "sweep.csv", "0/summary.parquet", "1/realisations.parquet"):
        (tmp_path / name).unlink()
    # python -m tmem.summarise, in this process.
    assert tmem.summarise.main([str(tmp_path)]) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "sweep.parquet"), before)
    capsys.readouterr()
    assert tmem.summarise.main([str(tmp_path / "nope")]) == 2
    assert "not a directory" in capsys.readouterr().err


def paired_se(a: pd.DataFrame, b: pd.DataFrame, metric: str) -> float:
    """Standard error of the mean difference between two grid points, realisation i of
    one against realisation i of the other (valid with and without common numbers)."""
    d = a[metric].to_numpy() - b[metric].to_numpy()
    return float(d.std(ddof=1) / np.sqrt(d.size))


@pytest.mark.slow(reason="90 s: four studies of 16 realisations")
def test_common_random_numbers_shrink_the_error_of_a_difference(tmp_path):
    """Neighbouring subgrade stiffnesses, 16 realisations each: the irregularity dominates
    the spread of every metric, so sharing it between the points (CRN) cancels most of the
    noise in their difference; independent streams (crn=false) keep all of it."""
    n = 16
    se = {}
    for crn in (True, False):
        rows = []
        for k in (60e6, 70e6):
            point = {"track.subgrade.k": k}
            cfg = tmem.load_config([*TINY, f"n_realisations={n}", f"track.subgrade.k={k}",
                                    f"crn={str(crn).lower()}"])  # fmt: skip
            run_study(Scenario.from_config(cfg), tmp_path / f"{crn}-{k:g}", point, progress=False)
            rows.append(pd.read_parquet(tmp_path / f"{crn}-{k:g}" / "realisations.parquet"))
        same_stream = rows[0]["seed"].iloc[0] == rows[1]["seed"].iloc[0]
        assert same_stream == crn
        se[crn] = {m: paired_se(*rows, m) for m in ("base_displacement_max", "contact_force_max")}
    for metric in se[True]:
        assert se[True][metric] < 0.2 * se[False][metric], (metric, se)


@pytest.mark.slow(reason="65 s; the interrupted-study test resumes in the default run")
def test_killed_job_resumes_to_the_rows_of_an_uninterrupted_run(tmp_path):
    """SIGKILL a job once its first batch is stored; rerunning the command finishes it
    with exactly the rows of a run that was never interrupted."""
    args = [*TINY, "simulation.travel=6", "solver.batch_size=2", "n_realisations=12"]
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    cmd = [sys.executable, "-m", "tmem.experiment", *args, f"hydra.run.dir={killed}"]
    job = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = killed / "batches" / "batch_00000.parquet"
    deadline = time.monotonic() + 300
    while not first.exists() and job.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    job.send_signal(signal.SIGKILL)
    job.wait()
    stored = sorted((killed / "batches").glob("batch_*.parquet"))
    assert first in stored and len(stored) < 6, "the job finished before it could be killed"
    for f in stored:  # what is there is complete
        assert len(pd.read_parquet(f)) == 2
    assert experiment(*args, f"hydra.run.dir={killed}").returncode == 0
    assert experiment(*args, f"hydra.run.dir={clean}").returncode == 0
    pd.testing.assert_frame_equal(
        pd.read_parquet(killed / "realisations.parquet"),
        pd.read_parquet(clean / "realisations.parquet"),
    )
    assert not list(killed.rglob(".*.tmp-*"))


def test_interrupted_study_says_how_to_resume(tmp_path):
    """Ctrl-C (SIGINT) after the first batch: one line saying where the stored batches are
    and how to resume, exit status 130, no traceback; the rerun finishes the study."""
    # Batches of 2 in the tests' tiny shape (its kernels cached), enough of them that the
    # signal comes long before the last.
    args = [*TINY, "solver.batch_size=2", "n_realisations=40", f"hydra.run.dir={tmp_path}"]
    cmd = [sys.executable, "-m", "tmem.experiment", *args]
    # As from a terminal: a test run in the background inherits SIGINT ignored.
    job = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    first = tmp_path / "batches" / "batch_00000.parquet"
    deadline = time.monotonic() + 300
    while not first.exists() and job.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    job.send_signal(signal.SIGINT)
    _, err = job.communicate(timeout=120)
    assert job.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == (
        f"tmem: interrupted; the finished batches are stored in {tmp_path}: rerun the same "
        "command to resume"
    )
    assert experiment(*args).returncode == 0
    assert len(pd.read_parquet(tmp_path / "realisations.parquet")) == 40


def test_ray_launcher_runs_a_two_point_sweep(tmp_path):
    """Only where the heavy ``ray`` extra is installed (not in CI's ``.[test]``)."""
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    proc = experiment(*TWO_POINTS, "hydra/launcher=ray", "solver.threads=1",
                      f"hydra.sweep.dir={tmp_path}")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert table["track.subgrade.k"].tolist() == [20e6, 60e6] and (table["n"] == 3).all()


def test_two_shards_merged_hold_one_runs_results(tmp_path, capsys):
    """One grid point split in two shards (disjoint realisation ranges, own run
    directories), merged by ``tmem.summarise --merge``: every file of one run of all the
    realisations, bit for bit, but the two docs/outputs.md names: ``batches/`` holds the
    shards' batch files (the same rows), and the recording the same data (Rerun stamps
    each chunk with the time it was written, so no two recordings share their bytes)."""
    from test_recording import read_rrd

    # One recorded realisation a study, as most tests' engines: their compiled shape.
    base = [*TINY, "irregularity=chinese", "track.subgrade.k=40e6"]
    whole = tmem.load_config([*base, "n_realisations=4", "record=[1,3]"])
    run_study(Scenario.from_config(whole), tmp_path / "one", progress=False)
    for name, first, record in (("a", 0, "[1]"), ("b", 2, "[3]")):
        cfg = tmem.load_config([*base, "n_realisations=2", f"first_realisation={first}",
                                f"record={record}"])  # fmt: skip
        # (a shard's own report and recording: the merge writes them from its rows)
        run_study(Scenario.from_config(cfg), tmp_path / name, progress=False, report=False)
    assert sorted(pd.read_parquet(tmp_path / "b" / "realisations.parquet")["realisation"]) == [
        2, 3]  # fmt: skip
    merge = ["--merge", str(tmp_path / "m"), str(tmp_path / "b"), str(tmp_path / "a")]
    assert tmem.summarise.main(merge) == 0
    files = {d: {p.relative_to(tmp_path / d).as_posix(): p.read_bytes()
                 for p in (tmp_path / d).rglob("*") if p.is_file()}
             for d in ("m", "one")}  # fmt: skip
    batches = {d: [k for k in files[d] if k.startswith("batches/")] for d in files}
    assert (len(batches["m"]), len(batches["one"])) == (2, 1)
    same = set(files["one"]) - {*batches["one"], "recording.rrd"}
    assert set(files["m"]) == same | {*batches["m"], "recording.rrd"}
    assert {k for k in same if files["m"][k] != files["one"][k]} == set()
    rows = {d: pd.concat([pd.read_parquet(tmp_path / d / k) for k in sorted(batches[d])])
            for d in files}  # fmt: skip
    pd.testing.assert_frame_equal(rows["m"].reset_index(drop=True), rows["one"], check_exact=True)
    stamps = ("rerun.controls.RowId", "RecordingInfo:start_time")
    data = {}
    for d in files:
        entities = read_rrd(tmp_path / d / "recording.rrd")[0]
        data[d] = {(e, c): v for e, cols in entities.items() for c, v in cols.items()
                   if not c.endswith(stamps)}  # fmt: skip
    assert data["m"] == data["one"]
    # Shards that overlap, or of another study, are refused with the reason.
    c = tmem.load_config([*base, "n_realisations=2", "first_realisation=1", "record=[2]"])
    run_study(Scenario.from_config(c), tmp_path / "c", progress=False, report=False)
    capsys.readouterr()
    bad = ["--merge", str(tmp_path / "x"), str(tmp_path / "a"), str(tmp_path / "c")]
    assert tmem.summarise.main(bad) == 2 and "overlap those of" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_run_stored_before_solver_diagonals_loads_and_resumes(tmp_path):
    """A config stored without ``solver.diagonals`` (runs from before the key) reads as
    ``shared``, and a run directory holding it accepts a resume with either value (the
    same bits: tests/test_batched.py)."""
    import yaml
    from omegaconf import OmegaConf

    from tmem.config import validated
    from tmem.store import check_compatible

    plain = OmegaConf.to_container(tmem.load_config([]), resolve=False)
    old = {**plain, "solver": {k: v for k, v in plain["solver"].items() if k != "diagonals"}}
    assert validated(old, "old config.yaml").solver.diagonals == "shared"
    (tmp_path / "batches").mkdir()
    (tmp_path / "batches" / "batch_00000.parquet").write_bytes(b"")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(old))
    for value in ("shared", "per_dof_type"):
        check_compatible(tmp_path, {**plain, "solver": {**plain["solver"], "diagonals": value}})
    with pytest.raises(TmemError, match="different config"):
        check_compatible(tmp_path, {**plain, "speed_kmh": 250.0})
