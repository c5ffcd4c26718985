"""Where the robot should stand: configurations that reach one or several end-effector targets
from one base pose, found by optimization (:func:`Reach`, :func:`PlaceBase`), and the grid of
base positions evaluated all at once (:func:`PlacementGrid`, of which
``mm_drake.analysis.placement.BasePlacementMap`` is the one-target case).

:func:`Reach` solves one nonlinear program (SNOPT, IPOPT) over K configurations q_1 … q_K that
share the base's pose (x, y, φ): each q_i meets target i (an
:class:`~mm_drake.planning.problem.EndEffectorGoal`: the controller's task error at q_i, within
the goal's tolerance; the same rows as a plan's goal), every q_i is inside the joint limits and
keeps ``minimum_distance`` from the scene (``mm_drake.scene.DistanceQuery``, through
:class:`~mm_drake.planning.transcription.DistanceRows`), and the objective is one of

- ``"distance"``: the distance to a seed configuration (the goal configuration a plan starts its
  guess from);
- ``"manipulability"``: the smallest of the targets' arm manipulabilities, maximized:
  w_i = √det(J_p J_pᵀ), J_p the end effector's translational Jacobian with respect to the arm's
  joints (the base held still), the measure of ``BasePlacementMap``;
- ``"margin"``: the smallest margin to the arm's joint limits over the targets, maximized, each
  joint's margin min(q_j − lower_j, upper_j − q_j) / (upper_j − lower_j) (a fraction of its
  range, at most 1/2; joints without both limits do not count).

:func:`PlacementGrid` is the inverse-reachability map: damped least squares over a grid of base
positions × targets, every cell and target in one vectorized call of
``MobileManipulatorModel.CalcBatchKinematics`` per iteration (in chunks of at most ``chunk``
configurations, so that a large grid's arrays stay bounded), the base facing the targets'
centroid; each cell is scored, where every target is reached (and, with a scene, the
configurations keep ``minimum_distance`` from it, by the same distance rows as :func:`Reach`),
by the smallest of the same measure over the targets. :func:`PlaceBase` starts :func:`Reach`
from the grid's best cells (their configurations as the seeds) and returns the best optimum,
together with that grid: the optimum is continuous in the base's pose and the arm's joints,
so it scores at least as well as the grid's best cell, which is one feasible start.

Units: SI (m, rad).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from mm_drake.kinematics.algebra import GramRootDeterminant
from mm_drake.planning.problem import EndEffectorGoal
from mm_drake.planning.transcription import (
    DistanceRows,
    Evaluator,
    GoalRows,
    PlanningError,
)
from mm_drake.validation import FiniteVector, Positive, RealNumber

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene

__all__ = ["ArmManipulability", "RelativeJointMargin", "PLACEMENT_SCORES", "PlaceBase",
           "Placement", "PlacementGrid", "PositionGoals", "PositionTargets", "Reach",
           "ReachResult"]

#: The measures a placement maximizes (see the module docstring).
PLACEMENT_SCORES = ("manipulability", "margin")
#: The largest number of configurations (cells × targets) of one batched kinematics call of
#: :func:`PlacementGrid` by default.
DEFAULT_CHUNK = 20000
#: :func:`PlacementGrid`'s least squares stop for a configuration within CONVERGED × the
#: tolerance of its target, or when PATIENCE steps have not shortened its best error by STALLED
#: of it.
CONVERGED = 1e-2
STALLED = 1e-4
PATIENCE = 10


def _ArmIndices(model):
    base = model.base.num_chain_positions()
    arm = np.arange(base, model.chain.num_joints())
    if arm.size == 0:
        raise ValueError(f"{model.name} has no arm joint to reach a target with")
    return arm


def _MarginJoints(robot):
    """The arm's joints with both limits (a range below 1000: a planar joint's ±1000 m is not a
    limit), their lower limits and ranges."""
    arm = _ArmIndices(robot.model)
    lower, upper = robot.position_limits()
    keep = [int(i) for i in arm if np.isfinite(lower[i]) and np.isfinite(upper[i])
            and upper[i] - lower[i] < 1e3]
    return np.array(keep, dtype=int), lower[keep], upper[keep] - lower[keep]


def ArmManipulability(robot: Robot, q: npt.ArrayLike) -> float:
    """w = √det(J_p J_pᵀ) at q: J_p (3 × arm joints) the end effector's translational Jacobian
    w.r.t. the arm's joints (the base held still), the measure of ``BasePlacementMap`` (in m
    per revolute joint's column)."""
    model = robot.model
    arm = _ArmIndices(model)
    J = np.asarray(model.CalcJacobian(np.asarray(q, dtype=float)), dtype=float)
    return float(GramRootDeterminant(J[3:6][:, arm][None])[0])


