"""The track's matrices of a batch whose lanes carry their own supports, from parts the
lanes share (the per-lane engine, :class:`~tmem.solve.batched.BatchedEngine`).

``C`` and ``K`` are affine in the six support values ``theta = (k1, c1, k2, c2, k3, c3)``
(pad, mortar, subgrade; N/m and N s/m per pad or per metre, SPEC 2):

    C_q = C_beams + sum_j theta_j C_j,q,    K_q = K_beams + sum_j theta_j K_j,q,

``C_j``, ``K_j`` the supports' terms alone with value ``j`` 1 and the others 0, the beams'
(with their moving-frame terms) in ``C_beams``, ``K_beams``; only the discrete pads'
depend on the phase ``q``. A lane's ``A_q = K_q + a0 M + a1 C_q`` is combined from them,
factorised and solved for its wheels by Taichi kernels: the matrices a model of those
values has, to round-off (its sums run in another order).
"""

from dataclasses import replace

import numpy as np
import taichi as ti

from tmem.model.track import Support, Track, TrackParams
from tmem.solve.assembly import BW, band_mass, gather, restrict_band
from tmem.solve.plan import Plan

#: The support values in ``theta``'s order: (support, "k" or "c").
VALUES = tuple((s, v) for s in ("pad", "mortar", "subgrade") for v in ("k", "c"))
#: Where the dampers' values sit in ``theta`` (only they enter ``C``).
DAMPERS = (1, 3, 5)


def support_values(params: TrackParams) -> np.ndarray:
    """``theta`` of ``params``."""
    return np.array([getattr(getattr(params, s), v) for s, v in VALUES])


class SupportParts:
    """The parts of ``track``'s band matrices over its free DOFs, in every phase of
    ``plan``: ``M``; ``C_beams``, ``K_beams`` ``[n, WIDTH]``; ``C_j``, ``K_j``
    ``[6, n, WIDTH]`` without the discrete pads; the discrete pads' ``C_pads``, ``K_pads``
    ``[2, phases, n, WIDTH]`` (for ``k1`` and ``c1``)."""

    def __init__(self, track: Track, plan: Plan):
        self.plan, self.track = plan, track
        self.bare = bare_params(track)
        self.M = band_mass(track)
        bare = self.uniform(0.0, 0.0)
        self.C_beams, self.K_beams = (self._band(b) for b in bare.element_blocks[1:])
        lengths, which = np.unique(track.lengths, return_inverse=True)
        shape = (len(VALUES), *self.M.shape)
        self.C_j, self.K_j = np.zeros(shape), np.zeros(shape)
        shape = (2, plan.n_phases, *self.M.shape)
        self.C_pads, self.K_pads = np.zeros(shape), np.zeros(shape)
        for j, (s, v) in enumerate(VALUES):
            one = Support(1.0, 0.0) if v == "k" else Support(0.0, 1.0)
            unit = self._track(replace(bare.params, **{s: one}))
            blocks = unit.element_matrices(lengths, beams=False)[which.ravel()]
            self.C_j[j], self.K_j[j] = self._band(blocks[:, 1]), self._band(blocks[:, 2])
            if s != "pad":
                continue
            for q in range(plan.n_phases):
                e, c_pad, k_pad = unit.pad_blocks(plan.time(q))
                for out, pad in ((self.C_pads, c_pad), (self.K_pads, k_pad)):
                    blocks = np.zeros((track.n_elements, 12, 12))
                    blocks[e] = pad
                    out[j, q] = self._band(blocks)
        # The parts of A_q = K_q + a0 M + a1 C_q, and of K_0 - K_q (the pads' alone).
        self.A_beams = self.K_beams + plan.a0 * self.M + plan.a1 * self.C_beams
        self.A_j = self.K_j + plan.a1 * self.C_j
        self.A_pads = self.K_pads + plan.a1 * self.C_pads
        self.dK_pads = self.K_pads[:, :1] - self.K_pads

    def uniform(self, k: float, c: float) -> Track:
        """The track with every support ``Support(k, c)``."""
        s = Support(k, c)
        return self._track(replace(self.track.params, pad=s, mortar=s, subgrade=s))

    def _track(self, params: TrackParams) -> Track:
        t = self.track
        return Track(params, t.nodes, t.speed, t.x_start)

    def _band(self, blocks: np.ndarray) -> np.ndarray:
        return restrict_band(gather(blocks), self.track.free)

    def dampers(self) -> dict:
        """The parts of ``C_q`` (band storage): the beams' ``[n, WIDTH]``, then per damper
        (``DAMPERS``) the unit terms, the pads' per phase ``[phases, n, WIDTH]``:
        ``C_q = beams + c1 pads_q + c2 mortar + c3 subgrade``."""
        pad, mortar, subgrade = DAMPERS
        return {"beams": self.C_beams, "pads": self.C_j[pad][None] + self.C_pads[1],
                "mortar": self.C_j[mortar], "subgrade": self.C_j[subgrade]}  # fmt: skip

    def bands(self, theta: np.ndarray, damping: bool = True, out: np.ndarray | None = None):
        """``(A, C, K_0 - K_q)`` ``[phases, n, WIDTH]`` of one lane of values ``theta``
        (``damping`` False: ``C`` None; ``A`` into ``out`` if given, C-contiguous), each
        from its parts in one pass over the phases (the pads' parts' product, then the
        phase-free sum)."""
        pads = theta[:2]
        A = np.empty(self.A_pads.shape[1:]) if out is None else out
        np.dot(pads, self.A_pads.reshape(2, -1), out=A.reshape(-1))
        A += self.A_beams + np.tensordot(theta, self.A_j, 1)
        C = None
        if damping:
            C = np.tensordot(pads, self.C_pads, 1)
            C += self.C_beams + np.tensordot(theta, self.C_j, 1)
        return A, C, np.tensordot(pads, self.dK_pads, 1)


