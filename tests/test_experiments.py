"""Smoke tests: each study's command with tiny settings (the studies themselves are long)."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
from test_study import TINY

ROOT = Path(__file__).resolve().parents[1]


def test_thesis_ch7_commands_run_and_resume(tmp_path):
    two = 'hydra.sweeper.params={track.pad.k:"20e6,100e6"}'
    run = [sys.executable, str(ROOT / "experiments/thesis_ch7/run.py"), "--n", "30", "--runs",
           str(tmp_path), "--sweeps", "pad_stiffness", two, *TINY, "record=[]"]  # fmt: skip
    proc = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    analyse = [sys.executable, str(ROOT / "experiments/thesis_ch7/analyse.py"), "--runs",
               str(tmp_path), "--out", str(tmp_path / "out")]  # fmt: skip
    proc = subprocess.run(analyse, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    points = pd.read_csv(tmp_path / "out" / "points.csv")
    assert sorted(points["value"].unique()) == [20e6, 100e6] and (points["n"] == 30).all()
    # A stiffer pad deflects the rail less, realisation by realisation: the claim holds.
    assert "| 7.3.1 | rail displacement decreases as k1 increases |" in proc.stdout
    row = [line for line in proc.stdout.splitlines() if "rail displacement decreases" in line]
    assert row[0].endswith("| confirmed |")
    assert (tmp_path / "out" / "pad_stiffness.png").stat().st_size > 0
    # The same command again has nothing left to compute.
    again = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "30/30" in again.stderr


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
