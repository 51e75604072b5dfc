"""Monte Carlo accuracy of the graded mesh: the same realisations (common random numbers)
of the default study with the graded default mesh, the uniform mesh it replaced, and the
finest uniform mesh and time step of the convergence study.

    python experiments/convergence/paired.py            # writes paired_*.parquet, paired.md

Each mesh's rows are stored as they finish (an interrupted run recomputes only the
missing ones). The table gives, per force and displacement metric, the mean paired
relative difference over the realisations and its 95 % t-interval.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import tmem

HERE = Path(__file__).resolve().parent
#: The meshes compared; every other setting is the default study's (Chinese mean
#: spectrum, 200 km/h, 20 m lead-in + 150 m).
MESHES = {
    "graded": ["track.mesh.grading=graded"],
    "uniform": ["track.mesh.grading=uniform"],
    "finest": ["track.mesh.grading=uniform", "track.mesh.element_length=0.015625",
               "solver.dt_max=2.5e-5", "solver.steps_per_pad=456"],
}  # fmt: skip


def rows(mesh: str, n: int) -> pd.DataFrame:
    """Metrics of realisations ``0 .. n-1`` with ``mesh`` (computed once, then read)."""
    path = HERE / f"paired_{mesh}.parquet"
    if path.exists():
        have = pd.read_parquet(path)
        if len(have) >= n:
            return have.iloc[:n]
    cfg = tmem.load_config([*MESHES[mesh], "solver.batch_size=16", "solver.lanes=8", "record=[]"])
    t0 = time.perf_counter()
    out = tmem.simulate_batch(cfg, range(n))
    frame = pd.DataFrame(out.metrics)
    frame.insert(0, "seconds_per_realisation", (time.perf_counter() - t0) / n)
    frame.to_parquet(path, index=False)
    print(f"{mesh}: {n} realisations, {frame.seconds_per_realisation.iloc[0]:.2f} s each")
    return frame


def paired(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """Mean of ``a / b - 1`` (%) per force and displacement metric, with its 95 %
    t-interval, over the realisations both hold."""
    n = min(len(a), len(b))
    out = []
    for m in (c for c in b.columns if "force" in c or "displacement" in c):
        d = 100 * (a[m].to_numpy()[:n] / b[m].to_numpy()[:n] - 1)
        half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n)
        out.append({"metric": m, "n": n, "mean %": d.mean(), "ci low %": d.mean() - half,
                    "ci high %": d.mean() + half, "max |d| %": np.abs(d).max()})  # fmt: skip
    return pd.DataFrame(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=64, help="realisations, graded and uniform")
    parser.add_argument("--n-finest", type=int, default=16, help="realisations, finest")
    args = parser.parse_args()
    graded, uniform = rows("graded", args.n), rows("uniform", args.n)
    finest = rows("finest", args.n_finest)
    text = ["| comparison | metric | n | mean % | 95 % interval % | max abs % |",
            "|---|---|---|---|---|---|"]  # fmt: skip
    for name, a, b in (("graded vs uniform", graded, uniform),
                       ("graded vs finest", graded, finest),
                       ("uniform vs finest", uniform, finest)):  # fmt: skip
        for r in paired(a, b).itertuples(index=False):
            text.append(f"| {name} | {r.metric} | {r.n} | {r[2]:+.4f} | "
                        f"[{r[3]:+.4f}, {r[4]:+.4f}] | {r[5]:.4f} |")  # fmt: skip
    seconds = {m: f.seconds_per_realisation.iloc[0] for m, f in
               (("graded", graded), ("uniform", uniform), ("finest", finest))}  # fmt: skip
    text += ["", "Seconds per realisation (this run; batches of 16 in 2 blocks of 8 lanes, "
             "2 threads): " + ", ".join(f"{m} {s:.2f}" for m, s in seconds.items())]  # fmt: skip
    (HERE / "paired.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
