"""Track irregularity spectra (SPEC 6).

Every spectrum is one-sided in SI units: ``S(f)`` in m^2/(1/m) for the spatial frequency
``f`` in 1/m (cross level of the German spectra: rad^2/(1/m)). ``valid`` is the band of
spatial frequency (1/m) over which the source defines or fits it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tmem.errors import TmemError

COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")


class CsvError(TmemError):
    """A CSV input is missing or malformed; the message names the file and line."""


@dataclass(frozen=True)
class Spectrum:
    """Base: ``S(f)`` (m^2/(1/m)), ``valid = (f_min, f_max)`` (1/m) and a source."""

    name: str
    valid: tuple[float, float]
    source: str

    def S(self, f):  # noqa: N802 - the physics name
        raise NotImplementedError

    def variance(self, f_lo: float, f_hi: float, pieces: int = 512) -> float:
        """``int_{f_lo}^{f_hi} S df`` (m^2): Gauss-Legendre on log-spaced pieces."""
        edges = np.geomspace(f_lo, f_hi, pieces + 1)
        return float(band_powers(self, edges[:-1], edges[1:]).sum())


def band_powers(spectrum: Spectrum, lo: np.ndarray, hi: np.ndarray, points: int = 24):
    """``int_lo^hi S(f) df`` per interval (m^2), Gauss-Legendre in ``log f``.

    ``S f`` is smooth in ``log f`` for every spectrum here except at the kinks of the
    piecewise power laws; for a bin that straddles a kink the error is a few 1e-4 of that
    bin's power, negligible against the total.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    out = np.zeros(lo.shape)
    ok = hi > lo
    if not ok.any():
        return out
    u, w = np.polynomial.legendre.leggauss(points)
    a, b = np.log(lo[ok]), np.log(hi[ok])
    s = 0.5 * (b - a)
    logf = 0.5 * (a + b)[:, None] + s[:, None] * u[None, :]
    f = np.exp(logf)
    out[ok] = np.sum(spectrum.S(f) * f * w[None, :], axis=1) * s
    return out


# -- German (Xia, Zhang & Guo 2018; Zhai 2007 for gauge) ---------------------------------
GERMAN_OMEGA = {"c": 0.8246, "r": 0.0206, "s": 0.4380}  # rad/m
GERMAN_B = 0.75  # m, half the lateral distance between rolling circles
#: Roughness coefficients (m^2 rad/m). SPEC 6 corrects two typos of thesis Table 6.1:
#: A_v(high) = 1.080e-6 (printed 1.08e-7) and A_g(low) = 5.32e-8 (printed 5.32e-7).
GERMAN_A = {
    "low": {"vertical": 4.032e-7, "alignment": 2.119e-7, "gauge": 5.32e-8},
    "high": {"vertical": 1.080e-6, "alignment": 6.125e-7, "gauge": 1.032e-7},
}
#: The German formulas are analytic fits without a published band; tmem accepts
#: wavelengths 1-300 m (covering EN 13848-1's D1-D3, 3-150 m) and uses 2-200 m by default,
#: the Chinese band, as the thesis does when comparing them (its Fig. 6.5).
GERMAN_VALID = (1.0 / 300.0, 1.0)


@dataclass(frozen=True)
class GermanSpectrum(Spectrum):
    """German high-speed spectra, low or high interference (SPEC 6)."""

    level: str = "low"
    component: str = "vertical"

    @classmethod
    def create(cls, level: str, component: str = "vertical") -> GermanSpectrum:
        return cls(
            name=f"german_{level}_{component}",
            valid=GERMAN_VALID,
            source="German spectra, Xia, Zhang & Guo (2018) via thesis Table 6.1 "
            "(typos corrected per SPEC 6); gauge after Zhai (2007)",
            level=level,
            component=component,
        )

    def S(self, f):  # noqa: N802
        O = 2.0 * np.pi * np.asarray(f, dtype=float)  # noqa: N806 - Omega (rad/m)
        oc, orr, os_ = GERMAN_OMEGA["c"], GERMAN_OMEGA["r"], GERMAN_OMEGA["s"]
        base = oc**2 / ((O**2 + orr**2) * (O**2 + oc**2))
        A = GERMAN_A[self.level]
        if self.component == "vertical":
            s_omega = A["vertical"] * base
        elif self.component == "alignment":
            s_omega = A["alignment"] * base
        elif self.component == "cross_level":
            s_omega = A["vertical"] / GERMAN_B**2 * base * O**2 / (O**2 + os_**2)
        else:
            s_omega = A["gauge"] * base * O**2 / (O**2 + os_**2)
        return 2.0 * np.pi * s_omega  # per (rad/m) -> per (1/m)


