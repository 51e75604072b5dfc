"""Vehicles: a half car built from suspension elements, and a set of moving loads (SPEC 3).

Half-car DOFs ``[yv, thv, ybr, thbr, ybf, thbf, yw1, yw2, yw3, yw4]`` (m, rad): car body,
rear and front bogie bounce and pitch, four wheelset bounces. Displacements upward
positive, pitch positive = front end up, so a point at offset ``s`` (m, forward positive)
from a body's centre moves ``y + s th``. Wheels 1, 2 under the rear bogie, 3, 4 under the
front one, at ``r = -lb-lw, -lb+lw, lb-lw, lb+lw``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class SuspensionElement:
    """Spring ``k`` (N/m) and damper ``c`` (N s/m) between two points.

    Each point is a vector of coefficients over the vehicle DOFs: its vertical
    displacement is ``point @ Z``.
    """

    k: float
    c: float
    upper: np.ndarray
    lower: np.ndarray


@dataclass(frozen=True)
class Vehicle:
    """Linear vehicle: ``M Z'' + C Z' + K Z = f_gravity + sum_j F_j e_wheel_j``.

    ``wheel_positions`` (m, moving frame) and ``wheel_dofs`` (indices into ``Z``) list
    the wheels in contact order; ``carbody_dof`` and ``carbody_pitch_dof`` index the car
    body's bounce and pitch.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity: np.ndarray
    wheel_positions: np.ndarray
    wheel_dofs: np.ndarray
    carbody_dof: int = 0
    carbody_pitch_dof: int = 1

    @property
    def n_dof(self) -> int:
        return len(self.gravity)

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_positions)


def assemble(
    masses: np.ndarray, elements: list[SuspensionElement], translational: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(M, C, K, gravity)`` from diagonal masses and a list of suspension elements.

    ``translational`` marks the DOFs that carry weight ``-m g``.
    """
    n = len(masses)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for el in elements:
        d = el.upper - el.lower
        K += el.k * np.outer(d, d)
        C += el.c * np.outer(d, d)
    gravity = -GRAVITY * masses * translational
    return np.diag(masses), C, K, gravity


@dataclass(frozen=True)
class HalfCarParams:
    """Half-car parameters (half of the whole-vehicle values), SI units."""

    mv: float
    Jv: float
    mb: float
    Jb: float
    mw: float
    kp: float
    cp: float
    ks: float
    cs: float
    lw: float
    lb: float


def half_car(p: HalfCarParams) -> Vehicle:
    """The 10-DOF half car of SPEC 3 from its suspension elements."""
    n = 10
    e = np.eye(n)

    def point(body: int, s: float) -> np.ndarray:
        """Vertical displacement of a point at offset ``s`` on body 0/1/2 (car, rear, front)."""
        return e[2 * body] + s * e[2 * body + 1]

    elements = [
        SuspensionElement(p.ks, p.cs, point(0, -p.lb), point(1, 0.0)),
        SuspensionElement(p.ks, p.cs, point(0, +p.lb), point(2, 0.0)),
    ]
    for bogie, wheels in ((1, (6, 7)), (2, (8, 9))):
        for s, w in zip((-p.lw, +p.lw), wheels):
            elements.append(SuspensionElement(p.kp, p.cp, point(bogie, s), e[w]))
    masses = np.array([p.mv, p.Jv, p.mb, p.Jb, p.mb, p.Jb, p.mw, p.mw, p.mw, p.mw])
    translational = np.array([1, 0, 1, 0, 1, 0, 1, 1, 1, 1], dtype=float)
    M, C, K, gravity = assemble(masses, elements, translational)
    positions = np.array([-p.lb - p.lw, -p.lb + p.lw, p.lb - p.lw, p.lb + p.lw])
    return Vehicle(M, C, K, gravity, positions, np.arange(6, 10))


@dataclass(frozen=True)
class MovingLoads:
    """Constant vertical forces ``forces`` (N, downward positive) at ``positions`` (m)."""

    positions: np.ndarray
    forces: np.ndarray = field(default_factory=lambda: np.zeros(0))
