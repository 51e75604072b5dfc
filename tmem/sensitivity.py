"""Command line: ``python -m tmem.sensitivity [hydra overrides]``: a Sobol sensitivity
study of the track parameters (``conf/study/sobol.yaml``, :mod:`tmem.studies.sobol`).

It is the multirun ``python -m tmem.experiment +study=sobol -m
sensitivity.sample=range(0,M)`` with ``M = N (D + 2)`` from the config: one job per sample
of the design, in ``hydra.sweep.dir``, with any launcher (``hydra/launcher=...``), each
job resumable; at the end the sweep directory gets ``samples.csv``, ``sensitivity.csv``
(first-order and total indices with intervals) and ``report.md``. Rerun the same command
to resume; ``python -m tmem.summarise SWEEP_DIR`` rebuilds the analysis.
"""

from __future__ import annotations

import sys

from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

import tmem
from tmem.errors import TmemError
from tmem.experiment import INFO_FLAGS, cli, first_point
from tmem.studies.sobol import SAMPLE_KEY, design

STUDY = "+study=sobol"


def arguments(argv: list[str]) -> list[str]:
    """The ``tmem.experiment`` arguments of ``python -m tmem.sensitivity ARGV``."""
    if any(a.startswith((SAMPLE_KEY, f"+{SAMPLE_KEY}")) for a in argv):
        print(f"tmem: error: {SAMPLE_KEY} is set by this command (every sample of the "
              "design); run one sample with python -m tmem.experiment +study=sobol "
              f"{SAMPLE_KEY}=K", file=sys.stderr)  # fmt: skip
        sys.exit(2)
    try:
        cfg = tmem.load_config([STUDY, *first_point(argv)])
    except (HydraException, OmegaConfBaseException):
        return [STUDY, *argv]  # the experiment's check says what is wrong, in one line
    try:
        n = design(cfg).n_samples
    except TmemError as err:
        print(f"tmem: error: {err}", file=sys.stderr)
        sys.exit(2)
    if not cfg.crn:
        print("tmem: warning: crn=false: every sample draws other profiles, so the "
              "irregularity's noise enters the indices (noise_share says how much)",
              file=sys.stderr)  # fmt: skip
    if any(a in INFO_FLAGS for a in argv):  # --cfg job and the like: the first sample's
        return [STUDY, f"{SAMPLE_KEY}=0", *argv]
    return ["--multirun", STUDY, f"{SAMPLE_KEY}=range(0,{n})", *argv]


if __name__ == "__main__":
    cli(arguments(sys.argv[1:]))
