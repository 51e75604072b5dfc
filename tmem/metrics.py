"""Per-realisation metrics over the measurement window (SPEC 7).

Names (SI): ``rail_displacement_max``, ``slab_displacement_max``,
``base_displacement_max`` (m, largest downward deflection ``max(-y)`` over all nodes and
steps); with a vehicle also ``contact_force_max``, ``contact_force_min`` (N, over all
wheels) and per wheel ``contact_force_max_j``, ``contact_force_min_j``,
``unloaded_steps_j`` (``j`` = 1..4); ``unloaded_steps`` and ``unloaded_time`` (s) summed
over wheels (two wheels off for one step count two steps), ``unloaded_time_any`` (s) the
time during which at least one wheel is off; ``unloading_rate``
``max_j (P0_j - min F_j) / P0_j`` with ``P0_j`` the static wheel load;
``carbody_acc_max`` and ``carbody_acc_rms`` (m/s^2).

The car-body acceleration is taken from the car body's equation of motion at the new
step, ``a = (f_g - (C_U V)_body - (K_U Z)_body) / m_v`` (no contact force acts on the car
body). It equals Newmark's acceleration in exact arithmetic, without the round-off that
Newmark's recursion ``a_(n+1) = a0 dZ - a2 V - a_n`` carries along undamped.
"""

from __future__ import annotations

import numpy as np

LAYER_METRICS = ("rail_displacement_max", "slab_displacement_max", "base_displacement_max")
#: The headline metrics of reports and recordings: name -> (display scale, unit).
HEADLINE = {
    "contact_force_max": (1e-3, "kN"),
    "contact_force_min": (1e-3, "kN"),
    "unloading_rate": (1.0, "-"),
    "rail_displacement_max": (1e3, "mm"),
    "slab_displacement_max": (1e3, "mm"),
    "base_displacement_max": (1e3, "mm"),
    "carbody_acc_max": (1.0, "m/s^2"),
    "carbody_acc_rms": (1.0, "m/s^2"),
}


def carbody_acceleration(model, Z: np.ndarray, Vel: np.ndarray) -> float:
    """Car-body vertical acceleration (m/s^2) from its equation of motion; 0 without a
    vehicle."""
    if model.vehicle is None:
        return 0.0
    v = model.vehicle
    body = v.carbody_dof
    zu, vu = Z[model.n_track :], Vel[model.n_track :]
    force = v.gravity[body] - v.C[body] @ vu - v.K[body] @ zu
    return float(force / v.M[body, body])


class MetricsAccumulator:
    """Running reduction of one realisation's metrics, updated once per recorded step."""

    def __init__(self, n_wheels: int, static_loads: np.ndarray, dt: float):
        self.n_wheels = n_wheels
        self.static_loads = np.asarray(static_loads, dtype=float)
        self.dt = dt
        self.layer_min = np.full(3, np.inf)
        self.f_max = np.full(n_wheels, -np.inf)
        self.f_min = np.full(n_wheels, np.inf)
        self.unloaded = np.zeros(n_wheels, dtype=np.int64)
        self.unloaded_any = 0
        self.acc_max = 0.0
        self.acc_sq = 0.0
        self.n = 0

    def update(self, layer_min: np.ndarray, forces: np.ndarray, carbody_acc: float):
        """Fold in one step: minimum deflection per layer (m), wheel forces (N), car-body
        acceleration (m/s^2)."""
        self.layer_min = np.minimum(self.layer_min, layer_min)
        self.n += 1
        if self.n_wheels:
            self.f_max = np.maximum(self.f_max, forces)
            self.f_min = np.minimum(self.f_min, forces)
            self.unloaded += forces <= 0.0
            self.unloaded_any += int(np.any(forces <= 0.0))
            self.acc_max = max(self.acc_max, abs(carbody_acc))
            self.acc_sq += carbody_acc**2

    def result(self) -> dict[str, float]:
        return metrics_from_reductions(
            self.layer_min,
            self.f_max,
            self.f_min,
            self.unloaded,
            self.unloaded_any,
            self.acc_max,
            self.acc_sq,
            self.n,
            self.static_loads,
            self.dt,
        )


def metrics_from_reductions(
    layer_min, f_max, f_min, unloaded, unloaded_any, acc_max, acc_sq, n, static_loads, dt
) -> dict[str, float]:
    """SPEC 7 metrics of one realisation from its running reductions over ``n`` recorded
    steps: minimum deflection per layer (m), per-wheel max/min force (N) and unloaded
    step count, the count of steps with any wheel unloaded, max |car-body acceleration|
    and the sum of its squares."""
    if n == 0:
        raise ValueError("no step fell in the measurement window")
    out = {name: float(-v) for name, v in zip(LAYER_METRICS, layer_min)}
    n_wheels = len(f_max)
    if n_wheels:
        out["contact_force_max"] = float(np.max(f_max))
        out["contact_force_min"] = float(np.min(f_min))
        for j in range(n_wheels):
            out[f"contact_force_max_{j + 1}"] = float(f_max[j])
            out[f"contact_force_min_{j + 1}"] = float(f_min[j])
            out[f"unloaded_steps_{j + 1}"] = int(unloaded[j])
        out["unloaded_steps"] = int(np.sum(unloaded))
        out["unloaded_time"] = float(np.sum(unloaded) * dt)
        out["unloaded_time_any"] = float(unloaded_any * dt)
        rate = (np.asarray(static_loads) - np.asarray(f_min)) / np.asarray(static_loads)
        out["unloading_rate"] = float(rate.max())
        out["carbody_acc_max"] = float(acc_max)
        out["carbody_acc_rms"] = float(np.sqrt(acc_sq / n))
    return out


def metric_names(n_wheels: int) -> list[str]:
    """The metric names of a realisation with ``n_wheels`` wheels, in their stored order
    (those :func:`metrics_from_reductions` returns)."""
    ones = np.ones(n_wheels)
    return list(
        metrics_from_reductions(np.zeros(3), ones, ones, np.zeros(n_wheels, int), 0, 0.0, 0.0,
                                1, ones, 1.0)
    )  # fmt: skip
