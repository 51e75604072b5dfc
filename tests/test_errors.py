"""User mistakes end with one line naming the key, the value and what is valid, exit
status 2, no traceback, and nothing written to the store."""

import subprocess
import sys

import pytest

CASES = [
    (["track.pad.k=-60e6"], "track.pad.k=-60000000.0", "> 0"),
    (["track.subgrade.k=0"], "track.subgrade.k=0.0", "> 0"),
    (["vehicle.mv=0"], "vehicle.mv=0.0", "> 0 (kg)"),
    (["vehicle.mw=-1500"], "vehicle.mw=-1500.0", "> 0 (kg)"),
    (["speed_kmh=0"], "speed_kmh=0.0", "> 0"),
    (["speed_kmh=-200"], "speed_kmh=-200.0", "> 0"),
    (["speed_kmh=1200"], "speed_kmh=1200.0", "below the track's critical speed, 1171 km/h"),
    (["n_realisations=0"], "n_realisations=0", ">= 1"),
    (["+sweep=nonsense"], "sweep/nonsense", "Available options in 'sweep': mortar_damping"),
    (["irregularity=nonsense"], "irregularity/nonsense", "Available options"),
    (["irregularity.type=sbb"], "irregularity.type='sbb'", "one of none, chinese"),
    (["irregularity.percentile=100"], "irregularity.percentile=100.0", "in (0, 100)"),
    (["irregularity.percentile=0"], "irregularity.percentile=0.0", "in (0, 100)"),
    (["solver.dt_max=1e-7"], "solver.dt_max=1e-07", "must be >= 1.12e-05 s"),
    (["track.mesh.length=15"], "track.mesh.length=15.0", "shorter than the vehicle"),
    (["irregularity=measured", "irregularity.path=no/such.csv"], "irregularity.path=",
     "file not found"),
    (["track.subgrade.kk=1"], "track.subgrade.kk", "valid keys of track.subgrade: k, c"),
    (["speed_kmh=fast"], "speed_kmh=fast", "could not be converted to Float"),
    (["-m", "speed_kmh=fast,200"], "speed_kmh=fast", "could not be converted to Float"),
    (["track.pads=sleepers"], "track.pads='sleepers'", "one of discrete, continuous"),
    (["statistics.confidence=1.5"], "statistics.confidence=1.5", "in (0, 1)"),
]  # fmt: skip


def run(args, tmp_path):
    return subprocess.run(
        [sys.executable, "-m", "tmem.experiment", *args, f"hydra.run.dir={tmp_path}",
         f"hydra.sweep.dir={tmp_path}"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.mark.parametrize("args, key, valid", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_gives_one_line(args, key, valid, tmp_path):
    proc = run(args, tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("tmem: error: ")
    assert key in lines[0] and valid in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    # Nothing of the store is written before the config is known to be valid.
    assert not (tmp_path / "config.yaml").exists() and not (tmp_path / "batches").exists()


def test_run_directory_of_another_config_is_refused(tmp_path):
    tiny = ["simulation.lead_in=0.2", "simulation.travel=0.2", "simulation.ramp=0.1",
            "solver.lanes=4", "solver.batch_size=4", "n_realisations=2"]  # fmt: skip
    assert run(tiny, tmp_path).returncode == 0
    before = sorted(p.name for p in (tmp_path / "batches").iterdir())
    proc = run([*tiny, "speed_kmh=250"], tmp_path)
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "holds results of a different config" in line and "hydra.run.dir" in line
    assert sorted(p.name for p in (tmp_path / "batches").iterdir()) == before


def test_hydra_flags_are_not_taken_for_overrides(tmp_path):
    proc = run(["--cfg", "job", "speed_kmh=250"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "speed_kmh: 250.0" in proc.stdout
