"""The ranking at speed: Sobol indices of the six track parameters and the speed together,
their interactions, and the one-at-a-time changes at 350 km/h beside those at 200 km/h.

1. ``sobol``: the Sobol study (``+study=sobol``; its samples the points of a campaign run
   in this process, :mod:`tmem.studies.campaign`) with the speed (160-400 km/h) as a seventh
   parameter and four outputs (the rail displacement, the maximum contact force, the
   unloading rate and the subgrade stress). Besides SALib's S1 and ST, the interaction
   ``ST - S1`` of each parameter gets its own interval, from the same bootstrap over the
   base samples (resampled jointly, so the two indices' errors, which are correlated,
   cancel in the difference).
2. ``oat``: each parameter at the two ends of its range, the others at their defaults, at
   200 and 350 km/h, with common random numbers: the paired change over the range as a
   share of the default point's mean, and the one-at-a-time index ``d_i^2 / sum_j d_j^2``,
   which equals S1 for an additive model linear in each parameter (the variance of a
   uniform parameter's linear effect is ``d^2 / 12``).

Every run goes into ``runs/`` beside this file (not in git; resumable: rerun the command
and every finished sample and batch is kept). Then it writes here ``sobol.csv``,
``oat.csv``, ``sobol.png`` and ``oat.png``, and, for the whole design, the Sobol study's
``report.md``, its tables and figures into ``sobol/``.

    python experiments/sensitivity_speed/run.py                  # the study, resumable
    python experiments/sensitivity_speed/run.py --analyse        # tables of finished runs
    python experiments/sensitivity_speed/run.py --n-base 2 --r 2 --oat-n 4 \\
        --runs /tmp/ss/runs --out /tmp/ss simulation.travel=2     # a look
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402
from scipy.stats import norm  # noqa: E402

import tmem  # noqa: E402
from tmem.grid import grid_point  # noqa: E402
from tmem.scenario import Outputs, Scenario, Statistics  # noqa: E402
from tmem.stats import summary  # noqa: E402
from tmem.studies.campaign import Campaign, run  # noqa: E402
from tmem.studies.sobol import (  # noqa: E402
    SAMPLE_KEY,
    design,
    stored_design,
    write_sensitivity,
)
from tmem.studies.sobol import indices as sobol_indices  # noqa: E402
from tmem.studies.sobol import outputs as sobol_outputs  # noqa: E402
from tmem.study import run_study  # noqa: E402

HERE = Path(__file__).resolve().parent
#: The thesis's symbol of each parameter.
SYMBOLS = {"track.pad.k": "k1", "track.pad.c": "c1", "track.mortar.k": "k2",
           "track.mortar.c": "c2", "track.subgrade.k": "k3", "track.subgrade.c": "c3",
           "speed_kmh": "V"}  # fmt: skip
#: The speed's range (km/h), added to the Sobol study's own parameters.
SPEED_RANGE = (160.0, 400.0)


def sobol_parameters() -> dict:
    """config key -> (thesis symbol, (low, high) in SI): the chapter 7 ranges, as
    conf/study/sobol.yaml states them, and the speed."""
    ranges = OmegaConf.to_container(tmem.load_config(["+study=sobol"]).sensitivity.parameters)
    out = {k: (SYMBOLS[k], tuple(v)) for k, v in ranges.items() if v is not None}
    return {**out, "speed_kmh": (SYMBOLS["speed_kmh"], SPEED_RANGE)}


PARAMETERS = sobol_parameters()
OUTPUTS = ("rail_displacement_max", "contact_force_max", "unloading_rate", "subgrade_stress_max")
OAT_SPEEDS = (200, 350)  # km/h


def chosen(args) -> dict:
    """The parameters of ``--params`` (thesis symbols), all by default."""
    symbols = args.params.split(",") if args.params else [s for s, _ in PARAMETERS.values()]
    out = {k: v for k, v in PARAMETERS.items() if v[0] in symbols}
    if len(out) < len(symbols):
        sys.exit(f"--params: each must be one of {', '.join(s for s, _ in PARAMETERS.values())}")
    return out


def sobol_campaign(args, extra: list[str]) -> Campaign:
    """The Sobol design's samples as a campaign's points, each named by its index as
    ``python -m tmem.sensitivity`` names its jobs: the six track parameters and their
    ranges are conf/study/sobol.yaml's, the speed is added to them, and a parameter left
    out of ``--params`` is set to null."""
    lo, hi = PARAMETERS["speed_kmh"][1]
    # the speed is not a key of the study's parameters: left out, it is simply not added
    nulls = ",".join(f"{k}:null" for k in PARAMETERS if k not in chosen(args) and k != "speed_kmh")
    speed = (
        [f"+sensitivity.parameters.speed_kmh=[{lo},{hi}]"] if "speed_kmh" in chosen(args) else []
    )
    drop = [f"sensitivity.parameters={{{nulls}}}"] if nulls else []
    common = ["+study=sobol", *speed, *drop,
              f"sensitivity.outputs=[{','.join(OUTPUTS)}]", f"sensitivity.n_base={args.n_base}",
              f"n_realisations={args.r}", f"solver.batch_size={args.r}",
              f"solver.lanes={max(args.r // 2, 1)}"]  # two blocks: one per core  # fmt: skip
    n = design(tmem.load_config([*common, *extra])).n_samples
    return Campaign({str(k): (f"{SAMPLE_KEY}={k}",) for k in range(n)}, tuple(common))


def oat_points(parameters: dict) -> dict[str, list[str]]:
    """Name -> overrides of each one-at-a-time point at each speed: the default and each
    track parameter of ``parameters`` at the two ends of its range."""
    points = {}
    for speed in OAT_SPEEDS:
        points[f"default_{speed}"] = [f"speed_kmh={speed}"]
        for key, (symbol, bounds) in parameters.items():
            for end, value in zip(("low", "high"), bounds):
                if key != "speed_kmh":
                    points[f"{symbol}_{end}_{speed}"] = [f"speed_kmh={speed}", f"{key}={value!r}"]
    return points


def run_oat(args, extra: list[str]) -> None:
    """Every one-at-a-time point, in this process (the engine is built once), each a run
    directory like ``python -m tmem.experiment``'s, resumable batch by batch."""
    common = [f"n_realisations={args.oat_n}", "record=[]", "frames=0", *extra]
    for name, over in oat_points(chosen(args)).items():
        print(f"== oat {name}", flush=True)
        cfg = tmem.load_config([*over, *common])
        # The analysis reads the rows: no report or recording per point.
        point = grid_point(over, cfg)
        run_study(Scenario.from_config(cfg), args.runs / "oat" / name, point, report=False)


