"""The decision studies (permissible speed, the ranking at speed, the spectra): their
analysis against exact answers, and each command end to end with tiny settings."""

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shapes import TINY

from tmem.scenario import Statistics
from tmem.studies import importance
from tmem.studies.rare_event import Settings
from tmem.studies.sobol import Design

ROOT = Path(__file__).resolve().parents[1]


def study(name: str, script: str = "run.py"):
    """``experiments/<name>/<script>`` as a module."""
    spec = importlib.util.spec_from_file_location(
        f"{name}_{Path(script).stem}", ROOT / "experiments" / name / script
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def command(name: str, tmp_path: Path, *args: str) -> None:
    """``python experiments/<name>/run.py --runs ... --out ... ARGS`` on the tests' tiny
    shape, in this process: its campaign's engines are the suite's."""
    study(name).main(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path), *args, *TINY])


# -- permissible speed ---------------------------------------------------------------------
def test_crossing_interpolates_log_p_and_brackets_a_bound():
    ps = study("permissible_speed")
    v = [300.0, 325.0, 350.0]
    # P = 1e-6, 1e-4, 1e-2: log-linear, so 1e-5 is crossed halfway between 300 and 325.
    assert ps.crossing(v, [1e-6, 1e-4, 1e-2], 1e-5) == pytest.approx(312.5, abs=1e-9)
    assert ps.crossing(v, [1e-6, 1e-4, 1e-2], 1e-4) == pytest.approx(325.0, abs=1e-9)
    assert ps.crossing(v, [1e-6, 1e-4, 1e-2], 1e-7) == -np.inf  # below the range
    assert ps.crossing(v, [1e-6, 1e-4, 1e-2], 0.1) == np.inf  # above it
    # A bound (no estimate) beside the target: no interpolated speed, ...
    assert np.isnan(ps.crossing(v, [np.nan, 1e-4, 1e-2], 1e-5))
    # ... and a lower interval end of 0 puts the upper end of the speed's interval at the
    # computed speed above.
    assert ps.crossing(v, [0.0, 1e-4, 1e-2], 1e-5) == 325.0
    rows = pd.DataFrame(
        {
            "speed_kmh": [400.0, 375.0, 350.0],
            "P": [1e-3, 1e-5, np.nan],
            "ci_high": [2e-3, 3e-5, 4e-7],
            "answer": ["estimate", "estimate", "below"],
            "window_m": 20.0,  # the runs' window: 50 passages a km
        }
    )
    # 1e-4 and 2e-6 (1e-4 per km) lie between 375 and 400, 1e-6 between 350 and 375.
    assert ps.refinements(rows, gap=10.0) == [387.5, 362.5]
    assert ps.refinements(rows, gap=30.0) == []


def test_permissible_speed_picks_the_mixture_where_it_applies_and_states_no_failure():
    """The mixture for the Gaussian qualities, subset simulation for the fixed amplitudes
    (or for all with --method subset); a mixture run with no failing sample is a row of
    its own, with no estimate and no upper end."""
    ps = study("permissible_speed")
    args = ps.argparse.Namespace(method="mixture", samples=500, n=2000, levels=7)
    for quality, amplitudes in ps.QUALITIES.items():
        gaussian = "irregularity.amplitudes=gaussian" in amplitudes
        chosen = ps.method(quality, args)
        assert ("rare_event.method=mixture" in chosen) == gaussian
        assert ("rare_event.n_per_level=2000" in chosen) == (not gaussian)
    args.method = "subset"
    assert all("rare_event.method=subset" in ps.method(q, args) for q in ps.QUALITIES)
    settings = Settings("unloading_rate", 0.6, 0.1, 0, 0, None, method="mixture", samples=3)
    samples = pd.DataFrame({"y": [0.1, 0.2, 0.3], "log_weight": [-1.0, -2.0, -3.0]})
    result = importance.Result(settings, 0.95, samples, {"passages": 96})
    row = ps.answer(result)
    assert row["method"] == "mixture" and row["answer"] == "no failure"
    assert np.isnan(row["P"]) and np.isnan(row["ci_high"]) and row["ci_low"] == 0.0
    assert row["evaluations"] == 99


