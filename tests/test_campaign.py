"""The campaign runner: named points of any study kind, run in one process, resumed point
by point, one tidy table back."""

import shutil
from pathlib import Path

import pandas as pd
import pytest
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf
from shapes import TINY

import tmem
import tmem.campaign
from tmem import studies
from tmem.errors import TmemError
from tmem.store import Store
from tmem.studies.campaign import Campaign, run

#: Two plain points and a rare-event one (level 0 only), on the tests' tiny shape.
CAMPAIGN = """
common: [n_realisations=2, "record=[]", frames=0]
reports: false
points:
  soft: [track.subgrade.k=40e6]
  stiff: [track.subgrade.k=80e6]
  rare: [+study=rare_event, rare_event.metric=contact_force_max, rare_event.threshold=1.8e5,
         rare_event.n_per_level=20, rare_event.max_levels=1, speed_kmh=400]
"""

pytestmark = pytest.mark.xdist_group("campaign")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "campaign.yaml"
    path.write_text(CAMPAIGN)
    runs = path.parent / "runs"
    return Campaign.load(path), runs, run(Campaign.load(path), runs, TINY, progress=False)


def test_a_campaign_runs_every_point_into_one_table(campaign):
    _, runs, points = campaign
    table = points.table
    assert table["point"].tolist() == ["soft", "stiff", "rare"]
    assert table["kind"].tolist() == ["plain", "plain", "rare_event"]
    assert (table["seconds"] > 0).all()
    pd.testing.assert_frame_equal(pd.read_csv(runs / "campaign.csv"), table, check_dtype=False)
    # A plain point's columns are its stored summary's statistics, ...
    summary = pd.read_parquet(runs / "soft" / "summary.parquet").set_index("metric")
    soft = table.set_index("point").loc["soft"]
    assert soft["subgrade_stress_max/mean"] == summary.loc["subgrade_stress_max", "mean"]
    # ... a softer subgrade deflects the base more (the same profiles at both points), ...
    stiff = table.set_index("point").loc["stiff"]
    assert soft["base_displacement_max/mean"] > stiff["base_displacement_max/mean"]
    # ... and a rare-event point's is its answer.
    rare = table.set_index("point").loc["rare"]
    assert rare["answer"] in ("estimate", "bound") and rare["evaluations"] == 20
    assert studies.of_run(runs / "rare") is studies.rare_event
    assert len(points.results["soft"].rows()) == 2
    # reports: false: no point wrote a report, a recording or recorded passages.
    assert not list(runs.glob("*/report.md")) and not list(runs.glob("*/recording.rrd"))


def test_a_finished_campaign_is_read_back_and_a_changed_point_refused(campaign, monkeypatch):
    spec, runs, first = campaign
    calls = []
    for kind in (studies.plain, studies.rare_event):
        monkeypatch.setattr(kind, "run", lambda *a, **k: calls.append(a) or pytest.fail("ran"))
    again = run(spec, runs, TINY, progress=False)
    pd.testing.assert_frame_equal(again.table, first.table)
    assert not calls
    monkeypatch.undo()
    # Another subgrade for a point whose directory holds the old one: refused when the
    # campaign is checked, before any point runs (a changed point needs a directory of
    # its own); the stored runs are kept.
    changed = Campaign({"stiff": spec.points["stiff"], "soft": ("track.subgrade.k=30e6",)},
                       spec.common)  # fmt: skip
    mtime = (runs / "stiff" / "summary.parquet").stat().st_mtime_ns
    with pytest.raises(TmemError, match="different config"):
        run(changed, runs, TINY, progress=False)
    assert (runs / "stiff" / "summary.parquet").stat().st_mtime_ns == mtime
    assert Store.open(runs / "soft").rows()["realisation"].tolist() == [0, 1]


