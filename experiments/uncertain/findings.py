"""Uncertain track and train at speed (issue 39, item 6): what uncertain support and
suspension values change at 300 and 400 km/h.

The default study (CRH3 on CRTS II, Chinese mean spectrum with the thesis's fixed
amplitudes, 150 m after a 20 m lead-in) with its nominal values against the same with
uncertain inputs (SPEC 10): the subgrade modulus and the pad stiffness lognormal with CoV 0.3 about
their nominal values, the primary and the secondary suspension (spring and damper)
normal with CoV 0.1, all four together and each alone. Every point has the same seed, so realisation
``i`` has the same profile everywhere; the uncertain values come from components of
their own.

``--part means``: a plain study per speed and case. ``--part sobol``: which of the six
values, each with its law, and the irregularity (a factor: ``sensitivity.irregularity``)
carry the variance of the unloading rate and the subgrade stress at 200, 300 and 400
km/h: a Saltelli design per speed, each sample's realisations replicates of the design.
``--part speed``: the permissible speed at P(unloading rate > 0.6) = 1e-6 per 20 m
passage with all four inputs uncertain, by experiments/permissible_speed's method
(subset simulation, its script run in this process into ``runs/permissible``, its tables
into ``permissible/``), against that experiment's nominal track (both in ``speed.csv``,
``speed_crossings.csv`` and ``permissible_speed.png``). ``--part alone``: by
the same method, that probability at 400 km/h with each input alone uncertain, and
with none at the same N, and with the subgrade fixed 30 % off its median
(``alone.csv``). ``--part check``: the speed part's nominal and uncertain runs at 387.5
km/h again with another seed (``check.csv``).

    python experiments/uncertain/findings.py                  # --part means
    python experiments/uncertain/findings.py --part sobol     # the Sobol indices
    python experiments/uncertain/findings.py --part speed     # the permissible speed
    python experiments/uncertain/findings.py --part alone     # P at 400 km/h, each alone
    python experiments/uncertain/findings.py --part check     # 387.5 km/h, another seed
    python experiments/uncertain/findings.py --runs /tmp/f/runs --out /tmp/f \\
        n_realisations=8 simulation.travel=5                   # a look

The points run as a campaign in this process into ``runs/`` beside this file (not in
git; resumable: rerun the command), then ``means.csv`` (``sobol.csv``) is written here.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import tmem
from tmem.metrics import HEADLINE
from tmem.stats import wilson_interval
from tmem.studies.campaign import Campaign, Points, run
from tmem.studies.sobol import SAMPLE_KEY, design, indices, replicates

HERE = Path(__file__).resolve().parent
SPEEDS = (300, 400)  # km/h
CONFIDENCE = 0.95
LIMIT = 0.6  # the unloading rate's limit
#: Each uncertain input: its name and its law (nominal values of conf/track/crts2.yaml and
#: conf/vehicle/crh3.yaml as the median or the mean).
LAWS = {
    "track.subgrade.k": "lognormal={median:65e6,cov:0.3}",
    "track.pad.k": "lognormal={median:60e6,cov:0.3}",
    "vehicle.kp": "normal={mean:1.04e6,sd:1.04e5}",
    "vehicle.cp": "normal={mean:50e3,sd:5e3}",
    "vehicle.ks": "normal={mean:0.40e6,sd:0.40e5}",
    "vehicle.cs": "normal={mean:60e3,sd:6e3}",
}
#: The inputs: name -> their keys (a suspension its spring and its damper).
INPUTS = {
    "subgrade": ("track.subgrade.k",),
    "pad": ("track.pad.k",),
    "primary": ("vehicle.kp", "vehicle.cp"),
    "secondary": ("vehicle.ks", "vehicle.cs"),
}
#: The inputs of each point: nominal, all four, each alone.
CASES = {"nominal": (), "all": tuple(INPUTS)} | {name: (name,) for name in INPUTS}
#: The metrics tabulated.
METRICS = ("unloading_rate", "contact_force_max", "rail_displacement_max",
           "base_displacement_max", "subgrade_stress_max", "carbody_acc_max",
           "sperling_wz")  # fmt: skip
#: The Sobol part: speeds (km/h), the outputs, N base samples of R realisations (each
#: sample one 8-lane block, eight to an engine batch: docs/performance.md).
SOBOL_SPEEDS = (200, 300, 400)
SOBOL_OUTPUTS = ("unloading_rate", "subgrade_stress_max")
N_BASE, R = 64, 8
#: The speed part: the quality of the default study (experiments/permissible_speed's
#: name), subset simulation's passages a level (N p0 = 64 chains: each chain step one
#: engine batch of four full 16-lane blocks) and its levels at most.
QUALITY, SUBSET_N, SUBSET_LEVELS = "chinese_63.2_fixed", 640, 7
#: The alone part's speed (km/h): where the speed part's nominal and uncertain tracks
#: have their largest probabilities.
ALONE_SPEED = 400
#: And the subgrade fixed off its median (N/m^2: -30 % and +30 %), to see how P depends
#: on it.
SUBGRADE_FIXED = (45.5e6, 84.5e6)
#: The check part: the speed and the seed (the speed part's runs have seed 0).
CHECK_SPEED, CHECK_SEED = 387.5, 1


def overrides(case: str) -> tuple[str, ...]:
    """The ``+uncertain.`` overrides of a case."""
    return tuple(f"+uncertain.{key}.{LAWS[key]}" for n in CASES[case] for key in INPUTS[n])


def campaign(n: int) -> Campaign:
    """A plain study per speed and case, ``n`` realisations each."""
    points = {f"v{v}_{case}": (f"speed_kmh={v}", *overrides(case))
              for v in SPEEDS for case in CASES}  # fmt: skip
    return Campaign(points, (f"n_realisations={n}", "record=[]", "frames=0"), reports=False)


def sobol_common() -> tuple[str, ...]:
    """The overrides of every Sobol sample: the four inputs with their laws as the factors
    (the study's six track ranges set to null first: Hydra merges a law into a range no
    other way), the irregularity a factor."""
    keys = [f"track.{s}.{v}" for s in ("pad", "mortar", "subgrade") for v in ("k", "c")]
    law = {key: spec.split("=", 1) for key, spec in LAWS.items()}
    track = ",".join(f"{k}:{{{law[k][0]}:{law[k][1]}}}" for k in law if k.startswith("track"))
    vehicle = ",".join(f"{k}:{{{law[k][0]}:{law[k][1]}}}" for k in law if k.startswith("veh"))
    return ("+study=sobol", f"sensitivity.parameters={{{','.join(f'{k}:null' for k in keys)}}}",
            f"sensitivity.parameters={{{track}}}", f"+sensitivity.parameters={{{vehicle}}}",
            "sensitivity.irregularity=true", f"sensitivity.outputs=[{','.join(SOBOL_OUTPUTS)}]",
            f"sensitivity.n_base={N_BASE}", f"n_realisations={R}", f"solver.lanes={R}")  # fmt: skip


def sobol_campaign(extra=()) -> Campaign:
    """Every sample of the design at each speed (``v{speed}_s{j}``)."""
    n = design(tmem.load_config([*sobol_common(), *extra])).n_samples
    points = {f"v{v}_s{j}": (f"speed_kmh={v}", f"{SAMPLE_KEY}={j}")
              for v in SOBOL_SPEEDS for j in range(n)}  # fmt: skip
    return Campaign(points, sobol_common(), reports=False)


def sobol_indices(points: Points, extra=()) -> pd.DataFrame:
    """Per speed, output and factor: S1 and ST with their intervals, pooled over the
    replicates (:func:`tmem.studies.sobol.indices`)."""
    cfg = tmem.load_config([*sobol_common(), *extra])
    d, st = design(cfg), cfg.statistics
    out = []
    for v in SOBOL_SPEEDS:
        rows = {j: points.results[f"v{v}_s{j}"].summary.rows() for j in range(d.n_samples)}
        idx = indices(replicates(rows, d), d, st.confidence, st.bootstrap)
        out.append(idx.assign(speed_kmh=v))
    return pd.concat(out, ignore_index=True)


@functools.cache
def permissible_study():
    """experiments/permissible_speed/run.py as a module (its method and its answers)."""
    path = HERE.parent / "permissible_speed" / "run.py"
    spec = importlib.util.spec_from_file_location("permissible_speed_run", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def permissible_speed(runs: Path, out: Path, extra=()) -> None:
    """experiments/permissible_speed's study of QUALITY with every input uncertain."""
    permissible_study().main(["--method", "subset", f"--n={SUBSET_N}",
                              f"--levels={SUBSET_LEVELS}", f"--qualities={QUALITY}",
                              f"--runs={runs / 'permissible'}", f"--out={out / 'permissible'}",
                              *overrides("all"), *extra])  # fmt: skip


