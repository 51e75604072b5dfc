"""The rare-event study's contract (issue: files, resume, reproducibility, refusals,
merging): subset simulation on the engine, in the tests' tiny shape."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from shapes import TINY

import tmem
from tmem import subset
from tmem.errors import TmemError
from tmem.scenario import Scenario
from tmem.stats import wilson_interval
from tmem.studies import importance, rare_event
from tmem.studies.rare_event import AT_LEAST_HALF, ESTIMATE, Result, load_levels
from tmem.summarise import main as summarise
from tmem.uncertain import values

#: 20 passages a level, two chains: a threshold reached in about three levels.
RARE = [*TINY, "+study=rare_event", "speed_kmh=400", "rare_event.metric=contact_force_max",
        "rare_event.threshold=1.8e5", "rare_event.n_per_level=20"]  # fmt: skip

pytestmark = pytest.mark.xdist_group("rare_event")


def study(run_dir, *overrides, progress=False, report=True):
    """The run's levels table (``rare_event.csv``); its result is ``Result.load``."""
    scenario = Scenario.from_config(tmem.load_config([*RARE, *overrides]))
    return rare_event.run(scenario, run_dir, progress=progress, report=report).table()


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("whole")
    return run_dir, study(run_dir)


def test_a_run_writes_its_files_and_its_answer(whole):
    run_dir, table = whole
    for name in ("rare_event.csv", "samples.parquet", "report.md", "recording.rrd",
                 "figures/exceedance.png", "figures/levels.png"):  # fmt: skip
        assert (run_dir / name).is_file(), name
    last = table.iloc[-1]
    assert bool(last["reached"]) and last["threshold"] == 1.8e5 and len(table) >= 3
    # The answer from the stored evaluations by hand: each level's fraction of states above
    # the next threshold, times the last level's fraction above t.
    samples = pd.read_parquet(run_dir / "samples.parquet")
    levels = subset.run(None, None, 1.8e5, 0.1, 8, levels=_levels(run_dir))
    p = 1.0
    for lv in levels[:-1]:
        p *= np.mean(lv.y > subset.next_threshold(lv, 0.1))
    assert last["probability"] == pytest.approx(p * np.mean(levels[-1].y > 1.8e5), rel=1e-12)
    assert (
        last["evaluations"]
        == len(samples)
        == 20
        + sum(20 - np.count_nonzero(lv.y > subset.next_threshold(lv, 0.1)) for lv in levels[:-1])
    )
    assert len(samples["u"].iloc[0]) == len(levels[0].u[0]) > 100
    # The report states the last row's probability, CoV and interval.
    report = (run_dir / "report.md").read_text()
    assert f"= {last['probability']:.5g}** per passage, CoV {last['cov']:.3f}" in report
    assert f"[{last['ci_low']:.5g}, {last['ci_high']:.5g}]" in report
    # The recording: the two passages, their series named apart, the curve, the levels.
    from test_recording import read_rrd

    data, blueprint = read_rrd(run_dir / "recording.rrd")
    for k in (1, 2):
        force = data[f"/records/{k}/contact_force"]
        assert force["static SeriesLines:names"][0][0] == f"record {k}, wheel 1"
        assert f"/track/{k}/layers/rail" in data
    assert "/exceedance" in data and "/summary" in data
    assert "moving track, the most probable failure" in "\n".join(blueprint)
    # The states a level stored are the evaluations that made them.
    accepted = samples[samples["accepted"]]
    assert set(np.round(levels[-1].y, 6)) <= set(np.round(accepted["y"], 6))


def _levels(run_dir):
    return load_levels(run_dir)


