"""The Sobol ranking of the track parameters against the one-at-a-time ranking of the
thesis chapter 7 study (``experiments/thesis_ch7/points.csv``).

Reads the analysis ``python -m tmem.sensitivity`` wrote in its sweep directory, copies it
here (``sensitivity.csv``, ``samples.csv``, ``report.md``, ``figures/``) and writes
``ranking.csv``: per output and parameter the total index ST with its interval, the rank
by ST, and for the outputs the chapter 7 study has, the relative change from the first
to the last point of that parameter's sweep with the others at their defaults, and the
rank by its size.

    python experiments/sensitivity/compare.py                 # reads runs/
    python experiments/sensitivity/compare.py --runs /tmp/sobol --out /tmp/sobol
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
CH7 = HERE.parent / "thesis_ch7" / "points.csv"
#: config key -> thesis symbol
SYMBOLS = {"track.pad.k": "k1", "track.pad.c": "c1", "track.mortar.k": "k2",
           "track.mortar.c": "c2", "track.subgrade.k": "k3", "track.subgrade.c": "c3"}  # fmt: skip
FILES = ("sensitivity.csv", "samples.csv", "report.md")


def one_at_a_time() -> pd.DataFrame:
    """``(metric, parameter) -> change``: the relative change of the mean from the first
    to the last point of each chapter 7 sweep."""
    points = pd.read_csv(CH7).sort_values("value")
    ends = points.groupby(["parameter", "metric"])["estimate"].agg(["first", "last"])
    ends["oat_change"] = ends["last"] / ends["first"] - 1
    return ends["oat_change"].reset_index()


def ranking(idx: pd.DataFrame) -> pd.DataFrame:
    idx = idx.assign(symbol=idx["parameter"].map(SYMBOLS))
    idx["st_rank"] = idx.groupby("output")["ST"].rank(ascending=False).astype(int)
    oat = one_at_a_time().rename(columns={"metric": "output", "parameter": "symbol"})
    out = idx.merge(oat, on=["output", "symbol"], how="left")
    size = out["oat_change"].abs()
    out["oat_rank"] = size.groupby(out["output"]).rank(ascending=False)
    cols = ["output", "symbol", "parameter", "S1", "S1_low", "S1_high", "ST", "ST_low",
            "ST_high", "st_rank", "oat_change", "oat_rank", "noise_share"]  # fmt: skip
    return out[cols].sort_values(["output", "st_rank"], ignore_index=True)


def main(runs: Path, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    if runs.resolve() != out.resolve():
        for name in FILES:
            shutil.copy(runs / name, out / name)
        shutil.copytree(runs / "figures", out / "figures", dirs_exist_ok=True)
    table = ranking(pd.read_csv(out / "sensitivity.csv"))
    table.to_csv(out / "ranking.csv", index=False)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=HERE / "runs", help="the sweep directory")
    parser.add_argument("--out", type=Path, default=HERE, help="where the results go")
    args = parser.parse_args()
    main(args.runs, args.out)
