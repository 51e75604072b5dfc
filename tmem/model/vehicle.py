"""Vehicles: a half car built from suspension elements, and a set of moving loads (SPEC 3).

Half-car DOFs ``[yv, thv, ybr, thbr, ybf, thbf, yw1, yw2, yw3, yw4]`` (m, rad): car body,
rear and front bogie bounce and pitch, four wheelset bounces. Displacements upward
positive, pitch positive = front end up, so a point at offset ``s`` (m, forward positive)
from a body's centre moves ``y + s th``. Wheels 1, 2 under the rear bogie, 3, 4 under the
front one, at ``r = -lb-lw, -lb+lw, lb-lw, lb+lw``.

A train (SPEC 3.1) is ``n`` such cars one behind the other, car ``k`` (1 = rear) holding
DOFs ``10 (k-1) .. 10 k - 1`` and wheels ``4 (k-1) + 1 .. 4 k`` (rear to front), the
train centred on ``r = 0``.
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
    the wheels in contact order; ``carbody_dofs`` and ``carbody_pitch_dofs`` index each
    car body's bounce and pitch, rear car first.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity: np.ndarray
    wheel_positions: np.ndarray
    wheel_dofs: np.ndarray
    carbody_dofs: np.ndarray = field(default_factory=lambda: np.array([0]))
    carbody_pitch_dofs: np.ndarray = field(default_factory=lambda: np.array([1]))

    @property
    def n_dof(self) -> int:
        return len(self.gravity)

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_positions)

    @property
    def n_cars(self) -> int:
        return len(self.carbody_dofs)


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


def train(
    p: HalfCarParams, cars: int, car_length: float, coupler_k: float = 0.0,
    coupler_c: float = 0.0,
) -> Vehicle:  # fmt: skip
    """``cars`` half cars (SPEC 3.1), centres ``car_length`` (m) apart and the train
    centred on ``r = 0``; a coupler spring ``coupler_k`` (N/m) and damper ``coupler_c``
    (N s/m) joins the ends (``+- car_length / 2``) of adjacent car bodies."""
    n = 10 * cars
    e = np.eye(n)

    def point(car: int, body: int, s: float) -> np.ndarray:
        """Vertical displacement of a point at offset ``s`` on body 0/1/2 (car body, rear
        bogie, front bogie) of car ``car`` (0 = rear)."""
        return e[10 * car + 2 * body] + s * e[10 * car + 2 * body + 1]

    elements = []
    for car in range(cars):
        elements += [
            SuspensionElement(p.ks, p.cs, point(car, 0, -p.lb), point(car, 1, 0.0)),
            SuspensionElement(p.ks, p.cs, point(car, 0, +p.lb), point(car, 2, 0.0)),
        ]
        for bogie, wheels in ((1, (6, 7)), (2, (8, 9))):
            for s, w in zip((-p.lw, +p.lw), wheels):
                wheelset = e[10 * car + w]
                elements.append(SuspensionElement(p.kp, p.cp, point(car, bogie, s), wheelset))
    for car in range(cars - 1):
        front, rear = point(car, 0, car_length / 2), point(car + 1, 0, -car_length / 2)
        elements.append(SuspensionElement(coupler_k, coupler_c, front, rear))
    one = np.array([p.mv, p.Jv, p.mb, p.Jb, p.mb, p.Jb, p.mw, p.mw, p.mw, p.mw])
    masses = np.tile(one, cars)
    translational = np.tile(np.array([1, 0, 1, 0, 1, 0, 1, 1, 1, 1], dtype=float), cars)
    M, C, K, gravity = assemble(masses, elements, translational)
    wheels = np.array([-p.lb - p.lw, -p.lb + p.lw, p.lb - p.lw, p.lb + p.lw])
    centres = (np.arange(cars) - (cars - 1) / 2.0) * car_length
    positions = (centres[:, None] + wheels[None, :]).ravel()
    base = 10 * np.arange(cars)
    wheel_dofs = (base[:, None] + np.arange(6, 10)[None, :]).ravel()
    return Vehicle(M, C, K, gravity, positions, wheel_dofs, base, base + 1)


@dataclass(frozen=True)
class MovingLoads:
    """Constant vertical forces ``forces`` (N, downward positive) at ``positions`` (m)."""

    positions: np.ndarray
    forces: np.ndarray = field(default_factory=lambda: np.zeros(0))
