"""Command line: ``python -m tmem.experiment [hydra overrides]``.

Runs the configured study (``n_realisations`` realisations, in batches, stored in the
Hydra run directory as they finish; rerunning with the same ``hydra.run.dir`` resumes)
and prints the SPEC 7 metrics: mean and 95 % confidence interval. A user mistake ends
with a one-line message and exit status 2.
"""

from __future__ import annotations

import re
import sys
import warnings
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigTypeError, OmegaConfBaseException

import tmem
from tmem import studies
from tmem.config import register
from tmem.errors import TmemError, TmemWarning
from tmem.grid import grid_point
from tmem.scenario import Scenario
from tmem.store import check_writable

#: Hydra's flags that print something instead of running a study.
INFO_FLAGS = ("--cfg", "-c", "--info", "-i", "--help", "-h", "--hydra-help", "--resolve",
              "--shell-completion", "-sc")  # fmt: skip
#: Run directories that existed before this command (a refused run leaves them).
EXISTED: set[str] = set()
#: The scenario the pre-check built, by its config, for the job that runs the same one.
CHECKED: dict[str, Scenario] = {}


@hydra.main(config_path=str(tmem.CONFIG_DIR), config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    run_dir = hc.runtime.output_dir
    kind = studies.of(cfg)
    try:
        point = grid_point(list(hc.overrides.task), cfg)
        scenario = CHECKED.get(OmegaConf.to_yaml(cfg)) or kind.scenario(cfg)
        result = kind.run(scenario, run_dir, point)
    except TmemError as err:
        # Hydra made the run directory; a refused run leaves none behind.
        if str(Path(run_dir).absolute()) not in EXISTED and not any(Path(run_dir).iterdir()):
            Path(run_dir).rmdir()
        print(f"tmem: error: {err}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        sys.exit(interrupted(kind.UNIT, run_dir))
    print(result.lines(run_dir))


def interrupted(unit: str, where) -> int:
    """Say in one line on stderr that Ctrl-C stopped a command whose finished ``unit``
    (batches, levels, points, samples) are stored in ``where``; the exit status, 130."""
    print(f"\ntmem: interrupted; the finished {unit} are stored in {where}: rerun the same "
          "command to resume", file=sys.stderr)  # fmt: skip
    return 130


def show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings of tmem as one line on stderr; others as Python shows them."""
    if issubclass(category, TmemWarning):
        print(f"tmem: warning: {message}", file=sys.stderr)
    else:
        _show_warning(message, category, filename, lineno, file, line)


_show_warning = warnings.showwarning


def one_line(err: Exception) -> str:
    """A composition error of Hydra/OmegaConf folded onto one line, with its cause, without
    Hydra's search path and the schema entries it lists as options."""
    parts = [str(err)]
    if err.__cause__ is not None:
        parts.append(str(err.__cause__))
    text = " ".join(" ".join(p.split("Config search path")[0].split()) for p in parts)
    text = re.sub(r"\s*\w+_schema\b", "", text)
    return re.sub(r"\s*full_key:.*", "", text)


#: The errors of a user's mistake: said in one line, exit status 2 (:func:`refuse`).
USER_ERRORS = (TmemError, HydraException, OmegaConfBaseException)


def refuse(err: Exception) -> int:
    """Say a user's mistake (one of USER_ERRORS) in one line on stderr, an unknown key
    with the keys valid at its level; returns the exit status, 2."""
    if isinstance(err, TmemError):
        text = str(err)
    else:
        text = one_line(err)
        text += valid_keys(text)
        if isinstance(err.__cause__, ConfigTypeError):  # a mapping merged into a list
            text += ("; a key holding a list takes a mapping (or the reverse) only after "
                     "it is set to null, e.g. sensitivity.parameters={track.pad.k:null} "
                     "before a law for track.pad.k")  # fmt: skip
    print(f"tmem: error: {text}", file=sys.stderr)
    return 2


def valid_keys(text: str) -> str:
    """For an unknown key in ``text`` (Hydra's message), the keys valid at its level."""
    m = re.search(r"Could not override '([\w.]+)'", text)
    if not m:
        return ""
    parent = m.group(1).rpartition(".")[0]
    node = tmem.load_config([])
    node = OmegaConf.select(node, parent) if parent else node
    if not isinstance(node, DictConfig):
        return ""
    return f"; valid keys of {parent or 'the config'}: {', '.join(map(str, node.keys()))}"


def first_point(argv: list[str]) -> list[str]:
    """The config overrides of ``argv`` with each sweep (``a,b``, ``range()``...) reduced
    to its first value: one grid point to check before a multirun starts."""
    # Overrides have "=" (or are deletions, "~key"); other words are values of Hydra's
    # flags (--cfg job, --info defaults) and Hydra's own keys are left to Hydra.
    overrides = [a for a in argv if ("=" in a or a.startswith("~"))
                 and not a.startswith(("-", "hydra."))]  # fmt: skip
    out = []
    for text, o in zip(overrides, OverridesParser.create().parse_overrides(overrides)):
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()))
            text = f"{o.get_key_element()}={first}"
        out.append(text)
    return out


def run_directory(argv: list[str], overrides: list[str]) -> tuple[str, str]:
    """``(key, path)`` of the directory Hydra will create: ``hydra.sweep.dir`` for a
    multirun (``-m``, or a ``+sweep=`` that sets it), else ``hydra.run.dir``."""
    from hydra.core.utils import setup_globals

    setup_globals()  # Hydra's ${now:...} in the default directories
    keys = ("hydra.run.dir=", "hydra.sweep.dir=", "hydra.mode=")
    cfg = tmem.load_config([*overrides, *(a for a in argv if a.startswith(keys))], hydra=True)
    multirun = "-m" in argv or "--multirun" in argv or cfg.hydra.mode == RunMode.MULTIRUN
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    return key, str(OmegaConf.select(cfg, key))


def check_overrides(argv: list[str]) -> None:
    """Compose and check the config once before Hydra starts, so that a bad override
    (unknown key, wrong type, unknown group option) or a refused study (a value out of
    range, an irregularity file, the run directory, the size of the study) is reported in
    one line, exit status 2, with nothing written. A multirun is checked at the first
    value of each swept key."""
    overrides = first_point(argv)
    try:
        cfg = tmem.load_config(overrides)
    except USER_ERRORS as err:  # (a TmemError: a study's key without its study)
        sys.exit(refuse(err))
    if any(a in INFO_FLAGS for a in argv):
        return
    try:
        key, run_dir = run_directory(argv, overrides)
        check_writable(run_dir, key)
        # A sweep's jobs check their own directories (a +sweep= grid is not in argv).
        kind = studies.of(cfg)
        scenario = kind.scenario(cfg)
        kind.check(scenario, run_dir, grid_point(overrides, cfg))
        CHECKED[OmegaConf.to_yaml(cfg)] = scenario
    except TmemError as err:
        sys.exit(refuse(err))
    if Path(run_dir).exists():
        EXISTED.add(str(Path(run_dir).absolute()))


def cli(argv: list[str]) -> None:
    """Run ``python -m tmem.experiment ARGV``: check the overrides, then let Hydra run."""
    register()
    warnings.showwarning = show_warning
    sys.argv = [sys.argv[0], *argv]
    check_overrides(argv)
    main()


if __name__ == "__main__":
    cli(sys.argv[1:])
