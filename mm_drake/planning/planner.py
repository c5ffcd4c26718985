"""Trajectory optimization for a wheeled mobile manipulator: :func:`PlanTrajectory` (and its
kinematic variant, :func:`PlanKinematicTrajectory`).

From a start state (q0, η0) to a goal (:class:`~mm_drake.planning.problem.EndEffectorGoal`:
the end effector's pose or task posture, with a tolerance; or a
:class:`~mm_drake.planning.problem.BaseGoal`), over a fixed or free duration: the nonlinear
program of :mod:`mm_drake.planning.transcription` (Hermite-Simpson collocation on (q, η), with
eq. 8 or the kinematic model as the derivative), solved by SNOPT or IPOPT (Drake's pip wheel),
started from a guess that respects the wheels:

1. the goal configuration q_goal: :func:`~mm_drake.planning.placement.Reach` (the goal's rows,
   joint limits, the scene's distances; nearest to q0), tried from q0 and from base poses that
   put q0's arm offset on the target from several headings;
2. a path from q0 to q_goal that the wheels can drive (:func:`InterpolatedGuess`): a
   differential drive turns toward the goal, drives straight and turns to its final heading,
   each phase a minimum-jerk profile, while the arm moves on a minimum-jerk profile over the
   whole duration; η from q̇ = S(q) η (exactly, the path being one the wheels can drive);
   coordinates outside the chain (wheel angles) integrated from it. Other bases move straight;
3. for the reduced dynamics: the kinematic plan from that path (``initial_guess="kinematic"``,
   the default: the least acceleration over the guess's duration, or the plan's own fixed
   duration), its τ from eq. 9 at its knots.

The result is a :class:`~mm_drake.planning.plan.Plan` with the solver's attempts and the
violations of every constraint at the knots and between them; a solve that does not converge
raises :class:`~mm_drake.planning.transcription.PlanningError` saying what was tried.

When to use which: the kinematic variant (``dynamics="kinematic"``) is fast (its derivative is
S(q) η and its input η̇, no dynamics evaluated) and enough when the motion is slow against the
motors (the efforts are then only checked, from eq. 9); its minimum time needs
``acceleration_limits`` (without a bound on η̇ it is not defined, and ``PlanOptions`` refuses
it), or give it a fixed duration. The reduced dynamics when the motors' efforts, the floor's
friction or the motion's duration under them matter (minimum time, heavy loads, fast moves):
its minimum time is bounded by the effort limits themselves.

Units: SI.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.planning.guess import (
    BaseRoute,
    GoalConfiguration,
    GuessDuration,
    InterpolatedGuess,
)
from mm_drake.planning.plan import Plan
from mm_drake.planning.problem import BaseGoal, EndEffectorGoal, PlanOptions
from mm_drake.planning.transcription import DistanceRows, PlanningError, Transcription
from mm_drake.robots.robot import Robot
from mm_drake.validation import FiniteVector

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any

    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.scene import Scene

__all__ = ["PlanKinematicTrajectory", "PlanTrajectory", "ViaKnots"]

#: The initial guesses :func:`PlanTrajectory` knows (besides a Plan).
INITIAL_GUESSES = ("auto", "interpolation", "kinematic")
#: The solvers each ``PlanOptions.solver`` tries, in order. IPOPT first: on these programs
#: (constraints in their units, a tolerance in those units) it converged where SNOPT, whose
#: feasibility is relative to the solution's size, stopped short or took many times longer.
SOLVER_ORDER = {"auto": ("ipopt", "snopt"), "snopt": ("snopt",), "ipopt": ("ipopt",)}


def _Limits(robot, options):
    limits = options.limits if options.limits is not None else robot.ActuatorLimits()
    names = robot.model.actuator_velocity_names()
    if tuple(limits.names) != tuple(names):
        raise ValueError(f"PlanOptions.limits are for the actuators {list(limits.names)}; the "
                         f"robot's are {list(names)}")
    return limits


def PlanTrajectory(robot: Robot, q0: npt.ArrayLike, goal: EndEffectorGoal | BaseGoal, *,
                   eta0: npt.ArrayLike | None = None, scene: Scene | None = None,
                   options: PlanOptions | None = None,
                   initial_guess: str | Plan = "auto", goal_configuration: npt.ArrayLike | None
                   = None, robot_spec: str | None = None,
                   robot_options: dict | None = None,
                   via: Sequence[tuple[float, EndEffectorGoal | BaseGoal]] = ()) -> Plan:
    """A trajectory from (q0, η0) to ``goal`` (see the module docstring).

    Args:
        robot: the robot (its model, dynamics, limits and collision geometry).
        q0: the start configuration (n); eta0: the start velocities (m; default 0).
        goal: an ``EndEffectorGoal`` or a ``BaseGoal``.
        scene: the obstacles to keep ``options.minimum_distance`` from (None: none).
        options: the transcription and solver (``PlanOptions``; default its defaults).
        initial_guess: ``"auto"`` (``"kinematic"`` for the reduced dynamics,
            ``"interpolation"`` for the kinematic variant), ``"interpolation"``,
            ``"kinematic"``, or a Plan (its state and τ at this plan's knots; its duration is
            the guess's).
        goal_configuration: q_goal for the guess (default: :func:`GoalConfiguration`).
        robot_spec, robot_options: the robot's name (a preset or a robot file) and options,
            kept for the plan's file.
        via: via-poses, ``(s, goal)`` pairs: the plan meets ``goal`` (an ``EndEffectorGoal``
            or a ``BaseGoal``, within its tolerance; at rest there if it asks for rest) at the
            knot nearest the fraction ``s`` of its duration, 0 < s < 1, each at a knot of its
            own (:func:`ViaKnots`). The guess does not pass through them: the solver bends it.

    Returns:
        the :class:`~mm_drake.planning.plan.Plan`.

    Raises:
        ValueError: bad arguments (named, with what is expected).
        PlanningError: the solver did not converge (every attempt listed).
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
    options = PlanOptions() if options is None else options
    if not isinstance(options, PlanOptions):
        raise ValueError(f"options must be a PlanOptions; got {type(options).__name__}")
    if not isinstance(goal, (EndEffectorGoal, BaseGoal)):
        raise ValueError(f"goal must be an EndEffectorGoal or a BaseGoal; got "
                         f"{type(goal).__name__}")
    model = robot.model
    n, m = model.num_positions(), model.num_actuators()
    q0 = FiniteVector("q0", q0, n, model.position_names())
    eta0 = np.zeros(m) if eta0 is None else FiniteVector("eta0", eta0, m,
                                                         model.actuator_velocity_names())
    goal.CheckFor(model)
    via_knots = ViaKnots(via, options.knots, model)
    if scene is not None:
        from mm_drake.scene import Scene

        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be an mm_drake.scene.Scene or None; got "
                             f"{type(scene).__name__}")
    if scene is not None and options.distances and len(scene):
        from mm_drake.scene import RobotCollisionGeometry

        if not RobotCollisionGeometry(robot, options.collision_geometry).links:
            raise ValueError(f"PlanTrajectory: {robot.name!r} has no collision geometry to keep "
                             f"the scene {scene.name!r}'s distances with; plan without the "
                             "scene, or with PlanOptions(distances=False)")
    if isinstance(initial_guess, str) and initial_guess not in INITIAL_GUESSES:
        raise ValueError(f"initial_guess must be one of {list(INITIAL_GUESSES)} or a Plan; got "
                         f"{initial_guess!r}")
    if not isinstance(initial_guess, (str, Plan)):
        raise ValueError(f"initial_guess must be one of {list(INITIAL_GUESSES)} or a Plan; got "
                         f"{type(initial_guess).__name__}")
    if robot.gravity_compensated_joints and options.efforts and not options.kinematic:
        raise ValueError(f"PlanTrajectory: {robot.name!r} declares counterbalanced joints "
                         f"{list(robot.gravity_compensated_joints)}, whose effort limit bounds "
                         "the motor's share; the planner bounds τ itself: plan with "
                         "efforts=False or without the declaration")
    if options.friction is not None and options.kinematic:
        raise ValueError("PlanOptions: the friction budget needs the reduced dynamics (the "
                         "kinematic variant has no forces)")
    limits = _Limits(robot, options)
    start = time.perf_counter()
    N = options.knots
    dynamics = None if options.kinematic else robot.MakeDynamics()
    # ---- the guess ---------------------------------------------------------------------------
    if isinstance(initial_guess, Plan):
        h0, X0, U0 = _FromPlan(initial_guess, N, options, dynamics)
    else:
        kind = initial_guess
        if kind == "auto":
            kind = "interpolation" if options.kinematic else "kinematic"
        if kind == "kinematic" and options.kinematic:
            kind = "interpolation"
        q_goal = (GoalConfiguration(robot, q0, goal, scene=scene, options=options)
                  if goal_configuration is None
                  else FiniteVector("goal_configuration", goal_configuration, n))
        route = None
        if scene is not None and options.distances and len(scene):
            rows = DistanceRows(robot, scene, options.influence_distance,
                                options.self_collision_pairs, options.collision_geometry)
            route = BaseRoute(robot, q0, q_goal, rows, options.minimum_distance)
        unit = np.linspace(0.0, 1.0, N)
        Q, H, _ = InterpolatedGuess(robot, q0, q_goal, unit, route)
        T0 = (options.duration if options.duration is not None else
              min(max(GuessDuration(robot, H, unit, limits), options.min_duration),
                  options.max_duration))
        times = unit * T0
        Q, H, A = InterpolatedGuess(robot, q0, q_goal, times, route)
        H[0] = eta0
        if kind == "kinematic":
            kinematic_options = _KinematicOf(options, T0)
            guess = PlanTrajectory(robot, q0, goal, eta0=eta0, scene=scene,
                                   options=kinematic_options, initial_guess="interpolation",
                                   goal_configuration=q_goal, via=via)
            h0, X0, U0 = _FromPlan(guess, N, options, dynamics)
        else:
            h0 = T0 / (N - 1)
            X0 = np.hstack([Q, H])
            U0 = A if options.kinematic else np.array([
                dynamics.CalcInverseDynamicsTorque(Q[k], H[k], A[k]) for k in range(N)])
            if not options.kinematic and options.efforts:
                effort = np.array(limits.effort)
                U0 = np.clip(U0, -effort, effort)
    # ---- the program -------------------------------------------------------------------------
    u_scale = _InputScale(robot, options, limits, dynamics, q0)
    x0 = np.concatenate([q0, eta0])
    transcription = Transcription(robot, x0, goal, options, scene, limits, u_scale,
                                  via=via_knots)
    transcription.SetInitialGuess(h0, X0, U0)
    attempts = []
    solvers = SOLVER_ORDER[options.solver]
    kept = None
    for solver in solvers:
        result, attempt = transcription.Solve(solver)
        attempts.append(attempt)
        if attempt.success:
            kept = result
            break
    if kept is None:
        raise PlanningError(
            f"PlanTrajectory ({options.dynamics} dynamics, {N} knots, "
            f"{transcription.prog.num_vars()} variables, objective {options.objective!r}) did "
            f"not converge within {options.max_iterations} iterations to a violation of "
            f"{options.feasibility_tolerance:g}: tried " + "; ".join(a.Words() for a in attempts)
            + ". Try more knots, a longer max_duration, looser tolerances on the goal, or "
            "another initial guess")
    h, X, U = transcription.Knots(kept)
    plan = _MakePlan(robot, transcription, h, X, U, goal, options, scene, attempts,
                     time.perf_counter() - start, dynamics, kept)
    plan.robot_spec = robot_spec
    plan.robot_options = dict(robot_options or {})
    plan.via = tuple((float(fraction), via_goal) for fraction, via_goal in via)
    return plan