# -- Chinese ballastless high-speed track, TB/T 3352-2014 (thesis Tables 6.2, 6.3) ----
#: Per component: (A (mm^2/(1/m) f^k), k) per segment and the breakpoints (1/m).
CHINESE = {
    "vertical": (
        [(1.0544e-5, 3.3891), (3.5588e-3, 1.9271), (1.9784e-2, 1.3643), (3.9488e-4, 3.4516)],
        [0.0187, 0.0474, 0.1533],
    ),
    "alignment": (
        [(3.9513e-3, 1.8670), (1.1047e-2, 1.5354), (7.5633e-4, 2.8171)],
        [0.0450, 0.1234],
    ),
    "cross_level": (
        [(3.6148e-3, 1.7278), (4.3685e-2, 1.0461), (4.5867e-3, 2.0939)],
        [0.0258, 0.1163],
    ),
    "gauge": (
        [(5.4978e-2, 0.8282), (5.0701e-3, 1.9037), (1.8778e-4, 4.5948)],
        [0.1090, 0.2938],
    ),
}
CHINESE_VALID = (0.005, 0.5)
#: Label of the mean spectrum: TB/T 3352 calls it the 63.2 % spectrum (1 - 1/e).
MEAN_PERCENTILE = 63.2


def percentile_factor(percentile: float) -> float:
    """Spectrum multiplier ``-ln(1 - p)`` for a percentile in percent (thesis Table 6.4).

    The 63.2 % label is the mean spectrum, factor exactly 1.
    """
    if not 0.0 < percentile < 100.0:
        raise ValueError(f"percentile must be in (0, 100), got {percentile}")
    if percentile == MEAN_PERCENTILE:
        return 1.0
    return -math.log(1.0 - percentile / 100.0)


@dataclass(frozen=True)
class ChineseSpectrum(Spectrum):
    """Chinese ballastless track spectrum ``S = factor A / f^k`` per segment.

    Alignment segment 3 uses 7.5633e-4 (public implementations) where the thesis prints
    7.5653e-4; both are within the rounding of the breakpoints (SPEC 6).
    """

    component: str = "vertical"
    factor: float = 1.0

    @classmethod
    def create(cls, component: str = "vertical", percentile: float = MEAN_PERCENTILE):
        return cls(
            name=f"chinese_{component}_{percentile:g}",
            valid=CHINESE_VALID,
            source="TB/T 3352-2014 via thesis Tables 6.2-6.4 (percentile -ln(1-p))",
            component=component,
            factor=percentile_factor(percentile),
        )

    @property
    def segments(self):
        return CHINESE[self.component]

    def S(self, f):  # noqa: N802
        f = np.asarray(f, dtype=float)
        coeffs, breaks = self.segments
        seg = np.searchsorted(np.asarray(breaks), f, side="right")
        A = np.array([c[0] for c in coeffs])[seg]
        k = np.array([c[1] for c in coeffs])[seg]
        return self.factor * 1e-6 * A / f**k  # mm^2 -> m^2


# -- US FRA track classes 1-6 ------------------------------------------------------------
FRA_K = 0.25
FRA_OMEGA_C = 0.8245  # rad/m
#: A_v and A_a in cm^2 rad/m per track class (Hamid & Yang 1981, FRA; as tabulated in
#: Zhai, Vehicle-Track Coupled Dynamics, 2020, Table 2.2). Vertical values as in SPEC 6.
FRA_A = {
    "vertical": [1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339],
    "alignment": [3.3634, 1.2107, 0.4128, 0.3027, 0.0762, 0.0339],
}
#: Wavelengths 1.524-304.8 m (5-1000 ft), the band of the FRA fits.
FRA_VALID = (1.0 / 304.8, 1.0 / 1.524)


