"""Permissible speed by track quality: P(unloading rate > 0.6) per passage against speed,
and the speed at which it crosses 1e-4 and 1e-6.

Each quality's probability comes from importance sampling about the design points
(``rare_event.method=mixture``, ``--samples`` passages a run) where its amplitudes are
Gaussian, and from subset simulation (``--n`` passages a level) for the thesis's fixed
amplitudes, where the mixture does not apply; ``--method subset`` uses subset simulation
for every quality. For each track quality (``QUALITIES``) the runs go down the speeds
from 400 km/h and stop below the first speed whose upper 95 % bound is under the lowest
target: the probability grows with speed (experiments/speed), so the slower speeds only
add cost. Each run is a ``+study=rare_event`` point of a campaign run in this process
(:mod:`tmem.studies.campaign`), in its own directory under ``runs/`` beside this file
(not in git; resumable: rerun the command). Then it writes here ``probability.csv`` (one
row per quality and speed), ``crossings.csv`` (the speed per quality and target, with
its interval) and ``permissible_speed.png``.

    python experiments/permissible_speed/run.py                  # the study, resumable
    python experiments/permissible_speed/run.py --report         # tables of finished runs
    python experiments/permissible_speed/run.py --samples 32 --speeds 300,400 \\
        --runs /tmp/ps --out /tmp/ps simulation.travel=2         # a look
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem.store import read_config  # noqa: E402
from tmem.studies import campaign  # noqa: E402
from tmem.studies.importance import NO_FAILURE  # noqa: E402
from tmem.studies.rare_event import AT_LEAST_HALF, BOUND  # noqa: E402

HERE = Path(__file__).resolve().parent
#: Track quality -> its irregularity overrides: Gaussian amplitudes (SPEC 6), and the
#: thesis's fixed amplitudes for the Chinese mean.
QUALITIES = {
    "chinese_63.2_fixed": ["irregularity=chinese", "irregularity.amplitudes=fixed"],
    "chinese_63.2": ["irregularity=chinese", "irregularity.amplitudes=gaussian"],
    "chinese_90": [
        "irregularity=chinese",
        "irregularity.percentile=90",
        "irregularity.amplitudes=gaussian",
    ],  # fmt: skip
    "german_low": ["irregularity=german_low", "irregularity.amplitudes=gaussian"],
    "german_high": ["irregularity=german_high", "irregularity.amplitudes=gaussian"],
}
SPEEDS = (400, 375, 350, 325, 300, 275, 250, 225, 200)  # km/h, in the order run
#: Below the range, for a quality still above 1e-6 at its lowest speed: where it stops.
BELOW = (175, 150)
LIMIT = 0.6  # the unloading rate's limit
TARGETS = (1e-4, 1e-6)  # P per passage
#: The window: 20 m recorded after the default 20 m lead-in, where subset simulation was
#: checked against 20,000 plain passages (experiments/rare_event, 5b).
WINDOW = ["simulation.travel=20"]
KM = 1000.0  # m: P per km ~ (KM / window) P for P << 1, the window a run's own


def method(quality: str, args) -> list[str]:
    """The rare-event method of a quality's runs: the mixture (``args.samples`` passages)
    where its amplitudes are Gaussian and ``args.method`` asks for it, else subset
    simulation (``args.n`` a level, at most ``args.levels`` levels)."""
    if args.method == "mixture" and "irregularity.amplitudes=gaussian" in QUALITIES[quality]:
        return ["rare_event.method=mixture", f"rare_event.samples={args.samples}"]
    return ["rare_event.method=subset", f"rare_event.n_per_level={args.n}",
            f"rare_event.max_levels={args.levels}"]  # fmt: skip


def overrides(quality: str, speed: float, args, extra: list[str]) -> list[str]:
    return [*QUALITIES[quality], f"speed_kmh={speed}", *WINDOW, "+study=rare_event",
            "rare_event.metric=unloading_rate", f"rare_event.threshold={args.limit}",
            *method(quality, args), *extra]  # fmt: skip


def answer(result) -> dict:
    """A run's answer as a row, with its method: the estimate where the threshold was
    reached; else only its upper bound (``P`` NaN, ``ci_low`` 0); where the limit lies
    below level 0's median, ``P >= 0.5`` (``P`` 0.5, interval [0.5, 1]); where no
    mixture sample failed, nothing (``P`` and ``ci_high`` NaN, ``ci_low`` 0)."""
    a = result.answer
    row = {"answer": "estimate", "P": a.probability, "cov": a.cov, "ci_low": a.ci_low,
           "ci_high": a.ci_high}  # fmt: skip
    if a.state == BOUND:
        row.update(answer="below", P=np.nan, cov=np.nan, ci_low=0.0)
    elif a.state == AT_LEAST_HALF:
        row.update(answer="at least", P=0.5, cov=np.nan, ci_low=0.5, ci_high=1.0)
    elif a.state == NO_FAILURE:
        row.update(answer="no failure", P=np.nan, cov=np.nan, ci_low=0.0, ci_high=np.nan)
    return {"method": result.settings.method, **row, "evaluations": a.evaluations}


def run_one(quality: str, speed: float, args, extra: list[str]) -> dict:
    """Run (or resume) one subset study, a point of a campaign (:mod:`tmem.studies.
    campaign`: a finished run of the same config is read, not run again); its answer,
    evaluations and seconds (summed over the invocations that computed it)."""
    name = f"{quality}_{speed:g}"
    print(f"== {quality} at {speed:g} km/h: {args.runs / name}", flush=True)
    point = campaign.Campaign({name: tuple(overrides(quality, speed, args, extra))})
    points = campaign.run(point, args.runs, progress=not args.quiet)
    window = read_config(args.runs / name)["simulation"]["travel"]  # m, the run's own
    row = {**answer(points.results[name]), "seconds": float(points.table["seconds"].iloc[0]),
           "window_m": float(window)}  # fmt: skip
    print(f"   P = {row['P']:.3g} [{row['ci_low']:.3g}, {row['ci_high']:.3g}] in "
          f"{row['seconds']:.0f} s", flush=True)  # fmt: skip
    return row


def bracket(values, target: float) -> int:
    """``i`` where ``values[i] < target <= values[i + 1]`` for the last time (``values``
    rising with speed, ascending; NaN counts as below); -1 where the first is already at
    or above it, ``len(values) - 1`` where the last is below it."""
    below = np.flatnonzero(~(np.asarray(values, float) >= target))
    return int(below[-1]) if len(below) else -1


def crossing(speeds, values, target: float) -> float:
    """The speed at which ``values`` (rising with ``speeds``, ascending) reach ``target``,
    interpolated linearly in log P between the two computed speeds around it; ``-inf``
    where the lowest speed is already at or above it, ``+inf`` where the highest is
    below it, NaN where a neighbour has no value."""
    speeds, values = np.asarray(speeds, float), np.asarray(values, float)
    i = bracket(values, target)
    if i < 0:
        return -np.inf
    if i == len(values) - 1:
        return np.inf
    lo, hi = values[i], values[i + 1]
    if np.isnan(lo) or np.isnan(hi):
        return np.nan
    if lo <= 0:
        return speeds[i + 1]
    f = (np.log(target) - np.log(lo)) / (np.log(hi) - np.log(lo))
    return speeds[i] + f * (speeds[i + 1] - speeds[i])


def refinements(rows: pd.DataFrame, gap: float) -> list[float]:
    """Speeds halfway between the two computed speeds around each target's crossing (of
    P, or of its bound where the limit was beyond the levels), where those are more than
    ``gap`` km/h apart."""
    g = rows.sort_values("speed_kmh")
    v = g["speed_kmh"].to_numpy(float)
    curve = np.where(g["answer"] == "below", g["ci_high"], g["P"])
    out = set()
    for target in (*TARGETS, TARGETS[0] / per_km(g)):
        i = bracket(curve, target)
        if 0 <= i < len(v) - 1 and v[i + 1] - v[i] > gap:
            out.add((v[i] + v[i + 1]) / 2)
    return sorted(out, reverse=True)


def per_km(rows: pd.DataFrame) -> float:
    """Passages of the runs' window in a km (``window_m``, from each run's stored config:
    one window for all of ``rows``)."""
    windows = set(rows["window_m"])
    if len(windows) != 1:
        raise ValueError(f"runs of several windows {sorted(windows)} m: no one per-km factor")
    return KM / windows.pop()


def crossings(table: pd.DataFrame) -> pd.DataFrame:
    """Per quality and target (per passage, and per km for 1e-4): the crossing speed and
    its interval, from the curves of ``P`` and of its interval's two ends."""
    rows = []
    for quality, g in table.groupby("quality", sort=False):
        g = g.sort_values("speed_kmh")
        v = g["speed_kmh"].to_numpy()
        targets = [(t, "passage", 1.0) for t in TARGETS] + [(TARGETS[0], "km", per_km(g))]
        for target, per, scale in targets:
            rows.append({
                "quality": quality, "target": target, "per": per,
                "speed_kmh": crossing(v, scale * g["P"], target),
                "low": crossing(v, scale * g["ci_high"], target),
                "high": crossing(v, scale * g["ci_low"], target),
            })  # fmt: skip
    return pd.DataFrame(rows)


