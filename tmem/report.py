"""Statistical reports: ``report.md`` with figures, for one job and for a sweep.

A job's report gives the scenario, the headline metrics (mean, t and bootstrap 95 %
intervals, quantiles, GEV return level), the thesis's wheel-load reduction rate, the
unloading-rate exceedances, how the estimates converge with the number of realisations,
and figures: histograms, convergence and the recorded time series. A sweep's report plots
each headline metric against the grid with its confidence interval.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem import stats  # noqa: E402
from tmem.metrics import HEADLINE, unit  # noqa: E402
from tmem.scenario import Outputs  # noqa: E402
from tmem.store import atomic_write, remove_temporaries  # noqa: E402


def _headline(names) -> list[str]:
    names = set(names)
    return [m for m in HEADLINE if m in names]


def _fmt(x) -> str:
    return "" if x is None or x != x else f"{x:.5g}"


def _cell(value) -> str:
    return _fmt(value) if isinstance(value, float) else str(value)


def _save(fig, path: Path) -> None:
    """Every figure is laid out by matplotlib's constrained layout, which fits its labels:
    no ``bbox_inches="tight"`` (a second layout pass, a third of a report's time)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda p: fig.savefig(p, dpi=110))
    plt.close(fig)


def _write(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text))


def _grid(n: int):
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False, layout="constrained"
    )
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _label(metric: str) -> str:
    return f"{metric} ({HEADLINE[metric][1]})"


def console_table(summary: pd.DataFrame, confidence: float = 0.95) -> str:
    """The headline metrics and scenario statistics as an aligned text table: mean and
    ``confidence`` interval (all statistics are in ``summary.csv``)."""
    keep = set(HEADLINE) | {
        m for m in summary["metric"] if m.startswith(("wheel_load", "unloading_rate_above"))
    }
    rows = [r for r in summary.to_dict("records") if r["metric"] in keep]
    width = max(len(r["metric"]) for r in rows)
    lines = [f"{'metric':<{width}}  {'unit':<5}  {'mean':>12}  "
             f"{100 * confidence:g} % confidence interval"]  # fmt: skip
    for row in rows:
        ci = ""
        if np.isfinite(row.get("ci_low", np.nan)):
            ci = f"[{row['ci_low']:.6g}, {row['ci_high']:.6g}]"
        name = row["metric"]
        lines.append(f"{name:<{width}}  {unit(name):<5}  {row['mean']:>12.6g}  {ci}")
    return "\n".join(lines)


