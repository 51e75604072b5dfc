"""A train of cars (SPEC 3.1) and the designer's outputs (SPEC 7): exact checks against
the moving-load solution, the one-car response and the static equilibrium, and the
Sperling index against its single-line formula and a direct DFT."""

import numpy as np
import pytest
from shapes import SHORT

import tmem
from tmem.build import build
from tmem.config import checked
from tmem.metrics import LOAD_METRICS, metric_names, sperling_weighting, sperling_wz
from tmem.model.beam import gauss
from tmem.model.vehicle import GRAVITY, HalfCarParams, train
from tmem.scenario import Scenario
from tmem.solve.equilibrium import static_equilibrium
from tmem.solve.reference import ReferenceEngine
from tmem.study import BatchRunner

CRH3 = HalfCarParams(2e4, 2.735e5, 1600.0, 3400.0, 1200.0, 1.04e6, 5e4, 0.4e6, 6e4, 1.25, 8.6875)
P0 = (CRH3.mv + 2 * CRH3.mb + 4 * CRH3.mw) * GRAVITY / 4
#: The steady case: smeared pads, smooth rail, linear contact.
STEADY = [*SHORT, "irregularity=none", "track.pads=continuous", "vehicle.contact.law=linear"]


def reference(overrides):
    scenario = Scenario.from_config(tmem.load_config(overrides))
    return scenario, ReferenceEngine(scenario.model, scenario.plan).run(scenario.profile(0))


def test_train_is_cars_one_behind_the_other():
    """Three uncoupled cars are three copies of one car's matrices on the diagonal, their
    wheels rear to front 4.3 m apart between cars; a coupler adds ``k d d^T`` between
    the car bodies' ends."""
    one = train(CRH3, 1, 24.175)
    three = train(CRH3, 3, 24.175)
    for name in ("M", "C", "K"):
        blocks = np.kron(np.eye(3), getattr(one, name))
        np.testing.assert_array_equal(getattr(three, name), blocks)
    r = three.wheel_positions
    assert np.all(np.diff(r) > 0) and r[0] == -r[-1]
    np.testing.assert_allclose(r[4] - r[3], 24.175 - 2 * 8.6875 - 2 * 1.25, rtol=1e-13)
    np.testing.assert_array_equal(three.wheel_dofs, [6, 7, 8, 9, 16, 17, 18, 19, 26, 27, 28, 29])
    np.testing.assert_array_equal(three.carbody_dofs, [0, 10, 20])
    coupled = train(CRH3, 3, 24.175, coupler_k=2e6, coupler_c=3e4)
    d = np.zeros(30)
    d[[0, 1, 10, 11]] = 1.0, 24.175 / 2, -1.0, 24.175 / 2  # car 1 front minus car 2 rear
    d2 = np.roll(d, 10)  # car 2 front minus car 3 rear
    coupler = 2e6 * (np.outer(d, d) + np.outer(d2, d2))
    np.testing.assert_allclose(coupled.K - three.K - coupler, 0.0, atol=1e-6)
    np.testing.assert_allclose(coupled.C - three.C, 3e4 / 2e6 * (coupled.K - three.K))


def test_default_domain_has_one_cars_margins():
    """The default domain is 60 m for one car and keeps its 20.0625 m beyond the outer
    wheels for a train; the mesh has a node at every wheel."""
    for cars in (1, 3):
        model, _ = build(checked(tmem.load_config([*SHORT, f"vehicle.cars={cars}"])))
        nodes, r = model.track.nodes, model.wheel_positions
        assert nodes[-1] - r[-1] == r[0] - nodes[0] == 20.0625
        assert np.isin(r, nodes).all() and len(r) == 4 * cars
    assert build(checked(tmem.load_config(SHORT)))[0].track.nodes[-1] == 30.0


def test_steady_train_carries_static_loads_and_moving_load_deflection():
    """On smeared pads, a smooth rail and linear contact, every wheel of three cars
    carries P0 and the rail under it deflects as under 12 constant loads P0 at the same
    positions (the moving-load model), at every step."""
    scenario, res = reference([*STEADY, "vehicle.cars=3"])
    r = scenario.model.wheel_positions
    assert res.contact_force.shape[1] == 12
    np.testing.assert_allclose(res.contact_force, P0, rtol=1e-9)
    positions = ",".join(repr(float(x)) for x in r)
    forces = ",".join([repr(P0)] * 12)
    loads = [*STEADY[:-1], "vehicle=moving_load", f"vehicle.positions=[{positions}]",
             f"vehicle.forces=[{forces}]"]  # fmt: skip
    moving, ml = reference(loads)
    np.testing.assert_array_equal(moving.model.track.nodes, scenario.model.track.nodes)
    scale = np.max(np.abs(ml.rail_under_wheel))
    assert np.max(np.abs(res.rail_under_wheel - ml.rail_under_wheel)) < 1e-9 * scale


def test_cars_far_apart_each_respond_as_one_car():
    """Cars 200 m apart (320 pads) on a smooth rail: each car's contact forces equal one
    car's to within what the domain's length alone changes in the one-car result (one
    car in the train's domain instead of the default 60 m)."""
    far = ["irregularity=none", *SHORT]
    train_scn, many = reference([*far, "vehicle.cars=3", "vehicle.car_length=200"])
    _, one = reference(far)
    length = train_scn.model.track.nodes[-1] * 2
    _, one_long = reference([*far, f"track.mesh.length={length}"])
    by_car = many.contact_force.reshape(len(many.t), 3, 4)
    train_change = max(np.max(np.abs(by_car[:, k] - one.contact_force)) for k in range(3))
    domain_change = np.max(np.abs(one_long.contact_force - one.contact_force))
    print(f"train {train_change / P0:.3g} P0, domain alone {domain_change / P0:.3g} P0")
    assert domain_change > 0
    # Seen 4.7e-4 P0 against 5.1e-4 P0: the cars see longer track than the one car does
    # in 60 m, and 200 m of it between them decouples them.
    assert train_change <= domain_change


