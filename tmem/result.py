"""Outputs of one simulated realisation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tmem.model.track import LAYERS

#: The time series of a :class:`Result`, one column per wheel each.
SERIES = ("contact_force", "rail_under_wheel", "wheel_displacement", "irregularity")
#: The car body's time series of a :class:`Result` (empty for moving loads).
CARBODY = ("carbody_bounce", "carbody_pitch", "carbody_acceleration")


@dataclass
class Result:
    """Time series over the measurement window and per-realisation metrics (SI).

    ``t`` (s, shape ``[n_t]``); ``contact_force`` (N, compression positive,
    ``[n_t, n_wheels]``, empty for moving loads); ``rail_under_wheel`` and
    ``wheel_displacement`` (m, upward positive, ``[n_t, n_wheels]``; the rail under each
    load for moving loads, no wheel displacement then); ``irregularity`` (m, ramped ``z``
    under each wheel); ``static_contact_force`` (N) at equilibrium; ``metrics`` (SPEC 7,
    see :mod:`tmem.metrics`).

    ``carbody_bounce`` (m, upward) and ``carbody_pitch`` (rad, front end up) from static
    equilibrium and ``carbody_acceleration`` (m/s^2, upward) are ``[n_t, n_cars]`` (rear
    car first; ``[0]`` for moving loads). ``frame_t`` (s, ``[n_f]``) and ``frames`` (m, upward,
    ``[n_f, len(LAYERS), n_nodes]``): the deflection of rail, slab and base at ``nodes``
    (m, moving frame) on the frame steps (:meth:`~tmem.solve.plan.Plan.frame_steps`).
    """

    t: np.ndarray
    contact_force: np.ndarray
    rail_under_wheel: np.ndarray
    wheel_displacement: np.ndarray
    irregularity: np.ndarray
    static_contact_force: np.ndarray
    metrics: dict
    nodes: np.ndarray
    final_deflection: dict = field(repr=False)
    carbody_bounce: np.ndarray = field(default_factory=lambda: np.zeros(0))
    carbody_pitch: np.ndarray = field(default_factory=lambda: np.zeros(0))
    carbody_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frame_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frames: np.ndarray = field(default_factory=lambda: np.zeros((0, len(LAYERS), 0)), repr=False)

    def profile(self, layer: str) -> tuple[np.ndarray, np.ndarray]:
        """``(r, y)`` of ``"rail"``, ``"slab"`` or ``"base"`` at the last step (m)."""
        if layer not in LAYERS:
            raise ValueError(f"layer must be one of {LAYERS}, got {layer!r}")
        return self.nodes, self.final_deflection[layer]
