"""Graded moving mesh against the finest uniform mesh, and the time step across speeds.

CRH3 on CRTS II, reference engine, 20 m lead-in + 30 m recorded, no irregularity and the
smooth deterministic profile of ``run.py``. Two studies, each case appended to its CSV
as it finishes (an interrupted run resumes):

- ``grading``: at 200 and 350 km/h, candidate graded meshes (fine zone, growth, coarse
  length) and the uniform default against the finest uniform mesh (``Ls/40``);
  also the 120 m domain, graded and uniform.
- ``timestep``: at 160-400 km/h, the default time step criterion and the old one
  (``dt_max`` alone) against a step eight times finer.

    python experiments/convergence/grading.py            # both; writes grading.md
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pandas as pd  # noqa: E402
from run import LS, METRICS, pad_harmonic, smooth_profile  # noqa: E402

import tmem  # noqa: E402

HERE = Path(__file__).resolve().parent
FINEST = ["track.mesh.element_length=0.015625"]
GRADED = "track.mesh.grading=graded"
#: Graded candidates: (fine zone m, growth, coarse length m).
CANDIDATES = list(itertools.product([1.0, 2.0, 3.0], [1.1, 1.2, 1.3], [LS / 2, LS]))
#: The default grading (conf/track/crts2.yaml): the cheapest candidate that passes.
CHOSEN = (2.0, 1.2, LS)
CHOSEN_NAME = "{:g} {:g} {:g}".format(*CHOSEN)
SPEEDS = [160.0, 200.0, 250.0, 300.0, 350.0, 400.0]
#: The five metrics of the acceptance criteria (pad_harmonic is reported besides).
FIVE = [m for m in METRICS if m != "pad_harmonic"]


def graded(zone, growth, coarse) -> list[str]:
    return [GRADED, f"track.mesh.fine_zone={zone}", f"track.mesh.growth={growth}",
            f"track.mesh.coarse_length={coarse}"]  # fmt: skip


def mesh_cases():
    """(name, speed, overrides) of the grading study."""
    for speed in (200.0, 350.0):
        yield "finest", speed, FINEST
        yield "uniform", speed, ["track.mesh.grading=uniform"]
        for zone, growth, coarse in CANDIDATES:
            yield f"graded {zone:g} {growth:g} {coarse:g}", speed, graded(zone, growth, coarse)
    for speed in (200.0,):
        yield "finest 120", speed, [*FINEST, "track.mesh.length=120"]
        yield "uniform 120", speed, ["track.mesh.grading=uniform", "track.mesh.length=120"]
        yield "graded 120", speed, [*graded(*CHOSEN), "track.mesh.length=120"]


def step_cases():
    for speed in SPEEDS:
        yield "default", speed, []
        yield "dt_max only", speed, ["solver.steps_per_pad=1"]
        yield "fine", speed, ["solver.dt_max=2.5e-5", "solver.steps_per_pad=456"]


def run_case(args):
    study, name, speed, irregular, overrides = args
    cfg = tmem.load_config(["engine=reference", "irregularity=none", "simulation.travel=30",
                            f"speed_kmh={speed}", *overrides])  # fmt: skip
    t0 = time.perf_counter()
    scenario = tmem.Scenario.from_config(cfg)
    res = tmem.simulate(scenario, irregularity=smooth_profile if irregular else None)
    row = {k: res.metrics[k] for k in FIVE}
    row.update(study=study, case=name, speed_kmh=speed, irregularity=irregular,
               pad_harmonic=pad_harmonic(res, speed), dofs=scenario.model.track.n_dof,
               steps=scenario.plan.n_steps, seconds=time.perf_counter() - t0)  # fmt: skip
    print(f"{study} {name:22s} {speed:5.0f} irr={irregular!s:5s} {row['seconds']:.0f} s",
          flush=True)  # fmt: skip
    return row


def relative(df: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Each case's change (%) of every metric from ``reference`` at its speed and profile."""
    out = []
    for (speed, irr), g in df.groupby(["speed_kmh", "irregularity"]):
        ref = g[g.case == reference]
        if ref.empty:
            continue
        ref = ref.iloc[0]
        for row in g.itertuples():
            rel = {m: 100 * (getattr(row, m) / ref[m] - 1) for m in METRICS}
            out.append({"case": row.case, "speed_kmh": speed, "irregularity": irr,
                        "dofs": row.dofs, "steps": row.steps, "seconds": row.seconds,
                        **rel})  # fmt: skip
    return pd.DataFrame(out)


def tolerances(rel: pd.DataFrame) -> dict:
    """Per (speed, profile) case, the tolerance the uniform default meets now: its worst
    error over the five metrics, but at least 0.1 % (SPEC); for the pad harmonic its own
    error, but at least 2 %."""
    out = {}
    for row in rel[rel.case == "uniform"].itertuples():
        worst = max(abs(getattr(row, m)) for m in FIVE)
        out[(row.speed_kmh, row.irregularity)] = {
            **{m: max(worst, 0.1) for m in FIVE},
            "pad_harmonic": max(abs(row.pad_harmonic), 2.0),
        }
    return out


