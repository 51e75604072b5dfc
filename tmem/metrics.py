"""Per-realisation metrics over the measurement window (SPEC 7).

Names (SI): ``rail_displacement_max``, ``slab_displacement_max``,
``base_displacement_max`` (m, largest downward deflection ``max(-y)`` over all nodes and
steps); with a vehicle also ``contact_force_max``, ``contact_force_min`` (N, over all
wheels) and per wheel ``contact_force_max_j``, ``contact_force_min_j``,
``unloaded_steps_j`` (``j`` = 1..4); ``unloaded_steps`` and ``unloaded_time`` (s) summed
over wheels (two wheels off for one step count two steps), ``unloaded_time_any`` (s) the
time during which at least one wheel is off; ``unloading_rate``
``max_j (P0_j - min F_j) / P0_j`` with ``P0_j`` the static wheel load;
``carbody_acc_max`` and ``carbody_acc_rms`` (m/s^2) and ``sperling_wz`` (-) of the worst
car, and with several cars each car's as ``carbody_acc_max_car{k}`` etc. (``k`` = 1 rear).

Designer's outputs (every model, SPEC 7): ``pad_force_max`` (N), ``mortar_stress_max`` and
``subgrade_stress_max`` (Pa), the largest compressive load over the window of the probes of
:meth:`tmem.model.track.Track.load_probes` (each pad at its position; the mortar and the
subgrade at every element's midpoint, divided by the width that carries them).

The Sperling index (GB 5599 / UIC 513 form) of an acceleration series ``a(t)`` sampled at
``dt``: one-sided amplitudes ``a_i = 2 |A_i| / N`` (cm/s^2) of its DFT lines ``f_i``
(Hz) in 0.5-40 Hz, ``Wz = 0.896 (sum_i a_i^3 F(f_i) / f_i)^(1/10)``, which is
``(sum_i Wz_i^10)^(1/10)`` with ``Wz_i = 0.896 (a_i^3 F(f_i) / f_i)^(1/10)``; the
vertical weighting ``F(f) = 0.325 f^2`` (0.5-5.9 Hz), ``400 / f^2`` (5.9-20 Hz), 1 above.
A pure sine of amplitude ``a`` on a line gives the single-line formula.

The car-body acceleration is taken from the car body's equation of motion at the new
step, ``a = (f_g - (C_U V)_body - (K_U Z)_body) / m_v`` (no contact force acts on the car
body). It equals Newmark's acceleration in exact arithmetic, without the round-off that
Newmark's recursion ``a_(n+1) = a0 dZ - a2 V - a_n`` carries along undamped.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    "sperling_wz": (1.0, "-"),
    "pad_force_max": (1e-3, "kN"),
    "mortar_stress_max": (1e-3, "kPa"),
    "subgrade_stress_max": (1e-3, "kPa"),
}
#: The SI unit of each metric and summary statistic, by the start of its name (a wheel's
#: ``_j`` or a car's ``_car{k}`` has its metric's); ``-`` for a ratio or a fraction.
UNITS = (
    ("rail_displacement", "m"), ("slab_displacement", "m"), ("base_displacement", "m"),
    ("contact_force", "N"), ("pad_force", "N"), ("mortar_stress", "Pa"),
    ("subgrade_stress", "Pa"), ("carbody_acc", "m/s^2"), ("unloaded_time", "s"),
    ("unloaded_steps", "steps"), ("unloading_rate", "-"), ("wheel_load", "-"),
    ("sperling", "-"),
)  # fmt: skip


def unit(name: str) -> str:
    """The SI unit of metric (or summary statistic) ``name``; empty if unknown."""
    return next((u for start, u in UNITS if name.startswith(start)), "")


#: The values a metric can take by its definition, by the start of its name: ``(low,
#: high)``, None where unbounded. A contact force is never a pull (both laws lose contact
#: instead), so it and the unloading rate ``(P0 - min F) / P0`` are bounded, and so are
#: magnitudes, counts and the reduction rate ``(P1 - P2) / (P1 + P2)``, ``P1 >= P2 >= 0``.
#: A layer's largest downward deflection, a pad's largest compression and the stresses
#: have no sign by definition (an uplift everywhere would make them negative), so their
#: intervals are not cut.
RANGES = (
    ("contact_force", 0.0, None), ("unloading_rate", None, 1.0),
    ("wheel_load_reduction_rate", 0.0, 1.0), ("carbody_acc", 0.0, None),
    ("sperling", 0.0, None), ("unloaded", 0.0, None),
)  # fmt: skip


def value_range(name: str) -> tuple[float | None, float | None]:
    """``(low, high)`` of the values metric ``name`` can take (:data:`RANGES`)."""
    return next(((lo, hi) for start, lo, hi in RANGES if name.startswith(start)), (None, None))


#: The designer's load metrics, in the order of the probes' groups.
LOAD_METRICS = ("pad_force_max", "mortar_stress_max", "subgrade_stress_max")
#: Per-car metrics (suffixed ``_car{k}`` with several cars).
CAR_METRICS = ("carbody_acc_max", "carbody_acc_rms", "sperling_wz")
SPERLING_BAND = (0.5, 40.0)  # Hz


def carbody_acceleration(model, Z: np.ndarray, Vel: np.ndarray) -> np.ndarray:
    """Each car body's vertical acceleration (m/s^2, rear car first) from its equation of
    motion; empty without a vehicle."""
    if model.vehicle is None:
        return np.zeros(0)
    v = model.vehicle
    body = v.carbody_dofs
    zu, vu = Z[model.n_track :], Vel[model.n_track :]
    force = v.gravity[body] - v.C[body] @ vu - v.K[body] @ zu
    return force / v.M[body, body]


def sperling_weighting(f: np.ndarray) -> np.ndarray:
    """GB 5599 vertical weighting ``F(f)`` (-) at frequencies ``f`` (Hz)."""
    f = np.asarray(f, dtype=float)
    return np.where(f < 5.9, 0.325 * f**2, np.where(f < 20.0, 400.0 / f**2, 1.0))


def sperling_wz(acc: np.ndarray, dt: float) -> np.ndarray:
    """Sperling index ``Wz`` (-) of each column of ``acc`` (m/s^2, ``[n_t, k]``) sampled
    at ``dt`` (s), over the DFT lines in :data:`SPERLING_BAND` (module docstring)."""
    acc = np.asarray(acc, dtype=float)
    n = acc.shape[0]
    f = np.fft.rfftfreq(n, dt)
    band = (f >= SPERLING_BAND[0]) & (f <= SPERLING_BAND[1])
    amplitude = 2.0 * np.abs(np.fft.rfft(acc, axis=0)[band]) / n * 100.0  # cm/s^2
    weight = (sperling_weighting(f[band]) / f[band])[:, None]
    return 0.896 * np.sum(amplitude**3 * weight, axis=0) ** 0.1


@dataclass
class Reductions:
    """One realisation's running reductions over ``n`` recorded steps: least deflection
    per layer (m), per-wheel max/min force (N) and unloaded steps, the steps with any
    wheel unloaded, per car max |acceleration| and sum of its squares, the largest
    compressive load per group of :data:`LOAD_METRICS` (N, Pa) and each car body's
    acceleration series (m/s^2, ``[n, n_cars]``)."""

    layer_min: np.ndarray
    f_max: np.ndarray
    f_min: np.ndarray
    unloaded: np.ndarray
    unloaded_any: int
    acc_max: np.ndarray
    acc_sq: np.ndarray
    loads: np.ndarray
    acc_series: np.ndarray
    n: int


class MetricsAccumulator:
    """Running reduction of one realisation's metrics, updated once per recorded step."""

    def __init__(self, n_wheels: int, n_cars: int, static_loads: np.ndarray, dt: float):
        self.static_loads = np.asarray(static_loads, dtype=float)
        self.dt = dt
        self.r = Reductions(
            np.full(3, np.inf), np.full(n_wheels, -np.inf), np.full(n_wheels, np.inf),
            np.zeros(n_wheels, dtype=np.int64), 0, np.zeros(n_cars), np.zeros(n_cars),
            np.full(len(LOAD_METRICS), -np.inf), np.zeros((0, n_cars)), 0,
        )  # fmt: skip
        self._acc = []

    def update(self, layer_min, forces, carbody_acc, loads):
        """Fold in one step: least deflection per layer (m), wheel forces (N), car-body
        accelerations (m/s^2), the step's largest load per group (N, Pa)."""
        r = self.r
        r.layer_min = np.minimum(r.layer_min, layer_min)
        r.loads = np.maximum(r.loads, loads)
        r.n += 1
        if len(r.f_max):
            r.f_max = np.maximum(r.f_max, forces)
            r.f_min = np.minimum(r.f_min, forces)
            r.unloaded += forces <= 0.0
            r.unloaded_any += int(np.any(forces <= 0.0))
            r.acc_max = np.maximum(r.acc_max, np.abs(carbody_acc))
            r.acc_sq += carbody_acc**2
            self._acc.append(carbody_acc)

    def result(self) -> dict[str, float]:
        if self._acc:
            self.r.acc_series = np.array(self._acc)
        return metrics_from_reductions(self.r, self.static_loads, self.dt)


