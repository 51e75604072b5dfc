"""Study kinds, one module each (docs/architecture.md, "Study kinds"), and the one
registry that dispatches on them.

A kind's module holds its settings (read from its own config section, ``SECTION``; None
for the plain study), ``check`` (everything it refuses before writing), ``run`` (returns
its result object, whose ``lines`` are what the command prints), ``summarise`` (rebuild
a run from what it stored), ``gather`` (the end of a multirun of its jobs) and ``merge``
(runs of one study made apart), with its report and recording; ``scenario`` builds
the scenario a config runs, ``load`` and ``finished`` (its config and size checked by
the caller) read a run's result back and ``row``
gives it as a campaign's columns (:mod:`tmem.studies.campaign`, which runs points of any
kind). A config is of the kind
whose section it sets. Adding a kind: its module, its ``conf/study/NAME.yaml`` and one
line of ``KINDS``.
"""

from __future__ import annotations

from pathlib import Path

from tmem.errors import TmemError
from tmem.store import check_writable, read_config
from tmem.studies import plain, rare_event, sobol
from tmem.studies.sweep import jobs

#: The study kinds by name.
KINDS = {"plain": plain, "sobol": sobol, "rare_event": rare_event}


def of(config):
    """The kind of a config (a composed one, a scenario's ``config`` or a stored one)."""
    for kind in KINDS.values():
        if kind.SECTION is not None and config.get(kind.SECTION) is not None:
            return kind
    return plain


def name(kind) -> str:
    """The registry's name of a kind's module."""
    return next(k for k, v in KINDS.items() if v is kind)


def scenario(cfg):
    """The :class:`~tmem.scenario.Scenario` a composed config runs, built by its kind
    (a Sobol sample sets its parameters first)."""
    return of(cfg).scenario(cfg)


def of_run(run_dir):
    """The kind of the run stored in ``run_dir``."""
    return of(read_config(run_dir))


def gather(sweep_dir, rebuild: bool = False) -> str:
    """The end of a multirun: its jobs gathered by their kind; returns what to print."""
    found = jobs(sweep_dir, "config.yaml")
    if not found:
        raise TmemError(f"{sweep_dir}: no job run directories (*/config.yaml) found")
    return of_run(found[0]).gather(sweep_dir, rebuild)


def summarise(run_dir) -> str:
    """Rebuild what ``run_dir`` holds (a run, or a multirun's jobs); returns what to
    print."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise TmemError(f"RUN_DIR={str(run_dir)!r}: not a directory")
    check_writable(run_dir, "RUN_DIR")  # it rebuilds the summaries, reports, recordings
    if (run_dir / "config.yaml").is_file():
        return of_run(run_dir).summarise(run_dir)
    if jobs(run_dir, "config.yaml"):
        return gather(run_dir, rebuild=True)
    raise TmemError(f"RUN_DIR={str(run_dir)!r}: holds neither a tmem run nor a sweep of runs")


def merge(out, run_dirs) -> str:
    """Merge runs of one study made apart (shards, or rare-event runs of other seeds)
    into ``out``; returns what to print."""
    for d in run_dirs:
        if not (Path(d) / "config.yaml").is_file():
            raise TmemError(f"{d}: not a tmem run directory (no config.yaml)")
    check_writable(out, "OUT")
    return of_run(run_dirs[0]).merge(out, run_dirs)
