"""Train study (issue 31): one car against three and eight, and the track parameters'
ranking for the subgrade stress under a three-car train.

1. ``cars``: CRH3 trains of 1, 3 and 8 cars at 200 and 350 km/h on the Chinese mean
   spectrum (with common random numbers: realisation ``i`` has the same profile, in
   metres of track, at every point, so one car and a train are compared realisation by
   realisation; the one car runs where the middle car of three does).
2. ``subgrade`` and ``pad_stiffness``: the chapter-7 sweeps (their values from
   ``conf/sweep/``: k3 20-100 MN/m^2, k1 20-100 MN/m) with ``vehicle.cars=3``.

Every point is a study of one campaign run in this process (:mod:`tmem.studies.campaign`)
into ``runs/NAME`` beside this file (not in git; resumable: rerun the command and every
finished point and batch is kept). Then it writes here ``train.csv`` (mean and 95 %
interval of each metric per train and speed), ``underestimate.csv`` (how much more a
train's mean is than one car's, with the paired interval), ``middle_car.csv`` (the same
for the middle car of three, on its own wheels), ``ranking.csv`` (the change of
the subgrade stress over each sweep's range), ``train.png`` and ``ranking.png``.

    python experiments/train/run.py                        # 512 realisations per point
    python experiments/train/run.py --runs /tmp/t/runs --out /tmp/t n_realisations=4 \\
        simulation.travel=5                                # a look
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from tmem.metrics import HEADLINE  # noqa: E402
from tmem.model.vehicle import GRAVITY  # noqa: E402
from tmem.stats import summary  # noqa: E402
from tmem.store import read_config  # noqa: E402
from tmem.studies.campaign import Campaign, Points, run, sweep_points  # noqa: E402

HERE = Path(__file__).resolve().parent
CARS = "1,3,8"
SPEEDS = "200,350"  # km/h
SWEEPS = ("subgrade", "pad_stiffness")
LABELS = {"subgrade": "MN/m^2", "pad_stiffness": "MN/m per pad"}
#: The metrics of the study, in the order of the figure's panels.
METRICS = ("rail_displacement_max", "slab_displacement_max", "base_displacement_max",
           "pad_force_max", "mortar_stress_max", "subgrade_stress_max", "unloading_rate",
           "sperling_wz")  # fmt: skip
#: The middle car of three runs where the one car does (r = 0): its own wheels' and car
#: body's metrics against the one car's isolate what the neighbours do through the track
#: from a maximum taken over more wheels and cars.
MIDDLE = ("contact_force_max", "unloading_rate", "carbody_acc_max", "sperling_wz")


def campaign(cars, speeds) -> Campaign:
    """The points: ``cars{C}_{V}`` for each train length and speed; ``SWEEP_{VALUE}`` for
    each sweep's values with three cars at 200 km/h."""
    points = {f"cars{c}_{v}": (f"vehicle.cars={c}", f"speed_kmh={v}")
              for c in cars for v in speeds}  # fmt: skip
    for name in SWEEPS:
        points.update(sweep_points(name, ("vehicle.cars=3", "record=[]"))[1])
    return Campaign(points, ("n_realisations=512",))


def rows_of(points: Points, prefix: str, keys) -> pd.DataFrame:
    """Every realisation's row of the points named ``prefix...``, with each point's
    values of ``keys`` (config keys, from its stored config) as columns."""
    frames = []
    for name, result in points.results.items():
        if name.startswith(prefix):
            config = read_config(result.run_dir)
            coords = {k: OmegaConf.select(OmegaConf.create(config), k) for k in keys}
            frames.append(result.rows().assign(**coords))
    return pd.concat(frames, ignore_index=True)


def interval(x: np.ndarray, confidence: float) -> tuple[float, float, float]:
    """Mean and its t-interval at ``confidence`` (:func:`tmem.stats.summary`)."""
    s = summary(x, confidence)
    return s["mean"], s["ci_low"], s["ci_high"]


