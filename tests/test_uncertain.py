"""Uncertain inputs (SPEC 10): each realisation draws its own track supports and half-car
values with its profile, and a plain study integrates and stores them."""

import numpy as np
import pandas as pd
import pytest
from scipy.special import ndtr
from shapes import TINY

import tmem
from tmem import studies
from tmem.study import run_study
from tmem.uncertain import Uncertain, draw, values

LAWS = ["+uncertain.track.subgrade.k.lognormal={median:65e6,cov:0.3}",
        "+uncertain.vehicle.kp.normal={mean:1.04e6,sd:1.04e5}"]  # fmt: skip


def test_each_law_maps_a_normal_to_its_value():
    """``x = F^-1(Phi(z))`` against each law's closed form: lognormal ``median exp(sigma
    z)``, uniform ``low + Phi(z) (high - low)``, a normal far from its key's bound ``mean
    + sd z`` (the truncation at 0 is 10 sd away: ~1e-23 of probability), and one near it
    truncated to the key's range (k > 0)."""
    z = np.linspace(-8.0, 8.0, 33)[:, None]  # Phi(8) rounds to 1: the tail its own way
    sigma = np.sqrt(np.log1p(0.3**2))
    cases = [
        (Uncertain("track.subgrade.k", "lognormal", (65e6, 0.3)), 65e6 * np.exp(sigma * z)),
        (Uncertain("track.pad.k", "uniform", (20e6, 100e6)), 20e6 + ndtr(z) * 80e6),
        (Uncertain("vehicle.kp", "normal", (1.04e6, 1.04e5)), 1.04e6 + 1.04e5 * z),
    ]
    for law, expected in cases:
        got = values((law,), z)[law.key].to_numpy()
        np.testing.assert_allclose(got, expected[:, 0], rtol=1e-9, err_msg=law.law)
    near = values((Uncertain("track.pad.c", "normal", (5e3, 2e4)),), z)["track.pad.c"]
    assert near.min() > 0.0 and near.is_monotonic_increasing


def test_a_parameter_table_and_uncertain_keys_are_refused_together():
    """Either the table or the laws give a realisation's values, not both."""
    from tmem.errors import ConfigError

    with pytest.raises(ConfigError, match="the config draws track.subgrade.k"):
        tmem.simulate_batch(tmem.load_config([*TINY, *LAWS]), [0],
                            parameters=pd.DataFrame({"track.pad.k": [60e6]}))  # fmt: skip


def test_draws_depend_on_the_seed_and_the_realisation_only():
    """A realisation's values are the same in any batch, another seed draws others, and
    its profile is the one it has with nothing uncertain."""
    uncertain = studies.scenario(tmem.load_config([*TINY, *LAWS])).uncertain
    assert [u.key for u in uncertain] == ["track.subgrade.k", "vehicle.kp"]
    all_six = draw(uncertain, 0, range(6))
    pd.testing.assert_frame_equal(draw(uncertain, 0, [3]), all_six.iloc[[3]].reset_index(drop=True))
    assert not np.any(draw(uncertain, 1, range(6)).to_numpy() == all_six.to_numpy())
    plain = studies.scenario(tmem.load_config(TINY)).profiles(0, range(3))
    with_laws = studies.scenario(tmem.load_config([*TINY, *LAWS])).profiles(0, range(3))
    for a, b in zip(plain, with_laws):
        np.testing.assert_array_equal(a.z, b.z)


@pytest.mark.xdist_group("lanes")  # the per-lane engine compiled once
def test_a_plain_study_draws_stores_and_integrates_each_realisations_values(tmp_path):
    """Four realisations with an uncertain subgrade and primary suspension: the rows hold
    each one's drawn values, the report states the laws, and a realisation's metrics are
    those of the config with its values alone (1e-9 relative, the issue's tolerance)."""
    cfg = tmem.load_config([*TINY, *LAWS, "n_realisations=4"])
    scenario = studies.scenario(cfg)
    run_study(scenario, tmp_path, progress=False)
    rows = pd.read_parquet(tmp_path / "realisations.parquet")
    drawn = draw(scenario.uncertain, scenario.seed, range(4))
    pd.testing.assert_frame_equal(rows[list(drawn.columns)], drawn)
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert "track.subgrade.k" not in " ".join(summary.columns)  # inputs, not metrics
    report = (tmp_path / "report.md").read_text()
    assert "track.subgrade.k lognormal (median 6.5e+07, CoV 0.3)" in report
    assert "subgrade k3 = uncertain, c3 = 9e+04 N s/m^2" in report  # not the config's k3
    # tmem.simulate draws the realisation's own values too (the same lane arithmetic).
    recorded = tmem.simulate(cfg, realisation=3).metrics
    assert all(recorded[key] == rows[key].iloc[3] for key in recorded)
    for i in (0, 3):
        own = [f"{k}={v!r}" for k, v in drawn.iloc[i].items()]
        alone = tmem.simulate_batch(tmem.load_config([*TINY, *own]), [i]).metrics[0]
        for key, value in alone.items():
            assert rows[key].iloc[i] == pytest.approx(value, rel=1e-9, abs=1e-300), (i, key)
