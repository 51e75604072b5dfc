"""Rare events: subset simulation checked against brute force and importance sampling on
the model, its cost at 1e-6, and the findings (issue: items 5b-5d and 6).

Runs, the points of a campaign in this process (:mod:`tmem.studies.campaign`), into
``runs/`` beside this file (not in git; each resumable: rerun the command):

- ``mc_400_short``: plain Monte Carlo, 20,000 realisations at 400 km/h on a short window
  (20 m recorded after the default 20 m lead-in);
- ``ss_400_short_b``: subset simulation there at a threshold plain Monte Carlo resolves
  (P about 9e-3), with the plain study drawn over it, and ``ss_400_short_b_seed{1..4}``,
  four more seeds, merged;
- ``ss_400_short_deep``: subset simulation there down to 1e-5-1e-6, and importance
  sampling about its failing states (``is_400_short_deep.csv``; :func:`importance`);
  ``ss_400_short_deep_seed1``, another seed;
- ``ss_{200,400}_{fixed,gaussian}``: the default window, unloading rate beyond 0.8, both
  amplitude models: P beyond 0.6, 0.65 and 0.8 from each run's exceedance curve;

then writes ``results.md`` (the tables of the README) and ``findings.csv`` here.

    python experiments/rare_event/run.py                    # everything, resumable
    python experiments/rare_event/run.py --report           # the tables of finished runs
    python experiments/rare_event/run.py --only mc_400_short,ss_400_short_b
    python experiments/rare_event/run.py --runs /tmp/re --n 20 --mc 40 \
        --only mc_400_short,ss_400_short_b simulation.travel=2     # a look
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tmem
from tmem import subset
from tmem.scenario import Scenario
from tmem.stats import wilson_interval
from tmem.studies.campaign import Campaign, run
from tmem.studies.rare_event import BOUND, Evaluator, Result, merge_runs

HERE = Path(__file__).resolve().parent
SHORT = ["speed_kmh=400", "simulation.travel=20"]  # extra overrides may replace these
#: Thresholds of the unloading rate on the short window: where plain Monte Carlo has P
#: 9e-3 (chosen before it ran: 3e-3 to 1e-2 asked), and the deep tail (1e-5 to 1e-6 by
#: the log-linear trend of its tail: 9e-3 at 0.45, 5e-5 at 0.6).
T_BRUTE, T_DEEP = 0.45, 0.68
LIMITS = (0.6, 0.65, 0.8)
RARE = ["+study=rare_event", "rare_event.metric=unloading_rate"]
IS_SAMPLES = 2000
#: Independent subset runs at the brute-force threshold, merged (seed 0 is ss_400_short_b).
SEEDS_B = (0, 1, 2, 3, 4)
MC = "mc_400_short"  # the plain study of the short window


def runs(args) -> dict[str, list[str]]:
    """Each run's overrides."""
    out = {
        MC: [*SHORT, f"n_realisations={args.mc}"],
        "ss_400_short_b": [*SHORT, *RARE, f"rare_event.threshold={args.t_brute}"],
        "ss_400_short_deep": [*SHORT, *RARE, f"rare_event.threshold={args.t_deep}"],
    }
    for seed in SEEDS_B[1:]:
        out[f"ss_400_short_b_seed{seed}"] = [*out["ss_400_short_b"], f"seed={seed}"]
    out["ss_400_short_deep_seed1"] = [*out["ss_400_short_deep"], "seed=1"]
    for speed in (400, 200):
        for amplitudes in ("fixed", "gaussian"):
            out[f"ss_{speed}_{amplitudes}"] = [
                f"speed_kmh={speed}", f"irregularity.amplitudes={amplitudes}", *RARE,
                f"rare_event.threshold={max(LIMITS)}",
            ]  # fmt: skip
    # The cost check (5d): 1.5 N a level and 7 levels, P down to p0^6 = 1e-6 in 9,600
    # evaluations at most.
    out["ss_400_fixed"].append("rare_event.max_levels=7")
    return out


#: N of a run against --n: more where the cost check asks a CoV of 0.3 at 1e-6, fewer at
#: 200 km/h, where the limits lie beyond the levels' reach (the finding is a bound).
N_FACTOR = {"ss_400_fixed": 1.5, "ss_200_fixed": 0.5, "ss_200_gaussian": 0.5}