def more_than(train: pd.Series, one: pd.Series, what: str, confidence: float):
    """``(mean, low, high)`` of the paired change of ``train`` over ``one`` (indexed alike)
    relative to one's mean, or None where that mean is 0 (said so, naming ``what``)."""
    base = one.mean()
    if not base:
        print(f"{what}: one car's mean is 0, so no change relative to it (a window too "
              "short for the metric?)")  # fmt: skip
        return None
    return interval((train - one).to_numpy() / base, confidence)


def train_table(rows: pd.DataFrame, confidence: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per train and speed: each metric's mean and interval; and how much more each train
    gives than one car (``mean_n / mean_1 - 1``, from realisation-wise differences: the
    same profiles)."""
    table, more = [], []
    for (cars, speed), g in rows.groupby(["vehicle.cars", "speed_kmh"]):
        for m in METRICS:
            mean, lo, hi = interval(g[m].to_numpy(), confidence)
            table.append({"cars": cars, "speed_kmh": speed, "metric": m, "n": len(g),
                          "mean": mean, "ci_low": lo, "ci_high": hi})  # fmt: skip
    one = rows[rows["vehicle.cars"] == 1].set_index(["speed_kmh", "realisation"])
    for (cars, speed), g in rows[rows["vehicle.cars"] > 1].groupby(["vehicle.cars", "speed_kmh"]):
        g = g.set_index(["speed_kmh", "realisation"])
        both = g.index.intersection(one.index)
        for m in METRICS:
            change = more_than(
                g.loc[both, m], one.loc[both, m], f"{m} at {speed:g} km/h", confidence
            )
            if change is None:
                continue
            mean, lo, hi = change
            more.append({"cars": cars, "speed_kmh": speed, "metric": m, "n": len(both),
                          "more_than_one_car": mean, "ci_low": lo, "ci_high": hi})  # fmt: skip
    return pd.DataFrame(table), pd.DataFrame(more)


def middle_car(rows: pd.DataFrame, p0: float, confidence: float) -> pd.DataFrame:
    """Per speed: the middle car of three (wheels 5-8, car 2) against the one car, paired
    realisation by realisation: ``mean_middle / mean_1 - 1`` and its interval."""
    out = []
    for speed, g in rows.groupby("speed_kmh"):
        one = g[g["vehicle.cars"] == 1].set_index("realisation")
        three = g[g["vehicle.cars"] == 3].set_index("realisation")
        if one.empty or three.empty:
            continue
        f_max = three[[f"contact_force_max_{j}" for j in (5, 6, 7, 8)]].max(axis=1)
        f_min = three[[f"contact_force_min_{j}" for j in (5, 6, 7, 8)]].min(axis=1)
        mid = pd.DataFrame({"contact_force_max": f_max, "unloading_rate": (p0 - f_min) / p0,
                            "carbody_acc_max": three["carbody_acc_max_car2"],
                            "sperling_wz": three["sperling_wz_car2"]})  # fmt: skip
        both = mid.index.intersection(one.index)
        for m in MIDDLE:
            change = more_than(
                mid.loc[both, m], one.loc[both, m], f"{m} at {speed:g} km/h", confidence
            )
            if change is None:
                continue
            mean, lo, hi = change
            out.append({"speed_kmh": speed, "metric": m, "n": len(both),
                        "one_car": one.loc[both, m].mean(), "middle_car": mid.loc[both, m].mean(),
                        "more_than_one_car": mean, "ci_low": lo, "ci_high": hi})  # fmt: skip
    return pd.DataFrame(out)


def ranking_table(points: Points, confidence: float) -> pd.DataFrame:
    """Per sweep: the subgrade stress at its lowest and highest value and the paired
    change between them, relative to the sweep's middle point."""
    out = []
    for name in SWEEPS:
        key = sweep_points(name)[0]
        rows = rows_of(points, f"{name}_", [key])
        values = sorted(rows[key].unique())
        by = {v: rows[rows[key] == v].set_index("realisation") for v in values}
        lo, hi, mid = by[values[0]], by[values[-1]], by[values[len(values) // 2]]
        both = lo.index.intersection(hi.index)
        m = "subgrade_stress_max"
        d = (hi.loc[both, m] - lo.loc[both, m]).to_numpy() / mid[m].mean()
        mean, a, b = interval(d, confidence)
        out.append({"sweep": name, "key": key, "low": values[0], "high": values[-1],
                    "n": len(both), "change_over_range": mean, "ci_low": a, "ci_high": b,
                    **{f"mean_at_{v:g}": by[v][m].mean() for v in values}})  # fmt: skip
    return pd.DataFrame(out)


def figures(table: pd.DataFrame, points: Points, out: Path, confidence: float) -> None:
    fig, axes = plt.subplots(2, 4, figsize=(13, 6), layout="constrained")
    for ax, m in zip(axes.flat, METRICS):
        scale, unit = HEADLINE[m]
        for speed, g in table[table["metric"] == m].groupby("speed_kmh"):
            g = g.sort_values("cars")
            err = [(g["mean"] - g["ci_low"]) * scale, (g["ci_high"] - g["mean"]) * scale]
            ax.errorbar(g["cars"], g["mean"] * scale, yerr=err, fmt="o-", ms=4, capsize=3,
                        label=f"{speed:g} km/h")  # fmt: skip
        ax.set_xlabel("cars")
        ax.set_ylabel(f"{m} ({unit})", fontsize=8)
        ax.set_xticks(sorted(table["cars"].unique()))
    axes.flat[0].legend(fontsize=8)
    n = int(table["n"].min())
    fig.suptitle(f"mean and {100 * confidence:g} % interval over {n} realisations per point",
                 fontsize=9)  # fmt: skip
    fig.savefig(out / "train.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.8), layout="constrained")
    for name in SWEEPS:
        key = sweep_points(name)[0]
        rows = rows_of(points, f"{name}_", [key])
        x = np.sort(rows[key].unique())
        m, lo, hi = np.array([interval(rows.loc[rows[key] == v, "subgrade_stress_max"], confidence)
                              for v in x]).T * 1e-3  # fmt: skip
        ax.errorbar(x / 1e6, m, yerr=[m - lo, hi - m], fmt="o-", ms=4, capsize=3,
                    label=f"{name}: {key} ({LABELS[name]})")  # fmt: skip
    ax.set_xlabel("swept stiffness (MN/m per pad, or MN/m^2)")
    ax.set_ylabel("subgrade_stress_max (kPa)")
    ax.legend(fontsize=8)
    ax.set_title("three-car train, 200 km/h", fontsize=9)
    fig.savefig(out / "ranking.png", dpi=110)
    plt.close(fig)


def analyse(points: Points, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows = rows_of(points, "cars", ["vehicle.cars", "speed_kmh"])
    confidence = next(iter(points.results.values())).confidence
    table, more = train_table(rows, confidence)
    table.to_csv(out / "train.csv", index=False)
    more.to_csv(out / "underestimate.csv", index=False)
    v = read_config(points.results[next(iter(points.results))].run_dir)["vehicle"]
    p0 = (v["mv"] + 2 * v["mb"] + 4 * v["mw"]) * GRAVITY / 4  # every wheel's static load
    middle = middle_car(rows, p0, confidence)
    middle.to_csv(out / "middle_car.csv", index=False)
    ranking = ranking_table(points, confidence)
    ranking.to_csv(out / "ranking.csv", index=False)
    figures(table, points, out, confidence)
    wide = table.pivot_table(index=["speed_kmh", "cars"], columns="metric", values="mean")
    print(wide[list(METRICS)].to_string(float_format=lambda x: f"{x:.4g}"))
    excess = more.pivot_table(index=["speed_kmh", "cars"], columns="metric",
                              values="more_than_one_car")  # fmt: skip
    print(excess.to_string(float_format=lambda x: f"{x:+.3f}"))
    print(middle.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    print(ranking[["sweep", "change_over_range", "ci_low", "ci_high"]].to_string(index=False))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--cars", default=CARS, help="train lengths, a,b,...")
    parser.add_argument("--speeds", default=SPEEDS, help="km/h, a,b,...")
    args, extra = parser.parse_known_args()
    study = campaign(args.cars.split(","), args.speeds.split(","))
    analyse(run(study, args.runs, extra), args.out)
