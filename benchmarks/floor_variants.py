"""What bounds the batched engine's floor (products + banded solve per step), measured.

Four questions about :meth:`FloorEngine.floor_steps` (benchmarks/throughput.py), each a
variant timed in the same process, interleaved with the floor itself, on the reference
scenario's graded mesh:

- ``ELL``: the products as the engine computed them until 2026-12-16, in ELL form (per
  row the column index of each nonzero, loaded at run time, and a scalar field per
  value), with the engine's substitutions (until then, the band's ends were tested in
  them too). The same bits as the floor.
- ``one thread``: the floor on one of the two cores. Twice the time per realisation:
  the floor scales with cores, no shared resource (L3, memory) bounds it.
- ``two phases``: the floor with the step's phase alternating between 0 and 1, so that
  the matrices of a step stay in cache instead of streaming 57 phases' LU and damping
  from L3. The same time: streaming does not bound it either.
- ``per DOF type``: the engine's ``diagonals="per_dof_type"``, rows by node, each of the
  six DOF types with its own diagonals compiled in (those with a nonzero in a row of
  that type: 12, 12, 18, 18, 12, 12 damping terms instead of 19 in every row, 6 mass
  terms instead of 9, 16-18 of the LU's 19). The same bits as the floor; see
  docs/performance.md for what it gains and what it costs in compile time.

    python benchmarks/floor_variants.py            # writes results/floor_variants.json
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import taichi as ti
from throughput import FloorEngine, scenario

from tmem.solve.batched import STEPS_PER_LAUNCH

HERE = Path(__file__).resolve().parent


def ell(offsets: tuple[int, ...], vals: np.ndarray):
    """ELL form ``(cols[n, w], vals[..., n, w])`` of the diagonals ``(offsets, vals)``: per
    row the columns of its nonzeros (of any matrix), padded with the row's own column and
    a zero value."""
    n = vals.shape[-2]
    used = np.abs(vals).reshape(-1, n, len(offsets)).max(axis=0) > 0
    width = int(used.sum(axis=1).max())
    cols = np.tile(np.arange(n)[:, None], (1, width))
    out = np.zeros(vals.shape[:-1] + (width,))
    for i in range(n):
        k = np.flatnonzero(used[i])
        cols[i, : len(k)] = i + np.asarray(offsets)[k]
        out[..., i, : len(k)] = vals[..., i, k]
    return cols.astype(np.int32), out


@ti.data_oriented
class Ell(FloorEngine):
    """The floor with the products in ELL form and the band's ends tested."""

    def _allocate(self, pre):
        super()._allocate(pre)
        m = pre["matrices"]
        npr = np.float32 if self.precision == "f32" else np.float64
        for name in ("m", "c"):
            (offsets,) = getattr(self, f"{name}_offsets")  # shared diagonals: one row type
            cols, vals = ell(offsets, m[f"{name}_diagonals"])
            setattr(self, f"{name}_width", cols.shape[1])
            for suffix, a, dtype in (("cols", cols, ti.i32), ("vals", vals.astype(npr), self.real)):
                setattr(self, f"{name}_{suffix}", ti.field(dtype, shape=a.shape))
                getattr(self, f"{name}_{suffix}").from_numpy(a)

    @ti.func
    def track_solve(self, b, q, prev):
        L = ti.static(self.lanes)
        n = ti.static(self.n)
        for i in range(n):
            acc = ti.Vector.zero(self.real, L) + self.g_track[q, i]
            for k in ti.static(range(self.m_width)):
                acc += self.m_vals[i, k] * self.p_pred[b, self.m_cols[i, k]]
            for k in ti.static(range(self.c_width)):
                acc += self.c_vals[q, i, k] * self.s_pred[b, self.c_cols[i, k]]
            self.z_star[b, i] = self.lower_terms(b, q, i, 0, acc)
        self.back_substitution(b, q)


@ti.data_oriented
class TwoPhases(FloorEngine):
    """The floor with the phases 0 and 1 alternating: the matrices stay in cache."""

    @ti.func
    def floor_phase(self, n):
        return n % 2


def steps_timed(eng, steps: int) -> float:
    """Seconds per step of ``steps`` floor steps, launched like the engine's."""
    t0 = time.perf_counter()
    for first in range(1, steps + 1, STEPS_PER_LAUNCH):
        eng.floor_steps(first, min(STEPS_PER_LAUNCH, steps + 1 - first), eng.n_blocks)
    ti.sync()
    return (time.perf_counter() - t0) / steps


def compare(precision: str, lanes: int, batch: int, repeats: int, steps: int) -> dict:
    sc, model, _, window = scenario(steps)
    profs = sc.profiles(0, range(batch))
    variants = {"floor": (FloorEngine, 2, "shared"), "ELL": (Ell, 2, "shared"),
                "one thread": (FloorEngine, 1, "shared"), "two phases": (TwoPhases, 2, "shared"),
                "per DOF type": (FloorEngine, 2, "per_dof_type")}  # fmt: skip
    kw = dict(batch_size=batch, lanes=lanes, precision=precision, record=[])
    engs = {
        name: cls(model, window, threads=threads, profile_grid=profs[0].grid, diagonals=d, **kw)
        for name, (cls, threads, d) in variants.items()
    }
    # A state of the run (not zeros) for the bit comparison: the engine's own steps.
    floor = engs["floor"]
    floor.run(list(range(batch)), profs)
    for other in ("ELL", "per DOF type"):
        for name in ("p_pred", "s_pred"):
            getattr(engs[other], name).from_numpy(getattr(floor, name).to_numpy())
    compile_s = {}
    for name, eng in engs.items():
        t0 = time.perf_counter()
        eng.floor_steps(5, 1, eng.n_blocks)
        ti.sync()
        compile_s[name] = time.perf_counter() - t0
    same_bits = {name: bool(np.array_equal(floor.z_star.to_numpy(), engs[name].z_star.to_numpy()))
                 for name in ("ELL", "per DOF type")}  # fmt: skip
    times = {name: [] for name in engs}
    for _ in range(repeats):
        for name, eng in engs.items():
            times[name].append(steps_timed(eng, steps) / batch * 1e6)
    for eng in engs.values():
        eng.close()
    row = {
        "precision": precision,
        "lanes": lanes,
        "batch_size": batch,
        "steps": steps,
        "repeats": repeats,
        "same_bits_as_floor": same_bits,
        "first_call_s_incl_compile": compile_s,
        "us_per_realisation_step_min": {k: min(v) for k, v in times.items()},
        "us_per_realisation_step_median": {k: float(np.median(v)) for k, v in times.items()},
    }
    print(json.dumps(row, indent=1), flush=True)
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--out", default=str(HERE / "results" / "floor_variants.json"))
    args = parser.parse_args()
    configs = (("f32", 16, 64), ("f64", 16, 64), ("f32", 32, 128))
    rows = [compare(p, lanes, batch, args.repeats, args.steps) for p, lanes, batch in configs]
    Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
