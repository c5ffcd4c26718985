"""What a plan is asked for: where it must end (:class:`EndEffectorGoal`, :class:`BaseGoal`) and
how it is found (:class:`PlanOptions`): the transcription's size, the duration, the objective,
the constraints kept and the solver.

Goals and options are frozen dataclasses of plain values, checked when made (a bad value is a
``ValueError`` naming the field, the value and what is expected) and written to / read from
plan files as tables (:meth:`AsDict`, :func:`GoalFromDict`, :meth:`PlanOptions.FromDict`).

Units: SI (m, rad, s, N, N m).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform

from mm_drake.control.qp import CheckWorldOptions, FrictionBudget
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.kinematics.so3 import LogSO3
from mm_drake.validation import (
    Boolean,
    CheckedKeywords,
    FiniteVector,
    NonNegative,
    Positive,
)

if TYPE_CHECKING:
    from mm_drake.kinematics.model import MobileManipulatorModel

__all__ = ["BaseGoal", "DYNAMICS_MODES", "EndEffectorGoal", "GoalFromDict", "OBJECTIVES",
           "PLAN_SOLVERS", "PlanOptions"]

#: What the transcription's derivative is: ``"reduced"`` (the state (q, η), the input τ, η̇ from
#: eq. 8) or ``"kinematic"`` (the state (q, η), the input η̇ itself: q̇ = S(q) η, no forces).
DYNAMICS_MODES = ("reduced", "kinematic")
#: The objectives: the duration, the effort ∫ Σ (τ_j / τ_ref,j)² dt (in the kinematic variant
#: ∫ Σ (η̇_j / a_ref,j)² dt), or ``time_weight`` T + ``effort_weight`` × that integral.
OBJECTIVES = ("time", "effort", "sum")
#: The solvers: SNOPT, IPOPT (both in Drake's pip wheel), or ``"auto"``: IPOPT, then SNOPT if
#: IPOPT did not converge (``mm_drake.planning.planner.SOLVER_ORDER``; a program with many
#: distance rows per point, e.g. TIAGo beside a box, is solved far faster by ``"snopt"``).
PLAN_SOLVERS = ("auto", "snopt", "ipopt")


@CheckedKeywords
@dataclass(frozen=True)
class EndEffectorGoal:
    """The end effector's task posture at the end of the plan.

    Args:
        target: the task posture r_goal (p numbers, the robot's task coordinates: for
            ``"pose_so3"`` (p, Log R) [m, rad]), or for ``"pose_so3"`` a pydrake
            ``RigidTransform`` X_WG (kept as its rows).
        position_tolerance: how far [m] the end may lie from the target: for ``"pose_so3"`` the
            distance ‖p_goal − p_WE‖, for other tasks each length coordinate's |error|; 0: exact.
        rotation_tolerance: the same [rad] for the orientation: for ``"pose_so3"`` the angle of
            R_goal R_WEᵀ, for other tasks each angular coordinate's |error| (wrapped); 0: exact.
        rest: end at rest (η = 0 at the last knot).

    The error is the controller's own (``MobileManipulatorModel.CalcTaskErrors``), so a plan
    that meets its goal leaves the controller nothing to correct at the end.
    """

    target: tuple
    position_tolerance: float = 0.0
    rotation_tolerance: float = 0.0
    rest: bool = True

    def __post_init__(self):
        owner = "EndEffectorGoal"
        target = self.target
        if isinstance(target, RigidTransform):
            R = target.rotation().matrix()
            target = np.concatenate([target.translation(),
                                     LogSO3([float(v) for v in R.reshape(9)], FLOAT)])
        target = FiniteVector("target", target, owner=owner)
        object.__setattr__(self, "target", tuple(float(v) for v in target))
        NonNegative("position_tolerance", self.position_tolerance, "m", owner=owner)
        NonNegative("rotation_tolerance", self.rotation_tolerance, "rad", owner=owner)
        object.__setattr__(self, "position_tolerance", float(self.position_tolerance))
        object.__setattr__(self, "rotation_tolerance", float(self.rotation_tolerance))
        object.__setattr__(self, "rest", Boolean("rest", self.rest, owner=owner))

    kind = "end_effector"

    def CheckFor(self, model: MobileManipulatorModel) -> None:
        """Refuses a target whose size is not the model's task size p."""
        p = model.num_task_coordinates()
        if len(self.target) != p:
            raise ValueError(
                f"EndEffectorGoal: target has {len(self.target)} numbers; the robot's task "
                f"{model.task.name!r} has p = {p} coordinates "
                f"{list(model.task_coordinate_names())}")

    def AsDict(self) -> dict:
        return {"kind": self.kind, **asdict(self)}


