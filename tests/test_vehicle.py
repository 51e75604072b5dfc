"""Half-car vehicle: static wheel loads and natural frequencies (SPEC 3)."""

import numpy as np
import scipy.linalg as sla

import tmem
from tmem.build import build, vehicle
from tmem.config import checked
from tmem.model.vehicle import GRAVITY
from tmem.solve.equilibrium import static_equilibrium


def test_static_wheel_loads_on_slab_track():
    cfg = tmem.load_config([])
    model, _ = build(checked(cfg))
    _, F = static_equilibrium(model)
    P0 = (20000 + 2 * 1600 + 4 * 1200) * GRAVITY / 4
    assert abs(P0 - 68670.0) < 1e-9
    # The half car is statically determinate, so the track cannot redistribute load:
    # only the Newton tolerance (1e-8 on the forces) separates F from P0.
    np.testing.assert_allclose(F, P0, rtol=1e-6)


def hand_written_rigid_track_matrices(v):
    """Body and bogie bounce/pitch with the wheelsets held, written out by hand."""
    mv, Jv, mb, Jb = v.mv, v.Jv, v.mb, v.Jb
    ks, kp, lb, lw = v.ks, v.kp, v.lb, v.lw
    M = np.diag([mv, Jv, mb, Jb, mb, Jb])
    # DOFs [yv, thv, ybr, thbr, ybf, thbf]; springs ks between body points -lb/+lb and the
    # bogie centres, kp between bogie points -lw/+lw and the fixed wheelsets.
    K = np.array(
        [
            [2 * ks, 0, -ks, 0, -ks, 0],
            [0, 2 * ks * lb**2, ks * lb, 0, -ks * lb, 0],
            [-ks, ks * lb, ks + 2 * kp, 0, 0, 0],
            [0, 0, 0, 2 * kp * lw**2, 0, 0],
            [-ks, -ks * lb, 0, 0, ks + 2 * kp, 0],
            [0, 0, 0, 0, 0, 2 * kp * lw**2],
        ]
    )
    return M, K


def test_natural_frequencies_on_rigid_track():
    cfg = tmem.load_config([])
    veh, _ = vehicle(checked(cfg).vehicle)
    upper = np.arange(6)
    w2 = sla.eigh(veh.K[np.ix_(upper, upper)], veh.M[np.ix_(upper, upper)], eigvals_only=True)
    M, K = hand_written_rigid_track_matrices(cfg.vehicle)
    w2_ref = sla.eigh(K, M, eigvals_only=True)
    # Two independent constructions of the same 6x6 problem: round-off only.
    np.testing.assert_allclose(np.sqrt(w2), np.sqrt(w2_ref), rtol=1e-10)
    f = np.sqrt(w2) / (2 * np.pi)
    # Car-body bounce ~ sqrt(2 ks kp'/(mv)) with the series spring: a sanity range (Hz).
    assert 0.5 < f[0] < 1.5