def RelativeJointMargin(robot: Robot, Q: npt.ArrayLike) -> np.ndarray:
    """The smallest margin to the arm's joint limits at each configuration of ``Q`` (n or
    (…, n)), as a fraction of each joint's range (see the module docstring): 1/2 at the middle
    of every range, 0 at a limit, negative outside; inf for an arm without limited joints."""
    joints, lower, span = _MarginJoints(robot)
    Q = np.asarray(Q, dtype=float)
    if joints.size == 0:
        return np.full(Q.shape[:-1], np.inf)
    fraction = (Q[..., joints] - lower) / span
    return np.min(np.minimum(fraction, 1.0 - fraction), axis=-1)


class _ArmKinematics:
    """At one q, from one batched kinematics call on q and q ± h e_j for each arm joint j:
    the end effector's position p_WE (3,) with ∂p/∂q = J_p (the geometric Jacobian's
    translational rows, w.r.t. q̇ of the model's q), and the arm manipulability w(q) with ∂w/∂q
    by central differences of w (h = STEP; its error O(h²) and ε w / h, below 1e-10).
    Memoized by q's values: the goal rows and the manipulability row of one q share a call."""

    STEP = 1e-6

    def __init__(self, model):
        self.model = model
        self.arm = _ArmIndices(model)
        self._cache: dict = {}

    def __call__(self, q):
        key = q.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        arm, h = self.arm, self.STEP
        Q = np.tile(q, (1 + 2 * arm.size, 1))
        for k, j in enumerate(arm):
            Q[1 + 2 * k, j] += h
            Q[2 + 2 * k, j] -= h
        out = self.model.CalcBatchKinematics(Q)
        w = GramRootDeterminant(out["J"][:, 3:6, :][:, :, arm])
        Dw = np.zeros((1, q.size))
        Dw[0, arm] = (w[1::2] - w[2::2]) / (2.0 * h)
        value = (out["X_WE"][0, :3, 3].copy(), out["J"][0, 3:6, :].copy(), np.array([w[0]]), Dw)
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = value
        return value

    def Manipulability(self, q):
        """(w (1,), ∂w/∂q (1 × n))."""
        return self(q)[2:]


class _PositionRows:
    """A position target's rows from :class:`_ArmKinematics`: e = p_goal − p_WE(q), as
    ``GoalRows`` writes them for a target whose orientation is free (the three rows e = 0, or
    ‖e‖² <= tol²; for ``"pose_so3"`` its rotation rows are then always met and left out)."""

    def __init__(self, kinematics, goal):
        self.kinematics = kinematics
        self.p_goal = np.array(goal.target[:3])
        self.tolerance = goal.position_tolerance
        self.lower = np.array([-np.inf]) if self.tolerance > 0.0 else np.zeros(3)
        self.upper = np.array([self.tolerance**2]) if self.tolerance > 0.0 else np.zeros(3)

    def __call__(self, q):
        p, Jp = self.kinematics(q)[:2]
        e = self.p_goal - p
        if self.tolerance > 0.0:
            return np.array([e.dot(e)]), (-2.0 * e[None] @ Jp)
        return e, -Jp


def _IsPositionTarget(model, goal):
    """A goal whose orientation is free: ``"pose_so3"`` with a rotation tolerance of π or more,
    or a ``"position"`` task's exact position."""
    if model.task.name == "pose_so3":
        return goal.rotation_tolerance >= math.pi
    return model.task.name == "position" and goal.position_tolerance == 0.0