def describe(r, speeds) -> str:
    """A crossing in words: ``302 [291, 310] km/h``, ``> 400 km/h``, ``in [250, 275] km/h``
    (``speeds``: those computed for its quality)."""
    if r.low == np.inf:
        return f"> {max(speeds):g} km/h"
    if r.high == -np.inf:
        return f"< {min(speeds):g} km/h"
    low = "<" if r.low == -np.inf else f"{r.low:.0f}"
    high = ">" if r.high == np.inf else f"{r.high:.0f}"
    if np.isfinite(r.speed_kmh):
        return f"{r.speed_kmh:.0f} [{low}, {high}] km/h"
    return f"in [{low}, {high}] km/h"


def figure(table: pd.DataFrame, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for k, (quality, g) in enumerate(table.groupby("quality", sort=False)):
        g = g.sort_values("speed_kmh")
        colour = f"C{k}"
        est = g[g["answer"] == "estimate"]
        methods = ", ".join(sorted(set(g["method"])))
        ax.errorbar(est["speed_kmh"], est["P"], yerr=[est["P"] - est["ci_low"],
                    est["ci_high"] - est["P"]], color=colour, marker="o", ms=4, capsize=3,
                    label=f"{quality.replace('_', ' ')} ({methods})")  # fmt: skip
        below, half = g[g["answer"] == "below"], g[g["answer"] == "at least"]
        ax.plot(below["speed_kmh"], below["ci_high"], "v", color=colour, ms=6, mfc="none")
        ax.plot(half["speed_kmh"], half["P"], "^", color=colour, ms=6, mfc="none")
    for target, style in zip(TARGETS, ("--", ":")):
        ax.axhline(target, color="k", ls=style, lw=1, label=f"target {target:.0e}")
    ax.set_yscale("log")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel(f"P(unloading rate > {LIMIT}) per 20 m passage")
    marks = {"below": "upper 95 % bound where the limit was beyond the levels (v)",
             "at least": "P >= 0.5 (^)"}  # fmt: skip
    shown = [text for answer, text in marks.items() if (table["answer"] == answer).any()]
    ax.set_title(("open: " + ", ".join(shown)) if shown else "95 % intervals", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(args) -> pd.DataFrame:
    """probability.csv, crossings.csv and the figure from the stored rows."""
    path = args.runs / "probability.csv"
    if not path.exists():
        sys.exit(f"{path}: no finished runs; run the study first")
    table = pd.read_csv(path)
    table = table.sort_values(["quality", "speed_kmh"], key=order, ignore_index=True)
    cross = crossings(table)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "probability.csv", index=False)
    cross.to_csv(args.out / "crossings.csv", index=False)
    figure(table, args.out / "permissible_speed.png")
    print("\n| quality | P > 1e-4 per passage from | P > 1e-6 per passage from "
          "| P > 1e-4 per km from |\n|---|---|---|---|")  # fmt: skip
    for quality, g in cross.groupby("quality", sort=False):
        speeds = table.loc[table["quality"] == quality, "speed_kmh"]
        words = " | ".join(describe(r, speeds) for r in g.itertuples())
        print(f"| {quality} | {words} |")
    return table


def order(column: pd.Series) -> pd.Series:
    """Qualities in QUALITIES' order, speeds ascending."""
    if column.name == "quality":
        return column.map(list(QUALITIES).index)
    return column


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the tables go")
    parser.add_argument(
        "--method",
        choices=("mixture", "subset"),
        default="mixture",
        help="for the Gaussian qualities (fixed amplitudes: subset)",
    )
    parser.add_argument("--samples", type=int, default=500, help="the mixture's passages")
    parser.add_argument("--n", type=int, default=2000, help="subset simulation's N per level")
    parser.add_argument("--limit", type=float, default=LIMIT, help="of the unloading rate")
    parser.add_argument("--levels", type=int, default=7, help="rare_event.max_levels")
    parser.add_argument("--qualities", default=",".join(QUALITIES))
    parser.add_argument("--speeds", default=",".join(map(str, SPEEDS)), help="km/h")
    parser.add_argument("--below", type=int, default=1, help="go below the speeds (0: no)")
    parser.add_argument("--refine", type=int, default=1, help="rounds of halving brackets")
    parser.add_argument("--gap", type=float, default=10.0, help="km/h: brackets left as they are")
    parser.add_argument("--report", action="store_true", help="only write the tables")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args, extra = parser.parse_known_args(argv)
    if not args.report:
        rows = []
        speeds = sorted((float(s) for s in args.speeds.split(",")), reverse=True)
        for quality in args.qualities.split(","):
            if quality not in QUALITIES:
                sys.exit(f"--qualities: {quality!r} is not one of {', '.join(QUALITIES)}")
            mine = []
            for speed in (*speeds, *(v for v in BELOW if v < speeds[-1] and args.below)):
                mine.append({"quality": quality, "speed_kmh": speed,
                             **run_one(quality, speed, args, extra)})  # fmt: skip
                if mine[-1]["ci_high"] < min(TARGETS) or mine[-1]["answer"] == "no failure":
                    break  # slower speeds have lower P still
            for _ in range(args.refine):
                for speed in refinements(pd.DataFrame(mine), args.gap):
                    mine.append({"quality": quality, "speed_kmh": speed,
                                 **run_one(quality, speed, args, extra)})  # fmt: skip
            rows += mine
        args.runs.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(rows).to_csv(args.runs / "probability.csv", index=False)
    report(args)


if __name__ == "__main__":
    main(sys.argv[1:])
