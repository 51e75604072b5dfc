"""What bounds the batched engine's floor (products + banded solve per step), measured.

Three questions about :meth:`FloorEngine.floor_steps` (benchmarks/throughput.py), each a
variant timed in the same process, interleaved with the floor itself, on the reference
scenario's graded mesh:

- ``one thread``: the floor on one of the two cores. Twice the time per realisation:
  the floor scales with cores, no shared resource (L3, memory) bounds it.
- ``two phases``: the floor with the step's phase alternating between 0 and 1, so that
  the matrices of a step stay in cache instead of streaming 57 phases' LU and damping
  from L3. The same time: streaming does not bound it either.
- ``static offsets``: rows by node, each of the six DOF types with its own column
  offsets compiled in (the union pattern of that type: 12, 12, 18, 18, 12, 12 damping
  terms instead of 18 for every row, no index loads) and the state padded so that no
  row tests the band's ends. The same bits as the floor; faster, at 8 times the
  compile time, which is why the engine does not do it (README, Performance).

    python benchmarks/floor_variants.py            # writes results/floor_variants.json
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import taichi as ti
from throughput import FloorEngine, scenario

from tmem.solve.assembly import BW, WIDTH
from tmem.solve.batched import STEPS_PER_LAUNCH

HERE = Path(__file__).resolve().parent
#: DOFs per node (rail, slab, base; deflection and rotation), the period of the pattern.
PERIOD = 6


def type_pattern(cols: np.ndarray, vals: np.ndarray):
    """The ELL matrix ``(cols[n, w], vals[..., n, w])`` with each DOF type's union of
    column offsets: ``(offsets per type, values[..., n, max offsets])``."""
    n = cols.shape[0]
    used = np.abs(vals).reshape(-1, *cols.shape).max(axis=0) > 0
    offsets = [
        tuple(sorted({int(c) - i for i in range(d, n, PERIOD) for c in cols[i][used[i]]}))
        for d in range(PERIOD)
    ]
    out = np.zeros(vals.shape[:-1] + (max(len(o) for o in offsets),))
    for i in range(n):
        for k in np.flatnonzero(used[i]):
            out[..., i, offsets[i % PERIOD].index(int(cols[i, k]) - i)] = vals[..., i, k]
    return offsets, out


@ti.data_oriented
class TwoPhases(FloorEngine):
    """The floor with the phases 0 and 1 alternating: the matrices stay in cache."""

    @ti.func
    def floor_phase(self, n):
        return n % 2


@ti.data_oriented
class StaticOffsets(FloorEngine):
    """The floor by node with per-DOF-type offsets compiled in, on padded state."""

    def _allocate(self, pre):
        super()._allocate(pre)
        m = pre["matrices"]
        self.m_off, m_vals = type_pattern(m["m_cols"], m["m_vals"])
        self.c_off, c_vals = type_pattern(m["c_cols"], m["c_vals"])
        npr = np.float32 if self.precision == "f32" else np.float64
        for name, a in (("m_typed", m_vals), ("c_typed", c_vals)):
            setattr(self, name, ti.field(self.real, shape=a.shape))
            getattr(self, name).from_numpy(a.astype(npr))
        shape = (max(self.n_blocks, 2), self.n + 2 * BW)
        for name in ("p_padded", "s_padded", "z_padded"):
            setattr(self, name, ti.Vector.field(self.lanes, self.real, shape=shape))

    @ti.kernel
    def pad_state(self):
        """The predictors into the padded fields (zeros beyond both ends)."""
        for b, i in ti.ndrange(max(self.n_blocks, 2), self.n):
            self.p_padded[b, i + BW] = self.p_pred[b, i]
            self.s_padded[b, i + BW] = self.s_pred[b, i]

    @ti.func
    def track_solve(self, b, q):
        L = ti.static(self.lanes)
        for node in range(self.n // PERIOD):
            for d in ti.static(range(PERIOD)):
                i = node * PERIOD + d
                acc = ti.Vector.zero(self.real, L) + self.g_track[q, i]
                for k, off in ti.static(enumerate(self.m_off[d])):
                    acc += self.m_typed[i, k] * self.p_padded[b, i + BW + off]
                for k, off in ti.static(enumerate(self.c_off[d])):
                    acc += self.c_typed[q, i, k] * self.s_padded[b, i + BW + off]
                for k in ti.static(range(BW)):
                    acc -= self.lu[q, i, k] * self.z_padded[b, i + k]
                self.z_padded[b, i + BW] = acc
        for ii in range(self.n):
            i = self.n - 1 - ii
            acc = self.z_padded[b, i + BW]
            for k in ti.static(range(BW + 1, WIDTH)):
                acc -= self.lu[q, i, k] * self.z_padded[b, i + k]
            acc = acc * self.lu[q, i, BW]
            self.z_padded[b, i + BW] = acc
            self.z_star[b, i] = acc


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
    variants = {"floor": (FloorEngine, 2), "one thread": (FloorEngine, 1),
                "two phases": (TwoPhases, 2), "static offsets": (StaticOffsets, 2)}  # fmt: skip
    kw = dict(batch_size=batch, lanes=lanes, precision=precision, record=[])
    engs = {
        name: cls(model, window, threads=threads, profile_grid=profs[0].grid, **kw)
        for name, (cls, threads) in variants.items()
    }
    # A state of the run (not zeros) for the bit comparison: the engine's own steps.
    floor = engs["floor"]
    floor.run(list(range(batch)), profs)
    static = engs["static offsets"]
    for name in ("p_pred", "s_pred"):
        getattr(static, name).from_numpy(getattr(floor, name).to_numpy())
    static.pad_state()
    compile_s = {}
    for name, eng in engs.items():
        t0 = time.perf_counter()
        eng.floor_steps(5, 1, eng.n_blocks)
        ti.sync()
        compile_s[name] = time.perf_counter() - t0
    same_bits = bool(np.array_equal(floor.z_star.to_numpy(), static.z_star.to_numpy()))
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
        "static_offsets_same_bits": same_bits,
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