@dataclass(frozen=True)
class ReachResult:
    """A solution of :func:`Reach`: ``Q`` (K × n) one configuration per target (sharing the
    base's pose ``base`` = (x, y, φ)), ``errors`` (K × p) the task errors at them,
    ``manipulability`` (K,) the arm manipulabilities, ``margin`` (K,) the joint-limit margins
    (:func:`RelativeJointMargin`), ``min_distance`` the smallest distance to the scene (inf
    without one), ``objective`` what was optimized, ``attempts`` the solver runs (words),
    ``seconds`` their wall time."""

    Q: np.ndarray
    base: np.ndarray
    errors: np.ndarray
    manipulability: np.ndarray
    min_distance: float
    attempts: tuple
    seconds: float
    margin: np.ndarray | None = None
    objective: str = "distance"

    @property
    def score(self) -> float:
        """The smallest joint-limit margin over the targets for the objective ``"margin"``,
        else the smallest manipulability."""
        if self.objective == "margin" and self.margin is not None:
            return float(np.min(self.margin))
        return float(np.min(self.manipulability))


def _Targets(targets, model):
    if isinstance(targets, EndEffectorGoal):
        targets = [targets]
    out = []
    for target in targets:
        if not isinstance(target, EndEffectorGoal):
            target = EndEffectorGoal(target)
        target.CheckFor(model)
        out.append(target)
    if not out:
        raise ValueError("Reach: give at least one target")
    return out