def metrics_from_reductions(r: Reductions, static_loads, dt) -> dict[str, float]:
    """SPEC 7 metrics of one realisation from its running reductions ``r``, with the
    static wheel loads (N) and the time step (s)."""
    if r.n == 0:
        raise ValueError("no step fell in the measurement window")
    out = {name: float(-v) for name, v in zip(LAYER_METRICS, r.layer_min)}
    n_wheels = len(r.f_max)
    if n_wheels:
        out["contact_force_max"] = float(np.max(r.f_max))
        out["contact_force_min"] = float(np.min(r.f_min))
        for j in range(n_wheels):
            out[f"contact_force_max_{j + 1}"] = float(r.f_max[j])
            out[f"contact_force_min_{j + 1}"] = float(r.f_min[j])
            out[f"unloaded_steps_{j + 1}"] = int(r.unloaded[j])
        out["unloaded_steps"] = int(np.sum(r.unloaded))
        out["unloaded_time"] = float(np.sum(r.unloaded) * dt)
        out["unloaded_time_any"] = float(r.unloaded_any * dt)
        rate = (np.asarray(static_loads) - np.asarray(r.f_min)) / np.asarray(static_loads)
        out["unloading_rate"] = float(rate.max())
        per_car = {
            "carbody_acc_max": np.asarray(r.acc_max),
            "carbody_acc_rms": np.sqrt(np.asarray(r.acc_sq) / r.n),
            "sperling_wz": sperling_wz(r.acc_series, dt),
        }
        for name in CAR_METRICS[:2]:
            out[name] = float(np.max(per_car[name]))
        out.update({name: float(v) for name, v in zip(LOAD_METRICS, r.loads)})
        out["sperling_wz"] = float(np.max(per_car["sperling_wz"]))
        if len(r.acc_max) > 1:
            for name in CAR_METRICS:
                for k, v in enumerate(per_car[name]):
                    out[f"{name}_car{k + 1}"] = float(v)
    else:
        out.update({name: float(v) for name, v in zip(LOAD_METRICS, r.loads)})
    return out


