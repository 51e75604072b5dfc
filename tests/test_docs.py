"""The documentation holds: every relative link resolves, and every ``python -m tmem...``
command of the README composes (no kernel compile: the config and the scenario gate
only)."""

import itertools
import re
import shlex
from pathlib import Path

import pandas as pd
import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

import tmem
from tmem import studies
from tmem.experiment import first_point
from tmem.report import console_table
from tmem.scenario import Scenario
from tmem.sensitivity import arguments
from tmem.studies.campaign import Campaign
from tmem.studies.sobol import SAMPLE_KEY

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: ``[text](target)`` and ``![alt](target)``, outside code.
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
CODE = re.compile(r"```.*?```|`[^`\n]*`", re.S)
FENCED = re.compile(r"```.*?```", re.S)


def anchors(page: Path) -> set[str]:
    """GitHub's anchors of the page's headings (outside code blocks): lower case, the
    text of inline code kept, punctuation dropped, spaces as hyphens."""
    text = FENCED.sub("", page.read_text())
    heads = re.findall(r"^#+\s+(.*)$", text, re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def links(page: Path):
    for target in LINK.findall(CODE.sub("", page.read_text())):
        if not re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            yield target


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(page):
    targets = list(links(page))
    assert targets or page.name != "README.md"
    for target in targets:
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        assert file.exists(), f"{page.name}: {target} does not exist"
        if anchor and file.suffix == ".md":
            assert anchor in anchors(file), f"{page.name}: {target}: no such heading"


def readme_commands(page: Path = ROOT / "README.md") -> list[list[str]]:
    """The argument lists of every ``python -m tmem.X ...`` in ``page`` (README.md), in
    code blocks or inline code, one per command (``&&`` chains split, comments dropped)."""
    out = []
    for code in CODE.findall(page.read_text()):
        for line in code.strip("`").splitlines():
            for part in line.split("&&"):
                if "python -m tmem." not in part:
                    continue
                words = shlex.split(part, comments=True)
                if words[:2] == ["python", "-m"] and words[2].startswith("tmem."):
                    out.append(words[2:])
    return out


COMMANDS = readme_commands()
#: ... and those of the study kinds' page, which the README's tasks link.
DOC_COMMANDS = readme_commands(ROOT / "docs" / "studies.md")


def grid_points(argv: list[str]) -> list[list[str]]:
    """The config overrides of every grid point of ``python -m tmem.experiment ARGV``: the
    product of the swept values given with ``-m`` and of those a ``+sweep=`` config sets
    (``hydra.sweeper.params``); Hydra's own keys are checked by composing them once."""
    words = [a for a in argv if "=" in a and not a.startswith("-")]
    own = [a for a in words if not a.startswith(("hydra.", "hydra/"))]
    parser = OverridesParser.create()
    hydra_keys = [a for a in words if a.startswith("hydra.")]
    hydra_cfg = tmem.load_config([*first_point(argv), *hydra_keys], hydra=True)
    params = OmegaConf.select(hydra_cfg, "hydra.sweeper.params") or {}
    swept = [f"{k}={v}" for k, v in params.items()]
    axes = []
    for text, o in zip(own + swept, parser.parse_overrides(own + swept)):
        key = o.get_key_element()
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else None
        axes.append([f"{key}={v}" for v in values] if values else [text])
    return [list(point) for point in itertools.product(*axes)]


def test_the_readme_shows_every_command():
    shown = {argv[0] for argv in COMMANDS}
    assert shown == {"tmem.experiment", "tmem.sensitivity", "tmem.summarise", "tmem.campaign"}


@pytest.mark.parametrize("argv", COMMANDS + DOC_COMMANDS, ids=" ".join)
def test_readme_command_composes(argv):
    module, args = argv[0], argv[1:]
    if module == "tmem.summarise":
        # RUN_DIR, or --merge OUT SHARD_DIR SHARD_DIR ... (tmem.summarise's usage).
        one_run = len(args) == 1 and not args[0].startswith("-")
        assert one_run or (args[0] == "--merge" and len(args) >= 3), args
        return
    if module == "tmem.campaign":
        # CAMPAIGN.yaml [--runs DIR] [overrides]: every point composes and passes the gate.
        campaign = Campaign.load(ROOT / args[0])
        extra = [a for a in args[1:] if "=" in a and not a.startswith("-")]
        for name in campaign.points:
            studies.scenario(tmem.load_config(campaign.overrides(name, extra)))
        return
    if module == "tmem.sensitivity":
        args = arguments(args)  # the multirun over the design's samples
        sweep = next(a for a in args if a.startswith(f"{SAMPLE_KEY}="))
        n = int(re.fullmatch(rf"{SAMPLE_KEY}=range\(0,(\d+)\)", sweep).group(1))
        # The first and the last sample: every other sets the same keys to values inside
        # the same ranges, which the design checks itself (tests/test_sobol.py).
        args = [a for a in args if a != sweep] + [f"{SAMPLE_KEY}=0,{n - 1}"]
    points = grid_points(args)
    assert points
    for point in points:
        Scenario.from_config(tmem.load_config(point))


def test_the_quickstart_table_is_the_one_the_program_prints():
    """The Quickstart's table, rebuilt from its own numbers by the console's writer, is
    the same text: the columns, each metric's unit, the layout."""
    block = next(c for c in CODE.findall((ROOT / "README.md").read_text())
                 if c.strip("`\n").startswith("metric"))  # fmt: skip
    lines = block.strip("`\n").split("\n\n")[0].splitlines()
    rows = []
    for line in lines[1:]:
        name, _, mean, interval = re.fullmatch(r"(\S+)\s+(\S+)\s+(\S+)\s+\[(.*)\]", line).groups()
        low, high = (float(x) for x in interval.split(", "))
        rows.append({"metric": name, "mean": float(mean), "ci_low": low, "ci_high": high})
    assert console_table(pd.DataFrame(rows), 0.95).splitlines() == lines


def test_no_page_claims_more_of_a_merge_than_it_gives():
    """A merge of shards gives one run's files bit for bit but two: the batch files and
    the recording's bytes (tests/test_study.py::test_two_shards_merged_hold_one_runs_results).
    The README said "the same files, bit for bit"; no page says it now."""
    for page in [*PAGES, ROOT / "experiments" / "README.md"]:
        text = " ".join(page.read_text().split())
        assert "same files, bit for bit" not in text, page.name