def Reach(robot: Robot, targets: EndEffectorGoal | Sequence[EndEffectorGoal],
          q_seed: npt.ArrayLike, *, scene: Scene | None = None,
          objective: str = "distance", minimum_distance: float = 0.05,
          influence_distance: float = 0.3, joint_limit_margin: float = 1e-3,
          weights: npt.ArrayLike | None = None, fixed_base: bool = False,
          solver: str = "auto", max_iterations: int = 500,
          minimum_manipulability: float = 0.0, collision: str = "spheres",
          distances: DistanceRows | None = None) -> ReachResult:
    """Configurations that reach ``targets`` from one base pose (see the module docstring).

    Args:
        robot: the robot.
        targets: EndEffectorGoals (or task postures r, p numbers each), K >= 1.
        q_seed: the starting configuration (n), the same for every target, or one per target
            (K × n, sharing q_seed[0]'s base pose); its base pose is the starting base pose.
        scene: keep ``minimum_distance`` [m] from it (None: no distances).
        objective: ``"distance"`` (minimize Σ_i ‖W (q_i − q_seed_i)‖²), ``"manipulability"``
            (maximize the smallest arm manipulability over the targets) or ``"margin"``
            (maximize the smallest joint-limit margin).
        weights: W's diagonal (n; default 1).
        fixed_base: keep the base at q_seed's pose.
        solver: ``"auto"`` (SNOPT, then IPOPT), ``"snopt"`` or ``"ipopt"``.
        minimum_manipulability: a lower bound on every target's manipulability.
        collision: the robot's shapes for the distances (``"spheres"`` or ``"convex_hull"``,
            see ``transcription.DistanceRows``).
        distances: the scene's distance rows already built (a ``DistanceRows`` of this robot
            and ``scene``; building them takes longer than a solve), or None.

    Raises:
        ValueError: bad arguments. PlanningError: no solver converged (saying what was tried).
    """
    model = robot.model
    n = model.num_positions()
    goals = _Targets(targets, model)
    K = len(goals)
    seeds = np.asarray(q_seed, dtype=float) if not isinstance(q_seed, str) else q_seed
    if np.ndim(seeds) == 2:
        if np.shape(seeds) != (K, n) or not np.all(np.isfinite(seeds)):
            raise ValueError(f"Reach: q_seed must be {n} finite numbers or one such row per "
                             f"target ({K} x {n}); got shape {np.shape(seeds)}")
        seeds = np.array(seeds, dtype=float)
    else:
        seeds = np.tile(FiniteVector("q_seed", q_seed, n, owner="Reach"), (K, 1))
    q_seed = seeds[0]
    if objective not in ("distance",) + PLACEMENT_SCORES:
        raise ValueError(f"Reach: objective must be one of "
                         f"{['distance', *PLACEMENT_SCORES]}; got {objective!r}")
    if solver not in ("auto", "snopt", "ipopt"):
        raise ValueError(f"Reach: solver must be 'auto', 'snopt' or 'ipopt'; got {solver!r}")
    Positive("minimum_distance", minimum_distance, "m", owner="Reach")
    W = np.ones(n) if weights is None else FiniteVector("weights", weights, n)
    prog = MathematicalProgram()
    Q = np.array([prog.NewContinuousVariables(n, f"q{i}") for i in range(K)])
    ix, iy, iphi = model.base.pose_indices()
    pose = [ix, iy, iphi]
    chain = model.chain.num_joints()
    extra = np.arange(chain, n)  # coordinates outside the chain (wheel angles): held
    lower, upper = robot.position_limits()
    limited = [i for i in range(n) if np.isfinite(lower[i]) and np.isfinite(upper[i])
               and upper[i] - lower[i] < 1e3]
    groups = {}
    kinematics = _ArmKinematics(model)

    def Add(binding, group):
        binding.evaluator().set_description(group)
        groups.setdefault(group, []).append(binding)

    for i in range(K):
        if i:
            for c in pose:
                Add(prog.AddLinearEqualityConstraint(Q[i][c] - Q[0][c], 0.0), "base")
        if fixed_base:
            Add(prog.AddBoundingBoxConstraint(q_seed[pose], q_seed[pose], Q[i][pose]), "base")
        if extra.size:
            Add(prog.AddBoundingBoxConstraint(q_seed[extra], q_seed[extra], Q[i][extra]),
                "base")
        if limited:
            Add(prog.AddBoundingBoxConstraint(lower[limited] + joint_limit_margin,
                                              upper[limited] - joint_limit_margin,
                                              Q[i][limited]), "joint_limits")
        rows = (_PositionRows(kinematics, goals[i]) if _IsPositionTarget(model, goals[i])
                else GoalRows(model, goals[i]))
        Add(prog.AddConstraint(Evaluator(rows), rows.lower, rows.upper, Q[i]), "goal")
    if scene is None or not len(scene):
        distances = None
    else:
        if distances is None:
            distances = DistanceRows(robot, scene, influence_distance, collision=collision)
        elif not isinstance(distances, DistanceRows) or distances.query.scene != scene:
            raise ValueError("Reach: distances must be the DistanceRows of the scene given")
        P = len(distances)
        for i in range(K):
            Add(prog.AddConstraint(Evaluator(distances), np.full(P, minimum_distance),
                                   np.full(P, np.inf), Q[i]), "distances")
    manipulability = kinematics.Manipulability
    if objective == "distance" or minimum_manipulability > 0.0:
        if minimum_manipulability > 0.0:
            for i in range(K):
                Add(prog.AddConstraint(Evaluator(manipulability), [minimum_manipulability],
                                       [np.inf], Q[i]), "manipulability")
    if objective == "distance":
        for i in range(K):
            prog.AddQuadraticErrorCost(np.diag(W * W), seeds[i], Q[i])
    else:
        t = prog.NewContinuousVariables(1, "t")[0]
        if objective == "manipulability":
            for i in range(K):
                # w(q_i) − t >= 0.
                def Row(z, _m=manipulability):
                    w, Dw = _m(z[:-1])
                    return w - z[-1], np.hstack([Dw, [[-1.0]]])

                Add(prog.AddConstraint(Evaluator(Row), [0.0], [np.inf], np.append(Q[i], t)),
                    "score")
            prog.SetInitialGuess(t, 0.0)
        else:
            joints, low, span = _MarginJoints(robot)
            if joints.size == 0:
                raise ValueError(f"Reach: objective 'margin' needs arm joints with limits; "
                                 f"{model.name!r} has none")
            for i in range(K):
                # (q_j − lower_j) / span_j − t >= 0 and (upper_j − q_j) / span_j − t >= 0.
                for sign, offset in ((1.0, -low / span), (-1.0, 1.0 + low / span)):
                    A = np.hstack([sign * np.diag(1.0 / span), -np.ones((joints.size, 1))])
                    Add(prog.AddLinearConstraint(A, -offset, np.full(joints.size, np.inf),
                                                 np.append(Q[i][joints], t)), "score")
            prog.SetInitialGuess(t, float(np.min(RelativeJointMargin(robot, seeds))))
        prog.AddLinearCost(-t)
        # A little of the distance to the seed keeps the free directions still.
        for i in range(K):
            prog.AddQuadraticErrorCost(1e-6 * np.diag(W * W), seeds[i], Q[i])
    for i in range(K):
        prog.SetInitialGuess(Q[i], seeds[i])
    attempts = []
    start = time.perf_counter()
    order = {"auto": ("snopt", "ipopt"), "snopt": ("snopt",), "ipopt": ("ipopt",)}[solver]
    for name in order:
        result, words, worst = _SolveProgram(prog, name, max_iterations, groups)
        attempts.append(words)
        if result.is_success() and worst <= 1e-5:
            break
    else:
        raise PlanningError(f"Reach: no configuration reaches the {K} target(s) from the "
                            f"seed {np.round(q_seed, 4).tolist()}: tried "
                            + "; ".join(attempts))
    seconds = time.perf_counter() - start
    Qv = np.array([result.GetSolution(Q[i]) for i in range(K)])
    errors = np.array([GoalRows(model, goals[i]).Error(Qv[i]) for i in range(K)])
    w = np.array([ArmManipulability(robot, Qv[i]) for i in range(K)])
    d_min = math.inf
    if distances is not None:
        d_min = float(min(np.min(distances(Qv[i])[0]) for i in range(K)))
    return ReachResult(Qv, Qv[0][pose].copy(), errors, w, d_min, tuple(attempts), seconds,
                       RelativeJointMargin(robot, Qv), objective)


