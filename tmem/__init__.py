"""tmem: Monte Carlo moving-element simulation of high-speed trains on slab track.

Public API::

    cfg = tmem.load_config(["speed_kmh=250", "track.subgrade.k=40e6"])
    result = tmem.simulate(cfg, realisation=0)   # or tmem.Scenario.from_config(cfg)
    result.metrics["contact_force_max"], result.profile("rail")
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

from omegaconf import DictConfig

from tmem.result import Result
from tmem.scenario import Scenario

__all__ = ["CONFIG_DIR", "Result", "Scenario", "load_config", "simulate", "simulate_batch"]


def _config_dir() -> Path:
    """``tmem/conf`` in an installed package (the wheel carries the repository's ``conf/``
    there), else the repository's ``conf/`` (a source checkout or an editable install)."""
    here = Path(__file__).resolve().parent
    for d in (here / "conf", here.parent / "conf"):
        if (d / "config.yaml").is_file():
            return d
    raise ImportError(f"tmem: no conf/config.yaml in {here} or beside it: reinstall tmem")


#: The package's Hydra configuration directory.
CONFIG_DIR = _config_dir()


def load_config(overrides: list[str] | None = None, hydra: bool = False) -> DictConfig:
    """Compose the package's Hydra config with command-line style ``overrides``
    (``hydra``: keep Hydra's own node, ``cfg.hydra``).

    Hydra composes the config groups and then sets the plain values (``key=value`` of a
    key that is not a group) on the result, in order; so a config that differs from one
    composed before only in such values (a campaign's points, a design's samples) is a
    copy of that one with its values set by Hydra's own code, not composed again
    (0.2 s each)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import ConfigCompositionException

    from tmem.config import register

    register()
    overrides = list(overrides or [])
    check_study_keys(overrides)
    if hydra:  # Hydra's node holds the run's own (the working directory, the overrides)
        return _compose(overrides, hydra)
    parsed = OverridesParser.create().parse_overrides(overrides)
    plain = [o for o in parsed if _plain_value(o)]
    cfg = copy.deepcopy(_composed(tuple(o.input_line for o in parsed if not _plain_value(o))))
    try:
        ConfigLoaderImpl._apply_overrides_to_config(plain, cfg)
    except ConfigCompositionException:  # the error composing would give, in its words
        return _compose(overrides, hydra)
    return cfg


def _plain_value(override) -> bool:
    """Whether an override sets a value of a key that exists (``key=value``, not a config
    group, a sweep, an addition or a deletion)."""
    key = override.key_or_group
    group = key.startswith("hydra") or (CONFIG_DIR / key.replace(".", "/")).is_dir()
    special = override.is_add() or override.is_force_add() or override.is_delete()
    return not (group or special or override.is_sweep_override() or override.package is not None)


@functools.lru_cache(maxsize=8)
def _composed(overrides: tuple[str, ...]) -> DictConfig:
    """The config Hydra composes, kept for the next call with these ``overrides`` (its
    callers copy it)."""
    return _compose(list(overrides), False)


def _compose(overrides: list[str], hydra: bool) -> DictConfig:
    """The config Hydra composes with ``overrides``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    # Inside a Hydra app's job (a campaign's chunk, a user's own app) Hydra is initialised
    # for that app: compose tmem's config in a context of its own, then give it back.
    running = GlobalHydra.instance().hydra if GlobalHydra.instance().is_initialized() else None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            return compose(config_name="config", overrides=overrides, return_hydra_config=hydra)
    finally:
        if running is not None:
            GlobalHydra.instance().initialize(running)


@functools.cache
def study_sections() -> dict[str, str]:
    """The config sections a study option sets (``conf/study/NAME.yaml``) that are null
    without it, each with the option's name: ``{"rare_event": "rare_event", ...}``."""
    from omegaconf import OmegaConf

    base = OmegaConf.load(CONFIG_DIR / "config.yaml")
    sections = {}
    for path in sorted((CONFIG_DIR / "study").glob("*.yaml")):
        for key in OmegaConf.load(path):
            if key in base and base[key] is None:
                sections[key] = path.stem
    return sections