def speed_comparison(out: Path) -> pd.DataFrame:
    """QUALITY's probabilities on the nominal track (experiments/permissible_speed's
    ``probability.csv``) beside those with every input uncertain (``permissible/``):
    ``speed.csv``, the crossings of both (``speed_crossings.csv``, by that experiment's
    interpolation) and ``permissible_speed.png``, both curves."""
    study = permissible_study()
    nominal = pd.read_csv(HERE.parent / "permissible_speed" / "probability.csv")
    uncertain = pd.read_csv(out / "permissible" / "probability.csv")
    table = pd.concat([nominal[nominal["quality"] == QUALITY].assign(quality="nominal"),
                       uncertain.assign(quality="uncertain")], ignore_index=True)  # fmt: skip
    table = table.sort_values(["quality", "speed_kmh"], ignore_index=True)
    cross = study.crossings(table)
    table.to_csv(out / "speed.csv", index=False)
    cross.to_csv(out / "speed_crossings.csv", index=False)
    study.figure(table, out / "permissible_speed.png")
    print("\n| track | P > 1e-4 per passage from | P > 1e-6 per passage from "
          "| P > 1e-4 per km from |\n|---|---|---|---|")  # fmt: skip
    for case, g in cross.groupby("quality", sort=False):
        speeds = table.loc[table["quality"] == case, "speed_kmh"]
        print(f"| {case} | " + " | ".join(study.describe(r, speeds) for r in g.itertuples()) + " |")
    return table