def ViaKnots(via: Sequence[tuple[float, EndEffectorGoal | BaseGoal]], knots: int,
             model: MobileManipulatorModel) -> list[tuple[int, EndEffectorGoal | BaseGoal]]:
    """The knot of each via-pose ``(s, goal)``: round(s (N − 1)) for 0 < s < 1; refused (a
    ValueError naming the entry) when s is outside (0, 1), lands on the first or last knot, or
    two via-poses share a knot, or a goal is not one for ``model``'s task."""
    if isinstance(via, (str, bytes)) or not hasattr(via, "__iter__"):
        raise ValueError(f"via must be a sequence of (fraction, goal) pairs; got {via!r}")
    out, used = [], {}
    for i, entry in enumerate(via):
        if not (isinstance(entry, (tuple, list)) and len(entry) == 2):
            raise ValueError(f"via[{i}] must be a (fraction, goal) pair; got {entry!r}")
        fraction, via_goal = entry
        if not isinstance(via_goal, (EndEffectorGoal, BaseGoal)):
            raise ValueError(f"via[{i}]'s goal must be an EndEffectorGoal or a BaseGoal; got "
                             f"{type(via_goal).__name__}")
        try:
            fraction = float(fraction)
        except (TypeError, ValueError):
            raise ValueError(f"via[{i}]'s fraction must be a number in (0, 1); got "
                             f"{fraction!r}") from None
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"via[{i}]'s fraction must be inside (0, 1) (of the plan's "
                             f"duration); got {fraction!r}")
        k = int(round(fraction * (knots - 1)))
        if not 0 < k < knots - 1:
            raise ValueError(f"via[{i}] at {fraction:g} of the duration falls on knot {k} of "
                             f"{knots}: a via-pose needs an inner knot (more knots, or a "
                             "fraction further from the ends)")
        if k in used:
            raise ValueError(f"via[{i}] and via[{used[k]}] fall on the same knot {k} of "
                             f"{knots}: give more knots or fractions further apart")
        via_goal.CheckFor(model)
        used[k] = i
        out.append((k, via_goal))
    return out


