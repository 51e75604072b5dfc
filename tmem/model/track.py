"""Three-layer slab track in the moving frame: mesh, supports, pads, assembly (SPEC 2).

Global DOFs: node ``i`` carries ``[ya, phia, yb, phib, yc, phic]`` at ``6 i .. 6 i + 5``
(rail, slab, base; m and rad, upward positive). Matrices are assembled over all nodes and
then restricted to the free DOFs (both end nodes removed for ``boundary="fixed"``).

Time enters ``C`` and ``K`` only through the pad positions
``r_p(t) = p Ls - V t - x_start`` (pads fixed in the ground, moving at ``-V`` in the mesh).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from tmem.model.beam import Section, gauss, layer_integrands, shape_functions

LAYERS = ("rail", "slab", "base")
DOFS_PER_NODE = 6


@dataclass(frozen=True)
class Support:
    """Spring-dashpot support: ``k`` (N/m per metre or per pad), ``c`` (N s/m likewise)."""

    k: float
    c: float


#: Largest gain ``c V / (kappa G A)`` of a discrete pad's damping ``c`` on a Timoshenko
#: rail that the moving mesh resolves (docs/configuration.md, "Valid ranges"): the
#: pad's convective force ``-c V y'`` acts on the rail's slope, which holds the shear
#: strain of the element the pad is in, so a pad feeds back through the rail's shear
#: stiffness ``kappa G A``, and that strain jumps each time the pad crosses a node.
#: Measured on the default mesh, at 200 and 350 km/h alike: a smooth passage stays
#: bounded up to a gain of 2.8 and grows without bound at 4.4; up to a gain of 1 its
#: contact force extremes are within 2.1 % of a mesh with half the fine and a quarter of
#: the coarse elements (the pad-passing error of SPEC 2.1, which grows with the damping
#: that stiffens the pads: 0.3 % at the default), at 2 within 4.7 %. An Euler-Bernoulli
#: rail, with no shear strain, stays bounded at any damping.
PAD_DAMPING_GAIN = 1.0


@dataclass(frozen=True)
class TrackParams:
    """Physical description of the track (SI)."""

    rail: Section
    slab: Section
    base: Section
    pad: Support
    pad_spacing: float
    mortar: Support
    subgrade: Support
    discrete_pads: bool = True
    fixed_ends: bool = True
    mortar_width: float = 1.275
    subgrade_width: float = 1.625

    def pad_damping_limit(self, speed: float) -> float:
        """Largest pad damping (N s/m per pad) the moving mesh resolves at ``speed``
        (m/s): :data:`PAD_DAMPING_GAIN` ``kappa G A / V`` of the rail for discrete pads
        on a Timoshenko rail; unbounded for smeared pads or an Euler-Bernoulli rail."""
        r = self.rail
        if not self.discrete_pads or r.euler_bernoulli:
            return math.inf
        return PAD_DAMPING_GAIN * r.kappa * r.G * r.area / speed

    @property
    def sections(self) -> tuple[Section, Section, Section]:
        """Rail, slab, base."""
        return self.rail, self.slab, self.base

    def continuous_supports(self) -> list[tuple[int, int | None, Support]]:
        """``(upper layer, lower layer or None for the ground, Support)`` per metre of
        track: the smeared pads (``discrete_pads=False``), the mortar, the subgrade."""
        out = []
        if not self.discrete_pads:
            per_metre = Support(self.pad.k / self.pad_spacing, self.pad.c / self.pad_spacing)
            out.append((0, 1, per_metre))
        out.append((1, 2, self.mortar))
        out.append((2, None, self.subgrade))
        return out


@dataclass(frozen=True)
class LoadProbes:
    """Point loads read from the state: probe ``i``'s load is
    ``sum_k disp[i, k] Z[dofs[i, k]] + vel[i, k] V[dofs[i, k]]`` (``Z`` free DOFs, ``V``
    their velocity; unused slots have zero coefficients on DOF 0)."""

    dofs: np.ndarray
    disp: np.ndarray
    vel: np.ndarray

    def loads(self, Z: np.ndarray, V: np.ndarray) -> np.ndarray:
        """The probes' loads (N or Pa) for state ``Z`` and velocity ``V``."""
        return np.sum(self.disp * Z[self.dofs] + self.vel * V[self.dofs], axis=1)


def build_mesh(anchors, length: float, element_length: float) -> np.ndarray:
    """Node coordinates ``r`` (m) on ``[-length/2, length/2]`` with a node at every anchor.

    Each interval between consecutive anchors (and the domain ends) is split into the
    fewest equal elements no longer than ``element_length``.
    """
    half = length / 2.0
    points = np.unique(np.concatenate([[-half, half], np.asarray(anchors, dtype=float)]))
    nodes = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = int(np.ceil((b - a) / element_length - 1e-9))
        nodes.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(nodes)


