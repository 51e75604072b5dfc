"""The family of design points of a passage's unloading, for Gaussian amplitudes (SPEC 6,
9): one per wheel and place along the window, for :mod:`tmem.mixture`.

With Gaussian amplitudes the profile is linear in ``u``: bin ``k`` adds
``sqrt(P_k) (xi_k cos(2 pi f_k x') + eta_k sin(2 pi f_k x'))``, ``x' = x - x0`` on the
record that starts at ``x0``. About the static state, wheel ``w``'s contact force is
then nearly linear in ``u`` too, and nearly invariant under a shift along the track
(the moving frame: only the pads' passing breaks it). A cosine under the wheels gives
``Re(H_wk e^(i 2 pi f_k x'))``, ``x'`` the wheel's place, so

    F_w(t) - F_w0 = sum_k sqrt(P_k) [A_wk (xi_k c_k + eta_k s_k) + B_wk (eta_k c_k - xi_k s_k)]

with ``c_k, s_k = cos, sin(2 pi f_k x'_w(t))`` and ``H_wk = A_wk + i B_wk`` (N per m of
profile; it holds what the other wheels of the car feel of the same wave).
:func:`frequency_response` fits ``A, B`` by least squares to recorded passages. The
unloading rate ``y_w = (F_w0 - F_w) / F_w0`` is then ``g_w(t) . u`` and its failure
``y_w > y*`` the half-space of design point ``mu = y* g / |g|^2``, ``beta = y* / |g|``
(:func:`family`): a shift of the wheel's place is a rotation of every ``(xi_k, eta_k)``,
so the family is exact for the linear model. With fixed amplitudes ``u`` sets phases
through ``Phi``, no linear map and no half-spaces: the family does not apply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular
from scipy.special import ndtr

from tmem.mixture import Family


@dataclass(frozen=True)
class Bins:
    """The active bins of a record: frequencies ``f`` (1/m), ``sqrt_p`` (m, the square
    root of each bin's power) and the record's first point ``x0`` (m); ``u`` holds
    ``xi_k, eta_k`` bin by bin."""

    f: np.ndarray
    sqrt_p: np.ndarray
    x0: float

    @property
    def dimension(self) -> int:
        return 2 * len(self.f)

    def waves(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``(cos, sin)(2 pi f_k (x - x0))``, ``[len(x), bins]``."""
        phase = 2.0 * np.pi * np.outer(np.asarray(x, dtype=float) - self.x0, self.f)
        return np.cos(phase), np.sin(phase)


def _regressors(bins: Bins, u: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The least-squares columns ``[len(x), 2 bins]`` (``A`` then ``B``) of one passage."""
    c, s = bins.waves(x)
    xi, eta = bins.sqrt_p * u[0::2], bins.sqrt_p * u[1::2]
    return np.hstack([xi * c + eta * s, eta * c - xi * s])


#: Rows of one wheel's least-squares problem held at once (:func:`frequency_response`),
#: at least four times its unknowns: 4096 rows of the default window's 508 unknowns are
#: 17 MB, and the fit's memory no longer grows with the window's length and passages.
FIT_ROWS = 4096


def frequency_response(bins: Bins, u: np.ndarray, x: np.ndarray, force: np.ndarray):
    """``(H[wheels, bins], residual)``: each wheel's complex response (N/m) fitted to the
    passages with normals ``u[R, d]``, the wheels' ground places ``x[R, n_t, wheels]``
    (m) and their force deviations from static ``force[R, n_t, wheels]`` (N); the
    residual is the rms misfit over the rms force, per wheel.

    The least squares runs on blocks of :data:`FIT_ROWS` rows (or four times the
    unknowns; short passages share one): each block's QR with the ``R`` of the blocks
    before, the force as one more column, so ``R``'s last diagonal is the misfit's norm
    (a tall-skinny QR, as backward stable as one QR of all the rows; LAPACK's own least
    squares held all of them, 7.8 GB on the default window)."""
    n_wheels, d = force.shape[2], bins.dimension
    rows = max(FIT_ROWS, 4 * (d + 1))
    h, residual = np.zeros((n_wheels, len(bins.f)), complex), np.zeros(n_wheels)
    for w in range(n_wheels):
        r, squares, held = np.zeros((0, d + 1)), 0.0, []
        for p in range(len(u)):
            for first in range(0, x.shape[1], rows):
                part = slice(first, first + rows)
                b = force[p, part, w]
                held.append(np.column_stack([_regressors(bins, u[p], x[p, part, w]), b]))
                squares += float(b @ b)
                if sum(map(len, held)) >= rows:  # short passages share a block
                    r, held = np.linalg.qr(np.vstack([r, *held]), mode="r"), []
        if held:
            r = np.linalg.qr(np.vstack([r, *held]), mode="r")
        coef = solve_triangular(r[:d, :d], r[:d, d])
        h[w] = coef[: len(bins.f)] + 1j * coef[len(bins.f) :]
        misfit = abs(r[d, d]) if len(r) > d else 0.0
        residual[w] = misfit / np.sqrt(squares)
    return h, residual


def gradients(bins: Bins, h: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``dF_w / du`` at the places ``x[n, wheels]``: ``[n, wheels, d]`` (N)."""
    out = np.zeros((*x.shape, bins.dimension))
    for w in range(x.shape[1]):
        c, s = bins.waves(x[:, w])
        a, b = bins.sqrt_p * h[w].real, bins.sqrt_p * h[w].imag
        out[:, w, 0::2] = a * c - b * s
        out[:, w, 1::2] = a * s + b * c
    return out


def family(bins: Bins, h: np.ndarray, x: np.ndarray, static: np.ndarray, smooth: np.ndarray,
           limit: float, scale=None) -> Family:  # fmt: skip
    """The design points of ``y_w(t) > limit`` (the unloading rate) at the places
    ``x[n, wheels]`` of the wheels (static loads ``static[wheels]``, N; ``smooth[n,
    wheels]`` the unloading rate on smooth rail there, the pads' passing), weighted by
    the linear model's ``P(E_j) = Phi(-beta_j)`` (Au & Beck's elementary events);
    ``scale`` (per wheel, or None for 1) moves each wheel's centres along their
    directions (the model's own ``beta`` where the contact's nonlinearity moves it:
    :func:`scales`)."""
    g = -gradients(bins, h, x) / static[None, :, None]  # dy_w / du
    norm2 = np.einsum("nwd,nwd->nw", g, g)
    gap = limit - smooth
    beta = gap / np.sqrt(norm2)
    k = np.ones(len(static)) if scale is None else np.asarray(scale, dtype=float)
    mu = (k[None, :, None] * gap[..., None]) * g / norm2[..., None]
    w = ndtr(-k[None, :] * beta)
    return Family(mu.reshape(-1, bins.dimension), (w / w.sum()).ravel())


def scales(s: np.ndarray, y: np.ndarray, limit: float) -> np.ndarray:
    """Per wheel (columns), the multiple of its linear design point at which the model's
    response ``y[len(s), wheels]`` (evaluated at ``s`` times that point) crosses
    ``limit``: linear interpolation between the grid's points, the grid's end beyond."""
    out = np.zeros(y.shape[1])
    for w in range(y.shape[1]):
        above = np.flatnonzero(y[:, w] > limit)
        if not len(above):
            out[w] = s[-1]
        elif above[0] == 0:
            out[w] = s[0]
        else:
            i = above[0]
            out[w] = s[i - 1] + (limit - y[i - 1, w]) * (s[i] - s[i - 1]) / (y[i, w] - y[i - 1, w])
    return out
