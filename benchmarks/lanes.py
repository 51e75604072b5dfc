"""What a batch costs when every lane carries its own parameters (issue 39, item 5).

Two engines of the default study's shape (default window and mesh, f64, 64 realisations
in 16-lane blocks, no records) in one process: one with the scenario's parameters in
every lane, one whose lanes each carry their own track supports and half car (uniform
over the Sobol ranges of ``conf/study/sobol.yaml`` and the CRH3 values +-30 %). Their
batches alternate, ``--repeats`` times; the per-lane batch's time is split into the rows'
models (``tmem.parameters.lane_models``), its loading (the lanes' matrices,
factorisations and static equilibria: ``BatchedEngine.load``) and its integration. The
table gives medians and the ratios of the medians.

    python benchmarks/lanes.py            # prints and writes results/lanes.json
    python benchmarks/lanes.py --quick    # one batch each
"""

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
from summary import write

import tmem
from tmem import studies
from tmem.config import PER_LANE_KEYS
from tmem.parameters import lane_models
from tmem.solve.batched import BatchedEngine

HERE = Path(__file__).resolve().parent
STUDY = ["record=[]", "frames=0"]


def rows(n: int) -> pd.DataFrame:
    """``n`` rows uniform over the Sobol ranges (track) and CRH3 +-30 % (vehicle)."""
    ranges = dict(tmem.load_config(["+study=sobol"]).sensitivity.parameters)
    vehicle = tmem.load_config([]).vehicle
    for key in PER_LANE_KEYS[6:]:
        nominal = vehicle[key.split(".")[1]]
        ranges[key] = [0.7 * nominal, 1.3 * nominal]
    low, high = (np.array([ranges[k][i] for k in PER_LANE_KEYS]) for i in (0, 1))
    u = np.random.default_rng(0).uniform(size=(n, len(low)))
    return pd.DataFrame(low + u * (high - low), columns=list(PER_LANE_KEYS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=str(HERE / "results" / "lanes.json"))
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    scenario = studies.scenario(tmem.load_config(STUDY))
    s, plan = scenario.solver, scenario.plan
    size = s.batch_size
    profiles = scenario.profiles(scenario.seed, range(size))
    kw = dict(batch_size=size, lanes=s.lanes, diagonals=s.diagonals,
              profile_grid=profiles[0].grid)  # fmt: skip
    table = rows(size * (repeats + 1))
    shared = BatchedEngine(scenario.model, plan, **kw)
    first = lane_models(scenario, table.iloc[:size], size)
    per_lane = BatchedEngine(first, plan, per_lane=True, **kw)
    shared.run(range(size), profiles)  # the first runs of each: memory touched, warm
    per_lane.run(range(size), profiles)
    times = {"shared": [], "models": [], "loading": [], "integration": []}
    for k in range(1, repeats + 1):
        t0 = time.perf_counter()
        shared.run(range(size), profiles)
        t1 = time.perf_counter()
        models = lane_models(scenario, table.iloc[k * size : (k + 1) * size], size)
        t2 = time.perf_counter()
        per_lane.load(models)
        t3 = time.perf_counter()
        per_lane.run(range(size), profiles)
        t4 = time.perf_counter()
        for name, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            times[name].append(dt / size)
    med = {name: statistics.median(v) for name, v in times.items()}
    whole = med["models"] + med["loading"] + med["integration"]
    result = {
        "batches_each": repeats, "batch_size": size, "lanes": s.lanes, "steps": plan.n_steps,
        "track_dofs": scenario.model.track.n_dof, "pad_phases": plan.n_phases,
        **{f"{name}_s_per_realisation": v for name, v in med.items()},
        "per_lane_s_per_realisation": whole,
        "ratio_per_lane_to_shared": whole / med["shared"],
        "ratio_integration_to_shared": med["integration"] / med["shared"],
        "ratio_loading_to_shared": med["loading"] / med["shared"],
        "timings_s_per_realisation": times,
    }  # fmt: skip
    write(result, args.out)


if __name__ == "__main__":
    main()
