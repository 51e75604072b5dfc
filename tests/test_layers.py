"""The package's import rules (docs/architecture.md): each module imports only the
layers below it, and only the config gate and the entry points read a config."""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "tmem"

#: What each module (or package, by prefix) may import from tmem, lowest layer first.
ALLOWED = {
    "tmem.errors": set(),
    "tmem.stats": set(),
    "tmem.metrics": set(),
    "tmem.grid": set(),
    "tmem.model": {"tmem.model"},
    "tmem.irregularity": {"tmem.errors", "tmem.irregularity"},
    "tmem.result": {"tmem.model"},
    "tmem.solve": {
        "tmem.errors",
        "tmem.model",
        "tmem.metrics",
        "tmem.result",
        "tmem.solve",
        "tmem.irregularity.synthesis",
    },  # fmt: skip
    # The schema: its choices are the lower layers' names (spectra, treads, methods).
    "tmem.config": {"tmem.errors", "tmem.irregularity", "tmem.model"},
    "tmem.store": {"tmem.errors", "tmem.result"},
    "tmem.parameters": {"tmem.config", "tmem.errors", "tmem.model"},
    "tmem.uncertain": {"tmem.config", "tmem.errors"},
    "tmem.build": {
        "tmem.config",
        "tmem.errors",
        "tmem.irregularity",
        "tmem.model",
        "tmem.solve.plan",
    },  # fmt: skip
    "tmem.scenario": {
        "tmem.build",
        "tmem.config",
        "tmem.errors",
        "tmem.grid",
        "tmem.irregularity",
        "tmem.model",
        "tmem.parameters",
        "tmem.solve.plan",
        "tmem.store",
        "tmem.uncertain",
    },  # fmt: skip
    "tmem.report": {"tmem.stats", "tmem.metrics", "tmem.scenario", "tmem.store"},
    "tmem.viz": {"tmem.stats", "tmem.metrics", "tmem.result", "tmem.store"},
    "tmem.study": {
        "tmem.stats",
        "tmem.errors",
        "tmem.irregularity",
        "tmem.metrics",
        "tmem.parameters",
        "tmem.scenario",
        "tmem.store",
        "tmem.solve",
        "tmem.report",
        "tmem.viz",
    },  # fmt: skip
    "tmem.shards": {"tmem.errors", "tmem.store", "tmem.study"},
    "tmem.subset": set(),
    "tmem.mixture": set(),
    "tmem.design_points": {"tmem.mixture"},
    "tmem.studies": {
        "tmem.config",
        "tmem.errors",
        "tmem.irregularity",
        "tmem.metrics",
        "tmem.parameters",
        "tmem.report",
        "tmem.scenario",
        "tmem.shards",
        "tmem.stats",
        "tmem.store",
        "tmem.study",
        "tmem.studies",
        "tmem.subset",
        "tmem.mixture",
        "tmem.design_points",
        "tmem.uncertain",
        "tmem.viz",
    },
    # The Hydra callback that ends a multirun: the registry gathers the jobs.
    "tmem.sweep": {"tmem.errors", "tmem.studies"},
}
#: Entry points: they may import anything.
ENTRY = ("tmem", "tmem.experiment", "tmem.sensitivity", "tmem.summarise", "tmem.campaign")
#: Modules that may import Hydra or OmegaConf (read a config).
CONFIG_READERS = {"tmem", "tmem.experiment", "tmem.sensitivity", "tmem.config", "tmem.scenario",
                  "tmem.studies.sobol", "tmem.studies.campaign", "tmem.grid", "tmem.sweep",
                  "tmem.campaign"}  # fmt: skip


def modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        yield name, ast.parse(path.read_text())


def imports(tree) -> set[str]:
    """Every module ``tree`` imports, at any depth (``from tmem import stats`` is
    ``tmem.stats``)."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            if node.module == "tmem":
                found.update(f"tmem.{a.name}" for a in node.names)
    return found


def within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(f"{p}.") for p in prefixes)


@pytest.mark.parametrize(
    "name, tree", list(modules()), ids=lambda v: v if isinstance(v, str) else ""
)
def test_module_imports_only_lower_layers(name, tree):
    found = imports(tree)
    config = {m for m in found if within(m, ("omegaconf", "hydra"))}
    assert not config or name in CONFIG_READERS, f"{name} reads a config: {sorted(config)}"
    if name in ENTRY:
        return
    rule = max((k for k in ALLOWED if within(name, [k])), key=len)
    own = {m for m in found if m.startswith("tmem.")} - {"tmem"}
    bad = {m for m in own if not within(m, ALLOWED[rule])}
    assert not bad, f"{name} imports {sorted(bad)}; {rule} may import {sorted(ALLOWED[rule])}"


#: Where a study kind may be named: its own modules, the schema, the Sobol command.
KIND_MODULES = ("tmem.studies", "tmem.config", "tmem.sensitivity")
KIND_NAME = re.compile(r"rare_?event|sobol|sensitivity", re.I)


def identifiers(tree) -> list[str]:
    """Names, attributes, imports, definitions and arguments of ``tree`` (not strings)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            out.append(node.id)
        elif isinstance(node, ast.Attribute):
            out.append(node.attr)
        elif isinstance(node, ast.FunctionDef | ast.ClassDef):
            out.append(node.name)
        elif isinstance(node, ast.alias):
            out += [node.name, node.asname or ""]
        elif isinstance(node, ast.arg):
            out.append(node.arg)
        elif isinstance(node, ast.ImportFrom):
            out.append(node.module or "")
    return out


def test_no_module_outside_the_study_kinds_names_one():
    """Only the registry dispatches on a study's kind: elsewhere in tmem no identifier
    (name, attribute, import, definition) names one (at most 3, the issue's bound)."""
    found = {name: [i for i in identifiers(tree) if KIND_NAME.search(i)]
             for name, tree in modules() if not within(name, KIND_MODULES)}  # fmt: skip
    found = {name: ids for name, ids in found.items() if ids}
    assert sum(map(len, found.values())) <= 3, found
