"""Reference engine: Newmark average acceleration with full Newton-Raphson (SPEC 5).

The readable oracle. One realisation; the coupled vehicle-track system is solved as one
sparse system per Newton iteration. The Jacobian ``J = A_q + B diag(k_t) B^T`` (``A_q`` the
effective matrix of pad phase ``q``, ``k_t`` the contact tangents) is solved exactly with
the phase's cached sparse LU of ``A_q`` and the Woodbury identity on the rank-``n_wheels``
contact term, so every iteration is a true full-system Newton step.

The state integrated is the deviation ``u = Z - Z0`` from static equilibrium ``Z0``
(``Z = Z0 + u`` is what is reported): Newmark's right-hand side then carries
``a0 M u`` instead of ``a0 M Z``, whose round-off on the car body's static suspension
deflection (``a0 m_v Z0`` ~ 1e11 N against dynamic forces of ~1e3 N) otherwise sets a
noise floor of ~1e-8 on the car-body acceleration (``experiments/agreement``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse.linalg as spla

from tmem.errors import ConvergenceError
from tmem.metrics import MetricsAccumulator, carbody_acceleration
from tmem.model import Model
from tmem.model.track import LAYERS
from tmem.result import CARBODY, Result
from tmem.solve.equilibrium import static_equilibrium
from tmem.solve.newton import newton_change
from tmem.solve.plan import NEWMARK_BETA, PhaseMatrices, Plan

Profile = Callable[[np.ndarray], np.ndarray]


class ReferenceEngine:
    """Integrate one realisation of ``model`` over ``plan``.

    ``newton_tol``: stop when ``max_j |dF_j| / max(max_j |F_j|, 1 N) < newton_tol``.
    """

    def __init__(self, model: Model, plan: Plan, newton_tol: float = 1e-8, max_iter: int = 50):
        self.model, self.plan = model, plan
        self.newton_tol, self.max_iter = newton_tol, max_iter
        self.phases = PhaseMatrices(model, plan)
        self._factors: dict[int, tuple] = {}
        self.Z0, self.F0 = static_equilibrium(model)
        self.delta0 = model.compression(self.Z0, 0.0) if model.n_wheels else np.zeros(0)

    def factor(self, phase: int):
        """``(C, A, lu(A), Y = A^-1 B, B^T Y, g)`` of one pad phase, built once; ``g`` is
        the static load out of balance in the phase, ``f - K_q Z0``, taken as
        ``B F0 + (K_0 - K_q) Z0`` (``K_0 Z0 + B F0 = f``; ``K_0 - K_q`` holds only the
        moved pads, so no round-off of ``K Z0`` is left behind as a spurious load)."""
        if phase not in self._factors:
            c, a = self.phases.get(phase)
            lu = spla.splu(a)
            B = self.model.B.toarray()
            Y = lu.solve(B) if B.shape[1] else B
            k0, k = self.model.CK(0.0)[1], self.model.CK(self.plan.time(phase))[1]
            g = B @ self.F0 + (k0 - k) @ self.Z0
            self._factors[phase] = (c, a, lu, Y, B.T @ Y, g)
        return self._factors[phase]

    def newton(self, phase: int, rhs: np.ndarray, u: np.ndarray, z: np.ndarray):
        """Solve ``A u - rhs + B F(delta0 + delta(u)) = 0`` from the guess ``u`` (deviation
        from statics); returns ``(u, F)``."""
        _, a, lu, Y, BtY, _ = self.factor(phase)
        model = self.model
        if model.n_wheels == 0:
            return lu.solve(rhs), np.zeros(0)
        contact, B = model.contact, model.B
        F = contact.force(self.delta0 + model.compression(u, z))
        for _ in range(self.max_iter):
            residual = a @ u - rhs + B @ F
            kt = contact.stiffness(self.delta0 + model.compression(u, z))
            x = lu.solve(residual)
            S = np.eye(len(kt)) + kt[:, None] * BtY
            x -= Y @ np.linalg.solve(S, kt * (B.T @ x))
            u = u - x
            F_new = contact.force(self.delta0 + model.compression(u, z))
            change = newton_change(F_new - F, F_new)
            F = F_new
            if change < self.newton_tol:
                return u, F
        raise ConvergenceError(
            f"Newton did not converge in {self.max_iter} iterations (phase {phase})"
        )

    def step(self, n: int, u: np.ndarray, Vel: np.ndarray, Acc: np.ndarray, z: np.ndarray):
        """One Newmark step to ``t_n`` from the state at ``t_(n-1)`` (``u = Z - Z0``); ``z``
        (m) is the ramped irregularity under each wheel at ``t_n``. Returns
        ``(u, Vel, Acc, F)``."""
        plan = self.plan
        dt, a0, a1 = plan.dt, plan.a0, plan.a1
        a2 = 1.0 / (NEWMARK_BETA * dt)
        phase = plan.phase(n)
        c, *_, g = self.factor(phase)
        rhs = g + self.phases.M @ (a0 * u + a2 * Vel + Acc) + c @ (a1 * u + Vel)
        guess = u + dt * Vel + 0.25 * dt**2 * Acc
        u_new, F = self.newton(phase, rhs, guess, z)
        Acc_new = a0 * (u_new - u) - a2 * Vel - Acc
        Vel_new = a1 * (u_new - u) - Vel
        return u_new, Vel_new, Acc_new, F

    def run(self, irregularity: Profile | None = None, frames: int = 0) -> Result:
        """Integrate from static equilibrium; ``irregularity(x)`` gives ``z`` (m) at ground
        positions ``x = track.x_start + r + V t`` (m). Returns the recorded window with
        ``frames`` layer profiles (see :meth:`Plan.frame_steps`) and the metrics."""
        model, plan = self.model, self.plan
        track = model.track
        x_start = track.x_start
        Z0, F_static = self.Z0, self.F0
        u = np.zeros_like(Z0)
        Vel = np.zeros_like(Z0)
        Acc = np.zeros_like(Z0)
        r_w = model.wheel_positions
        layer_dofs = [track.layer_dofs(i) for i in range(len(LAYERS))]
        steps = np.arange(1, plan.n_steps + 1)
        recorded = plan.recorded_steps
        n_rec, nw = len(recorded), len(r_w)
        series = {k: np.zeros((n_rec, nw)) for k in ("F", "rail", "wheel", "z")}
        carbody = np.zeros((len(CARBODY) if model.vehicle else 0, n_rec, model.n_cars))
        frame_steps = plan.frame_steps(frames)
        frames = np.zeros((len(frame_steps), len(LAYERS), len(track.nodes)))
        frame_of = {int(i): k for k, i in enumerate(frame_steps)}
        acc = MetricsAccumulator(model.n_wheels, model.n_cars, F_static, plan.dt)
        probes = {}
        i_rec = 0
        for n in steps:
            t = plan.time(n)
            if irregularity is not None and model.n_wheels:
                z = plan.ramp_weight(t) * irregularity(x_start + r_w + plan.speed * t)
            else:
                z = np.zeros(model.n_wheels)
            u, Vel, Acc, F = self.step(n, u, Vel, Acc, z)
            Z = Z0 + u
            if i_rec < n_rec and recorded[i_rec] == n:
                layer_min = np.array([Z[d].min() for d in layer_dofs])
                body_acc = carbody_acceleration(model, Z, Vel)
                phase = plan.phase(n)
                if phase not in probes:
                    probes[phase] = track.load_probes(plan.time(phase))
                zt, vt = Z[: model.n_track], Vel[: model.n_track]
                loads = [group.loads(zt, vt).max() for group in probes[phase]]
                acc.update(layer_min, F, body_acc, np.array(loads))
                series["rail"][i_rec] = Z[model.rail_dofs]
                if model.n_wheels:
                    series["F"][i_rec] = F
                    series["wheel"][i_rec] = Z[model.wheel_dofs]
                    series["z"][i_rec] = z
                if model.vehicle is not None:
                    v, uu = model.vehicle, u[model.n_track :]
                    carbody[:, i_rec] = uu[v.carbody_dofs], uu[v.carbody_pitch_dofs], body_acc
                if i_rec in frame_of:
                    zt = Z[: model.n_track]
                    frames[frame_of[i_rec]] = [
                        track.layer_deflection(zt, i) for i in range(len(LAYERS))
                    ]
                i_rec += 1
        Z = Z0 + u
        final = {
            name: track.layer_deflection(Z[: model.n_track], i) for i, name in enumerate(LAYERS)
        }
        has_wheels = model.n_wheels > 0
        empty = np.zeros((n_rec, 0))
        return Result(
            t=plan.time(recorded),
            contact_force=series["F"] if has_wheels else empty,
            rail_under_wheel=series["rail"],
            wheel_displacement=series["wheel"] if has_wheels else empty,
            irregularity=series["z"] if has_wheels else empty,
            static_contact_force=F_static,
            metrics=acc.result(),
            nodes=track.nodes,
            final_deflection=final,
            **dict(zip(CARBODY, carbody)),
            frame_t=plan.time(recorded[frame_steps]),
            frames=frames,
        )
