"""Thesis chapter 7 at scale: tables, figures and verdicts from the sweeps of ``run.py``.

For each of the six sweeps and each point: the mean maximum displacement of rail, slab
and base (t-interval) and the wheel-load reduction rate (thesis Eq. 7.1, bootstrap
interval); the paired differences between neighbouring points and from the first to
the last point (common random numbers: realisation ``i`` has the same profile at every
point, so each difference is taken realisation by realisation); the curves that three
realisations per point give, with other profiles at every point as the thesis had; and a
verdict on each conclusion of thesis sections 7.3.1-7.3.6 and 7.4.

    python experiments/thesis_ch7/analyse.py              # reads runs/, writes here
    python experiments/thesis_ch7/analyse.py --runs /tmp/ch7 --out /tmp/ch7
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402
from run import campaign  # noqa: E402  (this folder's run.py: the points)
from scipy import stats as sps  # noqa: E402

from tmem import stats  # noqa: E402
from tmem.scenario import Statistics  # noqa: E402
from tmem.store import read_config  # noqa: E402
from tmem.studies.campaign import stored, sweep_points  # noqa: E402

HERE = Path(__file__).resolve().parent
#: sweep -> (config key, thesis symbol, display unit, display scale)
SWEEPS = {
    "pad_stiffness": ("track.pad.k", "k1", "MN/m", 1e-6),
    "pad_damping": ("track.pad.c", "c1", "kN s/m", 1e-3),
    "mortar_stiffness": ("track.mortar.k", "k2", "MN/m^2", 1e-6),
    "mortar_damping": ("track.mortar.c", "c2", "kN s/m^2", 1e-3),
    "subgrade": ("track.subgrade.k", "k3", "MN/m^2", 1e-6),
    "subgrade_damping": ("track.subgrade.c", "c3", "kN s/m^2", 1e-3),
}
LAYERS = ("rail_displacement_max", "slab_displacement_max", "base_displacement_max")
RATE = "wheel_load_reduction_rate"
METRICS = (*LAYERS, RATE)
#: A change "insignificant" in the thesis's sense: the interval of the relative change
#: from the first to the last point lies within +-NEGLIGIBLE (its figures cannot show less).
NEGLIGIBLE = 0.01
TRIPLES = 5  # curves of three realisations per point drawn beside the large-sample one

#: (section, sweep, metrics, claimed behaviour, the thesis's words)
CLAIMS = [
    (
        "7.3.1",
        "pad_stiffness",
        ("rail_displacement_max",),
        "decreases",
        "rail displacement decreases as k1 increases",
    ),
    (
        "7.3.1",
        "pad_stiffness",
        (RATE,),
        "increases",
        "the wheel-load reduction rate increases with k1",
    ),
    (
        "7.3.1",
        "pad_stiffness",
        ("slab_displacement_max", "base_displacement_max"),
        "negligible",
        "k1 has an insignificant effect on slab and base displacement",
    ),
    (
        "7.3.2",
        "pad_damping",
        LAYERS,
        "negligible",
        "c1 has an insignificant effect on the three displacements",
    ),
    (
        "7.3.2",
        "pad_damping",
        (RATE,),
        "decreases",
        "the reduction rate decreases as c1 increases (80 kN s/m abnormal)",
    ),
    (
        "7.3.3",
        "mortar_stiffness",
        LAYERS,
        "negligible",
        "k2 has an insignificant effect on the three displacements",
    ),
    (
        "7.3.3",
        "mortar_stiffness",
        (RATE,),
        "no trend",
        "the reduction rate zig-zags with k2 (random irregularity)",
    ),
    (
        "7.3.4",
        "mortar_damping",
        LAYERS,
        "negligible",
        "c2 has an insignificant effect on the three displacements",
    ),
    ("7.3.4", "mortar_damping", (RATE,), "no trend", "the reduction rate zig-zags with c2"),
    (
        "7.3.5",
        "subgrade",
        LAYERS,
        "decreases",
        "rail, slab and base displacement all decrease as k3 increases",
    ),
    ("7.3.5", "subgrade", (RATE,), "no trend", "the reduction rate zig-zags with k3"),
    (
        "7.3.6",
        "subgrade_damping",
        LAYERS,
        "negligible",
        "c3 has an insignificant effect on the three displacements",
    ),
    ("7.3.6", "subgrade_damping", (RATE,), "no trend", "the reduction rate zig-zags with c3"),
]


def load(runs: Path) -> tuple[dict[str, list[tuple[float, pd.DataFrame]]], Statistics | None]:
    """Per sweep with finished points under ``runs``: ``[(value, rows sorted by
    realisation)]`` by value; and the points' statistics settings (their stored configs'
    ``statistics.*``, the same for every point; None without a finished point)."""
    points = stored(campaign(SWEEPS), runs)
    out = {}
    for name, (key, *_) in SWEEPS.items():
        found = [points.results[p] for p in sweep_points(name)[1] if p in points.results]
        values = [OmegaConf.select(OmegaConf.create(read_config(s.run_dir)), key) for s in found]
        pts = [(float(v), s.rows()) for v, s in zip(values, found) if s.n]
        if pts:
            out[name] = sorted(pts, key=lambda p: p[0])
    first = next(iter(points.results.values()), None)
    return out, None if first is None else first.statistics


def metric(rows: pd.DataFrame, name: str, idx=None) -> np.ndarray:
    """Per-realisation values of a layer metric (m), or the reduction rate of the rows
    ``idx`` (``[..., n]`` index arrays: one rate per leading index)."""
    if name == RATE:
        fmax, fmin = rows["contact_force_max"].to_numpy(), rows["contact_force_min"].to_numpy()
        return (
            stats.reduction_rate(fmax[idx], fmin[idx])
            if idx is not None
            else stats.reduction_rate(fmax, fmin)
        )
    x = rows[name].to_numpy()
    return x[idx].mean(axis=-1) if idx is not None else x


def estimate(rows: pd.DataFrame, name: str, st: Statistics) -> tuple[float, float, float]:
    """``(estimate, low, high)``: mean and t-interval, or the rate and its bootstrap, at
    the points' confidence (``st``)."""
    if name == RATE:
        r = stats.wheel_load_reduction_rate(
            rows["contact_force_max"], rows["contact_force_min"], confidence=st.confidence,
            n_boot=st.bootstrap,
        )  # fmt: skip
        return r["rate"], r["ci_low"], r["ci_high"]
    s = stats.summary(rows[name], st.confidence)
    return s["mean"], s["ci_low"], s["ci_high"]


