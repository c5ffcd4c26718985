"""The transcription of a plan into a nonlinear program (Drake's ``MathematicalProgram``):
Hermite-Simpson direct collocation on the state x = (q, η), as Drake's ``DirectCollocation``
writes it, with the robot's own equations for the derivative.

Knots k = 0 … N − 1 at t_k = k h (one time step h for every interval: fixed, or a variable when
the duration is free) carry the state x_k = (q_k, η_k) and the input u_k, and f(x, u) is

- ``"reduced"``: (q̇, η̇) = (S(q) η, M⁻¹ (Sᵀ E τ − m)), eq. 8 through the robot's
  ``ReducedDynamics`` (its one implementation, run on AutoDiffXd for the derivatives), u = τ;
- ``"kinematic"``: (q̇, η̇) = (S(q) η, a), u = a = η̇ (the model's q̇ = S(q) η only).

In both, q̇ = S(q) η at every knot and every collocation point by construction: the state is
(q, η), never a q̇ that could leave the constraints' null space. Between knots the state is the
cubic Hermite polynomial through (x_k, f_k) and (x_{k+1}, f_{k+1}); the input is linear (a
first-order hold). Each interval's collocation constraint is Drake's:

    x_c = (x_k + x_{k+1}) / 2 + h (f_k − f_{k+1}) / 8,      u_c = (u_k + u_{k+1}) / 2,
    ẋ_c = −3 (x_k − x_{k+1}) / (2 h) − (f_k + f_{k+1}) / 4 = f(x_c, u_c),

(the cubic's derivative at the midpoint equals the dynamics there). The tests compare these
defects with Drake's ``DirectCollocation`` on the plant's AutoDiffXd conversion (the same
numbers; this transcription evaluates f once per knot instead of twice, with derivatives with
respect to that knot's variables only).

Constraints: the start state (fixed), the goal at the last knot, via-poses (a goal's rows at
an inner knot), efforts |τ_j| <= effort_j at
the knots (τ is linear between knots, so they hold between them too), speeds and joint limits
at the knots and at the inner Bézier control points of each interval's cubic (which then lies
within them everywhere), the scene's distances d(q) >= d_min at the knots and at each
interval's quarter points and collocation point (:data:`INNER_POINTS`;
``mm_drake.scene.DistanceQuery``: ∂d/∂q is its Jd, q̇ being the derivative of the model's q),
the friction budget at the knots and the collocation points (the QP's pyramid,
``FrictionBudget.Pyramid``; λ from ``ReducedDynamics.CalcConstraintForce``). Between those
points distances and friction are not bounded: the plan reports their excess at
``check_samples`` points per interval (``Plan.violations["between"]``). Every constraint has a
description ``group[k]`` (``dynamics``, ``efforts``, ``speeds``, ``control_points``,
``joint_limits``, ``distances``, ``friction``, ``goal``, ``start``, ``time``), by which the
result's violations are reported.

The input is scaled, u = τ_ref ⊙ u' (τ_ref: the effort limits where finite, else the diagonal
of M at the start: the force for 1 m/s² or 1 rad/s²), so that the solver's variables are of
order one whatever the motors (TIAGo's torso is rated 2 000 N beside a 3 N m wrist).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import (
    AutoDiffXd,
    ExtractGradient,
    ExtractValue,
    InitializeAutoDiff,
)
from pydrake.solvers import (
    IpoptSolver,
    MathematicalProgram,
    SnoptSolver,
    SolverOptions,
)

from mm_drake.planning.problem import BaseGoal, EndEffectorGoal

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from pydrake.solvers import MathematicalProgramResult

    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.planning.problem import BaseGoal, EndEffectorGoal, PlanOptions
    from mm_drake.robots.loads import WheelLoads
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene

__all__ = ["CONSTRAINT_GROUPS", "DistanceRows", "PlanningError", "SolveAttempt",
           "Transcription"]

#: Where between two knots (as a fraction of the interval) the distances are kept: the
#: quarter points and the collocation point.
INNER_POINTS = (0.25, 0.5, 0.75)
#: The constraint groups, as the violations are reported.
CONSTRAINT_GROUPS = ("start", "goal", "via", "time", "dynamics", "efforts", "speeds",
                     "accelerations", "joint_limits", "control_points", "distances", "friction")


class PlanningError(RuntimeError):
    """The solver did not find a plan: the message says what was tried (each solver, its
    status, the largest constraint violation and in which group)."""


@dataclass(frozen=True)
class SolveAttempt:
    """One solver's run: its name, Drake's status, the solver's own code, the largest violation
    and its group, the wall time [s]."""

    solver: str
    status: str
    code: int | None
    max_violation: float
    worst_group: str
    seconds: float
    success: bool

    def Words(self) -> str:
        code = "" if self.code is None else f", code {self.code}"
        return (f"{self.solver}: {self.status}{code}, largest violation "
                f"{self.max_violation:.3g} ({self.worst_group}), {self.seconds:.1f} s")


class DistanceRows:
    """d(q) (P,) and ∂d/∂q (P × n) for a fixed list of P pairs of shapes: every (robot shape,
    obstacle) pair of the query and the chosen self-collision pairs (``DistanceQuery``'s
    names, ``"<link>[k]|<obstacle>"``); a pair farther than the influence distance reads as
    that distance with a zero gradient (a constraint that is not active). One row per pair of
    shapes, so that each row is one smooth function (a row per link would switch between its
    shapes). ``labels``: the pairs' names.

    ``collision``: the robot's ``RobotCollisionGeometry`` substitute, ``"spheres"`` (spheres
    covering each shape: against the scene's boxes, cylinders, capsules and spheres Drake's
    distances are closed forms, exact to round-off, and so are their gradients) or
    ``"convex_hull"`` (the controller's default: GJK/EPA, whose normals are off by up to
    ~1e-2 rad, noise a solver's convergence tests see)."""

    def __init__(self, robot: Robot, scene: Scene, influence_distance: float,
                 self_collision_pairs: Sequence[tuple[str, str]] = (),
                 collision: str = "spheres") -> None:
        from mm_drake.scene import DistanceQuery, RobotCollisionGeometry

        self.query = DistanceQuery(robot, scene, self_collision_pairs=self_collision_pairs,
                                   influence_distance=influence_distance,
                                   collision=RobotCollisionGeometry(robot, collision))
        n = robot.model.num_positions()
        self._n = n
        self._zero = np.zeros(n)
        # Every pair the query can report: one query with an unbounded influence distance.
        self.query.influence_distance = math.inf
        names = self.query.Calc(np.zeros(n), self._zero).names
        self.query.influence_distance = float(influence_distance)
        self.labels = tuple(sorted(names))
        self._index = {name: i for i, name in enumerate(self.labels)}
        self.far = float(influence_distance)
        self._cache: dict = {}

    def __len__(self):
        return len(self.labels)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = q.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        result = self.query.Calc(q, self._zero)
        P = len(self.labels)
        d = np.full(P, self.far)
        J = np.zeros((P, self._n))
        for i in range(len(result)):
            k = self._index[result.names[i]]
            d[k] = result.distance[i]
            row = result.Jd[i]
            J[k] = row if np.all(np.isfinite(row)) else 0.0
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = (d, J)
        return d, J


class _Derivative:
    """f(x, u') and its Jacobian [∂f/∂x, ∂f/∂u'] (nx × (nx + nu)) at one point, memoized by the
    point's values (the knots shared by two intervals are evaluated once per solver
    evaluation)."""

    def __init__(self, robot, kinematic, u_scale, dynamics):
        model = robot.model
        self._model = model
        self._n, self._m = model.num_positions(), model.num_actuators()
        self._kinematic = kinematic
        self._scale = np.asarray(u_scale, dtype=float)
        self._cache: dict = {}
        if not kinematic:
            self._ad = dynamics.ToAutoDiffXd()
            self._ws = self._ad.CreateWorkspace()
        self.evaluations = 0

    def __call__(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = x.tobytes() + u.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        self.evaluations += 1
        n, m = self._n, self._m
        nx = n + m
        F = np.zeros((nx, nx + m))
        if self._kinematic:
            # q̇ = S(q) η: S on AutoDiffXd with respect to q alone (its entries are few
            # functions of the base's coordinates), the product with η in floats.
            S = self._model.CalcS(InitializeAutoDiff(x[:n]).ravel())
            S_value = ExtractValue(S)
            dS = ExtractGradient(S.ravel()).reshape(n, m, n)
            eta = x[n:]
            f = np.concatenate([S_value @ eta, self._scale * u])
            F[:n, :n] = np.einsum("imj,m->ij", dS, eta)
            F[:n, n:nx] = S_value
            F[n:, nx:] = np.diag(self._scale)
        else:
            z = InitializeAutoDiff(np.concatenate([x, self._scale * u])).ravel()
            qdot, etadot = self._ad.CalcStateDerivative(z[:n], z[n:nx], z[nx:],
                                                        workspace=self._ws)
            f = np.concatenate([ExtractValue(qdot).ravel(), ExtractValue(etadot).ravel()])
            F[:n] = ExtractGradient(qdot)
            F[n:] = ExtractGradient(etadot)
            F[:, nx:] *= self._scale
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = (f, F)
        return f, F


def Evaluator(fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
              ) -> Callable[[np.ndarray], np.ndarray]:
    """A constraint function for MathematicalProgram from ``fn(values) -> (y, J)``: floats in,
    floats out; AutoDiffXd in, AutoDiffXd out with the chain rule through the input's
    gradient."""
    def Evaluate(z):
        if z.dtype != object:
            return fn(np.asarray(z, dtype=float))[0]
        values = ExtractValue(z).ravel()
        y, J = fn(values)
        return InitializeAutoDiff(y, J @ ExtractGradient(z)).ravel()
    return Evaluate


class Transcription:
    """The nonlinear program of one plan (see the module docstring): ``prog``, its variables
    (``h``, ``X`` (N × nx), ``U`` (N × nu), scaled inputs), what each input is (``u_scale``),
    and :meth:`Solve`."""

    def __init__(self, robot: Robot, x0: np.ndarray, goal: EndEffectorGoal | BaseGoal,
                 options: PlanOptions, scene: Scene | None, limits: ActuatorLimits,
                 u_scale: np.ndarray, friction_loads: WheelLoads | None = None,
                 via: Sequence[tuple[int, EndEffectorGoal | BaseGoal]] = ()) -> None:
        model = robot.model
        self.robot, self.model, self.options = robot, model, options
        self.kinematic = options.kinematic
        n, m = model.num_positions(), model.num_actuators()
        self.n, self.m, self.nx, self.nu = n, m, n + m, m
        N = self.N = options.knots
        self.u_scale = np.asarray(u_scale, dtype=float)
        self.limits = limits
        dynamics = None if self.kinematic else robot.MakeDynamics()
        self.dynamics = dynamics
        self.f = _Derivative(robot, self.kinematic, self.u_scale, dynamics)
        prog = self.prog = MathematicalProgram()
        self.h = prog.NewContinuousVariables(1, "h")[0]
        self.X = np.array([prog.NewContinuousVariables(self.nx, f"x{k}") for k in range(N)])
        self.U = np.array([prog.NewContinuousVariables(self.nu, f"u{k}") for k in range(N)])
        self._groups: dict = {}
        # ---- time ------------------------------------------------------------------------
        if options.duration is not None:
            h = options.duration / (N - 1)
            self._Add(prog.AddBoundingBoxConstraint(h, h, self.h), "time")
        else:
            self._Add(prog.AddBoundingBoxConstraint(options.min_duration / (N - 1),
                                                    options.max_duration / (N - 1), self.h),
                      "time")
        # ---- the start -------------------------------------------------------------------
        self._Add(prog.AddBoundingBoxConstraint(x0, x0, self.X[0]), "start")
        # ---- bounds at the knots: speeds, joint limits, efforts, accelerations -------------
        lower, upper = robot.position_limits()
        self.joint_index = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper)) \
            if options.joint_limits else np.zeros(0, int)
        margin = options.joint_limit_margin
        self.q_lower = np.where(np.isfinite(lower), lower + margin, -np.inf)
        self.q_upper = np.where(np.isfinite(upper), upper - margin, np.inf)
        # A limit at ±1000 m (a planar joint's) is not a limit.
        self.joint_index = np.array([i for i in self.joint_index
                                     if max(abs(lower[i]), abs(upper[i])) < 1e3
                                     or (np.isfinite(lower[i]) and np.isfinite(upper[i])
                                         and upper[i] - lower[i] < 1e3)], dtype=int)
        velocity = np.array(limits.velocity)
        self.speed_index = (np.flatnonzero(np.isfinite(velocity)) if options.speeds
                            else np.zeros(0, int))
        self.speed_bound = velocity * (1.0 - options.speed_margin)
        effort = np.array(limits.effort)
        self.effort_index = (np.flatnonzero(np.isfinite(effort)) if (options.efforts and
                                                                     not self.kinematic)
                             else np.zeros(0, int))
        for k in range(N):
            if self.joint_index.size:
                i = self.joint_index
                self._Add(prog.AddBoundingBoxConstraint(self.q_lower[i], self.q_upper[i],
                                                        self.X[k][i]), "joint_limits", k)
            if self.speed_index.size:
                j = self.speed_index
                self._Add(prog.AddBoundingBoxConstraint(-self.speed_bound[j],
                                                        self.speed_bound[j],
                                                        self.X[k][n + j]), "speeds", k)
            if self.effort_index.size:
                j = self.effort_index
                bound = effort[j] / self.u_scale[j]
                self._Add(prog.AddBoundingBoxConstraint(-bound, bound, self.U[k][j]),
                          "efforts", k)
            if self.kinematic and options.acceleration_limits is not None:
                a = np.broadcast_to(np.asarray(options.acceleration_limits, dtype=float), (m,))
                self._Add(prog.AddBoundingBoxConstraint(-a / self.u_scale, a / self.u_scale,
                                                        self.U[k]), "accelerations", k)
        # ---- distances -------------------------------------------------------------------
        self.distances = None
        if scene is not None and options.distances and (len(scene) or
                                                        options.self_collision_pairs):
            self.distances = DistanceRows(robot, scene, options.influence_distance,
                                          options.self_collision_pairs,
                                          options.collision_geometry)
            P = len(self.distances)
            d_min = options.minimum_distance
            for k in range(1, N):
                self._Add(prog.AddConstraint(Evaluator(self.distances), np.full(P, d_min),
                                             np.full(P, np.inf), self.X[k][:n]),
                          "distances", k)
        # ---- speeds and joint limits on the whole cubic ------------------------------------
        # The cubic between two knots lies in the convex hull of its Bézier control points,
        # x_k, x_k + h f_k / 3, x_{k+1} − h f_{k+1} / 3, x_{k+1}: with the inner two within the
        # bounds too, the bound holds at every time between the knots, not only at samples (a
        # speed at its limit at two knots, accelerating into it, bulges past it in between).
        j, i = self.speed_index, self.joint_index
        if j.size or i.size:
            lb = np.concatenate([-self.speed_bound[j], self.q_lower[i]])
            ub = np.concatenate([self.speed_bound[j], self.q_upper[i]])
            for k in range(N):
                z = np.concatenate([[self.h], self.X[k], self.U[k]])
                for sign in ((1.0,) if k == 0 else (-1.0,) if k == N - 1 else (1.0, -1.0)):
                    def Rows(v, _sign=sign):
                        return self._ControlPoints(_sign, v)

                    self._Add(prog.AddConstraint(Evaluator(Rows), lb, ub, z), "control_points", k)
        # ---- the collocation constraints ---------------------------------------------------
        self.friction = None
        if options.friction is not None and not self.kinematic:
            self.friction = _FrictionRows(robot, dynamics, options.friction, friction_loads,
                                          self.u_scale)
        for k in range(N - 1):
            z = np.concatenate([[self.h], self.X[k], self.U[k], self.X[k + 1], self.U[k + 1]])
            zeros = np.zeros(self.nx)
            self._Add(prog.AddConstraint(Evaluator(self._Interval), zeros, zeros, z),
                      "dynamics", k)
            # Between the knots: the distances at the cubic's quarter points and midpoint (the
            # collocation point), the friction budget at the collocation point.
            if self.distances is not None:
                P = len(self.distances) * len(INNER_POINTS)
                self._Add(prog.AddConstraint(Evaluator(self._InnerDistances),
                                             np.full(P, options.minimum_distance),
                                             np.full(P, np.inf), z), "distances", k)
            if self.friction is not None:
                rows = self.friction.size
                self._Add(prog.AddConstraint(Evaluator(self._MidpointFriction),
                                             np.full(rows, -np.inf), np.zeros(rows), z),
                          "friction", k)
        # ---- friction at the knots ---------------------------------------------------------
        if self.friction is not None:
            for k in range(N):
                z = np.concatenate([self.X[k], self.U[k]])
                rows = self.friction.size
                self._Add(prog.AddConstraint(Evaluator(self.friction), np.full(rows, -np.inf),
                                             np.zeros(rows), z), "friction", k)
        # ---- the goal --------------------------------------------------------------------
        self._AddGoal(goal)
        # ---- the via-poses: a goal's rows at an inner knot ---------------------------------
        for k, via_goal in via:
            if via_goal.rest:
                self._Add(prog.AddBoundingBoxConstraint(0.0, 0.0, self.X[k][n:]), "via", k)
            rows = GoalRows(model, via_goal)
            self._Add(prog.AddConstraint(Evaluator(rows), rows.lower, rows.upper,
                                         self.X[k][:n]), "via", k)
        # ---- the objective ---------------------------------------------------------------
        self._AddObjective()

    # ---- helpers -----------------------------------------------------------------------------
    def _Add(self, binding, group, k=None):
        binding.evaluator().set_description(group if k is None else f"{group}[{k}]")
        self._groups.setdefault(group, []).append(binding)
        return binding

    def Midpoint(self, h: float, xk: np.ndarray, uk: np.ndarray, xk1: np.ndarray,
                 uk1: np.ndarray) -> tuple:
        """(x_c, u_c, ẋ_c, their Jacobians w.r.t. z = (h, x_k, u_k, x_{k+1}, u_{k+1}),
        f_c and F_c): the interval's collocation point (see the module docstring)."""
        nx, nu = self.nx, self.nu
        fk, Fk = self.f(xk, uk)
        fk1, Fk1 = self.f(xk1, uk1)
        xc = 0.5 * (xk + xk1) + h / 8.0 * (fk - fk1)
        uc = 0.5 * (uk + uk1)
        xdc = -1.5 / h * (xk - xk1) - 0.25 * (fk + fk1)
        nz = 1 + 2 * (nx + nu)
        ixk, iuk = slice(1, 1 + nx), slice(1 + nx, 1 + nx + nu)
        ixk1 = slice(1 + nx + nu, 1 + 2 * nx + nu)
        iuk1 = slice(1 + 2 * nx + nu, nz)
        eye = np.eye(nx)
        Dxc = np.zeros((nx, nz))
        Dxc[:, 0] = (fk - fk1) / 8.0
        Dxc[:, ixk] = 0.5 * eye + h / 8.0 * Fk[:, :nx]
        Dxc[:, iuk] = h / 8.0 * Fk[:, nx:]
        Dxc[:, ixk1] = 0.5 * eye - h / 8.0 * Fk1[:, :nx]
        Dxc[:, iuk1] = -h / 8.0 * Fk1[:, nx:]
        Duc = np.zeros((nu, nz))
        Duc[:, iuk] = 0.5 * np.eye(nu)
        Duc[:, iuk1] = 0.5 * np.eye(nu)
        Dxd = np.zeros((nx, nz))
        Dxd[:, 0] = 1.5 / (h * h) * (xk - xk1)
        Dxd[:, ixk] = -1.5 / h * eye - 0.25 * Fk[:, :nx]
        Dxd[:, iuk] = -0.25 * Fk[:, nx:]
        Dxd[:, ixk1] = 1.5 / h * eye - 0.25 * Fk1[:, :nx]
        Dxd[:, iuk1] = -0.25 * Fk1[:, nx:]
        fc, Fc = self.f(xc, uc)
        return xc, uc, xdc, Dxc, Duc, Dxd, fc, Fc

    def _ControlPoints(self, sign, z):
        """The inner Bézier control point of the cubic next to a knot, x_k + sign h f_k / 3
        (sign +1: P1 of the interval after knot k; −1: P2 of the interval before it), its
        speeds and joint coordinates, with their Jacobian w.r.t. z = (h, x_k, u_k)."""
        nx, n = self.nx, self.n
        h, x, u = z[0], z[1:1 + nx], z[1 + nx:]
        f, F = self.f(x, u)
        P = x + sign * h * f / 3.0
        D = np.zeros((nx, z.size))
        D[:, 0] = sign * f / 3.0
        D[:, 1:1 + nx] = np.eye(nx) + sign * h / 3.0 * F[:, :nx]
        D[:, 1 + nx:] = sign * h / 3.0 * F[:, nx:]
        rows = np.concatenate([n + self.speed_index, self.joint_index]).astype(int)
        return P[rows], D[rows]

    def _Split(self, z):
        nx, nu = self.nx, self.nu
        return (z[0], z[1:1 + nx], z[1 + nx:1 + nx + nu], z[1 + nx + nu:1 + 2 * nx + nu],
                z[1 + 2 * nx + nu:])

    def _Interval(self, z):
        nx = self.nx
        h, xk, uk, xk1, uk1 = self._Split(z)
        xc, uc, xdc, Dxc, Duc, Dxd, fc, Fc = self.Midpoint(h, xk, uk, xk1, uk1)
        # The defect times h: in the state's units (m, rad, m/s, rad/s), which the solvers'
        # feasibility tolerance is then measured in.
        defect = xdc - fc
        D = h * (Dxd - Fc[:, :nx] @ Dxc - Fc[:, nx:] @ Duc)
        D[:, 0] += defect
        return h * defect, D

    def InnerPoint(self, s: float, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The interval's cubic x(t_k + s h) (Hermite through (x_k, f_k), (x_{k+1}, f_{k+1}))
        and its Jacobian w.r.t. z = (h, x_k, u_k, x_{k+1}, u_{k+1}), the inputs scaled as the
        program's variables (:attr:`u_scale`); at s = 1/2 the collocation point x_c."""
        nx, nu = self.nx, self.nu
        h, xk, uk, xk1, uk1 = self._Split(z)
        fk, Fk = self.f(xk, uk)
        fk1, Fk1 = self.f(xk1, uk1)
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        x = h00 * xk + h10 * h * fk + h01 * xk1 + h11 * h * fk1
        D = np.zeros((nx, z.size))
        eye = np.eye(nx)
        D[:, 0] = h10 * fk + h11 * fk1
        D[:, 1:1 + nx] = h00 * eye + h10 * h * Fk[:, :nx]
        D[:, 1 + nx:1 + nx + nu] = h10 * h * Fk[:, nx:]
        D[:, 1 + nx + nu:1 + 2 * nx + nu] = h01 * eye + h11 * h * Fk1[:, :nx]
        D[:, 1 + 2 * nx + nu:] = h11 * h * Fk1[:, nx:]
        return x, D

    def _InnerDistances(self, z):
        n = self.n
        rows, J = [], []
        for s in INNER_POINTS:
            x, D = self.InnerPoint(s, z)
            d, Jd = self.distances(x[:n])
            rows.append(d)
            J.append(Jd @ D[:n])
        return np.concatenate(rows), np.vstack(J)

    def _MidpointFriction(self, z):
        nx = self.nx
        h, xk, uk, xk1, uk1 = self._Split(z)
        xc, uc, _, Dxc, Duc, _, _, _ = self.Midpoint(h, xk, uk, xk1, uk1)
        rows, Jc = self.friction(np.concatenate([xc, uc]))
        return rows, Jc[:, :nx] @ Dxc + Jc[:, nx:] @ Duc

    def _AddGoal(self, goal):
        prog, n = self.prog, self.n
        qN = self.X[-1][:n]
        if goal.rest:
            self._Add(prog.AddBoundingBoxConstraint(0.0, 0.0, self.X[-1][n:]), "goal")
        rows = GoalRows(self.model, goal)
        self._goal_rows = rows
        self._Add(prog.AddConstraint(Evaluator(rows), rows.lower, rows.upper, qN), "goal")

    def _AddObjective(self):
        options, prog, N = self.options, self.prog, self.N
        T = (N - 1) * self.h
        time_weight = {"time": 1.0, "effort": 0.0, "sum": options.time_weight}[options.objective]
        effort_weight = {"time": 0.0, "effort": 1.0, "sum": options.effort_weight}[
            options.objective]
        if time_weight > 0.0:
            prog.AddLinearCost(time_weight * T)
        if effort_weight > 0.0:
            # ∫ Σ u'² dt by the trapezoid rule (u' = u / u_ref: dimensionless).
            weights = np.full(N, 1.0)
            weights[0] = weights[-1] = 0.5
            total = sum(w * sum(u * u for u in self.U[k]) for k, w in enumerate(weights))
            if options.duration is not None:
                h = options.duration / (N - 1)
                prog.AddQuadraticCost(effort_weight * h * total, is_convex=True)
            else:
                prog.AddCost(effort_weight * self.h * total)

    # ---- the guess and the solve -------------------------------------------------------------
    def SetInitialGuess(self, h: float, X: np.ndarray, U: np.ndarray) -> None:
        """The solver's starting point: h, the states (N × nx) and the inputs (N × nu,
        physical: τ or η̇; scaled here)."""
        prog = self.prog
        prog.SetInitialGuess(self.h, h)
        prog.SetInitialGuess(self.X, np.asarray(X, dtype=float))
        prog.SetInitialGuess(self.U, np.asarray(U, dtype=float) / self.u_scale)

    def Solve(self, solver: str) -> tuple[object, SolveAttempt]:
        """One solve with ``"snopt"`` or ``"ipopt"`` from the guess set: (result, attempt)."""
        options = self.options
        solver_options = SolverOptions()
        if solver == "snopt":
            engine = SnoptSolver()
            sid = engine.id()
            solver_options.SetOption(sid, "Major iterations limit", int(options.max_iterations))
            solver_options.SetOption(sid, "Iterations limit", int(50 * options.max_iterations))
            solver_options.SetOption(sid, "Major feasibility tolerance",
                                     float(options.feasibility_tolerance))
            solver_options.SetOption(sid, "Major optimality tolerance",
                                     float(options.optimality_tolerance))
        else:
            engine = IpoptSolver()
            sid = engine.id()
            solver_options.SetOption(sid, "max_iter", int(options.max_iterations))
            solver_options.SetOption(sid, "tol", float(options.optimality_tolerance))
            solver_options.SetOption(sid, "constr_viol_tol", float(options.feasibility_tolerance))
            solver_options.SetOption(sid, "print_level", 0)
        if not engine.available() or not engine.enabled():
            raise PlanningError(f"the solver {solver!r} is not available in this Drake build")
        start = time.perf_counter()
        result = engine.Solve(self.prog, None, solver_options)
        seconds = time.perf_counter() - start
        worst, group = self.MaxViolation(result.GetSolution())
        details = result.get_solver_details()
        code = getattr(details, "info", getattr(details, "status", None))
        # Accepted: the solver says solved and no constraint is violated by more than ten
        # times the tolerance, relative (as SNOPT measures its feasibility) to the size of the
        # solution's largest entry where it exceeds 1 (a wheel angle of 40 rad after 4 m).
        size = max(1.0, float(np.max(np.abs(result.GetSolution()))))
        success = (bool(result.is_success())
                   and worst <= 10.0 * options.feasibility_tolerance * size)
        attempt = SolveAttempt({"snopt": "SNOPT", "ipopt": "IPOPT"}[solver],
                               result.get_solution_result().name, None if code is None
                               else int(code), worst, group, seconds, success)
        return result, attempt

    def Defects(self, h: float, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """The collocation defects ẋ_c − f(x_c, u_c) ((N − 1) × nx, in the state's rates) of
        the knots h, X (N × nx) and U (N × nu, physical: τ or η̇): zero where the cubic obeys
        the dynamics at each interval's midpoint (the program keeps h times them)."""
        X = np.asarray(X, dtype=float)
        U = np.asarray(U, dtype=float) / self.u_scale
        out = []
        for k in range(len(X) - 1):
            _, _, xdc, _, _, _, fc, _ = self.Midpoint(float(h), X[k], U[k], X[k + 1], U[k + 1])
            out.append(xdc - fc)
        return np.array(out)

    def Violations(self, z: np.ndarray) -> dict:
        """The largest violation of each constraint group at the decision vector ``z``."""
        out = {}
        prog = self.prog
        for group, bindings in self._groups.items():
            worst = 0.0
            for binding in bindings:
                values = prog.GetBindingVariableValues(binding, z)
                y = np.asarray(binding.evaluator().Eval(values), dtype=float).ravel()
                lb = binding.evaluator().lower_bound()
                ub = binding.evaluator().upper_bound()
                excess = np.maximum(lb - y, y - ub)
                if excess.size:
                    worst = max(worst, float(np.max(excess)))
            out[group] = max(worst, 0.0)
        return out

    def MaxViolation(self, z: np.ndarray) -> tuple[float, str]:
        violations = self.Violations(z)
        group = max(violations, key=violations.get)
        return violations[group], group

    def Knots(self, result: MathematicalProgramResult) -> tuple[float, np.ndarray, np.ndarray]:
        """(h, X (N × nx), U (N × nu) physical) of a solution."""
        h = float(result.GetSolution(self.h))
        X = np.asarray(result.GetSolution(self.X), dtype=float)
        U = np.asarray(result.GetSolution(self.U), dtype=float) * self.u_scale
        return h, X, U


class GoalRows:
    """The goal's rows at q (a constraint on the last knot's q): (y, ∂y/∂q) and their bounds
    ``lower``, ``upper``.

    - :class:`EndEffectorGoal`, task ``"pose_so3"``: e = (p_goal − p_WE, Log(R_goal R_WEᵀ))
      (the controller's error, ``CalcTaskErrors``); rows ‖e_p‖² <= tol_p² and ‖e_R‖² <= tol_R²
      or, with a tolerance 0, those three rows = 0;
    - other tasks: each row of e within ± the tolerance of its unit (0: equal);
    - :class:`BaseGoal`: (x − x_g)² + (y − y_g)² <= tol² (or both rows = 0) and, with a
      heading, |φ − φ_g| <= tol_φ.
    """

    def __init__(self, model: MobileManipulatorModel, goal: EndEffectorGoal) -> None:
        self.model, self.goal = model, goal
        n = model.num_positions()
        self.n = n
        lower, upper = [], []
        if isinstance(goal, EndEffectorGoal):
            goal.CheckFor(model)
            self.r_goal = np.array(goal.target)
            self.zero = np.zeros(model.num_actuators())
            if model.task.name == "pose_so3":
                for tol in (goal.position_tolerance, goal.rotation_tolerance):
                    if tol > 0.0:
                        lower.append([-np.inf])
                        upper.append([tol * tol])
                    else:
                        lower.append(np.zeros(3))
                        upper.append(np.zeros(3))
                self.mode = "pose_so3"
            else:
                from mm_drake.kinematics.units import TaskCoordinateUnits

                tol = np.array([goal.rotation_tolerance if u == "rad" else goal.position_tolerance
                                for u in TaskCoordinateUnits(model)])
                lower.append(-tol)
                upper.append(tol)
                self.mode = "task"
        elif isinstance(goal, BaseGoal):
            self.pose = model.base.pose_indices()
            if goal.position_tolerance > 0.0:
                lower.append([-np.inf])
                upper.append([goal.position_tolerance ** 2])
            else:
                lower.append(np.zeros(2))
                upper.append(np.zeros(2))
            if goal.phi is not None:
                lower.append([-goal.heading_tolerance])
                upper.append([goal.heading_tolerance])
            self.mode = "base"
        else:
            raise ValueError(f"goal must be an EndEffectorGoal or a BaseGoal; got "
                             f"{type(goal).__name__}")
        self.lower = np.concatenate([np.asarray(v, dtype=float) for v in lower])
        self.upper = np.concatenate([np.asarray(v, dtype=float) for v in upper])

    def Error(self, q: np.ndarray) -> np.ndarray:
        """The goal's error at q: the task error e (p) or the base's (dx, dy[, dφ])."""
        return self(q)[0] if self.mode == "base" else self._TaskError(q)[0]

    def _TaskError(self, q):
        z = InitializeAutoDiff(q).ravel()
        zero = np.array([AutoDiffXd(0.0)] * len(self.zero), dtype=object)
        e, _ = self.model.CalcTaskErrors(z, zero, self.r_goal, np.zeros(len(self.r_goal)))
        return ExtractValue(e).ravel(), ExtractGradient(e)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        goal = self.goal
        if self.mode == "base":
            ix, iy, iphi = self.pose
            dx, dy = q[ix] - goal.x, q[iy] - goal.y
            rows, J = [], []
            if goal.position_tolerance > 0.0:
                row = np.zeros(self.n)
                row[ix], row[iy] = 2 * dx, 2 * dy
                rows.append([dx * dx + dy * dy])
                J.append(row[None])
            else:
                rows.append([dx, dy])
                Jxy = np.zeros((2, self.n))
                Jxy[0, ix] = Jxy[1, iy] = 1.0
                J.append(Jxy)
            if goal.phi is not None:
                row = np.zeros(self.n)
                row[iphi] = 1.0
                rows.append([q[iphi] - goal.phi])
                J.append(row[None])
            return np.concatenate(rows), np.vstack(J)
        e, De = self._TaskError(q)
        if self.mode == "task":
            return e, De
        rows, J = [], []
        for part, tol in ((slice(0, 3), goal.position_tolerance),
                          (slice(3, 6), goal.rotation_tolerance)):
            if tol > 0.0:
                rows.append([e[part].dot(e[part])])
                J.append(2.0 * e[part][None] @ De[part])
            else:
                rows.append(e[part])
                J.append(De[part])
        return np.concatenate(rows), np.vstack(J)


class _FrictionRows:
    """The friction budget's pyramid at one knot, rows <= 0: the QP's own
    (``FrictionBudget.Pyramid``, one implementation), G_λ(N) λ + G_τ τ − b(N), evaluated on
    AutoDiffXd for its Jacobian; λ from the reduced dynamics' ``CalcConstraintForce``
    (AutoDiffXd), N the static wheel loads at q (``mm_drake.robots.loads.WheelLoads``; their
    change with q by central differences), rows in units of the robot's weight."""

    def __init__(self, robot, dynamics, budget, loads, u_scale):
        model = robot.model
        self.n, self.m = model.num_positions(), model.num_actuators()
        self.k = model.num_constraints()
        self.budget = budget
        self.mode = budget.Mode(model)
        self.scale = np.asarray(u_scale, dtype=float)
        self.wheels = self.mode == "wheels"
        self.size = 8 if self.wheels else 4
        self._ad = dynamics.ToAutoDiffXd()
        self._ws_ad = self._ad.CreateWorkspace()
        self._dynamics = dynamics
        self._ws = dynamics.CreateWorkspace()
        self._fixed = budget.normal_load
        self._loads = loads
        if self._fixed is None and loads is None:
            from mm_drake.robots.loads import WheelLoads

            self._loads = WheelLoads(robot)
        self.mass = float(dynamics.multibody_dynamics.plant.CalcTotalMass(
            dynamics.multibody_dynamics.plant.CreateDefaultContext()))
        pose = set(model.base.pose_indices())
        self._shape_coordinates = [i for i in range(self.n) if i not in pose]
        self._memo: dict = {}

    def Loads(self, q: np.ndarray) -> np.ndarray:
        """The normal loads [N] at q: the budget's (one, or one per wheel) or the static
        share of the weight on each driven wheel."""
        if self._fixed is not None:
            return np.atleast_1d(np.asarray(self._fixed, dtype=float))
        # WheelLoads reads the centre of mass from the workspace's context: set it to q.
        self._dynamics.multibody_dynamics.CalcFramePose(q, workspace=self._ws)
        return np.asarray(self._loads(self._ws, q), dtype=float)

    def _LoadsAndGradient(self, q):
        key = q.tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        N0 = self.Loads(q)
        G = np.zeros((N0.size, self.n))
        if self._fixed is None:
            # The loads are the weight's share in the base's own frame: the base's planar pose
            # does not change them (its columns stay zero).
            step = 1e-6
            for i in self._shape_coordinates:
                dq = np.zeros(self.n)
                dq[i] = step
                G[:, i] = (self.Loads(q + dq) - self.Loads(q - dq)) / (2 * step)
        if len(self._memo) > 4096:
            self._memo.clear()
        self._memo[key] = (N0, G)
        return N0, G

    def ConstraintForce(self, x: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """λ (k,) at (q, η, τ) and ∂λ/∂(q, η, τ) (k × (n + 2m))."""
        n, m = self.n, self.m
        z = InitializeAutoDiff(np.concatenate([x, tau])).ravel()
        lam = self._ad.CalcConstraintForce(z[:n], z[n:n + m], z[n + m:], workspace=self._ws_ad)
        return ExtractValue(lam).ravel(), ExtractGradient(lam)

    def Rows(self, x: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pyramid's rows (<= 0 inside) in N, and their Jacobian w.r.t. (q, η, τ)."""
        n, m = self.n, self.m
        nz = n + 2 * m
        lam, L = self.ConstraintForce(x, tau)
        loads, G = self._LoadsAndGradient(x[:n])
        G_full = np.zeros((loads.size, nz))
        G_full[:, :n] = G
        D_tau = np.zeros((m, nz))
        D_tau[:, n + m:] = np.eye(m)
        G_lambda, G_tau, b = self.budget.Pyramid(self.mode, InitializeAutoDiff(loads, G_full)
                                                 .ravel(), m)
        rows = (G_lambda @ InitializeAutoDiff(lam, L).ravel()
                + G_tau @ InitializeAutoDiff(tau, D_tau).ravel() - b)
        return ExtractValue(rows).ravel(), ExtractGradient(rows)

    def __call__(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Memoized by the point (a solver asks for the values and the Jacobian apart).
        key = b"rows" + z.tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        nx = self.n + self.m
        x, u = z[:nx], z[nx:]
        rows, J = self.Rows(x, self.scale * u)
        J = J.copy()
        J[:, nx:] *= self.scale
        scale = 1.0 / (self.mass * 9.81)  # rows in units of the robot's weight
        out = (rows * scale, J * scale)
        if len(self._memo) > 4096:
            self._memo.clear()
        self._memo[key] = out
        return out
