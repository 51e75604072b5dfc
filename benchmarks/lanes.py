"""What a batch costs when every lane carries its own parameters (issue 39, item 5).

The default study's engine (default window and mesh, f64, 64 realisations in 16-lane
blocks, no records) runs ``n`` realisations in full batches twice in one process: with
the scenario's parameters in every lane, and with each realisation's own track supports
and half car (uniform over the Sobol ranges of ``conf/study/sobol.yaml`` and the CRH3
values +-30 %). The per-lane time is split into the models of the rows
(``tmem.parameters.lane_models``), the engine's loading of each batch's lanes (their
matrices, factorisations and static equilibria) and the integration.

    python benchmarks/lanes.py            # prints and writes results/lanes.json
    python benchmarks/lanes.py --quick    # one batch each
"""

import argparse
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
from tmem.study import BatchRunner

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
    parser.add_argument("--out", default=str(HERE / "results" / "lanes.json"))
    args = parser.parse_args()
    scenario = studies.scenario(tmem.load_config(STUDY))
    runner = BatchRunner(scenario)
    size = runner.batch_size
    n = size if args.quick else 2 * size
    table = rows(n)

    runner.run(range(size))  # compiles the shared engine
    start = time.perf_counter()
    runner.run_all(range(n))
    shared = (time.perf_counter() - start) / n

    loading = []
    load = BatchedEngine.load

    def timed_load(engine, model):
        t = time.perf_counter()
        load(engine, model)
        loading.append(time.perf_counter() - t)

    BatchedEngine.load = timed_load
    models = lane_models(scenario, table.iloc[:size], size)
    runner.run(range(size), models)  # compiles the per-lane engine
    loading.clear()
    t0 = time.perf_counter()
    models = lane_models(scenario, table, n)
    t1 = time.perf_counter()
    runner.run_all(range(n), models)
    t2 = time.perf_counter()
    BatchedEngine.load = load
    per_lane = (t2 - t0) / n
    result = {
        "realisations": n, "batch_size": size, "lanes": scenario.solver.lanes,
        "steps": scenario.plan.n_steps, "track_dofs": scenario.model.track.n_dof,
        "pad_phases": scenario.plan.n_phases,
        "shared_s_per_realisation": shared,
        "per_lane_s_per_realisation": per_lane,
        "per_lane_models_s_per_realisation": (t1 - t0) / n,
        "per_lane_loading_s_per_realisation": sum(loading) / n,
        "per_lane_integration_s_per_realisation": (t2 - t1 - sum(loading)) / n,
        "ratio_per_lane_to_shared": per_lane / shared,
        "ratio_integration_to_shared": (t2 - t1 - sum(loading)) / n / shared,
    }  # fmt: skip
    write(result, args.out)


if __name__ == "__main__":
    main()