def test_the_result_answers_along_its_curve(whole):
    """``probability(t)`` reads the stored levels: at the run's threshold the table's last
    row; lower, the estimate of the first level that reached it; beyond every level's
    reach, a bound no smaller than the estimate; and it names its most probable failure
    by field, the failure of least |u| among the evaluations."""
    run_dir, table = whole
    result = Result.load(run_dir)
    last = table.iloc[-1]
    answer = result.answer
    assert answer.state == ESTIMATE and answer.probability == last["probability"]
    assert (answer.ci_low, answer.ci_high, answer.evaluations) == (
        last["ci_low"], last["ci_high"], last["evaluations"])  # fmt: skip
    lower = float(table["threshold"].iloc[1])
    levels = [lv for lv in result.levels]
    first = next(i for i, lv in enumerate(levels) if subset.reached(lv, lower, 0.1))
    p, cov = subset.estimate(levels[: first + 1], lower, 0.1)
    assert (result.probability(lower).probability, result.probability(lower).cov) == (p, cov)
    beyond = result.probability(10 * last["threshold"])
    assert beyond.state == "bound" and np.isnan(beyond.probability) and beyond.ci_high > 0
    samples = pd.read_parquet(run_dir / "samples.parquet")
    fails = samples[samples["y"] > 1.8e5]
    norms = np.linalg.norm(np.stack(fails["u"].to_numpy()), axis=1)
    assert result.failure.norm == pytest.approx(norms.min(), rel=1e-12)


def test_the_readmes_python_reads_a_run_that_ended_in_a_bound(whole, monkeypatch):
    """The README's lines on a stored run hold where no passage failed: ``failure`` is
    None there, and the README says so."""
    run_dir, table = whole
    result = Result.load(run_dir)
    beyond = dataclasses.replace(result.settings, threshold=10 * table["threshold"].iloc[-1])
    bound = dataclasses.replace(result, settings=beyond)
    assert bound.answer.state == "bound" and bound.failure is None
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    (code,) = [c for c in re.findall(r"```python\n(.*?)```", readme, re.S) if "Result.load" in c]
    monkeypatch.setattr(Result, "load", classmethod(lambda cls, path: bound))
    exec(code, {})


def test_a_result_of_another_kind_is_named_not_read(whole, tmp_path):
    """``Result.load`` of a plain run, or of the other method's run, says what the folder
    holds in one line."""
    OmegaConf.save(tmem.load_config([]), tmp_path / "config.yaml")
    with pytest.raises(TmemError, match="not a rare-event run .* no rare_event section"):
        Result.load(tmp_path)
    with pytest.raises(TmemError, match="rare_event.method=subset, not mixture"):
        importance.Result.load(whole[0])


def test_an_interrupted_run_resumes_to_the_same_bits_on_one_thread(whole, tmp_path, monkeypatch):
    grow, calls = subset.grow_level, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return grow(*args, **kwargs)

    monkeypatch.setattr(subset, "grow_level", interrupted)
    with pytest.raises(KeyboardInterrupt):
        study(tmp_path, "solver.threads=1")
    assert sorted(p.name for p in (tmp_path / "levels").glob("*.npz")) == [
        "level_00.npz",
        "level_01.npz",
    ]
    monkeypatch.setattr(subset, "grow_level", grow)
    # Its report's passages are left out: they would compile one more one-thread engine.
    resumed = study(tmp_path, "solver.threads=1", report=False)
    # Killed after level 1 and resumed, on one thread: the answer of the whole run on all.
    pd.testing.assert_frame_equal(resumed, whole[1], check_exact=True)
    same = pd.read_parquet(tmp_path / "samples.parquet")
    pd.testing.assert_frame_equal(same, pd.read_parquet(whole[0] / "samples.parquet"))


def test_a_threshold_below_the_median_answers_at_least_half_after_level_0(tmp_path):
    """Level 0 alone answers a threshold on the wrong side of the median: its plain
    fraction beyond it, >= 0.5, stated as such."""
    table = study(tmp_path, "rare_event.threshold=1e4")
    result = Result.load(tmp_path)
    answer = result.answer
    assert len(table) == 1 and answer.state == AT_LEAST_HALF == table["answer"].iloc[-1]
    assert answer.probability == result.levels[0].fraction_above(1e4) >= 0.5
    assert "at least 0.5" in answer.text(result.settings, result.confidence)
    # Level 0 is plain Monte Carlo: its fraction's Wilson interval, within [0, 1].
    first = result.levels[0]
    k = int(np.count_nonzero(first.y > 1e4))
    want = wilson_interval(k, first.n, result.confidence)
    assert (answer.ci_low, answer.ci_high) == want and 0 <= want[0] <= want[1] <= 1


