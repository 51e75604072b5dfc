"""The track matrices in band storage, and their banded LU (a Taichi kernel).

Band storage: row ``i`` of a matrix with half bandwidth ``bw`` keeps columns
``i - bw .. i + bw`` at ``band[i, k]``, ``k = j - i + bw``. With the DOF order of SPEC 2.1
(six per node, elements of two nodes) ``bw = 11``.

The element matrices come from :class:`~tmem.model.track.Track` (the one source of the
physics, shared with the sparse matrices of the reference engine); each band entry sums
its two elements in a fixed order, left then right.
"""

import numpy as np
import scipy.linalg
import taichi as ti

from tmem.model.track import DOFS_PER_NODE, Track

BW = 11
WIDTH = 2 * BW + 1


def band_matrices(track: Track, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M, C(t), K(t))`` of ``track`` in band storage over the free DOFs."""
    return (band_mass(track), *band_damping_stiffness(track, t))


def band_mass(track: Track) -> np.ndarray:
    """``M`` of ``track`` in band storage over the free DOFs (no pad carries mass)."""
    return restrict_band(gather(track.element_blocks[0]), track.free)


def band_damping_stiffness(track: Track, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(C(t), K(t))`` of ``track`` in band storage over the free DOFs: each element's
    pad added to its block before the blocks are gathered."""
    blocks = track.element_blocks[1:].copy()
    e, c_pad, k_pad = track.pad_blocks(t)
    blocks[0, e] += c_pad
    blocks[1, e] += k_pad
    return tuple(restrict_band(gather(b), track.free) for b in blocks)


def gather(blocks: np.ndarray) -> np.ndarray:
    """Band storage over all DOFs of element matrices ``blocks[n_elements, 12, 12]``
    (elements of consecutive nodes)."""
    n_el = len(blocks)
    n_all = DOFS_PER_NODE * (n_el + 1)
    band = np.zeros((n_all, WIDTH))
    row = np.arange(n_all)
    node, a = np.divmod(row, DOFS_PER_NODE)
    for side in (0, 1):  # the element left of the node, then the one right of it
        e = node - 1 + side
        ok = (e >= 0) & (e < n_el)
        k = DOFS_PER_NODE * e[ok, None] + np.arange(12) - row[ok, None] + BW
        band[row[ok, None], k] += blocks[e[ok], a[ok] + DOFS_PER_NODE * (1 - side)]
    return band


def restrict_band(band_all: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Band rows/columns of the free DOFs (a contiguous range: end nodes removed)."""
    lo, hi = int(free[0]), int(free[-1]) + 1
    if hi - lo != len(free):
        raise ValueError("free DOFs must be contiguous")
    out = band_all[lo:hi].copy()
    n = hi - lo
    i = np.arange(n)[:, None]
    j = i + np.arange(WIDTH)[None, :] - BW
    out[(j < 0) | (j >= n)] = 0.0
    return out


def band_from_sparse(A, bw: int = BW) -> np.ndarray:
    """Band storage of a sparse matrix; raises if an entry lies outside the band."""
    A = A.tocoo()
    if len(A.row) and np.max(np.abs(A.col - A.row)) > bw:
        raise ValueError("matrix entries outside the band")
    out = np.zeros((A.shape[0], 2 * bw + 1))
    np.add.at(out, (A.row, A.col - A.row + bw), A.data)
    return out


def band_matvec(band: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` for band matrices ``[..., n, WIDTH]`` (numpy; each row's sum in the same
    order whatever the leading axes)."""
    n, width = band.shape[-2:]
    bw = width // 2
    xp = np.concatenate([np.zeros(bw), x, np.zeros(bw)])
    idx = np.arange(n)[:, None] + np.arange(width)[None, :]
    return np.sum(band * xp[idx], axis=-1)


@ti.kernel
def _banded_lu_kernel(a: ti.types.ndarray(dtype=ti.f64, ndim=3)):
    for q in range(a.shape[0]):
        n = a.shape[1]
        for i in range(n):
            piv = a[q, i, BW]
            for r in range(i + 1, ti.min(i + BW, n - 1) + 1):
                kr = i - r + BW
                lval = a[q, r, kr] / piv
                a[q, r, kr] = lval
                for c in range(i + 1, ti.min(i + BW, n - 1) + 1):
                    a[q, r, c - r + BW] -= lval * a[q, i, c - i + BW]
        for i in range(n):
            a[q, i, BW] = 1.0 / a[q, i, BW]


def banded_lu(bands: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """LU factors (Doolittle, no pivoting) of band matrices ``[nq, n, WIDTH]``, in place
    of a copy (``overwrite``: of ``bands`` themselves, C-contiguous float64): unit-lower
    multipliers left of the diagonal, ``U`` right of it and the inverse pivot on it.
    Raises if a pivot is not safely nonzero."""
    if overwrite and not (bands.dtype == np.float64 and bands.flags.c_contiguous):
        raise ValueError("overwrite needs C-contiguous float64 bands")
    out = bands if overwrite else np.ascontiguousarray(bands, dtype=np.float64).copy()
    scale = np.maximum(out.max(axis=(1, 2)), -out.min(axis=(1, 2)))  # no |bands| copy
    _banded_lu_kernel(out)
    piv = 1.0 / out[:, :, BW]
    if not np.all(np.isfinite(piv)) or np.min(np.abs(piv) / scale[:, None]) < 1e-13:
        raise ValueError("banded LU without pivoting met a (near) zero pivot")
    return out


def solve_band(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``A x = rhs`` for a matrix in band storage (LAPACK ``gbsv``, pivoting)."""
    n = band.shape[0]
    ab = np.zeros((WIDTH, n))
    i = np.arange(n)[:, None]
    k = np.arange(WIDTH)[None, :]
    j = i + k - BW
    ok = (j >= 0) & (j < n)
    rows = np.broadcast_to(2 * BW - k, band.shape)  # ab[BW + i - j, j] = A[i, j]
    ab[rows[ok], j[ok]] = band[ok]
    return scipy.linalg.solve_banded((BW, BW), ab, rhs)
