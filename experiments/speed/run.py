"""Speed study: 160-400 km/h (the thesis's future work), with intervals, and the track's
critical speed.

Runs nine speeds, the points of a campaign in this process (:mod:`tmem.studies.campaign`),
with common random numbers (realisation ``i`` has the same profile, in metres of track,
at every speed) into ``runs/speed_V`` beside this file (not in git; resumable: rerun the
command and every finished point and batch is kept), then writes ``speed.csv`` (mean and
95 % interval of each metric per speed), ``speed.png`` and ``dispersion.png`` (the phase
velocity of the track's free waves, whose least value is the critical speed) here.

    python experiments/speed/run.py                       # 512 realisations per speed
    python experiments/speed/run.py --out /tmp/speed n_realisations=8 simulation.travel=5
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem.build import track_params  # noqa: E402
from tmem.config import checked, validated  # noqa: E402
from tmem.metrics import HEADLINE  # noqa: E402
from tmem.model.dispersion import K_RANGE, critical_speed, phase_velocity  # noqa: E402
from tmem.store import read_config  # noqa: E402
from tmem.studies.campaign import Campaign, Points, run  # noqa: E402

HERE = Path(__file__).resolve().parent
SPEEDS = (160, 190, 220, 250, 280, 310, 340, 370, 400)  # km/h
#: metric -> label of its panel (display scale and unit from tmem.metrics.HEADLINE)
PANELS = {
    "contact_force_max": "max contact force",
    "unloading_rate": "unloading rate, max over wheels",
    "rail_displacement_max": "max rail displacement",
    "carbody_acc_max": "max car-body acceleration",
}
RATE = "wheel_load_reduction_rate"


def campaign(speeds) -> Campaign:
    """One point per speed (km/h), ``speed_V``, 512 realisations each."""
    points = {f"speed_{v:g}": (f"speed_kmh={v:g}",) for v in speeds}
    return Campaign(points, ("n_realisations=512",))


def table(points: Points) -> pd.DataFrame:
    """One row per speed and metric: mean, interval, n (from each point's summary)."""
    rows = []
    for summary in points.results.values():
        speed = read_config(summary.run_dir)["speed_kmh"]
        t = summary.table.set_index("metric")
        for m in (*PANELS, "carbody_acc_rms", RATE):
            r = t.loc[m]
            rows.append({"speed_kmh": speed, "n": summary.n, "metric": m, "mean": r["mean"],
                         "ci_low": r["ci_low"], "ci_high": r["ci_high"]})  # fmt: skip
    return pd.DataFrame(rows).sort_values(["speed_kmh"], kind="stable", ignore_index=True)


def figures(t: pd.DataFrame, v_cr: float, params, out: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), layout="constrained")
    for ax, (m, label) in zip(axes.flat, PANELS.items()):
        scale, unit = HEADLINE[m]
        d = t[t["metric"] == m]
        v = d["speed_kmh"].to_numpy()
        ax.fill_between(v, d["ci_low"] * scale, d["ci_high"] * scale, alpha=0.3, lw=0)
        ax.plot(v, d["mean"] * scale, "o-", ms=3)
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel(f"{label} ({unit})")
    fig.suptitle(
        f"mean and 95 % interval, n = {int(t['n'].min())} per speed; the track's critical "
        f"speed, {v_cr * 3.6:,.0f} km/h, lies beyond the axis (dispersion.png)",
        fontsize=9,
    )
    fig.savefig(out / "speed.png", dpi=110)
    plt.close(fig)
    k = np.geomspace(*K_RANGE, 300)
    c = np.array([phase_velocity(params, x) for x in k]) * 3.6
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    ax.semilogx(2 * np.pi / k, c, label="phase velocity of the lowest branch")
    ax.axhline(v_cr * 3.6, color="tab:red", ls="--", label=f"critical speed {v_cr * 3.6:,.0f} km/h")
    v = t["speed_kmh"]
    ax.axhspan(v.min(), v.max(), color="tab:green", alpha=0.2, label="speeds studied")
    ax.set_xlabel("wavelength (m)")
    ax.set_ylabel("km/h")
    ax.set_ylim(0, 3 * v_cr * 3.6)
    ax.legend(fontsize=8)
    fig.savefig(out / "dispersion.png", dpi=110)
    plt.close(fig)


def analyse(points: Points, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    t = table(points)
    job = next(iter(points.results.values())).run_dir
    params = track_params(checked(validated(read_config(job), str(job / "config.yaml"))).track)
    v_cr = critical_speed(params)
    t["speed_over_critical"] = t["speed_kmh"] / (v_cr * 3.6)
    t.to_csv(out / "speed.csv", index=False)
    figures(t, v_cr, params, out)
    wide = t.pivot(index="speed_kmh", columns="metric", values="mean")
    print(f"critical speed {v_cr * 3.6:.0f} km/h")
    print(wide[[*PANELS, RATE]].to_string(float_format=lambda x: f"{x:.5g}"))
    return t


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--speeds", default=",".join(map(str, SPEEDS)), help="km/h, a,b,...")
    args, extra = parser.parse_known_args()
    speeds = [float(v) for v in args.speeds.split(",")]
    analyse(run(campaign(speeds), args.runs, extra), args.out)
