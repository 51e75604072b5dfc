"""Rail on smeared pads over a rigid slab/base is a beam on a Winkler foundation: the
steady state under a constant moving load must match Fryba's closed form (undamped) and
the residue solution (damped)."""

import numpy as np
import pytest

import tmem
from tmem.build import build
from tmem.config import checked
from tmem.solve.equilibrium import static_equilibrium
from tmem.solve.reference import ReferenceEngine

P = 100e3  # N
RIGID = "1e15"  # N/m per metre: slab and base deflect ~1e-7 of the rail


def winkler_overrides(speed_kmh, c_pad=0.0):
    return [
        "vehicle=moving_load",
        f"vehicle.forces=[{P}]",
        "track.pads=continuous",
        "track.beam=euler_bernoulli",
        f"track.pad.c={c_pad}",
        f"track.mortar.k={RIGID}",
        "track.mortar.c=0",
        f"track.subgrade.k={RIGID}",
        "track.subgrade.c=0",
        "track.mesh.length=30",
        f"speed_kmh={speed_kmh}",
    ]


def rail_properties(cfg):
    t = cfg.track
    k = t.pad.k / t.pad.spacing
    c = t.pad.c / t.pad.spacing
    return t.rail.E * t.rail.inertia, t.rail.rho * t.rail.area, k, c


def fryba_undamped(r, V, EI, rhoA, k):
    """Fryba (1972) steady state, undamped, subcritical: upward deflection (m)."""
    lam = (k / (4 * EI)) ** 0.25
    v_cr = (4 * k * EI / rhoA**2) ** 0.25
    alpha = V / v_cr
    a, b = np.sqrt(1 - alpha**2), np.sqrt(1 + alpha**2)
    u = lam * np.abs(r)
    return -P * lam / (2 * k * a) * np.exp(-a * u) * (np.cos(b * u) + a / b * np.sin(b * u))


def residue_solution(r, V, EI, rhoA, k, c):
    """Steady state of ``EI y'''' + rhoA V^2 y'' - c V y' + k y = -P delta(r)`` by residues
    of its Fourier integral (an independent route to the same answer)."""
    roots = np.roots([EI, 0.0, -rhoA * V**2, -1j * c * V, k])
    dD = 4 * EI * roots**3 - 2 * rhoA * V**2 * roots - 1j * c * V
    y = np.zeros_like(r, dtype=complex)
    for s, d in zip(roots, dD):
        if s.imag > 0:
            y += np.where(r > 0, -P * 1j * np.exp(1j * s * r) / d, 0)
        else:
            y += np.where(r <= 0, P * 1j * np.exp(1j * s * r) / d, 0)
    assert np.max(np.abs(y.imag)) < 1e-9 * np.max(np.abs(y.real))
    return y.real


def mem_steady_state(cfg):
    model, plan = build(checked(cfg))
    Z, _ = static_equilibrium(model)
    return model, plan, model.track.nodes, model.track.layer_deflection(Z, 0)


def test_residues_reproduce_fryba_closed_form():
    cfg = tmem.load_config(winkler_overrides(300))
    EI, rhoA, k, _ = rail_properties(cfg)
    r = np.linspace(-10, 10, 401)
    V = 2000 / 3.6
    np.testing.assert_allclose(
        residue_solution(r, V, EI, rhoA, k, 0.0),
        fryba_undamped(r, V, EI, rhoA, k),
        atol=1e-10 * P / k,
    )


#: The uniform mesh, and a graded one: fine (0.0625 m) within 1 m of the load, then
#: coarser by 1.3 per element up to the pad spacing.
MESHES = {
    "uniform": ["track.mesh.grading=uniform"],
    "graded": ["track.mesh.grading=graded", "track.mesh.fine_zone=1", "track.mesh.growth=1.3",
               "track.mesh.coarse_length=0.625"],
}  # fmt: skip


@pytest.mark.parametrize("mesh", list(MESHES))
@pytest.mark.parametrize("speed_kmh", [1.0, 500.0, 2000.0])
def test_undamped_moving_load_matches_fryba(speed_kmh, mesh):
    cfg = tmem.load_config(winkler_overrides(speed_kmh) + MESHES[mesh])
    EI, rhoA, k, _ = rail_properties(cfg)
    _, _, r, y = mem_steady_state(cfg)
    exact = fryba_undamped(r, speed_kmh / 3.6, EI, rhoA, k)
    # 0.5 % of the peak (issue); the cubic elements at le = 0.0625 m (lambda le = 0.09)
    # and the slab compliance (k / 1e15) leave far less, so this is not loose.
    err = np.max(np.abs(y - exact)) / np.max(np.abs(exact))
    assert err < 5e-3
    if speed_kmh == 1.0:
        # Quasi-static: peak -P lambda / 2k to the same tolerance.
        lam = (k / (4 * EI)) ** 0.25
        assert abs(y.min() / (-P * lam / (2 * k)) - 1) < 5e-3


# CRTS II pad damping, and a heavily damped case (damping ratio ~2: the deflection lags
# the load). Much heavier damping leaves a tail longer than the 30 m domain.
@pytest.mark.parametrize("mesh", list(MESHES))
@pytest.mark.parametrize("speed_kmh, c_pad", [(200.0, 50e3), (1500.0, 2e5)])
def test_damped_moving_load_matches_residues(speed_kmh, c_pad, mesh):
    cfg = tmem.load_config(winkler_overrides(speed_kmh, c_pad) + MESHES[mesh])
    EI, rhoA, k, c = rail_properties(cfg)
    _, _, r, y = mem_steady_state(cfg)
    exact = residue_solution(r, speed_kmh / 3.6, EI, rhoA, k, c)
    err = np.max(np.abs(y - exact)) / np.max(np.abs(exact))
    assert err < 5e-3
    # Damping makes the deepest point trail the load: same node in both solutions.
    assert r[np.argmin(y)] == r[np.argmin(exact)]


def test_time_integration_keeps_the_steady_state():
    """Continuous pads make the moving-frame system time invariant: Newmark started from
    the steady state must stay there (no spurious forcing from the convective terms)."""
    cfg = tmem.load_config(
        winkler_overrides(300, 50e3)
        + ["simulation.lead_in=0", "simulation.travel=2", "simulation.ramp=0"]
    )
    model, plan = build(checked(cfg))
    res = ReferenceEngine(model, plan).run()
    Z, _ = static_equilibrium(model)
    _, y_final = res.profile("rail")
    y0 = model.track.layer_deflection(Z, 0)
    assert np.max(np.abs(y_final - y0)) < 1e-9 * np.max(np.abs(y0))