@CheckedKeywords
@dataclass(frozen=True)
class BaseGoal:
    """The base's planar pose at the end of the plan.

    Args:
        x, y: the base's position in W [m].
        phi: its heading [rad] on the branch of q's φ (φ is not wrapped), or None: any heading.
        position_tolerance: the largest distance [m] from (x, y); 0: exact.
        heading_tolerance: the largest |φ − phi| [rad]; 0: exact.
        rest: end at rest (η = 0 at the last knot).
    """

    x: float
    y: float
    phi: float | None = None
    position_tolerance: float = 0.0
    heading_tolerance: float = 0.0
    rest: bool = True

    def __post_init__(self):
        owner = "BaseGoal"
        xy = FiniteVector("(x, y)", (self.x, self.y), 2, owner=owner)
        object.__setattr__(self, "x", float(xy[0]))
        object.__setattr__(self, "y", float(xy[1]))
        if self.phi is not None:
            object.__setattr__(self, "phi", float(FiniteVector("phi", [self.phi], 1,
                                                               owner=owner)[0]))
        object.__setattr__(self, "position_tolerance", NonNegative(
            "position_tolerance", self.position_tolerance, "m", owner=owner))
        object.__setattr__(self, "heading_tolerance", NonNegative(
            "heading_tolerance", self.heading_tolerance, "rad", owner=owner))
        object.__setattr__(self, "rest", Boolean("rest", self.rest, owner=owner))

    kind = "base"

    def CheckFor(self, model: MobileManipulatorModel) -> None:
        """Nothing to check: every base has a planar pose."""

    def AsDict(self) -> dict:
        return {"kind": self.kind, **asdict(self)}


_GOALS = {"end_effector": EndEffectorGoal, "base": BaseGoal}


