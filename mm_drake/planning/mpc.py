"""Replanning: a receding-horizon controller (MPC) as a Drake system, reading the scene's moving
obstacles from an input port at run time.

**What is solved.** At a fixed rate (:attr:`MpcOptions.rate`, a periodic discrete update) the
controller :class:`RecedingHorizonController` plans the next :attr:`MpcOptions.horizon` seconds
from the measured state x₀ = (q₀, η₀): N intervals of dt = horizon / N, the actuator
accelerations a_k = η̇ held on each interval, and

    η_{k+1} = η_k + dt a_k,        q_{k+1} = q_k + dt S(q_k) (η_k + η_{k+1}) / 2

(the kinematic model q̇ = S(q) η: the plan's q̇ is in the constraints' null space at every
knot by construction). The program is a QP in the deviations δa from a nominal input sequence,
linearized along the nominal's rollout from x₀ (one sequential-QP iteration per control step,
a "real-time iteration"): the nominal is the previous step's solution shifted by one period, so
the linearization is taken along the last plan, and successive steps converge on the
nonlinear program's solution while the state moves. Condensed: the states are affine in δa
(q_k = q̄_k + Q_k δa, η_k = η̄_k + E_k δa), so the QP's variables are the N·m accelerations
and one slack per knot whose distances it keeps, solved by DAQP
(``mm_drake.control.qp_solvers``, the whole-body QP's solver, dense and warm-started from its
last working set).

Cost: the end-effector goal's error at every knot (the controller's own error,
e = (p_goal − p_WE, Log(R_goal R_WEᵀ)) for ``"pose_so3"``, the planner's ``GoalRows`` for
other goals), ``terminal_weight`` times heavier at the last knot, plus small weights on the
accelerations and speeds (each divided by its limit) and, given a ``posture``, on the
redundant coordinates' distance from it (all but the base's x, y). Constraints, the same as
the planner's and the QP controller's, from the same data:

- *efforts*: τ_k = (Sᵀ E)⁻¹ (M(q_k) a_k + m(q_k, η_k)) (eq. 9, the robot's generated
  ``InverseDynamicsTorqueFunction``: affine in a_k) within the effort limits
  (``robot.ActuatorLimits()`` or ``MpcOptions.limits``) at knots 0 … N − 1; exact at knot 0,
  beyond it with (Sᵀ E)⁻¹ M at the measured state and the bias (Sᵀ E)⁻¹ m at the nominal knot;
- *speeds*: |η_k| within the speed limits (less ``speed_margin``) and *joint limits*: q_k
  inside ``robot.position_limits()`` (``joint_limit_margin`` inside), knots 1 … N; where
  braking at the acceleration limits cannot bring a speed or a joint inside its limit by knot
  k, the bound there is what that braking reaches (the rows can always hold: the most the
  actuator can do);
- *accelerations*: |a_k| <= ``acceleration_limits`` (also the linearization's trust region);
- *distances*: d(q_k) + Jd δq_k + s_k >= d_min at every ``distance_stride``-th knot and the
  last, for the ``max_distance_pairs`` closest pairs there, d and Jd from
  ``mm_drake.scene.DistanceQuery`` (its own plant and SceneGraph; a query per knot is the
  step's largest cost, hence the stride);
  the slack s_k >= 0 (penalty ρ (s + ½ s²), exact as the QP controller's) keeps the QP feasible
  when an obstacle appears too close to avoid; a step whose slack is used is reported
  ``"relaxed"``.

**What goes to the plant.** The first interval's acceleration a₀, as the torque
τ₀ = (Sᵀ E)⁻¹ (M(q₀) a₀ + m(q₀, η₀)) at the *measured* state, held until the next update (a
zero-order hold, as the sampled controllers hold theirs). Knot 0 is the measured state, so its
effort rows are exact, not linearized: the torque sent always keeps the effort limits (to the
solver's round-off). This was chosen over handing the plan to the torque-level QP controller
(``mm_drake.systems.sampled.QpTaskSpaceController``) as a reference because that controller
tracks the end effector only (the base's motion is its null space's choice, so the planned
way around an obstacle would not be followed) and its distance rows see a fixed scene, not the
moving obstacles the MPC reads; the MPC here keeps the effort limits itself. If DAQP fails, the
step falls back to the shifted previous plan's a₀ scaled into the effort limits
(``mm_drake.control.limits.ScaleToEffortLimits``), reported ``"fallback"``.

**Moving obstacles, the Drake way.** The static part of the scene is a ``Scene``; each moving
obstacle is an obstacle shape posed in its own frame O (its ``xyz``, ``rpy``: e.g. a cylinder
standing on the floor, ``xyz = (0, 0, h/2)``) whose planar pose X_WO = (x, y, yaw) arrives on the
controller's ``obstacles`` input port, with its rate and whether it is present (a suddenly
appearing obstacle is absent, then present): 7 numbers per obstacle
(:data:`OBSTACLE_STATE_SIZE`). :class:`MovingObstacleSource` is a source system that writes that
port from known trajectories (Drake ``Trajectory`` objects of (x, y, yaw)) and appearance
times; a perception system could write the same port. The MPC predicts each present obstacle
at constant velocity over the horizon. Its distance to the robot is the distance of the robot
*moved by X_OW* to the obstacle at the origin (a planar rigid motion of the whole world changes
no distance, and the robot's base pose (x, y, φ) is its planar pose in W): one DistanceQuery per
moving obstacle, built once, the base's coordinates transformed per knot and the rows Jd
rotated back, so no geometry is rebuilt while the obstacle moves.

Each update writes a record (``RecordLayout``/``ReadRecords`` of
``mm_drake.systems.sampled``): the time, the measured state, τ, a₀, the status, DAQP's
iterations, the step's wall time (the whole step: rollout, linearization, distances and the
QP) and the QP's alone, the clearance the MPC sees at the measured state, the largest slack and
the goal's errors. :func:`SummarizeMpc` gives the achieved rate against the target and the
solve times (median, max).

Units: SI (m, rad, s, N, N m; the rate in Hz).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from mm_drake.control.limits import ScaleToEffortLimits
from mm_drake.control.qp import CheckDistances
from mm_drake.control.qp_solvers import QP_SOLVERS, MakeQpSolver
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.kinematics.so3 import LeftJacobianInverseSO3, LogSO3
from mm_drake.planning.problem import BaseGoal, EndEffectorGoal
from mm_drake.planning.transcription import GoalRows
from mm_drake.systems.sampled import ReadRecords, RecordLayout
from mm_drake.systems.workspace import DeclareScratch
from mm_drake.validation import (
    Boolean,
    CheckedKeywords,
    FiniteVector,
    NonNegative,
    Positive,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy.typing as npt
    from pydrake.systems.framework import Diagram, InputPort
    from pydrake.systems.primitives import VectorLogSink
    from pydrake.trajectories import Trajectory

    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene
    from mm_drake.scene.scene import Obstacle
    from mm_drake.systems.plant import MobileManipulatorPlant

__all__ = ["MPC_STATUS_CODES", "MovingObstacle", "MovingObstacleSource", "MpcClosedLoop",
           "MpcOptions", "MpcRun", "MpcStep", "MpcSummary", "OBSTACLE_STATE_SIZE", "ObstacleAt",
           "BuildMpcClosedLoop", "RecedingHorizonController", "RecedingHorizonQp",
           "SimulateMpc", "SummarizeMpc"]

#: A step's status, as the number the record carries.
MPC_STATUS_CODES = {"solved": 0, "relaxed": 1, "fallback": 2}
#: The numbers per moving obstacle on the ``obstacles`` port: x, y, yaw of its frame O in W
#: [m, m, rad], their rates [m/s, m/s, rad/s], and present (1) or absent (0).
OBSTACLE_STATE_SIZE = 7
#: A slack above this [m] marks a step relaxed.
RELAXED_SLACK = 1e-6
#: The room [m, rad, m/s, rad/s] a bound that braking meets keeps.
_EPS = 1e-9


@CheckedKeywords
@dataclass(frozen=True)
class MpcOptions:
    """How :class:`RecedingHorizonController` plans (see the module docstring).

    Attributes:
        rate: solves per second [Hz] (the periodic update's frequency; > 0).
        horizon: the planned time [s] (>= one control period, 1 / rate).
        intervals: N >= 1 intervals of dt = horizon / N.
        position_weight: the cost per m² of the goal's length rows, per knot.
        rotation_weight: the cost per rad² of its angle rows, per knot.
        terminal_weight: the last knot's goal cost, as a multiple of the others'.
        acceleration_weight: the cost of Σ (a_j / a_ref,j)² per knot (a_ref: the acceleration
            limits).
        speed_weight: the cost of Σ (η_j / v_ref,j)² per knot (v_ref: the finite speed limits,
            else 1).
        posture_weight: the cost per m² or rad² of every coordinate but the base's x and y
            away from the controller's ``posture`` (when it is given), per knot: keeps the
            redundant coordinates (the heading, the arm) near a chosen posture.
        acceleration_limits: |a_j| <= this (one number or one per actuator) [m/s², rad/s²].
        efforts, speeds, joint_limits, distances: keep those constraints.
        limits: the actuator limits (default: ``robot.ActuatorLimits()``).
        joint_limit_margin: [m or rad] inside each joint limit.
        speed_margin: the fraction of each speed limit kept free (in [0, 1)).
        minimum_distance: d_min [m] from every obstacle at the knots.
        influence_distance: pairs farther than this [m] are not constrained.
        max_distance_pairs: the closest pairs constrained per knot (>= 1).
        distance_stride: the distances are constrained at every this-th knot and the last
            (1: every knot; each knot's distances cost a DistanceQuery call).
        distance_penalty: ρ of the distance slacks [1/m and 1/m²].
        collision_geometry: the robot's shapes (``RobotCollisionGeometry``'s substitute):
            ``"convex_hull"`` (the QP controller's) or ``"spheres"``.
        solver: a QP solver of ``mm_drake.control.qp_solvers`` (``"daqp"``, ``"osqp"``,
            ``"clarabel"``).
    """

    rate: float = 100.0
    horizon: float = 1.0
    intervals: int = 10
    position_weight: float = 100.0
    rotation_weight: float = 1000.0
    terminal_weight: float = 10.0
    acceleration_weight: float = 0.1
    speed_weight: float = 1.0
    posture_weight: float = 0.01
    acceleration_limits: float | tuple = 1.0
    efforts: bool = True
    speeds: bool = True
    joint_limits: bool = True
    distances: bool = True
    limits: ActuatorLimits | None = None
    joint_limit_margin: float = 1e-3
    speed_margin: float = 1e-3
    minimum_distance: float = 0.05
    influence_distance: float = 0.3
    max_distance_pairs: int = 6
    distance_stride: int = 2
    distance_penalty: float = 1e4
    collision_geometry: str = "convex_hull"
    solver: str = "daqp"

    def __post_init__(self):
        owner = "MpcOptions"
        rate = Positive("rate", self.rate, "Hz", owner=owner)
        horizon = Positive("horizon", self.horizon, "s", owner=owner)
        if horizon < 1.0 / rate:
            raise ValueError(f"{owner}: horizon ({self.horizon!r} s) is shorter than one "
                             f"control step (1 / rate = {1.0 / rate:.6g} s); give a horizon "
                             ">= 1 / rate")
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "horizon", horizon)
        for name in ("intervals", "max_distance_pairs", "distance_stride"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{owner}: {name} must be an integer >= 1; got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("position_weight", "rotation_weight", "terminal_weight",
                     "acceleration_weight", "speed_weight", "posture_weight"):
            object.__setattr__(self, name, NonNegative(name, getattr(self, name), owner=owner))
        a = np.atleast_1d(np.asarray(self.acceleration_limits, dtype=float)) \
            if not isinstance(self.acceleration_limits, (str, bytes)) else np.array([np.nan])
        if a.ndim != 1 or not np.all(np.isfinite(a)) or not np.all(a > 0.0):
            raise ValueError(f"{owner}: acceleration_limits must be a finite number > 0 or one "
                             f"per actuator; got {self.acceleration_limits!r}")
        object.__setattr__(self, "acceleration_limits",
                           float(a[0]) if np.ndim(self.acceleration_limits) == 0
                           else tuple(a.tolist()))
        for name in ("efforts", "speeds", "joint_limits", "distances"):
            object.__setattr__(self, name, Boolean(name, getattr(self, name), owner=owner))
        if self.limits is not None and not isinstance(self.limits, ActuatorLimits):
            raise ValueError(f"{owner}: limits must be None or an ActuatorLimits; got "
                             f"{self.limits!r}")
        NonNegative("joint_limit_margin", self.joint_limit_margin, "m or rad", owner=owner)
        if not 0.0 <= NonNegative("speed_margin", self.speed_margin, owner=owner) < 1.0:
            raise ValueError(f"{owner}: speed_margin must be in [0, 1); got "
                             f"{self.speed_margin!r}")
        CheckDistances(self.minimum_distance, self.influence_distance, owner)
        Positive("distance_penalty", self.distance_penalty, owner=owner)
        if self.collision_geometry not in ("convex_hull", "spheres"):
            raise ValueError(f"{owner}: collision_geometry must be 'convex_hull' or 'spheres'; "
                             f"got {self.collision_geometry!r}")
        if self.solver not in QP_SOLVERS:
            raise ValueError(f"{owner}: solver must be one of {list(QP_SOLVERS)}; got "
                             f"{self.solver!r}")

    @property
    def period(self) -> float:
        """The control period 1 / rate [s]."""
        return 1.0 / self.rate

    @property
    def dt(self) -> float:
        """The planning interval horizon / intervals [s]."""
        return self.horizon / self.intervals


# ---- moving obstacles ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MovingObstacle:
    """An obstacle that moves in the floor's plane: ``obstacle`` (a ``mm_drake.scene`` shape
    posed in its own frame O) and, for :class:`MovingObstacleSource`, the planar pose of O in W
    over time, ``trajectory`` (a Drake ``Trajectory`` of 3 rows: x, y, yaw [m, m, rad]; held
    outside its time span), present from ``appears`` to ``vanishes`` [s]."""

    obstacle: Obstacle
    trajectory: Trajectory | None = None
    appears: float = -math.inf
    vanishes: float = math.inf

    def __post_init__(self):
        from mm_drake.scene.scene import OBSTACLE_KINDS

        if not isinstance(self.obstacle, tuple(OBSTACLE_KINDS.values())):
            raise ValueError(f"MovingObstacle: obstacle must be a Box, Cylinder, Capsule, "
                             f"Sphere or MeshObstacle; got {self.obstacle!r}")
        if self.trajectory is not None and self.trajectory.rows() != 3:
            raise ValueError(f"MovingObstacle {self.obstacle.name!r}: trajectory must have 3 "
                             f"rows (x, y, yaw); got {self.trajectory.rows()}")
        for name in ("appears", "vanishes"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating)) or math.isnan(value):
                raise ValueError(f"MovingObstacle {self.obstacle.name!r}: {name} must be a "
                                 f"time [s] (or ±inf); got {value!r}")
        if not self.appears < self.vanishes:
            raise ValueError(f"MovingObstacle {self.obstacle.name!r}: appears "
                             f"({self.appears!r} s) must be before vanishes ({self.vanishes!r} s)")

    def State(self, t: float) -> np.ndarray:
        """The 7 numbers of the ``obstacles`` port at time t (see
        :data:`OBSTACLE_STATE_SIZE`)."""
        if self.trajectory is None:
            raise ValueError(f"MovingObstacle {self.obstacle.name!r} has no trajectory")
        traj = self.trajectory
        inside = traj.start_time() <= t <= traj.end_time()
        pose = traj.value(t)[:, 0]
        rate = traj.EvalDerivative(t, 1)[:, 0] if inside else np.zeros(3)
        present = 1.0 if self.appears <= t < self.vanishes else 0.0
        return np.concatenate([pose, rate, [present]])

    def PoseInWorld(self, t: float) -> Obstacle | None:
        """The obstacle at time t as a shape posed in W (X_WO X_O,shape), or None when absent:
        e.g. for a DistanceQuery of the world as it is at t."""
        state = self.State(t)
        if state[6] < 0.5:
            return None
        return ObstacleAt(self.obstacle, state[:3])


def ObstacleAt(obstacle: Obstacle, pose: npt.ArrayLike) -> Obstacle:
    """``obstacle`` (posed in its frame O) moved to W by the planar pose (x, y, yaw) of O."""
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    x, y, yaw = (float(v) for v in FiniteVector("pose", pose, 3, ["x", "y", "yaw"],
                                                owner="ObstacleAt"))
    X_WO = RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, 0.0])
    X = X_WO.multiply(obstacle.pose())
    changes = {"xyz": tuple(X.translation())}
    if hasattr(obstacle, "rpy"):
        changes["rpy"] = tuple(RollPitchYaw(X.rotation()).vector())
    return replace(obstacle, **changes)


class MovingObstacleSource(LeafSystem):
    """The moving obstacles' states from known trajectories (see :class:`MovingObstacle`).

    .. pydrake_system::

        name: MovingObstacleSource
        output_ports:
        - obstacles
    """

    def __init__(self, moving_obstacles: Sequence[MovingObstacle]) -> None:
        LeafSystem.__init__(self)
        moving = tuple(moving_obstacles)
        for item in moving:
            if not isinstance(item, MovingObstacle) or item.trajectory is None:
                raise ValueError(f"MovingObstacleSource: each entry must be a MovingObstacle "
                                 f"with a trajectory; got {item!r}")
        self._moving = moving
        self.DeclareVectorOutputPort("obstacles", OBSTACLE_STATE_SIZE * len(moving), self._Calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def moving_obstacles(self) -> tuple:
        return self._moving

    def _Calc(self, context, output):
        t = context.get_time()
        output.SetFromVector(np.concatenate([m.State(t) for m in self._moving])
                             if self._moving else np.zeros(0))


# ---- the horizon's QP ---------------------------------------------------------------------------


@dataclass
class MpcStep:
    """One step's result: τ (m) to hold, a (N × m) the planned accelerations (the next step's
    nominal), the knots' states (q: (N + 1) × n, η: (N + 1) × m) of the linearized plan, the
    status (``"solved"``, ``"relaxed"``, ``"fallback"``), DAQP's iterations, the QP's and the
    whole step's wall time [s], the step's CPU time (this thread's: what the step costs without
    the other processes sharing the machine) [s], the clearance at knot 0 [m] (inf: nothing
    within the influence distance), the largest slack [m], the goal's errors at knot 0
    (position [m], rotation [rad])."""

    tau: np.ndarray
    a: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    status: str
    iterations: int
    qp_time: float
    step_time: float
    cpu_time: float
    clearance: float
    slack: float
    position_error: float
    rotation_error: float


class _MpcWorkspace:
    """Per-context scratch: the distance queries (their own plant contexts), the solver (its
    warm start) and the dynamics' workspace. A copy is a fresh one."""

    def __init__(self, factory):
        self.factory = factory
        self.queries = None
        self.solver = None
        self.dynamics = None

    def __copy__(self):
        return self.factory()

    def __deepcopy__(self, memo):
        return self.factory()


