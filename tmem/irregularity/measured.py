"""A measured (deterministic) irregularity profile read from a CSV with columns ``x, z``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tmem.errors import ConfigError, TmemError
from tmem.irregularity.spectra import read_csv_columns
from tmem.irregularity.synthesis import Profile


@dataclass(frozen=True)
class MeasuredProfile:
    """``z(x)`` (m) by linear interpolation of measured points ``x`` (m, increasing)."""

    x: np.ndarray
    z: np.ndarray
    path: str = ""

    @classmethod
    def from_csv(cls, path) -> MeasuredProfile:
        x, z, _ = read_csv_columns(path, ("x", "z"))
        return cls(x, z, str(Path(path)))

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        lo, hi = self.x[0], self.x[-1]
        if np.any(x < lo - 1e-9) or np.any(x > hi + 1e-9):
            raise TmemError(
                f"{self.path}: the run needs the profile on [{x.min():g}, {x.max():g}] m "
                f"but the file covers [{lo:g}, {hi:g}] m"
            )
        return np.interp(x, self.x, self.z)

    def sampled(self, x0: float, length: float, dx: float) -> Profile:
        """The profile as the engines take it: samples at spacing ``dx`` (m) by linear
        interpolation of the file, covering ``[x0, x0 + length]`` (m) and two samples
        beyond each end (the cubic interpolation of :class:`Profile` reads them; there
        the file's end values are repeated). Refuses a file that does not cover the run."""
        lo, hi = self.x[0], self.x[-1]
        if x0 < lo - 1e-9 or x0 + length > hi + 1e-9:
            raise ConfigError(
                "irregularity.path",
                self.path,
                f"covers x = {lo:g}..{hi:g} m but the wheels run over {x0:g}..{x0 + length:g} m "
                "(simulation.x_start, lead_in and travel, and the wheel positions)",
            )
        start = x0 - 2.0 * dx
        x = start + dx * np.arange(int(np.ceil(length / dx)) + 5)
        return Profile(start, dx, np.interp(np.clip(x, lo, hi), self.x, self.z))