def _SolveProgram(prog, name, max_iterations, groups):
    """One solve; (result, words, largest violation)."""
    options = SolverOptions()
    if name == "snopt":
        engine = SnoptSolver()
        options.SetOption(engine.id(), "Major iterations limit", int(max_iterations))
        options.SetOption(engine.id(), "Major optimality tolerance", 1e-6)
    else:
        engine = IpoptSolver()
        options.SetOption(engine.id(), "max_iter", int(max_iterations))
        options.SetOption(engine.id(), "print_level", 0)
    start = time.perf_counter()
    result = engine.Solve(prog, None, options)
    seconds = time.perf_counter() - start
    z = result.GetSolution()
    worst, where = 0.0, "none"
    for group, bindings in groups.items():
        for binding in bindings:
            y = np.asarray(binding.evaluator().Eval(prog.GetBindingVariableValues(binding, z)),
                           dtype=float).ravel()
            excess = np.maximum(binding.evaluator().lower_bound() - y,
                                y - binding.evaluator().upper_bound())
            if excess.size and float(np.max(excess)) > worst:
                worst, where = float(np.max(excess)), group
    words = (f"{name.upper()}: {result.get_solution_result().name}, largest violation "
             f"{worst:.3g} ({where}), {seconds:.1f} s")
    return result, words, worst


# ---- the grid --------------------------------------------------------------------------------


def PositionTargets(positions: npt.ArrayLike, name: str = "targets") -> np.ndarray:
    """Target positions as a K × 3 float array (one 3-vector is K = 1).

    Raises:
        ValueError: naming ``name``: not K × 3 numbers (K >= 1), or not finite.
    """
    try:
        T = np.array(positions, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be K x 3 finite positions [m]; got {positions!r}") \
            from None
    if T.ndim == 1:
        T = T[None]
    if T.ndim != 2 or T.shape[1] != 3 or T.shape[0] < 1:
        raise ValueError(f"{name} must be K x 3 finite positions [m] (K >= 1); got shape "
                         f"{np.shape(positions)}: {np.asarray(positions).tolist()!r}")
    if not np.all(np.isfinite(T)):
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(T))[:, 0]})
        raise ValueError(f"{name} must be finite; rows {bad} of {T.tolist()} are not")
    return T