@pytest.mark.parametrize(
    "override, message",
    [
        ("rare_event.metric=speed", "rare_event.metric='speed': must be one of"),
        ("rare_event.threshold=nan", "rare_event.threshold=nan: must be a finite number"),
        ("rare_event.p0=0.6", "rare_event.p0=0.6: must be in (0, 0.5]"),
        ("rare_event.n_per_level=15", "rare_event.n_per_level=15: N p0 = 1.5"),
        ("rare_event.max_levels=0", "rare_event.max_levels=0: must be >= 1"),
        ("irregularity=none", "irregularity='none': a rare-event study needs a random"),
        ("rare_event.method=importance", "rare_event.method='importance': must be one of"),
        ("rare_event.samples=1", "rare_event.samples=1: must be >= 2 (passages)"),
        ("rare_event.method=mixture",
         "rare_event.metric='contact_force_max': rare_event.method=mixture answers "
         "unloading_rate only"),
        ("rare_event.method=mixture rare_event.metric=unloading_rate",
         "irregularity.amplitudes='fixed': rare_event.method=mixture needs gaussian"),
    ],
)  # fmt: skip
def test_bad_rare_event_input_is_one_line(refused, tmp_path, override, message):
    code, out = refused([*RARE, *override.split(), f"hydra.run.dir={tmp_path / 'run'}"])
    assert code == 2 and out.err.startswith(f"tmem: error: {message}"), out.err
    assert len(out.err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


#: The mixture method (rare_event.method=mixture) in the same shape, Gaussian amplitudes,
#: recorded without layer profiles (frames=0: the recording draws no moving track).
MIXTURE = [*TINY, "+study=rare_event", "speed_kmh=400", "irregularity.amplitudes=gaussian",
           "rare_event.method=mixture", "rare_event.threshold=0.9",
           "rare_event.samples=8"]  # fmt: skip


def test_the_mixture_method_writes_a_runs_files_and_resumes(tmp_path, capsys):
    def mixture_run(*overrides, report=True):
        scenario = Scenario.from_config(tmem.load_config([*MIXTURE, *overrides]))
        return rare_event.run(scenario, tmp_path, progress=False, report=report)

    result = mixture_run()
    for name in ("rare_event.csv", "report.md", "recording.rrd", "figures/estimate.png",
                 "mixture/family.npz", "mixture/samples.parquet"):  # fmt: skip
        assert (tmp_path / name).is_file(), name
    table = pd.read_csv(tmp_path / "rare_event.csv")
    samples = pd.read_parquet(tmp_path / "mixture/samples.parquet")
    assert len(table) == 1 and len(samples) == 8
    assert table["evaluations"].iloc[-1] == 64 + 4 * len(importance.SCALES) + 8
    # The answer from the stored samples by hand, their weights from the stored family.
    family = importance.family_of(Scenario.from_config(tmem.load_config(MIXTURE)), result.fit)
    u = np.stack(samples["u"].to_numpy())
    np.testing.assert_allclose(samples["log_weight"], family.log_weight(u), rtol=1e-12)
    w = np.where(samples["y"] > 0.9, np.exp(samples["log_weight"]), 0.0)
    assert table["probability"].iloc[-1] == pytest.approx(w.mean(), rel=1e-12)
    assert table["answer"].iloc[-1] == (ESTIMATE if w.any() else importance.NO_FAILURE)
    from test_recording import read_rrd

    data, blueprint = read_rrd(tmp_path / "recording.rrd")
    assert {"/estimate", "/summary", "/records/2/contact_force"} <= set(data)
    assert "running estimate (log P)" in "\n".join(blueprint)
    # More samples: the stored eight are kept and four more drawn after them (the report
    # and recording left to summarise, which rebuilds them from the stored run).
    more = mixture_run("rare_event.samples=12", report=False)
    assert len(more.samples) == 12
    pd.testing.assert_frame_equal(more.samples.iloc[:8], samples, check_dtype=False)
    # Rebuilt from the stored samples and family, with no engine: the same answer.
    before = (tmp_path / "rare_event.csv").read_text()
    assert summarise([str(tmp_path)]) == 0
    assert (tmp_path / "rare_event.csv").read_text() == before
    assert rare_event.load(tmp_path).answer == more.answer


def test_runs_of_other_seeds_merge_into_one_estimate(whole, tmp_path, capsys):
    run_dir, first = whole
    study(tmp_path / "seed1", "seed=1")
    assert summarise(["--merge", str(tmp_path / "out"), str(run_dir), str(tmp_path / "seed1")]) == 0
    merged = pd.read_csv(tmp_path / "out" / "rare_event.csv")
    p = [first.iloc[-1], pd.read_csv(tmp_path / "seed1" / "rare_event.csv").iloc[-1]]
    combined = merged.iloc[-1]
    # By hand: the mean of the two, its variance the sum of (P_i CoV_i)^2 over 4.
    mean = (p[0]["probability"] + p[1]["probability"]) / 2
    sd = np.hypot(p[0]["probability"] * p[0]["cov"], p[1]["probability"] * p[1]["cov"]) / 2
    assert combined["probability"] == pytest.approx(mean, rel=1e-12)
    assert combined["cov"] == pytest.approx(sd / mean, rel=1e-12)
    assert combined["evaluations"] == p[0]["evaluations"] + p[1]["evaluations"]
    # The same seed twice is not two independent runs.
    assert summarise(["--merge", str(tmp_path / "o2"), str(run_dir), str(run_dir)]) == 2
    assert "share seeds" in capsys.readouterr().err


def test_a_lower_threshold_answers_from_the_stored_levels(whole, tmp_path):
    import shutil

    run_dir = tmp_path / "run"
    shutil.copytree(whole[0], run_dir)
    levels = _levels(run_dir)
    lower = float(np.quantile(levels[1].y, 0.5))  # reached at level 1 or 2, not later
    table = study(run_dir, f"rare_event.threshold={lower}")
    first = next(i for i, lv in enumerate(levels) if subset.reached(lv, lower, 0.1))
    assert len(table) == first + 1 < len(levels)
    p, cov = subset.estimate(levels[: first + 1], lower, 0.1)
    assert table.iloc[-1]["probability"] == p and table.iloc[-1]["cov"] == cov
    # Nothing was evaluated again: the stored levels are the same files.
    assert len(_levels(run_dir)) == len(levels)


def test_a_multirun_over_seeds_is_merged_at_its_end(tmp_path):
    import subprocess
    import sys

    command = [sys.executable, "-m", "tmem.experiment", "-m", *RARE, "seed=0,1",
               f"hydra.sweep.dir={tmp_path}"]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "tmem: 2 rare-event runs merged: P = " in proc.stdout
    merged = pd.read_csv(tmp_path / "rare_event.csv")
    assert merged["run"].tolist()[-1] == "combined" and merged["seed"].tolist()[:2] == [0, 1]
    # The merge again, from the command line, gives the same table.
    assert summarise([str(tmp_path)]) == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "rare_event.csv"), merged)


