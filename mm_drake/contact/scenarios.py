"""The scenario the ideal model and the contact twin are compared on: a circle driven from
rest, with a smooth speed ramp, so that the base's longitudinal and lateral accelerations are set
by the trajectory (the ramp time and the speed and radius) rather than by a start-up transient.

:class:`RampedCircle` is the desired end-effector posture (planar or roll-pitch-yaw tasks),
:class:`RampedPoseCircle` the same path as a pose on SO(3) (the task ``"pose_so3"``);
:func:`CircleScenario` places a robot at rest with its end effector on the trajectory's start
(its arm at a given posture) and returns the trajectory, q0 and the nominal base accelerations;
:func:`CircleSettings` gives a robot's arm posture, null-space term and radius for it.
:func:`ComparisonFromScenario` compares on a scenario's run instead (a scenario file's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.kinematics.scalar import FLOAT
from mm_drake.trajectories import DesiredTrajectory, PoseTrajectory, RotationArgument
from mm_drake.validation import FiniteVector, NonNegative, Positive, RealNumber

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    import numpy.typing as npt

    from mm_drake.robots.robot import Robot
    from mm_drake.scenarios.scenario import Scenario

__all__ = ["CIRCLE_SETTINGS", "CircleScenario", "CircleSettings", "ComparisonFromScenario",
           "ComparisonScenario", "RampedCircle", "RampedPoseCircle"]

_HALF_PI = 0.5 * math.pi


class _RampedPath:
    """The circle driven from rest that both trajectories follow (see :class:`RampedCircle`):
    the angle's ramp and the path's accelerations."""

    def _SetPath(self, owner, center, radius, speed, ramp_time, phase):
        self._c = FiniteVector("center (c_x, c_y), m", center, 2, owner=owner).tolist()
        self._R = radius = Positive("radius", radius, "m", owner=owner)
        self.speed = NonNegative("speed", speed, "m/s", owner=owner)
        self._T = Positive("ramp_time", ramp_time, "s", owner=owner)
        self._phase = RealNumber("phase", phase, "rad", owner=owner)
        self._omega = self.speed / radius
        self.radius = radius
        self.ramp_time = self._T

    @property
    def peak_tangential_acceleration(self) -> float:
        return 1.875 * self.speed / self._T

    @property
    def lateral_acceleration(self) -> float:
        return self.speed ** 2 / self._R

    def _Angle(self, t):
        """(θ, θ̇, θ̈)."""
        w, T = self._omega, self._T
        if t >= T:
            return self._phase + w * (t - 0.5 * T), w, 0.0
        u = t / T
        u2 = u * u
        theta = self._phase + w * T * u2 * u2 * (2.5 - 3.0 * u + u2)
        rate = w * u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
        acceleration = w / T * 30.0 * u2 * (1.0 - u) * (1.0 - u)
        return theta, rate, acceleration

    def _Path(self, t):
        """((x, y), their rates, their accelerations, (θ, θ̇, θ̈))."""
        theta, rate, acc = self._Angle(t)
        c, s = math.cos(theta), math.sin(theta)
        R = self._R
        r = [self._c[0] + R * c, self._c[1] + R * s]
        v = [-R * s * rate, R * c * rate]
        a = [-R * c * rate * rate - R * s * acc, -R * s * rate * rate + R * c * acc]
        return r, v, a, (theta, rate, acc)

    def _HigherInside(self, t, n):
        raise ValueError(f"{self!r}: derivatives of order {n} are not implemented (orders 0-2 "
                         "are, what the controller of eqs. 10-11 needs)")


class RampedCircle(_RampedPath, DesiredTrajectory):
    """A circle ``r_d(t)`` driven from rest: the angle θ(t) about the centre accelerates from 0
    to ω = speed / radius over ``ramp_time`` with a minimum-jerk rate profile σ(u) = 10u³ −
    15u⁴ + 6u⁵ (u = t / ramp_time), then turns at ω:

        θ = phase + ω T (2.5u⁴ − 3u⁵ + u⁶)  (t <= T),    θ = phase + ω (t − T/2)  (t > T).

    Positions ``c + R (cos θ, sin θ)``; the yaw (``dim`` 3 or 6) the tangent θ + π/2 plus
    ``yaw_offset``. ``dim=6`` (a ``"pose"`` task: x, y, z, roll, pitch, yaw) holds z, roll and
    pitch at ``fixed``. Peak tangential acceleration 1.875 speed / T (at u = 1/2), lateral
    speed² / R at full speed. Derivatives up to order 2 (what the controller needs).
    """

    def __init__(self, center: npt.ArrayLike, radius: float, speed: float, ramp_time: float, *,
                 phase: float = 0.0, duration: float | None = None, dim: int = 3,
                 yaw_offset: float = 0.0, fixed: npt.ArrayLike = (0.0, 0.0, 0.0)) -> None:
        owner = "RampedCircle"
        self._SetPath(owner, center, radius, speed, ramp_time, phase)
        yaw_offset = RealNumber("yaw_offset", yaw_offset, "rad", owner=owner)
        if dim not in (2, 3, 6):
            raise ValueError(f"{owner}: dim must be 2 (x, y), 3 (x, y, yaw) or 6 (a pose: x, y, "
                             f"z, roll, pitch, yaw); got {dim!r}")
        fixed = FiniteVector("fixed (z, roll, pitch)", fixed, 3, owner=owner)
        end = math.inf if duration is None else Positive("duration", duration, "s",
                                                         owner=owner)
        description = (f"RampedCircle(center={self._c}, radius={self.radius:g}, "
                       f"speed={self.speed:g}, ramp_time={self._T:g}, phase={self._phase:g}, "
                       f"dim={dim})")
        super().__init__(dim, 0.0, end, False, description)
        self._dim = dim
        self._yaw_offset = yaw_offset
        self._fixed = fixed.tolist()

    def _Eval3Inside(self, t):
        r, v, a, (theta, rate, acc) = self._Path(t)
        if self._dim == 2:
            return r, v, a
        yaw = theta + _HALF_PI + self._yaw_offset
        if self._dim == 3:
            return r + [yaw], v + [rate], a + [acc]
        return (r + self._fixed + [yaw], v + [0.0, 0.0, 0.0, rate], a + [0.0, 0.0, 0.0, acc])


class RampedPoseCircle(_RampedPath, PoseTrajectory):
    """:class:`RampedCircle`'s path as a pose for the task ``"pose_so3"`` (rows ``(p_d,
    Log R_d)``, rates ``(ṗ_d, ω_d)``: :class:`~mm_drake.trajectories.PoseTrajectory`): the
    position ``(c + R (cos θ, sin θ), z)`` and the orientation turned about the vertical with
    the path, ``R_d(t) = Rz(θ(t) − phase) R_0``, so ``ω_d = (0, 0, θ̇)`` and ``ω̇_d = (0, 0, θ̈)``.

    Args:
        center, radius, speed, ramp_time, phase, duration: as for :class:`RampedCircle`.
        z: the height held, m.
        orientation: R_0, the orientation at t = 0 (a RotationMatrix, RollPitchYaw or 3 × 3
            rotation matrix, rows).

    The ramp is a decision on t (two pieces), which straight-line generated code cannot hold:
    the rows are evaluated by :meth:`StackedRows` on floats directly.
    """

    def __init__(self, center: npt.ArrayLike, radius: float, speed: float, ramp_time: float, *,
                 z: float, orientation: npt.ArrayLike, phase: float = 0.0,
                 duration: float | None = None) -> None:
        owner = "RampedPoseCircle"
        self._SetPath(owner, center, radius, speed, ramp_time, phase)
        self._z = RealNumber("z", z, "m", owner=owner)
        self._R0 = RotationArgument(owner, "orientation", orientation)
        end = math.inf if duration is None else Positive("duration", duration, "s",
                                                         owner=owner)
        description = (f"RampedPoseCircle(center={self._c}, radius={self.radius:g}, "
                       f"speed={self.speed:g}, ramp_time={self._T:g}, phase={self._phase:g}, "
                       f"z={self._z:g})")
        super().__init__(6, 0.0, end, False, description)

    def _PoseInside(self, t, kind):
        if kind is not FLOAT:
            raise ValueError(f"{self!r}: the pose is evaluated on floats only (its ramp is a "
                             "decision on t)")
        r, v, a, (theta, rate, acc) = self._Path(float(t))
        turn = theta - self._phase
        c, s = math.cos(turn), math.sin(turn)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ self._R0
        return (r + [self._z], R.reshape(9).tolist(), v + [0.0], [0.0, 0.0, rate],
                a + [0.0], [0.0, 0.0, acc])

    def StackedRowsFunction(self) -> Callable[[Sequence[float]], list]:
        """:meth:`StackedRows` on floats (see the class docstring)."""
        return lambda t: self.StackedRows(t[0], FLOAT)


@dataclass(frozen=True)
class ComparisonScenario:
    """A circle driven from rest for the comparison of the ideal model and the twin: the
    trajectory, the robot's start (at rest) and the nominal accelerations of the end
    effector's path."""

    trajectory: RampedCircle | RampedPoseCircle
    q0: np.ndarray
    duration: float
    Kp: float
    Kd: float

    @property
    def nominal_accelerations(self) -> dict:
        return {"longitudinal": self.trajectory.peak_tangential_acceleration,
                "lateral": self.trajectory.lateral_acceleration}


