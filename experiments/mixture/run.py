"""The mixture importance sampler checked: against plain Monte Carlo on the short
window, and against subset simulation at about 1e-6 on the default window, 400 km/h,
Gaussian amplitudes.

Runs the points of ``campaign.yaml`` in this process (:mod:`tmem.studies.campaign`) into
``runs/`` beside this file (not in git; resumable: rerun the command), then writes
``results.md`` and ``results.csv`` here.

    python experiments/mixture/run.py                    # everything, resumable
    python experiments/mixture/run.py --only mx_short_045,mx_short_050
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from tmem import subset
from tmem.stats import wilson_interval
from tmem.store import read_config
from tmem.studies.campaign import Campaign, arguments, run, write_results

HERE = Path(__file__).resolve().parent


def plain_fraction(result, threshold: float) -> dict:
    """The plain passages' fraction beyond ``threshold`` and its Wilson interval."""
    x = result.rows()["unloading_rate"].to_numpy()
    k = int((x > threshold).sum())
    lo, hi = wilson_interval(k, len(x), result.confidence)
    return {"probability": k / len(x), "cov": float("nan"), "ci_low": lo, "ci_high": hi,
            "evaluations": len(x), "failures": k}  # fmt: skip


def answer_of(result, threshold: float) -> dict:
    """A rare-event result's answer at ``threshold`` (subset: along its curve)."""
    a = result.answer if not hasattr(result, "probability") else result.probability(threshold)
    return {"probability": a.probability, "cov": a.cov, "ci_low": a.ci_low,
            "ci_high": a.ci_high, "evaluations": a.evaluations, "state": a.state}  # fmt: skip


def to_cov(samples: pd.DataFrame, threshold: float, target: float) -> int:
    """The fewest samples after which the running estimate's CoV stays at most
    ``target``."""
    w = np.where(samples["y"] > threshold, np.exp(samples["log_weight"]), 0.0)
    n = np.arange(1, len(w) + 1)
    mean = np.cumsum(w) / n
    var = np.maximum(np.cumsum(w * w) / n - mean**2, 0.0) * n / np.maximum(n - 1, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cov = np.where(mean > 0, np.sqrt(var / n) / mean, np.inf)
    above = np.flatnonzero(cov > target)
    return int(above[-1] + 2) if len(above) else 1


def chain_correlation(result, batch: int) -> pd.DataFrame:
    """A subset run's levels after the first: the threshold each estimates its fraction
    at, Au & Beck's correlation factor ``gamma`` of its chains there (its CoV^2 is
    ``(1 - p0) / (N p0) (1 + gamma)``), and the lanes its chain steps use of the engine
    calls they make (``N p0`` candidates a step, calls of ``batch`` lanes)."""
    s, levels = result.settings, result.levels
    step = round(s.n * s.p0)
    calls = -(-step // batch)
    rows = []
    for i, lv in enumerate(levels[1:], start=1):
        t = s.t if i + 1 == len(levels) else subset.next_threshold(lv, s.p0)
        rows.append({"level": i, "threshold": s.sign * t, "gamma": lv.gamma(t),
                     "candidates_per_step": step, "calls_per_step": calls,
                     "lanes_used": step / (calls * batch)})  # fmt: skip
    return pd.DataFrame(rows)


def analyse(points, runs: Path, out: Path) -> pd.DataFrame:
    res, seconds = points.results, points.table.set_index("point")["seconds"]
    rows = []
    mixtures = (("mx_short_045", "20 m", 0.45), ("mx_short_050", "20 m", 0.5),
                ("mx_065", "150 m", 0.65), ("mx_070", "150 m", 0.7))  # fmt: skip
    for name, window, threshold in mixtures:
        if name in res:
            rows.append({"window": window, "threshold": threshold, "method": "mixture",
                         "point": name, **answer_of(res[name], threshold),
                         "seconds": seconds[name]})  # fmt: skip
            fit, samples = res[name].fit, res[name].samples
            rows[-1]["fit_residual"] = float(fit["residual"].max())
            rows[-1]["failures"] = int((samples["y"] > threshold).sum())
            rows[-1]["passages_to_cov_0.3"] = int(fit["passages"]) + to_cov(samples, threshold, 0.3)
    if "mc_short" in res:
        for threshold in (0.45, 0.5):
            rows.append({"window": "20 m", "threshold": threshold, "method": "plain",
                         "point": "mc_short", **plain_fraction(res["mc_short"], threshold),
                         "seconds": seconds["mc_short"]})  # fmt: skip
    if "ss_070" in res:
        for threshold in (0.65, 0.7):
            rows.append({"window": "150 m", "threshold": threshold, "method": "subset",
                         "point": "ss_070", **answer_of(res["ss_070"], threshold),
                         "seconds": seconds["ss_070"]})  # fmt: skip
    table = pd.DataFrame(rows).sort_values(["window", "threshold", "method"], kind="stable")
    chains = None
    if "ss_070" in res:
        batch = int(read_config(runs / "ss_070")["solver"]["batch_size"])
        chains = chain_correlation(res["ss_070"], batch)
        chains.to_csv(out / "chains.csv", index=False)
    table.to_csv(out / "results.csv", index=False)
    lines = ["# Mixture importance sampling against plain passages and subset simulation",
             "", "400 km/h, Gaussian amplitudes, P(unloading rate > threshold) per passage "
             "(written by run.py).", "",
             "| window | threshold | method | P | CoV | 95 % interval | passages | failures "
             "| passages to CoV 0.3 | seconds |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in table.to_dict("records"):
        cov = "" if pd.isna(r["cov"]) else f"{r['cov']:.3f}"
        fails = "" if pd.isna(r.get("failures")) else int(r["failures"])
        to = r.get("passages_to_cov_0.3")
        to = "" if to is None or pd.isna(to) else int(to)
        lines.append(f"| {r['window']} | {r['threshold']} | {r['method']} | "
                     f"{r['probability']:.3g} | {cov} | [{r['ci_low']:.3g}, {r['ci_high']:.3g}] "
                     f"| {int(r['evaluations'])} | {fails} | {to} "
                     f"| {r['seconds']:.0f} |")  # fmt: skip
    if chains is not None:
        lines += ["", "Subset simulation's chains (ss_070): each level's correlation factor "
                  "and the lanes its steps use.", "",
                  "| level | threshold | gamma | candidates a step | engine calls a step "
                  "| lanes used |", "|---|---|---|---|---|---|"]  # fmt: skip
        lines += [f"| {r['level']} | {r['threshold']:.4f} | {r['gamma']:.2f} "
                  f"| {r['candidates_per_step']} | {r['calls_per_step']} "
                  f"| {r['lanes_used']:.0%} |" for r in chains.to_dict("records")]  # fmt: skip
    write_results(out, lines)
    return table


if __name__ == "__main__":
    parser = arguments(__doc__.splitlines()[0], HERE)
    parser.add_argument("--only", default="", help="points to run, a,b,...")
    args, extra = parser.parse_known_args()
    study = Campaign.load(HERE / "campaign.yaml")
    if args.only:
        study = study.only(args.only.split(","))
    analyse(run(study, args.runs, extra), args.runs, args.out)