def paired(a: pd.DataFrame, b: pd.DataFrame, name: str, st: Statistics, seed: int = 0):
    """``(difference b - a, low, high)`` over the realisations both points share, and the
    same relative to ``a``'s estimate: t-interval of the mean of per-realisation
    differences, or a paired bootstrap (realisations resampled jointly) of the rate."""
    common = np.intersect1d(a["realisation"], b["realisation"])
    a = a.set_index("realisation").loc[common].reset_index()
    b = b.set_index("realisation").loc[common].reset_index()
    base = float(np.mean(metric(a, name)))
    if name == RATE:
        d = float(metric(b, name) - metric(a, name))
        idx = np.random.default_rng(seed).integers(0, len(common), size=(st.bootstrap, len(common)))
        boot = metric(b, name, idx) - metric(a, name, idx)
        alpha = (1 - st.confidence) / 2
        lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    else:
        diff = metric(b, name) - metric(a, name)
        d = float(diff.mean())
        half = (
            sps.t.ppf(0.5 + st.confidence / 2, len(diff) - 1)
            * diff.std(ddof=1)
            / np.sqrt(len(diff))
        )
        lo, hi = d - half, d + half
    return d, float(lo), float(hi), d / base, float(lo) / base, float(hi) / base


def triple(points, name: str, k: int) -> np.ndarray:
    """The curve three realisations per point give, other realisations at every point
    (as the thesis's independent samples): point ``j`` of curve ``k`` uses realisations
    ``3 (k P + j) + (0, 1, 2)``, ``P`` the number of points."""
    out = []
    for j, (_, rows) in enumerate(points):
        pick = rows.set_index("realisation").loc[3 * (k * len(points) + j) + np.arange(3)]
        out.append(float(np.mean(metric(pick.reset_index(), name))))
    return np.array(out)


def verdict(claim: str, end: tuple) -> str:
    """The verdict on a claimed behaviour from the first-to-last paired difference: a
    trend must be significant in its direction; "negligible" and "no trend" (the thesis
    reads the changes as noise) hold when the interval of the relative change lies
    within +-NEGLIGIBLE, and fail when it lies outside."""
    d, lo, hi, rel, rlo, rhi = end
    if claim in ("negligible", "no trend"):
        if -NEGLIGIBLE < rlo and rhi < NEGLIGIBLE:
            return "confirmed"
        if rlo > NEGLIGIBLE or rhi < -NEGLIGIBLE:
            return "refuted"
        return "not significant at this N"
    if not (lo > 0 or hi < 0):
        return "not significant at this N"
    return "confirmed" if (lo > 0) == (claim == "increases") else "refuted"


def unit(name: str) -> tuple[float, str]:
    return (1.0, "-") if name == RATE else (1e3, "mm")


def analyse(runs: Path, out: Path) -> pd.DataFrame:
    data, st = load(runs)
    if not data:
        raise SystemExit(f"no finished sweep under {runs}: run experiments/thesis_ch7/run.py")
    out.mkdir(parents=True, exist_ok=True)
    points, steps = [], []
    for name, pts in data.items():
        key, symbol, _, _ = SWEEPS[name]
        for value, rows in pts:
            for m in METRICS:
                e, lo, hi = estimate(rows, m, st)
                points.append(
                    {
                        "sweep": name,
                        "parameter": symbol,
                        "value": value,
                        "n": len(rows),
                        "metric": m,
                        "estimate": e,
                        "ci_low": lo,
                        "ci_high": hi,
                    }
                )
        pairs = list(zip(pts[:-1], pts[1:])) + ([(pts[0], pts[-1])] if len(pts) > 2 else [])
        for (va, a), (vb, b) in pairs:
            for m in METRICS:
                d, lo, hi, rel, rlo, rhi = paired(a, b, m, st)
                steps.append(
                    {
                        "sweep": name,
                        "parameter": symbol,
                        "from": va,
                        "to": vb,
                        "metric": m,
                        "difference": d,
                        "ci_low": lo,
                        "ci_high": hi,
                        "relative": rel,
                        "rel_low": rlo,
                        "rel_high": rhi,
                    }
                )
        figure(name, pts, out, st)
    points, steps = pd.DataFrame(points), pd.DataFrame(steps)
    points.to_csv(out / "points.csv", index=False)
    steps.to_csv(out / "differences.csv", index=False)
    claims = claims_table(data, steps, st.confidence)
    (out / "claims.md").write_text(claims)
    return points