def check_study_keys(overrides: list[str]) -> None:
    """Refuse a key of a study's section, or the section given whole, without its study
    (``rare_event.p0=0.2`` or ``rare_event={p0:0.2}`` with no ``+study=rare_event``): a
    :class:`~tmem.errors.ConfigError` that names the ``+study=`` it needs."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from tmem.errors import ConfigError

    parsed = OverridesParser.create().parse_overrides(overrides)
    studies = {o.value() for o in parsed if o.get_key_element().lstrip("+~") == "study"}
    sections = study_sections()
    for o in parsed:
        key = o.get_key_element().lstrip("+~")
        study = sections.get(key.split(".")[0])
        whole = key in sections and not o.is_delete() and o.value() not in (None, "null")
        if study is not None and (key not in sections or whole) and study not in studies:
            raise ConfigError(
                key,
                o.value(),
                f"{'the section' if whole else 'a key'} of the {study} study: "
                f"add +study={study} to set it",
            )


def simulate(cfg: DictConfig | Scenario, realisation: int = 0, irregularity=None) -> Result:
    """Simulate one realisation of the configured scenario with the configured engine.

    ``cfg``: a composed config or a :class:`Scenario` built from one. ``irregularity``: a
    callable ``z(x)`` (m, rail top raised positive) of the ground coordinate ``x`` (m),
    overriding the configured irregularity (reference engine only for arbitrary
    callables; the batched engine takes sampled profiles). ``realisation`` selects the
    random stream ``(cfg.seed, realisation)``, with its own values of any uncertain key.
    """
    from tmem.parameters import lane_models
    from tmem.study import batched_engine, check_physical, newton_keys, reference_engine

    scenario = _scenario(cfg)
    if irregularity is None:
        irregularity = scenario.profile(realisation)
    own = scenario.parameters(scenario.stream({}), [realisation])
    models = None if own is None else lane_models(scenario, own, 1)
    with newton_keys(scenario.solver):
        if scenario.engine == "reference" or not _is_sampled(irregularity):
            engine = reference_engine(scenario, None if models is None else models[0])
            result = engine.run(irregularity)
        else:
            engine = batched_engine(scenario, 1, [realisation], irregularity, models)
            result = engine.run([realisation], [irregularity]).records[realisation]
    check_physical(scenario, [realisation], [result.metrics], own)
    return result


def simulate_batch(cfg: DictConfig | Scenario, realisations, parameters=None):
    """Metrics of any number of realisations with the configured engine (SPEC 7 names),
    and the full Results of those listed in ``record``: a
    :class:`~tmem.solve.batched.BatchOutput`, in ``solver.batch_size`` batches.
    Realisation ``i`` uses the profile of ``(seed, i)`` (with common random numbers;
    see :func:`tmem.grid.stream_seed`); its numbers do not depend on the rest of the
    batch. ``parameters``: a pandas DataFrame, one row per realisation, of its own values
    of keys of :data:`tmem.config.PER_LANE_KEYS` (columns named by the key, e.g.
    ``track.subgrade.k``, SI); realisation ``i`` then gives what ``cfg`` with its row's
    values gives it."""
    from tmem.parameters import lane_models
    from tmem.study import BatchRunner

    scenario = _scenario(cfg)
    realisations = [int(r) for r in realisations]
    if parameters is not None and scenario.uncertain:
        from tmem.errors import ConfigError

        keys = ", ".join(u.key for u in scenario.uncertain)
        both = f"the config draws {keys} (uncertain): give one or the other"
        raise ConfigError("parameters", list(parameters.columns), both)
    models = None if parameters is None else lane_models(scenario, parameters, len(realisations))
    size = max(min(scenario.solver.batch_size, len(realisations)), 1)
    return BatchRunner(scenario, size).run_all(realisations, models)


def _scenario(cfg) -> Scenario:
    from tmem import studies

    return cfg if isinstance(cfg, Scenario) else studies.scenario(cfg)


def _is_sampled(profile) -> bool:
    from tmem.irregularity import Profile

    return profile is None or isinstance(profile, Profile)