def write_study_report(run_dir, rows, summary, point: dict, outputs: Outputs, records) -> Path:
    """``report.md`` and ``figures/*.png`` of one job in ``run_dir``; returns the report."""
    run_dir = Path(run_dir)
    remove_temporaries(run_dir / "figures")
    table = summary.set_index("metric")
    names = _headline(table.index)
    n = len(rows)
    out = ["# tmem study report", "", *outputs.description, f"- {n} realisations"]
    if point:
        out.append("- grid point: " + ", ".join(f"`{k}={v}`" for k, v in point.items()))
    confidence = outputs.statistics.confidence
    conf = f"{100 * confidence:g} %"
    out.append("")
    out += [
        f"## Metrics ({conf} intervals)",
        "",
        "| metric | unit | mean | t-interval | bootstrap | 5 % | 95 % | return level 100 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m in names:
        r = table.loc[m]
        get = r.get
        out.append(
            f"| {m} | {unit(m)} | {_fmt(get('mean'))} "
            f"| [{_fmt(get('ci_low'))}, {_fmt(get('ci_high'))}] "
            f"| [{_fmt(get('boot_low'))}, {_fmt(get('boot_high'))}] | {_fmt(get('q05'))} "
            f"| {_fmt(get('q95'))} | {_fmt(get('return_level_100'))} |"
        )
    derived = [m for m in table.index if m.startswith(("wheel_load", "unloading_rate_above"))]
    if derived:
        out += ["", "| scenario statistic | unit | estimate | interval |", "|---|---|---|---|"]
        for m in derived:
            r = table.loc[m]
            out.append(f"| {m} | {unit(m)} | {_fmt(r['mean'])} | "
                       f"[{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}] |")  # fmt: skip
    out += ["", "All statistics of every metric: `summary.csv`. One row per realisation: "
            "`realisations.parquet`.", ""]  # fmt: skip
    if n >= 2 and names:
        out += _convergence_section(rows, names, confidence)
        fig, axes = _grid(len(names))
        for ax, m in zip(axes, names):
            scale = HEADLINE[m][0]
            ax.hist(rows[m] * scale, bins=min(40, max(5, n // 5)), color="0.7")
            ax.axvline(table.loc[m, "mean"] * scale, color="C0", label="mean")
            for key in ("ci_low", "ci_high"):
                ax.axvline(table.loc[m, key] * scale, color="C0", ls="--", lw=0.8)
            ax.set_xlabel(_label(m))
        axes[0].set_ylabel("realisations")
        _save(fig, run_dir / "figures" / "histograms.png")
        fig, axes = _grid(len(names))
        for ax, m in zip(axes, names):
            scale = HEADLINE[m][0]
            k, mean, half = stats.running_interval(rows[m] * scale, confidence)
            ax.fill_between(k, mean - half, mean + half, color="C0", alpha=0.25, lw=0)
            ax.plot(k, mean, color="C0")
            ax.set_xscale("log")
            ax.set_xlabel("realisations")
            ax.set_ylabel(_label(m))
        _save(fig, run_dir / "figures" / "convergence.png")
        out += ["![histograms](figures/histograms.png)", "",
                "![convergence](figures/convergence.png)", ""]  # fmt: skip
    if records:
        out += _records_section(run_dir, records)
    path = run_dir / "report.md"
    _write(path, "\n".join(out))
    return path


def _convergence_section(rows, names, confidence) -> list[str]:
    head = ["| N |"] + [f" {m} |" for m in names[:4]]
    out = ["## Convergence: mean ± half-width of its interval", "", "".join(head),
           "|---|" + "---|" * len(names[:4])]  # fmt: skip
    tables = [stats.convergence_table(rows[m], confidence=confidence) for m in names[:4]]
    for i in range(len(tables[0])):
        cells = [f" {_fmt(t[i]['mean'])} ± {_fmt(t[i]['half_width'])} |" for t in tables]
        out.append(f"| {tables[0][i]['n']} |" + "".join(cells))
    return [*out, ""]


def _records_section(run_dir: Path, records: dict) -> list[str]:
    r, frame = next(iter(sorted(records.items())))
    force = [c for c in frame.columns if c.startswith("contact_force_")]
    rail = [c for c in frame.columns if c.startswith("rail_under_wheel_")]
    panels = [(force, 1e-3, "contact force (kN)"), (rail, 1e3, "rail under wheel (mm)")]
    panels = [p for p in panels if p[0]]
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(9, 2.6 * len(panels)), squeeze=False, layout="constrained"
    )
    for ax, (cols, scale, label) in zip(axes[:, 0], panels):
        for c in cols:
            ax.plot(frame["t"], frame[c] * scale, lw=0.7, label=c.rsplit("_", 1)[1])
        ax.set_ylabel(label)
        ax.legend(title="wheel", ncols=len(cols), fontsize="small")
    axes[-1, 0].set_xlabel("t (s)")
    _save(fig, run_dir / "figures" / f"realisation_{r:05d}.png")
    return [f"## Realisation {r}", "", f"![realisation {r}](figures/realisation_{r:05d}.png)", ""]


def varying(table: pd.DataFrame, params: list[str]) -> list[str]:
    """The grid coordinates that take more than one value across the sweep."""
    return [p for p in params if table[p].astype(str).nunique() > 1]


def write_sweep_report(sweep_dir, table: pd.DataFrame, params: list[str]) -> Path:
    """``report.md`` and ``figures/sweep.png`` of a sweep table (one row per grid point)."""
    sweep_dir = Path(sweep_dir)
    remove_temporaries(sweep_dir / "figures")
    names = _headline(m.split("/")[0] for m in table.columns if m.endswith("/mean"))
    axis = varying(table, params)
    out = ["# tmem sweep report", "", f"{len(table)} grid points; varying: "
           + (", ".join(f"`{p}`" for p in axis) or "nothing"), ""]  # fmt: skip
    out += ["| job | " + " | ".join(axis) + " | " + " | ".join(names) + " |",
            "|---|" + "---|" * (len(axis) + len(names))]  # fmt: skip
    for _, r in table.iterrows():
        cells = [f"{_fmt(r[f'{m}/mean'])} [{_fmt(r[f'{m}/ci_low'])}, {_fmt(r[f'{m}/ci_high'])}]"
                 for m in names]  # fmt: skip
        out.append(f"| {r['job']} | " + " | ".join(_cell(r[p]) for p in axis) + " | "
                   + " | ".join(cells) + " |")  # fmt: skip
    out += ["", "Mean [confidence interval] per grid point; every statistic in `sweep.csv`.", ""]
    if names:
        numeric = len(axis) == 1 and pd.api.types.is_numeric_dtype(table[axis[0]])
        x = table[axis[0]].to_numpy(dtype=float) if numeric else np.arange(len(table))
        fig, axes = _grid(len(names))
        for ax, m in zip(axes, names):
            scale = HEADLINE[m][0]
            mean = table[f"{m}/mean"].to_numpy(dtype=float) * scale
            lo = table[f"{m}/ci_low"].to_numpy(dtype=float) * scale
            hi = table[f"{m}/ci_high"].to_numpy(dtype=float) * scale
            ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], marker="o", capsize=3)
            ax.set_ylabel(_label(m))
            if numeric:
                ax.set_xlabel(axis[0])
            else:
                ax.set_xticks(x, [str(j) for j in table["job"]])
                ax.set_xlabel("job")
        _save(fig, sweep_dir / "figures" / "sweep.png")
        out += ["![sweep](figures/sweep.png)", ""]
    path = sweep_dir / "report.md"
    _write(path, "\n".join(out))
    return path


def write_sensitivity_report(sweep_dir, design, per_sample: pd.DataFrame, idx: pd.DataFrame,
                             confidence: float) -> Path:  # fmt: skip
    """``report.md``, ``figures/sensitivity.png`` (indices with intervals) and
    ``figures/samples.png`` (each output against each parameter) of a sensitivity study:
    ``per_sample`` from :func:`tmem.sobol.outputs`, ``idx`` from :func:`tmem.sobol.indices`."""
    sweep_dir = Path(sweep_dir)
    remove_temporaries(sweep_dir / "figures")
    keys, outputs = list(design.keys), list(idx["output"].unique())
    level = f"{100 * confidence:g} %"
    out = ["# tmem sensitivity report", "",
           f"Sobol indices of {len(keys)} parameters (uniform over the bounds below) from "
           f"{design.n_samples} samples (N = {design.n_base} base samples of the Saltelli "
           f"design, seed {design.seed}), each the mean over {int(per_sample['n'].min())} "
           "realisations with common random numbers (the same profiles at every sample). "
           f"S1: first-order index; ST: total index; [{level} bootstrap interval].", "",
           "| parameter | low | high |", "|---|---|---|"]  # fmt: skip
    out += [f"| `{k}` | {lo:.4g} | {hi:.4g} |" for k, (lo, hi) in zip(keys, design.bounds)]
    for name in outputs:
        rows = idx[idx["output"] == name].sort_values("ST", ascending=False)
        out += ["", f"## {name}", "", "| parameter | S1 | ST |", "|---|---|---|"]
        for r in rows.itertuples():
            out.append(f"| `{r.parameter}` | {r.S1:.3f} [{r.S1_low:.3f}, {r.S1_high:.3f}] | "
                       f"{r.ST:.3f} [{r.ST_low:.3f}, {r.ST_high:.3f}] |")  # fmt: skip
        share = rows["noise_share"].iloc[0]
        out += ["", f"Sum of S1: {rows['S1'].sum():.3f}. Within-sample scatter of the mean "
                f"(standard error squared) / variance across samples: {share:.2g}."]  # fmt: skip
    fig, axes = _grid(len(outputs))
    y = np.arange(len(keys))
    for ax, name in zip(axes, outputs):
        rows = idx[idx["output"] == name].set_index("parameter").loc[keys]
        for shift, (s, colour) in zip((-0.2, 0.2), (("S1", "tab:blue"), ("ST", "tab:orange"))):
            err = [rows[s] - rows[f"{s}_low"], rows[f"{s}_high"] - rows[s]]
            ax.barh(y + shift, rows[s], 0.4, xerr=err, color=colour, label=s, capsize=2)
        ax.set_yticks(y, keys)
        ax.invert_yaxis()
        ax.set_xlabel("Sobol index")
        ax.set_title(name, fontsize=9)
    axes[0].legend(fontsize=8)
    _save(fig, sweep_dir / "figures" / "sensitivity.png")
    fig, axes = plt.subplots(len(outputs), len(keys), figsize=(2.2 * len(keys),
                             2.0 * len(outputs)), squeeze=False, layout="constrained")  # fmt: skip
    values = design.samples()[per_sample["sample"].to_numpy()]
    for i, name in enumerate(outputs):
        for j, key in enumerate(keys):
            ax = axes[i, j]
            ax.plot(values[:, j], per_sample[name], ".", ms=2, alpha=0.5)
            ax.tick_params(labelsize=6)
            if i == len(outputs) - 1:
                ax.set_xlabel(key, fontsize=7)
            if j == 0:
                ax.set_ylabel(name, fontsize=7)
    _save(fig, sweep_dir / "figures" / "samples.png")
    out += ["", "![indices](figures/sensitivity.png)", "",
            "Each sample's output against each parameter:", "", "![samples](figures/samples.png)",
            "", "Every index in `sensitivity.csv`; every sample in `samples.csv`.", ""]  # fmt: skip
    path = sweep_dir / "report.md"
    _write(path, "\n".join(out))
    return path


def write_rare_event_report(
    run_dir, scenario, settings, levels, table, curve, compare, picks, dimension: int
) -> Path:
    """``report.md`` and ``figures/{exceedance,levels}.png`` of a rare-event run."""
    run_dir = Path(run_dir)
    remove_temporaries(run_dir / "figures")
    confidence = scenario.statistics.confidence
    conf = f"{100 * confidence:g} %"
    last = table.iloc[-1]
    m, beyond, t = settings.metric, settings.beyond, settings.threshold
    irr = scenario.irregularity
    answer = rare_event_answer(table, settings, confidence, "**")
    out = [
        "# tmem rare-event report",
        "",
        *scenario.outputs.description,
        f"- irregularity amplitudes {irr.amplitudes}; u has {dimension} standard-normal components",
        f"- subset simulation: N = {settings.n} per level, p0 = {settings.p0:g}, "
        f"{int(last['evaluations'])} evaluations in {len(levels)} levels",
        "",
        answer,
        "",
        f"## Levels ({conf} lognormal intervals from Au & Beck's CoV)",
        "",
        "| level | threshold | P(beyond) | CoV | interval | evaluations | acceptance |",
        "|---|---|---|---|---|---|---|",
    ]
    for row, lv in zip(table.itertuples(index=False), levels):
        acc = "" if lv.index == 0 else f"{lv.evaluations['accepted'].mean():.2f}"
        out.append(
            f"| {row.level} | {_fmt(row.threshold)} | {_fmt(row.probability)} | "
            f"{row.cov:.3f} | [{_fmt(row.ci_low)}, {_fmt(row.ci_high)}] | "
            f"{row.evaluations} | {acc} |"
        )
    out += [
        "",
        "The last row is the answer at the threshold. Every evaluation, with its u: "
        "`samples.parquet`; the rows: `rare_event.csv`.",
        "",
    ]

    fig, ax = plt.subplots(figsize=(7.5, 4.6), layout="constrained")
    lo, hi = stats_band(curve, confidence)
    ax.fill_between(
        curve["threshold"], lo, hi, color="C0", alpha=0.25, lw=0, label=f"{conf} interval"
    )
    ax.plot(curve["threshold"], curve["probability"], color="C0", label="subset simulation")
    if compare is not None:
        mc = compare["mc"]
        ax.fill_between(
            mc["threshold"],
            mc["ci_low"].clip(lower=1e-300),
            mc["ci_high"],
            color="0.6",
            alpha=0.3,
            lw=0,
        )
        ax.step(
            mc["threshold"],
            mc["probability"],
            color="0.3",
            where="post",
            label=f"plain Monte Carlo ({compare['n']} passages)",
        )
        if compare["gev"] is not None:
            gev = compare["gev"]
            ax.plot(
                gev["threshold"],
                gev["probability"],
                color="C3",
                ls="--",
                label="GEV fit of the plain study",
            )
    for b in table["threshold"].iloc[:-1]:
        ax.axvline(b, color="0.8", lw=0.6)
    ax.axvline(t, color="k", lw=0.8, ls=":", label=f"threshold {t:g}")
    ax.set_yscale("log")
    # The subset curve sets the scale: a GEV tail that ends below it would squash it.
    ax.set_ylim(0.1 * np.nanmin(np.where(lo > 0, lo, curve["probability"])), 1.5)
    ax.set_xlabel(m)
    ax.set_ylabel(f"P({m} {'<' if settings.sign < 0 else '>'} x)")
    ax.legend(fontsize="small")
    _save(fig, run_dir / "figures" / "exceedance.png")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained")
    a1.bar(table["level"], np.diff(table["evaluations"], prepend=0), color="0.6")
    a1.set_xlabel("level")
    a1.set_ylabel("evaluations")
    for lv in levels[1:]:
        acc = lv.evaluations.groupby("step")["accepted"].mean()
        a2.plot(acc.index, acc.to_numpy(), marker="o", ms=3, label=f"level {lv.index}")
    a2.set_xlabel("chain step")
    a2.set_ylabel("acceptance rate")
    if len(levels) > 1:
        a2.legend(fontsize="small", ncols=2)
    _save(fig, run_dir / "figures" / "levels.png")
    out += [
        "![exceedance](figures/exceedance.png)",
        "",
        f"The curve P({m} {beyond} x) for every x from the median to the largest value "
        "reached, from the levels' samples; grey lines: the levels' thresholds.",
        "",
        "![levels](figures/levels.png)",
        "",
        "## Recorded passages (recording.rrd)",
        "",
    ]
    out += [f"- record {k}: {text}" for k, (text, _) in sorted(picks.items())]
    path = run_dir / "report.md"
    _write(path, "\n".join(out) + "\n")
    return path


def rare_event_answer(table: pd.DataFrame, settings, confidence: float, emphasis="") -> str:
    """The answer of a rare-event run in one line, from its last row (``emphasis``
    around the probability, e.g. ``**`` in Markdown)."""
    last, e = table.iloc[-1], emphasis
    head = f"P({settings.metric} {settings.beyond} {settings.threshold:g})"
    conf = f"{100 * confidence:g} %"
    if last["reached"]:
        return (f"{e}{head} = {_fmt(last['probability'])}{e} per passage, CoV "
                f"{last['cov']:.3f}, {conf} interval [{_fmt(last['ci_low'])}, "
                f"{_fmt(last['ci_high'])}]")  # fmt: skip
    deepest = _fmt(table["threshold"].iloc[-2]) if len(table) > 1 else "level 0"
    return (f"{e}{head} < {_fmt(last['ci_high'])}{e} per passage (upper {conf} bound): "
            f"{settings.max_levels} levels reached {settings.metric} {deepest} only; raise "
            "rare_event.max_levels to go on")  # fmt: skip


def stats_band(curve: pd.DataFrame, confidence: float):
    """Lognormal interval of each point of an exceedance curve (its ``probability`` and
    ``cov`` columns)."""
    from tmem.subset import interval

    band = [interval(p, c, confidence) for p, c in zip(curve["probability"], curve["cov"])]
    return np.array([b[0] for b in band]), np.array([b[1] for b in band])