def points(args, extra: list[str]) -> Campaign:
    """The runs as a campaign's points: each run's overrides with its N per level (and,
    on the short window, the plain study to draw over), then ``extra``."""
    out = {}
    for name, overrides in runs(args).items():
        n = max(int(args.n * N_FACTOR.get(name, 1.0)), 20)
        more = [f"rare_event.n_per_level={n}"] if name.startswith("ss_") else []
        if name.startswith("ss_400_short"):
            more.append(f"rare_event.compare={args.runs / 'mc_400_short'}")
        out[name] = (*overrides, *more, *extra)
    return Campaign(out)


def importance(args, overrides: list[str], shift: str) -> dict:
    """Importance sampling at ss_400_short_deep's threshold, the standard normal shifted
    to ``mu``: ``least``, the failing evaluation of least ``|u|`` (SPEC 9), or ``mean``,
    the mean of the last level's failing states.

    In the model's 254 dimensions every sample has ``|u|`` near ``sqrt(254) = 16``, most
    of it in components the response hardly feels, so the weights of the ``least`` shift,
    ``exp(-|mu|^2 / 2 - mu.z)``, scatter over many orders of magnitude; the ``mean``
    averages those components out but, where failures come from several regions of
    ``u``, may fall between them."""
    run_dir = args.runs / "ss_400_short_deep"
    scenario = Scenario.from_config(tmem.load_config(overrides))
    result = Result.load(run_dir)
    settings, levels = result.settings, result.levels
    if shift == "least":
        mu = result.failure.u
    else:
        mu = levels[-1].u[levels[-1].y > settings.t].mean(axis=0)
    evaluate = Evaluator(scenario, settings, scenario.stream({}))
    start = time.monotonic()
    p, cov, table = subset.importance_sampling(evaluate, mu, settings.t, args.is_n)
    lo, hi = subset.interval(p, cov, result.confidence)
    table.to_parquet(args.runs / f"is_400_short_deep_{shift}.parquet", index=False)
    return {"shift": shift, "threshold": settings.threshold, "probability": p, "cov": cov,
            "ci_low": lo, "ci_high": hi, "evaluations": args.is_n,
            "norm_mu": np.linalg.norm(mu), "failures": int((table["weight"] > 0).sum()),
            "seconds": time.monotonic() - start}  # fmt: skip


def last(run_dir: Path) -> pd.Series:
    return pd.read_csv(run_dir / "rare_event.csv").iloc[-1]


def at(run_dir: Path, threshold: float) -> dict:
    """P beyond ``threshold`` from a run's stored levels (:meth:`Result.probability`):
    ``reached`` False where no level has ``N p0`` states beyond it, and then ``bound``
    its upper bound (the estimate's columns NaN)."""
    a = Result.load(run_dir).probability(threshold)
    bound = a.ci_high if a.state == BOUND else np.nan
    return {"P": a.probability, "cov": a.cov, "ci_low": a.ci_low, "ci_high": a.ci_high,
            "reached": a.state != BOUND, "bound": bound}  # fmt: skip


