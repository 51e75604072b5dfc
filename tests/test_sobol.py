"""The Sobol sensitivity study: design, analysis against closed-form indices, checks."""

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from shapes import TINY

import tmem
from tmem import studies
from tmem.errors import ConfigError, TmemError
from tmem.scenario import Scenario
from tmem.studies.sobol import (
    SAMPLE_KEY,
    Design,
    apply,
    design,
    indices,
    outputs,
    replicates,
)

SOBOL = ["+study=sobol"]
#: A factor with a law, not a range: the primary suspension normal (CoV 0.2).
KP_LAW = "+sensitivity.parameters={vehicle.kp:{normal:{mean:1.04e6,sd:2.08e5}}}"


def test_indices_match_closed_form_of_an_interacting_function():
    """Y = x1 + x2 + x1 x2 (+ 0 x3), x uniform on [-1, 1]: Var x = 1/3, Var x1 x2 = 1/9,
    Var Y = 7/9, so S1 = (3/7, 3/7, 0) and ST = (4/7, 4/7, 0)."""
    d = Design(("a", "b", "c"), ((-1.0, 1.0),) * 3, 1024, 3, ("rail_displacement_max",))
    x = d.samples()
    y = x[:, 0] + x[:, 1] + x[:, 0] * x[:, 1]
    per_sample = pd.DataFrame({"sample": np.arange(d.n_samples), "n": 1})
    for name in d.outputs:
        per_sample[name], per_sample[f"{name}/se"] = y, 0.0
    idx = indices(per_sample.sample(frac=1.0, random_state=0), d, 0.95, 1000)  # any row order
    got = idx[idx["output"] == "rail_displacement_max"].set_index("parameter")
    exact_s1, exact_st = np.array([3, 3, 0]) / 7, np.array([4, 4, 0]) / 7
    # On the scrambled Sobol sequence the estimators converge about as 1/N (quasi Monte
    # Carlo), not 1/sqrt(N): 0.003 off at N = 1024, so 0.01 is a bound, the interaction
    # (ST - S1 = 1/7) is resolved, and the bootstrap interval (half-width 0.06) holds it.
    for k, key in enumerate("abc"):
        for s, exact in (("S1", exact_s1[k]), ("ST", exact_st[k])):
            assert abs(got.loc[key, s] - exact) < 0.01, (key, s)
            assert got.loc[key, f"{s}_low"] - 1e-12 <= exact <= got.loc[key, f"{s}_high"] + 1e-12
    assert (got["noise_share"] == 0).all()


def test_the_irregularity_as_a_factor_picks_each_samples_profiles():
    """With ``sensitivity.irregularity: true`` a sample's coordinate of the irregularity
    sets its realisations: the design's points A and B get other profiles, a point that
    takes A's irregularity A's. On Y = x + sigma e(profile), x uniform on [0, 1] (Var
    1/12) and e a standard normal fixed by the profile (a realisation's index), with
    sigma^2 = 1/12, the pooled replicates give S1 = ST = 1/2 for both factors (2,048
    base rows of independent noise: standard error about 0.02; seen 0.47-0.51)."""
    r = 4
    over = ["sensitivity.parameters={track.pad.c:null,track.mortar.k:null,track.mortar.c:null,"
            "track.subgrade.k:null,track.subgrade.c:null}", "sensitivity.irregularity=true",
            "sensitivity.n_base=512", f"n_realisations={r}"]  # fmt: skip
    d = design(tmem.load_config([*SOBOL, *over]))
    assert d.factors == ("track.pad.k", "irregularity") and d.n_samples == 512 * 4
    first = [apply(tmem.load_config([*SOBOL, *over, f"{SAMPLE_KEY}={j}"])).first_realisation
             for j in range(8)]  # fmt: skip
    # base sample 0: A, A with B's k1, A with B's profiles, B; then base sample 1.
    assert first[0] == first[1] and len({first[0], first[2], first[4]}) == 3
    assert first[2] == first[3] and all(f % r == 0 for f in first)
    x = d.samples()
    starts = (x[:, 1] * 2**30).astype(np.int64) * r
    rows = {}
    for j in range(d.n_samples):
        i = starts[j] + np.arange(r)
        e = np.array([np.random.default_rng([7, k]).standard_normal() for k in i])
        y = (x[j, 0] - 20e6) / 80e6 + np.sqrt(1 / 12) * e
        rows[j] = pd.DataFrame({"realisation": i, "rail_displacement_max": y})
    d = Design(d.keys, d.bounds, d.n_base, d.seed, ("rail_displacement_max",), True)
    idx = indices(replicates(rows, d), d, 0.95, 200).set_index("parameter")
    for key in d.factors:
        for s in ("S1", "ST"):
            assert abs(idx.loc[key, s] - 0.5) < 0.06, (key, s, idx.loc[key, s])
            assert idx.loc[key, f"{s}_low"] <= 0.5 <= idx.loc[key, f"{s}_high"], (key, s)


