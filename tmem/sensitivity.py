"""Command line: ``python -m tmem.sensitivity [overrides]``: a Sobol sensitivity study of
the track parameters (``conf/study/sobol.yaml``, :mod:`tmem.studies.sobol`).

Its samples, ``N (D + 2)`` of them from the config, are the points of a campaign
(:mod:`tmem.studies.campaign`) run in this process into ``hydra.sweep.dir``, a run
directory per sample named by its index, those at one speed sharing engine batches
(each sample's realisations in blocks of their own); every sample is resumable. At the
end the directory gets ``samples.csv``, ``sensitivity.csv`` (first-order and total
indices with intervals) and ``report.md``. Rerun the same command to resume; ``python -m
tmem.summarise SWEEP_DIR`` rebuilds the analysis. With a launcher
(``hydra/launcher=...``) it is instead the multirun ``python -m tmem.experiment
+study=sobol -m sensitivity.sample=range(0,M)``, a job per sample on that launcher, with
the same run directories and analysis.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

import tmem
from tmem.errors import TmemError
from tmem.experiment import (
    INFO_FLAGS,
    USER_ERRORS,
    cli,
    first_point,
    interrupted,
    refuse,
    show_warning,
)
from tmem.store import check_writable
from tmem.studies.campaign import Campaign, run
from tmem.studies.sobol import SAMPLE_KEY, design, gather

STUDY = "+study=sobol"


def n_samples(argv: list[str]) -> int | None:
    """The design's number of samples (None where the config does not compose: the
    experiment's check then says what is wrong, in one line); exits with status 2 on a
    bad design or a sample set by hand, and warns of ``crn=false``."""
    if any(a.startswith((SAMPLE_KEY, f"+{SAMPLE_KEY}")) for a in argv):
        print(f"tmem: error: {SAMPLE_KEY} is set by this command (every sample of the "
              "design); run one sample with python -m tmem.experiment +study=sobol "
              f"{SAMPLE_KEY}=K", file=sys.stderr)  # fmt: skip
        sys.exit(2)
    try:
        cfg = tmem.load_config([STUDY, *first_point(argv)])
    except (HydraException, OmegaConfBaseException):
        return None
    try:
        n = design(cfg).n_samples
    except TmemError as err:
        print(f"tmem: error: {err}", file=sys.stderr)
        sys.exit(2)
    if not cfg.crn:
        print("tmem: warning: crn=false: every sample draws other profiles, so the "
              "irregularity's noise enters the indices (noise_share says how much)",
              file=sys.stderr)  # fmt: skip
    return n


def arguments(argv: list[str]) -> list[str]:
    """The ``tmem.experiment`` arguments of ``python -m tmem.sensitivity ARGV`` as a
    multirun (a launcher named, or Hydra's information flags)."""
    n = n_samples(argv)
    if n is None:
        return [STUDY, *argv]
    if any(a in INFO_FLAGS for a in argv):  # --cfg job and the like: the first sample's
        return [STUDY, f"{SAMPLE_KEY}=0", *argv]
    return ["--multirun", STUDY, f"{SAMPLE_KEY}=range(0,{n})", *argv]


def in_process(argv: list[str]) -> int:
    """Run the design's samples as a campaign in this process; the exit status."""
    warnings.showwarning = show_warning
    runs = None
    try:
        n = n_samples(argv)
        if n is None:
            tmem.load_config([STUDY, *argv])  # raises the composition's error
        runs = Path(tmem.load_config([STUDY, *argv], hydra=True).hydra.sweep.dir)
        check_writable(runs, "hydra.sweep.dir")  # the analysis is written there too
        own = tuple(a for a in argv if not a.startswith(("hydra.", "hydra/")))
        points = {str(k): (f"{SAMPLE_KEY}={k}",) for k in range(n)}
        run(Campaign(points, (STUDY, *own), reports=False), runs)
        print(gather(runs))
    except USER_ERRORS as err:
        return refuse(err)
    except KeyboardInterrupt:
        return interrupted("samples", runs or "hydra.sweep.dir")
    return 0


def main(argv: list[str]) -> int | None:
    if any(a.startswith("hydra/launcher=") or a in INFO_FLAGS for a in argv):
        return cli(arguments(argv))
    return in_process(argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
