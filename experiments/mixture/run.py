"""The mixture importance sampler checked (issue: items 2b-2c and 3): against plain Monte
Carlo on the short window, and against subset simulation at about 1e-6 on the default
window, 400 km/h, Gaussian amplitudes.

Runs the points of ``campaign.yaml`` in this process (:mod:`tmem.studies.campaign`) into
``runs/`` beside this file (not in git; resumable: rerun the command), then writes
``results.md`` and ``results.csv`` here.

    python experiments/mixture/run.py                    # everything, resumable
    python experiments/mixture/run.py --only mx_short_045,mx_short_050
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from tmem.stats import wilson_interval
from tmem.studies.campaign import Campaign, run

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


def analyse(points, out: Path) -> pd.DataFrame:
    res, seconds = points.results, points.table.set_index("point")["seconds"]
    rows = []
    mixtures = (("mx_short_045", "20 m", 0.45), ("mx_short_050", "20 m", 0.5),
                ("mx_065", "150 m", 0.65), ("mx_070", "150 m", 0.7))  # fmt: skip
    for name, window, threshold in mixtures:
        if name in res:
            rows.append({"window": window, "threshold": threshold, "method": "mixture",
                         "point": name, **answer_of(res[name], threshold),
                         "seconds": seconds[name]})  # fmt: skip
            fit = res[name].fit
            rows[-1]["fit_residual"] = float(fit["residual"].max())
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
    table.to_csv(out / "results.csv", index=False)
    lines = ["# Mixture importance sampling against plain passages and subset simulation",
             "", "400 km/h, Gaussian amplitudes, P(unloading rate > threshold) per passage "
             "(written by run.py).", "",
             "| window | threshold | method | P | CoV | 95 % interval | passages | seconds |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in table.itertuples():
        cov = "" if pd.isna(r.cov) else f"{r.cov:.3f}"
        lines.append(f"| {r.window} | {r.threshold} | {r.method} | {r.probability:.3g} | {cov} | "
                     f"[{r.ci_low:.3g}, {r.ci_high:.3g}] | {int(r.evaluations)} | "
                     f"{r.seconds:.0f} |")  # fmt: skip
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--only", default="", help="points to run, a,b,...")
    args, extra = parser.parse_known_args()
    study = Campaign.load(HERE / "campaign.yaml")
    if args.only:
        study = study.only(args.only.split(","))
    analyse(run(study, args.runs, extra), args.out)