def CircleScenario(robot: Robot, *, radius: float = 1.0, speed: float = 0.3,
                   ramp_time: float = 3.0, duration: float = 10.0,
                   arm_posture: npt.ArrayLike | None = None, Kp: float = 4.0,
                   Kd: float = 4.0) -> ComparisonScenario:
    """A :class:`RampedCircle` for ``robot``'s end effector, counter-clockwise about the origin,
    starting at angle 0, and q0: the arm at ``arm_posture`` (default all zeros) and the base
    placed, at rest, so that the end effector is on r_d(0) with the tangent yaw (the base's
    heading along the tangent); z, roll and pitch of a 6-D pose task are held where that
    posture puts them, and for ``"pose_so3"`` (a :class:`RampedPoseCircle`) z and the
    orientation at the start, turned about the vertical with the path."""
    model = robot.model
    n = model.num_positions()
    n_arm = model.chain.num_joints() - 3
    arm = np.zeros(n_arm) if arm_posture is None else FiniteVector(
        "arm_posture", arm_posture, n_arm, model.position_names()[3:3 + n_arm])
    q = np.zeros(n)
    q[3:3 + n_arm] = arm
    X_WE = model.CalcEndEffectorPose(q)
    p_BE = X_WE.translation()
    R = X_WE.rotation().matrix()
    yaw_BE = math.atan2(R[1, 0], R[0, 0])
    heading = _HALF_PI  # the tangent at angle 0
    dim = model.num_task_coordinates()
    if dim not in (2, 3, 6):
        raise ValueError(f"CircleScenario: the task of {robot.name!r} has p = {dim}; the circle "
                         "is for planar (2, 3) or pose (6) tasks")
    start = np.array([radius, 0.0])
    c, s = math.cos(heading), math.sin(heading)
    p_xy = np.array([c * p_BE[0] - s * p_BE[1], s * p_BE[0] + c * p_BE[1]])
    q[0:2] = start - p_xy
    q[2] = heading
    if model.task.rotation_rows:  # "pose_so3": the orientation at the start, turned with the path
        X_WE0 = model.CalcEndEffectorPose(q)
        trajectory = RampedPoseCircle([0.0, 0.0], radius, speed, ramp_time, duration=duration,
                                      z=float(X_WE0.translation()[2]),
                                      orientation=X_WE0.rotation())
    else:
        fixed = (0.0, 0.0, 0.0)
        if dim == 6:
            rpy = model.CalcPosture(q)
            fixed = (float(rpy[2]), float(rpy[3]), float(rpy[4]))
        trajectory = RampedCircle([0.0, 0.0], radius, speed, ramp_time, duration=duration,
                                  dim=dim, yaw_offset=yaw_BE, fixed=fixed)
    return ComparisonScenario(trajectory=trajectory, q0=q, duration=float(duration),
                              Kp=float(Kp), Kd=float(Kd))