def report(args) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    lines = ["# Rare-event results (written by run.py)", ""]
    mc_dir, b_dir = args.runs / "mc_400_short", args.runs / "ss_400_short_b"
    if (mc_dir / "realisations.parquet").exists() and (b_dir / "rare_event.csv").exists():
        x = pd.read_parquet(mc_dir / "realisations.parquet")["unloading_rate"]
        k = int((x > args.t_brute).sum())
        confidence = Result.load(b_dir).confidence
        lo, hi = wilson_interval(k, len(x), confidence)
        s = last(b_dir)
        seeds = [b_dir] + [args.runs / f"ss_400_short_b_seed{seed}" for seed in SEEDS_B[1:]]
        seeds = [d for d in seeds if (d / "rare_event.csv").exists()]
        merged = merge_runs(args.runs / "ss_400_short_b_merged", seeds).iloc[-1]
        lines += [
            "## Against brute force (5b)",
            "",
            f"P(unloading rate > {args.t_brute}), 400 km/h, short window:",
            "",
            f"| method | P | {100 * confidence:g} % interval | evaluations |",
            "|---|---|---|---|",
            f"| plain Monte Carlo | {k / len(x):.4g} ({k} of {len(x)}) | "
            f"[{lo:.4g}, {hi:.4g}] | {len(x)} |",
            f"| subset simulation | {s['probability']:.4g} (CoV {s['cov']:.3f}) | "
            f"[{s['ci_low']:.4g}, {s['ci_high']:.4g}] | {int(s['evaluations'])} |",
            f"| subset simulation, {len(seeds)} seeds merged | {merged['probability']:.4g} "
            f"(CoV {merged['cov']:.3f}) | [{merged['ci_low']:.4g}, {merged['ci_high']:.4g}] "
            f"| {int(merged['evaluations'])} |",
            "",
        ]
    deep = args.runs / "ss_400_short_deep"
    is_csv = args.runs / "is_400_short_deep.csv"
    if (deep / "rare_event.csv").exists() and is_csv.exists():
        s, shifts = last(deep), pd.read_csv(is_csv)
        confidence = Result.load(deep).confidence
        lines += [
            "## The deep tail (5c)",
            "",
            f"P(unloading rate > {args.t_deep}), 400 km/h, short window:",
            "",
            f"| method | P | CoV | {100 * confidence:g} % interval | evaluations |",
            "|---|---|---|---|---|",
            f"| subset simulation | {s['probability']:.4g} | {s['cov']:.3f} | "
            f"[{s['ci_low']:.4g}, {s['ci_high']:.4g}] | {int(s['evaluations'])} |",
        ]
        names = {"least": "the failure of least |u|", "mean": "the failing states' mean"}
        for i in shifts.itertuples():
            lines.append(
                f"| importance sampling about {names[i.shift]} (|mu| = {i.norm_mu:.3g}; "
                f"{i.failures} failures) | {i.probability:.4g} | {i.cov:.3f} | "
                f"[{i.ci_low:.4g}, {i.ci_high:.4g}] | {i.evaluations} |"
            )
        lines.append("")
    rows = []
    for speed in (200, 400):
        for amplitudes in ("fixed", "gaussian"):
            run_dir = args.runs / f"ss_{speed}_{amplitudes}"
            if not (run_dir / "rare_event.csv").exists():
                continue
            table = pd.read_csv(run_dir / "rare_event.csv")
            row = table.iloc[-2 if len(table) > 1 else 0]
            deepest = f"{row['threshold']:.3f} at {row['probability']:.2g}"
            confidence = Result.load(run_dir).confidence
            for limit in LIMITS:
                r = at(run_dir, limit)
                rows.append(
                    {
                        "speed_kmh": speed,
                        "amplitudes": amplitudes,
                        "limit": limit,
                        **r,
                        "evaluations": int(table["evaluations"].iloc[-1]),
                        "deepest_level": deepest,
                    }
                )
    if rows:
        findings = pd.DataFrame(rows)
        findings.to_csv(args.out / "findings.csv", index=False)
        lines += [
            "## Findings (6): default window, P(unloading rate > limit)",
            "",
            f"| speed | amplitudes | limit | P | CoV | {100 * confidence:g} % interval "
            "| deepest level "
            "| evaluations |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in findings.itertuples():
            if r.reached:
                p, cov, ci = f"{r.P:.3g}", f"{r.cov:.3f}", f"[{r.ci_low:.3g}, {r.ci_high:.3g}]"
            else:
                p, cov, ci = f"< {r.bound:.2g}", "", ""
            lines.append(
                f"| {r.speed_kmh} | {r.amplitudes} | {r.limit} | {p} | {cov} | {ci} | "
                f"{r.deepest_level} | {r.evaluations} |"
            )
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where results.md goes")
    parser.add_argument("--n", type=int, default=1000, help="subset simulation's N per level")
    parser.add_argument("--mc", type=int, default=20000, help="plain Monte Carlo realisations")
    parser.add_argument("--is-n", type=int, default=IS_SAMPLES, help="importance samples")
    parser.add_argument("--only", default="", help="comma-separated run names")
    parser.add_argument("--t-brute", type=float, default=T_BRUTE, help="5b's threshold")
    parser.add_argument("--t-deep", type=float, default=T_DEEP, help="5c's threshold")
    parser.add_argument("--report", action="store_true", help="only write results.md")
    args, extra = parser.parse_known_args(argv)
    if args.report:
        return report(args)
    campaign = points(args, extra)
    only = [n for n in args.only.split(",") if n] or list(campaign.points)
    # The short-window subset runs draw over the plain study: it runs first.
    for names in ([n for n in only if n == MC], [n for n in only if n != MC]):
        if names:
            run(campaign.only(names), args.runs)
    if "ss_400_short_deep" in only:
        over = list(campaign.points["ss_400_short_deep"])
        table = pd.DataFrame([importance(args, over, shift) for shift in ("least", "mean")])
        table.to_csv(args.runs / "is_400_short_deep.csv", index=False)
        print(table.to_string(index=False), flush=True)
    report(args)


if __name__ == "__main__":
    main(sys.argv[1:])
