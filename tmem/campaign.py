"""Command line: ``python -m tmem.campaign CAMPAIGN.yaml [--runs DIR] [--only A,B]
[overrides]``: run (or resume) a campaign's points in this process
(:mod:`tmem.studies.campaign`) and print its table; ``overrides`` apply to every point
(a smaller window, fewer realisations). A mistake ends with one line, exit status 2."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from tmem.errors import TmemError
from tmem.experiment import one_line, show_warning
from tmem.studies.campaign import Campaign, run


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m tmem.campaign", description=__doc__)
    parser.add_argument("campaign", type=Path, help="the campaign's YAML file")
    parser.add_argument("--runs", type=Path, help="where the points run (default: runs/ "
                        "beside the campaign file)")  # fmt: skip
    parser.add_argument("--only", default="", help="comma-separated names of some points")
    args, overrides = parser.parse_known_args(argv)
    warnings.showwarning = show_warning
    try:
        campaign = Campaign.load(args.campaign)
        if args.only:
            campaign = campaign.only(args.only.split(","))
        runs = args.runs or args.campaign.parent / "runs"
        table = run(campaign, runs, overrides).table
    except TmemError as err:
        print(f"tmem: error: {err}", file=sys.stderr)
        return 2
    except (HydraException, OmegaConfBaseException) as err:
        print(f"tmem: error: {one_line(err)}", file=sys.stderr)
        return 2
    shown = [c for c in table.columns if not c.endswith(("/std", "/q05", "/q95"))][:12]
    print(table[shown].to_string(index=False))
    print(f"\n{len(table)} points; the table in {runs / 'campaign.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
