"""Batched engine: many realisations integrated at once by Taichi kernels (SPEC 5).

Same model, plan and Newmark scheme as :mod:`tmem.solve.reference`; what differs is how
the step is computed:

- one banded LU (no pivoting; ``A_q`` is dominated by the symmetric positive definite
  stiffness) per pad phase, shared by all realisations;
- exact contact condensation: with ``Z* = A_q^-1 rhs`` and ``Y_q = A_q^-1 B`` (precomputed),
  ``Z = Z* - Y_q F`` and Newton runs on the ``n_wheels`` forces only, with the compliance
  ``G_q = B^T Y_q``: ``R(F) = F - F_hertz(delta* - G_q F)``;
- realisations in blocks of ``lanes`` (a Taichi vector per DOF), so every operation runs
  on all lanes of a block at once and the compiler vectorises across realisations; blocks
  are the parallel loop; a lane's arithmetic never depends on the other lanes (Newton is
  masked per lane), so a realisation's result is the same in any batch, at any position,
  with any thread count;
- ``M``, ``C_q`` and the LU are applied by diagonals: a row's values are one vector
  field element (one address per row), each used diagonal's column offset is compiled in
  (the LU's factors fill 9 of the band's 11 on either side), and the state carries ``BW``
  zero DOFs beyond both ends, so that no term loads an index or tests the band's ends;
  ``diagonals="per_dof_type"`` (the default) compiles each of a node's six DOF types
  with its own diagonals (a quarter fewer terms than ``"shared"``, the same bits, a
  longer compile; docs/performance.md);
- the track's Newmark update of a step is done by the next step's forward pass, a few
  rows ahead of the rows it reads, so the state streams through the core once per step;
- the irregularity is evaluated at the wheels from each realisation's profile, and the
  SPEC 7 reductions are updated inside the kernel; full time series only for the
  realisations in ``record``.
"""

import os
from dataclasses import dataclass

import numpy as np
import taichi as ti
from taichi.lang.matrix import VectorType

from tmem.errors import ConvergenceError
from tmem.irregularity.synthesis import catmull_rom
from tmem.metrics import LOAD_METRICS, Reductions, metrics_from_reductions
from tmem.model import Model
from tmem.model.track import DOFS_PER_NODE, LAYERS
from tmem.result import CARBODY, SERIES, Result
from tmem.solve.assembly import (
    BW,
    band_damping_stiffness,
    band_mass,
    band_matvec,
    banded_lu,
    solve_band,
)
from tmem.solve.equilibrium import static_equilibrium
from tmem.solve.lanes import DAMPERS, SupportParts, bare_params, solve_columns, support_values
from tmem.solve.newton import newton_change
from tmem.solve.plan import NEWMARK_BETA, Plan
from tmem.solve.runtime import init_taichi, release

CPU_CHUNK = 512
#: Steps per kernel launch (bounds the wait for a KeyboardInterrupt to about a second).
STEPS_PER_LAUNCH = 1024
#: A per-lane engine's parts of ``C_q`` (:meth:`SupportParts.dampers`; a shared engine
#: holds ``C_q`` itself, ``c_diagonals``), shared by the lanes, which scale them by their
#: own dampers' values (``c_lane``).
DAMPING_PARTS = ("c_beams", "c_pads", "c_mortar", "c_subgrade")
#: The numpy code's interpolation and Newton stop, compiled into the kernels.
catmull_rom_ti = ti.func(catmull_rom)
newton_change_ti = ti.func(newton_change)
#: Channels of the recorded series (``BatchedEngine.series[slot, step, channel, wheel]``).
FORCE, RAIL, WHEEL, IRREGULARITY = (SERIES.index(name) for name in SERIES)
#: The fields that hold a model's matrices (BatchedEngine.load refills them) ...
MATRICES = ("lu_diagonals", "m_diagonals", "c_diagonals", "g_track", "z0_track", "layer", "rail",
            "y_track", "y_start", "compliance", "y_veh", "a_veh_inv", "m_veh", "c_veh",
            "k_veh", "g_veh", "z0_veh", "delta0", "wheel", "r_wheel", "f0", "pad_dofs",
            "pad_disp", "pad_vel", "pad_valid", "support_dofs", "support_disp", "support_vel",
            "support_group", *DAMPING_PARTS, "c_lane", "block_model")  # fmt: skip
#: ... and of those, the integer ones (indices), those kept in float64 (the static wheel
#: forces, where the contact Newton starts) and the band matrices, a vector per row.
INDICES = ("layer", "rail", "wheel", "y_start", "pad_dofs", "pad_valid", "support_dofs",
           "support_group", "block_model")  # fmt: skip
WIDE = ("f0",)
#: The fields a lane holds of its own in an engine whose lanes carry their own parameters
#: (``BatchedEngine(per_lane=True)``): a vector of lanes per entry behind a block axis,
#: but for those read per realisation (the contact Newton's), a row per lane. Where the
#: lanes of a block share their model (``per_block=True``), an entry per distinct model,
#: which the blocks of that model read (``block_model``: each block's).
LANE_FIELDS = ("lu_diagonals", "c_lane", "g_track", "z0_track", "y_track", "y_veh",
               "a_veh_inv", "m_veh", "c_veh", "k_veh", "g_veh", "z0_veh", "delta0", "pad_disp",
               "pad_vel", "support_disp", "support_vel", "compliance", "f0")  # fmt: skip
PER_REALISATION = ("compliance", "f0")
ROWS = ("lu_diagonals", "m_diagonals", "c_diagonals", "pad_dofs", "pad_disp", "pad_vel",
        "support_dofs", "support_disp", "support_vel", *DAMPING_PARTS)  # fmt: skip
#: How the band matrices' rows are compiled (``BatchedEngine(diagonals=...)``): every row
#: with the diagonals any row uses, or each DOF type of a node with its own.
ROW_PERIOD = {"shared": 1, "per_dof_type": DOFS_PER_NODE}
#: The Taichi type of a field from the dtype of the numpy array that fills it.
TI_DTYPE = {np.dtype(np.int32): ti.i32, np.dtype(np.float32): ti.f32, np.dtype(np.float64): ti.f64}
BODY_ACC = CARBODY.index("carbody_acceleration")
#: An entry of ``Y_q = A_q^-1 B`` or of the compliance below this fraction of its column's
#: largest is left out: within one step the track answers a wheel's force only within
#: ~10 m (``A_q`` is dominated by ``a0 M``), and what is left out is ~1e-18 of the sums
#: it would enter, below their round-off.
NEGLIGIBLE = 2.0**-64
WHEELS_PER_CAR = 4


@dataclass
class BatchOutput:
    """Metrics of every realisation of a batch and Results of the recorded ones."""

    metrics: list[dict]
    records: dict[int, Result]


def wheel_windows(y: np.ndarray, least: int) -> tuple[np.ndarray, int]:
    """For ``y[..., rows, wheels]`` (any leading phase axes): the first wheel ``start[i]``
    of each row's window of ``width`` consecutive wheels, the fewest that hold every
    entry of the row above ``NEGLIGIBLE`` of its column's largest (in any phase), and at
    least ``least`` (or all)."""
    big = np.abs(y) > NEGLIGIBLE * np.abs(y).max(axis=(*range(y.ndim - 2), -2), keepdims=True)
    big = big.reshape(-1, *y.shape[-2:]).any(axis=0)
    nw = y.shape[-1]
    own = np.argmax(np.abs(y).reshape(-1, *y.shape[-2:]).max(axis=0), axis=1)
    lo = np.where(big.any(axis=1), np.argmax(big, axis=1), own)
    hi = np.where(big.any(axis=1), nw - 1 - np.argmax(big[:, ::-1], axis=1), own)
    width = min(max(int(np.max(hi - lo + 1)), least), nw)
    return np.clip(lo, 0, nw - width), width


def bandwidth(g: np.ndarray) -> int:
    """The largest ``|j - m|`` of an entry of ``g[..., j, m]`` (any leading phase axes)
    above ``NEGLIGIBLE`` of its column's largest."""
    a = np.abs(g).reshape(-1, *g.shape[-2:]).max(axis=0)
    j, m = np.nonzero(a > NEGLIGIBLE * a.max(axis=0, keepdims=True))
    return int(np.max(np.abs(j - m)))


