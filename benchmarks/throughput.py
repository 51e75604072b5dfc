"""Throughput of the engines on the reference scenario, against the machine's floor.

Reference scenario: CRH3 on CRTS II at 200 km/h, Chinese mean spectrum, 20 m lead-in +
150 m, default time step, on three meshes: the graded default, the uniform mesh and the
graded mesh on 120 m. Per-step costs are measured on a window of steps of that scenario
(every step costs the same) and scaled to the full run, the fastest of ``REPEATS``
timings alternating with the floor's; the headline configuration also runs the full
scenario once, and the defaults (the graded mesh's f32 at 32 lanes too) are also timed
with the other form of the band diagonals (``solver.diagonals``).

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
from tmem.solve.batched import CPU_CHUNK, STEPS_PER_LAUNCH, BatchedEngine
from tmem.solve.plan import Plan
from tmem.solve.reference import ReferenceEngine

HERE = Path(__file__).resolve().parent
#: Alternate timings of a configuration and of its floor (the fastest of each kept).
REPEATS = 3
#: The diagonals the defaults are compared with.
OTHER_DIAGONALS = {"shared": "per_dof_type", "per_dof_type": "shared"}


@ti.data_oriented
class FloorEngine(BatchedEngine):
    """The batched engine's unavoidable work alone: the sparse products of the
    right-hand side and one banded solve per step, on the engine's own data."""

    @ti.kernel
    def floor_steps(self, first: ti.i32, count: ti.i32, n_blocks: ti.i32):
        """Steps ``first .. first + count - 1`` of products and solve, launched like
        :meth:`BatchedEngine._advance`."""
        ti.loop_config(parallelize=ti.static(self.threads))
        for task in range(n_blocks * CPU_CHUNK):
            if task % CPU_CHUNK != 0:
                continue
            b = task // CPU_CHUNK
            for k in range(count):
                self.track_solve(b, self.floor_phase(first + k), 0)

    @ti.func
    def floor_phase(self, n):
        """The pad phase of step ``n`` (1-based), the engine's own."""
        return self.step_phase[n - 1]


#: The meshes timed: today's default (graded), the uniform mesh it replaced, and the
#: graded mesh on a domain twice as long.
MESHES = {
    "graded": [],
    "uniform": ["track.mesh.grading=uniform"],
    "graded 120 m": ["track.mesh.length=120"],
}


def scenario(steps: int | None, overrides=()):
    """The scenario, its model and full plan, and a window plan of ``steps`` steps (None:
    full)."""
    sc = Scenario.from_config(tmem.load_config(["irregularity=chinese", *overrides]))
    model, plan = sc.model, sc.plan
    window = plan if steps is None else Plan(**{**plan.__dict__, "n_steps": steps, "lead_in": 0.0})
    return sc, model, plan, window


def memory_per_realisation(eng: BatchedEngine) -> int:
    """Bytes of per-realisation state in a batch (vector fields and profiles)."""
    itemsize = 4 if eng.precision == "f32" else 8
    vec_fields = 4 * eng.n + 5 * eng.nu + 6 * max(eng.nw, 1) + 6
    prof = eng.prof_n if eng.profile_grid else 0
    return int((vec_fields + prof) * itemsize + 3 * 8 * max(eng.nw, 1))


