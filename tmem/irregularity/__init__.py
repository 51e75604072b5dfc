"""Track irregularity: spectra, random profile synthesis, measured profiles (SPEC 6).

Independent of the track model and of the config: it provides profiles ``z(x)`` (m, rail
top raised positive) of the ground coordinate ``x`` (m). :mod:`tmem.build` builds the
configured source from the checked config::

    cfg = tmem.config.checked(tmem.load_config(["irregularity=fra"]))
    source = tmem.build.irregularity_source(cfg.irregularity)
    x, z = tmem.irregularity.sample(source, length=200.0, dx=0.125, seed=0, realisation=3)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmem.errors import ConfigError
from tmem.irregularity import synthesis
from tmem.irregularity.measured import MeasuredProfile
from tmem.irregularity.spectra import (
    COMPONENTS,
    ChineseSpectrum,
    FraSpectrum,
    GermanSpectrum,
    Spectrum,
    TabulatedSpectrum,
)
from tmem.irregularity.synthesis import Profile, bin_powers, record_size, synthesise

__all__ = [
    "COMPONENTS",
    "ChineseSpectrum",
    "FraSpectrum",
    "GermanSpectrum",
    "MeasuredIrregularity",
    "MeasuredProfile",
    "Profile",
    "RandomIrregularity",
    "Spectrum",
    "TabulatedSpectrum",
    "check_dx",
    "sample",
]

#: Finest sample spacing needed: dx <= lambda_min / 8 (SPEC 6).
SAMPLES_PER_WAVELENGTH = 8


def check_dx(dx: float, f_hi: float, key: str = "irregularity.dx") -> float:
    """``dx`` (m) if it resolves the shortest wave of the band (``1 / f_hi``, m)."""
    if not dx > 0 or dx > 1.0 / (SAMPLES_PER_WAVELENGTH * f_hi) * (1 + 1e-9):
        raise ConfigError(
            key,
            dx,
            f"must be in (0, lambda_min / {SAMPLES_PER_WAVELENGTH} = "
            f"{1 / (SAMPLES_PER_WAVELENGTH * f_hi):g}] m",
        )
    return float(dx)


@dataclass(frozen=True)
class RandomIrregularity:
    """Random profiles of ``spectrum`` over ``band = (f_lo, f_hi)`` (1/m), sampled at
    ``dx`` (m), by ``method`` with the bin-power ``rule`` and ``amplitudes`` (SPEC 6).

    A profile covering ``[x0, x0 + length]`` (m) is periodic, of period ``>= length + 1
    m`` (its record, :func:`~tmem.irregularity.synthesis.record_size`)."""

    spectrum: Spectrum
    band: tuple[float, float]
    dx: float
    method: str = "ifft"
    rule: str = "integral"
    amplitudes: str = "fixed"

    def profiles(self, x0: float, length: float, seed: int, realisations) -> list[Profile]:
        """Profiles of several realisations covering ``[x0, x0 + length]`` (m);
        realisation ``i`` depends on ``(seed, i)`` only."""
        realisations = list(realisations)
        if not realisations:
            return []
        _, z = synthesise(
            self.spectrum, self.band, length + 1.0, self.dx, seed, realisations, self.method,
            self.rule, self.amplitudes,
        )  # fmt: skip
        return [Profile(x0, self.dx, zi) for zi in z]

    def _powers(self, length: float) -> tuple[int, np.ndarray]:
        n = record_size(length + 1.0, self.dx, 1.0 / self.band[0])
        return n, bin_powers(self.spectrum, self.band, n, self.dx, self.rule)[1]

    def bins(self, length: float) -> tuple[np.ndarray, np.ndarray]:
        """``(f_k, P_k)`` (1/m, m^2) of the bins of power of a profile covering
        ``length`` m, in ``u``'s order (:mod:`tmem.irregularity.synthesis`)."""
        n, p = self._powers(length)
        k = synthesis.active_bins(p)
        return k / (n * self.dx), p[k]

    def dimension(self, length: float) -> int:
        """Length of the standard-normal vector ``u`` of a profile covering ``length`` m."""
        return synthesis.normal_dimension(self._powers(length)[1], self.amplitudes)

    def normals(self, length: float, seed: int, realisations) -> np.ndarray:
        """``u`` of each realisation (``[len(realisations), dimension]``), from
        ``(seed, i)``: :meth:`from_normals` maps it to the profile :meth:`profiles` gives
        (for ``fixed``, to round-off)."""
        return synthesis.normals(seed, list(realisations), self._powers(length)[1],
                                 self.amplitudes)  # fmt: skip

    def from_normals(self, x0: float, length: float, u) -> list[Profile]:
        """The profiles covering ``[x0, x0 + length]`` (m) of the standard-normal vectors,
        the rows of ``u``."""
        n = self._powers(length)[0]
        z = synthesis.from_normals(self.spectrum, self.band, n, self.dx, u, self.method,
                                   self.rule, self.amplitudes)  # fmt: skip
        return [Profile(x0, self.dx, zi) for zi in z]


@dataclass(frozen=True)
class MeasuredIrregularity:
    """A measured profile, resampled at ``dx`` (m): the same for every realisation."""

    profile: MeasuredProfile
    dx: float

    def profiles(self, x0: float, length: float, seed: int, realisations) -> list[Profile]:
        """The file's profile over ``[x0, x0 + length]`` (m) for each realisation;
        refuses a file that does not cover it."""
        sampled = self.profile.sampled(x0, length, self.dx)
        return [sampled] * len(list(realisations))


def sample(source, length: float, dx: float, seed: int, realisation: int):
    """One realisation ``(x, z)`` (m) of ``source`` sampled at ``dx`` (m): on
    ``[0, N dx)``, ``N = 2^q``, ``N dx >= length`` for a random source or a
    :class:`Spectrum` (its valid band, IFFT, bin-integral rule); from the file's first
    ``x`` for a measured one; zeros for None (smooth rail). A random source keeps its
    method, rule and amplitudes: the profile is the one its ``profiles`` gives on the
    same record."""
    if source is None:
        n = int(np.ceil(length / dx))
        return dx * np.arange(n), np.zeros(n)
    if isinstance(source, MeasuredIrregularity):
        x = source.profile.x[0] + dx * np.arange(int(np.floor(length / dx)) + 1)
        return x, source.profile(x)
    if isinstance(source, Spectrum):
        source = RandomIrregularity(source, source.valid, dx)
    check_dx(dx, source.band[1], "dx")
    x, z = synthesise(
        source.spectrum, source.band, length, dx, seed, [realisation], source.method,
        source.rule, source.amplitudes,
    )  # fmt: skip
    return x, z[0]