def _integrated_loads(model, Z):
    """The pads', the mortar's and the subgrade's line loads (N/m) of the steady state
    ``Z`` (velocity zero in the moving frame) integrated over ``r`` (N), by Gauss
    quadrature on every element."""
    track = model.track
    p, V = track.params, track.speed
    full = np.zeros(track.n_dof_all)
    full[track.free] = Z[: model.n_track]
    supports = [(0, 1, p.pad.k / p.pad_spacing, p.pad.c / p.pad_spacing),
                (1, 2, p.mortar.k, p.mortar.c), (2, None, p.subgrade.k, p.subgrade.c)]  # fmt: skip
    out = np.zeros(3)
    for e, le in enumerate(track.lengths):
        ze = full[6 * e : 6 * e + 12]
        for xi, w in zip(*gauss(le)):
            for g, (upper, lower, k, c) in enumerate(supports):
                d, dd = (a[0] for a in track._relative(upper, lower, np.array([xi]), le))
                out[g] -= w * (k * d @ ze - c * V * dd @ ze)
    return out


def test_static_loads_carry_the_trains_weight():
    """Smeared pads, three cars: the pads, the mortar and the subgrade each carry the
    train's weight on the half track, 12 P0, less what the domain's fixed ends carry;
    the engine's maxima over a steady run equal the static solution's probes."""
    scenario, res = reference([*STEADY, "vehicle.cars=3"])
    model = scenario.model
    Z0, _ = static_equilibrium(model)
    carried = _integrated_loads(model, Z0)
    weight = 12 * P0
    print("carried / weight - 1:", carried / weight - 1)
    # The ends are 20 m beyond the outer wheels, where the base on the subgrade has
    # decayed to exp(-20 m x 0.6 /m) = 6e-6 of its peak; seen 3e-10 (pads), 1.1e-8
    # (mortar) and 5e-9 (subgrade) of the weight carried by the ends.
    np.testing.assert_allclose(carried, weight, rtol=1e-6)
    probes = model.track.load_probes(0.0)
    zero = np.zeros(model.n_track)
    for name, group in zip(LOAD_METRICS, probes):
        static = group.loads(Z0[: model.n_track], zero).max()
        assert res.metrics[name] == pytest.approx(static, rel=1e-9), name
    # Under a wheel the pad force of the smeared pads (line load x Ls) is about the wheel
    # load over the pads that share it; the stresses are line loads over the widths.
    assert 0.2 * P0 < res.metrics["pad_force_max"] < P0


@pytest.mark.parametrize("f", [1.3, 4.0, 8.0, 15.0, 30.0])
def test_sperling_of_a_pure_sine_is_the_single_line_formula(f):
    """A sine of amplitude a (m/s^2) at a line's frequency f: Wz = 0.896 (a^3 F(f) / f)^0.1
    with a in cm/s^2 (one spectral line)."""
    dt, n = 1e-3, 10_000  # 10 s: lines every 0.1 Hz
    t = np.arange(n) * dt
    a = 0.3
    wz = sperling_wz(np.sin(2 * np.pi * f * t)[:, None] * a, dt)
    expected = 0.896 * ((100 * a) ** 3 * sperling_weighting(f) / f) ** 0.1
    assert wz[0] == pytest.approx(expected, rel=1e-9)


def test_sperling_of_a_recorded_acceleration_is_the_direct_dft():
    """The metric of a recorded car-body acceleration equals the index computed from a
    direct DFT (the sum, not an FFT) of the record, for each car of a train."""
    scenario, res = reference([*SHORT, "simulation.travel=10", "vehicle.cars=2"])
    acc = res.carbody_acceleration
    n, dt = acc.shape[0], scenario.plan.dt
    k = np.arange(n // 2 + 1)
    f = k / (n * dt)
    band = (f >= 0.5) & (f <= 40.0)
    dft = np.exp(-2j * np.pi * np.outer(k[band], np.arange(n)) / n) @ acc
    amplitude = 2 * np.abs(dft) / n * 100
    fb = f[band]
    weight = np.where(fb < 5.9, 0.325 * fb**2, np.where(fb < 20, 400 / fb**2, 1.0)) / fb
    direct = 0.896 * np.sum(amplitude**3 * weight[:, None], axis=0) ** 0.1
    assert band.sum() >= 5
    for car in range(2):
        assert res.metrics[f"sperling_wz_car{car + 1}"] == pytest.approx(direct[car], rel=1e-10)
    assert res.metrics["sperling_wz"] == max(res.metrics[f"sperling_wz_car{c}"] for c in (1, 2))
    assert res.metrics["carbody_acc_max"] == pytest.approx(np.abs(acc).max(), rel=1e-12)


def test_metric_names_of_a_train():
    """Per-wheel names for 4 n wheels, per-car names only with several cars, the
    designer's outputs for every model."""
    names = metric_names(12, 3)
    assert "contact_force_min_12" in names and "contact_force_min_13" not in names
    assert {f"sperling_wz_car{k}" for k in (1, 2, 3)} <= set(names)
    one = metric_names(4, 1)
    # The study's stored columns are the engines' metrics, in order (a train's resume
    # reads its batches back against them).
    scenario, res = reference([*STEADY, "vehicle.cars=2"])
    assert BatchRunner(scenario, 1).columns({})[2:] == list(res.metrics)
    assert not any("_car" in n for n in one) and {"sperling_wz", *LOAD_METRICS} <= set(one)
    assert set(LOAD_METRICS) <= set(metric_names(0, 0))
