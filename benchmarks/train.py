"""What a train costs against one car (issue 31): the batched engine at its defaults (f64,
16 lanes, 64 realisations, per-DOF-type diagonals, the graded mesh of the default domain,
which keeps one car's margins beyond the train), CRH3 at 200 km/h on the Chinese mean
spectrum, per realisation and metre travelled.

Each train length runs a window of steps of its scenario (every step of the window is
recorded, as 88 % of a default run's are, so the reductions and the designer's loads are
in it); the timings of 1, 3 and 8 cars alternate ``REPEATS`` times and the fastest of
each is kept (the machine's speed drifts within minutes). The ratios are against one car
in the same run.

    python benchmarks/train.py            # prints and writes results/train.json
    python benchmarks/train.py --quick    # a shorter window, two repeats
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import tmem
from tmem.scenario import Scenario
from tmem.solve.batched import BatchedEngine
from tmem.solve.plan import Plan

HERE = Path(__file__).resolve().parent
CARS = (1, 3, 8)


def engine(cars: int, steps: int):
    """The default engine of ``cars`` cars on a window of ``steps`` recorded steps, and
    what the timing needs: its profiles, the scenario."""
    sc = Scenario.from_config(tmem.load_config(["irregularity=chinese", f"vehicle.cars={cars}"]))
    plan = Plan(**{**sc.plan.__dict__, "n_steps": steps, "lead_in": 0.0})
    s = sc.solver
    profiles = sc.profiles(0, range(s.batch_size))
    eng = BatchedEngine(sc.model, plan, batch_size=s.batch_size, lanes=s.lanes,
                        threads=s.threads or None, precision=s.precision, record=[],
                        profile_grid=profiles[0].grid, diagonals=s.diagonals)  # fmt: skip
    return eng, profiles, sc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(HERE / "results" / "train.json"))
    args = parser.parse_args()
    steps, repeats = (200, 2) if args.quick else (600, 3)
    built = {}
    for cars in CARS:
        t0 = time.perf_counter()
        eng, profiles, sc = engine(cars, steps)
        eng.run(list(range(eng.batch_size)), profiles)  # compiles
        built[cars] = (eng, profiles, sc, time.perf_counter() - t0)
        print(f"{cars} cars: {sc.model.n_track} track DOFs, compiled and ran in "
              f"{built[cars][3]:.0f} s", flush=True)  # fmt: skip
    times = {cars: [] for cars in CARS}
    for _ in range(repeats):
        for cars in CARS:
            eng, profiles, *_ = built[cars]
            t0 = time.perf_counter()
            eng.run(list(range(eng.batch_size)), profiles)
            times[cars].append(time.perf_counter() - t0)
    rows = []
    for cars in CARS:
        eng, _, sc, first = built[cars]
        plan = sc.plan
        per_step = min(times[cars]) / steps / eng.batch_size  # s per realisation-step
        steps_per_metre = 1.0 / (plan.speed * plan.dt)
        rows.append({
            "cars": cars, "wheels": sc.model.n_wheels, "dofs_track": sc.model.n_track,
            "dofs_vehicle": sc.model.n_dof - sc.model.n_track,
            "domain_m": float(sc.model.track.nodes[-1] - sc.model.track.nodes[0]),
            "elements": sc.model.track.n_elements, "steps_timed": steps,
            "steps_per_metre": steps_per_metre,
            "seconds_per_realisation_metre": per_step * steps_per_metre,
            "run_seconds": times[cars], "first_run_s_incl_compile": first,
        })  # fmt: skip
    one = rows[0]["seconds_per_realisation_metre"]
    for row in rows:
        row["ratio_to_one_car"] = row["seconds_per_realisation_metre"] / one
        row["dof_ratio_to_one_car"] = row["dofs_track"] / rows[0]["dofs_track"]
        dofs = f"{row['dofs_track']} track DOFs ({row['dof_ratio_to_one_car']:.2f}x)"
        print(f"{row['cars']} cars: {dofs}, "
              f"{row['seconds_per_realisation_metre'] * 1e3:.3f} ms per realisation-metre, "
              f"{row['ratio_to_one_car']:.2f}x one car")  # fmt: skip
    out = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
           "date": time.strftime("%Y-%m-%d"), "quick": args.quick, "rows": rows}  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print("written", args.out)


if __name__ == "__main__":
    main()
