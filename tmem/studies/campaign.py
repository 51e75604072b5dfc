"""A campaign: named points, each a study of any kind given by its overrides, declared as
data and run in one process.

A campaign file (YAML, beside the experiment that owns it)::

    common: [record=[], frames=0]       # overrides of every point (optional)
    points:                             # name -> the point's own overrides, in order
      default: []
      band_4: [irregularity.band=[4,200]]

:func:`run` checks every point first (its config, its run directory), then runs them
one after another into ``RUNS/NAME`` (each a run directory like ``python -m
tmem.experiment``'s), with one progress bar over the points beside the current point's
own. The engine is reused wherever the compiled shape is the same
(:func:`tmem.study.batched_engine`), and consecutive points of a kind that runs points
together (``run_together``: a Sobol design's samples) share its batches. A point whose
stored result has the point's config is read back, not run; an unfinished one resumes
where its kind resumes (batches, levels). Each point's seconds of run time, summed over
the invocations that computed it (a group's shared equally), are kept in
``RUNS/NAME/timing.yaml``. The result is one tidy table, a row per point: ``point``,
``overrides``, ``kind``, ``seconds`` and the kind's row (each metric's statistics as
``<metric>/<statistic>``, or the rare-event answer), beside each point's result object
(:class:`Points`); ``RUNS/campaign.csv`` holds the rows of every point run
into ``RUNS``.
"""

from __future__ import annotations

import argparse
import re
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf
from tqdm import tqdm

from tmem.errors import ConfigError, TmemError
from tmem.store import atomic_write, check_writable, read_config
from tmem.store import without as config_without

#: A point's run time, summed over the invocations that computed it.
TIMING = "timing.yaml"
#: A point's name: one plain folder name under the runs directory (a campaign file is
#: data that people share: ``../x``, ``/tmp/x`` or ``a/b`` would write outside it).
POINT_NAME = re.compile(r"[A-Za-z0-9._-]+")


def check_point_name(name: str) -> None:
    """Refuse a point's name that is not one plain folder name: letters, digits, ``-``,
    ``_`` and ``.``, not ``.`` or ``..``."""
    if not POINT_NAME.fullmatch(name) or name in (".", ".."):
        raise ConfigError(
            "points",
            name,
            "a point's name must be one folder name of letters, digits, "
            "'-', '_' and '.' (not '.' or '..'): it names the point's run directory",
        )


def _check_overrides(key: str, overrides) -> None:
    """Refuse Hydra's own keys among a point's (or every point's) overrides: a point runs
    in ``RUNS/NAME`` with Hydra's defaults, so they would be silently ignored."""
    for o in overrides:
        if o.lstrip("+~").startswith(("hydra.", "hydra/")):
            raise ConfigError(key, o, "a point runs in RUNS/NAME with Hydra's defaults: "
                              "Hydra's own keys have no effect there, leave them out")  # fmt: skip


