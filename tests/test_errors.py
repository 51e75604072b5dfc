"""User mistakes end with one line naming the key, the value and what is valid, exit
status 2, no traceback, and the run directory left as it was."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import shapes

import tmem
import tmem.summarise
from tmem.config import check_keys, validated
from tmem.store import read_config

#: A study of two realisations of the tests' tiny shape.
TINY = [*shapes.TINY, "n_realisations=2"]

CASES = [
    (["track.pad.k=-60e6"], "track.pad.k=-60000000.0", "must be in (0, 1e+16] (N/m per pad)"),
    (["track.subgrade.k=0"], "track.subgrade.k=0.0", "must be in (0, 1e+16]"),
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
    (["track.mesh.grading=graded", "track.mesh.growth=3"], "track.mesh.growth=3.0", "(1, 2]"),
    (["track.mesh.grading=graded", "track.mesh.coarse_length=1"],
     "track.mesh.coarse_length=1.0", "at most one pad"),
    (["solver.steps_per_pad=0"], "solver.steps_per_pad=0", "in 1..1000"),
    (["irregularity=measured", "irregularity.path=no/such.csv"], "irregularity.path=",
     "file not found"),
    (["track.subgrade.kk=1"], "track.subgrade.kk", "valid keys of track.subgrade: k, c, width"),
    (["vehicle.cars=0"], "vehicle.cars=0", "in 1..16"),
    (["vehicle.cars=40"], "vehicle.cars=40", "in 1..16"),
    (["vehicle.cars=2", "vehicle.car_length=15"], "vehicle.car_length=15.0",
     "must exceed the car's wheel span 2 (lb + lw) = 19.875 m"),
    (["vehicle.coupler_k=-1"], "vehicle.coupler_k=-1.0", "must be in [0, 1e+16] (N/m)"),
    (["track.mesh.margin=0.5"], "track.mesh.margin=0.5", ">= 1 (m)"),
    (["vehicle.cars=3", "track.mesh.length=60"], "track.mesh.length=60.0",
     "shorter than the vehicle (wheels span 68.225 m about r = 0): must be >= 70.225 m"),
    (["track.mortar.width=0"], "track.mortar.width=0.0", "> 0 (m)"),
    (["speed_kmh=fast"], "speed_kmh=fast", "could not be converted to Float"),
    (["-m", "speed_kmh=fast,200"], "speed_kmh=fast", "could not be converted to Float"),
    (["track.pads=sleepers"], "track.pads='sleepers'", "one of discrete, continuous"),
    (["solver.diagonals=typed"], "solver.diagonals='typed'", "one of shared, per_dof_type"),
    (["statistics.confidence=1.5"], "statistics.confidence=1.5", "in (0, 1)"),
    (["seed=99999999999999999999999"], "seed=99999999999999999999999", "0..9223372036854775807"),
    (["simulation.x_start=inf"], "simulation.x_start=inf", "must be a finite number (m)"),
    (["track.pad.k=1e30"], "track.pad.k=1e+30", "must be in (0, 1e+16] (N/m per pad)"),
    (["track.subgrade.c=1e30"], "track.subgrade.c=1e+30", "must be in [0, 1e+12]"),
    # A damping whose relaxation tail the domain does not hold (track.pad.c: test_pad_passing).
    (["track.subgrade.c=1e9"], "track.subgrade.c=1000000000.0", "must be <= 3.4e+06 N s/m per "
     "metre at 200 km/h: its relaxation length c V / k would exceed the 2.9 m"),
    # Suspensions, like supports, in what double precision resolves (Newton fails beyond).
    (["vehicle.kp=1e20"], "vehicle.kp=1e+20", "must be in (0, 1e+16] (N/m)"),
    (["vehicle.cs=1e16"], "vehicle.cs=1e+16", "must be in [0, 1e+12] (N s/m)"),
    (["track.rail.E=1e40"], "track: the critical speed", "outside its physical range"),
    (["record=[99999]"], "record=[99999]", "each must be a realisation of the study, 0..511"),
    (["record=[-1]"], "record=[-1]", "0..511"),
    (["simulation.ramp=1000"], "simulation.ramp=1000.0", "never be fully in"),
    (["simulation.lead_in=0", "simulation.ramp=0"], "simulation.ramp=0.0", "step in at t = 0"),
    # A key that nothing reads (added with +) names the valid keys at its level ...
    (["+speed=300"], "speed=300", "no part of tmem reads this key; valid keys of the config: "
     "track, vehicle"),
    (["+track.subgrade.kk=5"], "track.subgrade.kk=5", "valid keys of track.subgrade: k, c, width"),
    (["+vehicle.kp2=1"], "vehicle.kp2=1", "valid keys of vehicle: type, mv, Jv"),
    # ... and a study's key without its study names the +study= it needs.
    (["rare_event.threshold=0.5"], "rare_event.threshold=0.5", "add +study=rare_event"),
    (["rare_event.p0=0.2"], "rare_event.p0=0.2", "add +study=rare_event"),
    (["sensitivity.n_base=4"], "sensitivity.n_base=4", "add +study=sobol"),
    # ... or its section given whole.
    (["rare_event={threshold:0.5}"], "rare_event={'threshold': 0.5}", "the section of the "
     "rare_event study: add +study=rare_event"),
    (["sensitivity={n_base:8}"], "sensitivity={'n_base': 8}", "add +study=sobol"),
    # A speed refused for its own reason: not finite, or too slow for the plan.
    (["speed_kmh=inf"], "speed_kmh=inf", "must be a finite number > 0 (km/h)"),
    (["speed_kmh=1e-9"], "speed_kmh=1e-09", "too slow: a pad period lasts T_p = 2.25e+09 s"),
    (["n_realisations=1000000000"], "n_realisations=1000000000", "GiB of memory: at most"),
    # A Sobol range replaced by a law without null first: Hydra cannot merge them.
    (["+study=sobol", "sensitivity.parameters={track.pad.k:{lognormal:{median:6e7,cov:0.3}}}"],
     "sensitivity.parameters", "only after it is set to null"),
    # Uncertain inputs: a per-lane key, one law, its values in the key's range, a spread.
    (["+uncertain.track.subgrade.kk.uniform=[1,2]"], "uncertain.track.subgrade.kk",
     "not a per-realisation key; one of track.pad.k"),
    (["+uncertain.track.rail.E.uniform=[1e11,2e11]"], "uncertain.track.rail.E",
     "not a per-realisation key"),
    (["+uncertain.track.subgrade.k.weibull={a:1}"], "uncertain.track.subgrade.k",
     "needs one law: uniform: [low, high]; normal: {mean, sd}; lognormal: {median, cov}"),
    (["+uncertain.track.subgrade.k.uniform=[100e6,20e6]"], "uncertain.track.subgrade.k.uniform",
     "needs low < high"),
    (["+uncertain.track.subgrade.k.uniform=[-1,20e6]"], "uncertain.track.subgrade.k.uniform",
     "track.subgrade.k must be in (0, 1e+16]"),
    (["+uncertain.track.pad.k.normal={mean:60e6,sd:0}"], "uncertain.track.pad.k.normal",
     "its sd must be > 0"),
    (["+uncertain.vehicle.kp.lognormal={median:1e6,cov:-0.1}"], "uncertain.vehicle.kp.lognormal",
     "its cov must be > 0"),
    (["+uncertain.track.subgrade.k.lognormal={median:1e3,cov:0.3}"], "uncertain.track.subgrade.k",
     "at its 1e-09 quantile the speed reaches the track's critical speed"),
    (["vehicle=moving_load", "+uncertain.vehicle.kp.uniform=[1e6,2e6]"], "uncertain.vehicle",
     "the vehicle is moving loads"),
    (["track.subgrade.k=40e6", "+uncertain.track.subgrade.k.uniform=[30e6,50e6]"],
     "track.subgrade.k=40000000.0", "is uncertain (uncertain.track.subgrade.k): set it one way"),
    (["+study=rare_event", "rare_event.method=mixture", "irregularity.amplitudes=gaussian",
      "+uncertain.track.subgrade.k.uniform=[50e6,80e6]"], "uncertain=['track.subgrade.k']",
     "a mixture run (rare_event.method=mixture) does not draw uncertain inputs yet"),
]  # fmt: skip


def run(args, tmp_path):
    return subprocess.run(
        [sys.executable, "-m", "tmem.experiment", *args, f"hydra.run.dir={tmp_path}",
         f"hydra.sweep.dir={tmp_path}"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def check_one_line(code, stderr, key, valid):
    """The refusal of a bad input: exit status 2 and one line naming key and range."""
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("tmem: error: ")
    assert key in lines[0] and valid in lines[0], lines[0]
    assert "Traceback" not in stderr


@pytest.mark.parametrize("args, key, valid", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_gives_one_line(args, key, valid, tmp_path, refused):
    """Every case is refused by the check before Hydra starts a job."""
    code, out = refused([*args, f"hydra.run.dir={tmp_path}", f"hydra.sweep.dir={tmp_path}"])
    check_one_line(code, out.err, key, valid)
    # A refused run leaves the run directory as it found it (here: empty).
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("case", [0, 8, 21, len(CASES) - 1])
def test_bad_input_on_the_command_line(case, tmp_path):
    """The same refusals from the command line, for a sample of the cases."""
    args, key, valid = CASES[case]
    proc = run(args, tmp_path)
    check_one_line(proc.returncode, proc.stderr, key, valid)
    assert "Traceback" not in proc.stdout
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args",
    [
        ["+sweep=subgrade"],
        ["+study=rare_event"],
        ["+study=sobol"],
        ["vehicle=moving_load"],
        ["+study=sobol", "+sweep=speed"],
    ],
)
def test_groups_and_hydra_keys_pass_the_key_check(args):
    """Config groups add only keys tmem reads, and Hydra's own node is not a tmem key."""
    check_keys(tmem.load_config([*args, "hydra.run.dir=elsewhere"], hydra=True))


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """A tiny study run from the command line, once; a test that changes it copies it."""
    path = tmp_path_factory.mktemp("tiny") / "run"
    proc = run(TINY, path)
    assert proc.returncode == 0, proc.stderr
    return path


