"""Thesis chapter 7 at scale: the six one-at-a-time track sweeps with many realisations.

Runs ``python -m tmem.experiment +sweep=NAME`` for the six track parameters (pad, mortar
and subgrade stiffness and damping; five points each over the thesis's ranges, 200 km/h,
Chinese mean spectrum, 150 m after a 20 m lead-in) with common random numbers, each sweep
in ``runs/NAME`` beside this file (not in git). Resumable: rerun the same command and every
finished batch is kept, the rest is computed.

    python experiments/thesis_ch7/run.py                 # 1,000 realisations per point
    python experiments/thesis_ch7/run.py --n 16 --runs /tmp/ch7 --sweeps subgrade \
        simulation.travel=5                              # a quick look; overrides pass on

Then ``python experiments/thesis_ch7/analyse.py`` writes the tables and figures.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SWEEPS = ("pad_stiffness", "pad_damping", "mortar_stiffness", "mortar_damping",
          "subgrade", "subgrade_damping")  # fmt: skip


def run(n: int, runs: Path, sweeps, extra: list[str]) -> None:
    for name in sweeps:
        command = [sys.executable, "-m", "tmem.experiment", f"+sweep={name}",
                   f"n_realisations={n}", f"hydra.sweep.dir={runs / name}", *extra]  # fmt: skip
        print("+", " ".join(command[1:]), flush=True)
        subprocess.run(command, check=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="realisations per grid point")
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="sweep directories")
    parser.add_argument("--sweeps", default=",".join(SWEEPS), help="comma-separated subset")
    args, extra = parser.parse_known_args()
    chosen = args.sweeps.split(",")
    unknown = [s for s in chosen if s not in SWEEPS]
    if unknown:
        parser.error(f"--sweeps: unknown {', '.join(unknown)}; choose from {', '.join(SWEEPS)}")
    run(args.n, args.runs, chosen, extra)
