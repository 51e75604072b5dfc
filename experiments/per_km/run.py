"""P(unloading rate > 0.6) per km, computed on a 1 km window, against the independence
extrapolation ``P(L) = 1 - (1 - P(w))^(L / w)`` from the 20 m and 150 m windows: 400
km/h, Chinese mean spectrum, Gaussian amplitudes.

Runs the points of ``campaign.yaml`` in this process (:mod:`tmem.studies.campaign`) into
``runs/`` beside this file (not in git; resumable: rerun the command), then writes
``results.md`` and ``results.csv`` here.

    python experiments/per_km/run.py
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from tmem.store import read_config
from tmem.studies.campaign import Campaign, arguments, run, write_results

HERE = Path(__file__).resolve().parent
KM = 1000.0  # m


def per_km(p: float, window: float) -> float:
    """P over 1 km from P over ``window`` m, sections exceeding independently."""
    return 1.0 - (1.0 - p) ** (KM / window)


def analyse(points, runs: Path, out: Path) -> pd.DataFrame:
    seconds = points.table.set_index("point")["seconds"]
    rows = []
    for name, result in points.results.items():
        a = result.answer
        window = float(read_config(runs / name)["simulation"]["travel"])  # m, the run's own
        rows.append({"point": name, "window_m": window, "method": result.settings.method,
                     "P": a.probability, "cov": a.cov, "ci_low": a.ci_low,
                     "ci_high": a.ci_high, "per_km": per_km(a.probability, window),
                     "per_km_low": per_km(a.ci_low, window),
                     "per_km_high": per_km(a.ci_high, window), "passages": a.evaluations,
                     "seconds": seconds[name]})  # fmt: skip
    table = pd.DataFrame(rows).sort_values("window_m")
    table.to_csv(out / "results.csv", index=False)
    lines = ["# P(unloading rate > 0.6) per km (written by run.py)", "",
             "400 km/h, Chinese mean spectrum, Gaussian amplitudes.", "",
             "| window | method | P per window | CoV | 95 % interval | P per km "
             "(independence from this window) | its interval | passages | seconds |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in table.to_dict("records"):
        lines.append(f"| {r['window_m']:g} m | {r['method']} | {r['P']:.3g} | {r['cov']:.3f} "
                     f"| [{r['ci_low']:.3g}, {r['ci_high']:.3g}] | {r['per_km']:.3g} "
                     f"| [{r['per_km_low']:.3g}, {r['per_km_high']:.3g}] | {r['passages']} "
                     f"| {r['seconds']:.0f} |")  # fmt: skip
    write_results(out, lines)
    return table


if __name__ == "__main__":
    parser = arguments(__doc__.splitlines()[0], HERE)
    args, extra = parser.parse_known_args()
    runs = args.runs
    analyse(run(Campaign.load(HERE / "campaign.yaml"), runs, extra), runs, args.out)
