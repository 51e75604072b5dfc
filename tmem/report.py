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

__all__ = ["fmt", "figure_grid", "save_figure", "write_text"]


def _headline(names) -> list[str]:
    names = set(names)
    return [m for m in HEADLINE if m in names]


def fmt(x) -> str:
    return "" if x is None or x != x else f"{x:.5g}"


def _cell(value) -> str:
    return fmt(value) if isinstance(value, float) else str(value)


def save_figure(fig, path: Path) -> None:
    """Every figure is laid out by matplotlib's constrained layout, which fits its labels:
    no ``bbox_inches="tight"`` (a second layout pass, a third of a report's time)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda p: fig.savefig(p, dpi=110))
    plt.close(fig)


def write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text))


def figure_grid(n: int):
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


def console_table(summary: pd.DataFrame, confidence: float) -> str:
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
            f"| {m} | {unit(m)} | {fmt(get('mean'))} "
            f"| [{fmt(get('ci_low'))}, {fmt(get('ci_high'))}] "
            f"| [{fmt(get('boot_low'))}, {fmt(get('boot_high'))}] | {fmt(get('q05'))} "
            f"| {fmt(get('q95'))} | {fmt(get('return_level_100'))} |"
        )
    derived = [m for m in table.index if m.startswith(("wheel_load", "unloading_rate_above"))]
    if derived:
        out += ["", "| scenario statistic | unit | estimate | interval |", "|---|---|---|---|"]
        for m in derived:
            r = table.loc[m]
            out.append(f"| {m} | {unit(m)} | {fmt(r['mean'])} | "
                       f"[{fmt(r['ci_low'])}, {fmt(r['ci_high'])}] |")  # fmt: skip
    out += ["", "All statistics of every metric: `summary.csv`. One row per realisation: "
            "`realisations.parquet`.", ""]  # fmt: skip
    if n >= 2 and names:
        out += _convergence_section(rows, names, confidence)
        fig, axes = figure_grid(len(names))
        for ax, m in zip(axes, names):
            scale = HEADLINE[m][0]
            ax.hist(rows[m] * scale, bins=min(40, max(5, n // 5)), color="0.7")
            ax.axvline(table.loc[m, "mean"] * scale, color="C0", label="mean")
            for key in ("ci_low", "ci_high"):
                ax.axvline(table.loc[m, key] * scale, color="C0", ls="--", lw=0.8)
            ax.set_xlabel(_label(m))
        axes[0].set_ylabel("realisations")
        save_figure(fig, run_dir / "figures" / "histograms.png")
        fig, axes = figure_grid(len(names))
        for ax, m in zip(axes, names):
            scale = HEADLINE[m][0]
            k, mean, half = stats.running_interval(rows[m] * scale, confidence)
            ax.fill_between(k, mean - half, mean + half, color="C0", alpha=0.25, lw=0)
            ax.plot(k, mean, color="C0")
            ax.set_xscale("log")
            ax.set_xlabel("realisations")
            ax.set_ylabel(_label(m))
        save_figure(fig, run_dir / "figures" / "convergence.png")
        out += ["![histograms](figures/histograms.png)", "",
                "![convergence](figures/convergence.png)", ""]  # fmt: skip
    if records:
        out += _records_section(run_dir, records)
    path = run_dir / "report.md"
    write_text(path, "\n".join(out))
    return path


def _convergence_section(rows, names, confidence) -> list[str]:
    head = ["| N |"] + [f" {m} |" for m in names[:4]]
    out = ["## Convergence: mean ± half-width of its interval", "", "".join(head),
           "|---|" + "---|" * len(names[:4])]  # fmt: skip
    tables = [stats.convergence_table(rows[m], confidence=confidence) for m in names[:4]]
    for i in range(len(tables[0])):
        cells = [f" {fmt(t[i]['mean'])} ± {fmt(t[i]['half_width'])} |" for t in tables]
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
    save_figure(fig, run_dir / "figures" / f"realisation_{r:05d}.png")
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
        cells = [f"{fmt(r[f'{m}/mean'])} [{fmt(r[f'{m}/ci_low'])}, {fmt(r[f'{m}/ci_high'])}]"
                 for m in names]  # fmt: skip
        out.append(f"| {r['job']} | " + " | ".join(_cell(r[p]) for p in axis) + " | "
                   + " | ".join(cells) + " |")  # fmt: skip
    out += ["", "Mean [confidence interval] per grid point; every statistic in `sweep.csv`.", ""]
    if names:
        numeric = len(axis) == 1 and pd.api.types.is_numeric_dtype(table[axis[0]])
        x = table[axis[0]].to_numpy(dtype=float) if numeric else np.arange(len(table))
        fig, axes = figure_grid(len(names))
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
        save_figure(fig, sweep_dir / "figures" / "sweep.png")
        out += ["![sweep](figures/sweep.png)", ""]
    path = sweep_dir / "report.md"
    write_text(path, "\n".join(out))
    return path
