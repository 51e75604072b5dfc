"""Thesis chapter 7 at scale: the six one-at-a-time track sweeps with many realisations.

Runs the six track sweeps of ``conf/sweep/`` (pad, mortar and subgrade stiffness and
damping; five points each over the thesis's ranges, 200 km/h, Chinese mean spectrum,
150 m after a 20 m lead-in) with common random numbers, as the points of one campaign in
this process (:mod:`tmem.studies.campaign`), each in ``runs/SWEEP_VALUE`` beside this
file (not in git). Resumable: rerun the same command and every finished point and batch
is kept, the rest is computed.

    python experiments/thesis_ch7/run.py                 # 1,000 realisations per point
    python experiments/thesis_ch7/run.py --runs /tmp/ch7 --sweeps subgrade \
        n_realisations=16 simulation.travel=5            # a quick look; overrides pass on

Then ``python experiments/thesis_ch7/analyse.py`` writes the tables and figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tmem.studies.campaign import Campaign, run, sweep_points

HERE = Path(__file__).resolve().parent
SWEEPS = ("pad_stiffness", "pad_damping", "mortar_stiffness", "mortar_damping",
          "subgrade", "subgrade_damping")  # fmt: skip


def campaign(sweeps) -> Campaign:
    """The points of the sweeps ``sweeps`` (``SWEEP_VALUE``), 1,000 realisations each."""
    points = {}
    for name in sweeps:
        points.update(sweep_points(name)[1])
    return Campaign(points, ("n_realisations=1000",))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--sweeps", default=",".join(SWEEPS), help="comma-separated subset")
    args, extra = parser.parse_known_args()
    chosen = args.sweeps.split(",")
    unknown = [s for s in chosen if s not in SWEEPS]
    if unknown:
        parser.error(f"--sweeps: unknown {', '.join(unknown)}; choose from {', '.join(SWEEPS)}")
    run(campaign(chosen), args.runs, extra)