def GoalFromDict(data: dict, where: str = "goal") -> EndEffectorGoal | BaseGoal:
    """A goal from its table (``kind`` = ``"end_effector"`` or ``"base"`` and its fields)."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a table with kind = 'end_effector' or 'base'; got "
                         f"{data!r}")
    values = dict(data)
    kind = values.pop("kind", None)
    if kind not in _GOALS:
        raise ValueError(f"{where}: kind must be one of {list(_GOALS)}; got {kind!r}")
    if values.get("phi") in ("none", None):
        values.pop("phi", None)
    try:
        return _GOALS[kind](**values)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


@CheckedKeywords
@dataclass(frozen=True)
class PlanOptions:
    """How :func:`~mm_drake.planning.planner.PlanTrajectory` transcribes and solves.

    Attributes:
        knots: N >= 3 knots, equally spaced in time (N − 1 intervals of h = T / (N − 1)).
        dynamics: ``"reduced"`` (eq. 8: the input is τ) or ``"kinematic"`` (the input is η̇;
            q̇ = S(q) η; no forces): see :data:`DYNAMICS_MODES`.
        duration: T [s] fixed (within [min_duration, max_duration]), or None: free within
            them.
        min_duration, max_duration: the bounds of a free T [s].
        objective: ``"time"``, ``"effort"`` or ``"sum"`` (:data:`OBJECTIVES`); ``"effort"``
            needs a fixed duration (with T free the effort falls without bound as T grows).
        time_weight, effort_weight: the weights of ``"sum"`` (1/s and dimensionless).
        efforts: keep |τ_j| within the effort limits (the reduced dynamics only).
        speeds: keep |η_j| within the speed limits (times 1 − speed_margin).
        joint_limits: keep q within the joint limits (joint_limit_margin inside).
        friction: None, or the floor's friction budget (the QP's
            ``mm_drake.control.qp.FrictionBudget``: the same pyramid), at the knots and the
            collocation points (reduced dynamics only).
        distances: keep the scene's (and the chosen self-collision pairs') distances >=
            minimum_distance at the knots and at the quarter points and the collocation point
            of each interval (with a scene).
        minimum_distance: d_min [m].
        influence_distance: pairs farther than this [m] count as far (a constant row).
        self_collision_pairs: (link, link) pairs whose distance is kept too.
        collision_geometry: the robot's shapes for the distances (``RobotCollisionGeometry``'s
            substitute): ``"spheres"`` (default: spheres covering each shape, exact smooth
            distances against primitive obstacles, conservative by the cover) or
            ``"convex_hull"`` (the controller's; see ``transcription.DistanceRows``).
        acceleration_limits: None, one number or one per actuator: |η̇_j| <= a_j [m/s², rad/s²]
            (the kinematic variant; the reduced dynamics bound τ instead). The kinematic
            variant's minimum time (objective ``"time"``, duration free) needs them: without a
            bound on η̇ it is not defined (refused).
        joint_limit_margin: [m or rad] inside each joint limit.
        speed_margin: the fraction of each speed limit kept free (in [0, 1)).
        limits: the actuator limits (default: the robot's ``ActuatorLimits()``).
        solver: ``"auto"``, ``"snopt"`` or ``"ipopt"`` (:data:`PLAN_SOLVERS`).
        max_iterations: SNOPT's major iterations (IPOPT's iterations).
        feasibility_tolerance: the constraints' tolerance (SNOPT's major feasibility, IPOPT's
            constraint violation), in the constraints' units.
        optimality_tolerance: SNOPT's major optimality tolerance (IPOPT's ``tol``).
        check_samples: points per interval at which the result's constraints are checked
            between the knots (:attr:`~mm_drake.planning.plan.Plan.violations`).
    """

    knots: int = 16
    dynamics: str = "reduced"
    duration: float | None = None
    min_duration: float = 0.1
    max_duration: float = 60.0
    objective: str = "time"
    time_weight: float = 1.0
    effort_weight: float = 1.0
    efforts: bool = True
    speeds: bool = True
    joint_limits: bool = True
    friction: FrictionBudget | None = None
    distances: bool = True
    minimum_distance: float = 0.05
    influence_distance: float = 0.3
    self_collision_pairs: tuple = ()
    collision_geometry: str = "spheres"
    acceleration_limits: float | tuple | None = None
    joint_limit_margin: float = 1e-3
    speed_margin: float = 1e-3
    limits: ActuatorLimits | None = None
    solver: str = "auto"
    max_iterations: int = 1000
    feasibility_tolerance: float = 1e-6
    optimality_tolerance: float = 1e-4
    check_samples: int = 8

    def __post_init__(self):
        owner = "PlanOptions"
        if (isinstance(self.knots, bool) or not isinstance(self.knots, (int, np.integer))
                or self.knots < 3):
            raise ValueError(f"{owner}: knots must be an integer >= 3; got {self.knots!r}")
        object.__setattr__(self, "knots", int(self.knots))
        if self.dynamics not in DYNAMICS_MODES:
            raise ValueError(f"{owner}: dynamics must be one of {list(DYNAMICS_MODES)}; got "
                             f"{self.dynamics!r}")
        if self.duration is not None:
            object.__setattr__(self, "duration", Positive("duration", self.duration, "s",
                                                          owner=owner))
        Positive("min_duration", self.min_duration, "s", owner=owner)
        Positive("max_duration", self.max_duration, "s", owner=owner)
        if not self.min_duration < self.max_duration:
            raise ValueError(f"{owner}: min_duration ({self.min_duration!r} s) must be below "
                             f"max_duration ({self.max_duration!r} s)")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"{owner}: objective must be one of {list(OBJECTIVES)}; got "
                             f"{self.objective!r}")
        if self.objective == "effort" and self.duration is None:
            raise ValueError(f"{owner}: objective 'effort' needs a fixed duration (with T free "
                             "the effort falls as T grows); give duration=..., or objective "
                             "'sum' with a time_weight")
        if self.duration is not None and not (self.min_duration <= self.duration
                                              <= self.max_duration):
            raise ValueError(f"{owner}: duration ({self.duration!r} s) must be within "
                             f"[min_duration, max_duration] = [{self.min_duration!r}, "
                             f"{self.max_duration!r}] s")
        NonNegative("time_weight", self.time_weight, "1/s", owner=owner)
        NonNegative("effort_weight", self.effort_weight, owner=owner)
        CheckWorldOptions(self, owner)
        pairs = tuple(tuple(p) for p in self.self_collision_pairs)
        if any(len(p) != 2 or not all(isinstance(x, str) for x in p) for p in pairs):
            raise ValueError(f"{owner}: self_collision_pairs must be pairs of link names; got "
                             f"{self.self_collision_pairs!r}")
        object.__setattr__(self, "self_collision_pairs", pairs)
        if self.collision_geometry not in ("spheres", "convex_hull"):
            raise ValueError(f"{owner}: collision_geometry must be 'spheres' or 'convex_hull'; "
                             f"got {self.collision_geometry!r}")
        if self.acceleration_limits is not None:
            a = np.atleast_1d(np.asarray(self.acceleration_limits, dtype=float))
            if a.ndim != 1 or not np.all(a > 0.0) or np.any(np.isnan(a)):
                raise ValueError(f"{owner}: acceleration_limits must be None, a number > 0 or "
                                 f"one per actuator; got {self.acceleration_limits!r}")
            object.__setattr__(self, "acceleration_limits",
                               float(a[0]) if np.ndim(self.acceleration_limits) == 0
                               else tuple(a.tolist()))
        if (self.dynamics == "kinematic" and self.objective == "time" and self.duration is None
                and self.acceleration_limits is None):
            # Without a bound on η̇ the kinematic model's minimum time is not defined: η may
            # jump between knots, and the solver stops at min_duration whatever the motion.
            raise ValueError(f"{owner}: the kinematic variant's minimum time (objective 'time', "
                             "duration free) needs acceleration_limits (|η̇_j| <= a_j); give "
                             "acceleration_limits=..., a fixed duration=..., or plan on the "
                             "reduced dynamics (dynamics='reduced'), whose effort limits bound "
                             "the time")
        NonNegative("joint_limit_margin", self.joint_limit_margin, "m or rad", owner=owner)
        if not 0.0 <= NonNegative("speed_margin", self.speed_margin, owner=owner) < 1.0:
            raise ValueError(f"{owner}: speed_margin must be in [0, 1); got "
                             f"{self.speed_margin!r}")
        limits = self.limits
        if isinstance(limits, dict):
            limits = ActuatorLimits(tuple(limits["names"]), tuple(limits["effort"]),
                                    tuple(limits["velocity"]))
            object.__setattr__(self, "limits", limits)
        if limits is not None and not isinstance(limits, ActuatorLimits):
            raise ValueError(f"{owner}: limits must be None or an ActuatorLimits; got "
                             f"{limits!r}")
        if self.solver not in PLAN_SOLVERS:
            raise ValueError(f"{owner}: solver must be one of {list(PLAN_SOLVERS)}; got "
                             f"{self.solver!r}")
        if (isinstance(self.max_iterations, bool)
                or not isinstance(self.max_iterations, (int, np.integer))
                or self.max_iterations < 1):
            raise ValueError(f"{owner}: max_iterations must be an integer >= 1; got "
                             f"{self.max_iterations!r}")
        Positive("feasibility_tolerance", self.feasibility_tolerance, owner=owner)
        Positive("optimality_tolerance", self.optimality_tolerance, owner=owner)
        if (isinstance(self.check_samples, bool)
                or not isinstance(self.check_samples, (int, np.integer))
                or self.check_samples < 1):
            raise ValueError(f"{owner}: check_samples must be an integer >= 1; got "
                             f"{self.check_samples!r}")

    @property
    def kinematic(self) -> bool:
        return self.dynamics == "kinematic"

    def AsDict(self) -> dict:
        """Plain data (for a plan file): None as None, the friction budget and the limits as
        tables."""
        data = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, FrictionBudget):
                value = asdict(value)
            elif isinstance(value, ActuatorLimits):
                value = {"names": list(value.names), "effort": _Finite(value.effort),
                         "velocity": _Finite(value.velocity)}
            data[f.name] = value
        return data

    @classmethod
    def FromDict(cls, data: dict, where: str = "options") -> PlanOptions:
        """The options of a table (as :meth:`AsDict` writes it; ``"none"`` for None)."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a table of plan options; got {data!r}")
        values = {}
        for key, value in data.items():
            if value == "none":
                value = None
            if key == "limits" and isinstance(value, dict):
                value = {k: ([math.inf if v is None or v == "inf" else v for v in value[k]]
                             if k != "names" else value[k]) for k in value}
            if key == "self_collision_pairs":
                value = tuple(tuple(p) for p in value)
            if key == "friction" and isinstance(value, dict) and value.get(
                    "normal_load") == "none":
                value = {**value, "normal_load": None}
            values[key] = value
        try:
            return cls(**values)
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None


def _Finite(values):
    """Limits for a file: inf as the string "inf" (files hold finite numbers only)."""
    return [float(v) if math.isfinite(v) else "inf" for v in values]
