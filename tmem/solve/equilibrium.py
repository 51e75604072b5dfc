"""Nonlinear static equilibrium of vehicle + track under gravity (SPEC 5).

Pads at phase 0 (``t = 0``), convective terms included, zero velocity, no irregularity
(the ramp is zero at ``t = 0``). Only the vehicle (or the moving loads) has weight.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from tmem.errors import ConvergenceError
from tmem.solve.newton import newton_change


def static_equilibrium(model, tol: float = 1e-8, max_iter: int = 50):
    """Return ``(Z, F)``: static displacements (m, rad) and contact forces (N). Both
    engines call it with the defaults, so they start from the same state whatever their
    own Newton settings.

    Newton on ``K Z - f + B F(B^T Z) = 0``. The contact tangent is taken at no less than a
    tenth of the compression that carries the mean wheel load, so the first iterate from
    ``Z = 0`` (no contact yet) is well posed; near the solution it is the exact tangent.
    """
    _, K = model.CK(0.0)
    f = model.f_static
    if model.n_wheels == 0:
        return spla.spsolve(K.tocsc(), f), np.zeros(0)
    contact = model.contact
    weight = -f.sum()
    delta_floor = 0.1 * contact.compression_for(weight / model.n_wheels)
    Z = np.zeros(model.n_dof)
    z0 = np.zeros(model.n_wheels)
    F = contact.force(model.compression(Z, z0))
    B = model.B
    for _ in range(max_iter):
        delta = model.compression(Z, z0)
        residual = K @ Z - f + B @ F
        kt = contact.stiffness(np.maximum(delta, delta_floor))
        J = (K + B @ sp.diags(kt) @ B.T).tocsc()
        Z = Z - spla.spsolve(J, residual)
        F_new = contact.force(model.compression(Z, z0))
        change = newton_change(F_new - F, F_new)
        F = F_new
        if change < tol:
            return Z, F
    raise ConvergenceError(f"static equilibrium did not converge in {max_iter} iterations")