def test_a_run_directory_of_another_config_is_refused(refused, whole):
    code, out = refused([*RARE, "rare_event.p0=0.2", f"hydra.run.dir={whole[0]}"])
    assert code == 2 and "holds results of a different config" in out.err, out.err


def test_the_chains_move_an_uncertain_input_with_the_profile(tmp_path):
    """With the subgrade uncertain, ``u`` holds one more component: level 0 is the plain
    study's first passages (their drawn values exactly; their responses to 1e-9, the
    profiles synthesised from ``u`` rather than drawn: seen 1e-13), the chains move the
    value with the profile, and the report names the most probable failure's value (the
    design point in parameter space)."""
    law = "+uncertain.track.subgrade.k.lognormal={median:65e6,cov:0.3}"
    run_dir = tmp_path / "run"
    study(run_dir, law, "rare_event.threshold=1.7e5")  # reached in two levels
    levels = load_levels(run_dir)
    scenario = Scenario.from_config(tmem.load_config([*RARE, law]))
    drawn = scenario.parameters(scenario.stream({}), range(20))
    assert values(scenario.uncertain, levels[0].u[:, -1:]).equals(drawn)
    plain = tmem.simulate_batch(scenario, range(20))
    y0 = [m["contact_force_max"] for m in plain.metrics]
    assert levels[0].y == pytest.approx(y0, rel=1e-9)
    span = scenario.profile_span
    assert levels[0].u.shape[1] == scenario.irregularity.dimension(span[1]) + 1
    z = levels[1].candidates[:, -1]
    moved = ~np.isin(np.round(z, 12), np.round(levels[0].u[:, -1], 12))
    assert moved.any()  # a chain's candidate drew its own subgrade
    report = (run_dir / "report.md").read_text()
    assert "The most probable failure's uncertain inputs" in report
    assert "- `track.subgrade.k` = " in report
