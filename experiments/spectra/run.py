"""Spectra: the chapter-7 default point under every spectrum the platform has, both
amplitude models, and the FRA class a Chinese percentile corresponds to.

Each spectrum with fixed (the thesis's) and Gaussian (SPEC 6) amplitudes is a point of
the campaign ``campaign.yaml``: a study of the default scenario (CRH3 on CRTS II at
200 km/h, 150 m after a 20 m lead-in), run in this process (the engine is reused) into
its own directory under ``runs/`` beside this file (not in git; resumable point by point
and batch by batch: rerun the command). Then it
writes here ``spectra.csv`` (mean and 95 % interval of each metric per spectrum and
amplitude model), ``equivalent_class.csv`` (per Chinese percentile, the FRA class of the
same mean rail displacement or unloading rate, interpolated between classes 4, 5 and 6,
with the interval that the two means' intervals give) and ``spectra.png``.

    python experiments/spectra/run.py                  # 1,000 realisations per spectrum
    python experiments/spectra/run.py --analyse        # the tables of finished points
    python experiments/spectra/run.py --runs /tmp/sp/runs --out /tmp/sp \\
        n_realisations=4 simulation.travel=2           # a look
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem.irregularity.spectra import FRA_A  # noqa: E402
from tmem.metrics import HEADLINE  # noqa: E402
from tmem.studies import campaign  # noqa: E402

HERE = Path(__file__).resolve().parent
PERCENTILES = (10, 25, 50, 63.2, 75, 90)  # of the Chinese spectrum, %
FRA_CLASSES = (4, 5, 6)
#: The points: ``SPECTRUM_AMPLITUDES`` for each spectrum and amplitude model, and the
#: smooth rail.
CAMPAIGN = campaign.Campaign.load(HERE / "campaign.yaml")
AMPLITUDES = ("fixed", "gaussian")
SMOOTH = "smooth"  # the run of a smooth rail: what a track without irregularity gives
#: The spectra, in the campaign's order.
SPECTRA = list(dict.fromkeys(p.rsplit("_", 1)[0] for p in CAMPAIGN.points if p != SMOOTH))
#: Vertical roughness coefficients A_v of FRA classes 4-6 (cm^2 rad/m): the amplitudes
#: scale as sqrt(A_v), the spectrum's shape is the same for every class.
FRA_A_V = dict(zip(FRA_CLASSES, FRA_A["vertical"][3:]))
#: The table's metrics; the equivalence goes by the first two.
METRICS = ("rail_displacement_max", "unloading_rate", "contact_force_max",
           "wheel_load_reduction_rate", "carbody_acc_max", "subgrade_stress_max")  # fmt: skip


def display(metric: str) -> tuple[float, str]:
    """Display scale and label of a metric (the reduction rate is a ratio)."""
    scale, unit = HEADLINE.get(metric, (1.0, "-"))
    return scale, metric if unit == "-" else f"{metric} ({unit})"


def chosen(spectra) -> campaign.Campaign:
    """The campaign of some spectra (both amplitude models each) and the smooth rail."""
    return CAMPAIGN.only([*(f"{s}_{a}" for a in AMPLITUDES for s in spectra), SMOOTH])


def table(points: campaign.Points) -> pd.DataFrame:
    """One row per spectrum, amplitude model and metric: n, mean, interval."""
    rows = []
    for name, summary in points.results.items():
        if name == SMOOTH:
            continue
        s, a = name.rsplit("_", 1)
        t = summary.table.set_index("metric")
        for m in METRICS:
            r = t.loc[m]
            rows.append({"spectrum": s, "amplitudes": a, "metric": m, "n": int(r["n"]),
                         "mean": r["mean"], "ci_low": r["ci_low"],
                         "ci_high": r["ci_high"]})  # fmt: skip
    return pd.DataFrame(rows)


def equivalent_class(value: float, classes, values) -> float:
    """The FRA class (a real number) whose mean is ``value``, by linear interpolation
    between the classes' means (falling with the class); ``< 4`` or ``> 6`` outside
    them is returned as the nearest end -/+ inf."""
    classes, values = np.asarray(classes, float), np.asarray(values, float)
    if np.any(np.diff(values) >= 0):
        return np.nan  # the classes' means do not fall with the class
    if value >= values[0]:
        return -np.inf if value > values[0] else classes[0]
    if value <= values[-1]:
        return np.inf if value < values[-1] else classes[-1]
    return float(np.interp(-value, -values, classes))


def smooth_values(points: campaign.Points) -> dict:
    """metric -> its value on a smooth rail (NaN where that point has not finished)."""
    if SMOOTH not in points.results:
        return {m: np.nan for m in METRICS}
    return points.results[SMOOTH].table.set_index("metric")["mean"].to_dict()


def equivalents(t: pd.DataFrame, smooth: dict) -> pd.DataFrame:
    """Per Chinese percentile, amplitude model and metric: the equivalent FRA class and
    its interval (the percentile's interval against the classes' means, and the classes'
    intervals against its mean); and ``factor``, the amplitude of FRA class 6 scaled by
    which the response would be the percentile's, if it grows linearly with the
    amplitude from the smooth rail's value (``(m - m_smooth) / (m_6 - m_smooth)``, its
    interval from the percentile's and class 6's). ``check_class_5`` is that factor for class 5,
    whose exact amplitude ratio is ``sqrt(A_5 / A_6)`` (``exact_class_5``)."""
    rows = []
    for (a, m), g in t.groupby(["amplitudes", "metric"]):
        if m not in METRICS[:2]:
            continue
        g = g.set_index("spectrum")
        fra = g.loc[[f"fra_{c}" for c in FRA_CLASSES if f"fra_{c}" in g.index]]
        if len(fra) < 2:
            continue
        classes = [int(s.split("_")[1]) for s in fra.index]
        base, six = smooth.get(m, np.nan), fra.iloc[-1]

        def factor(value, top="mean", base=base, six=six):
            return (value - base) / (six[top] - base)

        check = factor(g.loc["fra_5", "mean"]) if "fra_5" in g.index else np.nan
        for p in PERCENTILES:
            if f"chinese_{p:g}" not in g.index:
                continue
            c = g.loc[f"chinese_{p:g}"]
            ends = [equivalent_class(c["ci_high"], classes, fra["mean"]),
                    equivalent_class(c["ci_low"], classes, fra["mean"]),
                    equivalent_class(c["mean"], classes, fra["ci_low"]),
                    equivalent_class(c["mean"], classes, fra["ci_high"])]  # fmt: skip
            rows.append({"amplitudes": a, "metric": m, "percentile": p,
                         "fra_class": equivalent_class(c["mean"], classes, fra["mean"]),
                         "low": min(ends), "high": max(ends), "factor": factor(c["mean"]),
                         "factor_low": factor(c["ci_low"], "ci_high"),
                         "factor_high": factor(c["ci_high"], "ci_low"),
                         "check_class_5": check,
                         "exact_class_5": np.sqrt(FRA_A_V[5] / FRA_A_V[6])})  # fmt: skip
    return pd.DataFrame(rows)


def figure(t: pd.DataFrame, smooth: dict, path: Path) -> None:
    names = [s for s in SPECTRA if s in set(t["spectrum"])]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    x = np.arange(len(names))
    for ax, m in zip(axes, METRICS[:2]):
        scale, label = display(m)
        for shift, a, colour in ((-0.15, "fixed", "tab:blue"), (0.15, "gaussian", "tab:red")):
            g = t[(t["metric"] == m) & (t["amplitudes"] == a)].set_index("spectrum")
            g = g.reindex(names)
            err = [scale * (g["mean"] - g["ci_low"]), scale * (g["ci_high"] - g["mean"])]
            ax.errorbar(x + shift, scale * g["mean"], yerr=err, fmt="o", ms=4, capsize=3,
                        color=colour, label=f"{a} amplitudes")  # fmt: skip
        ax.axhline(scale * smooth.get(m, np.nan), color="k", ls="--", lw=1, label="smooth rail")
        ax.set_xticks(x, [n.replace("_", " ") for n in names], rotation=45, ha="right")
        ax.set_ylabel(label.replace("_", " "))
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("the default point (200 km/h, CRTS II) under each spectrum: mean, 95 % interval")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cell(r, scale: float) -> str:
    return f"{scale * r['mean']:.4g} [{scale * r['ci_low']:.4g}, {scale * r['ci_high']:.4g}]"


def analyse(points: campaign.Points, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    t = table(points)
    if t.empty:
        sys.exit("no finished spectra; run the study first")
    smooth = smooth_values(points)
    eq = equivalents(t, smooth)
    t.to_csv(out / "spectra.csv", index=False)
    eq.to_csv(out / "equivalent_class.csv", index=False)
    figure(t, smooth, out / "spectra.png")
    print("| spectrum | amplitudes | n | " + " | ".join(display(m)[1] for m in METRICS) + " |")
    print("|---|---|---|" + "---|" * len(METRICS))
    for (s, a), g in t.groupby(["spectrum", "amplitudes"], sort=False):
        g = g.set_index("metric")
        cells = [cell(g.loc[m], display(m)[0]) for m in METRICS]
        print(f"| {s} | {a} | {int(g['n'].min())} | " + " | ".join(cells) + " |")
    if not eq.empty:
        print("\n| Chinese percentile | amplitudes | FRA class by rail displacement "
              "| by unloading rate | class-6 amplitude factor by rail displacement "
              "| by unloading rate |\n|---|---|---|---|---|---|")  # fmt: skip
        for (p, a), g in eq.groupby(["percentile", "amplitudes"]):
            g = g.set_index("metric")
            rows = [g.loc[m] for m in METRICS[:2]]
            words = [f"{r.fra_class:.2f} [{r.low:.2f}, {r.high:.2f}]" for r in rows]
            words += [f"{r.factor:.3f} [{r.factor_low:.3f}, {r.factor_high:.3f}]" for r in rows]
            print(f"| {p:g} | {a} | " + " | ".join(words) + " |")
        checks = eq.groupby(["amplitudes", "metric"])[["check_class_5", "exact_class_5"]].first()
        print(f"\nLinearity check, class 5's factor against sqrt(A_5 / A_6):\n{checks}")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs")
    parser.add_argument("--out", type=Path, default=HERE, help="where the tables go")
    parser.add_argument("--spectra", default=",".join(SPECTRA))
    parser.add_argument("--analyse", action="store_true", help="only write the tables")
    args, extra = parser.parse_known_args(argv)
    unknown = set(args.spectra.split(",")) - set(SPECTRA)
    if unknown:
        sys.exit(
            f"--spectra: {', '.join(sorted(unknown))}: each must be one of {', '.join(SPECTRA)}"
        )
    points = chosen(args.spectra.split(","))
    if args.analyse:
        analyse(campaign.stored(points, args.runs), args.out)
    else:
        analyse(campaign.run(points, args.runs, extra), args.out)


if __name__ == "__main__":
    main(sys.argv[1:])
