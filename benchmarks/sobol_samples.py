"""What a Sobol sample costs against its realisations' engine time (issue 38, item 4).

Samples of ``R`` realisations at one speed (the default window, ``+study=sobol``, one
``R``-lane block a sample, engine batches of 64 lanes, each block holding its sample's
model once; ``R`` = 8 as the ranking at speed runs them, 16 as the default design) are
run as the points of a campaign in this process, as an experiment runs them; their
seconds are compared with the engine time of ``R`` realisations of the plain default
study in full batches (64 realisations in 16-lane blocks, an engine of its own: its
``run`` alone), measured in the same run, alternating with each shape's rounds. A
sample's seconds include its scenario (config, gate, model, plan: built for every point
before any runs), its share of loading the batch (each block's matrices,
factorisations and equilibrium) and of the integration, and its store and summary.

    python benchmarks/sobol_samples.py            # prints and writes results/sobol_samples.json
    python benchmarks/sobol_samples.py --quick    # one round
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from summary import write

import tmem
from tmem import studies
from tmem.solve.batched import BatchedEngine
from tmem.studies.campaign import Campaign, run

HERE = Path(__file__).resolve().parent
#: Sample shapes: realisations a sample (8 as the ranking at speed runs them, 16 as the
#: default design does) in blocks of as many lanes, engine batches of 64 lanes.
SHAPES = (8, 16)
BATCH = 64


def overrides(r: int) -> list[str]:
    """A sample of ``r`` realisations in one ``r``-lane block, ``BATCH // r`` a batch."""
    return ["+study=sobol", f"n_realisations={r}", f"solver.batch_size={BATCH}",
            f"solver.lanes={r}", "record=[]", "frames=0"]  # fmt: skip


class Plain:
    """The default study's engine in full batches, built apart from the one the studies
    keep (``tmem.study.batched_engine``), so that the samples' campaigns leave it be."""

    def __init__(self):
        scenario = studies.scenario(tmem.load_config(["record=[]", "frames=0"]))
        s = scenario.solver
        self.scenario, self.next = scenario, 0
        grid = scenario.profiles(scenario.seed, [0])[0].grid
        kw = dict(batch_size=s.batch_size, lanes=s.lanes, diagonals=s.diagonals)
        self.engine = BatchedEngine(scenario.model, scenario.plan, profile_grid=grid, **kw)

    def seconds(self) -> float:
        """Seconds per realisation of the next full batch (its profiles drawn first)."""
        size = self.engine.batch_size
        labels = range(self.next, self.next + size)
        self.next += size
        profiles = self.scenario.profiles(self.scenario.seed, labels)
        start = time.perf_counter()
        self.engine.run(labels, profiles)
        return (time.perf_counter() - start) / size


def sample_seconds(r: int, first: int, runs: Path) -> tuple[float, float]:
    """Seconds per sample of two engine batches of samples of ``r`` realisations from
    ``first``, as campaign points, and of building one sample's scenario."""
    k = 2 * BATCH // r
    points = {str(j): (f"sensitivity.sample={j}",) for j in range(first, first + k)}
    start = time.perf_counter()
    run(Campaign(points, tuple(overrides(r)), reports=False), runs, progress=False)
    whole = (time.perf_counter() - start) / k
    start = time.perf_counter()
    studies.scenario(tmem.load_config([*overrides(r), f"sensitivity.sample={first}"]))
    return whole, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", default=str(HERE / "results" / "sobol_samples.json"))
    args = parser.parse_args()
    rounds = 1 if args.quick else args.rounds
    plain = Plain()
    plain.seconds()  # compiles the default engine
    result = {"rounds": rounds}
    with tempfile.TemporaryDirectory() as tmp:
        for r in SHAPES:  # each shape's engine compiled (one full batch), then its rounds
            runs = Path(tmp) / str(r)
            warm = {f"w{j}": (f"sensitivity.sample={j}",) for j in range(BATCH // r)}
            run(Campaign(warm, tuple(overrides(r)), reports=False), runs, progress=False)
            per, samples, scenarios = [], [], []
            for k in range(rounds):
                per.append(plain.seconds())
                whole, scenario = sample_seconds(r, BATCH + k * 2 * BATCH // r, runs)
                samples.append(whole)
                scenarios.append(scenario)
            engine, sample = statistics.median(per), statistics.median(samples)
            result |= {
                f"r{r}_plain_s_per_realisation": engine, f"r{r}_plain_s_of_{r}": r * engine,
                f"r{r}_sample_s": sample, f"r{r}_scenario_s": statistics.median(scenarios),
                f"r{r}_ratio_sample_to_plain": sample / (r * engine),
                f"r{r}_plain_s_each_round": per, f"r{r}_sample_s_each_round": samples,
            }  # fmt: skip
    write(result, args.out)


if __name__ == "__main__":
    main()