# -- Sobol: the interactions ------------------------------------------------------------
def saltelli_indices(y: np.ndarray, d: int, rows=None) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total indices of ``y`` (a Saltelli design's outputs in design order,
    ``N (d + 2)``) as SALib computes them (Saltelli 2010 and Jansen, on ``y`` standardised),
    over the base samples ``rows`` (all by default; a bootstrap resample)."""
    y = (y - y.mean()) / y.std()
    blocks = y.reshape(-1, d + 2)
    if rows is not None:
        blocks = blocks[rows]
    a, ab, b = blocks[:, :1], blocks[:, 1:-1], blocks[:, -1:]
    var = np.var(np.r_[a, b], axis=0)
    return np.mean(b * (ab - a), axis=0) / var, 0.5 * np.mean((a - ab) ** 2, axis=0) / var


def interactions(samples: pd.DataFrame, keys: list[str], statistics: Statistics, seed: int):
    """Per output and parameter: ``ST - S1`` and its interval (normal, from the bootstrap
    over base samples, as SALib's own intervals; ``statistics``: the samples' confidence and
    resamples), and S1, ST recomputed."""
    d, z = len(keys), norm.ppf(0.5 + statistics.confidence / 2)
    rows = []
    for name in OUTPUTS:
        y = samples.sort_values("sample")[name].to_numpy(dtype=float)
        s1, st = saltelli_indices(y, d)
        n = len(y) // (d + 2)
        draws = np.random.default_rng(seed).integers(n, size=(statistics.bootstrap, n))
        diff = np.array([np.subtract(*saltelli_indices(y, d, r)[::-1]) for r in draws])
        half = z * diff.std(axis=0, ddof=1)
        for k, key in enumerate(keys):
            rows.append({"output": name, "parameter": key, "symbol": PARAMETERS[key][0],
                         "S1_check": s1[k], "ST_check": st[k], "interaction": st[k] - s1[k],
                         "interaction_low": st[k] - s1[k] - half[k],
                         "interaction_high": st[k] - s1[k] + half[k]})  # fmt: skip
    return pd.DataFrame(rows)


def finished_prefix(samples: pd.DataFrame, d, confidence: float):
    """``(design, per_sample)`` of the longest finished prefix of the design's samples
    (``samples``: the campaign's table, a row per finished sample). The Saltelli design
    of ``N'`` base samples is the first ``N' (D + 2)`` samples of that of ``N`` (SALib's
    scrambled sequence, drawn in order), so a study stopped part way is analysed at the
    largest power of two ``N'`` whose samples have all finished."""
    done = set(samples[SAMPLE_KEY].astype(int))
    n = d.n_base
    while n >= 2 and not set(range(n * (len(d.keys) + 2))) <= done:
        n //= 2
    if n < 2:
        sys.exit("fewer than N = 2 base samples finished; run the study first")
    d = replace(d, n_base=n)
    prefix = samples[samples[SAMPLE_KEY].astype(int) < d.n_samples]
    return d, sobol_outputs(prefix, d, confidence)


def sobol_table(runs: Path, out: Path) -> pd.DataFrame:
    """SALib's indices of the finished design (the campaign's table of its samples), and
    the interactions with intervals; for the whole design, the study's own report."""
    sobol = runs / "sobol"
    full = stored_design(sobol / "0")
    st = Outputs.stored(sobol / "0").statistics
    samples = pd.read_csv(sobol / "campaign.csv")
    d, per_sample = finished_prefix(samples, full, st.confidence)
    idx = sobol_indices(per_sample, d, st.confidence, st.bootstrap)
    keys = list(d.keys)
    table = idx.merge(interactions(per_sample, keys, st, seed=1),
                      on=["output", "parameter"])  # fmt: skip
    # The recomputed indices are SALib's: the interactions are of the same estimates.
    assert np.allclose(table["S1"], table["S1_check"], atol=1e-9, rtol=0)
    assert np.allclose(table["ST"], table["ST_check"], atol=1e-9, rtol=0)
    table = table.drop(columns=["S1_check", "ST_check"]).assign(n_base=d.n_base)
    if d.n_base == full.n_base:  # the whole design: the study's own report
        (out / "sobol").mkdir(parents=True, exist_ok=True)
        write_sensitivity(out / "sobol", samples, d, st)
    return table


# -- one at a time ----------------------------------------------------------------------
def oat_table(runs: Path) -> pd.DataFrame:
    """Per speed, output and parameter: the paired change from the low to the high end of
    the range over the default point's mean, its t-interval (at the confidence the
    default point's stored config states), and the one-at-a-time index."""

    def rows(name: str) -> pd.DataFrame:
        return pd.read_parquet(runs / "oat" / name / "realisations.parquet").set_index(
            "realisation"
        )

    confidence = Outputs.stored(runs / "oat" / f"default_{OAT_SPEEDS[0]}").statistics.confidence
    out = []
    for key, (symbol, _) in PARAMETERS.items():
        if key == "speed_kmh" or not (runs / "oat" / f"{symbol}_low_{OAT_SPEEDS[0]}").exists():
            continue
        for speed in OAT_SPEEDS:
            low, high = rows(f"{symbol}_low_{speed}"), rows(f"{symbol}_high_{speed}")
            mid = rows(f"default_{speed}")
            both = low.index.intersection(high.index)
            for name in OUTPUTS:
                d = (high.loc[both, name] - low.loc[both, name]).to_numpy() / mid[name].mean()
                s = summary(d, confidence)
                out.append({"speed_kmh": speed, "output": name, "symbol": symbol,
                            "parameter": key, "n": len(both), "change": s["mean"],
                            "change_low": s["ci_low"], "change_high": s["ci_high"],
                            "default_mean": mid[name].mean()})  # fmt: skip
    table = pd.DataFrame(out)
    sq = table["change"] ** 2
    table["oat_index"] = sq / sq.groupby([table["speed_kmh"], table["output"]]).transform("sum")
    return table


# -- figures and the report ---------------------------------------------------------------
def bar_panels(path: Path, symbols: list[str], series, xlabel: str) -> None:
    """One panel per output: horizontal bars per parameter symbol with interval whiskers.
    ``series``: ``(label, colour, rows_of(output))``, rows indexed by symbol with
    columns ``value``, ``low``, ``high``."""
    fig, axes = plt.subplots(1, len(OUTPUTS), figsize=(14, 3.8), sharey=True,
                             layout="constrained")  # fmt: skip
    y, width = np.arange(len(symbols)), 0.8 / len(series)
    for ax, name in zip(axes, OUTPUTS):
        for k, (label, colour, rows_of) in enumerate(series):
            r = rows_of(name).reindex(symbols)
            err = [r["value"] - r["low"], r["high"] - r["value"]]
            shift = (k - (len(series) - 1) / 2) * width
            ax.barh(y + shift, r["value"], width, xerr=err, color=colour, capsize=2, label=label)
        ax.set_yticks(y, symbols)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(xlabel)
        ax.axvline(0, color="k", lw=0.5)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figures(sobol: pd.DataFrame, oat: pd.DataFrame, out: Path) -> None:
    def index(s: str):
        cols = {s: "value", f"{s}_low": "low", f"{s}_high": "high"}
        return lambda name: sobol[sobol["output"] == name].set_index("symbol").rename(columns=cols)

    def change(speed: int):
        def rows(name: str) -> pd.DataFrame:
            r = oat[(oat["output"] == name) & (oat["speed_kmh"] == speed)].set_index("symbol")
            return 100 * r[["change", "change_low", "change_high"]].set_axis(
                ["value", "low", "high"], axis=1
            )

        return rows

    symbols = [s for s, _ in PARAMETERS.values() if s in set(sobol["symbol"])]
    series = [("S1", "tab:blue", index("S1")), ("ST", "tab:orange", index("ST")),
              ("ST - S1", "tab:red", index("interaction"))]  # fmt: skip
    bar_panels(out / "sobol.png", symbols, series, "Sobol index")
    symbols = [s for s, _ in PARAMETERS.values() if s in set(oat["symbol"])]
    series = [(f"{v} km/h", c, change(v)) for v, c in zip(OAT_SPEEDS, ("tab:blue", "tab:red"))]
    bar_panels(out / "oat.png", symbols, series, "change over the range (% of default)")


def analyse(runs: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    sobol, oat = sobol_table(runs, out), oat_table(runs)
    sobol.to_csv(out / "sobol.csv", index=False)
    oat.to_csv(out / "oat.csv", index=False)
    figures(sobol, oat, out)
    for name in OUTPUTS:
        print(f"\n## {name}\n\n| parameter | S1 | ST | ST - S1 | change at {OAT_SPEEDS[0]} "
              f"| change at {OAT_SPEEDS[1]} | OAT index {OAT_SPEEDS[0]} / {OAT_SPEEDS[1]} |"
              "\n|---|---|---|---|---|---|---|")  # fmt: skip
        rows = sobol[sobol["output"] == name].sort_values("ST", ascending=False)
        for r in rows.itertuples():
            cells = [f"{r.symbol}"]
            for s in ("S1", "ST", "interaction"):
                v, a, b = getattr(r, s), getattr(r, f"{s}_low"), getattr(r, f"{s}_high")
                cells.append(f"{v:.3f} [{a:.3f}, {b:.3f}]")
            o = oat[(oat["output"] == name) & (oat["symbol"] == r.symbol)].set_index("speed_kmh")
            for speed in OAT_SPEEDS:
                if speed in o.index:
                    c = o.loc[speed]
                    cells.append(f"{100 * c.change:+.1f} % [{100 * c.change_low:+.1f}, "
                                 f"{100 * c.change_high:+.1f}]")  # fmt: skip
                else:
                    cells.append("-")
            idx = [f"{o.loc[v, 'oat_index']:.3f}" for v in OAT_SPEEDS if v in o.index]
            cells.append(" / ".join(idx) or "-")
            print("| " + " | ".join(cells) + " |")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the tables go")
    parser.add_argument("--n-base", type=int, default=64, help="sensitivity.n_base")
    parser.add_argument("--r", type=int, default=8, help="realisations per Sobol sample")
    parser.add_argument("--oat-n", type=int, default=64, help="realisations per OAT point")
    parser.add_argument("--only", choices=("sobol", "oat"), help="run one part only")
    parser.add_argument("--params", default="", help="symbols of a subset, e.g. k1,V")
    parser.add_argument("--analyse", action="store_true", help="only write the tables")
    args, extra = parser.parse_known_args(argv)
    if not args.analyse:
        if args.only != "oat":
            run(sobol_campaign(args, extra), args.runs / "sobol", extra)
        if args.only != "sobol":
            run_oat(args, extra)
    analyse(args.runs, args.out)


if __name__ == "__main__":
    main(sys.argv[1:])
