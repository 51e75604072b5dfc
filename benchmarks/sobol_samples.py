"""What a Sobol sample costs against its realisations' engine time (issue 38, item 4).

A sample of the ranking at speed (experiments/sensitivity_speed: 8 realisations, one batch
of two 4-lane blocks, the default window, +study=sobol) is run as a point of a campaign,
in this process, as the experiment runs it; its seconds are compared with the engine
time of 8 realisations in full batches (the default study's engine: 64 realisations,
16-lane blocks), measured in the same run. The sample's time is split into its scenario
(config, gate, model, plan), its engine call and the rest (store, summary).

    python benchmarks/sobol_samples.py            # prints and writes results/sobol_samples.json
    python benchmarks/sobol_samples.py --quick    # fewer samples
"""

import argparse
import tempfile
import time
from pathlib import Path

from summary import write

import tmem
from tmem import studies
from tmem.studies.campaign import Campaign, run
from tmem.study import BatchRunner

HERE = Path(__file__).resolve().parent
#: A sample as the ranking at speed runs it (its run.py: --r 8, lanes r / 2).
SAMPLE = ["+study=sobol", "n_realisations=8", "solver.batch_size=8", "solver.lanes=4",
          "record=[]", "frames=0"]  # fmt: skip


def engine_seconds_per_realisation(n: int) -> float:
    """The default engine's seconds per realisation over ``n`` realisations in full
    batches (compiled first)."""
    scenario = studies.scenario(tmem.load_config(["record=[]", "frames=0"]))
    runner = BatchRunner(scenario)
    runner.run(range(runner.batch_size))  # compiles
    start = time.perf_counter()
    runner.run_all(range(n))
    return (time.perf_counter() - start) / n


def sample_seconds(k: int, runs: Path) -> dict:
    """Seconds of ``k`` samples as campaign points, and of one sample's parts."""
    points = {str(j): (f"sensitivity.sample={j}",) for j in range(k + 1)}
    warm = Campaign({"0": points["0"]}, tuple(SAMPLE))
    run(warm, runs, progress=False)  # compiles the sample's engine
    start = time.perf_counter()
    run(Campaign({j: p for j, p in points.items() if j != "0"}, tuple(SAMPLE)), runs,
        progress=False)  # fmt: skip
    whole = (time.perf_counter() - start) / k
    t0 = time.perf_counter()
    cfg = tmem.load_config([*SAMPLE, f"sensitivity.sample={k + 1}"])
    scenario = studies.scenario(cfg)
    t1 = time.perf_counter()
    BatchRunner(scenario).run(range(8))
    t2 = time.perf_counter()
    return {"sample_s": whole, "scenario_s": t1 - t0, "engine_s": t2 - t1}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(HERE / "results" / "sobol_samples.json"))
    args = parser.parse_args()
    k, n = (4, 64) if args.quick else (12, 128)
    per = engine_seconds_per_realisation(n)
    with tempfile.TemporaryDirectory() as tmp:
        parts = sample_seconds(k, Path(tmp))
    full = 8 * per
    result = {
        "samples": k, "realisations_per_sample": 8, "full_batch_realisations": n,
        "engine_s_per_realisation_full_batches": per, "engine_s_of_8_in_full_batches": full,
        **parts, "rest_s": parts["sample_s"] - parts["scenario_s"] - parts["engine_s"],
        "ratio_sample_to_8_in_full_batches": parts["sample_s"] / full,
        "ratio_sample_engine_to_8_in_full_batches": parts["engine_s"] / full,
    }  # fmt: skip
    write(result, args.out)


if __name__ == "__main__":
    main()