def graded_mesh(
    anchors, length: float, element_length: float, fine_zone: float, growth: float,
    coarse_length: float,
) -> np.ndarray:  # fmt: skip
    """Node coordinates ``r`` (m) on ``[-length/2, length/2]``, a node at every anchor,
    fine only near the anchors (the wheels or loads).

    The target element length at distance ``d`` (m) from the nearest anchor is
    ``h(d) = min(coarse_length, element_length + (growth - 1) max(d - fine_zone, 0))``:
    ``element_length`` within ``fine_zone`` of an anchor, then growing geometrically by
    ``growth`` per element (``h`` grows by ``growth - 1`` per metre), up to
    ``coarse_length``. Each interval between consecutive anchors (and the domain ends)
    gets the fewest elements with ``int dr / h <= 1`` each, placed at equal increments
    of that integral, so no element is longer than its target (to the quadrature of
    the integral, on a grid of ``element_length / 8``).
    """
    half = length / 2.0
    anchors = np.unique(np.asarray(anchors, dtype=float))
    points = np.unique(np.concatenate([[-half, half], anchors]))

    def target(r):
        d = np.min(np.abs(r[:, None] - anchors[None, :]), axis=1)
        grown = element_length + (growth - 1.0) * np.maximum(d - fine_zone, 0.0)
        return np.minimum(coarse_length, grown)

    nodes = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        r = np.linspace(a, b, 8 * int(np.ceil((b - a) / element_length)) + 1)
        w = 1.0 / target(r)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(r))])
        n = int(np.ceil(cum[-1] - 1e-9))
        inner = np.interp(np.arange(1, n) * cum[-1] / n, cum, r)
        nodes.append(np.concatenate([inner, [b]]))
    return np.concatenate(nodes)


def _layer_slice(layer: int) -> list[int]:
    """Element-local indices (0..11) of one layer's ``[y_i, phi_i, y_j, phi_j]``."""
    return [2 * layer, 2 * layer + 1, 6 + 2 * layer, 6 + 2 * layer + 1]


def _deflection_vector(layer: int, ny: np.ndarray) -> np.ndarray:
    """Deflection shape functions of one layer placed in the 12-DOF element vector."""
    out = np.zeros(ny.shape[:-1] + (12,))
    out[..., _layer_slice(layer)] = ny
    return out


