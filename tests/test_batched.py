"""Batched Taichi engine against the reference engine, and its own invariants."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from shapes import FRAMES, LANES, SHORT

import tmem
from tmem.build import build
from tmem.config import checked
from tmem.irregularity import Profile
from tmem.scenario import Scenario
from tmem.solve.assembly import BW, band_from_sparse, band_matrices
from tmem.solve.batched import NEGLIGIBLE, BatchedEngine, bandwidth, diagonals, wheel_windows
from tmem.solve.equilibrium import static_equilibrium
from tmem.solve.plan import Plan
from tmem.solve.reference import ReferenceEngine


def engine_for(model, plan, profile, **kw):
    """An engine of ``LANES`` lanes recording realisation 0, in the shared diagonals
    unless ``diagonals`` says otherwise: they compile in half the time of the default
    ones and give the same bits (test_per_dof_type_diagonals_give_the_same_bits)."""
    grid = None if profile is None else profile.grid
    kw.setdefault("batch_size", LANES)
    kw.setdefault("diagonals", "shared")
    return BatchedEngine(model, plan, lanes=LANES, record=[0], profile_grid=grid, **kw)


def big_sine(profile, amplitude, wavelength):
    """A profile on the same grid as ``profile``: a sine that lifts wheels off."""
    x = profile.x
    return Profile(profile.x0, profile.dx, amplitude * np.sin(2 * np.pi * x / wavelength))


def test_diagonals_keep_every_nonzero_of_any_phase_at_its_offset():
    """Each nonzero of a stack of band matrices sits at its offset ``j - i``, for every
    row or per row type ``i % period``; an all-zero matrix has no offsets and values of
    width 1 (a vector field of width zero cannot exist)."""
    rng = np.random.default_rng(0)
    band = np.zeros((2, 8, 2 * BW + 1))
    band[0, :, BW - 3] = rng.normal(size=8)
    band[1, 2:, BW + 5] = rng.normal(size=6)
    band[1, 1::2, BW + 1] = rng.normal(size=4)  # odd rows only
    offsets, vals = diagonals(band)
    assert offsets == ((-3, 1, 5),)
    np.testing.assert_array_equal(vals, band[..., [BW - 3, BW + 1, BW + 5]])
    offsets, vals = diagonals(band, period=2)
    assert offsets == ((-3, 5), (-3, 1, 5))
    np.testing.assert_array_equal(vals[:, 0::2], np.pad(band[:, 0::2][..., [BW - 3, BW + 5]],
                                                        ((0, 0), (0, 0), (0, 1))))  # fmt: skip
    np.testing.assert_array_equal(vals[:, 1::2], band[:, 1::2][..., [BW - 3, BW + 1, BW + 5]])
    offsets, vals = diagonals(np.zeros((3, 2 * BW + 1)))
    assert offsets == ((),) and vals.shape == (3, 1) and not vals.any()
    with pytest.raises(ValueError, match="periods"):
        diagonals(band, period=3)


def test_wheel_windows_keep_every_entry_that_counts():
    """Each row's window of consecutive wheels holds every entry above NEGLIGIBLE of its
    column's largest, is as narrow as that allows (but never below ``least``), and the
    bandwidth is the farthest coupling that counts."""
    x = np.linspace(0.0, 100.0, 201)
    wheels = np.array([10.0, 12.5, 40.0, 42.5, 80.0, 82.5])
    y = np.exp(-4.0 * np.abs(x[:, None] - wheels[None, :]))[None]  # one phase
    start, width = wheel_windows(y, 1)
    kept = np.zeros(y.shape[1:], dtype=bool)
    for i, s in enumerate(start):
        kept[i, s : s + width] = True
    limit = np.broadcast_to(NEGLIGIBLE * y[0].max(axis=0), kept.shape)
    assert np.all(y[0][~kept] <= limit[~kept])
    assert 1 < width < len(wheels)
    assert wheel_windows(y, width - 1)[1] == width  # the fewest
    assert wheel_windows(y, 5)[1] == 5 and wheel_windows(y, 9)[1] == 6
    g = np.exp(-4.0 * np.abs(wheels[:, None] - wheels[None, :]))
    assert bandwidth(g) == 1  # only the pairs 2.5 m apart couple


@pytest.mark.parametrize(
    "overrides",
    [
        ["track.pads=discrete", "track.beam=timoshenko"],
        ["track.pads=continuous", "track.beam=euler_bernoulli"],
        ["track.boundary=free"],
    ],
)
@pytest.mark.parametrize("t_index", [0, 7])
def test_band_assembly_equals_sparse(overrides, t_index):
    cfg = tmem.load_config(SHORT + overrides)
    model, plan = build(checked(cfg))
    t = plan.time(t_index)
    M, C, K = band_matrices(model.track, t)
    c, k = model.track.CK(t)
    for ours, ref in ((M, model.track.M), (C, c), (K, k)):
        ref = band_from_sparse(ref)
        # The same element matrices, summed in another order (pads added to their
        # element first, or to the assembled matrix): round-off only.
        assert np.max(np.abs(ours - ref)) <= 1e-12 * np.max(np.abs(ref))


AGREEMENT = {
    "crh3-discrete-timoshenko": (["irregularity=chinese"], None),
    "crh3-continuous-eb": (
        ["irregularity=chinese", "track.pads=continuous", "track.beam=euler_bernoulli"],
        None,
    ),
    "crh3-lift-off": (["irregularity=chinese"], (3e-3, 1.0)),
    # Both engines take the start position from the track (pad phase and profile).
    "crh3-x-start": (["irregularity=chinese", "simulation.x_start=3.7"], None),
    # Elements of many lengths, pads in coarse elements anywhere along them.
    "crh3-graded": (["irregularity=chinese", "track.mesh.grading=graded"], None),
    # A train: 12 wheels, the car bodies coupled (SPEC 3.1).
    "train-3-cars": (["irregularity=chinese", "vehicle.cars=3", "vehicle.coupler_k=2e6",
                      "vehicle.coupler_c=2e4"], None),
    "moving-load": (["vehicle=moving_load", "vehicle.positions=[0,2.5]",
                     "vehicle.forces=[70e3,60e3]"], None),
}  # fmt: skip


@pytest.mark.parametrize("case", list(AGREEMENT))
def test_batched_agrees_with_reference(case):
    overrides, sine = AGREEMENT[case]
    cfg = tmem.load_config(SHORT + overrides)
    scenario = Scenario.from_config(cfg)
    model, plan = scenario.model, scenario.plan
    profile = scenario.profile(0)
    if sine is not None:
        profile = big_sine(profile, *sine)
    ref = ReferenceEngine(model, plan).run(profile, frames=FRAMES)
    out = engine_for(model, plan, profile, frames=FRAMES).run([0], [profile])
    got = out.records[0]
    # 1e-8 (issue); seen ~4e-12: the engines differ only in their linear solvers.
    series = ["rail_under_wheel", "frames"]
    if model.n_wheels:
        series += ["contact_force", "carbody_bounce", "carbody_pitch", "carbody_acceleration"]
    for name in series:
        mine, theirs = getattr(got, name), getattr(ref, name)
        assert mine.shape == theirs.shape and mine.size, name
        assert np.max(np.abs(mine - theirs)) < 1e-8 * np.max(np.abs(theirs)), name
    # The frames: FRAMES evenly strided steps of the window, from its first.
    np.testing.assert_array_equal(got.frame_t, ref.frame_t)
    k = plan.frame_steps(FRAMES)
    assert len(k) == FRAMES and got.frame_t[0] == ref.t[0]
    np.testing.assert_array_equal(got.frame_t, ref.t[k])
    # The wheels (loads) sit on nodes: the rail profile there is the rail under them.
    at = np.searchsorted(model.track.nodes, model.wheel_positions)
    np.testing.assert_array_equal(model.track.nodes[at], model.wheel_positions)
    np.testing.assert_allclose(ref.frames[:, 0, at], ref.rail_under_wheel[k], rtol=1e-13)
    assert set(out.metrics[0]) == set(ref.metrics)
    for key, value in ref.metrics.items():
        # 1e-9 relative (issue); every metric, the car-body acceleration included (seen
        # below 1e-10 over 30 m since both engines integrate the deviation from statics:
        # experiments/agreement).
        assert out.metrics[0][key] == pytest.approx(value, rel=1e-9, abs=1e-300), key
    if case == "crh3-lift-off":
        assert ref.metrics["unloaded_steps"] > 0
        assert out.metrics[0]["unloaded_steps"] == ref.metrics["unloaded_steps"]
        assert got.contact_force.min() == 0.0
        # Time with any wheel off, counted from the recorded forces; at most the time
        # summed over wheels, at least its share of one wheel.
        off_any = np.any(ref.contact_force <= 0.0, axis=1).sum() * plan.dt
        assert ref.metrics["unloaded_time_any"] == pytest.approx(off_any, rel=1e-12)
        assert out.metrics[0]["unloaded_time_any"] == ref.metrics["unloaded_time_any"]
        total = ref.metrics["unloaded_time"]
        assert total / model.n_wheels <= off_any <= total and off_any > 0


def test_condensed_newton_step_equals_full_system_newton_step():
    cfg = tmem.load_config(["irregularity=chinese"])
    scenario = Scenario.from_config(cfg)
    model, plan0 = scenario.model, scenario.plan
    # One step, full irregularity at once (no ramp) so the contact is strongly nonlinear.
    plan = Plan(plan0.speed, plan0.dt, plan0.n_phases, 1, 0.0, plan0.speed * plan0.dt, 0.0)
    profile = scenario.profile(0)
    profile = big_sine(profile, 2e-4, 3.0)
    # One Newton iteration per step (tolerance never binds).
    eng = engine_for(model, plan, profile, newton_tol=1e30, max_iter=1)
    got = eng.run([0], [profile]).records[0]
    # Full-system Newton step from the same start: Z_k = Z* - Y F_0, F_0 the static loads.
    Z0, F0 = static_equilibrium(model)
    c, k = model.CK(plan.time(1))
    A = (k + plan.a0 * model.M + plan.a1 * c).tocsc()
    rhs = model.f_static + model.M @ (plan.a0 * Z0) + c @ (plan.a1 * Z0)
    B = model.B
    Zk = spla.spsolve(A, rhs - B @ F0)
    z = profile(model.wheel_positions + plan.speed * plan.time(1))
    delta = model.compression(Zk, z)
    residual = A @ Zk - rhs + B @ model.contact.force(delta)
    J = (A + B @ sp.diags(model.contact.stiffness(delta)) @ B.T).tocsc()
    Z1 = Zk - spla.spsolve(J, residual)
    rail_ref = Z1[model.rail_dofs]
    wheel_ref = Z1[model.wheel_dofs]
    # Condensation is exact algebra (Woodbury): equal to round-off, 1e-10 (issue).
    np.testing.assert_allclose(got.rail_under_wheel[0], rail_ref, rtol=1e-10)
    np.testing.assert_allclose(got.wheel_displacement[0], wheel_ref, rtol=1e-10)
    _, y = got.profile("rail")
    y_ref = model.track.layer_deflection(Z1[: model.n_track], 0)
    assert np.max(np.abs(y - y_ref)) < 1e-10 * np.max(np.abs(y_ref))


@pytest.mark.parametrize(
    "diagonals",
    [
        "shared",
        pytest.param(
            "per_dof_type",
            marks=pytest.mark.slow(
                reason="its two 16-lane engines compile for 2 minutes; the default run checks "
                "the same invariance in the shared diagonals, which give the same bits "
                "(test_per_dof_type_diagonals_give_the_same_bits)"
            ),
        ),
    ],
)
def test_realisation_is_bit_identical_in_any_batch(diagonals):
    """At the default 16 lanes: one block alone with one thread against two threads is
    the configuration that once differed by 1e-14-1e-12 with fast-math
    (tmem.solve.runtime); then other batch sizes, positions and thread counts. In both
    forms of the diagonals (the default, per DOF type, under ``-m slow``)."""
    cfg = tmem.load_config(SHORT + ["irregularity=chinese", f"solver.diagonals={diagonals}"])
    model, plan = build(checked(cfg))
    lanes = cfg.solver.lanes
    assert lanes == 16 and tmem.load_config([]).solver.diagonals == "per_dof_type"
    profs = Scenario.from_config(cfg).profiles(0, range(64))
    grid = profs[0].grid

    def metrics(eng, realisations):
        out = eng.run(realisations, [profs[i] for i in realisations])
        return dict(zip(realisations, out.metrics))

    # Two engines (each compiles its kernels: 20-25 s shared, about a minute per DOF
    # type): 7 realisations on one thread, 64 on two.
    serial, parallel = (
        BatchedEngine(model, plan, batch_size=batch, lanes=lanes, threads=threads,
                      profile_grid=grid, diagonals=cfg.solver.diagonals)
        for batch, threads in ((7, 1), (64, 2))
    )  # fmt: skip
    alone = metrics(serial, [5, 9])[5]  # one block, one thread
    seven = metrics(parallel, [0, 1, 2, 3, 4, 5, 6])  # one block, two threads
    full = metrics(parallel, list(range(64))[::-1])  # reversed: another lane and block
    full1 = {}  # all 64 again, seven at a time on one thread
    for first in range(0, 64, 7):
        full1.update(metrics(serial, list(range(first, min(first + 7, 64)))))
    assert alone == seven[5] == full[5] == full1[5]  # exact float equality
    assert all(full[i] == full1[i] for i in range(64))
    assert len({m["contact_force_max"] for m in full.values()}) == 64  # they do differ


def test_per_dof_type_diagonals_give_the_same_bits():
    """Each DOF type's own diagonals skip only exact zeros of the shared ones, in the same
    order: the same metrics and records to the last bit (so a resume may switch)."""
    sc = Scenario.from_config(tmem.load_config([*SHORT, "irregularity=chinese"]))
    profiles = sc.profiles(0, range(LANES))
    out = {
        kind: engine_for(sc.model, sc.plan, profiles[0], frames=FRAMES, diagonals=kind).run(
            range(LANES), profiles
        )
        for kind in ("shared", "per_dof_type")
    }
    shared, typed = out["shared"], out["per_dof_type"]
    assert typed.metrics == shared.metrics
    for name in ("contact_force", "rail_under_wheel", "frames", "carbody_acceleration"):
        assert np.array_equal(getattr(typed.records[0], name), getattr(shared.records[0], name))
    for layer, z in shared.records[0].final_deflection.items():
        assert np.array_equal(typed.records[0].final_deflection[layer], z)


@pytest.mark.slow(reason="40 s of f32 kernels to compile for one comparison")
def test_f32_metrics_agree_with_f64():
    cfg = tmem.load_config(SHORT + ["irregularity=chinese"])
    scenario = Scenario.from_config(cfg)
    model, plan = scenario.model, scenario.plan
    profile = scenario.profile(0)
    f64 = engine_for(model, plan, profile).run([0], [profile]).metrics[0]
    f32 = engine_for(model, plan, profile, precision="f32").run([0], [profile]).metrics[0]
    for key in ("contact_force_max", "contact_force_min", "rail_displacement_max"):
        assert f32[key] == pytest.approx(f64[key], rel=F32_TOLERANCE), key


#: f32 state and matrices (factorised in f64): the agreement achieved on the force and
#: deflection metrics, stated in docs/performance.md.
F32_TOLERANCE = 1e-3


def test_kernel_functions_equal_their_numpy_source():
    """The interpolation and the Newton stop are written once, in numpy code, and
    compiled into the kernels: both evaluations give the same bits."""
    import taichi as ti

    from tmem.irregularity.synthesis import catmull_rom
    from tmem.solve.batched import catmull_rom_ti, newton_change_ti
    from tmem.solve.newton import newton_change
    from tmem.solve.runtime import init_taichi

    init_taichi()
    rng = np.random.default_rng(7)
    p = rng.normal(size=(50, 5)) * 1e-3
    dF, F = rng.normal(size=(50, 4)) * 10.0, rng.normal(size=(50, 4)) * 7e4
    out = ti.field(ti.f64, shape=(50, 2))

    @ti.kernel
    def evaluate(p: ti.types.ndarray(), dF: ti.types.ndarray(), F: ti.types.ndarray()):
        for i in range(50):
            out[i, 0] = catmull_rom_ti(p[i, 0], p[i, 1], p[i, 2], p[i, 3], p[i, 4])
            d = ti.Vector([dF[i, 0], dF[i, 1], dF[i, 2], dF[i, 3]])
            f = ti.Vector([F[i, 0], F[i, 1], F[i, 2], F[i, 3]])
            out[i, 1] = newton_change_ti(d, f)

    evaluate(p, dF, F)
    got = out.to_numpy()
    np.testing.assert_array_equal(got[:, 0], [catmull_rom(*row) for row in p])
    np.testing.assert_array_equal(got[:, 1], [newton_change(d, f) for d, f in zip(dF, F)])


def test_an_engine_loaded_with_another_model_integrates_it_bit_for_bit():
    """``BatchedEngine.load`` (a sweep's next point in the same engine, so its kernels are
    not compiled again) gives the rows and records of a fresh engine of that model."""
    first = Scenario.from_config(tmem.load_config([*SHORT, "track.pad.k=30e6"]))
    other = Scenario.from_config(
        tmem.load_config(
            [*SHORT, "track.pad.k=90e6", "track.mortar.k=1.2e9", "track.subgrade.c=60e3"]
        )
    )
    profiles = first.profiles(0, range(LANES))
    kw = {"frames": FRAMES}
    # The fresh engine first, gone before the other is built: one engine at a time, so
    # both find their kernels in Taichi's cache (tmem.solve.runtime.init_taichi).
    fresh = engine_for(other.model, other.plan, profiles[0], **kw).run(range(LANES), profiles)
    engine = engine_for(first.model, first.plan, profiles[0], **kw)
    before = engine.run(range(LANES), profiles)
    engine.load(other.model)
    loaded = engine.run(range(LANES), profiles)
    assert loaded.metrics == fresh.metrics and loaded.metrics != before.metrics
    for name in ("contact_force", "rail_under_wheel", "frames", "carbody_acceleration"):
        assert np.array_equal(getattr(loaded.records[0], name), getattr(fresh.records[0], name))
    engine.load(first.model)
    assert engine.run(range(LANES), profiles).metrics == before.metrics
    # A model of another shape (a longer domain: more DOFs) is refused, the engine kept.
    longer = Scenario.from_config(tmem.load_config([*SHORT, "track.mesh.length=80"]))
    with pytest.raises(ValueError, match="shape"):
        engine.load(longer.model)
    assert engine.run(range(LANES), profiles).metrics == before.metrics
