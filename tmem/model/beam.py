"""Interdependent-interpolation (IIE) Timoshenko beam element (SPEC 2.1).

One layer of one element: local DOFs ``[y_i, phi_i, y_j, phi_j]`` (m, rad), deflection
``y`` positive upward, rotation ``phi`` positive counter-clockwise (``phi = dy/dr`` in the
Euler-Bernoulli limit). ``xi = (r - r_i) / le`` in ``[0, 1]``.

The matrices here are per layer and per element; :mod:`tmem.model.track` places them in
the 12-DOF element of the three-layer track and assembles the mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

#: Gauss-Legendre order: 5 points integrate degree 9 exactly; the integrands here are at
#: most degree 6 (cubic x cubic).
GAUSS_POINTS = 5


@dataclass(frozen=True)
class Section:
    """Cross-section and material of one beam layer (SI units).

    ``rho`` kg/m^3, ``area`` m^2, ``inertia`` m^4 (second moment), ``E`` and ``G`` Pa,
    ``kappa`` shear coefficient (-). ``euler_bernoulli`` drops shear deformation
    (``Om = 0``) and rotary inertia.
    """

    rho: float
    area: float
    inertia: float
    E: float
    G: float
    kappa: float
    euler_bernoulli: bool = False

    @property
    def rho_a(self) -> float:
        """Mass per length ``rho A`` (kg/m)."""
        return self.rho * self.area

    @property
    def rho_i(self) -> float:
        """Rotary inertia per length ``rho I`` (kg m); 0 for Euler-Bernoulli."""
        return 0.0 if self.euler_bernoulli else self.rho * self.inertia

    @property
    def ei(self) -> float:
        """Bending stiffness ``E I`` (N m^2)."""
        return self.E * self.inertia

    @property
    def kga(self) -> float:
        """Shear stiffness ``kappa G A`` (N); 0 for Euler-Bernoulli (no shear strain)."""
        return 0.0 if self.euler_bernoulli else self.kappa * self.G * self.area

    def omega(self, le):
        """Shear parameter ``Om = 12 E I / (kappa G A le^2)`` for element length ``le`` (m;
        a number or an array); 0 for Euler-Bernoulli."""
        if self.euler_bernoulli:
            return 0.0
        return 12.0 * self.ei / (self.kga * le * le)


def shape_functions(xi, le, om):
    """IIE shape functions at local coordinates ``xi``, in elements of length ``le`` (m)
    with shear parameter ``om``: numbers, or arrays of ``xi``'s length (one element per
    point), or one ``xi`` in elements of an array of lengths.

    Returns ``(Ny, Np, dNy, dNp)``, each of shape ``(len(xi), 4)``: deflection and rotation
    interpolation and their derivatives with respect to ``r`` (1/m).
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    per_point = np.asarray(le, dtype=float)[..., None]  # le as a column, for the stacks
    # om to the points' shape, so that every entry below has it (Euler-Bernoulli's om is 0).
    om = np.broadcast_to(np.asarray(om, dtype=float), np.broadcast_shapes(xi.shape, np.shape(le)))
    s = (1.0 / (1.0 + om))[..., None]
    x2 = xi * xi
    x3 = x2 * xi
    ny = np.stack(
        [
            1 + om - om * xi - 3 * x2 + 2 * x3,
            le * (xi * (1 + om / 2) - x2 * (2 + om / 2) + x3),
            om * xi + 3 * x2 - 2 * x3,
            le * (-xi * om / 2 - x2 * (1 - om / 2) + x3),
        ],
        axis=1,
    )
    npsi = np.stack(
        [
            6 * (x2 - xi) / le,
            1 + om - (4 + om) * xi + 3 * x2,
            -6 * (x2 - xi) / le,
            3 * x2 - (2 - om) * xi,
        ],
        axis=1,
    )
    dny = (
        np.stack(
            [
                -om - 6 * xi + 6 * x2,
                le * ((1 + om / 2) - 2 * xi * (2 + om / 2) + 3 * x2),
                om + 6 * xi - 6 * x2,
                le * (-om / 2 - 2 * xi * (1 - om / 2) + 3 * x2),
            ],
            axis=1,
        )
        / per_point
    )
    dnp = (
        np.stack(
            [
                6 * (2 * xi - 1) / le,
                -(4 + om) + 6 * xi,
                -6 * (2 * xi - 1) / le,
                6 * xi - (2 - om),
            ],
            axis=1,
        )
        / per_point
    )
    return s * ny, s * npsi, s * dny, s * dnp


def gauss(le: float):
    """Gauss-Legendre points on ``[0, 1]`` and weights scaled to the element length."""
    p, w = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    return (p + 1.0) / 2.0, w / 2.0 * le


@dataclass(frozen=True)
class LayerMatrices:
    """4x4 element integrals of one layer (SI), or their integrands at one point.

    ``mass = int rho A Ny Ny^T + rho I Np Np^T`` (kg), ``gyro = int rho A Ny Ny'^T +
    rho I Np Np'^T`` (kg/m), ``stiffness = int E I Np' Np'^T + kappa G A (Ny'-Np)(Ny'-Np)^T``
    (N/m), ``convective = int rho A Ny' Ny'^T + rho I Np' Np'^T`` (kg/m^2). The moving-frame
    terms are ``C_mv = -2 V gyro`` and ``K_mv = -V^2 convective``.
    """

    mass: np.ndarray
    gyro: np.ndarray
    stiffness: np.ndarray
    convective: np.ndarray


def layer_integrands(section: Section, xi: float, le) -> LayerMatrices:
    """The integrands of :class:`LayerMatrices` at one local coordinate ``xi`` (per m), in
    an element of length ``le`` (m) or in each of an array of them (``[..., 4, 4]``)."""
    le = np.asarray(le, dtype=float)
    ny, npsi, dny, dnp = (f.reshape(le.shape + (4,))
                          for f in shape_functions(xi, le, section.omega(le)))  # fmt: skip
    ra, ri, ei, kga = section.rho_a, section.rho_i, section.ei, section.kga
    shear = dny - npsi
    return LayerMatrices(
        mass=ra * _outer(ny, ny) + ri * _outer(npsi, npsi),
        gyro=ra * _outer(ny, dny) + ri * _outer(npsi, dnp),
        stiffness=ei * _outer(dnp, dnp) + kga * _outer(shear, shear),
        convective=ra * _outer(dny, dny) + ri * _outer(dnp, dnp),
    )


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.outer`` of the last axes (its bits), over any leading ones."""
    return a[..., :, None] * b[..., None, :]


def layer_matrices(section: Section, le: float) -> LayerMatrices:
    """Element integrals of one layer by Gauss-Legendre quadrature."""
    xi, w = gauss(le)
    points = [layer_integrands(section, x, le) for x in xi]
    names = [f.name for f in fields(LayerMatrices)]
    return LayerMatrices(*(sum(wq * getattr(p, n) for wq, p in zip(w, points)) for n in names))


def exact_timoshenko_stiffness(section: Section, le: float) -> np.ndarray:
    """Closed-form Timoshenko element stiffness (SPEC 2.1), N/m, for checking."""
    om = section.omega(le)
    c = section.E * section.inertia / (le**3 * (1.0 + om))
    L = le
    return c * np.array(
        [
            [12, 6 * L, -12, 6 * L],
            [6 * L, (4 + om) * L**2, -6 * L, (2 - om) * L**2],
            [-12, -6 * L, 12, -6 * L],
            [6 * L, (2 - om) * L**2, -6 * L, (4 + om) * L**2],
        ]
    )