@dataclass(frozen=True)
class FraSpectrum(Spectrum):
    """US FRA spectrum ``S(Omega) = k A Oc^2 / (Omega^2 (Omega^2 + Oc^2))`` (cm^2/(rad/m))."""

    track_class: int = 6
    component: str = "vertical"

    @classmethod
    def create(cls, track_class: int, component: str = "vertical") -> FraSpectrum:
        return cls(
            name=f"fra_class{track_class}_{component}",
            valid=FRA_VALID,
            source="US FRA track classes, Hamid & Yang (1981); Zhai (2020) Table 2.2",
            track_class=track_class,
            component=component,
        )

    def S(self, f):  # noqa: N802
        O = 2.0 * np.pi * np.asarray(f, dtype=float)  # noqa: N806
        A = FRA_A[self.component][self.track_class - 1]
        s_omega = FRA_K * A * FRA_OMEGA_C**2 / (O**2 * (O**2 + FRA_OMEGA_C**2))
        return 2.0 * np.pi * 1e-4 * s_omega  # cm^2/(rad/m) -> m^2/(1/m)


# -- User spectra and profiles from CSV --------------------------------------------------
def read_csv_columns(path, names: tuple[str, str]):
    """Two numeric columns of a CSV with a header ``names`` (e.g. ``f,S``), and the line
    number of each row: ``(first, second, lines)``.

    The first column must increase strictly. Raises :class:`CsvError` naming the file
    and line of the first problem.
    """
    path = Path(path)
    if not path.is_file():
        raise CsvError(f"{path}: file not found")
    rows = []
    try:
        with path.open(encoding="utf-8") as fh:
            lines = [(i, line.strip()) for i, line in enumerate(fh, 1)]
    except (OSError, UnicodeDecodeError) as err:
        raise CsvError(f"{path}: not a readable text CSV file ({type(err).__name__})") from None
    lines = [(i, s) for i, s in lines if s and not s.startswith("#")]
    if not lines:
        raise CsvError(f"{path}: empty file")
    header = [h.strip() for h in lines[0][1].split(",")]
    if header != list(names):
        raise CsvError(
            f"{path}:{lines[0][0]}: header must be '{','.join(names)}', got {lines[0][1]!r}"
        )
    for i, s in lines[1:]:
        cells = s.split(",")
        if len(cells) != 2:
            raise CsvError(f"{path}:{i}: expected 2 values, got {len(cells)}")
        try:
            a, b = float(cells[0]), float(cells[1])
        except ValueError:
            raise CsvError(f"{path}:{i}: not a number: {s!r}") from None
        if not (np.isfinite(a) and np.isfinite(b)):
            raise CsvError(f"{path}:{i}: not finite: {s!r}")
        if rows and a <= rows[-1][1]:
            raise CsvError(
                f"{path}:{i}: {names[0]} must increase strictly ({a} after {rows[-1][1]})"
            )
        rows.append((i, a, b))
    if len(rows) < 2:
        raise CsvError(f"{path}: needs at least two data rows")
    return np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), [r[0] for r in rows]


@dataclass(frozen=True)
class TabulatedSpectrum(Spectrum):
    """A user PSD from a CSV with columns ``f`` (1/m) and ``S`` (m^2/(1/m)), interpolated
    log-log; valid between its first and last frequency."""

    f: tuple = ()
    s: tuple = ()

    @classmethod
    def from_csv(cls, path) -> TabulatedSpectrum:
        f, s, line_numbers = read_csv_columns(path, ("f", "S"))
        for fi, si, ln in zip(f, s, line_numbers):
            if fi <= 0:
                raise CsvError(f"{path}:{ln}: f must be > 0 1/m, got {fi}")
            if si <= 0:
                raise CsvError(f"{path}:{ln}: S must be > 0 m^2/(1/m), got {si}")
        return cls(
            name=f"tabulated:{Path(path).name}",
            valid=(float(f[0]), float(f[-1])),
            source=str(path),
            f=tuple(f),
            s=tuple(s),
        )

    def S(self, f):  # noqa: N802
        logf = np.log(np.asarray(f, dtype=float))
        return np.exp(np.interp(logf, np.log(self.f), np.log(self.s)))
