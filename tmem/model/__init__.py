"""The coupled vehicle-track model: track, vehicle (or moving loads) and contact.

Global DOF vector ``Z = [Z_L, Z_U]``: the track's free DOFs (see :mod:`tmem.model.track`)
followed by the vehicle's DOFs (none for moving loads). The two are coupled only by the
contact forces: wheel ``j`` pushes its wheelset up by ``F_j`` and the rail node under it
down by ``F_j``. With ``b_j = e_rail_j - e_wheel_j`` the compression is
``delta_j = b_j . Z + z_j`` and the contact load vector is ``-sum_j F_j b_j``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from tmem.model.contact import HertzContact, LinearContact
from tmem.model.track import Track
from tmem.model.vehicle import MovingLoads, Vehicle

__all__ = ["Model"]

#: Largest share of a support's relaxation tail the domain's fixed rear end may cut: the
#: 0.1 % by which doubling the margins may change the peak contact force (SPEC 2.1).
TAIL_CUT = 1e-3


@dataclass
class Model:
    """Track plus either a ``vehicle`` with a ``contact`` law or a set of ``loads``."""

    track: Track
    vehicle: Vehicle | None = None
    contact: HertzContact | LinearContact | None = None
    loads: MovingLoads | None = None

    def __post_init__(self):
        if (self.vehicle is None) == (self.loads is None):
            raise ValueError("a model needs exactly one of vehicle and loads")
        if self.vehicle is not None and self.contact is None:
            raise ValueError("a vehicle needs a contact law")
        tr = self.track
        self.n_track = tr.n_dof
        n_u = self.vehicle.n_dof if self.vehicle is not None else 0
        self.n_dof = self.n_track + n_u
        positions = self.wheel_positions
        self.rail_dofs = np.array([tr.dof(tr.node_at(r), 0) for r in positions], dtype=int)
        self.f_static = np.zeros(self.n_dof)
        if self.vehicle is not None:
            self.f_static[self.n_track :] = self.vehicle.gravity
            self.wheel_dofs = self.n_track + self.vehicle.wheel_dofs
            nw = len(positions)
            rows = np.concatenate([self.rail_dofs, self.wheel_dofs])
            cols = np.concatenate([np.arange(nw), np.arange(nw)])
            vals = np.concatenate([np.ones(nw), -np.ones(nw)])
            self.B = sp.csc_matrix((vals, (rows, cols)), shape=(self.n_dof, nw))
        else:
            self.wheel_dofs = np.zeros(0, dtype=int)
            np.add.at(self.f_static, self.rail_dofs, -np.asarray(self.loads.forces, float))
            self.B = sp.csc_matrix((self.n_dof, 0))

    @property
    def wheel_positions(self) -> np.ndarray:
        """Moving-frame positions ``r`` (m) of the wheels or loads."""
        src = self.vehicle.wheel_positions if self.vehicle is not None else self.loads.positions
        return np.asarray(src, dtype=float)

    def damping_limits(self, speed: float) -> dict[str, tuple[float, str]]:
        """``{support: (c_max, why)}``: the largest damping of ``pad`` (N s/m per pad),
        ``mortar`` and ``subgrade`` (per metre) the moving mesh resolves at ``speed``
        (m/s), and the reason, the smaller of two bounds (docs/configuration.md):

        - the domain: behind a wheel a support relaxes over ``l = c V / k`` (a Kelvin
          support's ``exp(-t k / c)``, the beams only shortening it), so its tail is
          cut by the fixed rear end, ``d`` behind the rearmost wheel, by
          ``exp(-d / l)``: at most :data:`TAIL_CUT` (SPEC 2.1's 0.1 % of the domain)
          wants ``c <= k d / (V ln(1 / TAIL_CUT))``;
        - a discrete pad on a Timoshenko rail: ``c <= PAD_DAMPING_GAIN kappa G A / V``
          (:meth:`~tmem.model.track.TrackParams.pad_damping_limit`)."""
        params = self.track.params
        rear = float(self.wheel_positions.min() - self.track.nodes[0])
        most = rear / (speed * math.log(1 / TAIL_CUT))  # s: c / k at most
        domain = (
            f"its relaxation length c V / k would exceed the {most * speed:.3g} m the "
            f"domain resolves behind the rear wheel; a longer track.mesh.length takes more"
        )
        limits = {}
        for name in ("pad", "mortar", "subgrade"):
            limits[name] = (most * getattr(params, name).k, domain)
        shear = params.pad_damping_limit(speed)
        if shear < limits["pad"][0]:
            limits["pad"] = (
                shear,
                "beyond, the discrete pads' damping outweighs the rail's "
                "shear stiffness and the moving mesh does not resolve it",
            )
        return limits

    @property
    def n_cars(self) -> int:
        """Number of cars (0 for moving loads)."""
        return 0 if self.vehicle is None else self.vehicle.n_cars

    @property
    def n_wheels(self) -> int:
        """Number of contact points (0 for moving loads)."""
        return 0 if self.vehicle is None else len(self.wheel_positions)

    def _with_vehicle(self, track_mat: sp.spmatrix, name: str) -> sp.csr_matrix:
        if self.vehicle is None:
            return sp.csr_matrix(track_mat)
        return sp.block_diag([track_mat, getattr(self.vehicle, name)], format="csr")

    @property
    def M(self) -> sp.csr_matrix:
        """Global mass matrix (kg)."""
        return self._with_vehicle(self.track.M, "M")

    def CK(self, t: float) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Global ``(C(t), K(t))`` (N s/m, N/m)."""
        c, k = self.track.CK(t)
        return self._with_vehicle(c, "C"), self._with_vehicle(k, "K")

    def compression(self, Z: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Contact compression ``delta_j`` (m) for state ``Z`` and irregularity ``z`` at the
        wheels."""
        return Z[..., self.rail_dofs] - Z[..., self.wheel_dofs] + z
