"""The mixture method's fit and a few samples on the default window at 400 km/h: its
peak memory (``getrusage``), run time and answer, for docs/performance.md ("The
mixture's fit: memory"). Run it alone on the machine, once per version compared (a
worktree of the older commit with ``PYTHONPATH`` set to it):

    python benchmarks/mixture_fit.py RUN_DIR [overrides]   # prints one line
"""

import argparse
import resource
import time

import tmem
from tmem.scenario import Scenario
from tmem.studies import rare_event

STUDY = ["+study=rare_event", "speed_kmh=400", "irregularity.amplitudes=gaussian", "record=[]",
         "frames=0", "rare_event.method=mixture", "rare_event.threshold=0.65",
         "rare_event.samples=16"]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run_dir", help="a new directory for the run")
    args, overrides = parser.parse_known_args()
    start = time.monotonic()
    scenario = Scenario.from_config(tmem.load_config([*STUDY, *overrides]))
    answer = rare_event.run(scenario, args.run_dir, progress=False, report=False).answer
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    print(
        f"P = {answer.probability!r}, CoV {answer.cov!r}; {time.monotonic() - start:.0f} s, "
        f"peak RSS {peak:.2f} GiB"
    )


if __name__ == "__main__":
    main()