def grading_table(df: pd.DataFrame) -> tuple[str, str]:
    """Markdown: every candidate's worst error per case, whether it passes, and the
    cheapest that does."""
    rel = relative(df[~df.case.str.endswith(" 120")], "finest")
    tol = tolerances(rel)
    cases = sorted(tol)
    head = " | ".join(f"{v:g} km/h {'smooth' if irr else 'none'}" for v, irr in cases)
    lines = [f"| mesh | DOFs | s | worst of the five metrics, pad harmonic: {head} | passes |",
             "|---|---|---|" + "---|" * len(cases) + "---|"]  # fmt: skip
    passing = []
    for case, g in sorted(rel.groupby("case"), key=lambda kv: kv[1].dofs.iloc[0]):
        if case == "finest":
            continue
        cells, ok = [], True
        for key in cases:
            row = g[(g.speed_kmh == key[0]) & (g.irregularity == key[1])].iloc[0]
            five = max(abs(row[m]) for m in FIVE)
            ok &= all(abs(row[m]) <= tol[key][m] + 1e-9 for m in METRICS)
            cells.append(f"{five:.3f} %, {abs(row.pad_harmonic):.2f} %")
        if ok and case != "uniform":
            passing.append(case)
        lines.append(f"| {case} | {g.dofs.iloc[0]} | {g.seconds.mean():.0f} | "
                     + " | ".join(cells) + f" | {'yes' if ok else 'no'} |")  # fmt: skip
    return "\n".join(lines), (passing[0] if passing else "none")


def domain_table(df: pd.DataFrame) -> str:
    """Markdown: the 60 m meshes and the 120 m ones against the finest 120 m mesh."""
    names = ["finest 120", "uniform 120", "graded 120", "uniform", f"graded {CHOSEN_NAME}"]
    g = df[(df.speed_kmh == 200.0) & df.case.isin(names)]
    rel = relative(g, "finest 120")
    lines = ["| mesh | profile | DOFs | " + " | ".join(METRICS) + " |",
             "|---|---|---|" + "---|" * len(METRICS)]  # fmt: skip
    for row in rel.sort_values(["irregularity", "dofs"]).itertuples():
        if row.case == "finest 120":
            continue
        cells = " | ".join(f"{getattr(row, m):+.3f} %" for m in METRICS)
        name = row.case if "120" in row.case else f"{row.case} (60 m)"
        lines.append(f"| {name} | {'smooth' if row.irregularity else 'none'} | {row.dofs} | "
                     f"{cells} |")  # fmt: skip
    return "\n".join(lines)


def step_table(df: pd.DataFrame) -> str:
    """Markdown: the time step criteria against a step eight times finer, per speed."""
    rel = relative(df, "fine")
    lines = ["| criterion | speed km/h | profile | steps | " + " | ".join(METRICS) + " |",
             "|---|---|---|---|" + "---|" * len(METRICS)]  # fmt: skip
    for row in rel.sort_values(["case", "irregularity", "speed_kmh"]).itertuples():
        if row.case == "fine":
            continue
        cells = " | ".join(f"{getattr(row, m):+.3f} %" for m in METRICS)
        profile = "smooth" if row.irregularity else "none"
        lines.append(f"| {row.case} | {row.speed_kmh:g} | {profile} | {row.steps} | {cells} |")
    return "\n".join(lines)


def report() -> str:
    parts = []
    if (HERE / "grading.csv").exists():
        df = pd.read_csv(HERE / "grading.csv")
        table, best = grading_table(df)
        parts += ["## Graded meshes against the finest uniform mesh", "", table, "",
                  f"Cheapest passing: **{best}**.", "", "## Domain length, 200 km/h", "",
                  domain_table(df), ""]  # fmt: skip
    if (HERE / "timestep.csv").exists():
        parts += ["## Time step across speeds", "", step_table(pd.read_csv(HERE / "timestep.csv")),
                  ""]  # fmt: skip
    text = "\n".join(parts)
    (HERE / "grading.md").write_text(text)
    return text


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--study", choices=["grading", "timestep", "both", "report"],
                        default="both")  # fmt: skip
    args = parser.parse_args()
    studies = {"grading": mesh_cases, "timestep": step_cases}
    wanted = {"both": list(studies), "report": []}.get(args.study, [args.study])
    for study in wanted:
        out = HERE / f"{study}.csv"
        have = set()
        if out.exists():
            have = {(r.case, float(r.speed_kmh), bool(r.irregularity))
                    for r in pd.read_csv(out).itertuples()}  # fmt: skip
        cases = [(study, name, speed, irr, ov) for name, speed, ov in studies[study]()
                 for irr in (False, True) if (name, speed, irr) not in have]  # fmt: skip
        with ProcessPoolExecutor(args.jobs) as pool:
            for fut in as_completed([pool.submit(run_case, c) for c in cases]):
                row = pd.DataFrame([fut.result()])
                row.to_csv(out, mode="a", header=not out.exists(), index=False)
    print(report())


if __name__ == "__main__":
    main()