def test_permissible_speed_command_runs_and_resumes(tmp_path, capfd):
    """One quality, two speeds, subset simulation with 20 passages a level on a 2 m
    window (where the rate is high: the limit is 0.95), the tables and the figure; the
    same command again finds every run finished and computes nothing."""
    args = ("--method", "subset", "--n", "20", "--levels", "2", "--limit", "0.95",
            "--speeds", "200,250", "--qualities", "chinese_63.2", "--refine", "0",
            "--below", "0", "--quiet")  # fmt: skip
    command("permissible_speed", tmp_path, *args)
    first = capfd.readouterr().out
    assert "P = " in first
    table = pd.read_csv(tmp_path / "probability.csv")
    assert table["speed_kmh"].tolist() == [200.0, 250.0]
    assert ((table["ci_low"] <= table["P"]) & (table["P"] <= table["ci_high"])).all()
    cross = pd.read_csv(tmp_path / "crossings.csv")
    assert len(cross) == 3 and set(cross["per"]) == {"passage", "km"}
    assert (tmp_path / "permissible_speed.png").stat().st_size > 0
    campaign = tmp_path / "runs" / "campaign.csv"
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*/rare_event.csv")}
    command("permissible_speed", tmp_path, *args)
    assert "level 0" not in capfd.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes  # read back, not rerun
    assert len(pd.read_csv(campaign)) == 2
    assert pd.read_csv(tmp_path / "probability.csv").equals(table)


def test_uncertain_permissible_speed_stands_beside_the_nominal(tmp_path):
    """experiments/uncertain/findings.py's comparison: the committed nominal rows of its
    quality and the uncertain run's rows (here the nominal's, P and interval halved) in
    one table, each track's crossings as permissible_speed computes them alone, the
    halved curve crossing 1e-6 later, and the figure of both."""
    ps, findings = study("permissible_speed"), study("uncertain", "findings.py")
    nominal = pd.read_csv(ROOT / "experiments/permissible_speed/probability.csv")
    nominal = nominal[nominal["quality"] == findings.QUALITY].reset_index(drop=True)
    halved = nominal.assign(**{k: nominal[k] / 2 for k in ("P", "ci_low", "ci_high")})
    (tmp_path / "permissible").mkdir()
    halved.to_csv(tmp_path / "permissible" / "probability.csv", index=False)
    table = findings.speed_comparison(tmp_path)
    assert table["quality"].tolist() == ["nominal"] * len(nominal) + ["uncertain"] * len(nominal)
    cross = pd.read_csv(tmp_path / "speed_crossings.csv")
    for case, rows in (("nominal", nominal), ("uncertain", halved)):
        alone = ps.crossings(rows).drop(columns="quality")
        mine = cross[cross["quality"] == case].drop(columns="quality").reset_index(drop=True)
        pd.testing.assert_frame_equal(mine, alone)
    at = cross[cross["target"] == 1e-6].set_index("quality")["speed_kmh"]
    assert at["uncertain"] > at["nominal"]
    assert (tmp_path / "permissible_speed.png").stat().st_size > 0