#: The circle's own settings (:func:`CircleSettings`) for the presets that have them: the arm's
#: posture at the start, the controller's null-space term, the circle's radius (the pioneer's
#: arm straight ahead; TIAGo's arm folded in front of it, away from its joint limits and
#: singularities). Any other robot: the arm at its default run's start posture
#: (``mm_drake.scenarios.default.DefaultStartPosture``), ``"joint_limits"`` (with self-motion
#: damping alone a UR5 on the PMB-2 base drifts into its singularity within 3 s of the lap),
#: 1 m.
CIRCLE_SETTINGS = {
    "pioneer": {"arm_posture": None, "null_space": "manipulability", "radius": 1.0},
    "pioneer_cyton_5dof": {"arm_posture": None, "null_space": "manipulability", "radius": 1.0},
    "tiago": {"arm_posture": (0.15, 0.2, -0.3, -1.2, 1.8, -1.5, 0.8, 0.0),
              "null_space": "damping", "radius": 1.5},
}


def CircleSettings(spec: str, robot: Robot) -> dict:
    """The circle's settings for the robot ``spec`` names (``robot``, built from it):
    ``arm_posture`` (:func:`CircleScenario`'s), ``null_space`` (the controller's) and
    ``radius`` [m], from :data:`CIRCLE_SETTINGS` or the defaults it states."""
    settings = CIRCLE_SETTINGS.get(spec)
    if settings is None:
        from mm_drake.scenarios.default import DefaultStartPosture

        n_arm = robot.model.chain.num_joints() - 3
        settings = {"arm_posture": DefaultStartPosture(robot)[3:3 + n_arm],
                    "null_space": "joint_limits", "radius": 1.0}
    return dict(settings)