def subset_overrides(speed: float, extra=()) -> list[str]:
    """The speed part's rare-event overrides of one run of QUALITY at ``speed`` (km/h)."""
    method = argparse.Namespace(method="subset", n=SUBSET_N, levels=SUBSET_LEVELS, limit=LIMIT)
    return permissible_study().overrides(QUALITY, speed, method, list(extra))


def alone_campaign(extra=()) -> Campaign:
    """At ALONE_SPEED, the nominal track, each input alone uncertain and the subgrade
    fixed at each of SUBGRADE_FIXED, by the speed part's method (a point each, the same
    N and seed)."""
    points = {name: overrides(name) for name in ("nominal", *INPUTS)}
    points |= {f"subgrade_{k / 1e6:g}": (f"track.subgrade.k={k:g}",) for k in SUBGRADE_FIXED}
    return Campaign(points, tuple(subset_overrides(ALONE_SPEED, extra)))


def check_campaign(extra=()) -> Campaign:
    """The speed part's two tracks again at CHECK_SPEED with another seed (CHECK_SEED),
    by the same method: independent of the speed part's runs, which share one seed."""
    points = {name: overrides(name) for name in ("nominal", "all")}
    return Campaign(points, (*subset_overrides(CHECK_SPEED, extra), f"seed={CHECK_SEED}"))


def answers(points: Points, speed: float) -> pd.DataFrame:
    """Each point's rare-event answer (:func:`experiments.permissible_speed.run.answer`)
    with its seconds, a row per point."""
    seconds = points.table.set_index("point")["seconds"]
    answer = permissible_study().answer
    rows = [{"case": name, "speed_kmh": speed, **answer(result), "seconds": seconds[name]}
            for name, result in points.results.items()]  # fmt: skip
    return pd.DataFrame(rows)


def interval(x: np.ndarray) -> tuple[float, float, float]:
    """Mean of ``x`` and its Student-t interval at CONFIDENCE."""
    m, se = x.mean(), x.std(ddof=1) / np.sqrt(len(x))
    h = stats.t.ppf(0.5 + CONFIDENCE / 2, len(x) - 1) * se
    return m, m - h, m + h


