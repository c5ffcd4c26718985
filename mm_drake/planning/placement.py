"""Where the robot should stand: configurations that reach one or several end-effector targets
from one base pose, found by optimization (:func:`Reach`, :func:`PlaceBase`), and the grid of
base positions evaluated all at once (:func:`PlacementGrid`, of which
``mm_drake.analysis.placement.BasePlacementMap`` is the one-target case).

:func:`Reach` solves one nonlinear program (SNOPT, IPOPT) over K configurations q_1 … q_K that
share the base's pose (x, y, φ): each q_i meets target i (an
:class:`~mm_drake.planning.problem.EndEffectorGoal`: the controller's task error at q_i, within
the goal's tolerance; the same rows as a plan's goal), every q_i is inside the joint limits and
keeps ``minimum_distance`` from the scene (``mm_drake.scene.DistanceQuery``, through
:class:`~mm_drake.planning.transcription.DistanceRows`), and the objective is either the
distance to a seed configuration (``"distance"``: the goal configuration a plan starts its
guess from) or the smallest of the targets' arm manipulabilities (``"manipulability"``:
maximized), w_i = √det(J_p J_pᵀ), J_p the end effector's translational Jacobian with respect to
the arm's joints (the base held still), the measure of ``BasePlacementMap``.

:func:`PlacementGrid` runs damped least squares over a grid of base positions × targets in one
vectorized call of ``MobileManipulatorModel.CalcBatchKinematics`` per iteration (the base
facing the targets' centroid), and scores each cell by the smallest manipulability over the
targets where all are reached. :func:`PlaceBase` starts :func:`Reach` from the grid's best
cells and returns the best optimum, together with that grid for comparison.

Units: SI (m, rad).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from mm_drake.kinematics.algebra import GramRootDeterminant
from mm_drake.planning.problem import EndEffectorGoal
from mm_drake.planning.transcription import (
    DistanceRows,
    Evaluator,
    GoalRows,
    PlanningError,
)
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene

__all__ = ["ArmManipulability", "PlaceBase", "Placement", "PlacementGrid", "PositionGoals",
           "Reach", "ReachResult"]


def _ArmIndices(model):
    base = model.base.num_chain_positions()
    arm = np.arange(base, model.chain.num_joints())
    if arm.size == 0:
        raise ValueError(f"{model.name} has no arm joint to reach a target with")
    return arm


def ArmManipulability(robot: Robot, q: npt.ArrayLike) -> float:
    """w = √det(J_p J_pᵀ) at q: J_p (3 × arm joints) the end effector's translational Jacobian
    w.r.t. the arm's joints (the base held still), the measure of ``BasePlacementMap`` (in m
    per revolute joint's column)."""
    model = robot.model
    arm = _ArmIndices(model)
    J = np.asarray(model.CalcJacobian(np.asarray(q, dtype=float)), dtype=float)
    return float(GramRootDeterminant(J[3:6][:, arm][None])[0])


class _Manipulability:
    """w(q) and ∂w/∂q (AutoDiffXd through the model's geometric Jacobian)."""

    def __init__(self, model):
        self.model = model
        self.arm = _ArmIndices(model)

    def __call__(self, q):
        z = InitializeAutoDiff(q).ravel()
        J = self.model.CalcJacobian(z)
        Jp = J[3:6][:, self.arm]
        G = Jp @ Jp.T
        det = (G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1])
               - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
               + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]))
        value = det.value()
        grad = np.asarray(det.derivatives(), dtype=float)
        w = math.sqrt(max(value, 1e-30))
        return np.array([w]), (grad / (2.0 * w))[None]


