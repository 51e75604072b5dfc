"""A Sobol sensitivity study (``+study=sobol``, ``python -m tmem.sensitivity``): one job
per sample of the design (:mod:`tmem.sobol`), each a plain study at the sample's
parameters that writes no report of its own; at the end of the multirun the samples'
outputs, the indices and the report (``samples.csv``, ``sensitivity.csv``,
``report.md``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tmem import sobol  # noqa: E402
from tmem.report import figure_grid, save_figure, write_text  # noqa: E402
from tmem.scenario import Outputs  # noqa: E402
from tmem.store import atomic_write, remove_temporaries  # noqa: E402
from tmem.studies import plain  # noqa: E402
from tmem.studies.sweep import job_dirs, write_table  # noqa: E402
from tmem.study import run_study  # noqa: E402

#: The config section of the study (``conf/study/sobol.yaml``).
SECTION = "sensitivity"
UNIT = plain.UNIT
check = plain.check
summarise = plain.summarise
merge = plain.merge


@dataclass(frozen=True)
class Sample:
    """A finished sample of the design: its index and realisations."""

    sample: int
    n: int

    def lines(self, run_dir) -> str:
        return f"tmem: {self.n} realisations of {sobol.SAMPLE_KEY}={self.sample} in {run_dir}"


def run(scenario, run_dir, point: dict | None = None, progress: bool = True) -> Sample:
    """Run (or resume) one sample of the design: a plain study without a report."""
    run_study(scenario, run_dir, point, progress)
    return Sample(int(scenario.config[SECTION]["sample"]), scenario.n_realisations)


def gather(sweep_dir, rebuild: bool = False) -> str:
    """The end of the multirun over the design's samples: the table, the indices and the
    report; returns what to print."""
    table, _ = write_table(sweep_dir, rebuild)
    outputs = Outputs.stored(job_dirs(sweep_dir)[0])
    write_sensitivity(Path(sweep_dir), table, outputs.design, outputs.statistics.confidence)
    return (
        f"tmem: sweep of {len(table)} grid points summarised in {sweep_dir}/sweep.csv\n"
        f"Sobol indices in {sweep_dir}/sensitivity.csv; read {sweep_dir}/report.md"
    )


def write_sensitivity(sweep_dir: Path, table: pd.DataFrame, design, confidence: float) -> None:
    """``samples.csv`` (each sample's parameters and outputs), ``sensitivity.csv`` (the
    Sobol indices) and the sensitivity report of a sweep over a design's samples."""
    per_sample = sobol.outputs(table, design, confidence)
    values = pd.DataFrame(design.samples()[per_sample["sample"]], columns=list(design.keys))
    samples = pd.concat([per_sample[["sample"]], values, per_sample.drop(columns="sample")], axis=1)
    idx = sobol.indices(per_sample, design, confidence)
    for name, frame in (("samples.csv", samples), ("sensitivity.csv", idx)):
        atomic_write(sweep_dir / name, lambda p, f=frame: f.to_csv(p, index=False))
    write_report(sweep_dir, design, per_sample, idx, confidence)


def write_report(sweep_dir, design, per_sample: pd.DataFrame, idx: pd.DataFrame,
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
    fig, axes = figure_grid(len(outputs))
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
    save_figure(fig, sweep_dir / "figures" / "sensitivity.png")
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
    save_figure(fig, sweep_dir / "figures" / "samples.png")
    out += ["", "![indices](figures/sensitivity.png)", "",
            "Each sample's output against each parameter:", "", "![samples](figures/samples.png)",
            "", "Every index in `sensitivity.csv`; every sample in `samples.csv`.", ""]  # fmt: skip
    path = sweep_dir / "report.md"
    write_text(path, "\n".join(out))
    return path
