"""Thesis Table 7.1 reconciled: which choices give its P1 = 74.68 kN, P2 = 63.44 kN and
wheel-load reduction rate 0.0814 (three samples), against tmem's default study?

Runs the campaign ``campaign.yaml`` (:mod:`tmem.studies.campaign`): the default study
(CRH3, CRTS II, 200 km/h, Chinese mean spectrum, 150 m) and one variant per candidate
choice of the thesis (the IFFT's amplitude rule, the band, the window, the
irregularity's amplitude), each with the same realisations (common random numbers),
into ``runs/NAME`` beside this file (not in git; resumable: rerun the command and every
finished point and batch is kept). Then, per variant and per
wheel read ("the contact point profile"): P1, P2 and the rate (thesis Eqs. 7.1-7.3) with
bootstrap intervals, and how likely the thesis's three samples are under it. Also, with
no simulation, how the IFFT's rule and record length change the variance of the
irregularity in the band that drives the contact force. Writes ``variants.csv``,
``wheels.csv``, ``record_length.csv``, ``table_7_1.png`` here.

    python experiments/table_7_1/run.py                  # 256 realisations per variant
    python experiments/table_7_1/run.py --runs /tmp/t71 --out /tmp/t71 --variants default \
        n_realisations=8                                 # a look
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import tmem  # noqa: E402
from tmem import stats  # noqa: E402
from tmem.build import irregularity_source  # noqa: E402
from tmem.config import checked  # noqa: E402
from tmem.irregularity.synthesis import bin_powers, record_size  # noqa: E402
from tmem.studies.campaign import Campaign, run  # noqa: E402

HERE = Path(__file__).resolve().parent
#: The thesis's Table 7.1 (kN): three samples' maximum and minimum contact force.
THESIS_MAX = (74.6642, 74.1980, 75.1798)
THESIS_MIN = (62.5462, 64.3431, 63.4428)
THESIS_RATE = 0.0814
#: The variants (campaign.yaml: each one's overrides of the default study, and what it
#: tests).
CAMPAIGN = Campaign.load(HERE / "campaign.yaml")
WHEELS = ("all", "1", "2", "3", "4")
#: The band of wavelengths (m) whose irregularity drives the contact force at 200 km/h
#: (2-10 m: 5.6-28 Hz, up to the track's resonance); the rest moves the whole car.
FORCE_BAND = (2.0, 10.0)


def forces(rows: pd.DataFrame, wheel: str) -> tuple[np.ndarray, np.ndarray]:
    """Per realisation the max and min contact force (kN) of one wheel, or of all."""
    suffix = "" if wheel == "all" else f"_{wheel}"
    return (rows[f"contact_force_max{suffix}"].to_numpy() * 1e-3,
            rows[f"contact_force_min{suffix}"].to_numpy() * 1e-3)  # fmt: skip


def likelihood(fmax: np.ndarray, fmin: np.ndarray, rng: np.random.Generator) -> dict:
    """How the thesis's three samples sit among triples of these realisations: the
    fraction of random triples whose rate is at most the thesis's, and the z-scores of
    its P1 and P2 against the triples' means (standard deviation over sqrt 3)."""
    idx = np.stack([rng.choice(fmax.size, 3, replace=False) for _ in range(20000)])
    rates = stats.reduction_rate(fmax[idx], fmin[idx])
    z = {f"z_{p}": (np.mean(t) - x.mean()) / (x.std(ddof=1) / np.sqrt(3))
         for p, t, x in (("P1", THESIS_MAX, fmax), ("P2", THESIS_MIN, fmin))}  # fmt: skip
    return {"triples_rate_at_most_thesis": float(np.mean(rates <= THESIS_RATE)), **z}