# -- the ranking at speed ------------------------------------------------------------------
def test_interactions_match_closed_form():
    """Y = x1 + x2 + x1 x2 (+ 0 x3) on [-1, 1]: ST - S1 = 1/7 for x1 and x2, 0 for x3
    (tests/test_sobol.py has S1 and ST); the joint bootstrap's interval holds it."""
    ss = study("sensitivity_speed")
    d = Design(("a", "b", "c"), ((-1.0, 1.0),) * 3, n_base=1024, seed=3)
    x = d.samples()
    y = x[:, 0] + x[:, 1] + x[:, 0] * x[:, 1]
    samples = pd.DataFrame({"sample": np.arange(d.n_samples), **{m: y for m in ss.OUTPUTS}})
    ss.PARAMETERS.update({k: (k, (-1.0, 1.0)) for k in "abc"})
    st = Statistics(confidence=0.95, bootstrap=1000, unloading_limits=(), return_periods=())
    got = ss.interactions(samples, list("abc"), st, seed=1)
    got = got[got["output"] == ss.OUTPUTS[0]].set_index("parameter")
    # The estimators converge about as 1/N on the scrambled sequence: 0.01 bounds them.
    for key, exact in zip("abc", (1 / 7, 1 / 7, 0.0)):
        assert abs(got.loc[key, "interaction"] - exact) < 0.01
        assert got.loc[key, "interaction_low"] <= exact <= got.loc[key, "interaction_high"]
    s1, st = ss.saltelli_indices(y, 3)
    assert s1 == pytest.approx(np.array([3, 3, 0]) / 7, abs=0.01)
    assert st == pytest.approx(np.array([4, 4, 0]) / 7, abs=0.01)


@pytest.mark.parametrize(
    "params",
    [
        "k1,c1",
        pytest.param("k1,V", marks=pytest.mark.slow(
            reason="the speed as a parameter: an engine compiled per sampled speed, 8 more "
            "than k1,c1 (about 50 s on a fresh kernel cache)")),
    ],
)  # fmt: skip
def test_sensitivity_speed_command_runs(tmp_path, params):
    """Two parameters, N = 2 (8 samples of 2 realisations), and the one-at-a-time points
    of the track parameters at both speeds; the script checks its recomputed S1 and ST
    against SALib's."""
    command("sensitivity_speed", tmp_path, "--n-base", "2", "--r", "2", "--oat-n", "4",
            "--params", params)  # fmt: skip
    symbols = set(params.split(","))
    sobol = pd.read_csv(tmp_path / "sobol.csv")
    assert len(sobol) == 2 * 4 and set(sobol["symbol"]) == symbols
    assert np.allclose(sobol["interaction"], sobol["ST"] - sobol["S1"])
    oat = pd.read_csv(tmp_path / "oat.csv")
    assert sorted(oat["speed_kmh"].unique()) == [200, 350] and (oat["n"] == 4).all()
    # The one-at-a-time indices of a speed and output share out all of its change.
    assert np.allclose(oat.groupby(["speed_kmh", "output"])["oat_index"].sum(), 1.0)
    assert set(oat["symbol"]) == symbols - {"V"}
    for name in ("sobol.png", "oat.png", "sobol/report.md"):
        assert (tmp_path / name).stat().st_size > 0


# -- spectra ----------------------------------------------------------------------------------
def test_equivalent_fra_class_interpolates_between_classes():
    sp = study("spectra")
    means = [3.0, 2.0, 1.0]  # classes 4, 5, 6: rougher track, larger mean
    assert sp.equivalent_class(1.5, (4, 5, 6), means) == pytest.approx(5.5)
    assert sp.equivalent_class(0.5, (4, 5, 6), means) == np.inf  # smoother than class 6
    assert sp.equivalent_class(4.0, (4, 5, 6), means) == -np.inf
    assert np.isnan(sp.equivalent_class(1.5, (4, 5, 6), [3.0, 1.0, 2.0]))


def test_spectra_command_runs(tmp_path):
    command("spectra", tmp_path, "--spectra", "chinese_90,fra_5,fra_6", "n_realisations=4")
    table = pd.read_csv(tmp_path / "spectra.csv")
    assert len(table) == 3 * 2 * 6 and (table["n"] == 4).all()
    eq = pd.read_csv(tmp_path / "equivalent_class.csv")
    assert set(eq["percentile"]) == {90} and len(eq) == 2 * 2
    # The smooth rail's run gives the amplitude factors.
    assert (eq["factor_low"] <= eq["factor"]).all() and (eq["factor"] <= eq["factor_high"]).all()
    assert (tmp_path / "spectra.png").stat().st_size > 0
