"""Parameters per realisation: a table of values of per-lane keys (``PER_LANE_KEYS``), one
row per realisation, as the models a batch's lanes integrate (:func:`tmem.simulate_batch`).

A row's model is its scenario's with the row's track supports and half-car values: the
same mesh, plan and contact law, so every lane fits one compiled engine."""

from __future__ import annotations

from dataclasses import fields, replace

import pandas as pd

from tmem.config import PER_LANE_KEYS, check_key
from tmem.errors import ConfigError
from tmem.model import Model
from tmem.model.dispersion import critical_speed
from tmem.model.track import Support, Track
from tmem.model.vehicle import HalfCarParams, train

SUPPORTS = ("pad", "mortar", "subgrade")


def lane_models(scenario, parameters: pd.DataFrame, n: int) -> list[Model]:
    """The model of each of ``n`` realisations of ``scenario``: its own with the values of
    its row of ``parameters`` (columns named by keys of ``PER_LANE_KEYS``, SI units).
    Raises a :class:`~tmem.errors.ConfigError` for another column, a row count other
    than ``n``, a value outside its key's range (named with its row), or supports so
    soft that the speed reaches the track's critical speed."""
    table = checked_table(scenario, parameters, n)
    base = scenario.model
    config = scenario.config["vehicle"]
    models, built = [], {}
    for values in table.itertuples(index=False):
        row = dict(zip(table.columns, values))
        if values not in built:
            track = Track(track_params(base.track.params, row), base.track.nodes,
                          base.track.speed, base.track.x_start)  # fmt: skip
            if base.vehicle is None:
                built[values] = Model(track, loads=base.loads)
            else:
                car = {f.name: row.get(f"vehicle.{f.name}", config[f.name])
                       for f in fields(HalfCarParams)}  # fmt: skip
                vehicle = train(HalfCarParams(**car), config["cars"], config["car_length"],
                                config["coupler_k"], config["coupler_c"])  # fmt: skip
                built[values] = Model(track, vehicle=vehicle, contact=base.contact)
        models.append(built[values])
    return models


def track_params(params, row: dict):
    """``params`` (:class:`~tmem.model.track.TrackParams`) with the supports of ``row``."""
    supports = {}
    for name in SUPPORTS:
        old = getattr(params, name)
        supports[name] = Support(
            row.get(f"track.{name}.k", old.k), row.get(f"track.{name}.c", old.c)
        )
    return replace(params, **supports)


def checked_table(scenario, parameters, n: int) -> pd.DataFrame:
    """``parameters`` as float columns, each key and value checked (see :func:`lane_models`)."""
    if not isinstance(parameters, pd.DataFrame):
        raise ConfigError("parameters", type(parameters).__name__, "must be a pandas DataFrame")
    for key in parameters.columns:
        if key not in PER_LANE_KEYS:
            raise ConfigError(
                "parameters", key, f"not a per-realisation key; one of {', '.join(PER_LANE_KEYS)}"
            )
        if key.startswith("vehicle.") and scenario.model.vehicle is None:
            raise ConfigError("parameters", key, "the vehicle is moving loads, with no such key")
    if len(parameters) != n:
        raise ConfigError(
            "parameters", f"{len(parameters)} rows", f"needs one per realisation ({n})"
        )
    table = parameters.astype(float).reset_index(drop=True)
    for key in table.columns:
        for i, value in enumerate(table[key]):
            try:
                check_key(key, float(value))
            except ConfigError as err:
                raise ConfigError(key, float(value), f"{err.valid} (parameters row {i})") from None
    softest = {k: table[k].min() for k in table.columns if k.startswith("track.")}
    model, speed = scenario.model, scenario.plan.speed
    check_critical_speed(model.track.params, speed, softest, "parameters: ", "its lowest")
    largest = {k: table[k].max() for k in table.columns if k.startswith("track.") and
               k.endswith(".c")}  # fmt: skip
    check_damping(model, speed, largest, "parameters: ", "its largest")
    return table


def check_damping(model, speed: float, largest: dict, prefix: str, where: str) -> None:
    """Refuse supports' dampings whose ``largest`` values (``track.NAME.c`` -> N s/m) the
    moving mesh does not resolve at ``speed`` (m/s, :meth:`tmem.model.Model.damping_limits`);
    the error names each key after ``prefix`` and says ``where`` the value lies."""
    limits = model.damping_limits(speed)
    for key, value in largest.items():
        c_max, why = limits[key.split(".")[1]]
        if value > c_max:
            raise ConfigError(
                f"{prefix}{key}", float(value),
                f"at {where} it exceeds {c_max:.3g} N s/m, the most the moving mesh resolves "
                f"at {speed * 3.6:g} km/h: {why} (docs/configuration.md, valid ranges)",
            )  # fmt: skip


def check_critical_speed(params, speed: float, softest: dict, prefix: str, where: str) -> None:
    """Refuse supports whose softest values (``softest``: key -> value, SI) bring the
    track's critical speed down to ``speed`` (m/s): the critical speed grows with every
    support's stiffness, so the softest bound them all. The error names each key after
    ``prefix`` and says ``where`` the values lie (``"its lowest"``)."""
    v_cr = critical_speed(track_params(params, softest))
    if not speed < v_cr:
        names = ", ".join(f"{prefix}{k}" for k in softest) or "track"
        values = [float(v) for v in softest.values()]
        raise ConfigError(
            names, values[0] if len(values) == 1 else values,
            f"at {where} the speed reaches the track's critical speed, {v_cr * 3.6:.0f} km/h",
        )  # fmt: skip