def PlanKinematicTrajectory(robot: Robot, q0: npt.ArrayLike, goal: EndEffectorGoal | BaseGoal,
                            *, options: PlanOptions | None = None, **kwargs: Any) -> Plan:
    """:func:`PlanTrajectory` with ``dynamics="kinematic"`` (the other options as given)."""
    options = PlanOptions() if options is None else options
    from dataclasses import replace

    return PlanTrajectory(robot, q0, goal, options=replace(options, dynamics="kinematic"),
                          **kwargs)


def _KinematicOf(options, duration):
    """The kinematic variant's options for the reduced plan's guess: the same knots, limits,
    distances and goal, over the guess's duration (the reduced plan's own if fixed), the least
    acceleration ∫ Σ η̇_j² dt (a kinematic minimum time is not defined without acceleration
    limits, and a smooth guess is what the reduced program starts best from)."""
    from dataclasses import replace

    duration = options.duration if options.duration is not None else duration
    return replace(options, dynamics="kinematic", friction=None, objective="effort",
                   duration=duration, min_duration=min(options.min_duration, duration),
                   max_duration=max(options.max_duration, duration), solver=options.solver)


def _InputScale(robot, options, limits, dynamics, q0):
    m = robot.model.num_actuators()
    if options.kinematic:
        if options.acceleration_limits is None:
            return np.ones(m)
        return np.broadcast_to(np.asarray(options.acceleration_limits, dtype=float), (m,)).copy()
    effort = np.array(limits.effort, dtype=float)
    M = np.asarray(dynamics.CalcMassMatrixReduced(q0), dtype=float)
    return np.where(np.isfinite(effort), effort, np.maximum(np.diag(M), 1e-3))


