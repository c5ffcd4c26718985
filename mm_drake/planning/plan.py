"""A plan: the knots a planner found and what the rest of mm_drake takes from them.

A :class:`Plan` holds, at N knots t_k, the state (q_k, η_k), its derivative (q̇_k = S(q_k) η_k,
η̇_k) and the actuator forces τ_k, with the goal, the options, the solver's attempts and the
constraint violations measured. From them:

- :meth:`Plan.StateTrajectory`: x(t) = (q, η) as Drake's ``PiecewisePolynomial.CubicHermite``
  through (x_k, ẋ_k): exactly the polynomial the transcription collocates
  (``mm_drake.planning.transcription``);
- :meth:`Plan.TorqueTrajectory`: τ(t), linear between knots (the transcription's first-order
  hold), a feed-forward for the plant's ``tau`` port (``TrajectorySource``);
- :meth:`Plan.PostureTrajectory`: the task posture r_d(t) the controllers take
  (``BuildClosedLoop``, ``BuildContactClosedLoop``): a :class:`PlanPoseTrajectory` (a
  ``PoseTrajectory``: rows (p, Log R), (ṗ, ω), (p̈, ω̇)) for the task ``"pose_so3"``, a
  :class:`PlanPostureTrajectory` for the others. Its rows are the robot's own kinematics at the
  plan's state: r = f(q(t)), ṙ = B(q) η(t), r̈ = B(q) η̇(t) + Ḃη, so they are derivatives of
  one another to the transcription's accuracy between knots (exactly at the knots and the
  collocation points, where q̇ = S(q) η holds); it holds its end after the plan (the plan ends
  at rest when its goal asks for rest).

A kinematic plan (``PlanOptions(dynamics="kinematic")``) has no forces of its own: its τ_k are
eq. 9's at the knots (``ReducedDynamics.CalcInverseDynamicsTorque`` at (q_k, η_k, η̇_k)), a
feed-forward and a check of the efforts it would take, not a limit it kept
(``tau_source = "inverse_dynamics"``).

Files: :meth:`Plan.Save` / :func:`LoadPlan` (TOML or YAML through :mod:`mm_drake.files`): the
robot's name (a preset or a robot file) and options, the model's coordinate names (checked on
loading), the knots, the goal, the options, the scene and the solver's report.

Units: SI (s, m, rad, m/s, rad/s, N, N m).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial

from mm_drake.files import DataFile, WriteDataFile, WrongField
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.kinematics.so3 import ExpSO3
from mm_drake.planning.problem import GoalFromDict, PlanOptions
from mm_drake.trajectories import DesiredTrajectory, PoseTrajectory

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene

__all__ = ["LoadPlan", "PLAN_FILE_KIND", "Plan", "PlanPoseTrajectory",
           "PlanPostureTrajectory"]

#: The ``kind`` field of a plan file.
PLAN_FILE_KIND = "mm_drake plan"


@dataclass
class Plan:
    """The knots of a plan and what they give (see the module docstring).

    Attributes:
        robot: the robot planned for.
        times: (N,) knot times [s], from 0.
        q, eta: (N, n), (N, m) the state at the knots.
        qdot, etadot: (N, n), (N, m) its derivative at the knots (q̇ = S(q) η).
        tau: (N, m) the actuator forces at the knots.
        tau_source: ``"decision"`` (the reduced dynamics' input) or ``"inverse_dynamics"``
            (a kinematic plan's eq. 9 torques).
        goal, options: what was asked (``EndEffectorGoal`` or ``BaseGoal``, ``PlanOptions``).
        scene: the scene planned in (or None).
        attempts: the solver runs (``transcription.SolveAttempt``), the last the one kept.
        violations: ``{"knots": {group: largest violation}, "between": {group: ...}}``: the
            program's constraints at the solution (``knots``: every row the solver saw, the
            collocation points' included) and, at ``options.check_samples`` points inside each
            interval, the speeds, joint limits, efforts, friction and distances of the
            interpolated plan (``between``), in each constraint's units (m/s or rad/s, m or
            rad, N or N m, m; friction: the pyramid's largest row, N).
        robot_spec, robot_options: the robot's name for files (a preset or a robot file) and
            its options; None when the plan was made from a Robot object alone (then
            :meth:`Save` needs them).
        solve_time: the solver's wall time [s], every attempt's.
        via: the via-poses asked for, ``(fraction of the duration, goal)`` pairs.
    """

    robot: Robot
    times: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    qdot: np.ndarray
    etadot: np.ndarray
    tau: np.ndarray
    tau_source: str
    goal: object
    options: PlanOptions
    scene: Scene | None = None
    attempts: tuple = ()
    violations: dict = field(default_factory=dict)
    robot_spec: str | None = None
    robot_options: dict = field(default_factory=dict)
    solve_time: float = 0.0
    via: tuple = ()

    # ---- what it is ----------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """T [s]."""
        return float(self.times[-1])

    @property
    def num_knots(self) -> int:
        return len(self.times)

    @property
    def num_variables(self) -> int:
        """The transcription's decision variables: the time step h and, per knot, the state
        (q, η) and the input (τ or η̇): 1 + N (n + 2 m)."""
        model = self.robot.model
        return 1 + self.num_knots * (model.num_positions() + 2 * model.num_actuators())

    @property
    def status(self) -> str:
        """The kept attempt's status (Drake's ``SolutionResult`` name)."""
        return self.attempts[-1].status if self.attempts else "unknown"

    def MaxViolation(self) -> float:
        """The largest violation over every group, at the knots and between them."""
        values = [v for part in self.violations.values() for v in part.values()]
        return max(values, default=0.0)

    def __repr__(self):
        return (f"Plan({self.robot.name!r}, {self.options.dynamics}, {self.num_knots} knots, "
                f"T = {self.duration:.4g} s, {self.status}, largest violation "
                f"{self.MaxViolation():.2g})")

    # ---- trajectories ------------------------------------------------------------------------
    def StateTrajectory(self) -> PiecewisePolynomial:
        """x(t) = (q, η) (n + m rows): the cubic Hermite polynomial through (x_k, ẋ_k)."""
        X = np.hstack([self.q, self.eta]).T
        Xdot = np.hstack([self.qdot, self.etadot]).T
        return PiecewisePolynomial.CubicHermite(self.times, X, Xdot)

    def TorqueTrajectory(self) -> PiecewisePolynomial:
        """τ(t) (m rows): linear between the knots (held by Drake's polynomial outside)."""
        return PiecewisePolynomial.FirstOrderHold(self.times, self.tau.T)

    def PostureTrajectory(self, *, hold: bool = True) -> DesiredTrajectory:
        """The task posture r_d(t) for the controllers (see the module docstring): a
        :class:`PlanPoseTrajectory` for ``"pose_so3"``, else a :class:`PlanPostureTrajectory`;
        ``hold``: hold the end (and the start before 0)."""
        cls = (PlanPoseTrajectory if self.robot.model.task.name == "pose_so3"
               else PlanPostureTrajectory)
        return cls(self, hold=hold)

    def State(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, η, η̇) at time t (within [0, T])."""
        return _StateAt(self, self.StateTrajectory(), t)

    def Sample(self, per_interval: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, X, τ) at ``per_interval`` evenly spaced points inside each interval (the
        knots excluded): the interpolated plan where the checks between knots look."""
        x = self.StateTrajectory()
        u = self.TorqueTrajectory()
        times = []
        for k in range(self.num_knots - 1):
            t0, t1 = self.times[k], self.times[k + 1]
            times += list(t0 + (t1 - t0) * (np.arange(1, per_interval + 1) /
                                            (per_interval + 1)))
        times = np.array(times)
        X = np.array([x.value(t)[:, 0] for t in times])
        U = np.array([u.value(t)[:, 0] for t in times])
        return times, X, U

    # ---- files ---------------------------------------------------------------------------
    def AsDict(self, folder: str | os.PathLike[str] | None = None) -> dict:
        """The plan as a file's data (see the module docstring)."""
        model = self.robot.model
        if self.robot_spec is None:
            raise ValueError(
                "Plan.Save: the plan does not know its robot's name (it was made from a Robot "
                "object); give robot='<preset or robot file>' (and robot_options) to Save, or "
                "plan with PlanTrajectory(..., robot_spec=...)")
        data = {
            "kind": PLAN_FILE_KIND,
            "robot": self.robot_spec,
            "robot_options": dict(self.robot_options),
            "robot_name": self.robot.name,
            "position_names": list(model.position_names()),
            "actuator_names": list(model.actuator_velocity_names()),
            "dynamics": self.options.dynamics,
            "tau_source": self.tau_source,
            "times": self.times,
            "q": self.q,
            "eta": self.eta,
            "qdot": self.qdot,
            "etadot": self.etadot,
            "tau": self.tau,
            "goal": {k: ("none" if v is None else v) for k, v in self.goal.AsDict().items()},
            "options": {k: ("none" if v is None else v)
                        for k, v in self.options.AsDict().items()},
            "via": [{"at": float(fraction),
                     "goal": {k: ("none" if v is None else v) for k, v in g.AsDict().items()}}
                    for fraction, g in self.via],
            "solve_time": float(self.solve_time),
            "attempts": [{"solver": a.solver, "status": a.status,
                          "code": -1 if a.code is None else a.code,
                          "max_violation": float(a.max_violation),
                          "worst_group": a.worst_group, "seconds": float(a.seconds),
                          "success": bool(a.success)} for a in self.attempts],
            "violations": {part: {g: float(v) for g, v in groups.items()}
                           for part, groups in self.violations.items()},
        }
        if data["options"].get("friction") not in (None, "none"):
            data["options"]["friction"] = {k: ("none" if v is None else v)
                                           for k, v in data["options"]["friction"].items()}
        if self.scene is not None:
            data["scene"] = self.scene.AsDict(folder)
        return data

    def Save(self, path: str | os.PathLike[str], *, robot: str | None = None,
             robot_options: dict | None = None) -> Path:
        """Writes the plan as TOML or YAML (by ``path``'s ending); ``robot`` and
        ``robot_options`` name the robot for :func:`LoadPlan` if the plan does not know them
        (:attr:`robot_spec`). Returns the path."""
        if robot is not None:
            self.robot_spec = robot
            self.robot_options = dict(robot_options or {})
        file = Path(path).expanduser()
        return WriteDataFile(file, self.AsDict(file.resolve().parent), "plan file",
                             header=(f"mm_drake plan for {self.robot.name}: "
                                     f"{self.num_knots} knots, T = {self.duration:.6g} s, "
                                     f"{self.options.dynamics} dynamics, {self.status}; SI "
                                     "units (s, m, rad, N, N m)"))


def LoadPlan(path: str | os.PathLike[str], robot: Robot | None = None) -> Plan:
    """The plan of a plan file (:meth:`Plan.Save`). ``robot``: the robot to attach (checked
    against the file's coordinate names); default: made from the file's ``robot`` and
    ``robot_options``.

    Raises:
        ValueError: naming the file and the field: not a plan file, a missing or malformed
            field, knots of the wrong shape, a robot whose coordinates are not the file's.
    """
    file = DataFile.Read(path, "plan file")
    data, where = file.data, file.where
    if data.get("kind") != PLAN_FILE_KIND:
        raise WrongField(where, "kind", repr(PLAN_FILE_KIND), data.get("kind"))
    for name in ("robot", "times", "q", "eta", "qdot", "etadot", "tau", "goal", "options"):
        if name not in data:
            raise ValueError(f"{where}: the field {name!r} is missing")
    if robot is None:
        from mm_drake.robots import MakeRobot

        options = data.get("robot_options", {})
        if not isinstance(options, dict):
            raise WrongField(where, "robot_options", "a table", options)
        try:
            robot = MakeRobot(data["robot"], **options)
        except (ValueError, TypeError) as err:
            raise ValueError(f"{where}: robot: {err}") from None
    model = robot.model
    for field_name, names in (("position_names", model.position_names()),
                              ("actuator_names", model.actuator_velocity_names())):
        if field_name in data and list(data[field_name]) != list(names):
            raise ValueError(f"{where}: the plan's {field_name} {list(data[field_name])} are not "
                             f"the robot {robot.name!r}'s {list(names)}")
    times = _Array(data, "times", where, 1)
    N = times.size
    n, m = model.num_positions(), model.num_actuators()
    arrays = {name: _Array(data, name, where, 2, (N, size)) for name, size in
              (("q", n), ("eta", m), ("qdot", n), ("etadot", m), ("tau", m))}
    if N < 2 or np.any(np.diff(times) <= 0.0):
        raise ValueError(f"{where}: times must be at least 2 increasing numbers; got "
                         f"{times.tolist()}")
    goal = GoalFromDict(data["goal"], f"{where}: goal")
    via_data = data.get("via", [])
    if not isinstance(via_data, list):
        raise WrongField(where, "via", "a list of tables {at, goal}", via_data)
    via = []
    for i, entry in enumerate(via_data):
        if not (isinstance(entry, dict) and set(entry) == {"at", "goal"}):
            raise WrongField(where, f"via[{i}]", "a table with 'at' and 'goal'", entry)
        at = entry["at"]
        if isinstance(at, bool) or not isinstance(at, (int, float)) or not 0.0 < at < 1.0:
            raise WrongField(where, f"via[{i}].at", "a number in (0, 1)", at)
        via.append((float(at), GoalFromDict(entry["goal"], f"{where}: via[{i}].goal")))
    options = PlanOptions.FromDict(data["options"], f"{where}: options")
    scene = None
    if "scene" in data:
        from mm_drake.scene.scene import SceneFromDataFile

        scene = SceneFromDataFile(DataFile(data["scene"], f"{where}: scene", file.folder))
    from mm_drake.planning.transcription import SolveAttempt

    attempts = tuple(SolveAttempt(a["solver"], a["status"], None if a["code"] == -1
                                  else int(a["code"]), float(a["max_violation"]),
                                  a["worst_group"], float(a["seconds"]), bool(a["success"]))
                     for a in data.get("attempts", []))
    violations = {part: {g: float(v) for g, v in groups.items()}
                  for part, groups in data.get("violations", {}).items()}
    return Plan(robot, times, arrays["q"], arrays["eta"], arrays["qdot"], arrays["etadot"],
                arrays["tau"], str(data.get("tau_source", "decision")), goal, options, scene,
                attempts, violations, str(data["robot"]), dict(data.get("robot_options", {})),
                float(data.get("solve_time", 0.0)), tuple(via))


def _Array(data, name, where, ndim, shape=None):
    try:
        value = np.array(data[name], dtype=float)
    except (TypeError, ValueError):
        raise WrongField(where, name, "an array of numbers", data[name]) from None
    if value.ndim != ndim or (shape is not None and value.shape != shape) or \
            not np.all(np.isfinite(value)):
        expected = f"shape {shape}" if shape is not None else f"{ndim} dimension(s)"
        raise ValueError(f"{where}: field {name!r} must be finite numbers of {expected}; got "
                         f"shape {value.shape}")
    return value


# ---- the plan as a desired posture -------------------------------------------------------------


def _StateAt(plan, spline, t):
    n = plan.robot.model.num_positions()
    x = spline.value(t)[:, 0]
    xd = spline.EvalDerivative(t, 1)[:, 0]
    return x[:n], x[n:], xd[n:]


def _Rows(plan, spline, kinematics, t):
    """[r, B η, B η̇ + Ḃη] (3p floats) at the plan's state at t."""
    q, eta, etadot = _StateAt(plan, spline, t)
    p = plan.robot.model.num_task_coordinates()
    m = len(eta)
    r, B, Bdot_eta = kinematics(q.tolist(), eta.tolist())
    B = np.array(B).reshape(p, m)
    return [*r, *(B @ eta), *(B @ etadot + np.array(Bdot_eta))]


class PlanPostureTrajectory(DesiredTrajectory):
    """A plan's task posture r_d(t) = f(q(t)) with ṙ_d = B η and r̈_d = B η̇ + Ḃη at the plan's
    state (see the module docstring), for tasks other than ``"pose_so3"``; ``hold`` holds the
    start before 0 and the end after T (with zero rates)."""

    def __init__(self, plan: Plan, *, hold: bool = True) -> None:
        p = plan.robot.model.num_task_coordinates()
        super().__init__(p, float(plan.times[0]), float(plan.times[-1]), hold,
                         f"PlanPostureTrajectory({plan.robot.name!r}, T={plan.duration:.6g} s, "
                         f"{plan.num_knots} knots, hold={bool(hold)})")
        self._plan = plan
        self._spline = plan.StateTrajectory()
        self._kinematics = plan.robot.model.TaskKinematicsFunction()

    def _Eval3Inside(self, t):
        v = _Rows(self._plan, self._spline, self._kinematics, t)
        p = self._rows
        return v[:p], v[p:2 * p], v[2 * p:]

    def _HigherInside(self, t, n):
        raise ValueError(f"{self!r}: derivatives of order {n} > 2 are not given (the plan's "
                         "state is a cubic between knots)")


class PlanPoseTrajectory(PoseTrajectory):
    """A plan's end-effector pose for the task ``"pose_so3"`` (a ``PoseTrajectory``: rows
    (p, Log R), (ṗ, ω), (p̈, ω̇)), from the robot's kinematics at the plan's state: (ṗ, ω) =
    B η, (p̈, ω̇) = B η̇ + Ḃη (see the module docstring). Evaluated on floats (the state is a
    spline: no generated code)."""

    def __init__(self, plan: Plan, *, hold: bool = True) -> None:
        super().__init__(6, float(plan.times[0]), float(plan.times[-1]), hold,
                         f"PlanPoseTrajectory({plan.robot.name!r}, T={plan.duration:.6g} s, "
                         f"{plan.num_knots} knots, hold={bool(hold)})")
        self._plan = plan
        self._spline = plan.StateTrajectory()
        self._kinematics = plan.robot.model.TaskKinematicsFunction()

    def StackedRowsFunction(self) -> Callable[[Sequence[float]], list]:
        """The rows at a float time (``f((t,)) -> 18 floats``), from the plan's state."""
        return lambda t: _Rows(self._plan, self._spline, self._kinematics, float(t[0]))

    def _PoseInside(self, t, kind):
        if kind is not FLOAT:
            raise ValueError(f"{self!r}: the pose is evaluated on floats only (the plan's "
                             "state is a spline)")
        v = _Rows(self._plan, self._spline, self._kinematics, float(t))
        R = ExpSO3(v[3:6], FLOAT)
        return v[0:3], list(R), v[6:9], v[9:12], v[12:15], v[15:18]

    def CalcPose(self, t: float) -> RigidTransform:
        """X_WE of the plan's state at t (held at the ends)."""
        t, _ = self._Resolve(t)
        q = _StateAt(self._plan, self._spline, t)[0]
        X = self._plan.robot.model.CalcEndEffectorPose(q)
        return RigidTransform(RotationMatrix(X.rotation().matrix()), X.translation())

    def _HigherInside(self, t, n):
        raise ValueError(f"{self!r}: derivatives of order {n} > 2 are not given (the plan's "
                         "state is a cubic between knots)")