def PlacementGrid(robot: Robot, targets: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike,
                  *, heading: float | None = None, q_arm: npt.ArrayLike | None = None,
                  iterations: int = 200, tolerance: float = 1e-4, damping: float = 0.02,
                  score: str = "manipulability", scene: Scene | None = None,
                  minimum_distance: float = 0.05, influence_distance: float = 0.3,
                  collision: str = "spheres", chunk: int = DEFAULT_CHUNK,
                  distances: DistanceRows | None = None) -> dict:
    """Base positions on a grid against K target positions (K × 3, m): for each cell the base
    faces the targets' centroid (or has the fixed ``heading`` [rad]) and the arm solves each
    target's position by damped least squares within its joint limits, every cell and target
    at once (``CalcBatchKinematics`` on at most ``chunk`` configurations per call).

    Args:
        q_arm: the arm's starting configuration (default: the middle of each joint's limits,
            and 0.3 for a joint without limits: away from the stretched arm, where the
            translational Jacobian loses rank and least squares stalls).
        iterations: damped least-squares steps; damping: λ of J_pᵀ (J_p J_pᵀ + λ² I)⁻¹ [m].
        tolerance: the largest position error [m] at which a target counts as reached.
        score: the cells' measure, ``"manipulability"`` or ``"margin"`` (see the module
            docstring).
        scene: with a scene, a cell counts only where every target's configuration keeps
            ``minimum_distance`` [m] from it (the distance rows of :func:`Reach`, with its
            ``influence_distance`` and ``collision`` shapes; one query per configuration of a
            cell that reaches every target).
        chunk: the most configurations (cells × K) per batched call.
        distances: the scene's distance rows already built (see :func:`Reach`), or None.

    Returns a dict: ``xs``, ``ys``, ``Q`` (len(ys), len(xs), K, n), ``error`` (..., K) [m],
    ``reached`` (len(ys), len(xs), K), ``manipulability`` and ``margin`` (..., K; NaN where not
    reached), ``clearance`` (len(ys), len(xs): the smallest distance to the scene over the
    targets' configurations; NaN where not every target is reached or without a scene),
    ``feasible`` (every target reached, and clear of the scene), ``score`` (len(ys),
    len(xs)): the smallest of ``score``'s measure over the targets where feasible, NaN
    elsewhere; ``score_kind``, ``cells``, ``batch_calls`` (kinematics calls) and
    ``seconds`` (the least-squares part's wall time; the scene's queries not included).

    Raises:
        ValueError: targets not K × 3 finite numbers, empty or non-finite grids, bad options,
            a robot without an arm joint.
    """
    model = robot.model
    T = PositionTargets(targets)
    xs = FiniteVector("xs", xs)
    ys = FiniteVector("ys", ys)
    Positive("tolerance", tolerance, "m")
    Positive("damping", damping, "m")
    if isinstance(iterations, bool) or int(iterations) != iterations or int(iterations) < 1:
        raise ValueError(f"iterations must be an integer >= 1; got {iterations!r}")
    if isinstance(chunk, bool) or int(chunk) != chunk or int(chunk) < 1:
        raise ValueError(f"chunk must be an integer >= 1 (configurations per call); got "
                         f"{chunk!r}")
    if score not in PLACEMENT_SCORES:
        raise ValueError(f"score must be one of {list(PLACEMENT_SCORES)}; got {score!r}")
    if heading is not None:
        heading = RealNumber("heading", heading, "rad")
    n = model.num_positions()
    arm = _ArmIndices(model)
    lower, upper = robot.position_limits()
    lower_arm, upper_arm = lower[arm], upper[arm]
    if q_arm is None:
        bounded = np.isfinite(lower_arm) & np.isfinite(upper_arm)
        q_arm = np.full(arm.size, 0.3)
        q_arm[bounded] = 0.5 * (lower_arm[bounded] + upper_arm[bounded])
    q_arm = FiniteVector("q_arm", q_arm, arm.size)
    K = T.shape[0]
    X, Y = np.meshgrid(xs, ys)
    cells = X.size
    ix, iy, iphi = model.base.pose_indices()
    centre = T.mean(axis=0)
    Q = np.zeros((cells, K, n))
    Q[:, :, ix] = X.ravel()[:, None]
    Q[:, :, iy] = Y.ravel()[:, None]
    if heading is None:
        Q[:, :, iphi] = np.arctan2(centre[1] - Y.ravel(), centre[0] - X.ravel())[:, None]
    else:
        Q[:, :, iphi] = heading
    Q[:, :, arm] = np.clip(q_arm, lower_arm, upper_arm)
    Q = Q.reshape(cells * K, n)
    target = np.tile(T, (cells, 1))
    eye = np.eye(3) * damping**2
    distance = np.empty(cells * K)
    w = np.empty(cells * K)
    calls = 0
    start = time.perf_counter()
    for begin in range(0, cells * K, int(chunk)):
        part = np.arange(begin, min(begin + int(chunk), cells * K))
        # Only the configurations still moving are evaluated: one stops when it is within
        # CONVERGED × tolerance of its target, or when PATIENCE steps have not shortened its
        # best error by STALLED of it (it is at the closest point its arm and limits allow).
        active = part
        best = np.full(part.size, np.inf)
        waited = np.zeros(part.size, dtype=int)
        for _ in range(int(iterations)):
            out = model.CalcBatchKinematics(Q[active])
            calls += 1
            error = target[active] - out["X_WE"][:, :3, 3]
            size = np.linalg.norm(error, axis=1)
            better = size < (1.0 - STALLED) * best
            best = np.where(better, size, np.minimum(best, size))
            waited = np.where(better, 0, waited + 1)
            moving = (size > CONVERGED * tolerance) & (waited < PATIENCE)
            if not moving.any():
                break
            active, error = active[moving], error[moving]
            best, waited = best[moving], waited[moving]
            Jp = out["J"][moving][:, 3:6, :][:, :, arm]
            step = np.linalg.solve(Jp @ np.swapaxes(Jp, 1, 2) + eye, error[:, :, None])
            Q[np.ix_(active, arm)] = np.clip(
                Q[np.ix_(active, arm)] + (np.swapaxes(Jp, 1, 2) @ step)[:, :, 0],
                lower_arm, upper_arm)
        out = model.CalcBatchKinematics(Q[part])
        calls += 1
        distance[part] = np.linalg.norm(target[part] - out["X_WE"][:, :3, 3], axis=1)
        w[part] = GramRootDeterminant(out["J"][:, 3:6, :][:, :, arm])
    seconds = time.perf_counter() - start
    shape = X.shape
    reached = (distance <= tolerance).reshape(*shape, K)
    Q = Q.reshape(*shape, K, n)
    w = np.where(reached, w.reshape(*shape, K), np.nan)
    margin = np.where(reached, RelativeJointMargin(robot, Q), np.nan)
    feasible = reached.all(axis=-1)
    clearance = np.full(shape, np.nan)
    if scene is not None and len(scene):
        Positive("minimum_distance", minimum_distance, "m")
        rows = distances if distances is not None else DistanceRows(
            robot, scene, influence_distance, collision=collision)
        for cell in zip(*np.nonzero(feasible)):
            clearance[cell] = min(float(np.min(rows(q)[0])) for q in Q[cell])
        feasible &= clearance >= minimum_distance
    measure = w if score == "manipulability" else margin
    values = np.where(feasible, np.min(np.where(reached, measure, np.inf), axis=-1), np.nan)
    return {"xs": xs, "ys": ys, "Q": Q, "error": distance.reshape(*shape, K),
            "reached": reached, "manipulability": w, "margin": margin,
            "clearance": clearance, "feasible": feasible, "score": values,
            "score_kind": score, "cells": cells, "batch_calls": calls, "seconds": seconds}