def test_analysis_needs_every_sample():
    d = Design(("a",), ((0.0, 1.0),), n_base=4, seed=0)
    per_sample = pd.DataFrame({"sample": [0, 1, 2], "n": 2})
    with pytest.raises(TmemError, match="3 of 12 samples finished"):
        indices(per_sample, d, 0.95, 1000)


def test_a_sample_sets_its_parameters_and_nothing_else():
    cfg = tmem.load_config([*SOBOL, f"{SAMPLE_KEY}=5"])
    d = design(cfg)
    assert d.n_samples == 64 * 8 and len(d.keys) == 6
    row = d.samples()[5]
    out = apply(cfg)
    for key, value in zip(d.keys, row):
        lo, hi = d.bounds[d.keys.index(key)]
        assert lo <= value <= hi
        assert OmegaConf.select(out, key) == value
    assert OmegaConf.select(cfg, "track.pad.k") == 60e6  # the config itself is kept
    # The registry builds a sample's scenario at its parameters; the gate alone does not.
    sc = studies.scenario(cfg)
    assert studies.of(cfg) is studies.sobol
    assert sc.config["track"]["pad"]["k"] == row[0] and sc.model.track.params.pad.k == row[0]
    assert Scenario.from_config(cfg).model.track.params.pad.k == 60e6
    # Each job computes the same design: the scramble depends on the seed alone.
    assert np.array_equal(design(tmem.load_config([*SOBOL, f"{SAMPLE_KEY}=7"])).samples(),
                          d.samples())  # fmt: skip


@pytest.mark.parametrize(
    "override, key, says",
    [
        ("sensitivity.n_base=48", "sensitivity.n_base", "power of two"),
        (f"{SAMPLE_KEY}=512", SAMPLE_KEY, "0..511"),
        (f"{SAMPLE_KEY}=-1", SAMPLE_KEY, "0..511"),
        ("+sensitivity.parameters={track.pad.kk:[1.0,2.0]}", "sensitivity.parameters.track.pad.kk",
         "real number of the config"),
        ("sensitivity.parameters={track.pad.k:[2e8,1e8]}", "sensitivity.parameters.track.pad.k",
         "low < high"),
        ("+sensitivity.parameters={track.pads:[1.0,2.0]}", "sensitivity.parameters.track.pads",
         "real number of the config"),
        ("+sensitivity.parameters={seed:[1.0,2.0]}", "sensitivity.parameters.seed", "real number"),
        ("+sensitivity.parameters={hydra.job.num:[1.0,2.0]}",
         "sensitivity.parameters.hydra.job.num", "real number"),
        ("sensitivity.outputs=[rail_displacement]", "sensitivity.outputs",
         "rail_displacement unknown; each must be one of rail_displacement_max"),
        ("sensitivity.outputs=[]", "sensitivity.outputs", "each once"),
        ("sensitivity.outputs=[unloading_rate,unloading_rate]", "sensitivity.outputs",
         "each once"),
    ],
)  # fmt: skip
def test_bad_designs_name_the_key(override, key, says):
    cfg = tmem.load_config([*SOBOL, override])
    with pytest.raises(ConfigError, match=says) as err:
        studies.scenario(cfg)
    assert str(err.value).startswith(f"{key}=")


def test_a_sampled_value_out_of_a_keys_range_is_refused_by_that_key():
    cfg = tmem.load_config([*SOBOL, "sensitivity.parameters={track.pad.k:[-2e6,-1e6]}"])
    with pytest.raises(ConfigError, match="track.pad.k="):
        studies.scenario(cfg)


def test_a_parameter_set_to_null_is_not_varied():
    over = "sensitivity.parameters={track.pad.c:null,track.mortar.c:null}"
    d = design(tmem.load_config([*SOBOL, over]))
    assert d.keys == ("track.pad.k", "track.mortar.k", "track.subgrade.k", "track.subgrade.c")
    assert d.n_samples == 64 * 6