def variants_table(results: dict) -> pd.DataFrame:
    """Per variant (its study's summary, by name) and wheel read: P1, P2 and the rate
    with intervals, and the thesis's samples' likelihood."""
    out = []
    for name, summary in results.items():
        rows, confidence = summary.rows(), summary.confidence
        boot = summary.statistics.bootstrap
        for wheel in WHEELS:
            fmax, fmin = forces(rows, wheel)
            r = stats.wheel_load_reduction_rate(fmax, fmin, confidence=confidence, n_boot=boot)
            p1, p2 = stats.summary(fmax, confidence), stats.summary(fmin, confidence)
            out.append({"variant": name, "wheel": wheel, "n": fmax.size,
                        "P1_kN": r["P1"], "P1_low": p1["ci_low"], "P1_high": p1["ci_high"],
                        "P2_kN": r["P2"], "P2_low": p2["ci_low"], "P2_high": p2["ci_high"],
                        "rate": r["rate"], "rate_low": r["ci_low"], "rate_high": r["ci_high"],
                        "sd_max_kN": fmax.std(ddof=1), "sd_min_kN": fmin.std(ddof=1),
                        **likelihood(fmax, fmin, np.random.default_rng(0))})  # fmt: skip
    return pd.DataFrame(out)


def record_length_table() -> pd.DataFrame:
    """Variance of the irregularity (mm^2), total and in FORCE_BAND, of the default
    spectrum's profiles by rule and record length (expected values: the bin powers)."""
    irr = irregularity_source(checked(tmem.load_config([])).irregularity)
    out = []
    for length in (128.0, 256.0, 512.0, 1024.0, 4096.0):
        n = record_size(length, irr.dx, 0.0)
        for rule in ("integral", "point"):
            f, p = bin_powers(irr.spectrum, irr.band, n, irr.dx, rule)
            inside = (f >= 1 / FORCE_BAND[1]) & (f <= 1 / FORCE_BAND[0])
            out.append({"record_m": n * irr.dx, "rule": rule, "var_total_mm2": p.sum() * 1e6,
                        "var_2_10m_mm2": p[inside].sum() * 1e6})  # fmt: skip
    return pd.DataFrame(out)


def figure(table: pd.DataFrame, out: Path) -> None:
    t = table[table["wheel"] == "all"].reset_index(drop=True)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    y = np.arange(len(t))
    for col, colour, thesis in (("P1", "tab:red", THESIS_MAX), ("P2", "tab:blue", THESIS_MIN)):
        err = [t[f"{col}_kN"] - t[f"{col}_low"], t[f"{col}_high"] - t[f"{col}_kN"]]
        ax.errorbar(t[f"{col}_kN"], y, xerr=err, fmt="o", color=colour, label=f"{col} (tmem)")
        ax.axvline(np.mean(thesis), color=colour, ls="--", label=f"{col} thesis")
    ax.set_yticks(y, t["variant"])
    ax.invert_yaxis()
    ax.set_xlabel("kN, mean over realisations (95 % interval)")
    ax.legend(fontsize=7)
    w = table.pivot(index="variant", columns="wheel", values="rate").loc[t["variant"]]
    for wheel in WHEELS:
        bx.plot(w[wheel], y, "o" if wheel == "all" else ".", label=f"wheel {wheel}")
    bx.axvline(THESIS_RATE, color="k", ls="--", label="thesis 0.0814")
    bx.set_yticks(y, [])
    bx.invert_yaxis()
    bx.set_xlabel("wheel-load reduction rate (P1 - P2) / (P1 + P2)")
    bx.legend(fontsize=7)
    fig.savefig(out / "table_7_1.png", dpi=110)
    plt.close(fig)


def analyse(results: dict, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    table = variants_table(results)
    table.to_csv(out / "variants.csv", index=False)
    record_length_table().to_csv(out / "record_length.csv", index=False)
    figure(table, out)
    show = table[["variant", "wheel", "P1_kN", "P2_kN", "rate", "rate_low", "rate_high",
                  "triples_rate_at_most_thesis", "z_P1", "z_P2"]]  # fmt: skip
    print(show.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="run directories")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    parser.add_argument("--variants", default=",".join(CAMPAIGN.points),
                        help="comma-separated subset")  # fmt: skip
    args, extra = parser.parse_known_args()
    points = run(CAMPAIGN.only(args.variants.split(",")), args.runs, extra)
    analyse(points.results, args.out)
