"""Command line: ``python -m tmem.campaign CAMPAIGN.yaml [--runs DIR] [--only A,B]
[--chunks K [hydra/launcher=...]] [overrides]``: run (or resume) a campaign's points
(:mod:`tmem.studies.campaign`) and print its table; ``overrides`` apply to every point
(a smaller window, fewer realisations). In this process by default; with ``--chunks K``
as a Hydra multirun of K jobs, each running a contiguous chunk of the points, on any
launcher (``hydra/launcher=joblib`` in parallel processes, ``submitit_slurm`` on a
cluster), the table gathered from the points' stores at the end: the same table. A
mistake ends with one line, exit status 2."""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from tmem.experiment import USER_ERRORS, interrupted, refuse, show_warning
from tmem.studies.campaign import Campaign, check, run, stored, write_table

#: A multirun's jobs and their spec (the campaign, where it runs, its overrides).
JOBS = ".chunks"


@dataclass
class ChunkJob:
    """One job of a campaign's multirun: chunk ``chunk`` of ``chunks`` of the campaign
    that ``spec`` (a YAML file) describes."""

    spec: str = ""
    chunk: int = 0
    chunks: int = 1


def _spec(path) -> tuple[Campaign, Path, list[str]]:
    data = OmegaConf.to_container(OmegaConf.load(path))
    points = {k: tuple(v) for k, v in data["points"].items()}
    campaign = Campaign(points, tuple(data["common"]), bool(data["reports"]))
    return campaign, Path(data["runs"]), list(data["overrides"])


@hydra.main(config_path=None, config_name="tmem_campaign_chunk", version_base=None)
def chunk_job(cfg) -> None:
    """A multirun job: its chunk of the campaign, run in its process."""
    campaign, runs, overrides = _spec(cfg.spec)
    run(campaign.chunk(cfg.chunk, cfg.chunks), runs, overrides, progress=False, table=False)


def multirun(campaign: Campaign, runs: Path, chunks: int, overrides: list[str]):
    """The campaign as a Hydra multirun of ``chunks`` jobs (``hydra...`` and
    ``hydra/...`` of ``overrides`` go to Hydra); the table of the points' stores."""
    ConfigStore.instance().store(name="tmem_campaign_chunk", node=ChunkJob)
    own = [o for o in overrides if not o.startswith(("hydra.", "hydra/"))]
    spec = runs / JOBS / "spec.yaml"
    spec.parent.mkdir(parents=True, exist_ok=True)
    data = {"points": {k: list(v) for k, v in campaign.points.items()},
            "common": list(campaign.common), "reports": campaign.reports,
            "runs": str(runs.absolute()), "overrides": own}  # fmt: skip
    spec.write_text(OmegaConf.to_yaml(data))
    hydra_args = [o for o in overrides if o.startswith(("hydra.", "hydra/"))]
    argv = sys.argv
    sys.argv = [argv[0], "--multirun", f"spec={spec.absolute()}", f"chunks={chunks}",
                f"chunk=range(0,{chunks})", f"hydra.sweep.dir={(runs / JOBS).absolute()}",
                "hydra.output_subdir=null", "hydra/job_logging=none",
                "hydra/hydra_logging=none", *hydra_args]  # fmt: skip
    try:
        chunk_job()
    finally:
        sys.argv = argv
    points = stored(campaign, runs)
    write_table(runs, points.table)
    return points


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m tmem.campaign", description=__doc__)
    parser.add_argument("campaign", type=Path, help="the campaign's YAML file")
    parser.add_argument("--runs", type=Path, help="where the points run (default: runs/ "
                        "beside the campaign file)")  # fmt: skip
    parser.add_argument("--only", default="", help="comma-separated names of some points")
    parser.add_argument("--chunks", type=int, default=0,
                        help="run as a Hydra multirun of this many jobs")  # fmt: skip
    args, overrides = parser.parse_known_args(argv)
    warnings.showwarning = show_warning
    runs = args.runs or args.campaign.parent / "runs"
    try:
        campaign = Campaign.load(args.campaign)
        if args.only:
            campaign = campaign.only(args.only.split(","))
        if args.chunks:
            own = [o for o in overrides if not o.startswith(("hydra.", "hydra/"))]
            check(campaign, runs, own)  # every point, before a job starts
            table = multirun(campaign, runs, args.chunks, overrides).table
        else:
            table = run(campaign, runs, overrides).table
    except USER_ERRORS as err:
        return refuse(err)
    except KeyboardInterrupt:
        return interrupted("points", runs)
    shown = [c for c in table.columns if not c.endswith(("/std", "/q05", "/q95"))][:12]
    print(table[shown].to_string(index=False))
    print(f"\n{len(table)} points; the table in {runs / 'campaign.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