class Track:
    """Finite-element track in the moving frame at speed ``V`` (m/s).

    Builds the phase-independent parts once (``M``, beam, convective and continuous
    support terms) and adds the pad terms for any time ``t`` on demand.
    """

    def __init__(self, params: TrackParams, nodes: np.ndarray, speed: float, x_start: float = 0.0):
        self.params = params
        self.nodes = np.asarray(nodes, dtype=float)
        self.speed = float(speed)
        self.x_start = float(x_start)
        self.n_nodes = len(self.nodes)
        self.n_elements = self.n_nodes - 1
        self.lengths = np.diff(self.nodes)
        self.n_dof_all = DOFS_PER_NODE * self.n_nodes
        fixed = np.zeros(self.n_dof_all, dtype=bool)
        if params.fixed_ends:
            fixed[:DOFS_PER_NODE] = True
            fixed[-DOFS_PER_NODE:] = True
        self.free = np.flatnonzero(~fixed)
        self.n_dof = len(self.free)
        self._free_index = np.full(self.n_dof_all, -1)
        self._free_index[self.free] = np.arange(self.n_dof)
        self._assemble_constant()

    # -- indexing ---------------------------------------------------------------------
    def dof(self, node: int, layer: int, rotation: bool = False) -> int:
        """Free-DOF index of a node's deflection (or rotation) in ``layer`` (0 rail, 1 slab,
        2 base); raises if that DOF is fixed."""
        i = self._free_index[DOFS_PER_NODE * node + 2 * layer + int(rotation)]
        if i < 0:
            raise ValueError(f"DOF of node {node}, layer {layer} is fixed")
        return int(i)

    def node_at(self, r: float) -> int:
        """Index of the node at ``r`` (m); raises if no node sits there."""
        i = int(np.argmin(np.abs(self.nodes - r)))
        if abs(self.nodes[i] - r) > 1e-9:
            raise ValueError(f"no node at r = {r} m")
        return i

    def layer_deflection(self, u_free: np.ndarray, layer: int) -> np.ndarray:
        """Nodal deflection of one layer (m, zero at fixed DOFs) from free DOFs ``u_free``.

        ``u_free`` may carry leading batch axes.
        """
        full = np.zeros(u_free.shape[:-1] + (self.n_dof_all,))
        full[..., self.free] = u_free
        return full[..., 2 * layer :: DOFS_PER_NODE]

    def layer_dofs(self, layer: int) -> np.ndarray:
        """Free-DOF indices of all free deflections of one layer."""
        idx = self._free_index[2 * layer :: DOFS_PER_NODE]
        return idx[idx >= 0]

    # -- assembly ---------------------------------------------------------------------
    def element_matrices(self, lengths, beams: bool = True) -> np.ndarray:
        """Phase-independent 12x12 element matrices ``[len(lengths), 3, 12, 12]`` (``M``,
        ``C``, ``K``; SI) of elements of the given lengths (m): beams with their
        moving-frame terms and the continuous supports, integrated point by point (the
        summation order every engine's matrices share); ``beams=False``: the supports'
        terms alone (:mod:`tmem.solve.lanes`). Elementwise over the lengths: each
        element's matrices have the bits a length on its own gets."""
        V = self.speed
        le = np.atleast_1d(np.asarray(lengths, dtype=float))
        m, c, k = np.zeros((3, len(le), 12, 12))
        supports = self.params.continuous_supports()
        points, weights = gauss(le[:, None])  # weights [len(le), points]
        for q, xi in enumerate(points):
            w = weights[:, q, None, None]
            for layer, section in enumerate(self.params.sections if beams else ()):
                lm = layer_integrands(section, xi, le)
                ix = np.ix_(_layer_slice(layer), _layer_slice(layer))
                m[:, ix[0], ix[1]] += w * lm.mass
                c[:, ix[0], ix[1]] += w * (-2.0 * V * lm.gyro)
                k[:, ix[0], ix[1]] += w * (lm.stiffness - V * V * lm.convective)
            for upper, lower, support in supports:
                d, dd = self._relative(upper, lower, xi, le)
                c += ((w[:, 0] * support.c) * d)[:, :, None] * d[:, None, :]
                k += w * ((support.k * d)[:, :, None] * d[:, None, :]
                          - ((support.c * V) * d)[:, :, None] * dd[:, None, :])  # fmt: skip
        return np.stack([m, c, k], axis=1)

    def _relative(self, upper: int, lower: int | None, xi, le):
        """Relative deflection ``D = N_upper - N_lower`` and ``D'`` as 12-vectors
        ``[len(xi), 12]`` at local coordinates ``xi`` of elements of length ``le`` (m; a
        number, or one per point)."""
        sections = self.params.sections
        ny, _, dny, _ = shape_functions(xi, le, sections[upper].omega(le))
        d = _deflection_vector(upper, ny)
        dd = _deflection_vector(upper, dny)
        if lower is not None:
            ny, _, dny, _ = shape_functions(xi, le, sections[lower].omega(le))
            d -= _deflection_vector(lower, ny)
            dd -= _deflection_vector(lower, dny)
        return d, dd

    def _assemble_constant(self):
        lengths, which = np.unique(self.lengths, return_inverse=True)
        blocks = self.element_matrices(lengths)
        #: ``[3, n_elements, 12, 12]``: M, C and K of every element without the pads.
        self.element_blocks = blocks[which.ravel()].transpose(1, 0, 2, 3)
        elements = np.arange(self.n_elements)
        self._M, self._C0, self._K0 = (self._scatter(elements, b) for b in self.element_blocks)

    def _scatter(self, elements: np.ndarray, mats: np.ndarray) -> sp.csr_matrix:
        """Assemble 12x12 matrices of the given elements into a free-DOF sparse matrix."""
        if len(elements) == 0:
            return sp.csr_matrix((self.n_dof, self.n_dof))
        dofs = DOFS_PER_NODE * elements[:, None] + np.arange(12)[None, :]
        rows = np.repeat(dofs, 12, axis=1).ravel()
        cols = np.tile(dofs, (1, 12)).ravel()
        vals = mats.reshape(len(elements), -1).ravel()
        ri = self._free_index[rows]
        ci = self._free_index[cols]
        keep = (ri >= 0) & (ci >= 0)
        return sp.csr_matrix((vals[keep], (ri[keep], ci[keep])), shape=(self.n_dof, self.n_dof))

    def pad_positions(self, t: float) -> np.ndarray:
        """Moving-frame positions ``r`` (m) of the pads inside the domain at time ``t``."""
        p = self.params
        shift = self.speed * t + self.x_start
        lo = int(np.ceil((self.nodes[0] + shift) / p.pad_spacing - 1e-12))
        hi = int(np.floor((self.nodes[-1] + shift) / p.pad_spacing + 1e-12))
        return np.arange(lo, hi + 1) * p.pad_spacing - shift

    def pad_blocks(self, t: float):
        """The discrete pads at time ``t``: ``(elements, C_pad, K_pad)``, the element of
        each pad and its 12x12 damping and stiffness (empty for smeared pads). A pad
        exactly on a node belongs to the element on its right; each element holds at
        most one pad (``element_length <= spacing``)."""
        if not self.params.discrete_pads:
            return np.zeros(0, dtype=int), np.zeros((0, 12, 12)), np.zeros((0, 12, 12))
        r = self.pad_positions(t)
        e = np.clip(np.searchsorted(self.nodes, r, side="right") - 1, 0, self.n_elements - 1)
        if len(np.unique(e)) != len(e):
            raise ValueError("more than one pad in an element: element_length > spacing")
        pad, V = self.params.pad, self.speed
        le = self.lengths[e]
        d, dd = self._relative(0, 1, (r - self.nodes[e]) / le, le)
        c = (pad.c * d)[:, :, None] * d[:, None, :]
        k = (pad.k * d)[:, :, None] * d[:, None, :] - ((pad.c * V) * d)[:, :, None] * dd[:, None, :]
        return e, c, k

    def pad_matrices(self, t: float):
        """Pad contributions ``(C_pad, K_pad)`` at time ``t`` as sparse matrices."""
        e, c, k = self.pad_blocks(t)
        return self._scatter(e, c), self._scatter(e, k)

    def load_probes(self, t: float) -> list[LoadProbes]:
        """Where the designer's loads are read at time ``t`` (SPEC 7), one
        :class:`LoadProbes` per group of :data:`tmem.metrics.LOAD_METRICS`: the pads
        (:meth:`pad_probes`), then the mortar and the subgrade (:meth:`support_probes`)."""
        return [self.pad_probes(t), *self.support_probes()]

    def pad_probes(self, t: float) -> LoadProbes:
        """Every pad at its position at time ``t`` (N; smeared pads: the law times ``Ls``
        at every element's midpoint)."""
        p = self.params
        if not p.discrete_pads:
            return self._probes(0, 1, np.arange(self.n_elements), np.full(self.n_elements, 0.5),
                                p.pad, 1.0)  # fmt: skip
        r = self.pad_positions(t)
        e = np.clip(np.searchsorted(self.nodes, r, side="right") - 1, 0, self.n_elements - 1)
        return self._probes(0, 1, e, (r - self.nodes[e]) / self.lengths[e], p.pad, 1.0)

    def support_probes(self) -> list[LoadProbes]:
        """The mortar and the subgrade at every element's midpoint, as line loads divided
        by ``mortar_width`` and ``subgrade_width`` (Pa); they do not depend on time."""
        p = self.params
        mid = np.arange(self.n_elements)
        half = np.full(self.n_elements, 0.5)
        return [self._probes(1, 2, mid, half, p.mortar, p.mortar_width),
                self._probes(2, None, mid, half, p.subgrade, p.subgrade_width)]  # fmt: skip

    def _probes(self, upper, lower, elements, xi, support: Support, width: float) -> LoadProbes:
        """Compressive load ``-(k D + c DD/Dt) / width`` of ``support`` between layers
        ``upper`` and ``lower`` at local ``xi`` of ``elements`` (``D/Dt = d/dt - V d/dr``)."""
        le = self.lengths[elements]
        d, dd = self._relative(upper, lower, xi, le)
        layers = [upper] if lower is None else [upper, lower]
        local = np.concatenate([_layer_slice(i) for i in layers])
        local = np.pad(local, (0, 8 - len(local)), constant_values=local[0])
        keep = np.arange(8) < 4 * len(layers)
        dofs = self._free_index[DOFS_PER_NODE * elements[:, None] + local[None, :]]
        on = keep[None, :] & (dofs >= 0)
        disp = np.where(on, -(support.k * d - support.c * self.speed * dd)[:, local], 0.0) / width
        vel = np.where(on, -support.c * d[:, local], 0.0) / width
        return LoadProbes(np.where(on, dofs, 0), disp, vel)

    @property
    def M(self) -> sp.csr_matrix:
        """Mass matrix (kg, free DOFs)."""
        return self._M

    def CK(self, t: float):
        """``(C(t), K(t))`` computing the pad terms once."""
        c, k = self.pad_matrices(t)
        return self._C0 + c, self._K0 + k