def time_batched(model, plan, window, sc, batch, threads, precision, lanes, diagonals, full=False):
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
        diagonals=diagonals,
    )
    t0 = time.perf_counter()
    eng.run(list(range(batch)), profs)  # compiles
    compile_s = time.perf_counter() - t0
    steps = eng.plan.n_steps
    eng.floor_steps(1, 1, eng.n_blocks)  # compiles
    # The run and its floor (the same number of steps of products + banded solve only)
    # alternately, the fastest of each kept: the machine's speed drifts within minutes.
    run_times, floor_times = [], []
    for _ in range(1 if full else REPEATS):
        t0 = time.perf_counter()
        eng.run(list(range(batch)), profs)
        run_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for first in range(1, steps + 1, STEPS_PER_LAUNCH):
            eng.floor_steps(first, min(STEPS_PER_LAUNCH, steps + 1 - first), eng.n_blocks)
        ti.sync()
        floor_times.append(time.perf_counter() - t0)
    run_s, floor_s = min(run_times), min(floor_times)
    per_step = run_s / steps
    per_real = per_step / batch * plan.n_steps
    median_per_real = float(np.median(run_times)) / steps / batch * plan.n_steps
    return {
        "engine": "batched",
        "threads": threads,
        "batch_size": batch,
        "lanes": lanes,
        "precision": precision,
        "diagonals": diagonals,
        "steps_timed": steps,
        "first_run_s_incl_compile": compile_s,
        "seconds_per_step_per_batch": per_step,
        "realisation_steps_per_second": batch / per_step,
        "seconds_per_realisation": per_real,
        "core_seconds_per_realisation": per_real * threads,
        "realisations_per_hour": 3600.0 / per_real,
        "realisations_per_hour_median": 3600.0 / median_per_real,
        "run_seconds": run_times,
        "floor_seconds": floor_times,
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


def time_mesh(name: str, overrides, quick: bool) -> list[dict]:
    """The reference engine (timed first and last, the faster kept: the ratios are then
    the least favourable to the batched engine) and the batched configurations."""
    sc, model, plan, window = scenario(400 if quick else 1500, overrides)
    ref_steps = 300 if quick else 600
    info = {"mesh": name, "dofs_track": model.n_track, "dofs_total": model.n_dof,
            "elements": model.track.n_elements}  # fmt: skip
    print(json.dumps(info))
    first = time_reference(model, plan, sc, ref_steps)
    # The defaults and f32 at 32 lanes on every mesh, in the default diagonals, and the
    # defaults in the other diagonals; on the graded mesh also f32 at 16 lanes and f64 at
    # 32, and f32 at 32 lanes in the other diagonals.
    default, other = sc.solver.diagonals, OTHER_DIAGONALS[sc.solver.diagonals]
    configs = [(64, 2, "f64", 16, default), (128, 2, "f32", 32, default),
               (64, 2, "f64", 16, other)]  # fmt: skip
    if name == "graded" and not quick:
        configs += [(64, 2, "f32", 16, default), (64, 2, "f64", 32, default)]
    if name == "graded":
        configs += [(128, 2, "f32", 32, other)]
    rows = []
    for batch, threads, precision, lanes, diagonals in configs:
        rows.append(time_batched(model, plan, window, sc, batch, threads, precision, lanes,
                                 diagonals=diagonals))  # fmt: skip
        print({k: rows[-1][k] for k in ("threads", "batch_size", "lanes", "precision", "diagonals",
                                        "realisations_per_hour", "ratio_to_floor")})  # fmt: skip
    if not quick and name == "graded":
        rows.append(time_batched(model, plan, window, sc, 64, 2, "f64", 16, default, full=True))
        print("full run", rows[-1]["realisations_per_hour"])
    again = time_reference(model, plan, sc, ref_steps)
    ref = min(first, again, key=lambda r: r["seconds_per_realisation"])
    ref["seconds_per_step_runs"] = [first["seconds_per_step"], again["seconds_per_step"]]
    print(ref)
    for row in rows:
        core, wall = "core_seconds_per_realisation", "seconds_per_realisation"
        row["speedup_vs_reference_per_core"] = ref[core] / row[core]
        row["speedup_vs_reference"] = ref[wall] / row[wall]
    return [{**info, **row} for row in (ref, *rows)]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(HERE / "results" / "throughput.json"))
    args = parser.parse_args()
    _, _, plan, _ = scenario(None)
    info = {
        "scenario": "CRH3, CRTS II, 200 km/h, Chinese mean, 20 m + 150 m",
        "n_steps": plan.n_steps,
        "dt_s": plan.dt,
        "phases": plan.n_phases,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "cpu": _cpu_name(),
    }
    print(json.dumps(info, indent=1))
    rows = [row for name, ov in MESHES.items() for row in time_mesh(name, ov, args.quick)]
    batched = [r for r in rows if r["engine"] == "batched" and not r["full_run"]]

    def key(r):
        return r["precision"], r["lanes"], r["batch_size"], r["diagonals"]

    # Each configuration against the uniform mesh (in its own diagonals, and in the
    # shared ones: the defaults when issue 11 was filed), and each DOF type's own
    # diagonals against the shared ones, in the same run.
    uniform = {key(r): r for r in batched if r["mesh"] == "uniform"}
    shared = {(r["mesh"], *key(r)[:3]): r for r in batched if r["diagonals"] == "shared"}
    for row in batched:
        rate = row["realisations_per_hour"]
        if key(row) in uniform:
            row["vs_uniform"] = rate / uniform[key(row)]["realisations_per_hour"]
        if (base := shared.get(("uniform", *key(row)[:3]))) is not None:
            row["vs_uniform_shared"] = rate / base["realisations_per_hour"]
        base = shared.get((row["mesh"], *key(row)[:3]))
        if row["diagonals"] != "shared" and base:
            row["vs_shared"] = rate / base["realisations_per_hour"]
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