def test_the_speed_can_be_a_parameter_and_any_metric_an_output():
    """The speed study's design (experiments/sensitivity_speed): a sample sets the speed,
    and the analysis reads the outputs the design names, in its order."""
    over = ["+sensitivity.parameters.speed_kmh=[160.0,400.0]",
            "sensitivity.outputs=[unloading_rate,subgrade_stress_max]"]  # fmt: skip
    cfg = tmem.load_config([*SOBOL, *over, f"{SAMPLE_KEY}=3"])
    d = design(cfg)
    assert d.keys[-1] == "speed_kmh" and d.n_samples == 64 * 9
    assert d.outputs == ("unloading_rate", "subgrade_stress_max")
    sc = studies.scenario(cfg)
    assert sc.config["speed_kmh"] == d.samples()[3, -1]
    table = pd.DataFrame({SAMPLE_KEY: [1, 0], "n": 4})
    for k, name in enumerate(d.outputs):
        table[f"{name}/mean"] = [k + 1.0, k + 2.0]
        table[f"{name}/ci_low"], table[f"{name}/ci_high"] = (
            table[f"{name}/mean"] - 1,
            table[f"{name}/mean"] + 1,
        )
    per_sample = outputs(table, d, 0.95)
    names = ["unloading_rate", "subgrade_stress_max"]
    assert list(per_sample.columns) == [
        "sample",
        "n",
        *(f"{m}{s}" for m in names for s in ("", "/se")),
    ]
    assert per_sample["subgrade_stress_max"].tolist() == [3.0, 2.0]  # sorted by sample
    assert per_sample["unloading_rate/se"].iloc[0] == pytest.approx(1 / 1.959964)


def test_samples_share_engine_batches_with_the_numbers_each_has_alone(tmp_path):
    """Three samples of 4 realisations as a campaign's points, in engine batches of two
    4-lane blocks (samples 0 and 1 together, 2 alone): each block holds its sample's
    model once. Sample 0's rows are the same bits as the sample run alone; sample 1's
    equal its parameters' plain study (the shared engine) to 1e-9 relative on every
    metric (the matrices are summed from the supports' parts: seen 1e-11)."""
    from tmem.studies.campaign import Campaign, run

    common = (*SOBOL, *TINY, "n_realisations=4", "solver.batch_size=8", "sensitivity.n_base=2",
              KP_LAW)  # a half car's value too: each block holds its own vehicle  # fmt: skip
    points = {str(j): (f"{SAMPLE_KEY}={j}",) for j in range(3)}
    together = run(Campaign(points, common, reports=False), tmp_path / "a", progress=False)
    assert together.table["n"].tolist() == [4, 4, 4]
    alone = run(Campaign({"0": points["0"]}, common, reports=False), tmp_path / "b",
                progress=False)  # fmt: skip
    rows = together.results["0"].summary.rows()
    assert rows.equals(alone.results["0"].summary.rows())
    d = design(tmem.load_config([*common, f"{SAMPLE_KEY}=1"]))
    values = [f"{k}={float(v)!r}" for k, v in zip(d.keys, d.samples()[1])]
    single = tmem.simulate_batch(tmem.load_config([*TINY, *values]), range(4))
    ours = together.results["1"].summary.rows()
    for i, metrics in enumerate(single.metrics):
        for key, value in metrics.items():
            assert ours[key].iloc[i] == pytest.approx(value, rel=1e-9, abs=1e-300), (i, key)
    # The samples' parameters differ: sharing a batch did not give them one model.
    assert rows["rail_displacement_max"].iloc[0] != ours["rail_displacement_max"].iloc[0]


def test_a_factor_with_a_law_is_drawn_from_it():
    """A factor given a law (``uncertain:``'s) is drawn from it by its inverse CDF: over
    a design of N (D + 2) = 8,192 samples the lognormal pad stiffness has the law's
    median and CoV and the normal primary suspension its mean and sd (a scrambled Sobol
    sequence: errors ~1e-3, so 1 %). A range becomes a law through null (Hydra merges a
    mapping into a list no other way)."""
    laws = (
        "sensitivity.parameters={track.pad.k:null}",
        "sensitivity.parameters={track.pad.k:{lognormal:{median:60e6,cov:0.3}}}",
        KP_LAW,
    )
    d = design(tmem.load_config([*SOBOL, *laws, "sensitivity.n_base=1024"]))
    x = pd.DataFrame(d.samples(), columns=list(d.keys))
    assert x["track.pad.k"].median() == pytest.approx(60e6, rel=1e-2)
    assert x["track.pad.k"].std() / x["track.pad.k"].mean() == pytest.approx(0.3, rel=1e-2)
    assert x["vehicle.kp"].mean() == pytest.approx(1.04e6, rel=1e-3)
    assert x["vehicle.kp"].std() == pytest.approx(2.08e5, rel=1e-2)
    assert x["track.subgrade.k"].between(20e6, 100e6).all()  # a range: uniform over it
    with pytest.raises(ConfigError, match=r"sensitivity\.parameters\.vehicle\.kp\.normal"):
        design(tmem.load_config([*SOBOL, KP_LAW.replace("2.08e5", "-1")]))