@ti.kernel
def _solve_columns_kernel(lu: ti.types.ndarray(dtype=ti.f64, ndim=3),
                          rows: ti.types.ndarray(dtype=ti.i32, ndim=1),
                          y: ti.types.ndarray(dtype=ti.f64, ndim=3)):  # fmt: skip
    for q, j in ti.ndrange(lu.shape[0], rows.shape[0]):
        n = lu.shape[1]
        for i in range(n):  # L y = e_rows[j], L unit lower
            acc = ti.select(i == rows[j], 1.0, 0.0)
            for k in range(ti.max(i - BW, 0), i):
                acc -= lu[q, i, k - i + BW] * y[q, k, j]
            y[q, i, j] = acc
        for ii in range(n):  # U x = y, the inverse pivot on the diagonal
            i = n - 1 - ii
            acc = y[q, i, j]
            for k in range(i + 1, ti.min(i + BW, n - 1) + 1):
                acc -= lu[q, i, k - i + BW] * y[q, k, j]
            y[q, i, j] = acc * lu[q, i, BW]


def solve_columns(lu: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``A_q^-1 E`` ``[phases, n, len(rows)]`` from the factors of
    :func:`~tmem.solve.assembly.banded_lu` ``[phases, n, WIDTH]``, ``E`` the unit columns
    of the DOFs ``rows``."""
    y = np.zeros((*lu.shape[:2], len(rows)))
    _solve_columns_kernel(np.ascontiguousarray(lu), np.asarray(rows, dtype=np.int32), y)
    return y


def bare_params(track: Track) -> tuple:
    """What a track's parts depend on: everything but its supports' values (a key)."""
    zero = Support(0.0, 0.0)
    params = replace(track.params, pad=zero, mortar=zero, subgrade=zero)
    return params, track.nodes.tobytes(), track.speed, track.x_start
