"""Speed study: 160-400 km/h (the thesis's future work), with intervals, and the track's
critical speed.

Runs ``python -m tmem.experiment +sweep=speed`` at nine speeds with common random numbers
(realisation ``i`` has the same profile, in metres of track, at every speed) into
``runs/`` beside this file (not in git; resumable: rerun the command and every finished
batch is kept), then writes ``speed.csv`` (mean and 95 % interval of each metric per
speed), ``speed.png`` and ``dispersion.png`` (the phase velocity of the track's free waves,
whose least value is the critical speed) here.

    python experiments/speed/run.py                       # 512 realisations per speed
    python experiments/speed/run.py --n 8 --out /tmp/speed simulation.travel=5   # a look
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem.config import validated  # noqa: E402
from tmem.metrics import HEADLINE  # noqa: E402
from tmem.model.dispersion import K_RANGE, critical_speed, phase_velocity  # noqa: E402
from tmem.scenario import track_params  # noqa: E402
from tmem.store import read_config  # noqa: E402
from tmem.sweep import job_dirs  # noqa: E402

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


def run(n: int, runs: Path, speeds: str, extra: list[str]) -> None:
    command = [sys.executable, "-m", "tmem.experiment", "+sweep=speed",
               f"hydra.sweeper.params={{speed_kmh:'{speeds}'}}", f"n_realisations={n}",
               f"hydra.sweep.dir={runs}", *extra]  # fmt: skip
    print("+", " ".join(command[1:]), flush=True)
    subprocess.run(command, check=True)


def table(runs: Path) -> pd.DataFrame:
    """One row per speed and metric: mean, interval, n (from the sweep table)."""
    sweep = pd.read_csv(runs / "sweep.csv").sort_values("speed_kmh")
    rows = []
    for _, r in sweep.iterrows():
        for m in (*PANELS, "carbody_acc_rms", RATE):
            rows.append({"speed_kmh": r["speed_kmh"], "n": r["n"], "metric": m,
                         "mean": r[f"{m}/mean"], "ci_low": r[f"{m}/ci_low"],
                         "ci_high": r[f"{m}/ci_high"]})  # fmt: skip
    return pd.DataFrame(rows)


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


def analyse(runs: Path, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    t = table(runs)
    job = job_dirs(runs)[0]
    params = track_params(validated(read_config(job), str(job / "config.yaml")))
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
    parser.add_argument("--n", type=int, default=512, help="realisations per speed")
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="sweep directory")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--speeds", default=",".join(map(str, SPEEDS)), help="km/h, a,b,...")
    args, extra = parser.parse_known_args()
    run(args.n, args.runs, args.speeds, extra)
    analyse(args.runs, args.out)
