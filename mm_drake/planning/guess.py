"""Initial guesses for the planner: where the robot ends (:func:`GoalConfiguration`) and a path
there that the wheels can drive and that goes around the scene's obstacles
(:func:`InterpolatedGuess`, :func:`BaseRoute`).

1. The goal configuration: :func:`~mm_drake.planning.placement.Reach` (the goal's rows, the
   joint limits, the scene's distances), nearest to q0 with the base's pose weighted less than
   the arm (moving the base is cheap, folding the arm into a new posture is not), tried from q0
   and from base poses that put q0's arm offset on the target from 8 headings.
2. The base's route (:func:`BaseRoute`): straight to the goal's base position if the robot,
   its arm interpolated on the way, keeps ``minimum_distance`` along it (or as much as the
   route's two ends keep, if less; checked by the planner's own distance rows); else through
   one or two way-points beside the obstacles (each obstacle's footprint corners pushed out by
   the robot's horizontal reach, measured by the distance query), the shortest route that
   keeps the distance (or, if none does, the one that comes least close).
3. The path: a differential drive turns toward each leg of the route, drives it straight and
   turns to its final heading (each phase a minimum-jerk profile, at least three of the
   knots' intervals long), while the arm moves on one minimum-jerk profile over the whole
   duration; η from q̇ = S(q) η on the chain's coordinates (exact: the path is one the wheels
   can drive), the coordinates outside the chain (wheel angles) integrated from it. Other
   bases move straight along the route.

Units: SI.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.planning.placement import Reach
from mm_drake.planning.problem import BaseGoal, PlanOptions
from mm_drake.planning.transcription import PlanningError
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.planning.problem import EndEffectorGoal
    from mm_drake.planning.transcription import DistanceRows
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene

__all__ = ["BaseRoute", "GoalConfiguration", "GuessDuration", "InterpolatedGuess"]

#: The base's reference speeds [m/s, rad/s] of a guess where the robot gives no limit.
GUESS_BASE_SPEED = (0.5, 1.0)
#: The weight of the base's pose against the arm's joints in the goal configuration's distance
#: to q0 (see the module docstring).
BASE_WEIGHT = 0.1


def _MinimumJerk(s):
    """(σ, σ') of the minimum-jerk profile σ(s) = 10 s³ − 15 s⁴ + 6 s⁵ on s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


def _WrapAngle(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _IsDifferentialDrive(model):
    from mm_drake.kinematics.bases import DifferentialDriveBase
    from mm_drake.kinematics.wheel_base import DifferentialDriveWheelBase

    return isinstance(model.base, (DifferentialDriveBase, DifferentialDriveWheelBase))


# ---- the goal configuration --------------------------------------------------------------------


def GoalConfiguration(robot: Robot, q0: npt.ArrayLike, goal: EndEffectorGoal | BaseGoal, *,
                      scene: Scene | None = None,
                      options: PlanOptions | None = None) -> np.ndarray:
    """A configuration that meets ``goal`` (see the module docstring, item 1): for a BaseGoal
    q0 with the base's pose replaced.

    Raises:
        PlanningError: no start reached the goal (every attempt listed).
    """
    model = robot.model
    options = options or PlanOptions()
    q0 = FiniteVector("q0", q0, model.num_positions(), model.position_names(),
                      owner="GoalConfiguration")
    from mm_drake.planning.problem import EndEffectorGoal

    if not isinstance(goal, (EndEffectorGoal, BaseGoal)):
        raise ValueError(f"GoalConfiguration: goal must be an EndEffectorGoal or a BaseGoal; "
                         f"got {type(goal).__name__}")
    goal.CheckFor(model)
    ix, iy, iphi = model.base.pose_indices()
    if isinstance(goal, BaseGoal):
        q = q0.copy()
        q[ix], q[iy] = goal.x, goal.y
        if goal.phi is not None:
            q[iphi] = goal.phi
        return q
    seeds = [q0]
    if model.num_task_coordinates() >= 3:
        # q0's end-effector offset from the base, in the base's frame, put on the target.
        X0 = model.CalcEndEffectorPose(q0)
        c, s = math.cos(q0[iphi]), math.sin(q0[iphi])
        offset = np.array(X0.translation())[:2] - [q0[ix], q0[iy]]
        local = np.array([c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1]])
        target_xy = np.array(goal.target[:2])
        for heading in np.linspace(0.0, 2 * math.pi, 8, endpoint=False):
            ch, sh = math.cos(heading), math.sin(heading)
            seed = q0.copy()
            seed[ix], seed[iy] = target_xy - [ch * local[0] - sh * local[1],
                                              sh * local[0] + ch * local[1]]
            seed[iphi] = q0[iphi] + _WrapAngle(heading - q0[iphi])
            seeds.append(seed)
    weights = np.ones(model.num_positions())
    weights[[ix, iy, iphi]] = BASE_WEIGHT
    errors = []
    for seed in seeds:
        try:
            found = Reach(robot, [goal], seed, scene=scene if options.distances else None,
                          minimum_distance=options.minimum_distance,
                          influence_distance=options.influence_distance,
                          joint_limit_margin=options.joint_limit_margin, weights=weights,
                          solver="snopt" if options.solver == "auto" else options.solver,
                          collision=options.collision_geometry)
        except PlanningError as err:
            errors.append(str(err))
            continue
        q = found.Q[0].copy()
        # The heading on q0's branch (the kinematics are periodic in it; the path turns less).
        q[iphi] = q0[iphi] + _WrapAngle(q[iphi] - q0[iphi])
        return q
    raise PlanningError("PlanTrajectory: no configuration meets the goal: " + " | ".join(errors))


# ---- the base's route ----------------------------------------------------------------------------


def _Reach(robot, q, distances):
    """The robot's horizontal reach [m] from its base's axis at q: the largest, over 16
    directions, of R − d − r_probe, d the distance from the robot (moved R = 5 m away along
    the direction) to a thin vertical probe at the origin."""
    from mm_drake.scene import Cylinder, DistanceQuery, Scene

    model = robot.model
    ix, iy, iphi = model.base.pose_indices()
    probe = Scene((Cylinder("probe", radius=0.01, length=6.0, xyz=(0.0, 0.0, 1.0)),),
                  name="probe")
    query = DistanceQuery(robot, probe, influence_distance=100.0,
                          collision=distances.query.collision)
    R = 5.0
    reach = 0.0
    n = model.num_positions()
    for angle in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
        p = np.array(q, dtype=float)
        p[ix], p[iy] = R * math.cos(angle), R * math.sin(angle)
        d = query.Calc(p, np.zeros(n)).distance
        reach = max(reach, R - float(np.min(d)) - 0.01)
    return reach


def _Footprints(scene):
    """Each obstacle's footprint in the floor's plane: the corners (4 × 2) of a box, and of a
    cylinder's, capsule's, sphere's or mesh's square around it."""
    from mm_drake.scene.scene import Box

    out = []
    for obstacle in scene.obstacles:
        X = obstacle.pose()
        centre = np.array(X.translation())[:2]
        if isinstance(obstacle, Box):
            half = np.array(obstacle.size[:2]) / 2.0
            R = X.rotation().matrix()[:2, :2]
        else:
            radius = getattr(obstacle, "radius", 0.5)
            half = np.array([radius, radius])
            R = np.eye(2)
        corners = np.array([[sx * half[0], sy * half[1]] for sx, sy in
                            ((1, 1), (-1, 1), (-1, -1), (1, -1))])
        out.append((centre, centre + corners @ R.T))
    return out


def BaseRoute(robot: Robot, q0: npt.ArrayLike, q_goal: npt.ArrayLike,
              distances: DistanceRows | None, minimum_distance: float, *,
              samples: int = 24) -> list[np.ndarray]:
    """The base positions the guess drives through, from q0's to q_goal's (a list of 2-vectors,
    both ends included): see the module docstring, item 2."""
    model = robot.model
    n = model.num_positions()
    q0 = FiniteVector("q0", q0, n, model.position_names(), owner="BaseRoute")
    q_goal = FiniteVector("q_goal", q_goal, n, model.position_names(), owner="BaseRoute")
    Positive("minimum_distance", minimum_distance, "m", owner="BaseRoute")
    ix, iy, _ = model.base.pose_indices()
    start = np.array([q0[ix], q0[iy]], dtype=float)
    end = np.array([q_goal[ix], q_goal[iy]], dtype=float)
    direct = [start, end]
    if distances is None or not len(distances.query.scene):
        return direct

    def Clearance(route):
        Q = _RoutePostures(robot, q0, q_goal, route, samples)
        return min(float(np.min(distances(q)[0])) for q in Q)

    # A route can keep no more than its ends have (a goal configuration may stand closer to an
    # obstacle than a plan's margin: the plan then moves it).
    ends = _RoutePostures(robot, q0, q_goal, direct, 2)
    needed = min(minimum_distance, *(float(np.min(distances(q)[0])) for q in ends))
    best, best_clearance = direct, Clearance(direct)
    if best_clearance >= needed:
        return direct
    reach = max(_Reach(robot, q0, distances), _Reach(robot, q_goal, distances))
    candidates = []
    for centre, corners in _Footprints(distances.query.scene):
        points = []
        for corner in corners:
            out = corner - centre
            out = out / max(np.linalg.norm(out), 1e-9)
            points.append(corner + out * (reach + minimum_distance) * math.sqrt(2.0))
        candidates += [[start, p, end] for p in points]
        candidates += [[start, p, r, end] for i, p in enumerate(points)
                       for j, r in enumerate(points) if abs(i - j) == 1 or abs(i - j) == 3]
    candidates.sort(key=lambda route: sum(np.linalg.norm(b - a) for a, b in
                                          zip(route[:-1], route[1:])))
    for route in candidates:
        clearance = Clearance(route)
        if clearance >= needed:
            return route
        if clearance > best_clearance:
            best, best_clearance = route, clearance
    return best


def _RoutePostures(robot, q0, q_goal, route, samples):
    path = _ChainPath(robot.model, np.asarray(q0, float), np.asarray(q_goal, float), samples,
                      route)
    chain = robot.model.chain.num_joints()
    q0 = np.asarray(q0, dtype=float)
    return [np.concatenate([path(s)[0], q0[chain:]]) for s in np.linspace(0.0, 1.0, samples)]


# ---- the path ------------------------------------------------------------------------------------


def InterpolatedGuess(robot: Robot, q0: npt.ArrayLike, q_goal: npt.ArrayLike, times: npt.ArrayLike,
                      route: list | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A path from q0 to q_goal that the wheels can drive (through the base positions of
    ``route``, default straight), at ``times`` (N, from 0 to T): (Q (N × n), H (N × m) = η,
    A (N × m) = η̇). See the module docstring (item 3)."""
    model = robot.model
    n, m = model.num_positions(), model.num_actuators()
    owner = "InterpolatedGuess"
    q0 = FiniteVector("q0", q0, n, model.position_names(), owner=owner)
    q_goal = FiniteVector("q_goal", q_goal, n, model.position_names(), owner=owner)
    times = FiniteVector("times", times, owner=owner)
    if times.size < 2 or times[0] != 0.0 or np.any(np.diff(times) <= 0.0):
        raise ValueError(f"{owner}: times must be at least 2 increasing numbers from 0 [s]; got "
                         f"{times.tolist()}")
    if route is not None:
        route = [FiniteVector(f"route[{i}]", p, 2, owner=owner) for i, p in enumerate(route)]
        if len(route) < 2:
            raise ValueError(f"{owner}: route must hold at least its two ends; got "
                             f"{len(route)} point(s)")
    T = float(times[-1])
    chain = model.chain.num_joints()
    path = _ChainPath(model, q0, q_goal, len(times), route)

    def Eta(t):
        q, qd = path(t / T)
        S = np.asarray(model.CalcS(np.concatenate([q, q0[chain:]])), dtype=float)
        return q, np.linalg.lstsq(S[:chain], qd / T, rcond=None)[0]

    Q = np.zeros((len(times), n))
    H = np.zeros((len(times), m))
    A = np.zeros((len(times), m))
    step = 1e-6 * T
    for k, t in enumerate(times):
        Q[k, :chain], H[k] = Eta(t)
        if 0.0 < t < T:
            A[k] = (Eta(t + step)[1] - Eta(t - step)[1]) / (2 * step)
    # The coordinates outside the chain (wheel angles) integrated from q̇ = S(q) η.
    Q[0, chain:] = q0[chain:]
    if chain < n:
        for k in range(1, len(times)):
            S0 = np.asarray(model.CalcS(Q[k - 1]), dtype=float)
            S1 = np.asarray(model.CalcS(np.concatenate([Q[k, :chain], Q[k - 1, chain:]])),
                            dtype=float)
            h = times[k] - times[k - 1]
            Q[k, chain:] = Q[k - 1, chain:] + 0.5 * h * (S0[chain:] @ H[k - 1]
                                                        + S1[chain:] @ H[k])
    return Q, H, A


def _ChainPath(model, q0, q_goal, knots, route=None):
    """s -> (q_chain(s), dq_chain/ds) on s in [0, 1] (see :func:`InterpolatedGuess`)."""
    chain = model.chain.num_joints()
    ix, iy, iphi = model.base.pose_indices()
    others = [i for i in range(chain) if i not in (ix, iy, iphi)]
    if route is None:
        route = [np.array([q0[ix], q0[iy]]), np.array([q_goal[ix], q_goal[iy]])]
    route = [np.asarray(p, dtype=float) for p in route]
    drive = _IsDifferentialDrive(model)
    # The phases: (kind, amount, start (x, y) or angle, cost at the reference speeds).
    v_ref, w_ref = GUESS_BASE_SPEED
    phases = []
    if drive:
        phi = q0[iphi]
        for a, b in zip(route[:-1], route[1:]):
            d = b - a
            length = float(np.linalg.norm(d))
            if length <= 1e-9:
                continue
            heading = math.atan2(d[1], d[0])
            turn = _WrapAngle(heading - phi)
            if abs(turn) > math.pi / 2:  # driving backward turns less
                turn = _WrapAngle(heading + math.pi - phi)
            phases.append(("turn", turn, phi, abs(turn) / w_ref))
            phi += turn
            phases.append(("drive", d, a, length / v_ref))
        turn = _WrapAngle(q_goal[iphi] - phi)
        phases.append(("turn", turn, phi, abs(turn) / w_ref))
    else:
        for a, b in zip(route[:-1], route[1:]):
            phases.append(("move", b - a, a, float(np.linalg.norm(b - a)) / v_ref))
    costs = np.array([p[3] for p in phases])
    total = max(costs.sum(), 1e-12)
    # Each phase's share of the time: in proportion to its cost at the reference speeds, but
    # at least 3 of the knots' intervals for a phase that moves (a turn squeezed into one
    # interval is a jump the collocation cannot start from).
    moving = costs > 1e-9 * total
    floor = min(3.0 / max(knots - 1, 1), 1.0 / max(int(moving.sum()), 1))
    fractions = np.where(moving, np.maximum(costs / total, floor), 0.0)
    fractions = fractions / fractions.sum() if fractions.sum() > 0 else \
        np.full(len(phases), 1.0 / max(len(phases), 1))
    edges = np.concatenate([[0.0], np.cumsum(fractions)])
    edges[-1] = 1.0

    def Path(s):
        q = np.array(q0[:chain], dtype=float)
        qd = np.zeros(chain)
        sig, dsig = _MinimumJerk(s)
        q[others] = q0[others] + sig * (q_goal[others] - q0[others])
        qd[others] = dsig * (q_goal[others] - q0[others])
        q[ix], q[iy] = route[0]
        if not drive:
            q[iphi] = q0[iphi] + sig * (q_goal[iphi] - q0[iphi])
            qd[iphi] = dsig * (q_goal[iphi] - q0[iphi])
        for (kind, amount, _, _), a, b in zip(phases, edges[:-1], edges[1:]):
            if b - a <= 0.0:
                continue
            sg, dsg = _MinimumJerk((s - a) / (b - a))
            rate = dsg / (b - a) if a <= s <= b else 0.0
            if kind == "turn":
                q[iphi] += amount * sg
                qd[iphi] += amount * rate
            else:
                q[ix] += amount[0] * sg
                q[iy] += amount[1] * sg
                qd[ix] += amount[0] * rate
                qd[iy] += amount[1] * rate
        return q, qd

    return Path


def GuessDuration(robot: Robot, H: np.ndarray, times: np.ndarray,
                  limits: ActuatorLimits) -> float:
    """The duration at which a guess's path (given at ``times``, η = H) keeps half of every
    speed limit (the base's reference speeds where the robot has none), at least 1 s."""
    velocity = np.array(limits.velocity, dtype=float)
    ref = np.where(np.isfinite(velocity), 0.5 * velocity, np.inf)
    names = robot.model.actuator_velocity_names()
    if names[0] == "v":
        ref[0] = min(ref[0], GUESS_BASE_SPEED[0])
        if len(ref) > 1:
            ref[1] = min(ref[1], GUESS_BASE_SPEED[1])
    peak = np.max(np.abs(H), axis=0)
    ratio = np.max(np.where(np.isfinite(ref), peak / ref, 0.0))
    return max(1.0, float(times[-1]) * float(ratio))