def test_a_bad_campaign_is_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("points:\n  a: [record=[]]\n")
    assert tmem.campaign.main([str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "quote an override" in err
    path.write_text("points:\n  a: [speed_kmh=-1]\n")
    assert tmem.campaign.main([str(path), "--runs", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tmem: error: speed_kmh=-1.0: must be > 0")
    assert tmem.campaign.main([str(path), "--only", "b"]) == 2
    assert "each must be one of a" in capsys.readouterr().err


def test_a_campaign_as_a_multirun_of_chunks_gives_the_same_table(campaign, tmp_path, capsys):
    """Two jobs of one point each (Hydra's basic launcher, in this process), then the
    table gathered from the points' stores: the in-process run's, but for the seconds."""
    spec, runs, points = campaign
    path = tmp_path / "campaign.yaml"
    path.write_text(CAMPAIGN)
    argv = [str(path), "--runs", str(tmp_path / "runs"), "--only", "soft,stiff", "--chunks", "2"]
    assert tmem.campaign.main([*argv, *TINY]) == 0
    assert "2 points; the table in" in capsys.readouterr().out
    got = pd.read_csv(tmp_path / "runs" / "campaign.csv").drop(columns="seconds")
    want = points.table[points.table["point"] != "rare"][got.columns]  # no rare-event columns
    pd.testing.assert_frame_equal(got, want.reset_index(drop=True), check_dtype=False)
    assert sorted(p.name for p in (tmp_path / "runs" / ".chunks").iterdir() if p.is_dir()) == [
        "0", "1"]  # fmt: skip


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        ["+study=sobol", "n_realisations=8", "sensitivity.sample=3"],
        ["irregularity=german_low", "irregularity.percentile=10", "speed_kmh=250"],
        ["record=[]", "+uncertain.track.subgrade.k.uniform=[2e7,1e8]", "track.pad.k=4e7"],
        ["vehicle=moving_load", "simulation.travel=10", "seed=5"],
        ["+study=rare_event", "rare_event.p0=0.2", "rare_event.threshold=0.5"],
    ],
)
def test_a_config_set_by_values_equals_hydras_composition(overrides):
    """``load_config`` composes the groups once and sets plain values on a copy (a
    campaign's points differ in values): the same config as Hydra's composition of
    every override, struct flag included; the copy is the caller's own; a value
    Hydra refuses is refused in Hydra's words."""
    from tmem import _compose

    ours, hydras = tmem.load_config(overrides), _compose(overrides, False)
    assert OmegaConf.to_yaml(ours) == OmegaConf.to_yaml(hydras)
    assert OmegaConf.is_struct(ours) and OmegaConf.is_struct(hydras)
    ours.seed = 99
    assert tmem.load_config(overrides).seed == hydras.seed
    with pytest.raises(ConfigCompositionException, match="Could not override 'speed'"):
        tmem.load_config([*overrides, "speed=300"])


@pytest.mark.parametrize("name", ["../escape", "/tmp/abs_escape", "a/b", ".", "..", "a b"])
def test_a_point_named_as_a_path_is_refused(tmp_path, capsys, name):
    """A campaign file is shared data: a point's name is one plain folder name, or the
    point would write outside ``--runs`` (``../x``, ``/tmp/x``) or make nested folders."""
    path = tmp_path / "c.yaml"
    path.write_text(f'points:\n  "{name}": [n_realisations=2]\n')
    assert tmem.campaign.main([str(path), "--runs", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "must be one folder name" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]
    with pytest.raises(TmemError, match="one folder name"):
        Campaign({name: ()})
    Campaign({"band_4-200.v2": ()})  # letters, digits, '-', '_' and '.'


@pytest.mark.parametrize(
    "text, message",
    [
        ("common: n_realisations=16\npoints:\n  a: []\n", "common: 'n_realisations=16' must "
         "be a list of overrides"),
        ("points:\n  a: [hydra.run.dir=/tmp/elsewhere]\n", "points.a='hydra.run.dir=/tmp/"
         "elsewhere': a point runs in RUNS/NAME"),
        ("common: [hydra/launcher=joblib]\npoints:\n  a: []\n", "Hydra's own keys have no "
         "effect there"),
    ],
)  # fmt: skip
def test_a_campaign_file_that_would_be_misread_is_refused(tmp_path, capsys, text, message):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    assert tmem.campaign.main([str(path), "--runs", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_ctrl_c_ends_a_campaign_in_one_line(tmp_path, capsys, monkeypatch):
    path = tmp_path / "c.yaml"
    path.write_text("points:\n  a: [n_realisations=2]\n")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(tmem.campaign, "run", interrupted)
    assert tmem.campaign.main([str(path), "--runs", str(tmp_path / "runs")]) == 130
    err = capsys.readouterr().err.strip()
    assert err == (f"tmem: interrupted; the finished points are stored in {tmp_path / 'runs'}: "
                   "rerun the same command to resume")  # fmt: skip


def test_a_read_only_runs_folder_is_named_and_a_finished_campaign_read(
    campaign, tmp_path, capsys, read_only
):
    """Points to run in a folder that cannot be written: one line before anything runs. A
    finished campaign only reads its runs, so it prints its table from a read-only copy."""
    spec, runs, points = campaign
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN)
    assert tmem.campaign.main([str(path), "--runs", "/proc/tmem-runs", *TINY]) == 2
    err = capsys.readouterr().err.strip()  # (/proc: no file may be made there)
    assert err.startswith("tmem: error: --runs='/proc/tmem-runs': cannot write in /proc (")
    copy = Path(shutil.copytree(runs, tmp_path / "runs"))
    view = read_only(copy)
    assert tmem.campaign.main([str(path), "--runs", str(view), *TINY]) == 0
    out = capsys.readouterr()
    assert "3 points; the table in" in out.out and "tmem:" not in out.err