def claims_table(data, steps: pd.DataFrame, confidence: float) -> str:
    lines = [
        "| section | thesis claim | our estimate: first to last point, change with "
        f"{100 * confidence:g} % interval | verdict |",
        "|---|---|---|---|",
    ]
    for section, sweep, metrics, claim, words in CLAIMS:
        if sweep not in data:
            continue
        pts = data[sweep]
        cells, verdicts = [], []
        for m in metrics:
            row = steps[
                (steps["sweep"] == sweep)
                & (steps["metric"] == m)
                & (steps["from"] == pts[0][0])
                & (steps["to"] == pts[-1][0])
            ].iloc[0]
            end = tuple(row[["difference", "ci_low", "ci_high", "relative", "rel_low", "rel_high"]])
            verdicts.append(verdict(claim, end))
            cells.append(
                f"{m.split('_')[0] if m != RATE else 'rate'}: {100 * end[3]:+.2f} % "
                f"[{100 * end[4]:+.2f}, {100 * end[5]:+.2f}]"
            )
        overall = (
            verdicts[0]
            if len(set(verdicts)) == 1
            else "; ".join(f"{m.split('_')[0]}: {v}" for m, v in zip(metrics, verdicts))
        )
        lines.append(f"| {section} | {words} | {'; '.join(cells)} | {overall} |")
    partial = [
        f"{s} ({len(p)} points, n >= {min(len(r) for _, r in p)})"
        for s, p in data.items()
        if len(p) < 5 or min(len(r) for _, r in p) < 1000
    ]
    if partial:
        lines += [
            "",
            "Unfinished sweeps (estimates from the points stored so far): "
            + ", ".join(partial)
            + ".",
        ]
    lines += ["", ranking(data, steps)]
    return "\n".join(lines) + "\n"


def ranking(data, steps: pd.DataFrame) -> str:
    """Thesis 7.4: which parameter changes the displacements most over its range."""
    rows = []
    for sweep, pts in data.items():
        end = steps[
            (steps["sweep"] == sweep) & (steps["from"] == pts[0][0]) & (steps["to"] == pts[-1][0])
        ].set_index("metric")
        rows.append((SWEEPS[sweep][1], *(100 * end.loc[m, "relative"] for m in METRICS)))
    rows.sort(key=lambda r: -abs(r[1]) - abs(r[2]) - abs(r[3]))
    out = [
        "Thesis 7.4 ranking, by the relative change of the three displacements over each "
        "parameter's range (first to last point):",
        "",
        "| parameter | rail | slab | base | reduction rate |",
        "|---|---|---|---|---|",
    ]
    out += [
        f"| {p} | {a:+.2f} % | {b:+.2f} % | {c:+.2f} % | {d:+.2f} % |" for p, a, b, c, d in rows
    ]
    return "\n".join(out)


def figure(name: str, pts, out: Path, st: Statistics) -> None:
    key, symbol, unit_name, scale = SWEEPS[name]
    x = np.array([v for v, _ in pts]) * scale
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.4), layout="constrained")
    n = min(len(rows) for _, rows in pts)
    for ax, m in zip(axes, METRICS):
        s, label = unit(m)
        est = np.array([estimate(rows, m, st) for _, rows in pts]) * s
        can = 3 * TRIPLES * len(pts) <= n
        for k in range(TRIPLES if can else 0):
            ax.plot(
                x,
                triple(pts, m, k) * s,
                color="0.6",
                lw=0.8,
                marker=".",
                label="3 realisations per point" if k == 0 else None,
            )
        ax.fill_between(x, est[:, 1], est[:, 2], color="C0", alpha=0.3, lw=0)
        ax.plot(
            x,
            est[:, 0],
            color="C0",
            marker="o",
            label=f"{n} realisations, {100 * st.confidence:g} % interval",
        )
        ax.set_xlabel(f"{symbol} ({unit_name})")
        ax.set_ylabel(("reduction rate" if m == RATE else m.split("_")[0] + " max") + f" ({label})")
    axes[0].legend(fontsize="small")
    fig.suptitle(f"thesis 7.3: {name.replace('_', ' ')} ({symbol}), 200 km/h, Chinese mean")
    fig.savefig(out / f"{name}.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args()
    analyse(args.runs, args.out)
    print((args.out / "claims.md").read_text())
