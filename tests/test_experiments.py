"""Smoke tests: each study's command with tiny settings (the studies themselves are long)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from shapes import TINY

ROOT = Path(__file__).resolve().parents[1]
#: With the studies' other long runs under ``pytest -m slow``, outside the Quickstart's
#: ``pytest``.
pytestmark = pytest.mark.slow(
    reason="each command builds and compiles its own engines, 45-100 s apiece on 2 cores"
)


def test_thesis_ch7_commands_run_and_resume(tmp_path):
    run = [sys.executable, str(ROOT / "experiments/thesis_ch7/run.py"), "--runs",
           str(tmp_path), "--sweeps", "pad_stiffness", "n_realisations=30", *TINY,
           "record=[]"]  # fmt: skip
    proc = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    analyse = [sys.executable, str(ROOT / "experiments/thesis_ch7/analyse.py"), "--runs",
               str(tmp_path), "--out", str(tmp_path / "out")]  # fmt: skip
    proc = subprocess.run(analyse, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    points = pd.read_csv(tmp_path / "out" / "points.csv")
    assert sorted(points["value"].unique()) == [20e6, 40e6, 60e6, 80e6, 100e6]
    assert (points["n"] == 30).all()
    # A stiffer pad deflects the rail less, realisation by realisation: the claim holds.
    assert "| 7.3.1 | rail displacement decreases as k1 increases |" in proc.stdout
    row = [line for line in proc.stdout.splitlines() if "rail displacement decreases" in line]
    assert row[0].endswith("| confirmed |")
    assert (tmp_path / "out" / "pad_stiffness.png").stat().st_size > 0
    # The same command again has nothing left to compute: every point is read back.
    stored = {p: p.stat().st_mtime_ns for p in tmp_path.glob("*/summary.parquet")}
    again = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and len(stored) == 5
    assert {p: p.stat().st_mtime_ns for p in stored} == stored


def test_validation_wang_command_runs(tmp_path):
    command = [sys.executable, str(ROOT / "experiments/validation_wang/run.py"), "--lead-in",
               "0.5", "--travel", "0.5", "--out", str(tmp_path)]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "results.csv").set_index("model")
    assert len(table) == 5
    # Continuous pads and a smooth rail: a constant contact force, the static load.
    wang = table.iloc[0]
    assert wang["force_1_range_kN"] < 1e-6 * wang["force_1_static_kN"]
    assert (tmp_path / "rail_profile.png").stat().st_size > 0


def test_sensitivity_command_runs_resumes_and_reports(tmp_path):
    """``python -m tmem.sensitivity`` with tiny settings: two parameters (the others set to
    null), N = 2, so 8 samples, run in this process; the analysis; a rerun as a
    multirun on Hydra's basic launcher (a job per sample) finds every sample done and
    gives the same analysis."""
    drop = ",".join(f"track.{k}:null" for k in ("pad.c", "mortar.k", "mortar.c", "subgrade.c"))
    command = [sys.executable, "-m", "tmem.sensitivity", f"sensitivity.parameters={{{drop}}}",
               "sensitivity.n_base=2", "n_realisations=2", *TINY,
               f"hydra.sweep.dir={tmp_path}"]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    samples = pd.read_csv(tmp_path / "samples.csv")
    idx = pd.read_csv(tmp_path / "sensitivity.csv")
    assert list(samples["sample"]) == list(range(8)) and (samples["n"] == 2).all()
    assert sorted(idx["parameter"].unique()) == ["track.pad.k", "track.subgrade.k"]
    assert len(idx) == 6 and (tmp_path / "figures" / "sensitivity.png").stat().st_size > 0
    assert "# tmem sensitivity report" in (tmp_path / "report.md").read_text()
    # Each job ran at its sample's values, and wrote no report of its own.
    job = yaml.safe_load((tmp_path / "5" / "config.yaml").read_text())
    assert job["track"]["pad"]["k"] == samples.loc[5, "track.pad.k"]
    assert job["track"]["subgrade"]["k"] == samples.loc[5, "track.subgrade.k"]
    assert job["track"]["pad"]["c"] == 50e3 and not (tmp_path / "5" / "report.md").exists()
    batches = sorted(tmp_path.glob("*/batches/*.parquet"))
    stamps = [p.stat().st_mtime_ns for p in batches]
    again = subprocess.run([*command, "hydra/launcher=basic"], capture_output=True, text=True,
                           timeout=600, cwd=ROOT)  # fmt: skip
    assert again.returncode == 0 and again.stderr.count("2/2 [") >= 8, again.stderr
    assert [p.stat().st_mtime_ns for p in batches] == stamps and len(batches) == 8
    assert pd.read_csv(tmp_path / "sensitivity.csv").equals(idx)
    compare = [sys.executable, str(ROOT / "experiments/sensitivity/compare.py"), "--runs",
               str(tmp_path), "--out", str(tmp_path / "out")]  # fmt: skip
    proc = subprocess.run(compare, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    ranking = pd.read_csv(tmp_path / "out" / "ranking.csv")
    assert set(ranking["symbol"]) == {"k1", "k3"} and ranking["oat_change"].notna().any()


def test_speed_command_runs(tmp_path):
    command = [sys.executable, str(ROOT / "experiments/speed/run.py"), "--speeds", "200,300",
               "--runs", str(tmp_path / "runs"), "--out", str(tmp_path), "n_realisations=3",
               *TINY, "record=[]"]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "speed.csv")
    assert sorted(table["speed_kmh"].unique()) == [200, 300] and (table["n"] == 3).all()
    # The critical speed is the default track's (about 1,171 km/h; tests/test_dispersion).
    ratio = table.groupby("speed_kmh")["speed_over_critical"].first()
    assert 1100 < 200 / ratio[200] < 1250 and ratio[300] == pytest.approx(1.5 * ratio[200])
    assert (tmp_path / "speed.png").stat().st_size > 0 and "critical speed" in proc.stdout


def test_table_7_1_command_runs(tmp_path):
    command = [sys.executable, str(ROOT / "experiments/table_7_1/run.py"), "--variants",
               "default,point_rule", "--runs", str(tmp_path / "runs"), "--out",
               str(tmp_path), "n_realisations=4", *TINY]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "variants.csv")
    assert len(table) == 2 * 5 and (table["n"] == 4).all()
    assert ((table["rate_low"] <= table["rate"]) & (table["rate"] <= table["rate_high"])).all()
    # The point rule moves the variance of the long waves, not of the ones under 10 m.
    rec = pd.read_csv(tmp_path / "record_length.csv").set_index(["record_m", "rule"])
    assert (
        rec.loc[(256.0, "point"), "var_total_mm2"]
        < 0.7 * rec.loc[(256.0, "integral"), "var_total_mm2"]
    )
    ratio = (
        rec.loc[(256.0, "point"), "var_2_10m_mm2"] / rec.loc[(256.0, "integral"), "var_2_10m_mm2"]
    )
    assert abs(ratio - 1) < 1e-3
    assert (tmp_path / "table_7_1.png").stat().st_size > 0


def test_rare_event_commands_run_and_report(tmp_path):
    """experiments/rare_event/run.py on a 2 m window with 20 passages a level: the brute
    force, the subset runs and the importance sampling, and their tables."""
    command = [sys.executable, str(ROOT / "experiments/rare_event/run.py"), "--runs",
               str(tmp_path), "--out", str(tmp_path), "--n", "20", "--mc", "40", "--is-n",
               "16", "--t-brute", "0.3", "--t-deep", "0.4", "--only",
               "mc_400_short,ss_400_short_b,ss_400_short_deep", "simulation.travel=2",
               *TINY[3:]]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert "## Against brute force (5b)" in proc.stdout and "## The deep tail (5c)" in proc.stdout
    table = pd.read_csv(tmp_path / "is_400_short_deep.csv")
    assert table["shift"].tolist() == ["least", "mean"]
    assert (table["evaluations"] == 16).all() and (table["norm_mu"] > 0).all()
    assert (tmp_path / "results.md").read_text().startswith("# Rare-event results")


def test_train_command_runs(tmp_path):
    """Two train lengths, two speeds, both sweeps with three cars: the tables, the paired
    shortfall of one car and the ranking come out (tiny shapes)."""
    command = [sys.executable, str(ROOT / "experiments/train/run.py"), "--cars", "1,3",
               "--speeds", "200,350", "--runs", str(tmp_path / "runs"), "--out",
               str(tmp_path), "n_realisations=4", *TINY]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "train.csv")
    assert sorted(table["cars"].unique()) == [1, 3] and (table["n"] == 4).all()
    assert {"pad_force_max", "sperling_wz", "subgrade_stress_max"} <= set(table["metric"])
    # A change relative to one car for every speed and metric whose one-car mean is not
    # 0 (on the tests' 2 m window the Sperling index is 0 at 350 km/h: no ride band).
    more = pd.read_csv(tmp_path / "underestimate.csv")
    one = table[(table["cars"] == 1) & (table["mean"] != 0)]
    assert (more["cars"] == 3).all() and np.isfinite(more["more_than_one_car"]).all()
    assert set(zip(more["speed_kmh"], more["metric"])) == set(zip(one["speed_kmh"], one["metric"]))
    ranking = pd.read_csv(tmp_path / "ranking.csv")
    assert list(ranking["sweep"]) == ["subgrade", "pad_stiffness"]
    assert ranking["change_over_range"].notna().all()
    for name in ("train.png", "ranking.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize(
    "experiment, overrides",
    [("mixture", ["--only", "mx_short_045,ss_070", "rare_event.max_levels=3"]),
     ("per_km", ["rare_event.max_levels=2"])],
)  # fmt: skip
def test_rare_event_campaigns_run_and_tabulate(tmp_path, experiment, overrides):
    """experiments/mixture (its rare-event points: the extra rare_event.* keys would be
    refused by its plain one) and experiments/per_km on a 2 m window with a few passages
    a run: every point runs and the analysis writes its table."""
    command = [sys.executable, str(ROOT / f"experiments/{experiment}/run.py"), "--runs",
               str(tmp_path / "runs"), "--out", str(tmp_path), *overrides,
               "simulation.travel=2", "rare_event.samples=8", "rare_event.n_per_level=20",
               *TINY[3:]]  # fmt: skip
    proc = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "results.csv")
    points = overrides[1] if experiment == "mixture" else "km_subset,m20_mixture,m150_mixture"
    assert set(table["point"]) == set(points.split(","))
    assert (tmp_path / "results.md").read_text().startswith("# ")
    if experiment == "mixture":  # the subset run's chains: a row per level after the first
        assert len(pd.read_csv(tmp_path / "chains.csv")) >= 1


def test_uncertain_findings_commands_run(tmp_path):
    """experiments/uncertain/findings.py's means, Sobol and alone parts on the tests'
    window: every case at both speeds, the design of the six values and the irregularity
    at three speeds (N = 2, four realisations a sample), and a subset run of each input
    alone (20 passages a level, the limit 0.95 where the rate is high), tabulated."""
    script = str(ROOT / "experiments/uncertain/findings.py")
    where = ["--runs", str(tmp_path / "runs"), "--out", str(tmp_path)]
    subset = ["rare_event.n_per_level=20", "rare_event.max_levels=2", "rare_event.threshold=0.95"]
    for part, extra in (("means", ["--n", "4"]),
                        ("sobol", ["sensitivity.n_base=2", "n_realisations=4"]),
                        ("alone", ["--quiet", *subset])):  # fmt: skip
        command = [sys.executable, script, "--part", part, *where, *extra, *TINY]
        proc = subprocess.run(command, capture_output=True, text=True, timeout=1800)
        assert proc.returncode == 0, proc.stderr
    means = pd.read_csv(tmp_path / "means.csv")
    assert len(means) == 2 * 6 * 7 and (means["n"] == 4).all()
    nominal = means[means["case"] == "nominal"]
    assert np.allclose(nominal["variance_ratio"].dropna(), 1.0)
    sobol = pd.read_csv(tmp_path / "sobol.csv")
    assert len(sobol) == 3 * 2 * 7 and set(sobol["speed_kmh"]) == {200, 300, 400}
    assert set(sobol["parameter"]) == {"track.subgrade.k", "track.pad.k", "vehicle.kp",
                                       "vehicle.cp", "vehicle.ks", "vehicle.cs",
                                       "irregularity"}  # fmt: skip
    alone = pd.read_csv(tmp_path / "alone.csv")
    assert alone["case"].tolist() == [
        "nominal",
        "subgrade",
        "pad",
        "primary",
        "secondary",
        "subgrade_45.5",
        "subgrade_84.5",
    ]
    assert ((alone["ci_low"] <= alone["P"]) & (alone["P"] <= alone["ci_high"])).all()
