"""Parameters per realisation: each lane of a batch integrates its own track and vehicle
(``tmem.simulate_batch(cfg, realisations, parameters)``)."""

import numpy as np
import pandas as pd
import pytest
from shapes import TINY

import tmem
from tmem import studies
from tmem.config import PER_LANE_KEYS
from tmem.errors import ConfigError
from tmem.parameters import lane_models
from tmem.solve.assembly import band_damping_stiffness, band_mass, banded_lu, solve_band
from tmem.solve.lanes import DAMPERS, SupportParts, solve_columns, support_values
from tmem.solve.runtime import init_taichi


def parameter_rows(n: int) -> pd.DataFrame:
    """``n`` rows over the Sobol ranges of ``conf/study/sobol.yaml`` (the track) and the
    CRH3 values +-30 % (the vehicle): all lowest, all highest, then uniform draws."""
    ranges = dict(tmem.load_config(["+study=sobol"]).sensitivity.parameters)
    vehicle = tmem.load_config([]).vehicle
    for key in PER_LANE_KEYS[6:]:
        nominal = vehicle[key.split(".")[1]]
        ranges[key] = [0.7 * nominal, 1.3 * nominal]
    assert sorted(ranges) == sorted(PER_LANE_KEYS)
    low, high = (np.array([ranges[k][i] for k in PER_LANE_KEYS]) for i in (0, 1))
    u = np.random.default_rng(0).uniform(size=(n, len(low)))
    u[0], u[1] = 0.0, 1.0
    return pd.DataFrame(low + u * (high - low), columns=list(PER_LANE_KEYS))


def test_support_parts_combine_to_each_models_own_matrices():
    """The lanes' matrices from the shared parts (C and K affine in the six support
    values; C also as the kernel combines its dampers' parts) against each model's own
    assembly, in two phases, for the scenario's supports and another row's: equal to
    round-off (1e-13 of the largest entry: the same element terms summed in another
    order); the solve with their factors against LAPACK's."""
    init_taichi()  # the factorisation and the solve are Taichi kernels
    scenario = studies.scenario(tmem.load_config(TINY))
    plan = scenario.plan
    parts = SupportParts(scenario.model.track, plan)
    other = lane_models(scenario, parameter_rows(3).iloc[[2]], 1)[0]
    for model in (scenario.model, other):
        track = model.track
        A, C, dK = parts.bands(support_values(track.params))
        M = band_mass(track)
        _, K0 = band_damping_stiffness(track, plan.time(0))
        for q in (0, 7):
            Cq, Kq = band_damping_stiffness(track, plan.time(q))
            Aq = Kq + plan.a0 * M + plan.a1 * Cq
            c1, c2, c3 = support_values(track.params)[list(DAMPERS)]
            d = parts.dampers()  # as the per-lane kernel combines them
            Cd = d["beams"] + c1 * d["pads"][q] + c2 * d["mortar"] + c3 * d["subgrade"]
            for ours, theirs in ((A[q], Aq), (C[q], Cq), (Cd, Cq), (dK[q], K0 - Kq)):
                assert np.max(np.abs(ours - theirs)) <= 1e-13 * np.max(np.abs(Aq))
    # A stiffness enters no damping: C holds the dampers' parts alone.
    assert not parts.C_j[[0, 2, 4]].any() and not parts.C_pads[0].any()
    rows = model.rail_dofs
    y = solve_columns(banded_lu(A[[0, 7]]), rows)
    e = np.zeros((track.n_dof, len(rows)))
    e[rows, np.arange(len(rows))] = 1.0
    for k, q in enumerate((0, 7)):
        theirs = solve_band(A[q], e)
        assert np.max(np.abs(y[k] - theirs)) <= 1e-12 * np.max(np.abs(theirs))