def ComparisonFromScenario(scenario: Scenario, robot: Robot, *, duration: float | None = None,
                           Kp: object = None, Kd: object = None,
                           where: str = "the scenario") -> tuple[Scenario, ComparisonScenario,
                                                                 dict]:
    """(the scenario as run, its :class:`ComparisonScenario`, the controller's options) of
    ``scenario``'s run on the wheel-level ``robot``: its trajectory, its start (q0 with the wheel
    angles at 0 where it gives the base-level q), its gains and null-space options; ``duration``,
    ``Kp``, ``Kd`` (None: the scenario's) replace its own. A start in motion (a nonzero eta0) is
    refused, naming ``where`` the scenario comes from."""
    model = robot.model
    n = model.num_positions()
    changes = {}
    if duration is not None:
        changes["duration"] = duration
    if Kp is not None or Kd is not None:
        Kp0, Kd0 = scenario.Gains()
        changes.update(Kp=Kp if Kp is not None else Kp0, Kd=Kd if Kd is not None else Kd0,
                       natural_frequency=None)
    if scenario.eta0 is not None and any(v != 0.0 for v in scenario.eta0):
        raise ValueError(f"{where}: compare-physics starts both runs at rest (the twin from the "
                         f"model's q0 with its wheels rolling at η0 = 0); the file's eta0 is "
                         f"{list(scenario.eta0)}")
    q0 = list(scenario.q0) if scenario.q0 is not None else None
    wheels = n - model.chain.num_joints()
    if q0 is not None and len(q0) == n - wheels:
        q0 += [0.0] * wheels  # the wheel angles, which the base-level q has not
    changes.update(q0=None if q0 is None else tuple(q0), eta0=None)
    scenario = replace(scenario, **changes)
    trajectory = scenario.MakeTrajectory(model)
    q0, _ = scenario.InitialState(model, trajectory)
    Kp, Kd = (np.asarray(k, dtype=float).tolist() for k in scenario.Gains())
    comparison = ComparisonScenario(trajectory=trajectory, q0=q0, duration=scenario.duration,
                                    Kp=Kp, Kd=Kd)
    options = {"law_options": scenario.LawOptions()}
    if scenario.controller_mass_scale != 1.0:
        options["controller_dynamics"] = robot.MakeDynamics(
            mass_scale=scenario.controller_mass_scale)
    return scenario, comparison, options