@dataclass(frozen=True)
class Campaign:
    """Named points (name -> overrides), in order, and the ``common`` overrides of all
    of them (first: a point's own override wins); ``reports``: each point writes its
    report and recording (an experiment whose analysis reads only the points' results
    may leave them out)."""

    points: dict
    common: tuple[str, ...] = ()
    reports: bool = True

    def __post_init__(self):
        _check_overrides("common", self.common)
        for name, overrides in self.points.items():
            check_point_name(name)
            _check_overrides(f"points.{name}", overrides)

    @classmethod
    def load(cls, path) -> Campaign:
        """The campaign of a YAML file (``common``, ``points``, ``reports``)."""
        path = Path(path)
        if not path.is_file():
            raise TmemError(f"{path}: no such campaign file")
        try:
            data = OmegaConf.to_container(OmegaConf.load(path))
        except Exception as err:  # YAML's own errors: say where, in one line
            where = " ".join(str(err).split())
            raise TmemError(f"{path}: not a campaign's YAML ({where}); quote an override "
                            'that holds brackets, e.g. "record=[]"') from None  # fmt: skip
        unknown = set(data) - {"common", "points", "reports"}
        if unknown or not isinstance(data.get("points"), dict) or not data["points"]:
            raise TmemError(
                f"{path}: a campaign is `common:` (a list of overrides), `points:` "
                "(name -> a list of overrides, at least one) and `reports:` (true or false)"
            )
        for name, overrides in data["points"].items():
            if not isinstance(overrides, list):
                raise TmemError(f"{path}: point {name}: its overrides must be a list")
        if not isinstance(data.get("common") or [], list):
            raise TmemError(f"{path}: common: {data['common']!r} must be a list of overrides, "
                            'e.g. common: [n_realisations=16, "record=[]"]')  # fmt: skip
        points = {str(k): tuple(str(o) for o in v) for k, v in data["points"].items()}
        reports = data.get("reports", True)
        if not isinstance(reports, bool):
            raise TmemError(f"{path}: reports: {reports!r} must be true or false")
        return cls(points, tuple(str(o) for o in data.get("common") or ()), reports)

    def only(self, names) -> Campaign:
        """The campaign of the points ``names`` (in the campaign's order)."""
        unknown = [n for n in names if n not in self.points]
        if unknown:
            raise ConfigError("points", unknown, f"each must be one of {', '.join(self.points)}")
        return self._of([k for k in self.points if k in names])

    def chunk(self, index: int, chunks: int) -> Campaign:
        """The ``index``-th of ``chunks`` contiguous parts of the points, in order (a job
        of a multirun runs one; the last parts are empty where there are fewer points)."""
        names = list(self.points)
        size = -(-len(names) // chunks)
        return self._of(names[index * size : (index + 1) * size])

    def _of(self, names) -> Campaign:
        return Campaign({k: self.points[k] for k in names}, self.common, self.reports)

    def overrides(self, name: str, extra=()) -> list[str]:
        """A point's overrides: the common ones, its own, then ``extra``."""
        return [*self.common, *self.points[name], *extra]


@dataclass(frozen=True)
class Points:
    """A campaign's outcome: the tidy ``table`` (a row per point) and each point's
    result object by name (a :class:`~tmem.studies.plain.Summary`, a
    :class:`~tmem.studies.rare_event.Result`, ...)."""

    table: pd.DataFrame
    results: dict


def sweep_points(name: str, overrides=()) -> tuple[str, dict]:
    """``(key, points)`` of the one-key sweep ``conf/sweep/NAME.yaml`` as a campaign's
    points: ``NAME_VALUE`` -> ``(*overrides, key=VALUE)``, in the sweep's order."""
    import tmem

    params = OmegaConf.to_container(
        tmem.load_config([f"+sweep={name}"], hydra=True).hydra.sweeper.params
    )
    if len(params) != 1:
        raise TmemError(f"sweep {name}: {len(params)} swept keys; a campaign takes one")
    ((key, values),) = params.items()
    values = str(values).split(",")
    return key, {f"{name}_{v}": (*overrides, f"{key}={v}") for v in values}


def run(campaign: Campaign, runs, extra=(), progress: bool = True, table: bool = True) -> Points:
    """Run (or resume) every point of ``campaign`` into ``runs/NAME``; returns the table
    and the points' results (with ``table``, the rows also into ``runs/campaign.csv``; a
    multirun's jobs leave that to its end). ``extra``: overrides after every point's (a
    smaller window, fewer realisations)."""
    runs = Path(runs)
    planned, results = _checked(campaign, runs, extra)
    bar = tqdm(total=len(planned), initial=sum(r is not None for r in results.values()),
               desc="campaign", unit="point", disable=not progress)  # fmt: skip
    with bar:
        for kind, names in _groups(planned, [k for k, r in results.items() if r is None]):
            bar.set_postfix_str(names[0] if len(names) == 1 else f"{names[0]}..{names[-1]}")
            items = [(planned[name][1], runs / name) for name in names]
            start = time.monotonic()
            if len(names) == 1:
                done = [kind.run(*items[0], {}, progress=progress, report=campaign.reports)]
            else:
                done = kind.run_together(items, progress=progress, report=campaign.reports)
            seconds = (time.monotonic() - start) / len(names)
            for name, result in zip(names, done):
                _add_seconds(runs / name, seconds)
                results[name] = result
            bar.update(len(names))
    points = _points(campaign, runs, {k: kind for k, (kind, _) in planned.items()}, results)
    if table:
        write_table(runs, points.table)
    return points


def _groups(planned: dict, names: list[str]):
    """``(kind, names)`` of the points ``names`` to run, in order: consecutive points of
    a kind that runs its points together (``run_together``: a Sobol design's samples
    share engine batches) as one group, every other point alone."""
    group = []
    for name in names:
        kind = planned[name][0]
        if group and (kind is not group[0][0] or not hasattr(kind, "run_together")):
            yield group[0][0], [n for _, n in group]
            group = []
        group.append((kind, name))
    if group:
        yield group[0][0], [n for _, n in group]


def write_table(runs, table: pd.DataFrame) -> None:
    """``table``'s rows into ``runs/campaign.csv``, replacing the rows of its points: the
    table of every point run into one directory, by whichever campaigns. A file that
    already holds these rows is left as it is (a finished campaign needs no writing)."""
    path = Path(runs) / "campaign.csv"
    old = ""
    if path.is_file():
        old = path.read_text()
        stored = pd.read_csv(path)
        table = pd.concat([stored[~stored["point"].isin(table["point"])], table],
                          ignore_index=True)  # fmt: skip
    text = table.to_csv(index=False)
    if text != old:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda p: p.write_text(text))


