"""Critical speed of the smeared track against the closed form of a Winkler beam."""

import pytest
from test_moving_load import rail_properties, winkler_overrides

import tmem
from tmem.build import track_params
from tmem.config import checked
from tmem.model.dispersion import critical_speed, phase_velocity


def test_winkler_beam_critical_speed_matches_closed_form():
    """Rail on smeared pads over near-rigid slab and base: ``(4 k EI / (rho A)^2)^(1/4)``.
    The stiff layers (1e15 N/m per m) move the answer by about k1 / k2 ~ 1e-7."""
    cfg = tmem.load_config(winkler_overrides(200.0))
    EI, rhoA, k, _ = rail_properties(cfg)
    exact = (4 * k * EI / rhoA**2) ** 0.25
    assert critical_speed(track_params(checked(cfg).track)) == pytest.approx(exact, rel=1e-6)


def test_shear_and_soft_layers_lower_the_critical_speed():
    """Timoshenko shear flexibility and a softer subgrade can only lower the minimum phase
    velocity (both lower every eigenvalue of the K(k) - w^2 M problem)."""
    base = track_params(checked(tmem.load_config([])).track)
    eb = track_params(checked(tmem.load_config(["track.beam=euler_bernoulli"])).track)
    soft = track_params(checked(tmem.load_config(["track.subgrade.k=20e6"])).track)
    c = critical_speed(base)
    assert c < critical_speed(eb)
    assert critical_speed(soft) < c
    # The minimum is a minimum: no wavenumber travels slower.
    assert all(phase_velocity(base, k) >= c * (1 - 1e-9) for k in (0.01, 0.1, 1.0, 10.0))