@pytest.mark.xdist_group("lanes")  # the per-lane engine compiled once
def test_each_realisation_integrates_its_own_parameters():
    """Six realisations, each with its own track supports and vehicle, in batches of four
    lanes (4 + 2): each gives what the config with its row's values gives it alone, to
    1e-9 relative on every metric and on its recorded series (issue; seen 1e-11: the
    same terms summed in another order), and the same bits in another batch order
    beside other rows; one against the reference engine."""
    cfg = tmem.load_config(TINY)
    table = parameter_rows(6)
    out = tmem.simulate_batch(cfg, range(6), parameters=table)
    order = [3, 0, 2, 1]
    again = tmem.simulate_batch(cfg, order, parameters=table.iloc[order])
    for pos, i in enumerate(order):
        assert again.metrics[pos] == out.metrics[i]
    # The rows differ: a metric that did not move would not show a lane ignoring its own.
    spread = {k: np.ptp([m[k] for m in out.metrics]) for k in out.metrics[0]}
    assert spread["rail_displacement_max"] > 0.1 * out.metrics[0]["rail_displacement_max"]
    for i in (0, 1, 5):  # the lowest and highest corners, and a lane of the padded batch
        values = [f"{key}={value!r}" for key, value in table.iloc[i].items()]
        single = tmem.simulate_batch(tmem.load_config([*TINY, *values]), [i])
        assert set(out.metrics[i]) == set(single.metrics[0])
        for key, value in single.metrics[0].items():
            assert out.metrics[i][key] == pytest.approx(value, rel=1e-9, abs=1e-300), (i, key)
        for name in ("contact_force", "rail_under_wheel", "carbody_acceleration", "frames"):
            if i in out.records:  # realisation 0, the one recorded
                ours, theirs = getattr(out.records[i], name), getattr(single.records[i], name)
                scale = np.max(np.abs(theirs))
                np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * scale, err_msg=name)
    reference = tmem.simulate_batch(
        tmem.load_config([*TINY, "engine=reference"]), [1], parameters=table.iloc[[1]]
    )
    for key, value in reference.metrics[0].items():
        assert out.metrics[1][key] == pytest.approx(value, rel=1e-9, abs=1e-300), key


@pytest.mark.parametrize(
    "table, message",
    [
        (pd.DataFrame({"track.subgrade.kk": [60e6]}), "track.subgrade.kk"),
        (pd.DataFrame({"track.rail.E": [2e11]}), "not a per-realisation key"),
        (pd.DataFrame({"track.subgrade.k": [60e6, 70e6]}), "needs one per realisation"),
        (pd.DataFrame({"track.subgrade.k": [-1.0]}), r"track.subgrade.k=-1.0.*parameters row 0"),
        ({"track.subgrade.k": [60e6]}, "must be a pandas DataFrame"),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(table, message):
    """Before any engine runs: a column that is not a per-realisation key, a row count
    other than the realisations', a value outside its key's range (with its row)."""
    with pytest.raises(ConfigError, match=message):
        tmem.simulate_batch(tmem.load_config(TINY), [0], parameters=table)


@pytest.mark.slow(reason="compiles two more per-lane engine shapes, about 40 s")
def test_one_process_integrates_lanes_of_another_vehicle_after_the_first():
    """Per-lane batches of one car, moving loads, two cars and one car again in one
    process (each engine closed for the next shape): each lane as its config alone,
    1e-9 (seen 5e-12 at most)."""
    table = parameter_rows(3)
    for extra, columns in ([], PER_LANE_KEYS), (["vehicle=moving_load"], PER_LANE_KEYS[:6]), (
        ["vehicle.cars=2"], PER_LANE_KEYS), ([], PER_LANE_KEYS):  # fmt: skip
        rows = table[list(columns)]
        out = tmem.simulate_batch(tmem.load_config([*TINY, *extra]), range(3), parameters=rows)
        for i, row in rows.iterrows():
            values = [f"{key}={value!r}" for key, value in row.items()]
            alone = tmem.simulate_batch(tmem.load_config([*TINY, *extra, *values]), [i])
            for key, value in alone.metrics[0].items():
                assert out.metrics[i][key] == pytest.approx(value, rel=1e-9, abs=1e-300), key