@dataclass(frozen=True)
class ReachResult:
    """A solution of :func:`Reach`: ``Q`` (K × n) one configuration per target (sharing the
    base's pose ``base`` = (x, y, φ)), ``errors`` (K × p) the task errors at them,
    ``manipulability`` (K,) the arm manipulabilities, ``min_distance`` the smallest distance to
    the scene (inf without one), ``attempts`` the solver runs (words), ``seconds``."""

    Q: np.ndarray
    base: np.ndarray
    errors: np.ndarray
    manipulability: np.ndarray
    min_distance: float
    attempts: tuple
    seconds: float

    @property
    def score(self) -> float:
        """The smallest manipulability over the targets."""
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
          minimum_manipulability: float = 0.0, collision: str = "spheres") -> ReachResult:
    """Configurations that reach ``targets`` from one base pose (see the module docstring).

    Args:
        robot: the robot.
        targets: EndEffectorGoals (or task postures r, p numbers each), K >= 1.
        q_seed: the starting configuration (n), the same for every target; its base pose is
            the starting base pose.
        scene: keep ``minimum_distance`` [m] from it (None: no distances).
        objective: ``"distance"`` (minimize Σ_i ‖W (q_i − q_seed)‖²) or ``"manipulability"``
            (maximize the smallest arm manipulability over the targets).
        weights: W's diagonal (n; default 1).
        fixed_base: keep the base at q_seed's pose.
        solver: ``"auto"`` (SNOPT, then IPOPT), ``"snopt"`` or ``"ipopt"``.
        minimum_manipulability: a lower bound on every target's manipulability.
        collision: the robot's shapes for the distances (``"spheres"`` or ``"convex_hull"``,
            see ``transcription.DistanceRows``).

    Raises:
        ValueError: bad arguments. PlanningError: no solver converged (saying what was tried).
    """
    model = robot.model
    n = model.num_positions()
    q_seed = FiniteVector("q_seed", q_seed, n)
    goals = _Targets(targets, model)
    if objective not in ("distance", "manipulability"):
        raise ValueError(f"Reach: objective must be 'distance' or 'manipulability'; got "
                         f"{objective!r}")
    Positive("minimum_distance", minimum_distance, "m", owner="Reach")
    W = np.ones(n) if weights is None else FiniteVector("weights", weights, n)
    K = len(goals)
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
        rows = GoalRows(model, goals[i])
        Add(prog.AddConstraint(Evaluator(rows), rows.lower, rows.upper, Q[i]), "goal")
    distances = None
    if scene is not None and len(scene):
        distances = DistanceRows(robot, scene, influence_distance, collision=collision)
        P = len(distances)
        for i in range(K):
            Add(prog.AddConstraint(Evaluator(distances), np.full(P, minimum_distance),
                                   np.full(P, np.inf), Q[i]), "distances")
    manipulability = _Manipulability(model)
    if objective == "distance":
        for i in range(K):
            prog.AddQuadraticErrorCost(np.diag(W * W), q_seed, Q[i])
        if minimum_manipulability > 0.0:
            for i in range(K):
                Add(prog.AddConstraint(Evaluator(manipulability), [minimum_manipulability],
                                       [np.inf], Q[i]), "manipulability")
    else:
        t = prog.NewContinuousVariables(1, "t")[0]
        for i in range(K):
            # w(q_i) − t >= 0.
            def Row(z, _m=manipulability):
                w, Dw = _m(z[:-1])
                return w - z[-1], np.hstack([Dw, [[-1.0]]])

            Add(prog.AddConstraint(Evaluator(Row), [0.0], [np.inf], np.append(Q[i], t)),
                "manipulability")
        prog.AddLinearCost(-t)
        # A little of the distance to the seed keeps the free directions still.
        for i in range(K):
            prog.AddQuadraticErrorCost(1e-6 * np.diag(W * W), q_seed, Q[i])
        Add(prog.AddBoundingBoxConstraint(max(minimum_manipulability, 0.0), np.inf, t),
            "manipulability")
        prog.SetInitialGuess(t, 0.0)
    for i in range(K):
        prog.SetInitialGuess(Q[i], q_seed)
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
    return ReachResult(Qv, Qv[0][pose].copy(), errors, w, d_min, tuple(attempts), seconds)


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


def PlacementGrid(robot: Robot, targets: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike,
                  *, heading: float | None = None, q_arm: npt.ArrayLike | None = None,
                  iterations: int = 200, tolerance: float = 1e-4,
                  damping: float = 0.02) -> dict:
    """Base positions on a grid against K target positions (K × 3, m): for each cell the base
    faces the targets' centroid (or has the fixed ``heading`` [rad]) and the arm solves each
    target's position by damped least squares within its joint limits, every cell and target
    at once (``CalcBatchKinematics``).

    Returns a dict: ``xs``, ``ys``, ``Q`` (len(ys), len(xs), K, n), ``error`` (..., K) [m],
    ``reached`` (len(ys), len(xs), K), ``manipulability`` (..., K; NaN where not reached),
    ``score`` (len(ys), len(xs)): the smallest manipulability over the targets where all are
    reached, NaN elsewhere.

    Raises:
        ValueError: targets not K × 3 finite numbers, empty or non-finite grids, bad options,
            a robot without an arm joint.
    """
    model = robot.model
    T = np.atleast_2d(np.asarray(targets, dtype=float))
    if T.ndim != 2 or T.shape[1] != 3 or T.shape[0] < 1 or not np.all(np.isfinite(T)):
        raise ValueError(f"targets must be K x 3 finite positions [m]; got "
                         f"{np.asarray(targets).tolist()!r}")
    xs = FiniteVector("xs", xs)
    ys = FiniteVector("ys", ys)
    Positive("tolerance", tolerance, "m")
    Positive("damping", damping, "m")
    if int(iterations) < 1:
        raise ValueError(f"iterations must be >= 1; got {iterations!r}")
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
        Q[:, :, iphi] = float(heading)
    Q[:, :, arm] = np.clip(q_arm, lower_arm, upper_arm)
    Q = Q.reshape(cells * K, n)
    target = np.tile(T, (cells, 1))
    eye = np.eye(3) * damping**2
    for _ in range(int(iterations)):
        out = model.CalcBatchKinematics(Q)
        error = target - out["X_WE"][:, :3, 3]
        Jp = out["J"][:, 3:6, :][:, :, arm]
        step = np.linalg.solve(Jp @ np.swapaxes(Jp, 1, 2) + eye, error[:, :, None])
        Q[:, arm] = np.clip(Q[:, arm] + (np.swapaxes(Jp, 1, 2) @ step)[:, :, 0],
                            lower_arm, upper_arm)
    out = model.CalcBatchKinematics(Q)
    distance = np.linalg.norm(target - out["X_WE"][:, :3, 3], axis=1)
    Jp = out["J"][:, 3:6, :][:, :, arm]
    w = GramRootDeterminant(Jp)
    reached = distance <= tolerance
    shape = X.shape
    reached = reached.reshape(*shape, K)
    w = np.where(reached, w.reshape(*shape, K), np.nan)
    all_reached = reached.all(axis=-1)
    score = np.where(all_reached, np.min(np.where(reached, w, np.inf), axis=-1), np.nan)
    return {"xs": xs, "ys": ys, "Q": Q.reshape(*shape, K, n),
            "error": distance.reshape(*shape, K), "reached": reached, "manipulability": w,
            "score": score}