def _FromPlan(plan, N, options, dynamics):
    """(h, X, U) of ``plan`` resampled at N knots: its state spline, and τ (its own where it
    has forces and this plan wants them, eq. 9 from its state otherwise) or η̇."""
    T = plan.duration
    times = np.linspace(0.0, T, N)
    spline = plan.StateTrajectory()
    X = np.array([spline.value(t)[:, 0] for t in times])
    Xd = np.array([spline.EvalDerivative(t, 1)[:, 0] for t in times])
    n = plan.robot.model.num_positions()
    if options.kinematic:
        U = Xd[:, n:]
    elif plan.tau_source == "decision" and plan.num_knots == N:
        U = plan.tau.copy()
    else:
        U = np.array([dynamics.CalcInverseDynamicsTorque(X[k, :n], X[k, n:], Xd[k, n:])
                      for k in range(N)])
    return T / (N - 1), X, U


def _MakePlan(robot, transcription, h, X, U, goal, options, scene, attempts, seconds,
              dynamics, result):
    model = robot.model
    n = model.num_positions()
    N = options.knots
    times = h * np.arange(N)
    F = np.array([transcription.f(X[k], U[k] / transcription.u_scale)[0] for k in range(N)])
    if options.kinematic:
        full = robot.MakeDynamics()
        tau = np.array([full.CalcInverseDynamicsTorque(X[k, :n], X[k, n:], U[k])
                        for k in range(N)])
        source = "inverse_dynamics"
    else:
        tau = U.copy()
        source = "decision"
    plan = Plan(robot, times, X[:, :n].copy(), X[:, n:].copy(), F[:, :n].copy(),
                F[:, n:].copy(), tau, source, goal, options, scene, tuple(attempts), {})
    plan.solve_time = seconds
    violations = {"knots": transcription.Violations(result.GetSolution())}
    violations["between"] = _BetweenKnots(plan, transcription)
    plan.violations = violations
    return plan


def _BetweenKnots(plan, transcription):
    """The interpolated plan's excess over each limit at ``check_samples`` points inside each
    interval (against the limits themselves, not the margins the program keeps)."""
    options = plan.options
    n = plan.robot.model.num_positions()
    times, X, U = plan.Sample(options.check_samples)
    out = {}
    limits = transcription.limits
    if transcription.speed_index.size:
        j = transcription.speed_index
        v = np.array(limits.velocity)[j]
        out["speeds"] = float(max(0.0, np.max(np.abs(X[:, n + j]) - v)))
    if transcription.joint_index.size:
        lower, upper = plan.robot.position_limits()
        i = transcription.joint_index
        out["joint_limits"] = float(max(0.0, np.max(lower[i] - X[:, i]),
                                        np.max(X[:, i] - upper[i])))
    if transcription.effort_index.size:
        j = transcription.effort_index
        out["efforts"] = float(max(0.0, np.max(np.abs(U[:, j]) - np.array(limits.effort)[j])))
    if transcription.friction is not None:
        # The pyramid's rows [N] at the interpolated state and τ (kept at the knots only).
        rows = [np.max(transcription.friction.Rows(x, u)[0]) for x, u in zip(X, U)]
        out["friction"] = float(max(0.0, max(rows)))
    if transcription.distances is not None:
        d = np.array([np.min(transcription.distances(x[:n])[0]) for x in X])
        out["distances"] = float(max(0.0, options.minimum_distance - float(np.min(d))))
    return out