class RecedingHorizonQp:
    """The MPC's problem for one robot, goal and scene (see the module docstring): built once;
    :meth:`Solve` is one control step.

    Args:
        robot: the robot.
        goal: an ``EndEffectorGoal`` (its tolerances are not used: the cost drives the error to
            zero) or a ``BaseGoal``.
        options: :class:`MpcOptions`.
        scene: the static obstacles (a ``Scene``; None: none).
        moving_obstacles: the shapes whose planar poses come on the ``obstacles`` port
            (``MovingObstacle`` objects or obstacle shapes posed in their own frame).
        posture: q the redundant coordinates are kept near (``MpcOptions.posture_weight``;
            None: no such cost).
    """

    def __init__(self, robot: Robot, goal: EndEffectorGoal | BaseGoal, *,
                 options: MpcOptions | None = None, scene: Scene | None = None,
                 moving_obstacles: Sequence[MovingObstacle | Obstacle] = (),
                 posture: npt.ArrayLike | None = None) -> None:
        from mm_drake.robots.robot import Robot
        from mm_drake.scene import Scene
        from mm_drake.scene.scene import OBSTACLE_KINDS

        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
        options = MpcOptions() if options is None else options
        if not isinstance(options, MpcOptions):
            raise ValueError(f"options must be an MpcOptions; got {type(options).__name__}")
        if not isinstance(goal, (EndEffectorGoal, BaseGoal)):
            raise ValueError(f"goal must be an EndEffectorGoal or a BaseGoal; got "
                             f"{type(goal).__name__}")
        model = robot.model
        goal.CheckFor(model)
        if scene is not None and not isinstance(scene, Scene):
            raise ValueError(f"scene must be an mm_drake.scene.Scene or None; got "
                             f"{type(scene).__name__}")
        shapes = []
        for item in moving_obstacles:
            shape = item.obstacle if isinstance(item, MovingObstacle) else item
            if not isinstance(shape, tuple(OBSTACLE_KINDS.values())):
                raise ValueError(f"moving_obstacles: each entry must be a MovingObstacle or an "
                                 f"obstacle shape; got {item!r}")
            shapes.append(shape)
        names = [s.name for s in shapes] + ([] if scene is None else list(scene.names))
        if len(set(names)) != len(names):
            raise ValueError(f"moving_obstacles and scene: obstacle names must be unique; got "
                             f"{names}")
        if robot.gravity_compensated_joints and options.efforts:
            raise ValueError(f"RecedingHorizonQp: {robot.name!r} declares counterbalanced joints "
                             f"{list(robot.gravity_compensated_joints)}, whose effort limit "
                             "bounds the motor's share; plan with efforts=False")
        self.robot, self.model, self.goal, self.options = robot, model, goal, options
        self.posture = None if posture is None else FiniteVector(
            "posture", posture, model.num_positions(), model.position_names(),
            owner="RecedingHorizonQp")
        self.scene, self.moving = scene, tuple(shapes)
        n, m, N = model.num_positions(), model.num_actuators(), options.intervals
        self.n, self.m, self.N = n, m, N
        self.dt = options.dt
        self.dynamics = robot.MakeDynamics()
        self._tau_fn = self.dynamics.InverseDynamicsTorqueFunction()
        self._config_fn = model.ConfigurationKinematicsFunction()
        limits = options.limits if options.limits is not None else robot.ActuatorLimits()
        if tuple(limits.names) != tuple(model.actuator_velocity_names()):
            raise ValueError(f"MpcOptions.limits are for the actuators {list(limits.names)}; "
                             f"the robot's are {list(model.actuator_velocity_names())}")
        self.limits = limits
        effort = np.array(limits.effort, dtype=float)
        velocity = np.array(limits.velocity, dtype=float)
        self._effort = effort
        self._effort_index = (np.flatnonzero(np.isfinite(effort)) if options.efforts
                              else np.zeros(0, int))
        self._speed_index = (np.flatnonzero(np.isfinite(velocity)) if options.speeds
                             else np.zeros(0, int))
        self._speed_bound = velocity * (1.0 - options.speed_margin)
        lower, upper = robot.position_limits()
        index = [i for i in range(n) if np.isfinite(lower[i]) and np.isfinite(upper[i])
                 and upper[i] - lower[i] < 1e3] if options.joint_limits else []
        self._joint_index = np.array(index, dtype=int)
        margin = options.joint_limit_margin
        self._q_lower = lower + margin
        self._q_upper = upper - margin
        self._a_limit = np.broadcast_to(np.asarray(options.acceleration_limits, dtype=float),
                                        (m,)).copy()
        self._v_ref = np.where(np.isfinite(velocity), velocity, 1.0)
        self._base = model.base.pose_indices()
        self._s_coordinates = self._SDependence()
        # The actuator whose speed each limited joint's coordinate is (q̇_i = η_j), for the
        # bounds that braking as hard as allowed can always meet (see Solve).
        S = np.array(self._config_fn(np.zeros(n).tolist(), [0.0] * m)[0]).reshape(n, m)
        self._joint_actuator = np.array([
            int(np.flatnonzero(S[i])[0]) if np.count_nonzero(S[i]) == 1 and S[i].max() == 1.0
            else -1 for i in self._joint_index], dtype=int)
        # ---- the goal's rows --------------------------------------------------------------------
        self._fast_goal = (isinstance(goal, EndEffectorGoal) and model.task.name == "pose_so3")
        if isinstance(goal, EndEffectorGoal):
            exact = replace(goal, position_tolerance=0.0, rotation_tolerance=0.0)
            if model.task.name == "pose_so3":
                units = ["m"] * 3 + ["rad"] * 3
                target = np.array(goal.target)
                from mm_drake.kinematics.so3 import ExpSO3

                self._p_goal = target[:3]
                self._R_goal = np.array(ExpSO3(list(target[3:6]), FLOAT)).reshape(3, 3)
            else:
                from mm_drake.kinematics.units import TaskCoordinateUnits

                units = list(TaskCoordinateUnits(model))
        else:
            exact = replace(goal, position_tolerance=0.0, heading_tolerance=0.0)
            units = ["m", "m"] + (["rad"] if goal.phi is not None else [])
        self._goal_rows = GoalRows(model, exact)
        self._jacobian_from_b = self._fast_goal and self._CheckJacobianFromB()
        self._goal_units = tuple(units)
        self._goal_weight = np.sqrt(np.array([options.position_weight if u == "m"
                                              else options.rotation_weight for u in units]))
        self._length_rows = np.array([u == "m" for u in units])
        # ---- the QP's shape ---------------------------------------------------------------------
        self._P = options.max_distance_pairs if options.distances and (
            (scene is not None and len(scene)) or shapes) else 0
        stride = options.distance_stride
        self.distance_knots = (tuple(sorted(set(range(stride, N + 1, stride)) | {N}))
                               if self._P else ())
        Z = N * m
        self.num_variables = Z + len(self.distance_knots)
        nv, ne, nj = len(self._speed_index), len(self._effort_index), len(self._joint_index)
        self.num_rows = N * (nv + ne + nj) + len(self.distance_knots) * self._P
        self._collision = None

    # ---- set-up --------------------------------------------------------------------------------
    def _SDependence(self):
        """The coordinates S(q) depends on (probed at random configurations)."""
        rng = np.random.default_rng(0)
        n = self.n
        fn = self._config_fn
        zero = [0.0] * self.m
        found = set()
        for _ in range(3):
            q = rng.uniform(-1.0, 1.0, n)
            S0 = np.array(fn(q.tolist(), zero)[0])
            for i in range(n):
                dq = q.copy()
                dq[i] += 0.37
                if np.any(np.array(fn(dq.tolist(), zero)[0]) != S0):
                    found.add(i)
        return np.array(sorted(found), dtype=int)

    def _CheckJacobianFromB(self):
        """Whether :meth:`_FrameAndJacobian` gives ``CalcJacobian``'s J at random q (every
        coordinate a base's, an actuator's own or outside the chain's motion)."""
        model, n, m = self.model, self.n, self.m
        self._task_fn = model.TaskKinematicsFunction()
        self._zero_eta = [0.0] * m
        rng = np.random.default_rng(2)
        S = np.array(self._config_fn(rng.uniform(-1, 1, n).tolist(), self._zero_eta)[0]
                     ).reshape(n, m)
        own = [(i, int(np.flatnonzero(S[i])[0])) for i in range(n)
               if i not in self._base and np.count_nonzero(S[i]) == 1
               and np.count_nonzero(S[:, np.flatnonzero(S[i])[0]]) == 1]
        self._own_coordinates = np.array([i for i, _ in own], dtype=int)
        self._own_actuators = np.array([j for _, j in own], dtype=int)
        lower, upper = self.robot.position_limits()
        bounded = np.isfinite(lower) & np.isfinite(upper)
        for _ in range(2):
            q = rng.uniform(-1.0, 1.0, n)
            q[bounded] = lower[bounded] + (upper[bounded] - lower[bounded]) * rng.uniform(
                0.2, 0.8, int(bounded.sum()))
            J = np.asarray(model.CalcJacobian(q), dtype=float)
            _, _, Jv, Jw = self._FrameAndJacobian(q)
            if np.max(np.abs(Jv - J[3:6])) > 1e-9 or np.max(np.abs(Jw - J[0:3])) > 1e-9:
                return False
        return True

    def CreateWorkspace(self) -> _MpcWorkspace:
        """Fresh scratch for one evaluation context (queries, solver, dynamics workspace)."""
        ws = _MpcWorkspace(self.CreateWorkspace)
        ws.dynamics = self.dynamics.CreateWorkspace()
        ws.queries = self._MakeQueries()
        ws.solver = self.MakeSolver()
        return ws

    def MakeSolver(self) -> object:
        """A new QP solver of the problem's shape (``mm_drake.control.qp_solvers``), with no
        warm start."""
        return MakeQpSolver(self.options.solver, self.num_variables, self.num_rows,
                            np.zeros(self.num_rows, dtype=bool))

    def _MakeQueries(self) -> list:
        """[(None or the moving obstacle's index, DistanceQuery)]: the static scene's and one per
        moving obstacle (posed at O = W)."""
        if not self._P:
            return []
        from mm_drake.scene import DistanceQuery, RobotCollisionGeometry, Scene

        if self._collision is None:
            self._collision = RobotCollisionGeometry(self.robot, self.options.collision_geometry)
        far = self.options.influence_distance
        out = []
        if self.scene is not None and len(self.scene):
            out.append((None, DistanceQuery(self.robot, self.scene, collision=self._collision,
                                            influence_distance=far, closest_per_link=True)))
        for i, shape in enumerate(self.moving):
            out.append((i, DistanceQuery(self.robot, Scene((shape,), name=shape.name),
                                         collision=self._collision, influence_distance=far,
                                         closest_per_link=True)))
        return out

    # ---- pieces (public for the tests and the benchmark) ----------------------------------------
    def Rollout(self, q0: np.ndarray, eta0: np.ndarray, a: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The nominal plan from (q0, η0) under the accelerations a (N × m), and its
        linearization: (Q̄ (N+1) × n, H̄ (N+1) × m, Qz (N+1) × n × Nm, Hz (N+1) × m × Nm) with
        q_k ≈ Q̄_k + Qz_k δa, η_k = H̄_k + Hz_k δa (δa stacked by knot)."""
        n, m, N, dt = self.n, self.m, self.N, self.dt
        fn = self._config_fn
        Z = N * m
        Q = np.zeros((N + 1, n))
        H = np.zeros((N + 1, m))
        Qz = np.zeros((N + 1, n, Z))
        Hz = np.zeros((N + 1, m, Z))
        Q[0], H[0] = q0, eta0
        step = 1e-6
        for k in range(N):
            H[k + 1] = H[k] + dt * a[k]
            mid = 0.5 * (H[k] + H[k + 1])
            S = np.array(fn(Q[k].tolist(), mid.tolist())[0]).reshape(n, m)
            Q[k + 1] = Q[k] + dt * (S @ mid)
            # ∂(S(q) mid)/∂q on the coordinates S depends on, by central differences.
            G = np.eye(n)
            for i in self._s_coordinates:
                qp, qm = Q[k].copy(), Q[k].copy()
                qp[i] += step
                qm[i] -= step
                Sp = np.array(fn(qp.tolist(), mid.tolist())[0]).reshape(n, m)
                Sm = np.array(fn(qm.tolist(), mid.tolist())[0]).reshape(n, m)
                G[:, i] += dt * ((Sp - Sm) @ mid) / (2.0 * step)
            Hz[k + 1] = Hz[k]
            Hz[k + 1][:, k * m:(k + 1) * m] += dt * np.eye(m)
            mid_z = 0.5 * (Hz[k] + Hz[k + 1])
            Qz[k + 1] = G @ Qz[k] + dt * (S @ mid_z)
        return Q, H, Qz, Hz

    def GoalErrors(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The goal's error e (K × rows) at K configurations and ∂e/∂q (K × rows × n): for
        ``"pose_so3"`` from the model's batch kinematics (e = (p_goal − p_WE, Log(R_goal
        R_WEᵀ)), ∂e_p/∂q = −J_v, ∂e_R/∂q = −J_l(−e_R)⁻¹ J_ω), else the planner's GoalRows."""
        Q = np.atleast_2d(Q)
        if not self._fast_goal:
            out = [self._goal_rows(q) for q in Q]
            return np.array([e for e, _ in out]), np.array([J for _, J in out])
        K = len(Q)
        E = np.zeros((K, 6))
        D = np.zeros((K, 6, self.n))
        if self._jacobian_from_b:
            frames = [self._FrameAndJacobian(q) for q in Q]
        else:
            kin = self.model.CalcBatchKinematics(Q)
            frames = [(X[:3, 3], X[:3, :3], J[3:6], J[0:3]) for X, J in zip(kin["X_WE"],
                                                                               kin["J"])]
        for k, (p, R, Jv, Jw) in enumerate(frames):
            E[k, :3] = self._p_goal - p
            e_R = np.array(LogSO3(list((self._R_goal @ R.T).reshape(9)), FLOAT))
            E[k, 3:] = e_R
            D[k, :3] = -Jv
            D[k, 3:] = -np.array(LeftJacobianInverseSO3(list(-e_R), FLOAT)) @ Jw
        return E, D

    def _FrameAndJacobian(self, q):
        """(p_WE, R_WE, J_v, J_ω) at q from the generated task kinematics (r = (p, Log R),
        B = [J_v; J_ω] S): the columns of J w.r.t. q are B's for a coordinate that is an
        actuator's own speed, the planar base's in closed form (x, y: a translation; φ: a turn
        about the vertical through (x, y)), zero for coordinates outside the chain (wheel
        angles). Checked against ``CalcJacobian`` when the problem is built."""
        from mm_drake.kinematics.so3 import ExpSO3

        r, B, _ = self._task_fn(q.tolist(), self._zero_eta)
        B = np.array(B).reshape(6, self.m)
        p = np.array(r[:3])
        R = np.array(ExpSO3(list(r[3:6]), FLOAT)).reshape(3, 3)
        J = np.zeros((6, self.n))
        ix, iy, iphi = self._base
        J[0, ix] = J[1, iy] = 1.0
        J[0, iphi], J[1, iphi], J[5, iphi] = -(p[1] - q[iy]), p[0] - q[ix], 1.0
        J[:, self._own_coordinates] = B[:, self._own_actuators]
        return p, R, J[:3], J[3:]

    def TorqueRows(self, ws: _MpcWorkspace, q: np.ndarray, eta: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """(T, t0) with τ = T a + t0 at (q, η): eq. 9 (affine in a), from the robot's generated
        inverse dynamics."""
        fn, m = self._tau_fn, self.m
        ql, el = q.tolist(), eta.tolist()
        t0 = np.array(fn(ws.dynamics, ql, el, [0.0] * m))
        T = np.empty((m, m))
        for j in range(m):
            unit = [0.0] * m
            unit[j] = 1.0
            T[:, j] = np.array(fn(ws.dynamics, ql, el, unit)) - t0
        return T, t0

    def BiasTorque(self, ws: _MpcWorkspace, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """t0 = τ(q, η, a = 0) of eq. 9: the torque that holds the velocities."""
        return np.array(self._tau_fn(ws.dynamics, q.tolist(), eta.tolist(), [0.0] * self.m))

    def DistanceRows(self, ws: _MpcWorkspace, q: np.ndarray, t: float,
                     obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(d (P,), ∂d/∂q (P × n)) of every pair within the influence distance at q, with each
        present moving obstacle where ``obstacles`` (its port's values at time 0 of the
        prediction) puts it after t seconds at constant velocity."""
        ds, Js = [], []
        ix, iy, iphi = self._base
        zero = np.zeros(self.n)
        for index, query in ws.queries:
            if index is None:
                result = query.Calc(q, zero)
                if len(result):
                    ds.append(result.distance)
                    Js.append(result.Jd)
                continue
            state = obstacles[OBSTACLE_STATE_SIZE * index:OBSTACLE_STATE_SIZE * (index + 1)]
            if state[6] < 0.5:
                continue
            ox, oy, oyaw = state[:3] + t * state[3:6]
            c, s = math.cos(oyaw), math.sin(oyaw)
            # The robot moved by X_OW: base (x, y) → R(−yaw) ((x, y) − o), φ → φ − yaw.
            local = q.copy()
            dx, dy = q[ix] - ox, q[iy] - oy
            local[ix], local[iy] = c * dx + s * dy, -s * dx + c * dy
            local[iphi] = q[iphi] - oyaw
            result = query.Calc(local, zero)
            if not len(result):
                continue
            J = np.array(result.Jd, dtype=float)
            jx, jy = J[:, ix].copy(), J[:, iy].copy()
            J[:, ix], J[:, iy] = c * jx - s * jy, s * jx + c * jy
            ds.append(result.distance)
            Js.append(J)
        if not ds:
            return np.zeros(0), np.zeros((0, self.n))
        d = np.concatenate(ds)
        J = np.vstack(Js)
        good = np.all(np.isfinite(J), axis=1)
        J[~good] = 0.0
        return d, J

    # ---- one step -------------------------------------------------------------------------------
    def Solve(self, ws: _MpcWorkspace, q0: npt.ArrayLike, eta0: npt.ArrayLike,
              nominal: np.ndarray, obstacles: np.ndarray | None = None) -> MpcStep:
        """One control step from the measured (q0, η0): ``nominal`` (N × m) the accelerations
        the linearization is taken along (the previous plan, shifted), ``obstacles`` the
        ``obstacles`` port's values (7 per moving obstacle)."""
        start, cpu_start = time.perf_counter(), time.thread_time()
        options = self.options
        n, m, N, dt = self.n, self.m, self.N, self.dt
        Z = N * m
        q0 = np.asarray(q0, dtype=float)
        eta0 = np.asarray(eta0, dtype=float)
        obstacles = np.zeros(0) if obstacles is None else np.asarray(obstacles, dtype=float)
        abar = np.clip(np.asarray(nominal, dtype=float).reshape(N, m), -self._a_limit,
                       self._a_limit)
        Q, H, Qz, Hz = self.Rollout(q0, eta0, abar)
        nz = self.num_variables
        Hq = np.zeros((nz, nz))
        f = np.zeros(nz)
        # ---- the goal's cost at knots 1 … N (and its error at knot 0, for the record) -----------
        E, D = self.GoalErrors(Q)
        # Each cost is ‖c + L δa‖² summed over the knots: rows of every knot stacked.
        knot_w = np.ones(N)
        knot_w[-1] = options.terminal_weight
        scale = np.sqrt(knot_w)[:, None] * self._goal_weight[None, :]  # N × rows
        L = [(scale[:, :, None] * np.einsum("kin,knz->kiz", D[1:], Qz[1:])).reshape(-1, Z)]
        c = [(scale * E[1:]).reshape(-1)]
        wv = np.sqrt(options.speed_weight) / self._v_ref
        L.append((wv[None, :, None] * Hz[1:]).reshape(-1, Z))
        c.append((wv[None, :] * H[1:]).reshape(-1))
        if self.posture is not None and options.posture_weight > 0.0:
            keep = np.ones(n, dtype=bool)
            keep[list(self._base[:2])] = False
            w = math.sqrt(options.posture_weight)
            L.append(w * Qz[1:, keep].reshape(-1, Z))
            c.append(w * (Q[1:, keep] - self.posture[keep]).reshape(-1))
        # LᵀL block by block: numpy's BLAS threads a product of the stacked rows, and on a
        # loaded machine those threads wait for each other (measured ~100x slower at this
        # size); the blocks stay below its threading threshold.
        for Lb, cb in zip(L, c):
            for first in range(0, len(Lb), 8):
                rows = Lb[first:first + 8]
                Hq[:Z, :Z] += 2.0 * rows.T @ rows
                f[:Z] += 2.0 * rows.T @ cb[first:first + 8]
        wa = options.acceleration_weight / np.tile(self._a_limit, N) ** 2
        Hq[np.arange(Z), np.arange(Z)] += 2.0 * wa
        f[:Z] += 2.0 * wa * abar.reshape(Z)
        # ---- the constraint rows ----------------------------------------------------------------
        clearance = math.inf
        iterations, qp_time, slack_max = 0, 0.0, 0.0
        T0, t0 = self.TorqueRows(ws, q0, eta0)
        delta = None
        status = "solved"
        # The workspace's solver: DAQP starts from the last step's working set (the plans of
        # consecutive steps share most of their active constraints).
        solver = ws.solver
        A = np.zeros((self.num_rows, nz))
        bl, bu = solver.bl, solver.bu
        bl[:], bu[:] = -np.inf, np.inf
        row = 0
        # A speed or a joint that braking as hard as the acceleration limits allow cannot bring
        # within its limit by knot k gets that braking's value as its bound: the rows can
        # always hold (a barrier that asks for the most the actuator can give). All knots at
        # once: rows (knot 1 speeds, knot 2 speeds, …), then the joints likewise.
        tk = dt * np.arange(1, N + 1)[:, None]  # N × 1
        j = self._speed_index
        if j.size:
            count = N * j.size
            r = slice(row, row + count)
            A[r, :Z] = Hz[1:, j].reshape(count, Z)
            reach = tk * self._a_limit[j]
            upper = np.maximum(self._speed_bound[j], eta0[j] - reach + _EPS)
            lower = np.minimum(-self._speed_bound[j], eta0[j] + reach - _EPS)
            bl[r] = (lower - H[1:, j]).reshape(count)
            bu[r] = (upper - H[1:, j]).reshape(count)
            row += count
        i = self._joint_index
        if i.size:
            count = N * i.size
            r = slice(row, row + count)
            A[r, :Z] = Qz[1:, i].reshape(count, Z)
            upper = np.broadcast_to(self._q_upper[i], (N, i.size)).copy()
            lower = np.broadcast_to(self._q_lower[i], (N, i.size)).copy()
            act = self._joint_actuator
            ok = act >= 0
            if ok.any():
                ja = act[ok]
                coast = q0[i[ok]] + tk * eta0[ja]
                brake = 0.5 * self._a_limit[ja] * tk * tk
                upper[:, ok] = np.maximum(upper[:, ok], coast - brake + _EPS)
                lower[:, ok] = np.minimum(lower[:, ok], coast + brake - _EPS)
            bl[r] = (lower - Q[1:, i]).reshape(count)
            bu[r] = (upper - Q[1:, i]).reshape(count)
            row += count
        for k in range(N):
            j = self._effort_index
            if not j.size:
                break
            # τ_k = T a_k + t0_k: T (the reduced inertia through (Sᵀ E)⁻¹) taken at the
            # measured state for every knot, t0_k (the bias and gravity) at each knot.
            T, tk = (T0, t0) if k == 0 else (T0, self.BiasTorque(ws, Q[k], H[k]))
            r = slice(row, row + j.size)
            cols = slice(k * m, (k + 1) * m)
            A[r, cols] = T[j]
            base = T[j] @ abar[k] + tk[j]
            bl[r] = -self._effort[j] - base
            bu[r] = self._effort[j] - base
            row += j.size
        if self._P:
            d_min = options.minimum_distance
            P = self._P
            for slot, k in enumerate((0, *self.distance_knots)):
                d, Jd = self.DistanceRows(ws, Q[k], k * dt, obstacles)
                if k == 0:
                    clearance = float(d.min()) if d.size else math.inf
                    continue
                order = np.argsort(d)[:P]
                r = slice(row, row + order.size)
                A[r, :Z] = Jd[order] @ Qz[k]
                A[r, Z + slot - 1] = 1.0
                bl[r] = d_min - d[order]
                row += P
            # The slacks' exact penalty ρ (s + ½ s²).
            rho = options.distance_penalty
            Hq[np.arange(Z, nz), np.arange(Z, nz)] += rho
            f[Z:] += rho
        a_limit = np.tile(self._a_limit, N)
        solver.lb[:Z] = -a_limit - abar.reshape(Z)
        solver.ub[:Z] = a_limit - abar.reshape(Z)
        if nz > Z:
            solver.lb[Z:], solver.ub[Z:] = 0.0, np.inf
        solution = solver.Solve(Hq, f, A)
        iterations, qp_time = solution.iterations, solution.solve_time
        if solution.x is not None:
            delta = solution.x
        if delta is None:
            a = abar
            tau, _, _ = ScaleToEffortLimits(self.limits, t0.tolist(),
                                            (T0 @ abar[0] + t0).tolist(), abar[0].tolist())
            tau = np.array(tau, dtype=float)
            status = "fallback"
        else:
            a = abar + delta[:Z].reshape(N, m)
            tau = T0 @ a[0] + t0
            if nz > Z:
                slack_max = float(np.max(delta[Z:]))
                if slack_max > RELAXED_SLACK:
                    status = "relaxed"
            Q = Q + np.einsum("kiz,z->ki", Qz, delta[:Z])
            H = H + np.einsum("kiz,z->ki", Hz, delta[:Z])
        e0 = E[0]
        lengths = self._length_rows
        return MpcStep(tau, a, Q, H, status, int(iterations), float(qp_time),
                       time.perf_counter() - start, time.thread_time() - cpu_start,
                       clearance, slack_max,
                       float(np.linalg.norm(e0[lengths])), float(np.linalg.norm(e0[~lengths])))


# ---- the system ---------------------------------------------------------------------------------


class RecedingHorizonController(LeafSystem):
    """The MPC as a Drake system (see the module docstring): a periodic discrete update at
    ``options.rate`` solves the horizon's QP from the plant's state and holds τ.

    .. pydrake_system::

        name: RecedingHorizonController
        input_ports:
        - plant_state
        - obstacles (with moving obstacles)
        output_ports:
        - tau
        - record
        - plan

    Args:
        robot, goal, options, scene, moving_obstacles, posture: as
            :class:`RecedingHorizonQp`.

    ``plan`` is the last plan's accelerations (N × m, by knot) and the time it started: the
    next step's nominal. Record fields (:attr:`record_layout`): ``t``, ``x`` (the measured
    [q; η]), ``tau``, ``etadot`` (a₀), ``status`` (:data:`MPC_STATUS_CODES`), ``iterations``,
    ``solve_time`` (the step's wall time [s]), ``cpu_time`` (its CPU time [s]), ``qp_time``,
    ``clearance`` [m], ``slack`` [m], ``position_error`` [m], ``rotation_error`` [rad].
    """

    def __init__(self, robot: Robot, goal: EndEffectorGoal | BaseGoal, *,
                 options: MpcOptions | None = None, scene: Scene | None = None,
                 moving_obstacles: Sequence[MovingObstacle | Obstacle] = (),
                 posture: npt.ArrayLike | None = None) -> None:
        LeafSystem.__init__(self)
        problem = RecedingHorizonQp(robot, goal, options=options, scene=scene,
                                    moving_obstacles=moving_obstacles, posture=posture)
        self._problem = problem
        options = problem.options
        n, m, N = problem.n, problem.m, problem.N
        self._n, self._m, self._N = n, m, N
        self._layout = RecordLayout.Make([
            ("t", 1), ("x", n + m), ("tau", m), ("etadot", m), ("status", 1), ("iterations", 1),
            ("solve_time", 1), ("cpu_time", 1), ("qp_time", 1), ("clearance", 1), ("slack", 1),
            ("position_error", 1), ("rotation_error", 1)])
        self._slices = {name: slice(start, start + size)
                        for name, start, size in self._layout.fields}
        self._state_port = self.DeclareVectorInputPort("plant_state", n + m)
        self._num_moving = len(problem.moving)
        self._obstacle_port = (self.DeclareVectorInputPort(
            "obstacles", OBSTACLE_STATE_SIZE * self._num_moving) if self._num_moving else None)
        self._record_index = self.DeclareDiscreteState(self._layout.size)
        # The plan: N × m accelerations, then the time they start at and whether it is set.
        self._plan_index = self.DeclareDiscreteState(BasicVector(np.zeros(N * m + 2)))
        self.DeclareStateOutputPort("record", self._record_index)
        self.DeclareStateOutputPort("plan", self._plan_index)
        tau = self._slices["tau"]
        self.DeclareVectorOutputPort(
            "tau", m, lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._record_index).value()[tau]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(options.period, 0.0, self._Update)
        self.DeclareInitializationDiscreteUpdateEvent(self._Update)
        self._scratch = DeclareScratch(self, "MPC workspace", problem.CreateWorkspace)

    @property
    def problem(self) -> RecedingHorizonQp:
        return self._problem

    @property
    def options(self) -> MpcOptions:
        return self._problem.options

    @property
    def record_layout(self) -> RecordLayout:
        """The fields of the ``record`` output."""
        return self._layout

    def get_plant_state_input_port(self) -> InputPort:
        return self._state_port

    def get_obstacles_input_port(self) -> InputPort | None:
        """The moving obstacles' port (None without moving obstacles)."""
        return self._obstacle_port

    def _Nominal(self, context, t):
        """The previous plan shifted to start at t (each interval the time-weighted mean of
        the old intervals it overlaps; zero past the old plan's end)."""
        N, m, dt = self._N, self._m, self._problem.dt
        plan = context.get_discrete_state(self._plan_index).value()
        if plan[-1] < 0.5:
            return np.zeros((N, m))
        old = plan[:N * m].reshape(N, m)
        shift = (t - plan[-2]) / dt
        whole = int(math.floor(shift))
        frac = shift - whole
        padded = np.vstack([old, np.zeros((whole + 2, m))])
        return ((1.0 - frac) * padded[whole:whole + N] + frac * padded[whole + 1:whole + 1 + N])

    def _Update(self, context, discrete_state):
        t = context.get_time()
        x = self._state_port.Eval(context)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"RecedingHorizonController: input port 'plant_state' holds "
                             f"non-finite values at t = {t!r} s: {x.tolist()}")
        obstacles = None
        if self._obstacle_port is not None:
            if not self._obstacle_port.HasValue(context):
                raise ValueError("RecedingHorizonController: the input port 'obstacles' is not "
                                 "connected (connect a MovingObstacleSource or a system giving "
                                 f"{OBSTACLE_STATE_SIZE} numbers per moving obstacle)")
            obstacles = self._obstacle_port.Eval(context)
            if not np.all(np.isfinite(obstacles)):
                raise ValueError(f"RecedingHorizonController: input port 'obstacles' holds "
                                 f"non-finite values at t = {t!r} s: {obstacles.tolist()}")
        n = self._n
        ws = self._scratch.Eval(context)
        step = self._problem.Solve(ws, x[:n], x[n:], self._Nominal(context, t), obstacles)
        s = self._slices
        out = np.zeros(self._layout.size)
        out[s["t"]], out[s["x"]] = t, x
        out[s["tau"]], out[s["etadot"]] = step.tau, step.a[0]
        out[s["status"]] = MPC_STATUS_CODES[step.status]
        out[s["iterations"]], out[s["solve_time"]] = step.iterations, step.step_time
        out[s["cpu_time"]] = step.cpu_time
        out[s["qp_time"]], out[s["clearance"]] = step.qp_time, step.clearance
        out[s["slack"]] = step.slack
        out[s["position_error"]] = step.position_error
        out[s["rotation_error"]] = step.rotation_error
        discrete_state.get_mutable_vector(self._record_index).SetFromVector(out)
        discrete_state.get_mutable_vector(self._plan_index).SetFromVector(
            np.concatenate([step.a.reshape(-1), [t, 1.0]]))


# ---- the closed loop ----------------------------------------------------------------------------


@dataclass
class MpcClosedLoop:
    """The MPC's closed loop (:func:`BuildMpcClosedLoop`): the diagram and its parts."""

    diagram: Diagram
    plant: MobileManipulatorPlant
    controller: RecedingHorizonController
    obstacles: MovingObstacleSource | None
    state_logger: VectorLogSink
    record_logger: VectorLogSink
    obstacle_logger: VectorLogSink | None
    moving_obstacles: tuple = ()
    log_period: float = 0.01


def BuildMpcClosedLoop(robot: Robot, goal: EndEffectorGoal | BaseGoal, *,
                       options: MpcOptions | None = None, scene: Scene | None = None,
                       moving_obstacles: Sequence[MovingObstacle] = (),
                       posture: npt.ArrayLike | None = None,
                       log_period: float = 0.01) -> MpcClosedLoop:
    """The robot's plant (eq. 8) driven by a :class:`RecedingHorizonController`, the moving
    obstacles from a :class:`MovingObstacleSource` (each with its trajectory), the plant's
    state and the obstacles logged every ``log_period`` s and every solve's record."""
    from mm_drake.systems.plant import MobileManipulatorPlant

    log_period = Positive("log_period", log_period, "s", owner="BuildMpcClosedLoop")
    moving = tuple(moving_obstacles)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot))
    plant.set_name("plant")
    controller = builder.AddSystem(RecedingHorizonController(
        robot, goal, options=options, scene=scene, moving_obstacles=moving, posture=posture))
    controller.set_name("mpc")
    builder.Connect(plant.GetOutputPort("state"), controller.get_plant_state_input_port())
    builder.Connect(controller.GetOutputPort("tau"), plant.get_tau_input_port())
    source, obstacle_logger = None, None
    if moving:
        source = builder.AddSystem(MovingObstacleSource(moving))
        source.set_name("obstacles")
        builder.Connect(source.GetOutputPort("obstacles"), controller.get_obstacles_input_port())
        obstacle_logger = LogVectorOutput(source.GetOutputPort("obstacles"), builder, log_period)
    state_logger = LogVectorOutput(plant.GetOutputPort("state"), builder, log_period)
    record_logger = LogVectorOutput(controller.GetOutputPort("record"), builder,
                                    controller.options.period)
    return MpcClosedLoop(builder.Build(), plant, controller, source, state_logger,
                         record_logger, obstacle_logger, moving, log_period)


@dataclass(frozen=True)
class MpcSummary:
    """The MPC's rate and solve times over a run: ``solves``, the target ``rate`` [Hz], the
    achieved rate in simulated time (solves per simulated second: one at each multiple of the
    period in [0, duration)), the steps' wall times [s] (median, max) and CPU times (median,
    max: the step's cost without the machine's other processes), the QP's median wall time,
    ``real_time_ratio`` = period / median wall time and ``cpu_ratio`` = period / median CPU
    time (> 1: the target rate is sustainable in real time), the fraction of steps within the
    period (wall time), and the counts by status."""

    solves: int
    rate: float
    achieved_rate: float
    median_solve_time: float
    max_solve_time: float
    median_cpu_time: float
    max_cpu_time: float
    median_qp_time: float
    real_time_ratio: float
    cpu_ratio: float
    within_period: float
    status_counts: dict = field(default_factory=dict)

    def Words(self) -> str:
        counts = ", ".join(f"{k} {v}" for k, v in self.status_counts.items())
        return (f"MPC: {self.solves} solves at {self.achieved_rate:.4g} Hz of simulated time "
                f"(target {self.rate:.4g} Hz); step wall time median "
                f"{1e3 * self.median_solve_time:.3g} ms, max {1e3 * self.max_solve_time:.3g} ms "
                f"(QP median {1e3 * self.median_qp_time:.3g} ms), CPU time median "
                f"{1e3 * self.median_cpu_time:.3g} ms, max {1e3 * self.max_cpu_time:.3g} ms: "
                f"sustainable {1.0 / self.median_solve_time:.4g} Hz by wall time "
                f"({self.real_time_ratio:.3g} x the target), {1.0 / self.median_cpu_time:.4g} Hz "
                f"by CPU time ({self.cpu_ratio:.3g} x); {100 * self.within_period:.1f} % of "
                f"steps within the period; {counts}")


def SummarizeMpc(records: dict, options: MpcOptions, duration: float) -> MpcSummary:
    """The :class:`MpcSummary` of a run's records (``ReadRecords`` of the ``record`` log)."""
    t = np.asarray(records["t"])
    wall = np.asarray(records["solve_time"])[:, 0]
    cpu = np.asarray(records["cpu_time"])[:, 0]
    qp = np.asarray(records["qp_time"])[:, 0]
    status = np.asarray(records["status"])[:, 0].astype(int)
    names = {v: k for k, v in MPC_STATUS_CODES.items()}
    counts = {names[c]: int(np.sum(status == c)) for c in sorted(set(status.tolist()))}
    median, median_cpu = float(np.median(wall)), float(np.median(cpu))
    return MpcSummary(len(t), options.rate, len(t) / duration, median, float(np.max(wall)),
                      median_cpu, float(np.max(cpu)), float(np.median(qp)),
                      options.period / median, options.period / median_cpu,
                      float(np.mean(wall <= options.period)), counts)


@dataclass
class MpcRun:
    """A simulated MPC run: the logged ``times``, ``q``, ``eta`` (every ``log_period``), the
    obstacles' logged states (``obstacle_states``: times × 7K, None without moving obstacles),
    the controller's ``records`` (one per solve, by field), the :class:`MpcSummary` and the
    run's wall time [s]."""

    times: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    obstacle_times: np.ndarray | None
    obstacle_states: np.ndarray | None
    records: dict
    summary: MpcSummary
    wall_time: float


def SimulateMpc(loop: MpcClosedLoop, duration: float, *, q0: npt.ArrayLike,
                eta0: npt.ArrayLike | None = None, integrator: str = "runge_kutta3",
                accuracy: float = 1e-6) -> MpcRun:
    """Runs ``loop`` for ``duration`` s from (q0, η0) with Drake's ``Simulator``."""
    from pydrake.systems.analysis import (
        GetIntegrationSchemes,
        ResetIntegratorFromFlags,
        Simulator,
    )

    duration = Positive("duration", duration, "s", owner="SimulateMpc")
    model = loop.plant.robot.model
    n, m = model.num_positions(), model.num_actuators()
    q0 = FiniteVector("q0", q0, n, model.position_names(), owner="SimulateMpc")
    eta0 = np.zeros(m) if eta0 is None else FiniteVector("eta0", eta0, m,
                                                         model.actuator_velocity_names(),
                                                         owner="SimulateMpc")
    accuracy = Positive("accuracy", accuracy, owner="SimulateMpc")
    if integrator not in GetIntegrationSchemes():
        raise ValueError(f"SimulateMpc: unknown integrator {integrator!r}; Drake's schemes are "
                         f"{GetIntegrationSchemes()}")
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    loop.plant.SetStateInContext(loop.plant.GetMyMutableContextFromRoot(context), q0, eta0)
    ResetIntegratorFromFlags(simulator, integrator, 0.1)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    state = loop.state_logger.FindLog(context)
    x = state.data().T
    records_log = loop.record_logger.FindLog(context)
    records = ReadRecords(loop.controller.record_layout, records_log.data().T)
    obstacle_times = obstacle_states = None
    if loop.obstacle_logger is not None:
        log = loop.obstacle_logger.FindLog(context)
        obstacle_times, obstacle_states = log.sample_times().copy(), log.data().T.copy()
    summary = SummarizeMpc(records, loop.controller.options, duration)
    return MpcRun(state.sample_times().copy(), x[:, :n].copy(), x[:, n:].copy(), obstacle_times,
                  obstacle_states, records, summary, wall)