def diagonals(band: np.ndarray, period: int = 1) -> tuple[tuple[tuple[int, ...], ...], np.ndarray]:
    """The diagonals of band matrices ``band[..., n, WIDTH]`` by row type ``i % period``:
    per type, the column offsets ``j - i`` (ascending) of the diagonals that hold a
    nonzero in one of its rows (of any matrix), and their values ``[..., n, most
    offsets of a type]`` (a row's own first, zero after them and beyond the matrix's
    ends, as in band storage). A type with no nonzero has no offsets (an undamped
    track's ``C``); the values keep width 1 (a vector field of width zero cannot be
    built)."""
    offsets = band_offsets(band_used(band), period)
    return offsets, diagonal_values(band, offsets)


def band_used(band: np.ndarray) -> np.ndarray:
    """Where band matrices ``band[..., n, WIDTH]`` hold a nonzero (in any): ``[n, WIDTH]``."""
    return np.abs(band).reshape(-1, *band.shape[-2:]).max(axis=0) > 0


def band_offsets(used: np.ndarray, period: int) -> tuple[tuple[int, ...], ...]:
    """The offsets of :func:`diagonals` from where the matrices hold nonzeros."""
    n = used.shape[0]
    if n % period:
        raise ValueError(f"{n} rows are not whole periods of {period}")
    kept = [np.flatnonzero(used[d::period].any(axis=0)) for d in range(period)]
    return tuple(tuple(int(j) - BW for j in k) for k in kept)


def diagonal_values(band: np.ndarray, offsets) -> np.ndarray:
    """The values of :func:`diagonals` at ``offsets`` (one tuple per row type)."""
    period = len(offsets)
    values = np.zeros(band.shape[:-1] + (max(1, *(len(k) for k in offsets)),))
    for d, k in enumerate(offsets):
        values[..., d::period, : len(k)] = band[..., d::period, :][..., np.array(k, dtype=int) + BW]
    return values


