"""Uncertain inputs (issue 39, items 4a-b): total expectation and total probability over
an uncertain subgrade.

A plain study whose subgrade modulus ``track.subgrade.k`` (k3) is uniform over its Sobol
range (conf/study/sobol.yaml, 20-100 MN/m^2) against the Gauss-Legendre average of
studies at fixed k3 on the quadrature's nodes. Every point has the same seed, so
realisation ``i`` has the same profile everywhere (the uncertain k3 is drawn from a
component of its own, SPEC 10): for each metric ``y``,

    E[y] = (1 / (b - a)) int_a^b E[y | k3] dk3 ~ sum_j (w_j / 2) E[y | k3_j],

and, realisation by realisation, ``d_i = y_i(k3_i) - sum_j (w_j / 2) y_i(k3_j)`` has mean
zero (up to the quadrature's error), a paired comparison far sharper than the two means'
intervals. ``--part rare`` (item 4b): a rare-event run (subset simulation) of
``P(subgrade_stress_max > T)`` with the same uncertain k3 against the total probability
``sum_j (w_j / 2) P(. | k3_j)`` of conditional rare-event runs at the nodes. The points
run as a campaign in this process into ``runs/`` beside this file (not in git;
resumable: rerun the command), then ``expectation.csv`` (``probability.csv``) is
written here.

    python experiments/uncertain/run.py                      # 512 realisations a point
    python experiments/uncertain/run.py --part rare          # 4b: six rare-event runs
    python experiments/uncertain/run.py --runs /tmp/u/runs --out /tmp/u \\
        n_realisations=8 simulation.travel=5                  # a look
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from tmem.metrics import HEADLINE
from tmem.studies.campaign import Campaign, Points, run
from tmem.studies.rare_event import BOUND

HERE = Path(__file__).resolve().parent
KEY = "track.subgrade.k"
LOW, HIGH = 20e6, 100e6  # N/m^2, the Sobol range of k3
NODES = 5  # Gauss-Legendre nodes: exact for a polynomial of degree 9 in k3
CONFIDENCE = 0.95
#: The metrics compared (every continuous one the default study reports).
METRICS = ("rail_displacement_max", "slab_displacement_max", "base_displacement_max",
           "contact_force_max", "contact_force_min", "unloading_rate", "carbody_acc_max",
           "carbody_acc_rms", "pad_force_max", "mortar_stress_max", "subgrade_stress_max",
           "sperling_wz")  # fmt: skip


#: The rare event of item 4b: the subgrade stress beyond T (N/m^2; the 99.8 % quantile of
#: the uncertain study's 512 passages is 20.9 kPa), N passages a level; at a node the
#: levels stop at RARE_LEVELS (a soft subgrade's probability, far below, is then bounded).
THRESHOLD = 21e3
RARE_N = 300
RARE_LEVELS = 4


def quadrature() -> tuple[np.ndarray, np.ndarray]:
    """The nodes (N/m^2) and weights (summing to 1) of the average over [LOW, HIGH]."""
    x, w = np.polynomial.legendre.leggauss(NODES)
    return LOW + (HIGH - LOW) * (x + 1) / 2, w / 2


def campaign(n: int) -> Campaign:
    """The uncertain point and one point per node, ``n`` realisations each."""
    nodes, _ = quadrature()
    points = {"uncertain": (f"+uncertain.{KEY}.uniform=[{LOW:g},{HIGH:g}]",)}
    points |= {f"node_{j}": (f"{KEY}={k:.17g}",) for j, k in enumerate(nodes)}
    return Campaign(points, (f"n_realisations={n}", "record=[]", "frames=0"), reports=False)


def rare_campaign() -> Campaign:
    """The uncertain rare-event point and one conditional point per node."""
    nodes, _ = quadrature()
    common = ("+study=rare_event", "rare_event.metric=subgrade_stress_max",
              f"rare_event.threshold={THRESHOLD:g}", f"rare_event.n_per_level={RARE_N}",
              "record=[]", "frames=0")  # fmt: skip
    points = {"rare_uncertain": (f"+uncertain.{KEY}.uniform=[{LOW:g},{HIGH:g}]",)}
    points |= {f"rare_node_{j}": (f"{KEY}={k:.17g}", f"rare_event.max_levels={RARE_LEVELS}")
               for j, k in enumerate(nodes)}  # fmt: skip
    return Campaign(points, common, reports=False)


def total_probability(points: Points) -> pd.DataFrame:
    """The uncertain run's answer against the quadrature of the conditional runs': each
    node's answer (an estimate, or an upper bound where its levels ended first), and the
    total with its interval (the nodes' CoVs combined as if independent; a bound enters
    at its upper value, with no spread)."""
    _, weights = quadrature()
    rows = []
    for name, result in points.results.items():
        a = result.answer
        rows.append({"point": name, "state": a.state, "probability": a.probability,
                     "ci_low": a.ci_low, "ci_high": a.ci_high, "cov": a.cov,
                     "evaluations": a.evaluations})  # fmt: skip
    nodes = pd.DataFrame(rows[1:])
    bound = (nodes["state"] == BOUND).to_numpy()
    p = np.where(bound, nodes["ci_high"], nodes["probability"])
    total = float(np.sum(weights * p))
    sd = float(np.sqrt(np.sum(np.where(bound, 0.0, weights * p * nodes["cov"]) ** 2)))
    h = stats.norm.ppf(0.5 + CONFIDENCE / 2) * sd
    rows.append({"point": "total_of_nodes", "state": "quadrature", "probability": total,
                 "ci_low": max(total - h, 0.0), "ci_high": total + h, "cov": sd / total,
                 "evaluations": int(nodes["evaluations"].sum())})  # fmt: skip
    out = pd.DataFrame(rows)
    out["weight"] = [np.nan, *weights, np.nan]
    return out


def interval(x: np.ndarray) -> tuple[float, float, float]:
    """Mean of ``x`` and its Student-t interval at CONFIDENCE."""
    m, se = x.mean(), x.std(ddof=1) / np.sqrt(len(x))
    h = stats.t.ppf(0.5 + CONFIDENCE / 2, len(x) - 1) * se
    return m, m - h, m + h


def table(points: Points) -> pd.DataFrame:
    """Per metric: the uncertain study's mean, the quadrature's, their paired difference,
    each with its interval, and whether each interval holds the other's mean."""
    _, weights = quadrature()
    rows = {name: s.rows().set_index("realisation").sort_index()
            for name, s in points.results.items()}  # fmt: skip
    unc = rows["uncertain"]
    nodes = [rows[f"node_{j}"] for j in range(NODES)]
    out = []
    for m in METRICS:
        y = unc[m].to_numpy()
        gl = sum(w * node[m].to_numpy() for w, node in zip(weights, nodes))
        mu, lo, hi = interval(y)
        g, g_lo, g_hi = interval(gl)
        d, d_lo, d_hi = interval(y - gl)
        scale, unit = HEADLINE.get(m, (1.0, "-"))
        out.append({"metric": m, "unit": unit, "n": len(y),
                    "uncertain": mu * scale, "uncertain_low": lo * scale,
                    "uncertain_high": hi * scale, "quadrature": g * scale,
                    "quadrature_low": g_lo * scale, "quadrature_high": g_hi * scale,
                    "difference": d * scale, "difference_low": d_lo * scale,
                    "difference_high": d_hi * scale,
                    "quadrature_in_interval": bool(lo <= g <= hi),
                    "zero_in_difference": bool(d_lo <= 0 <= d_hi)})  # fmt: skip
    return pd.DataFrame(out)


def analyse(points: Points, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    t = table(points)
    t.to_csv(out / "expectation.csv", index=False)
    k3 = points.results["uncertain"].rows()[KEY]
    print(f"k3 drawn: {len(k3)} values in [{k3.min():.4g}, {k3.max():.4g}] N/m^2, "
          f"mean {k3.mean():.4g} (uniform: {(LOW + HIGH) / 2:.4g})")  # fmt: skip
    cols = ["metric", "unit", "uncertain", "quadrature", "difference", "difference_low",
            "difference_high", "quadrature_in_interval", "zero_in_difference"]  # fmt: skip
    print(t[cols].to_string(index=False, float_format=lambda x: f"{x:.5g}"))
    return t


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--n", type=int, default=512, help="realisations per point")
    parser.add_argument("--part", choices=("expectation", "rare"), default="expectation")
    args, extra = parser.parse_known_args()
    if args.part == "rare":
        t = total_probability(run(rare_campaign(), args.runs, extra))
        args.out.mkdir(parents=True, exist_ok=True)
        t.to_csv(args.out / "probability.csv", index=False)
        print(t.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    else:
        analyse(run(campaign(args.n), args.runs, extra), args.out)
