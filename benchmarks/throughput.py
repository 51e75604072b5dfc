"""Throughput of the engines on the reference scenario, against the machine's floor.

Reference scenario: CRH3 on CRTS II at 200 km/h, Chinese mean spectrum, 20 m lead-in +
150 m, default mesh and time step. Per-step costs are measured on a window of steps of
that scenario (every step costs the same) and scaled to the full run; the headline
configuration also runs the full scenario once.

    python benchmarks/throughput.py            # prints and writes results/throughput.json
    python benchmarks/throughput.py --quick    # fewer configurations, shorter windows
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import taichi as ti

import tmem
from tmem.scenario import Scenario
from tmem.solve.batched import CPU_CHUNK, BatchedEngine
from tmem.solve.plan import Plan
from tmem.solve.reference import ReferenceEngine

HERE = Path(__file__).resolve().parent


@ti.data_oriented
class FloorEngine(BatchedEngine):
    """The batched engine's unavoidable work alone: the sparse products of the
    right-hand side and one banded solve per step, on the engine's own data."""

    @ti.kernel
    def floor_step(self, q: ti.i32, n_blocks: ti.i32):
        ti.loop_config(parallelize=ti.static(self.threads))
        for task in range(n_blocks * CPU_CHUNK):
            if task % CPU_CHUNK != 0:
                continue
            b = task // CPU_CHUNK
            self.track_solve(b, q)


def scenario(steps: int | None):
    """The scenario, its model and full plan, and a window plan of ``steps`` steps (None:
    full)."""
    sc = Scenario.from_config(tmem.load_config(["irregularity=chinese"]))
    model, plan = sc.model, sc.plan
    window = plan if steps is None else Plan(**{**plan.__dict__, "n_steps": steps, "lead_in": 0.0})
    return sc, model, plan, window


def memory_per_realisation(eng: BatchedEngine) -> int:
    """Bytes of per-realisation state in a batch (vector fields and profiles)."""
    itemsize = 4 if eng.precision == "f32" else 8
    vec_fields = 4 * eng.n + 5 * eng.nu + 6 * max(eng.nw, 1) + 6
    prof = eng.prof_n if eng.profile_grid else 0
    return int((vec_fields + prof) * itemsize + 3 * 8 * max(eng.nw, 1))


def time_batched(model, plan, window, sc, batch, threads, precision, lanes, full=False):
    profs = sc.profiles(0, range(batch))
    grid = profs[0].grid
    eng = FloorEngine(
        model,
        window if not full else plan,
        batch_size=batch,
        lanes=lanes,
        threads=threads,
        precision=precision,
        record=[],
        profile_grid=grid,
    )
    t0 = time.perf_counter()
    eng.run(list(range(batch)), profs)  # compiles
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    eng.run(list(range(batch)), profs)
    run_s = time.perf_counter() - t0
    steps = eng.plan.n_steps
    # Floor: the same number of steps of products + banded solve only.
    eng.floor_step(1, eng.n_blocks)
    t0 = time.perf_counter()
    for n in range(1, steps + 1):
        eng.floor_step(n % plan.n_phases, eng.n_blocks)
    ti.sync()
    floor_s = time.perf_counter() - t0
    per_step = run_s / steps
    per_real = per_step / batch * plan.n_steps
    return {
        "engine": "batched",
        "threads": threads,
        "batch_size": batch,
        "lanes": lanes,
        "precision": precision,
        "steps_timed": steps,
        "first_run_s_incl_compile": compile_s,
        "seconds_per_step_per_batch": per_step,
        "realisation_steps_per_second": batch / per_step,
        "seconds_per_realisation": per_real,
        "core_seconds_per_realisation": per_real * threads,
        "realisations_per_hour": 3600.0 / per_real,
        "floor_seconds_per_realisation": floor_s / steps / batch * plan.n_steps,
        "ratio_to_floor": run_s / floor_s,
        "memory_per_realisation_bytes": memory_per_realisation(eng),
        "full_run": full,
    }


def time_reference(model, plan, sc, steps):
    window = Plan(**{**plan.__dict__, "n_steps": steps, "lead_in": 0.0})
    eng = ReferenceEngine(model, window)
    prof = sc.profile(0)
    t0 = time.perf_counter()
    eng.run(prof)  # factorises every phase once
    setup_and_run = time.perf_counter() - t0
    t0 = time.perf_counter()
    eng.run(prof)
    per_step = (time.perf_counter() - t0) / steps
    factorise = max(setup_and_run - per_step * steps, 0.0)
    per_real = per_step * plan.n_steps + factorise
    return {
        "engine": "reference",
        "threads": 1,
        "steps_timed": steps,
        "seconds_per_step": per_step,
        "factorisation_seconds": factorise,
        "seconds_per_realisation": per_real,
        "core_seconds_per_realisation": per_real,
        "realisations_per_hour": 3600.0 / per_real,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(HERE / "results" / "throughput.json"))
    args = parser.parse_args()
    window_steps = 400 if args.quick else 1500
    sc, model, plan, window = scenario(window_steps)
    info = {
        "scenario": "CRH3, CRTS II, 200 km/h, Chinese mean, 20 m + 150 m",
        "n_steps": plan.n_steps,
        "dt_s": plan.dt,
        "phases": plan.n_phases,
        "dofs_track": model.n_track,
        "dofs_total": model.n_dof,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "cpu": _cpu_name(),
    }
    print(json.dumps(info, indent=1))
    rows = [time_reference(model, plan, sc, 300 if args.quick else 600)]
    print(rows[-1])
    configs = [(64, 2, "f64", 16), (16, 2, "f64", 16), (64, 1, "f64", 16), (64, 2, "f32", 16)]
    if not args.quick:
        configs += [(64, 2, "f64", 32), (128, 2, "f32", 32)]
    for batch, threads, precision, lanes in configs:
        rows.append(time_batched(model, plan, window, sc, batch, threads, precision, lanes))
        print({k: rows[-1][k] for k in ("threads", "batch_size", "lanes", "precision",
                                        "realisations_per_hour", "ratio_to_floor")})  # fmt: skip
    if not args.quick:
        rows.append(time_batched(model, plan, window, sc, 64, 2, "f64", 16, full=True))
        print("full run", rows[-1]["realisations_per_hour"])
    # The machine is shared: time the reference again at the end and keep its faster run
    # (the ratios below are then the least favourable to the batched engine).
    first = rows[0]
    again = time_reference(model, plan, sc, 300 if args.quick else 600)
    best = min(first, again, key=lambda r: r["seconds_per_realisation"])
    rows[0] = {
        **best,
        "seconds_per_step_runs": [first["seconds_per_step"], again["seconds_per_step"]],
    }
    print(rows[0])
    ref = rows[0]["core_seconds_per_realisation"]
    for row in rows[1:]:
        row["speedup_vs_reference_per_core"] = ref / row["core_seconds_per_realisation"]
        row["speedup_vs_reference"] = (
            rows[0]["seconds_per_realisation"] / row["seconds_per_realisation"]
        )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"info": info, "runs": rows}, indent=1))
    print(f"wrote {args.out}")


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
