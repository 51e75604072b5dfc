"""Convergence of the reference engine in time step, element length and domain margin.

CRH3 on CRTS II at 200 km/h, 20 m lead-in + 30 m recorded, with no irregularity and with
a smooth deterministic profile (three sines, 2.3-31 m). Each parameter is refined alone
from the defaults in ``conf/``; every metric is compared with its finest setting.

    python experiments/convergence/run.py            # writes results.csv and table.md
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import tmem  # noqa: E402

HERE = Path(__file__).resolve().parent
LS = 0.625
METRICS = [
    "contact_force_max",
    "contact_force_min",
    "pad_harmonic",
    "rail_displacement_max",
    "slab_displacement_max",
    "base_displacement_max",
]
#: (parameter, override key, values from coarse to finest, SPEC tolerance)
STUDIES = [
    ("dt", "solver.dt_max", [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5], 5e-3),
    ("element", "track.mesh.element_length", [LS / 5, LS / 10, LS / 20, LS / 40], 1e-3),
    ("length", "track.mesh.length", [30.0, 40.0, 60.0, 80.0, 120.0], 1e-3),
]
WAVES = [(2.3, 0.2e-3, 0.3), (7.9, 1.0e-3, 1.1), (31.0, 2.0e-3, 2.0)]  # (m, m, rad)


def smooth_profile(x):
    """Deterministic irregularity (m): three sines of 2.3, 7.9 and 31 m wavelength."""
    x = np.asarray(x, dtype=float)
    return sum(a * np.sin(2 * np.pi * x / lam + ph) for lam, a, ph in WAVES)


def pad_harmonic(res, speed_kmh: float = 200.0) -> float:
    """Amplitude (N) of the first pad-passing harmonic of wheel 1's contact force."""
    f = res.contact_force[:, 0]
    phase = 2 * np.pi * speed_kmh / 3.6 * res.t / LS
    return float(2 * np.abs(np.mean((f - f.mean()) * np.exp(-1j * phase))))


def run_case(args):
    study, key, value, irregular = args
    # The uniform mesh and dt_max alone, as when this study chose them (grading.py
    # studies the graded mesh and the steps per pad period).
    cfg = tmem.load_config(["engine=reference", "irregularity=none", "simulation.travel=30",
                            "track.mesh.grading=uniform", "solver.steps_per_pad=1",
                            f"{key}={value}"])  # fmt: skip
    t0 = time.perf_counter()
    res = tmem.simulate(cfg, irregularity=smooth_profile if irregular else None)
    row = {k: res.metrics[k] for k in METRICS if k in res.metrics}
    row.update(
        study=study,
        key=key,
        value=value,
        irregularity=irregular,
        pad_harmonic=pad_harmonic(res),
        seconds=time.perf_counter() - t0,
        n_steps=int(round(50.0 / (200 / 3.6) / (res.t[1] - res.t[0]))),
    )
    print(f"{study:8s} {value:<10.4g} irr={irregular!s:5s} {row['seconds']:.0f} s", flush=True)
    return row


def table(df: pd.DataFrame) -> str:
    """Markdown table: each metric's change relative to the finest setting, per study."""
    lines = [
        "| study | value | irregularity | " + " | ".join(METRICS) + " | steps | s |",
        "|---" * (len(METRICS) + 5) + "|",
    ]
    for study, _, values, _ in STUDIES:
        for irregular in (False, True):
            g = df[(df.study == study) & (df.irregularity == irregular)]
            rows = [g[np.isclose(g.value, v)] for v in values]
            if any(r.empty for r in rows):
                continue
            finest = rows[-1].iloc[0]
            for r in rows:
                row = r.iloc[0]
                rel = [f"{(row[m] / finest[m] - 1) * 100:+.3f} %" for m in METRICS]
                lines.append(
                    f"| {study} | {row['value']:.5g} | {'smooth' if irregular else 'none'} | "
                    + " | ".join(rel)
                    + f" | {row['n_steps']} | {row['seconds']:.0f} |"
                )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    out = HERE / "results.csv"
    have = set()
    if out.exists():
        have = {
            (r.key, float(r.value), bool(r.irregularity)) for r in pd.read_csv(out).itertuples()
        }
    cases = [
        (study, key, value, irregular)
        for study, key, values, _ in STUDIES
        for irregular in (False, True)
        for value in values
        if (key, float(value), irregular) not in have
    ]
    # Each finished case is appended at once: an interrupted study resumes where it stopped.
    with ProcessPoolExecutor(args.jobs) as pool:
        for fut in as_completed([pool.submit(run_case, c) for c in cases]):
            pd.DataFrame([fut.result()]).to_csv(out, mode="a", header=not out.exists(), index=False)
    text = table(pd.read_csv(out))
    (HERE / "table.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
