"""Free waves of the undamped track with smeared pads, and its critical speed.

A wave ``w_i = W_i cos(k x - w t)``, ``psi_i = Psi_i sin(k x - w t)`` in each layer ``i``
(rail, slab, base) solves ``(K(k) - w^2 M) [W, Psi] = 0`` with, per Timoshenko layer,

    K_ww = kappa G A k^2,  K_wpsi = kappa G A k,  K_psipsi = E I k^2 + kappa G A,
    M_ww = rho A,          M_psipsi = rho I,

(``K_ww = E I k^4`` and no ``psi`` for Euler-Bernoulli) plus the supports between the
layers on ``W``: pads ``k1 / Ls`` (N/m per m), mortar ``k2``, subgrade ``k3``. A load moving
at ``V`` resonates where ``V`` equals a phase velocity ``w(k) / k``; the critical speed is the
least phase velocity of the lowest branch, ``min_k w_1(k) / k`` (for one Winkler beam,
``(4 k EI / (rho A)^2)^(1/4)``). Discrete pads stiffen the rail slightly, so this is a
close (low) estimate for them.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
from scipy.optimize import minimize_scalar

from tmem.model.track import TrackParams

#: Wavenumbers searched (rad/m): wavelengths from about 6 km down to 6 cm.
K_RANGE = (1e-3, 1e2)


def _matrices(params: TrackParams, k: float) -> tuple[np.ndarray, np.ndarray]:
    layers = params.sections
    springs = (params.pad.k / params.pad_spacing, params.mortar.k, params.subgrade.k)
    n = 3 + sum(not s.euler_bernoulli for s in layers)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    psi = 3
    for i, s in enumerate(layers):
        if s.euler_bernoulli:
            K[i, i] += s.ei * k**4
        else:
            K[i, i] += s.kga * k**2
            K[i, psi] = K[psi, i] = s.kga * k
            K[psi, psi] = s.ei * k**2 + s.kga
            M[psi, psi] = s.rho_i
            psi += 1
        M[i, i] = s.rho_a
    for i, spring in enumerate(springs):  # spring i joins layer i to layer i+1 (or ground)
        K[i, i] += spring
        if i < 2:
            K[i + 1, i + 1] += spring
            K[i, i + 1] -= spring
            K[i + 1, i] -= spring
    return K, M


def phase_velocity(params: TrackParams, k: float) -> float:
    """Phase velocity ``w_1(k) / k`` (m/s) of the lowest branch at wavenumber ``k``
    (rad/m)."""
    K, M = _matrices(params, k)
    w2 = la.eigh(K, M, eigvals_only=True, subset_by_index=[0, 0])[0]
    return float(np.sqrt(max(w2, 0.0)) / k)


def critical_speed(params: TrackParams) -> float:
    """Least phase velocity of the smeared, undamped track (m/s)."""
    ks = np.geomspace(*K_RANGE, 400)
    c = np.array([phase_velocity(params, k) for k in ks])
    j = int(np.argmin(c))
    lo, hi = np.log(ks[max(j - 1, 0)]), np.log(ks[min(j + 1, len(ks) - 1)])
    best = minimize_scalar(
        lambda s: phase_velocity(params, np.exp(s)), bounds=(lo, hi), method="bounded",
        options={"xatol": 1e-10},
    )  # fmt: skip
    return float(min(best.fun, c[j]))
