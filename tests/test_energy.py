"""Average-acceleration Newmark conserves the energy of an undamped linear system."""

import numpy as np
import pytest

import tmem
from tmem.build import track_params, vehicle
from tmem.config import checked
from tmem.model import Model
from tmem.model.contact import LinearContact
from tmem.model.track import Support, Track, build_mesh, graded_mesh
from tmem.solve.plan import Plan
from tmem.solve.reference import ReferenceEngine


def undamped_model_at_rest(graded: bool):
    cfg = tmem.load_config(
        [
            "track.pad.c=0",
            "track.mortar.c=0",
            "track.subgrade.c=0",
            "vehicle.cp=0",
            "vehicle.cs=0",
            "vehicle.contact.law=linear",
            "track.mesh.element_length=0.125",
        ]
    )
    c = checked(cfg)
    params = track_params(c.track)
    assert params.pad == Support(60e6, 0.0)
    veh, contact = vehicle(c.vehicle)
    assert isinstance(contact, LinearContact)
    r = veh.wheel_positions
    nodes = graded_mesh(r, 30.0, 0.125, 1.0, 1.3, 0.625) if graded else build_mesh(r, 30.0, 0.125)
    track = Track(params, nodes, speed=0.0)
    return Model(track, vehicle=veh, contact=contact)


def energy(model, M, K, Z, Vel):
    """Kinetic, strain and contact energy less the work of gravity (J); ``M`` and ``K``
    the model's matrices (``model.M`` assembles anew on every access)."""
    delta = model.compression(Z, np.zeros(model.n_wheels))
    return (
        0.5 * Vel @ (M @ Vel)
        + 0.5 * Z @ (K @ Z)
        - model.f_static @ Z
        + model.contact.energy(delta).sum()
    )


@pytest.mark.parametrize("graded", [False, True], ids=["uniform", "graded"])
def test_free_vibration_conserves_energy(graded):
    model = undamped_model_at_rest(graded)
    plan = Plan.build(0.0, 0.625, 1e-4, 0.0, 1e4 * 1e-4, 0.0)
    assert plan.n_steps == 10_000
    engine = ReferenceEngine(model, plan)
    _, K = model.CK(0.0)
    M = model.M
    assert abs(K - K.T).max() < 1e-6 * abs(K).max()  # V = 0: no convective terms
    Z0 = engine.Z0
    u = np.zeros_like(Z0)  # the engine's state: deviation from static equilibrium
    rng = np.random.default_rng(1)
    # Kick every DOF: a broadband free vibration (about 0.2 mm/s on the track, 5 mm/s on
    # the vehicle), small enough that no wheel lifts off.
    Vel = 2e-4 * rng.standard_normal(model.n_dof)
    Vel[model.n_track :] *= 25
    Acc = np.zeros_like(u)  # consistent: static equilibrium and no damping
    z = np.zeros(model.n_wheels)
    e0 = energy(model, M, K, Z0, Vel)
    kinetic0 = 0.5 * Vel @ (M @ Vel)
    drift = 0.0
    for n in range(1, plan.n_steps + 1):
        u, Vel, Acc, F = engine.step(n, u, Vel, Acc, z)
        assert F.min() > 0
        drift = max(drift, abs(energy(model, M, K, Z0 + u, Vel) - e0))
    # Trapezoidal rule on a linear system: E is an exact invariant; what remains is
    # round-off of the sparse solves accumulated over 1e4 steps (seen: 1.6e-13 |E|,
    # 4e-10 of the initial kinetic energy). Any algorithmic dissipation or gain would
    # show up as a fraction of the kinetic energy.
    assert drift < 1e-11 * abs(e0)
    assert drift < 1e-8 * kinetic0