@ti.data_oriented
class BatchedEngine:
    """Integrate ``batch_size`` realisations at a time.

    ``lanes``: realisations per vector block (8 suits AVX-512 with f64); ``threads``:
    CPU threads for the block loop; ``record``: realisation indices whose full time series
    are kept, with ``frames`` layer profiles over the window (see
    :meth:`~tmem.solve.plan.Plan.frame_steps`); ``profile_grid = (x0, dx, n)``: the common
    sample grid of the realisations' irregularity profiles (None: smooth rail). Call
    :meth:`run` with the realisation indices and their profiles. ``diagonals``: a key
    of ``ROW_PERIOD`` (the same bits either way). ``per_lane``: ``model`` is a list of
    models, one per realisation of the first run, alike but in their per-lane parameters
    (track supports, vehicle masses and suspension); each lane integrates its own
    (:meth:`load` the next run's), with the arithmetic it has alone. ``per_block`` (with
    ``per_lane``): the lanes of each block share one model (the same object), whose
    matrices the block holds once, not once per lane: the same numbers as ``per_lane``
    alone, a block streaming one model's factors a step, not one per lane.
    """

    def __init__(
        self,
        model: Model,
        plan: Plan,
        *,
        batch_size: int = 64,
        lanes: int = 8,
        threads: int | None = None,
        arch: str = "cpu",
        precision: str = "f64",
        newton_tol: float = 1e-8,
        max_iter: int = 50,
        record=(),
        frames: int = 0,
        profile_grid: tuple[float, float, int] | None = None,
        diagonals: str = "per_dof_type",
        per_lane: bool = False,
        per_block: bool = False,
    ):
        init_taichi(arch, precision, engine=self)
        self.period = ROW_PERIOD[diagonals]
        self.per_lane = per_lane
        self.per_block = per_lane and per_block
        # The lanes' own values as vectors of lanes (not one per block, nor shared).
        self.lane_vectors = per_lane and not per_block
        models = list(model) if per_lane else [model]
        self.model, self.plan = models[0], plan
        self.lanes = lanes
        self.threads = threads or os.cpu_count() or 1
        self.n_blocks = -(-batch_size // lanes)
        self.batch_size = self.n_blocks * lanes
        self.newton_tol, self.max_iter = newton_tol, max_iter
        self.record = sorted(set(int(r) for r in record))
        self.frame_steps = plan.frame_steps(frames)
        self.precision = precision
        self.real = ti.f32 if precision == "f32" else ti.f64
        self.profile_grid = tuple(profile_grid) if profile_grid and self.model.n_wheels else None
        self.irregular = self.profile_grid is not None
        self.n, self.nw = self.model.track.n_dof, self.model.n_wheels
        self._allocate(self._precompute(self._lane_models(models)))

    def _lane_models(self, models: list[Model]) -> list[Model]:
        """The models of every lane of a per-lane run (the last repeated to fill the
        blocks), or the shared model."""
        if not self.per_lane:
            return models
        if not 0 < len(models) <= self.batch_size:
            raise ValueError(f"1..{self.batch_size} models, one per realisation")
        rows = max(self.n_blocks, 2) * self.lanes
        models = models + [models[-1]] * (rows - len(models))
        L = self.lanes
        for b in range(0, rows, L) if self.per_block else ():
            if any(m is not models[b] for m in models[b : b + L]):
                raise ValueError(f"per_block: the lanes of block {b // L} carry other models")
        return models

    # -- precomputation (numpy, float64; the LU by a Taichi kernel) -----------------------
    def _precompute(self, models: list[Model]) -> dict:
        """What the kernels read of the lanes' models (``[model]``: one shared by every
        lane; else one per lane, alike but in the per-lane parameters): the arrays of the
        matrix fields (``MATRICES``; float64, int for indices), those of ``LANE_FIELDS``
        with a leading axis of the models, the static equilibrium ``Z0``, ``F0`` per model
        and the values the kernels are compiled with (``statics``). Raises ValueError if
        the models differ in anything but the per-lane fields."""
        own = {id(m): m for m in models}  # a model repeated (the padding) is computed once
        if self.per_lane:
            matrices = self._lane_track_matrices(list(own.values()), self._support_parts(models))
        else:
            matrices = [self._track_matrices(m) for m in own.values()]
        arrays = {key: self._model_arrays(m, mat, self.per_lane)
                  for (key, m), mat in zip(own.items(), matrices)}  # fmt: skip
        lanes = [arrays[id(m)] for m in models]
        # The models whose fields of LANE_FIELDS the kernels read: one per lane, or each
        # distinct model of the blocks once (so that the blocks of one model, which run
        # side by side, read one copy), then the last again to the number of blocks.
        owners = models
        if self.per_block:
            blocks = models[:: self.lanes]
            owners = list({id(m): m for m in blocks}.values())
            index = {id(m): k for k, m in enumerate(owners)}
            block_model = np.array([index[id(m)] for m in blocks])
            owners += [owners[-1]] * (len(blocks) - len(owners))
        first = lanes[0]
        for name, a in first.items():
            if name not in (*LANE_FIELDS, "lu", "c", "y_full", "Z0", "F0") and not all(
                np.array_equal(a, other[name]) for other in arrays.values()
            ):
                raise ValueError(f"the lanes' models differ in {name}, not a per-lane parameter")
        host = {name: first[name] for name in MATRICES if name in first}
        if self.per_block:
            host["block_model"] = block_model
        P = self.period
        m_offsets, host["m_diagonals"] = diagonals(first["m"], P)
        # The union of the lanes' diagonals; each distinct lane's values once.
        lu_offsets = band_offsets(np.any([band_used(a["lu"]) for a in arrays.values()], 0), P)
        values = {key: diagonal_values(a["lu"], lu_offsets) for key, a in arrays.items()}
        host["lu_diagonals"] = np.stack([values[id(m)] for m in owners])
        if self.per_block:  # each model's C_q, read as the LU is
            c_used = np.any([band_used(a["c"]) for a in arrays.values()], 0)
            c_offsets = band_offsets(c_used, P)
            c_values = {key: diagonal_values(a["c"], c_offsets) for key, a in arrays.items()}
            host["c_diagonals"] = np.stack([c_values[id(m)] for m in owners])
        elif self.per_lane:  # C_q from its parts, scaled by each lane's dampers
            c_offsets, damping = self._damping
            host.update(damping)
            dampers = [support_values(m.track.params)[list(DAMPERS)] for m in owners]
            host["c_lane"] = np.stack(dampers)
        else:
            c_offsets, host["c_diagonals"] = diagonals(first["c"], P)
        for name in LANE_FIELDS:
            if name in first:
                rows = models if name in PER_REALISATION else owners
                host[name] = np.stack([arrays[id(m)][name] for m in rows])
        nw = models[0].n_wheels
        # The forward pass updates a group of rows before it reads them: the groups that
        # the products reach beyond the row's own (see track_solve).
        reach = max(0, *(o for t in m_offsets + c_offsets for o in t))
        statics = {"lu_offsets": lu_offsets, "m_offsets": m_offsets, "c_offsets": c_offsets,
                   "lead": -(-reach // self.period),
                   "n_points": len(models[0].rail_dofs),  # wheels, or moving loads
                   "nu": models[0].vehicle.n_dof if nw else 1}  # fmt: skip
        if nw:
            # Each track row keeps the window of wheels whose Y reaches it, and the Newton
            # the band of wheels the compliance couples; at least a car's four, so that
            # one car keeps all of them and the arithmetic it had before trains. Lanes
            # share the union of their windows, each with zeros outside its own: a lane
            # adds the terms it adds alone, in the same order.
            windows = {key: wheel_windows(a["y_full"], WHEELS_PER_CAR) for key, a in arrays.items()}
            lo = np.min([s for s, _ in windows.values()], axis=0)
            hi = np.max([s + w for s, w in windows.values()], axis=0)
            y_width = int(np.max(hi - lo))
            start = np.clip(lo, 0, nw - y_width)
            near = np.arange(y_width)[None, :] + start[:, None]
            least = min(nw, WHEELS_PER_CAR) - 1
            widths = {key: max(bandwidth(a["compliance"]), least) for key, a in arrays.items()}
            row, col = np.indices((nw, nw))
            y_track, compliance = {}, {}
            for key, a in arrays.items():
                s, w = windows[key]
                inside = (near >= s[:, None]) & (near < s[:, None] + w)
                y_track[key] = np.where(inside, np.take_along_axis(a["y_full"], near[None], 2), 0)
                compliance[key] = np.where(np.abs(row - col) <= widths[key], a["compliance"], 0.0)
            host.update(y_track=np.stack([y_track[id(m)] for m in owners]), y_start=start,
                        compliance=np.stack([compliance[id(m)] for m in models]))  # fmt: skip
            v, c = models[0].vehicle, models[0].contact
            statics.update(bodies=tuple(int(i) for i in v.carbody_dofs),
                           pitches=tuple(int(i) for i in v.carbody_pitch_dofs),
                           hertz_G=float(getattr(c, "G", 0.0)),
                           linear_kc=float(getattr(c, "kc", 0.0)), y_width=y_width,
                           bandwidth=max(widths.values()))  # fmt: skip
        if not self.per_lane:
            host = {name: a[0] if name in LANE_FIELDS else a for name, a in host.items()}
        Z0, F0 = (np.stack([a[name] for a in lanes]) for name in ("Z0", "F0"))
        return {"matrices": host, "Z0": Z0, "F0": F0, "statics": statics}

    def _support_parts(self, models: list[Model]) -> SupportParts:
        """The parts the lanes' track matrices combine (:mod:`tmem.solve.lanes`), kept
        while the lanes' tracks differ only in their supports. Raises ValueError if
        the lanes' tracks differ in more."""
        bare = {bare_params(m.track) for m in models}
        if len(bare) > 1:
            raise ValueError("the lanes' tracks differ in more than their supports")
        parts = getattr(self, "_parts", None)
        if parts is None or parts.bare != next(iter(bare)):
            parts = self._parts = SupportParts(models[0].track, self.plan)
            self._unit_probes = [self._probes(parts.uniform(*kc)) for kc in ((1, 0), (0, 1))]
            rows = parts.dampers()
            used = np.any([band_used(a) for a in rows.values()], axis=0)
            offsets = band_offsets(used, self.period)
            self._damping = offsets, {f"c_{name}": diagonal_values(a, offsets)
                                      for name, a in rows.items()}  # fmt: skip
        return parts

    def _track_matrices(self, model: Model) -> dict:
        """The band matrices of ``model``'s track in full band storage: ``lu`` the factors
        of ``A_q`` per phase, ``m``, ``c`` per phase, ``dK`` = ``K_0 - K_q``, and ``y_full``
        = ``A_q^-1 B`` over every wheel (none for moving loads)."""
        plan = self.plan
        track = model.track
        M = band_mass(track)
        bands = [band_damping_stiffness(track, plan.time(q)) for q in range(plan.n_phases)]
        C = np.stack([b[0] for b in bands])
        A = np.stack([b[1] + plan.a0 * M + plan.a1 * b[0] for b in bands])
        out = {"lu": banded_lu(A), "m": M, "c": C, "dK": [bands[0][1] - b[1] for b in bands]}
        if model.n_wheels:
            nw = model.n_wheels
            rail_rhs = np.zeros((track.n_dof, nw))
            rail_rhs[model.rail_dofs, np.arange(nw)] = 1.0
            out["y_full"] = np.stack([solve_band(a, rail_rhs) for a in A])
        return out

    def _lane_track_matrices(self, models: list[Model], parts: SupportParts) -> list[dict]:
        """:meth:`_track_matrices` of each of ``models`` from the lanes' shared ``parts``
        (to round-off those of each model's own assembly, which a shared engine keeps
        bit for bit): every lane's factorisations in one kernel call, and its solves."""
        phases = self.plan.n_phases
        lu = np.empty((len(models), phases, *parts.M.shape))  # each lane's A_q, then its LU
        bands = [parts.bands(support_values(m.track.params), damping=self.per_block, out=A)
                 for m, A in zip(models, lu)]  # fmt: skip
        banded_lu(lu.reshape(-1, *parts.M.shape), overwrite=True)
        out = [{"lu": f, "m": parts.M, "dK": dK} for f, (_, _, dK) in zip(lu, bands)]
        if self.per_block:  # a block reads its model's C_q as a shared batch reads its own
            for lane, (_, C, _) in zip(out, bands):
                lane["c"] = C
        if models[0].n_wheels:
            y = solve_columns(lu.reshape(-1, *parts.M.shape), models[0].rail_dofs)
            for lane, y_full in zip(out, y.reshape(len(models), phases, *y.shape[1:])):
                lane["y_full"] = y_full
        return out

    def _model_arrays(self, model: Model, matrices: dict, lane: bool = False) -> dict:
        """The arrays of one model the kernels read (see :meth:`_precompute`): its track's
        ``matrices`` (:meth:`_track_matrices`), the other fields' arrays (``lane``: the
        probes from the lanes' unit probes), and the static equilibrium ``Z0``, ``F0``."""
        track = model.track
        n = track.n_dof
        host = {name: matrices[name] for name in ("lu", "m", "c") if name in matrices}
        dK = matrices["dK"]
        nw = model.n_wheels
        # Vehicle block: dense effective matrix, its inverse, and Y for the wheel DOFs.
        if nw:
            plan, v = self.plan, model.vehicle
            a_veh_inv = np.linalg.inv(v.K + plan.a0 * v.M + plan.a1 * v.C)
            e_wheel = np.zeros((v.n_dof, nw))
            e_wheel[v.wheel_dofs, np.arange(nw)] = 1.0
            y_veh = -a_veh_inv @ e_wheel
            y_full = matrices["y_full"]
            compliance = y_full[:, model.rail_dofs, :] - y_veh[v.wheel_dofs, :][None]
            host.update(a_veh_inv=a_veh_inv, y_veh=y_veh, y_full=y_full, compliance=compliance)
        # The state is the deviation from static equilibrium, u = Z - Z0: the solves then
        # carry round-off relative to the dynamic response, not to the static deflection
        # (and the vehicle's static suspension deflection drops out of the contact).
        # The static load out of balance in phase q, f - K_q Z0, is taken as
        # B F0 + (K_0 - K_q) Z0 (docs/model.md): K_0 - K_q holds only the moved pads, so
        # no product of the full stiffness with Z0 (~1e8 N on a rail DOF) leaves its
        # round-off behind as a spurious load.
        Z0, F0 = static_equilibrium(model)
        bf0 = model.B @ F0
        host["g_track"] = bf0[:n] + band_matvec(np.asarray(dK), Z0[:n])
        host["z0_track"] = Z0[:n]
        layer = np.full(n, -1)
        for i in range(len(LAYERS)):
            layer[track.layer_dofs(i)] = i
        host["layer"], host["rail"] = layer, model.rail_dofs
        probes = self._lane_probes(track) if lane else self._probes(track)
        host.update(probes, Z0=Z0, F0=F0)
        if nw:
            v = model.vehicle
            host.update(g_veh=bf0[n:], delta0=model.compression(Z0, np.zeros(nw)), m_veh=v.M,
                        c_veh=v.C, k_veh=v.K, z0_veh=Z0[n:], wheel=v.wheel_dofs,
                        r_wheel=model.wheel_positions, f0=F0)  # fmt: skip
        return host

    def _probes(self, track) -> dict:
        """The arrays of the designer's load probes (:meth:`Track.load_probes`): the pads
        per phase (``pad_valid`` 0 pads out the phases with fewer pads), the mortar's and
        the subgrade's (phase-independent) with the index of their group."""
        plan = self.plan
        phases = [track.pad_probes(plan.time(q)) for q in range(plan.n_phases)]
        most = max(len(pads.dofs) for pads in phases)
        out = {name: np.zeros((plan.n_phases, most, 8))
               for name in ("pad_dofs", "pad_disp", "pad_vel")}  # fmt: skip
        out["pad_valid"] = np.zeros((plan.n_phases, most))
        for q, pads in enumerate(phases):
            n = len(pads.dofs)
            out["pad_dofs"][q, :n], out["pad_disp"][q, :n], out["pad_vel"][q, :n] = (
                pads.dofs, pads.disp, pads.vel)  # fmt: skip
            out["pad_valid"][q, :n] = 1
        supports = track.support_probes()  # one phase: indexed as the pads are
        out["support_dofs"] = np.concatenate([g.dofs for g in supports])[None]
        out["support_disp"] = np.concatenate([g.disp for g in supports])[None]
        out["support_vel"] = np.concatenate([g.vel for g in supports])[None]
        groups = [np.full(len(g.dofs), k + 1) for k, g in enumerate(supports)]
        out["support_group"] = np.concatenate(groups)[None]
        return out

    def _lane_probes(self, track) -> dict:
        """:meth:`_probes` of ``track`` from those of the tracks of unit supports (a
        probe's load is linear in its support's values; see :meth:`_support_parts`)."""
        unit_k, unit_c = self._unit_probes
        p = track.params
        group = unit_k["support_group"][..., None]  # 1 the mortar, 2 the subgrade
        k = np.where(group == 1, p.mortar.k, p.subgrade.k)
        c = np.where(group == 1, p.mortar.c, p.subgrade.c)
        return {
            **unit_k,
            "pad_disp": p.pad.k * unit_k["pad_disp"] + p.pad.c * unit_c["pad_disp"],
            "pad_vel": p.pad.c * unit_c["pad_vel"],
            "support_disp": k * unit_k["support_disp"] + c * unit_c["support_disp"],
            "support_vel": c * unit_c["support_vel"],
        }

    def load(self, model) -> None:
        """Integrate ``model`` from now on (a per-lane engine: a list, one model per
        realisation of the next run): another model of the same shape (mesh, vehicle,
        contact law; other support or layer values, e.g. a sweep's next point), taken
        into this engine's fields so that its compiled kernels serve it (Taichi compiles
        a kernel anew for every engine, seconds each). Raises ValueError if the kernels
        would differ: another vehicle (a train's length, loads for a car), DOF count or
        support type, checked before anything of ``model`` is computed."""
        differs = ValueError("the model differs from the engine's in shape or contact law")
        models = list(model) if self.per_lane else [model]
        for m in models:
            if (m.n_wheels, m.track.n_dof, m.vehicle is None) != (
                self.nw, self.n, self.model.vehicle is None
            ):  # fmt: skip
                raise differs
        pre = self._precompute(self._lane_models(models))
        arrays = self._arrays(pre["matrices"])
        same = pre["statics"] == self._statics and all(
            self._shapes[name] == a.shape for name, a in arrays.items()
        )
        if not same:
            raise differs
        self.model = models[0]
        self._equilibrium(pre)
        for name, a in {**arrays, **self._schedule()}.items():
            getattr(self, name).from_numpy(a)

    def _equilibrium(self, pre: dict) -> None:
        """Keep the static equilibrium of the lanes' models: ``lane_Z0``, ``lane_F0``
        (one row per lane, or one shared), and ``Z0``, ``F0`` of the first."""
        self.lane_Z0, self.lane_F0 = pre["Z0"], pre["F0"]
        self.Z0, self.F0 = self.lane_Z0[0], self.lane_F0[0]

    def set_record(self, record) -> None:
        """Keep the time series of the realisations ``record`` from the next run on, as
        many as this engine was built with (its series fields hold that many)."""
        record = sorted(set(int(r) for r in record))
        if len(record) != len(self.record):
            raise ValueError(
                f"the engine records {len(self.record)} realisations, not {len(record)}"
            )
        self.record = record

    def _arrays(self, matrices: dict) -> dict:
        """The matrix fields' arrays in the engine's precision (indices as int32, WIDE as
        float64)."""
        npr = np.float32 if self.precision == "f32" else np.float64
        kind = {**dict.fromkeys(INDICES, np.int32), **dict.fromkeys(WIDE, np.float64)}
        out = {}
        for name in (name for name in MATRICES if name in matrices):
            a = np.asarray(matrices[name]).astype(kind.get(name, npr))
            if self.lane_vectors and name in LANE_FIELDS and name not in PER_REALISATION:
                # [block * lanes + lane, ...] -> [block, ..., lane]: a vector of lanes.
                a = np.moveaxis(a.reshape(-1, self.lanes, *a.shape[1:]), 1, -1)
            out[name] = np.ascontiguousarray(a)
        return out

    def _allocate(self, pre: dict):
        L = self.lanes
        self._equilibrium(pre)
        self._statics = pre["statics"]
        self.__dict__.update(self._statics)
        # At least two blocks: a field axis of length 1 is compiled differently, and a
        # realisation's round-off must not depend on the batch size.
        nb, n, nw = max(self.n_blocks, 2), self.n, max(self.nw, 1)
        real = self.real
        vec = ti.types.vector(L, real)

        # Every field in one SNode tree of this engine's own, freed by close().
        builder = ti.FieldsBuilder()

        def new(dtype, shape, pad=0):
            """A field of ``dtype`` over ``shape``; ``pad``: indices ``-pad .. -1`` and
            ``n .. n + pad - 1`` also exist on the last axis."""
            f = dtype.field() if isinstance(dtype, VectorType) else ti.field(dtype)
            shape = (shape,) if isinstance(shape, int) else tuple(shape)
            dense = builder.dense(ti.axes(*range(len(shape))), shape[:-1] + (shape[-1] + 2 * pad,))
            dense.place(f, offset=(0,) * (len(shape) - 1) + (-pad,))
            return f

        # Track state per block, one vector of lanes per DOF: Newmark's predictors
        # p = a0 u + a2 v + a and s = a1 u + v of the deviation u = Z - Z0 (see
        # update_track), and z_star, the right-hand side and then the solution without
        # contact forces; all three zero on BW DOFs beyond each end. u itself only after
        # the last step (_finish): during the run it is computed where it is needed.
        self.u = new(vec, (nb, n))
        self.v_track = new(vec, (nb, n))  # velocity, on recorded steps (the loads)
        for name in ("p_pred", "s_pred", "z_star"):
            setattr(self, name, new(vec, (nb, n), pad=BW))
        # The same for the vehicle, with its velocity (for the car-body acceleration).
        for name in ("u_veh", "p_veh", "s_veh", "v_veh", "rhs_veh", "z_star_veh"):
            setattr(self, name, new(vec, (nb, self.nu)))
        # Wheel forces (N) and irregularity under the wheels (m), per block ...
        self.force = new(vec, (nb, nw))
        self.z_wheel = new(vec, (nb, nw))
        # ... and per realisation for the contact Newton, with the compression (m) the
        # wheels would have without contact forces.
        self.delta_free = new(ti.f64, (nb * L, nw))
        self.z_wheel_r = new(ti.f64, (nb * L, nw))
        self.force_r = new(ti.f64, (nb * L, nw))
        # The model's matrices (MATRICES): the LU of A_q per phase, the diagonals of M and
        # C_q, static loads g_q, Z0; Y = A^-1 B of track (per phase) and vehicle,
        # G_q = B^T Y (m/N), the vehicle's matrices. load() refills them for another model.
        arrays = self._arrays(pre["matrices"])
        self._shapes = {name: a.shape for name, a in arrays.items()}
        for name, a in arrays.items():
            if self.lane_vectors and name in LANE_FIELDS and name not in PER_REALISATION:
                setattr(self, name, new(vec, a.shape[:-1]))
            elif name in ROWS:
                row = ti.types.vector(a.shape[-1], TI_DTYPE[a.dtype])
                setattr(self, name, new(row, a.shape[:-1]))
            else:
                setattr(self, name, new(TI_DTYPE[a.dtype], a.shape))
        # SPEC 7 reductions per lane.
        self.layer_min = new(vec, (nb, len(LAYERS)))
        self.force_max = new(vec, (nb, nw))
        self.force_min = new(vec, (nb, nw))
        self.unloaded = new(vec, (nb, nw))
        self.unloaded_any = new(vec, nb)
        n_cars = len(self._statics.get("bodies", ())) or 1
        self.acc_max = new(vec, (nb, n_cars))
        self.acc_sq = new(vec, (nb, n_cars))
        self.loads_max = new(vec, (nb, len(LOAD_METRICS)))
        self.failed = new(ti.i32, nb)
        # Time series of the recorded realisations: [slot, step, channel, wheel].
        self.n_rec_steps = len(self.plan.recorded_steps)
        self.acc_series = new(vec, (nb, self.n_rec_steps, n_cars))  # for Sperling's index
        n_rec = max(len(self.record), 1)
        self.rec_block = new(ti.i32, n_rec)
        self.rec_lane = new(ti.i32, n_rec)
        self.series = new(real, (n_rec, self.n_rec_steps, len(SERIES), self.n_points))
        self.carbody = new(real, (n_rec, self.n_rec_steps, len(CARBODY), n_cars))
        # Layer profiles: the track state Z of the recorded realisations on frame steps.
        self.frames = new(real, (n_rec, max(len(self.frame_steps), 1), n))
        if self.profile_grid is not None:
            self.prof_x0, self.prof_dx, self.prof_n = self.profile_grid
            self.profile_z = new(real, (self.batch_size, self.prof_n))
        # The plan, per step (see _schedule): phase, wheel position, ramp weight, index among
        # the recorded steps and among the frames (-1: not recorded, not a frame).
        schedule = self._schedule()
        for name, a in schedule.items():
            setattr(self, name, new(TI_DTYPE[a.dtype], len(a)))
        self._tree = builder.finalize()
        for name, a in {**arrays, **schedule}.items():
            getattr(self, name).from_numpy(a)

    def _schedule(self) -> dict:
        """The per-step arrays of the plan that the kernel reads (steps 1..n_steps):
        ``step_phase`` q, ``step_xs`` the ground position of the wheels of ``r = 0`` (m),
        ``step_ramp`` the irregularity ramp weight, ``step_record`` the step's index among
        the recorded steps and ``step_frame`` among the frames (-1 where none); and the
        Newmark factors of the time step, ``newmark``: with ``u`` the new deviation,
        ``a = a0 u - p_old`` and ``v = a1 u - s_old``, hence ``p = cp u - a2 s_old - p_old``
        (``cp = 2 a0 + a1 a2``, ``a2 = 1 / (beta dt)``) and ``s = 2 a1 u - s_old``."""
        plan = self.plan
        a2 = 1.0 / (NEWMARK_BETA * plan.dt)
        cp = 2.0 * plan.a0 + plan.a1 / (NEWMARK_BETA * plan.dt)
        steps = np.arange(1, plan.n_steps + 1)
        t = plan.time(steps)
        recorded = plan.recorded(steps)
        record = np.where(recorded, np.cumsum(recorded) - 1, -1)
        frame_of = np.full(max(int(recorded.sum()), 1), -1)
        frame_of[self.frame_steps] = np.arange(len(self.frame_steps))
        return {
            "step_phase": (steps % plan.n_phases).astype(np.int32),
            "step_xs": float(self.model.track.x_start) + plan.speed * t,
            "step_ramp": np.asarray(plan.ramp_weight(t), dtype=np.float64),
            "step_record": record.astype(np.int32),
            "step_frame": np.where(recorded, frame_of[np.maximum(record, 0)], -1).astype(np.int32),
            "newmark": np.array([plan.a1, a2, cp], dtype=np.float32 if self.precision == "f32"
                                else np.float64),
        }  # fmt: skip

    def close(self) -> None:
        """Free the engine's fields (it cannot run after this)."""
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None
        release(self)

    def _set_profiles(self, profiles):
        """Store each lane's profile samples (on the grid given at construction)."""
        if self.profile_grid is None:
            if any(p is not None for p in profiles) and self.nw:
                raise ValueError("this engine was built without profile_grid")
            return
        for p in profiles:
            if p is None or p.grid != self.profile_grid:
                x0, dx, n = self.profile_grid
                raise ValueError(f"every profile must be sampled on x0={x0}, dx={dx}, n={n}")
        npr = np.float32 if self.precision == "f32" else np.float64
        self.profile_z.from_numpy(np.stack([p.z for p in profiles]).astype(npr))

    # -- the step ---------------------------------------------------------------------
    # A matrix field's entry as block ``b`` reads it: one number every lane shares, or in
    # a per-lane engine the lanes' own, a vector, or where the block's lanes share a model
    # that model's number; a field of PER_REALISATION by the realisation's row
    # (``own_entry``).
    @ti.func
    def owner(self, b):
        """The index of block ``b``'s own entries: its model's where a block's lanes share
        one (``block_model``), else ``b``."""
        if ti.static(self.per_block):
            return self.block_model[b]
        else:
            return b

    @ti.func
    def entry(self, f: ti.template(), b, i):
        """``f[i]``."""
        if ti.static(self.per_lane):
            return f[self.owner(b), i]
        else:
            return f[i]

    @ti.func
    def entry2(self, f: ti.template(), b, i, j):
        """``f[i, j]``."""
        if ti.static(self.per_lane):
            return f[self.owner(b), i, j]
        else:
            return f[i, j]

    @ti.func
    def entry3(self, f: ti.template(), b, i, j, k):
        """``f[i, j, k]``."""
        if ti.static(self.per_lane):
            return f[self.owner(b), i, j, k]
        else:
            return f[i, j, k]

    @ti.func
    def row_entry(self, f: ti.template(), b, i, j, k: ti.template()):
        """Value ``k`` of row ``[i, j]`` of a field of ROWS."""
        if ti.static(self.lane_vectors):
            return f[b, i, j, k]
        elif ti.static(self.per_block):
            return f[self.owner(b), i, j][k]
        else:
            return f[i, j][k]

    @ti.func
    def own_entry(self, f: ti.template(), r, j):
        """``f[j]`` of realisation (row) ``r``, for a field of PER_REALISATION."""
        if ti.static(self.per_lane):
            return f[r, j]
        else:
            return f[j]

    @ti.func
    def own_entry3(self, f: ti.template(), r, q, j, m):
        """``f[q, j, m]`` of realisation (row) ``r``, for a field of PER_REALISATION."""
        if ti.static(self.per_lane):
            return f[r, q, j, m]
        else:
            return f[q, j, m]

    @ti.func
    def damping(self, b, q, i, k: ti.template()):
        """Value ``k`` of row ``i`` of ``C_q`` as block ``b`` reads it: shared, or in a
        per-lane engine the beams' part plus each damper's scaled by the lanes' own value
        (``c_lane``: c1, c2, c3), so that no lane streams a ``C_q`` of its own."""
        if ti.static(self.per_block):
            return self.c_diagonals[self.owner(b), q, i][k]
        elif ti.static(self.per_lane):
            own = ti.static(self.c_lane)
            o = self.owner(b)
            pads = own[o, 0] * self.c_pads[q, i][k]
            return self.c_beams[i][k] + pads + (own[o, 1] * self.c_mortar[i][k]
                                                + own[o, 2] * self.c_subgrade[i][k])  # fmt: skip
        else:
            return self.c_diagonals[q, i][k]

    @ti.func
    def lane_entry(self, f: ti.template(), b, lane, i):
        """``f[i]`` of one lane (a number)."""
        if ti.static(self.lane_vectors):
            return f[b, i][lane]
        elif ti.static(self.per_block):
            return f[self.owner(b), i]
        else:
            return f[i]

    @ti.func
    def hertz(self, delta):
        """Contact force and tangent at compression ``delta`` (scalar)."""
        d = ti.max(delta, 0.0)
        f = 0.0 * d
        k = 0.0 * d
        if ti.static(self.hertz_G > 0.0):
            g = ti.static(self.hertz_G)
            root = ti.sqrt(d / g)
            f = d * root / g
            k = 1.5 * root / g
        else:
            f = ti.static(self.linear_kc) * d
            k = ti.select(delta > 0.0, ti.static(self.linear_kc), 0.0)
        return f, k

    @ti.func
    def track_solve(self, b, q, prev):
        """``z_star = A_q^-1 (g_q + M p + C_q s)`` for block ``b``: the products, then
        forward and back substitution with the phase's LU (the engine's unavoidable
        work), by groups of ``period`` rows (row ``g * period + d`` has type ``d``).
        ``prev > 0``: step ``prev``'s Newmark update of the track is still to be done,
        and the forward pass does it group by group, ``lead`` groups ahead of the rows
        it reads (see :meth:`update_track`)."""
        L = ti.static(self.lanes)
        P = ti.static(self.period)
        groups = ti.static(self.n // self.period)
        lead = ti.static(self.lead)
        q_prev = self.step_phase[ti.max(prev, 1) - 1]
        rec_prev = self.step_record[ti.max(prev, 1) - 1] >= 0
        newmark = self.newmark_factors()
        # 1. right-hand side and forward substitution (L y = rhs), row by row. Beyond the
        # ends the state is zero and so are the band's values: those terms add 0 * 0.
        for g in range(-lead, groups):
            if prev > 0 and g + lead < groups:
                # A loop, not unrolled: the update is the same for every DOF type, and
                # unrolled it made the per-type kernel compile a third longer.
                for d in range(P):
                    self.update_track(b, q_prev, rec_prev, (g + lead) * P + d, newmark)
            if g >= 0:
                for d in ti.static(range(P)):
                    i = g * P + d
                    acc = ti.Vector.zero(self.real, L) + self.entry2(self.g_track, b, q, i)
                    m_row = self.m_diagonals[i]
                    for k, offset in ti.static(enumerate(self.m_offsets[d])):
                        acc += m_row[k] * self.p_pred[b, i + offset]
                    for k, offset in ti.static(enumerate(self.c_offsets[d])):
                        acc += self.damping(b, q, i, k) * self.s_pred[b, i + offset]
                    self.z_star[b, i] = self.lower_terms(b, q, i, d, acc)
        self.back_substitution(b, q)

    @ti.func
    def lower_terms(self, b, q, i, d: ti.template(), acc):
        """``acc - sum_j L_ij y_j`` over the LU's diagonals left of row ``i`` (of type
        ``d``; block ``b``, phase ``q``): row ``i`` of the forward substitution, ``y`` in
        ``z_star``."""
        for k, offset in ti.static(enumerate(self.lu_offsets[d])):
            if ti.static(offset < 0):
                acc -= self.row_entry(self.lu_diagonals, b, q, i, k) * self.z_star[b, i + offset]
        return acc

    @ti.func
    def back_substitution(self, b, q):
        """``z_star = U^-1 z_star`` for block ``b`` in phase ``q``: Z*, the track without
        contact forces."""
        P = ti.static(self.period)
        groups = ti.static(self.n // self.period)
        for gg in range(groups):
            g = groups - 1 - gg
            for dd in ti.static(range(P)):
                d = ti.static(P - 1 - dd)
                i = g * P + d
                acc = self.z_star[b, i]
                for k, offset in ti.static(enumerate(self.lu_offsets[d])):
                    if ti.static(offset > 0):
                        lu = self.row_entry(self.lu_diagonals, b, q, i, k)
                        acc -= lu * self.z_star[b, i + offset]
                pivot = ti.static(self.lu_offsets[d].index(0))
                self.z_star[b, i] = acc * self.row_entry(self.lu_diagonals, b, q, i, pivot)

    @ti.func
    def vehicle_solve(self, b):
        """``z_star_veh = A_U^-1 (g_U + M_U p_veh + C_U s_veh)`` for block ``b``, then the
        wheels' compression without contact forces, unpacked per realisation."""
        L = ti.static(self.lanes)
        nu = ti.static(self.nu)
        # The vehicle's loops are not unrolled (unlike the track's): unrolled, they are
        # most of the kernel's code, and Taichi's compile time grows with its square.
        for k in range(nu):
            acc = ti.Vector.zero(self.real, L) + self.entry(self.g_veh, b, k)
            for m in range(nu):
                acc += (self.entry2(self.m_veh, b, k, m) * self.p_veh[b, m]
                        + self.entry2(self.c_veh, b, k, m) * self.s_veh[b, m])  # fmt: skip
            self.rhs_veh[b, k] = acc
        for k in range(nu):
            acc = ti.Vector.zero(self.real, L)
            for m in range(nu):
                acc += self.entry2(self.a_veh_inv, b, k, m) * self.rhs_veh[b, m]
            self.z_star_veh[b, k] = acc
        for j in ti.static(range(self.nw)):
            ds = (self.z_star[b, self.rail[j]] - self.z_star_veh[b, self.wheel[j]]
                  + self.entry(self.delta0, b, j))  # fmt: skip
            for l in ti.static(range(L)):
                self.delta_free[b * L + l, j] = ds[l]

    @ti.func
    def newton_increment(self, row, q, ds, F):
        """One condensed Newton step on the wheel forces ``F`` (N) of realisation ``row``:
        ``delta = ds - G_q F``, ``R = F - F_hertz(delta)``, ``(I + K_t G_q) dF = R``
        (Gaussian elimination; the matrix is close to the identity scaled by contact
        stiffness times compliance, no pivoting needed) within the compliance's
        ``bandwidth`` (wheels farther apart do not feel each other within a step; one
        car's four all do), where the elimination keeps its nonzeros. Returns ``(dF,
        change)``. The loops are not unrolled: unrolled over a train's wheels they were
        ``nw^3`` statements, and the compile time grows faster than the code."""
        nw = ti.static(self.nw)
        w = ti.static(self.bandwidth)
        delta = ds
        for j in range(nw):
            for m in range(ti.max(j - w, 0), ti.min(j + w + 1, nw)):
                delta[j] -= self.own_entry3(self.compliance, row, q, j, m) * F[m]
        R = ti.Vector.zero(ti.f64, nw)
        J = ti.Matrix.identity(ti.f64, nw)
        for j in range(nw):
            fh, kt = self.hertz(delta[j])
            R[j] = F[j] - fh
            for m in range(ti.max(j - w, 0), ti.min(j + w + 1, nw)):
                J[j, m] += kt * self.own_entry3(self.compliance, row, q, j, m)
        for c in range(nw):  # the band keeps its width: no fill beyond it
            for r in range(c + 1, ti.min(c + w + 1, nw)):
                f = J[r, c] / J[c, c]
                for m in range(c, ti.min(c + w + 1, nw)):
                    J[r, m] -= f * J[c, m]
                R[r] -= f * R[c]
        dF = ti.Vector.zero(ti.f64, nw)
        for cc in range(nw):
            c = nw - 1 - cc
            acc = R[c]
            for m in range(c + 1, ti.min(c + w + 1, nw)):
                acc -= J[c, m] * dF[m]
            dF[c] = acc / J[c, c]
        return dF, newton_change_ti(dF, F - dF)

    @ti.func
    def catmull_rom(self, lane_row, x):
        """The profile of realisation row ``lane_row`` at ``x`` (m): the cubic of
        :class:`~tmem.irregularity.Profile` on the same samples."""
        u = (x - ti.static(self.prof_x0)) / ti.static(self.prof_dx)
        i = ti.cast(ti.floor(u), ti.i32)
        t = u - i
        np_ = ti.static(self.prof_n)
        p0 = self.profile_z[lane_row, (i - 1) % np_]
        p1 = self.profile_z[lane_row, i % np_]
        p2 = self.profile_z[lane_row, (i + 1) % np_]
        p3 = self.profile_z[lane_row, (i + 2) % np_]
        return catmull_rom_ti(p0, p1, p2, p3, t)

    @ti.func
    def contact_newton(self, r, q, xs, wramp):
        """Wheel forces of realisation ``r`` at the step: the irregularity under its
        wheels, then condensed Newton from the previous forces (flags a block whose
        Newton does not converge)."""
        nw = ti.static(self.nw)
        ds = ti.Vector.zero(ti.f64, nw)
        F = ti.Vector.zero(ti.f64, nw)
        for j in ti.static(range(nw)):
            z = ti.cast(0.0, self.real)  # in f32 rounded as the state is
            if ti.static(self.irregular):
                z = ti.cast(wramp * self.catmull_rom(r, xs + self.r_wheel[j]), self.real)
            self.z_wheel_r[r, j] = z
            ds[j] = self.delta_free[r, j] + z
            F[j] = self.force_r[r, j]
        converged = 0
        for _ in range(ti.static(self.max_iter)):
            dF, change = self.newton_increment(r, q, ds, F)
            F -= dF
            if change < ti.static(self.newton_tol):
                converged = 1
                break
        if converged == 0:
            self.failed[r // ti.static(self.lanes)] = 1
        for j in ti.static(range(nw)):
            self.force_r[r, j] = F[j]

    @ti.func
    def gather_forces(self, b):
        """The realisations' wheel forces and irregularity back into block ``b``'s lane
        vectors."""
        L = ti.static(self.lanes)
        for j in ti.static(range(self.nw)):
            force = ti.Vector([self.force_r[b * L + l, j] for l in ti.static(range(L))])
            z = ti.Vector([self.z_wheel_r[b * L + l, j] for l in ti.static(range(L))])
            self.force[b, j], self.z_wheel[b, j] = ti.cast(force, self.real), ti.cast(z, self.real)

    @ti.func
    def deviation(self, b, q, i):
        """Row ``i`` of block ``b``'s new track deviation ``u = Z* - Y_q F`` (m or rad),
        while ``z_star`` and ``force`` hold the step's."""
        zn = self.z_star[b, i]
        if ti.static(self.nw > 0):  # the wheels of row i's window
            first = self.y_start[i]
            for k in ti.static(range(self.y_width)):
                zn -= self.entry3(self.y_track, b, q, i, k) * self.force[b, first + k]
        return zn

    @ti.func
    def newmark_factors(self):
        """``(a1, a2, cp)`` of the plan's time step (:meth:`_newmark`): values of a field,
        not constants of the kernels, so that one compiled engine serves every speed."""
        return ti.Vector([self.newmark[0], self.newmark[1], self.newmark[2]])

    @ti.func
    def update_track(self, b, q, rec, i, newmark):
        """Newmark's predictors of row ``i`` of block ``b`` after a step to phase ``q``,
        from its deviation; the row's layer's least deflection if the step is recorded
        (``rec``). Returns the deviation. Done when the next step's forward pass reaches
        the row (or by :meth:`_finish`), so the state is read once per step, not twice.
        ``newmark``: :meth:`newmark_factors`."""
        a1, a2, cp = newmark[0], newmark[1], newmark[2]
        zn = self.deviation(b, q, i)
        s_old = self.s_pred[b, i]
        self.p_pred[b, i] = cp * zn - a2 * s_old - self.p_pred[b, i]
        self.s_pred[b, i] = 2.0 * a1 * zn - s_old
        if rec:
            lay = self.layer[i]
            if lay >= 0:
                z = zn + self.entry(self.z0_track, b, i)
                self.layer_min[b, lay] = ti.min(self.layer_min[b, lay], z)
            self.u[b, i] = zn
            self.v_track[b, i] = a1 * zn - s_old
        return zn

    @ti.func
    def probe_load(self, b, dofs, disp: ti.template(), vel: ti.template(), q, p):
        """Probe ``p`` (of phase ``q``) of the fields ``disp``, ``vel``: its load (N or
        Pa) from block ``b``'s state ``u``, ``v_track`` of a recorded step (see
        :class:`~tmem.model.track.LoadProbes`)."""
        load = ti.Vector.zero(self.real, ti.static(self.lanes))
        for k in ti.static(range(8)):
            i = dofs[k]
            z = self.u[b, i] + self.entry(self.z0_track, b, i)
            load += (self.row_entry(disp, b, q, p, k) * z
                     + self.row_entry(vel, b, q, p, k) * self.v_track[b, i])  # fmt: skip
        return load

    @ti.func
    def reduce_loads(self, b, q):
        """The designer's loads of a recorded step to phase ``q`` for block ``b``, after
        its track update: the largest compressive load of the pads, the mortar and the
        subgrade (``LOAD_METRICS``)."""
        for p in range(self.pad_valid.shape[1]):
            if self.pad_valid[q, p] != 0:
                load = self.probe_load(b, self.pad_dofs[q, p], self.pad_disp, self.pad_vel, q, p)
                self.loads_max[b, 0] = ti.max(self.loads_max[b, 0], load)
        for p in range(self.support_group.shape[1]):
            g = self.support_group[0, p]
            load = self.probe_load(b, self.support_dofs[0, p], self.support_disp,
                                   self.support_vel, 0, p)  # fmt: skip
            self.loads_max[b, g] = ti.max(self.loads_max[b, g], load)

    @ti.func
    def newmark_vehicle(self, b):
        """The vehicle's ``u = Z*_U - Y_U F``, velocity and predictors for block ``b``."""
        newmark = self.newmark_factors()
        a1, a2, cp = newmark[0], newmark[1], newmark[2]
        for k in range(self.nu):
            zn = self.z_star_veh[b, k]
            for j in ti.static(range(self.nw)):
                zn -= self.entry2(self.y_veh, b, k, j) * self.force[b, j]
            s_old = self.s_veh[b, k]
            self.v_veh[b, k] = a1 * zn - s_old
            self.p_veh[b, k] = cp * zn - a2 * s_old - self.p_veh[b, k]
            self.s_veh[b, k] = 2.0 * a1 * zn - s_old
            self.u_veh[b, k] = zn

    @ti.func
    def carbody_acceleration(self, b, body: ti.template()):
        """Acceleration (m/s^2) of the car body of DOF ``body`` in block ``b`` from its
        equation of motion."""
        acc = ti.Vector.zero(self.real, ti.static(self.lanes)) + self.entry(self.g_veh, b, body)
        for m in range(self.nu):
            acc -= (self.entry2(self.c_veh, b, body, m) * self.v_veh[b, m]
                    + self.entry2(self.k_veh, b, body, m) * self.u_veh[b, m])  # fmt: skip
        return acc / self.entry2(self.m_veh, b, body, body)

    @ti.func
    def reduce_wheels(self, b, rec_i):
        """SPEC 7 reductions of recorded step ``rec_i`` for block ``b``: force extremes,
        unloaded steps per wheel and with any wheel off, each car body's acceleration
        from its equation of motion (see :mod:`tmem.metrics`), kept for Sperling's
        index."""
        L = ti.static(self.lanes)
        off_any = ti.Vector.zero(self.real, L)
        for j in ti.static(range(self.nw)):
            f = self.force[b, j]
            off = ti.select(f <= 0.0, 1.0, 0.0)
            self.force_max[b, j] = ti.max(self.force_max[b, j], f)
            self.force_min[b, j] = ti.min(self.force_min[b, j], f)
            self.unloaded[b, j] += off
            off_any = ti.max(off_any, off)
        self.unloaded_any[b] += off_any
        for car, body in ti.static(enumerate(self.bodies)):
            acc = self.carbody_acceleration(b, body)
            self.acc_max[b, car] = ti.max(self.acc_max[b, car], ti.abs(acc))
            self.acc_sq[b, car] += acc * acc
            self.acc_series[b, rec_i, car] = acc

    @ti.func
    def record_series(self, b, q, rec_i, n_slots, frame_i):
        """Time series of the recorded realisations of block ``b`` at recorded step
        ``rec_i`` (to phase ``q``): force, rail under the wheel, wheel and irregularity
        (SERIES), the car body (CARBODY); the track state as frame ``frame_i`` unless it
        is negative."""
        for s in range(n_slots):
            if self.rec_block[s] == b:
                l = self.rec_lane[s]
                if frame_i >= 0:
                    for i in range(ti.static(self.n)):
                        z0 = self.lane_entry(self.z0_track, b, l, i)
                        self.frames[s, frame_i, i] = self.deviation(b, q, i)[l] + z0
                if ti.static(self.nw > 0):
                    for car in ti.static(range(len(self.bodies))):
                        body, pitch = ti.static(self.bodies[car], self.pitches[car])
                        self.carbody[s, rec_i, 0, car] = self.u_veh[b, body][l]
                        self.carbody[s, rec_i, 1, car] = self.u_veh[b, pitch][l]
                        self.carbody[s, rec_i, BODY_ACC, car] = self.acc_series[b, rec_i, car][l]
                for j in range(self.n_points):
                    r = self.rail[j]
                    z0 = self.lane_entry(self.z0_track, b, l, r)
                    self.series[s, rec_i, RAIL, j] = self.deviation(b, q, r)[l] + z0
                    if ti.static(self.nw > 0):
                        w = self.wheel[j]
                        self.series[s, rec_i, FORCE, j] = self.force[b, j][l]
                        z0 = self.lane_entry(self.z0_veh, b, l, w)
                        self.series[s, rec_i, WHEEL, j] = self.u_veh[b, w][l] + z0
                        self.series[s, rec_i, IRREGULARITY, j] = self.z_wheel[b, j][l]

    @ti.func
    def step(self, b, n, n_slots):
        """Newmark step ``n`` (1-based; to phase ``step_phase[n - 1]``) of block ``b``: the
        track and vehicle solves without contact forces (the track's finishing step
        ``n - 1`` on the way), the contact Newton of each lane, the vehicle's Newmark
        update, and on a step of the window its reductions and records."""
        L = ti.static(self.lanes)
        nw = ti.static(self.nw)
        q = self.step_phase[n - 1]
        rec_i = self.step_record[n - 1]
        rec = rec_i >= 0
        self.track_solve(b, q, n - 1)
        if n > 1 and self.step_record[n - 2] >= 0:  # step n - 1's track is updated now
            self.reduce_loads(b, self.step_phase[n - 2])
        if ti.static(nw > 0):
            self.vehicle_solve(b)
            for l in range(L):
                self.contact_newton(b * L + l, q, self.step_xs[n - 1], self.step_ramp[n - 1])
            self.gather_forces(b)
        if ti.static(nw > 0):
            self.newmark_vehicle(b)
            if rec:
                self.reduce_wheels(b, rec_i)
        if rec:
            self.record_series(b, q, rec_i, n_slots, self.step_frame[n - 1])

    @ti.kernel
    def _advance(self, first: ti.i32, count: ti.i32, n_slots: ti.i32, n_blocks: ti.i32):
        """Steps ``first .. first + count - 1`` of every block: the blocks are the parallel
        loop, and each block runs its steps in order (a kernel launch costs 0.1-0.3 ms
        here, as much as a block's step, so one launch serves many steps)."""
        ti.loop_config(parallelize=ti.static(self.threads))
        for task in range(n_blocks * CPU_CHUNK):
            # Taichi's CPU scheduler hands out >= 512 iterations per task: one block per
            # chunk of CPU_CHUNK iterations puts every block on a task of its own.
            if task % CPU_CHUNK != 0:
                continue
            b = task // CPU_CHUNK
            for k in range(count):
                self.step(b, first + k, n_slots)

    @ti.kernel
    def _finish(self, n_blocks: ti.i32):
        """After the run's last step: its track update (see :meth:`update_track`), and
        the final deviation ``u`` (a kernel of its own: in ``_advance``, whose compile
        time grows faster than its code, it would cost seconds more per engine)."""
        last = ti.static(self.plan.n_steps)
        q, rec = self.step_phase[last - 1], self.step_record[last - 1] >= 0
        newmark = self.newmark_factors()
        for b in range(n_blocks):
            for i in range(self.n):  # in order: the rows share the layers' minima
                self.u[b, i] = self.update_track(b, q, rec, i, newmark)
            if rec:
                self.reduce_loads(b, q)

    # -- driver -------------------------------------------------------------------------
    @ti.kernel
    def _reset(self):
        """Every lane at the static equilibrium (u = 0, the wheels at the static forces
        F0), reductions cleared (one kernel: a field's from_numpy compiles one of its own)."""
        L = ti.static(self.lanes)
        nb = ti.static(max(self.n_blocks, 2))
        for b, i in ti.ndrange(nb, self.n):
            self.u[b, i] = ti.Vector.zero(self.real, L)
        for b, i in ti.ndrange(nb, (-BW, self.n + BW)):
            zero = ti.Vector.zero(self.real, L)
            self.p_pred[b, i] = zero
            self.s_pred[b, i] = zero
            self.z_star[b, i] = zero
        if ti.static(self.nw > 0):
            for b, k in ti.ndrange(nb, self.nu):
                zero = ti.Vector.zero(self.real, L)
                self.u_veh[b, k] = zero
                self.p_veh[b, k] = zero
                self.s_veh[b, k] = zero
            for b, j in ti.ndrange(nb, self.nw):
                zero = ti.Vector.zero(self.real, L)
                f0 = ti.Vector([self.own_entry(self.f0, b * L + l, j) for l in ti.static(range(L))])
                self.force[b, j] = zero + ti.cast(f0, self.real)
                self.force_max[b, j] = zero - ti.math.inf
                self.force_min[b, j] = zero + ti.math.inf
                self.unloaded[b, j] = zero
            for r, j in ti.ndrange(nb * L, self.nw):
                self.force_r[r, j] = self.own_entry(self.f0, r, j)
        for b, k in ti.ndrange(nb, ti.static(len(LAYERS))):
            self.layer_min[b, k] = ti.Vector.zero(self.real, L) + ti.math.inf
        for b, k in ti.ndrange(nb, ti.static(len(LOAD_METRICS))):
            self.loads_max[b, k] = ti.Vector.zero(self.real, L) - ti.math.inf
        for b, k in ti.ndrange(nb, self.acc_max.shape[1]):
            self.acc_max[b, k] = ti.Vector.zero(self.real, L)
            self.acc_sq[b, k] = ti.Vector.zero(self.real, L)
        for b in range(nb):
            self.unloaded_any[b] = ti.Vector.zero(self.real, L)
            self.failed[b] = 0

    def run(self, realisations, profiles) -> BatchOutput:
        """Integrate up to ``batch_size`` realisations (indices, and their profiles
        ``z(x)`` as :class:`~tmem.irregularity.Profile` or None)."""
        realisations = [int(r) for r in realisations]
        if not 0 < len(realisations) <= self.batch_size:
            raise ValueError(f"1..{self.batch_size} realisations per batch")
        pad = self.batch_size - len(realisations)
        profiles = list(profiles) + [profiles[-1]] * pad
        self._set_profiles(profiles)
        slots = [(k, r) for k, r in enumerate(self.record) if r in realisations]
        for s, (_, r) in enumerate(slots):
            pos = realisations.index(r)
            self.rec_block[s] = pos // self.lanes
            self.rec_lane[s] = pos % self.lanes
        self._reset()
        plan = self.plan
        for first in range(1, plan.n_steps + 1, STEPS_PER_LAUNCH):
            count = min(STEPS_PER_LAUNCH, plan.n_steps + 1 - first)
            self._advance(first, count, len(slots), self.n_blocks)
        self._finish(self.n_blocks)
        if self.failed.to_numpy().any():
            raise ConvergenceError(f"Newton did not converge in {self.max_iter} iterations")
        return self._collect(realisations, slots, plan.recorded_steps)

    def _lane(self, rows: np.ndarray, pos: int) -> np.ndarray:
        """Row ``pos`` of a per-lane array (``lane_Z0``, ``lane_F0``), or the shared one."""
        return rows[pos if self.per_lane else 0]

    def _collect(self, realisations, slots, rec_steps) -> BatchOutput:
        L = self.lanes

        def flat(f):
            """Per-realisation view of a lane-blocked field: [batch, ...]."""
            return np.moveaxis(f.to_numpy(), -1, 1).reshape(-1, *f.shape[1:])[: self.batch_size]

        lmin, loads = flat(self.layer_min), flat(self.loads_max)
        fmax, fmin, unl = (flat(f) for f in (self.force_max, self.force_min, self.unloaded))
        amax, asq, acc = (flat(f) for f in (self.acc_max, self.acc_sq, self.acc_series))
        unl_any = np.rint(self.unloaded_any.to_numpy().reshape(-1)).astype(int)
        n_rec = len(rec_steps)
        nw = self.nw
        cars = len(self._statics.get("bodies", ())) if nw else 0
        metrics = []
        for pos in range(len(realisations)):
            r = Reductions(lmin[pos], fmax[pos][:nw], fmin[pos][:nw],
                           np.rint(unl[pos][:nw]).astype(int), unl_any[pos], amax[pos][:cars],
                           asq[pos][:cars], loads[pos], acc[pos][:, :cars].astype(np.float64),
                           n_rec)  # fmt: skip
            metrics.append(metrics_from_reductions(r, self._lane(self.lane_F0, pos), self.plan.dt))
        records = {}
        if slots:
            series = self.series.to_numpy().astype(np.float64)
            carbody = self.carbody.to_numpy().astype(np.float64)
            frames = self.frames.to_numpy().astype(np.float64)[:, : len(self.frame_steps)]
            u = self.u.to_numpy()
            track = self.model.track
            layers = range(len(LAYERS))
            for s, (_, r) in enumerate(slots):
                pos = realisations.index(r)
                z0 = self._lane(self.lane_Z0, pos)[: self.n]
                z_last = z0 + u[pos // L, :, pos % L].astype(np.float64)
                final = {name: track.layer_deflection(z_last, i) for i, name in enumerate(LAYERS)}
                empty = np.zeros((n_rec, 0))
                records[r] = Result(
                    t=self.plan.time(rec_steps),
                    contact_force=series[s, :, FORCE, :nw] if nw else empty,
                    rail_under_wheel=series[s, :, RAIL, :],
                    wheel_displacement=series[s, :, WHEEL, :nw] if nw else empty,
                    irregularity=series[s, :, IRREGULARITY, :nw] if nw else empty,
                    static_contact_force=self._lane(self.lane_F0, pos),
                    metrics=metrics[pos],
                    nodes=track.nodes,
                    final_deflection=final,
                    **(dict(zip(CARBODY, carbody[s].transpose(1, 0, 2))) if nw else {}),
                    frame_t=self.plan.time(rec_steps[self.frame_steps]),
                    frames=np.stack([track.layer_deflection(frames[s], i) for i in layers], 1),
                )
        return BatchOutput(metrics, records)
