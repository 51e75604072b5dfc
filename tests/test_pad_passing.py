"""Discrete pads, no irregularity: the contact force oscillates at the pad-passing
frequency V/Ls around the static wheel load; the pads' damping stays where the moving
mesh resolves it."""

import re

import numpy as np
import pytest

import tmem
from tmem.errors import ConfigError, TmemError
from tmem.model import Model, track
from tmem.scenario import Scenario


def test_contact_force_oscillates_at_pad_passing_frequency():
    # 32 pad periods recorded (20 m = 32 Ls) after 5 m for the start-up transient.
    cfg = tmem.load_config(
        ["simulation.lead_in=5", "simulation.travel=20", "engine=reference", "irregularity=none"]
    )
    res = tmem.simulate(cfg)
    V = cfg.speed_kmh / 3.6
    f_pad = V / cfg.track.pad.spacing
    F = res.contact_force
    dt = res.t[1] - res.t[0]
    n = len(res.t)
    freqs = np.fft.rfftfreq(n, dt)
    df = freqs[1]
    P0 = res.static_contact_force
    for j in range(F.shape[1]):
        spectrum = np.abs(np.fft.rfft((F[:, j] - F[:, j].mean()) * np.hanning(n)))
        f_peak = freqs[np.argmax(spectrum[1:]) + 1]
        assert abs(f_peak - f_pad) <= df, (j, f_peak, f_pad)
        # Vertical momentum balance over whole pad periods: the mean contact force is
        # the static load up to the decaying start-up transient (0.1 %).
        assert abs(F[:, j].mean() / P0[j] - 1) < 1e-3
        # It does oscillate: the pad-passing amplitude is a visible fraction of P0.
        assert 0.001 < (F[:, j].max() - F[:, j].min()) / P0[j] < 0.2


#: A smooth passage of 40 m on a domain of 120 m (more coarse elements: an instability
#: has more room and time to grow; a tail of up to 7.3 m resolved), on the reference
#: engine.
PASSAGE = ["engine=reference", "irregularity=none", "record=[]", "simulation.travel=20",
           "track.mesh.length=120"]  # fmt: skip
#: A mesh with half the fine and a quarter of the coarse elements' length.
FINER = ["track.mesh.element_length=0.03125", "track.mesh.coarse_length=0.15625"]


def gain_damping(gain: float, speed_kmh: float) -> float:
    """The pad damping (N s/m) of gain ``c V / (kappa G A)`` of the default rail."""
    rail = tmem.load_config([]).track.rail
    kga = rail.kappa * rail.E / (2 * (1 + rail.nu)) * rail.area
    return gain * kga / (speed_kmh / 3.6)


def unbounded(self, speed):
    """No damping limit: to let a passage the mesh does not resolve through."""
    return {name: (float("inf"), "") for name in ("pad", "mortar", "subgrade")}


@pytest.mark.slow(reason="about 60 s: four passages of 40 m on the reference engine")
@pytest.mark.parametrize("speed_kmh", [200.0, 350.0])
def test_pad_damping_at_its_limit_is_resolved_and_beyond_it_is_not(speed_kmh, monkeypatch):
    """At the largest pad damping the rail's shear allows (gain 1) the passage stays
    bounded, its contact forces within 3 % of the finer mesh's (measured: up to 2.1 %;
    the pad-passing error of SPEC 2.1 grows with the damping that stiffens the pads,
    0.3 % at the default); at gain 4.4, let through, the passage grows without bound on
    this mesh, and the realisation is stopped by its physical bounds."""
    c = gain_damping(track.PAD_DAMPING_GAIN, speed_kmh)
    base = [*PASSAGE, f"speed_kmh={speed_kmh}", f"track.pad.c={c}"]
    coarse, fine = (tmem.simulate(tmem.load_config([*base, *m])).metrics for m in ([], FINER))
    for name in ("contact_force_max", "contact_force_min", "rail_displacement_max"):
        assert coarse[name] == pytest.approx(fine[name], rel=0.03), name
    monkeypatch.setattr(Model, "damping_limits", unbounded)
    beyond = tmem.load_config([*PASSAGE, f"speed_kmh={speed_kmh}",
                               f"track.pad.c={gain_damping(4.4, speed_kmh)}"])  # fmt: skip
    with pytest.raises(TmemError, match="left the model's physical bounds"):
        tmem.simulate(beyond)


def test_damping_beyond_what_the_mesh_resolves_is_refused_and_stopped(monkeypatch):
    """``track.pad.c=1e10`` gave a rail displacement of 172 km: refused with the most the
    mesh resolves at the speed, the domain's bound here (a relaxation length c V / k of
    2.9 m, 0.1 % of the tail cut 20 m behind the rear wheel), the shear's on a longer
    domain. Let through, a realisation whose state leaves physical bounds is stopped in
    one line naming it, its own inputs and the values beyond."""
    with pytest.raises(ConfigError, match=r"track.pad.c=10000000000.0: must be <= 3.14e\+06 "
                       "N s/m per pad at 200 km/h: its relaxation length"):  # fmt: skip
        tmem.simulate(tmem.load_config(["track.pad.c=1e10"]))
    scenario = Scenario.from_config(tmem.load_config([]))
    (c_max, _) = scenario.model.damping_limits(scenario.plan.speed)["pad"]
    rear = scenario.model.wheel_positions.min() - scenario.model.track.nodes[0]
    assert c_max == pytest.approx(rear / np.log(1e3) * 60e6 / (200 / 3.6), rel=1e-12)
    assert Scenario.from_config(tmem.load_config([f"track.pad.c={c_max}"]))  # at the limit
    long = tmem.load_config(["track.mesh.length=480", "track.pad.c=1e10"])
    with pytest.raises(ConfigError, match="outweighs the rail's shear stiffness"):
        Scenario.from_config(long)
    monkeypatch.setattr(Model, "damping_limits", unbounded)
    short = ["engine=reference", "irregularity=none", "record=[]", "simulation.lead_in=1",
             "simulation.travel=2", "simulation.ramp=0.5", "n_realisations=1",
             "+uncertain.track.pad.c.uniform=[9e9,1e10]"]  # fmt: skip
    with pytest.raises(TmemError) as err:
        tmem.simulate_batch(tmem.load_config(short), [0])
    text = str(err.value)
    assert text.startswith("realisation 0 (track.pad.c = 9.") and "\n" not in text
    assert re.search(r"rail_displacement_max = [\d.e+]+ m \(over 0.1 m\)", text)
    assert re.search(r"contact_force_max = [\d.e+]+ N \(over 100 static wheel loads", text)
