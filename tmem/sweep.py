"""The Hydra callback that ends a multirun: the jobs gathered by their study kind
(:func:`tmem.studies.gather`: a sweep's table, a Sobol design's indices, rare-event runs
of other seeds merged)."""

from __future__ import annotations

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from tmem.errors import TmemError


class SweepSummary(Callback):
    """Hydra callback: gather the jobs when a multirun ends."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        from tmem import studies

        try:
            print(studies.gather(config.hydra.sweep.dir))
        except TmemError as err:
            print(f"tmem: the jobs of {config.hydra.sweep.dir} were not gathered: {err}")
