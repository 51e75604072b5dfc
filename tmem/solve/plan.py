"""Time-stepping plan: time step from pad periodicity, phases, ramp, measurement window.

SPEC 2.1/5: with pads at spacing ``Ls`` the track matrices repeat every ``T_p = Ls / V``;
``dt = T_p / m`` with ``m = max(ceil(T_p / dt_max), steps_per_pad)`` leaves ``m`` distinct
phases: at least ``steps_per_pad`` steps per pad period at every speed (the same error in
the pad-passing response), and no step longer than ``dt_max``. Step ``n``
is at ``t_n = n dt``; the Newmark equation of the step ``n -> n+1`` uses phase
``(n + 1) mod m``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

#: Newmark average acceleration.
NEWMARK_GAMMA = 0.5
NEWMARK_BETA = 0.25


@dataclass(frozen=True)
class Plan:
    """When each step happens and what is recorded.

    ``speed`` m/s; ``dt`` s; ``n_phases`` distinct track matrices; ``n_steps`` steps after
    ``t = 0``; ``lead_in``, ``travel``, ``ramp`` are distances travelled (m).
    """

    speed: float
    dt: float
    n_phases: int
    n_steps: int
    lead_in: float
    travel: float
    ramp: float

    @classmethod
    def build(
        cls,
        speed: float,
        pad_spacing: float,
        dt_max: float,
        lead_in: float,
        travel: float,
        ramp: float,
        discrete_pads: bool = True,
        steps_per_pad: int = 1,
    ) -> Plan:
        """Plan for a run of ``lead_in + travel`` metres at ``speed`` m/s.

        At ``speed = 0`` (tests only) there is one phase, ``dt = dt_max`` and ``travel`` is
        read as a duration in seconds.
        """
        if speed > 0.0:
            period = pad_spacing / speed
            m = max(int(np.ceil(period / dt_max * (1 - 1e-12))), int(steps_per_pad))
            dt = period / m
            n_steps = int(np.ceil((lead_in + travel) / (speed * dt) * (1 - 1e-12)))
        else:
            m, dt = 1, dt_max
            n_steps = int(np.ceil(travel / dt))
        return cls(speed, dt, m if discrete_pads else 1, n_steps, lead_in, travel, ramp)

    @property
    def a0(self) -> float:
        """``1 / (beta dt^2)`` (1/s^2)."""
        return 1.0 / (NEWMARK_BETA * self.dt**2)

    @property
    def a1(self) -> float:
        """``gamma / (beta dt)`` (1/s)."""
        return NEWMARK_GAMMA / (NEWMARK_BETA * self.dt)

    def time(self, n) -> np.ndarray:
        return np.asarray(n) * self.dt

    def phase(self, n: int) -> int:
        return int(n) % self.n_phases

    def ramp_weight(self, t) -> np.ndarray:
        """Irregularity ramp ``w(V t)`` (SPEC 5): raised cosine over ``ramp`` metres."""
        s = self.speed * np.asarray(t, dtype=float)
        if self.ramp <= 0.0:
            return np.ones_like(s)
        return np.where(s < self.ramp, 0.5 * (1.0 - np.cos(np.pi * s / self.ramp)), 1.0)

    def recorded(self, n) -> np.ndarray:
        """Whether step ``n`` lies in the measurement window (after the lead-in)."""
        if self.speed == 0.0:
            return np.ones_like(np.asarray(n), dtype=bool)
        s = self.speed * self.time(n)
        tol = 1e-9 * max(self.lead_in + self.travel, 1.0)
        return (s >= self.lead_in - tol) & (s <= self.lead_in + self.travel + tol)

    @property
    def recorded_steps(self) -> np.ndarray:
        """The steps of the measurement window, in order."""
        steps = np.arange(1, self.n_steps + 1)
        return steps[self.recorded(steps)]

    def frame_steps(self, frames: int) -> np.ndarray:
        """Indices into :attr:`recorded_steps` of at most ``frames`` layer-profile frames,
        one every ``ceil(n_recorded / frames)`` recorded steps from the first (none for 0)."""
        n = len(self.recorded_steps)
        if frames <= 0 or n == 0:
            return np.zeros(0, dtype=int)
        return np.arange(0, n, -(-n // int(frames)))


@dataclass
class PhaseMatrices:
    """Per-phase global ``C`` and effective ``A = K + a0 M + a1 C``, built once each."""

    model: object
    plan: Plan
    _cache: dict = field(default_factory=dict)

    def __post_init__(self):
        self.M = self.model.M

    def get(self, phase: int) -> tuple[sp.csr_matrix, sp.csc_matrix]:
        if phase not in self._cache:
            c, k = self.model.CK(self.plan.time(phase))
            a = (k + self.plan.a0 * self.M + self.plan.a1 * c).tocsc()
            self._cache[phase] = (c, a)
        return self._cache[phase]
