"""The coupled vehicle-track model: track, vehicle (or moving loads) and contact.

Global DOF vector ``Z = [Z_L, Z_U]``: the track's free DOFs (see :mod:`tmem.model.track`)
followed by the vehicle's DOFs (none for moving loads). The two are coupled only by the
contact forces: wheel ``j`` pushes its wheelset up by ``F_j`` and the rail node under it
down by ``F_j``. With ``b_j = e_rail_j - e_wheel_j`` the compression is
``delta_j = b_j . Z + z_j`` and the contact load vector is ``-sum_j F_j b_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from tmem.model.contact import HertzContact, LinearContact
from tmem.model.track import Track
from tmem.model.vehicle import MovingLoads, Vehicle

__all__ = ["Model"]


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