def variance_interval(x: np.ndarray) -> tuple[float, float, float]:
    """Variance of ``x`` and its chi-square interval at CONFIDENCE (normal ``x``; the
    ratio of two cases' variances reads against it)."""
    n, s2 = len(x), x.var(ddof=1)
    a = (1 - CONFIDENCE) / 2
    return s2, (n - 1) * s2 / stats.chi2.ppf(1 - a, n - 1), (n - 1) * s2 / stats.chi2.ppf(a, n - 1)


def ratio_interval(ratio: float, n: int, m: int) -> tuple[float, float]:
    """Interval at CONFIDENCE of a ratio of two variances of ``n`` and ``m`` passages (the
    F test's, for independent normal samples: the cases share their profiles, which
    correlates them positively, so the interval is wider than theirs)."""
    a = (1 - CONFIDENCE) / 2
    return ratio / stats.f.ppf(1 - a, n - 1, m - 1), ratio / stats.f.ppf(a, n - 1, m - 1)


def means(points: Points) -> pd.DataFrame:
    """Per speed, case and metric: the mean, its interval, the standard deviation, the
    mean shift from the nominal case (same speed), paired by realisation, and the
    variance against the nominal case's, each with its interval; for the
    unloading rate also the fraction of passages above LIMIT with its Wilson interval."""
    out = []
    for name, summary in points.results.items():
        speed, case = name[1:].split("_", 1)
        rows = summary.rows().set_index("realisation").sort_index()
        nominal = points.results[f"v{speed}_nominal"].rows().set_index("realisation")
        nominal = nominal.loc[rows.index]  # realisation i: the same profile in every case
        for m in METRICS:
            x = rows[m].to_numpy(dtype=float)
            mu, lo, hi = interval(x)
            shift, shift_lo, shift_hi = interval(x - nominal[m].to_numpy(dtype=float))
            var, var_lo, var_hi = variance_interval(x)
            scale, unit = HEADLINE.get(m, (1.0, "-"))
            ratio = var / nominal[m].var(ddof=1)
            ratio_lo, ratio_hi = ratio_interval(ratio, len(x), len(nominal))
            row = {"speed_kmh": int(speed), "case": case, "metric": m, "unit": unit,
                   "n": len(x), "mean": mu * scale, "mean_low": lo * scale,
                   "mean_high": hi * scale, "sd": np.sqrt(var) * scale,
                   "sd_low": np.sqrt(var_lo) * scale, "sd_high": np.sqrt(var_hi) * scale,
                   "shift": shift * scale, "shift_low": shift_lo * scale,
                   "shift_high": shift_hi * scale, "variance_ratio": ratio,
                   "ratio_low": ratio_lo, "ratio_high": ratio_hi}  # fmt: skip
            if m == "unloading_rate":
                k = int(np.count_nonzero(x > LIMIT))
                row["above_limit"] = k / len(x)
                row["above_low"], row["above_high"] = wilson_interval(k, len(x), CONFIDENCE)
            out.append(row)  # fmt: skip
    return pd.DataFrame(out)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--n", type=int, default=256, help="realisations per point")
    parser.add_argument(
        "--part", choices=("means", "sobol", "speed", "alone", "check"), default="means"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args, extra = parser.parse_known_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.part == "speed":
        permissible_speed(args.runs, args.out, [*extra, *(["--quiet"] * args.quiet)])
        speed_comparison(args.out)
    else:
        if args.part == "sobol":
            points = run(sobol_campaign(extra), args.runs, extra, progress=not args.quiet)
            t = sobol_indices(points, extra)
        elif args.part in ("alone", "check"):  # rare-event points, each in runs/PART/
            campaign, speed = {"alone": (alone_campaign, ALONE_SPEED),
                               "check": (check_campaign, CHECK_SPEED)}[args.part]  # fmt: skip
            points = run(campaign(extra), args.runs / args.part, progress=not args.quiet)
            t = answers(points, speed)
        else:
            t = means(run(campaign(args.n), args.runs, extra, progress=not args.quiet))
        t.to_csv(args.out / f"{args.part}.csv", index=False)
        print(t.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