@dataclass(frozen=True)
class Placement:
    """:func:`PlaceBase`'s answer: the optimum (``reach``, a :class:`ReachResult`), the grid it
    started from (``grid``, :func:`PlacementGrid`'s dict) and that grid's best cell's score
    and index (``grid_best``, ``grid_best_index``)."""

    reach: ReachResult
    grid: dict
    grid_best: float
    grid_best_index: tuple

    @property
    def base(self) -> np.ndarray:
        return self.reach.base


def PlaceBase(robot: Robot, targets: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike, *,
              scene: Scene | None = None, starts: int = 3, minimum_distance: float = 0.05,
              solver: str = "auto", **grid_options) -> Placement:
    """The base pose (and the arm's configurations) that reaches every target position
    (K × 3, m) with the largest smallest arm manipulability, inside the joint limits and
    ``minimum_distance`` from the scene: :func:`Reach` (``objective="manipulability"``)
    started from the ``starts`` best cells of :func:`PlacementGrid` over ``xs`` × ``ys``; the
    best optimum is kept.

    Raises:
        ValueError: bad arguments, or no grid cell reaches every target (widen the grid).
        PlanningError: no start converged.
    """
    model = robot.model
    grid = PlacementGrid(robot, targets, xs, ys, **grid_options)
    score = grid["score"]
    if not np.any(np.isfinite(score)):
        raise ValueError(f"PlaceBase: no cell of the {score.shape[1]} x {score.shape[0]} grid "
                         "reaches every target; widen xs, ys")
    flat = np.where(np.isfinite(score), score, -np.inf).ravel()
    order = np.argsort(-flat)[:max(1, int(starts))]
    best_index = np.unravel_index(int(order[0]), score.shape)
    goals = PositionGoals(model, targets)
    best, errors = None, []
    for index in order:
        if not np.isfinite(flat[index]):
            break
        cell = np.unravel_index(int(index), score.shape)
        Q0 = grid["Q"][cell]
        try:
            found = Reach(robot, goals, Q0[0], scene=scene, objective="manipulability",
                          minimum_distance=minimum_distance, solver=solver)
        except PlanningError as err:
            errors.append(str(err))
            continue
        if best is None or found.score > best.score:
            best = found
    if best is None:
        raise PlanningError("PlaceBase: no start converged: " + " | ".join(errors))
    return Placement(best, grid, float(score[best_index]), tuple(int(i) for i in best_index))


def PositionGoals(model: MobileManipulatorModel, positions: npt.ArrayLike) -> list[EndEffectorGoal]:
    """End-effector goals for target positions (K × 3, m) whatever the orientation: for the
    task ``"pose_so3"`` (p, Log R = 0) with a rotation tolerance of π (every orientation is
    within it), for ``"position"`` the positions themselves.

    Raises:
        ValueError: positions not K × 3 finite numbers, or a task without the end effector's
            3-D position.
    """
    T = np.atleast_2d(np.asarray(positions, dtype=float))
    if T.ndim != 2 or T.shape[1] != 3 or T.shape[0] < 1 or not np.all(np.isfinite(T)):
        raise ValueError(f"targets must be K x 3 finite positions [m]; got "
                         f"{np.asarray(positions).tolist()!r}")
    if model.task.name == "pose_so3":
        return [EndEffectorGoal(tuple(t) + (0.0, 0.0, 0.0), rotation_tolerance=math.pi)
                for t in T]
    if model.task.name == "position":
        return [EndEffectorGoal(tuple(t)) for t in T]
    raise ValueError(f"position targets need a task with the end effector's 3-D position "
                     f"('pose_so3' or 'position'); {model.name!r} has {model.task!r}")
