"""How closely can two float64 engines agree? Metric sensitivity to round-off.

Runs the reference engine on one Chinese-mean profile and on the same profile scaled by
``1 + 2^-52`` (a one-ulp change of the input, the size of a round-off), the batched engine
on the original, and the reference engine with its Newton tolerance tightened 1e4 times.
For each metric it writes the relative differences to ``results.csv`` and ``table.md``:
a metric whose one-ulp sensitivity is above 1e-9 cannot agree to 1e-9 between any two
float64 solvers, whatever their quality.

    python experiments/agreement/run.py            # 30 m after a 1 m lead-in (~1 minute)
    python experiments/agreement/run.py --travel 150
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

import tmem
from tmem.irregularity import Profile
from tmem.scenario import Scenario
from tmem.solve.batched import BatchedEngine
from tmem.solve.reference import ReferenceEngine

HERE = Path(__file__).resolve().parent


def relative(a: dict, b: dict) -> dict:
    return {k: abs(a[k] - b[k]) / max(abs(b[k]), 1e-300) for k in b}


def main(travel: float, realisation: int) -> pd.DataFrame:
    # The uniform mesh this study's README was measured on (the default is graded now).
    cfg = tmem.load_config([f"simulation.travel={travel}", "simulation.lead_in=1",
                            "simulation.ramp=0.5", "track.mesh.grading=uniform"])  # fmt: skip
    scenario = Scenario.from_config(cfg)
    model, plan = scenario.model, scenario.plan
    profile = scenario.profile(realisation)
    nudged = Profile(profile.x0, profile.dx, profile.z * (1 + 2.0**-52))
    ref = ReferenceEngine(model, plan).run(profile)
    ref_nudged = ReferenceEngine(model, plan).run(nudged)
    ref_tight = ReferenceEngine(model, plan, newton_tol=1e-12).run(profile)
    grid = profile.grid
    batched = BatchedEngine(model, plan, batch_size=4, lanes=4, record=[0], profile_grid=grid)
    got = batched.run([0], [profile]).metrics[0]
    columns = {
        "batched vs reference": relative(got, ref.metrics),
        "reference, input x (1 + 2^-52)": relative(ref_nudged.metrics, ref.metrics),
        "reference, newton_tol 1e-12": relative(ref_tight.metrics, ref.metrics),
    }
    force = np.max(np.abs(ref_nudged.contact_force - ref.contact_force)) / np.max(
        np.abs(ref.contact_force)
    )
    table = pd.DataFrame(columns)
    table.index.name = "metric"
    table = table.loc[[m for m in table.index if not m.startswith("unloaded")]]
    table.to_csv(HERE / "results.csv")
    lines = [f"Relative differences of the metrics, {travel:g} m after a 1 m lead-in, "
             f"realisation {realisation} (`python experiments/agreement/run.py "
             f"--travel {travel:g}`). Contact force history, one-ulp input change: "
             f"{force:.1e} of its peak.", "",
             "| metric | " + " | ".join(columns) + " |",
             "|---|" + "---|" * len(columns)]  # fmt: skip
    for metric, row in table.iterrows():
        lines.append(f"| {metric} | " + " | ".join(f"{v:.1e}" for v in row) + " |")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--travel", type=float, default=30.0, help="m recorded")
    parser.add_argument("--realisation", type=int, default=0)
    args = parser.parse_args()
    main(args.travel, args.realisation)