def metric_names(n_wheels: int, n_cars: int) -> list[str]:
    """The metric names of a realisation with ``n_wheels`` wheels on ``n_cars`` cars (no
    car: moving loads), in their stored order (those :func:`metrics_from_reductions`
    returns)."""
    ones, cars = np.ones(n_wheels), np.ones(n_cars if n_wheels else 0)
    r = Reductions(np.zeros(3), ones, ones, np.zeros(n_wheels, int), 0, cars, cars,
                   np.zeros(len(LOAD_METRICS)), np.ones((64, len(cars))), 1)  # fmt: skip
    return list(metrics_from_reductions(r, ones, 1.0))


#: A realisation's state beyond these is outside what the model describes (a slab track
#: deflects millimetres; a wheel-rail force of 100 static wheel loads would break the
#: rail): its numbers come from an input the discretisation does not resolve.
PHYSICAL_DEFLECTION = 0.1  # m
PHYSICAL_LOAD_FACTOR = 100.0
#: The forces checked against the static load: the wheels' and the pads'.
FORCE_METRICS = ("contact_force_max", "pad_force_max")


def unphysical(metrics: dict, static_load: float) -> list[str]:
    """The values of one realisation's ``metrics`` beyond physical bounds, as text: any
    not finite, a layer's deflection over :data:`PHYSICAL_DEFLECTION`, a force over
    :data:`PHYSICAL_LOAD_FACTOR` times ``static_load`` (N, the mean static wheel
    load); empty where the state is physical."""
    limit = PHYSICAL_LOAD_FACTOR * static_load
    bad = [f"{k} = {v}" for k, v in metrics.items() if not np.isfinite(v)]
    for name in LAYER_METRICS:
        v = metrics.get(name, 0.0)
        if np.isfinite(v) and abs(v) > PHYSICAL_DEFLECTION:
            bad.append(f"{name} = {v:.3g} m (over {PHYSICAL_DEFLECTION:g} m)")
    for name in FORCE_METRICS:
        v = metrics.get(name, 0.0)
        if np.isfinite(v) and abs(v) > limit:
            bad.append(f"{name} = {v:.3g} N (over {PHYSICAL_LOAD_FACTOR:g} static wheel loads, "
                       f"{limit:.3g} N)")  # fmt: skip
    return bad