def check(campaign: Campaign, runs, extra=()) -> dict:
    """Every point checked (its config, the gate, its run directory) before any runs, a
    mistake at the last point costing nothing; each point's kind and scenario by name."""
    return _checked(campaign, runs, extra)[0]


def _checked(campaign: Campaign, runs, extra) -> tuple[dict, dict]:
    """:func:`check`'s kinds and scenarios, and each point's finished result (None: to
    run). A finished campaign is only read, so only one with points to run needs to
    write in ``runs``."""
    planned = _plan(campaign, extra)
    results = {name: _finished(kind, Path(runs) / name, scenario)
               for name, (kind, scenario) in planned.items()}  # fmt: skip
    if None in results.values():
        check_writable(runs, "--runs")
    for name, (kind, scenario) in planned.items():
        kind.check(scenario, Path(runs) / name, {})
    return planned, results


def stored(campaign: Campaign, runs) -> Points:
    """The points of ``campaign`` that have a result in ``runs``, read back as they were
    stored (their configs are not recomputed, so an analysis needs no overrides); runs
    nothing. What an analysis of a campaign, finished or under way, reads."""
    from tmem import studies

    runs, results, kinds = Path(runs), {}, {}
    for name in campaign.points:
        if (runs / name / "config.yaml").is_file():
            kind = studies.of_run(runs / name)
            result = kind.load(runs / name)
            if result is not None:
                results[name], kinds[name] = result, kind
    return _points(campaign, runs, kinds, results)


def _plan(campaign: Campaign, extra) -> dict:
    """Each point's kind and scenario, by name."""
    import tmem
    from tmem import studies

    planned = {}
    for name in campaign.points:
        cfg = tmem.load_config(campaign.overrides(name, extra))
        kind = studies.of(cfg)
        planned[name] = kind, kind.scenario(cfg)
    return planned


def _points(campaign: Campaign, runs: Path, kinds: dict, results: dict) -> Points:
    """The table of the points with results: point, overrides, kind, seconds, its row."""
    from tmem import studies

    rows = []
    for name, result in results.items():
        kind = kinds[name]
        rows.append({"point": name, "overrides": " ".join(campaign.points[name]),
                     "kind": studies.name(kind), "seconds": _seconds(runs / name),
                     **kind.row(result)})  # fmt: skip
    return Points(pd.DataFrame(rows), results)


def _finished(kind, run_dir: Path, scenario):
    """The stored result of a point that finished with this config, or None."""
    if not (run_dir / "config.yaml").is_file():
        return None
    if read_config(run_dir) != config_without(scenario.config, ("hydra",)):
        return None
    return kind.finished(run_dir, scenario)


def _seconds(run_dir: Path) -> float:
    path = run_dir / TIMING
    return float(OmegaConf.load(path)["seconds"]) if path.is_file() else 0.0


def _add_seconds(run_dir: Path, seconds: float) -> None:
    total = round(_seconds(run_dir) + seconds, 1)
    atomic_write(run_dir / TIMING, lambda p: p.write_text(f"seconds: {total}\n"))


def arguments(description: str, here: Path) -> argparse.ArgumentParser:
    """The command line of an experiment's campaign: ``--runs`` (its points' runs,
    ``here/runs`` by default) and ``--out`` (where its results go, ``here``); the rest of
    the line is overrides after every point's (``parse_known_args``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--runs", type=Path, default=here / "runs", help="the points' runs")
    parser.add_argument("--out", type=Path, default=here, help="where the results go")
    return parser


def write_results(out: Path, lines: list[str]) -> None:
    """An experiment's ``results.md`` (its analysis' ``lines``), printed too."""
    text = "\n".join(lines) + "\n"
    (Path(out) / "results.md").write_text(text)
    print(text, end="")