@dataclass(frozen=True)
class Placement:
    """:func:`PlaceBase`'s answer: the optimum (``reach``, a :class:`ReachResult`), the grid it
    started from (``grid``, :func:`PlacementGrid`'s dict), that grid's best cell's score and
    index (``grid_best``, ``grid_best_index``), the starts tried (``starts``: each start's
    cell, its score after the optimization or None, and the solver's words) and the wall time
    of the grid and of the optimizations (``grid_seconds``, ``seconds``)."""

    reach: ReachResult
    grid: dict
    grid_best: float
    grid_best_index: tuple
    starts: tuple = ()
    grid_seconds: float = 0.0
    seconds: float = 0.0

    @property
    def base(self) -> np.ndarray:
        """The optimized base pose (x, y, φ) [m, m, rad]."""
        return self.reach.base

    @property
    def score(self) -> float:
        """The optimum's score (the grid's measure: ``grid["score_kind"]``)."""
        return self.reach.score


def PlaceBase(robot: Robot, targets: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike, *,
              scene: Scene | None = None, starts: int = 3, minimum_distance: float = 0.05,
              score: str = "manipulability", solver: str = "auto",
              **grid_options) -> Placement:
    """The base pose (and the arm's configurations) that reaches every target position
    (K × 3, m) with the largest ``score`` (the smallest arm manipulability or joint-limit
    margin over the targets), inside the joint limits and ``minimum_distance`` from the scene:
    :func:`Reach` (``objective=score``) started from the ``starts`` best cells of
    :func:`PlacementGrid` over ``xs`` × ``ys`` (the same scene, distance and measure; each
    cell's configurations the seeds); the best optimum is kept.

    Raises:
        ValueError: bad arguments, or no grid cell reaches every target (clear of the scene):
            widen the grid, or the targets are out of the robot's reach.
        PlanningError: no start converged.
    """
    model = robot.model
    if isinstance(starts, bool) or int(starts) != starts or int(starts) < 1:
        raise ValueError(f"PlaceBase: starts must be an integer >= 1; got {starts!r}")
    goals = PositionGoals(model, targets)
    distances = None
    if scene is not None and len(scene):
        distances = DistanceRows(robot, scene, grid_options.get("influence_distance", 0.3),
                                 collision=grid_options.get("collision", "spheres"))
    grid = PlacementGrid(robot, targets, xs, ys, scene=scene, minimum_distance=minimum_distance,
                         score=score, distances=distances, **grid_options)
    values = grid["score"]
    if not np.any(np.isfinite(values)):
        reached = int(grid["reached"].all(axis=-1).sum())
        why = (f"; {reached} reach every target but come closer than {minimum_distance} m to "
               "the scene" if reached else "")
        raise ValueError(f"PlaceBase: no cell of the {values.shape[1]} x {values.shape[0]} grid "
                         f"reaches every target {PositionTargets(targets).tolist()}{why}; "
                         "widen xs, ys, or move the targets within the arm's reach")
    flat = np.where(np.isfinite(values), values, -np.inf).ravel()
    order = [int(i) for i in np.argsort(-flat, kind="stable")[:int(starts)]
             if np.isfinite(flat[i])]
    best_index = np.unravel_index(order[0], values.shape)
    best, errors, tried = None, [], []
    start = time.perf_counter()
    for index in order:
        cell = np.unravel_index(index, values.shape)
        try:
            found = Reach(robot, goals, grid["Q"][cell], scene=scene, objective=score,
                          minimum_distance=minimum_distance, solver=solver,
                          collision=grid_options.get("collision", "spheres"),
                          influence_distance=grid_options.get("influence_distance", 0.3),
                          distances=distances)
        except PlanningError as err:
            errors.append(str(err))
            tried.append((tuple(int(i) for i in cell), None, str(err)))
            continue
        tried.append((tuple(int(i) for i in cell), found.score, "; ".join(found.attempts)))
        if best is None or found.score > best.score:
            best = found
    seconds = time.perf_counter() - start
    if best is None:
        raise PlanningError("PlaceBase: no start converged: " + " | ".join(errors))
    return Placement(best, grid, float(values[best_index]), tuple(int(i) for i in best_index),
                     tuple(tried), float(grid["seconds"]), seconds)


def PositionGoals(model: MobileManipulatorModel, positions: npt.ArrayLike) -> list[EndEffectorGoal]:
    """End-effector goals for target positions (K × 3, m) whatever the orientation: for the
    task ``"pose_so3"`` (p, Log R = 0) with a rotation tolerance of π (every orientation is
    within it), for ``"position"`` the positions themselves.

    Raises:
        ValueError: positions not K × 3 finite numbers, or a task without the end effector's
            3-D position.
    """
    T = PositionTargets(positions)
    if model.task.name == "pose_so3":
        return [EndEffectorGoal(tuple(t) + (0.0, 0.0, 0.0), rotation_tolerance=math.pi)
                for t in T]
    if model.task.name == "position":
        return [EndEffectorGoal(tuple(t)) for t in T]
    raise ValueError(f"position targets need a task with the end effector's 3-D position "
                     f"('pose_so3' or 'position'); {model.name!r} has {model.task!r}")
