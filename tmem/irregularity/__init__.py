"""Track irregularity: spectra, random profile synthesis, measured profiles (SPEC 6).

Independent of the track model: it only provides profiles ``z(x)`` (m, rail top raised
positive) of the ground coordinate ``x`` (m).

    x, z = tmem.irregularity.sample(cfg, length=200.0, dx=0.125, seed=0, realisation=3)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tmem.errors import ConfigError
from tmem.irregularity.measured import MeasuredProfile
from tmem.irregularity.spectra import (
    COMPONENTS,
    ChineseSpectrum,
    FraSpectrum,
    GermanSpectrum,
    Spectrum,
    TabulatedSpectrum,
)
from tmem.irregularity.synthesis import METHODS, RULES, Profile, synthesise

__all__ = ["TYPES", "MeasuredProfile", "Profile", "Spectrum", "sample", "source", "profiles"]

TYPES = ("none", "chinese", "german_low", "german_high", "fra", "tabulated", "measured")
#: Finest sample spacing needed: dx <= lambda_min / 8 (SPEC 6).
SAMPLES_PER_WAVELENGTH = 8


def _node(cfg):
    """The ``irregularity`` node of a full config, or the node itself."""
    return cfg.irregularity if "irregularity" in cfg else cfg


def source(cfg):
    """The configured spectrum, a :class:`MeasuredProfile`, or None for ``none``."""
    irr = _node(cfg)
    kind = irr.type
    if kind not in TYPES:
        raise ConfigError("irregularity.type", kind, f"must be one of {', '.join(TYPES)}")
    if kind == "none":
        return None
    if kind in ("tabulated", "measured"):
        if not irr.path:
            raise ConfigError("irregularity.path", irr.path, "a CSV file is required")
        if not Path(irr.path).is_file():
            raise ConfigError("irregularity.path", irr.path, "file not found")
        reader = TabulatedSpectrum if kind == "tabulated" else MeasuredProfile
        return reader.from_csv(irr.path)
    if irr.component not in COMPONENTS:
        raise ConfigError(
            "irregularity.component", irr.component, f"must be one of {', '.join(COMPONENTS)}"
        )
    if kind == "chinese":
        if not 0.0 < irr.percentile < 100.0:
            raise ConfigError("irregularity.percentile", irr.percentile, "must be in (0, 100) %")
        return ChineseSpectrum.create(irr.component, float(irr.percentile))
    if kind == "fra":
        if irr.track_class not in range(1, 7):
            raise ConfigError("irregularity.track_class", irr.track_class, "must be 1..6")
        if irr.component not in ("vertical", "alignment"):
            raise ConfigError(
                "irregularity.component", irr.component, "FRA spectra: vertical or alignment"
            )
        return FraSpectrum.create(int(irr.track_class), irr.component)
    return GermanSpectrum.create(kind.split("_")[1], irr.component)


def band(cfg, spectrum: Spectrum) -> tuple[float, float]:
    """Configured band ``irregularity.band = [lambda_min, lambda_max]`` (m) as spatial
    frequencies ``(f_lo, f_hi)`` (1/m), checked against the spectrum's validity."""
    irr = _node(cfg)
    lam = list(irr.band)
    if len(lam) != 2 or not 0 < lam[0] < lam[1]:
        raise ConfigError(
            "irregularity.band", lam, "must be [lambda_min, lambda_max] m, 0 < min < max"
        )
    f_lo, f_hi = 1.0 / lam[1], 1.0 / lam[0]
    v_lo, v_hi = spectrum.valid
    if f_lo < v_lo * (1 - 1e-9) or f_hi > v_hi * (1 + 1e-9):
        raise ConfigError(
            "irregularity.band",
            lam,
            f"{spectrum.name} is valid for wavelengths {1 / v_hi:g}-{1 / v_lo:g} m",
        )
    return f_lo, f_hi


def _settings(cfg):
    irr = _node(cfg)
    if irr.method not in METHODS:
        raise ConfigError("irregularity.method", irr.method, f"must be one of {', '.join(METHODS)}")
    if irr.rule not in RULES:
        raise ConfigError("irregularity.rule", irr.rule, f"must be one of {', '.join(RULES)}")
    return irr.method, irr.rule


def check_dx(dx: float, f_hi: float) -> float:
    if not dx > 0 or dx > 1.0 / (SAMPLES_PER_WAVELENGTH * f_hi) * (1 + 1e-9):
        raise ConfigError(
            "irregularity.dx",
            dx,
            f"must be in (0, lambda_min / {SAMPLES_PER_WAVELENGTH} = "
            f"{1 / (SAMPLES_PER_WAVELENGTH * f_hi):g}] m",
        )
    return float(dx)


def profiles(cfg, length: float, seed: int, realisations, x0: float = 0.0) -> list:
    """Profiles ``z(x)`` (:class:`Profile`) of several realisations covering
    ``[x0, x0 + length]`` (m), sampled at ``irregularity.dx``.

    Random spectra give periodic profiles of period ``>= length + 1 m``; a measured
    profile is the same for every realisation (resampled from its file, see
    :meth:`MeasuredProfile.sampled`); ``none`` gives Nones.
    """
    src = source(cfg)
    realisations = list(np.atleast_1d(realisations))
    if src is None:
        return [None] * len(realisations)
    dx = float(_node(cfg).dx)
    if isinstance(src, MeasuredProfile):
        if not dx > 0:
            raise ConfigError("irregularity.dx", dx, "must be > 0 (m)")
        return [src.sampled(x0, length, dx)] * len(realisations)
    f_band = band(cfg, src)
    method, rule = _settings(cfg)
    dx = check_dx(dx, f_band[1])
    _, z = synthesise(src, f_band, length + 1.0, dx, seed, realisations, method, rule)
    return [Profile(x0, dx, zi) for zi in z]


def sample(cfg_or_spectrum, length: float, dx: float, seed: int, realisation: int):
    """One realisation ``(x, z)`` (m) on ``[0, N dx)``, ``N = 2^q``, ``N dx >= length``.

    ``cfg_or_spectrum``: a config (full or its ``irregularity`` node; its band, method and
    rule apply, ``dx`` is the argument) or a :class:`Spectrum` (its valid band, IFFT,
    bin-integral rule). A measured profile is returned on ``x = x_first + i dx``.
    """
    if isinstance(cfg_or_spectrum, Spectrum):
        spec, f_band, method, rule = cfg_or_spectrum, cfg_or_spectrum.valid, "ifft", "integral"
    else:
        spec = source(cfg_or_spectrum)
        if spec is None:
            n = int(np.ceil(length / dx))
            return dx * np.arange(n), np.zeros(n)
        if isinstance(spec, MeasuredProfile):
            x = spec.x[0] + dx * np.arange(int(np.floor(length / dx)) + 1)
            return x, spec(x)
        f_band = band(cfg_or_spectrum, spec)
        method, rule = _settings(cfg_or_spectrum)
    check_dx(dx, f_band[1])
    x, z = synthesise(spec, f_band, length, dx, seed, [realisation], method, rule)
    return x, z[0]