@pytest.mark.xdist_group("tiny_study")  # one worker runs the module fixture once
def test_run_directory_of_another_config_is_refused(tmp_path, tiny_study):
    tmp_path = Path(shutil.copytree(tiny_study, tmp_path / "run"))
    before = sorted(p.name for p in (tmp_path / "batches").iterdir())
    proc = run([*TINY, "speed_kmh=250"], tmp_path)
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "holds results of a different config" in line and "hydra.run.dir" in line
    assert sorted(p.name for p in (tmp_path / "batches").iterdir()) == before
    # Another thread count gives the same rows: a resume may change it.
    assert run([*TINY, "solver.threads=1"], tmp_path).returncode == 0


def test_hydra_flags_are_not_taken_for_overrides(tmp_path):
    proc = run(["--cfg", "job", "speed_kmh=250"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "speed_kmh: 250.0" in proc.stdout


RUN_DIRS = [
    ("a_file", "hydra.run.dir", "is a file, not a directory"),
    ("a_file/below", "hydra.run.dir", "a_file is a file, not a directory"),
    ("/proc/tmem-run", "hydra.run.dir", "cannot write in /proc"),
    ("a_file/sweep", "hydra.sweep.dir", "a_file is a file, not a directory"),
]


@pytest.mark.parametrize("target, key, message", RUN_DIRS)
def test_run_directory_that_cannot_be_made_is_refused(tmp_path, target, key, message, refused):
    (tmp_path / "a_file").write_text("not a directory")
    path = target if target.startswith("/") else str(tmp_path / target)
    args = ["-m", "speed_kmh=200,250"] if key == "hydra.sweep.dir" else []
    code, out = refused([*args, f"{key}={path}"])
    assert code == 2, out.err
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"tmem: error: {key}=") and message in lines[0]
    assert (tmp_path / "a_file").read_text() == "not a directory"
    assert not Path("/proc/tmem-run").exists()


def test_non_convergence_names_the_key_and_leaves_nothing(tmp_path):
    """Newton stopped after one iteration fails at the first step; the run directory that
    Hydra made for it is removed again."""
    run_dir = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "tmem.experiment", "engine=reference", "solver.newton_max_iter=1",
         "simulation.lead_in=0.2", "simulation.travel=0.2", "simulation.ramp=0.1",
         "n_realisations=2", f"hydra.run.dir={run_dir}"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    # The progress bar had started; the error is the one line after it.
    errors = [line for line in proc.stderr.splitlines() if line.startswith("tmem: error:")]
    assert len(errors) == 1 and proc.stderr.strip().endswith(errors[0])
    assert "solver.newton_max_iter=1: Newton did not converge" in errors[0]
    assert not run_dir.exists()


@pytest.mark.xdist_group("tiny_study")
def test_summarise_checks_the_stored_config_and_never_resolves_it(
    tmp_path, monkeypatch, capsys, tiny_study
):
    """``python -m tmem.summarise RUN_DIR`` in this process (its ``main``)."""
    tmp_path = Path(shutil.copytree(tiny_study, tmp_path / "run"))

    def summarise(run_dir):
        code = tmem.summarise.main([str(run_dir)])
        out = capsys.readouterr()
        return subprocess.CompletedProcess([], code, out.out, out.err)

    stored = (tmp_path / "config.yaml").read_text()
    # A value of the wrong type: one line naming the file and the key.
    (tmp_path / "config.yaml").write_text(stored.replace("speed_kmh: 200.0", "speed_kmh: fast"))
    proc = summarise(tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = proc.stderr.strip()
    assert "config.yaml: speed_kmh: Value 'fast'" in line and len(line.splitlines()) == 1
    # An interpolation stays text: the environment never reaches the report.
    secret = "tmem-secret-value"
    monkeypatch.setenv("TMEM_SECRET", secret)
    text = stored.replace("type: chinese", "type: ${oc.env:TMEM_SECRET}")
    (tmp_path / "config.yaml").write_text(text)
    with (tmp_path / "point.yaml").open("a") as point:
        point.write("where: ${oc.env:TMEM_SECRET}\n")
    proc = summarise(tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = (tmp_path / "report.md").read_text()
    assert "${oc.env:TMEM_SECRET}" in report and secret not in report + proc.stdout
    stored_cfg = validated(read_config(tmp_path), "config.yaml")
    assert stored_cfg.irregularity.type == "${oc.env:TMEM_SECRET}"
    numeric = stored.replace("speed_kmh: 200.0", "speed_kmh: ${oc.env:TMEM_SECRET}")
    (tmp_path / "config.yaml").write_text(numeric)
    proc = summarise(tmp_path)
    assert proc.returncode == 2 and "speed_kmh" in proc.stderr and secret not in proc.stderr


@pytest.mark.xdist_group("tiny_study")
def test_sensitivity_and_summarise_say_what_cannot_be_written(tiny_study, capsys, read_only):
    """A read-only output folder: one line that names it, exit status 2, nothing run."""
    import tmem.sensitivity

    assert tmem.sensitivity.main(["hydra.sweep.dir=/proc/tmem-sobol"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tmem: error: hydra.sweep.dir='/proc/tmem-sobol': cannot write in ")
    view = read_only(tiny_study.parent)
    assert tmem.summarise.main([str(view / "run")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert err.startswith(f"tmem: error: RUN_DIR='{view / 'run'}': cannot write in {view}")


def test_ctrl_c_ends_a_sensitivity_study_in_one_line(tmp_path, capsys, monkeypatch):
    import tmem.sensitivity

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(tmem.sensitivity, "run", interrupted)
    assert tmem.sensitivity.main([f"hydra.sweep.dir={tmp_path}"]) == 130
    err = capsys.readouterr().err.strip()
    assert err == (f"tmem: interrupted; the finished samples are stored in {tmp_path}: rerun "
                   "the same command to resume")  # fmt: skip
