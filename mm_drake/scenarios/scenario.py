"""A closed-loop run as data: which robot, which desired trajectory, which gains and options,
where it starts, how it is integrated and for how long.

A :class:`Scenario` holds only plain values (strings, numbers, tuples, dicts of them): it
pickles, so a worker process builds its own robot, diagram and simulator from it (Drake systems
do not pickle), and the same description drives a script, a notebook, a test and a worker on
another machine. It loads from and saves to a TOML or YAML file (:func:`LoadScenario`,
:meth:`Scenario.Save`; ``mm-drake simulate --scenario FILE`` runs one)::

    scenario = Scenario(robot="pioneer", duration=5.0, q0=(0.9, -0.4, 1.45, 0.25, -0.25))
    result = scenario.Run()          # a SimulationResult
    scenario.Save("run.yaml")        # and LoadScenario("run.yaml") == scenario

A TOML scenario file (every field optional; the defaults are the class's)::

    robot = "pioneer"
    natural_frequency = 2.0          # K_p = ω_n² I, K_d = 2 ζ ω_n I (ζ = damping_ratio = 1)
    controller_mass_scale = 1.2      # the controller's masses and inertias 20 % too large
    q0 = [0.9, -0.4, 1.45, 0.25, -0.25]
    duration = 20.0

    [trajectory]
    kind = "circle"
    center = [0.0, 0.0]
    radius = 1.0
    period = 20.0
    heading = "tangent"

Trajectories are named by ``kind`` (``"circle"``, ``"lemniscate"``, ``"point_to_point"``,
``"waypoints"``, ``"constant"``, and for the task ``"pose_so3"`` ``"pose_circle"`` and
``"pose_point_to_point"``, rotations as nested tuples of rows) with the keyword arguments of the
class in :mod:`mm_drake.trajectories`; ``"filtered_targets"`` is a teleoperated target's filtered
reference (:class:`mm_drake.reference_filter.FilteredTargets`, what ``mm-drake teleop`` saves to
replay a session); ``"plan"`` is a plan file's task posture (``file``, relative to the scenario
file's folder; :func:`PlanFileTrajectory`, what ``mm-drake plan --track`` runs); the
scenario's duration is passed on unless given.

``relative = true`` places the trajectory at the robot's start: its postures are offsets from
where q0 puts the end effector (q0 itself, also when ``initial_task_error`` is given):

- ``point_to_point``, ``waypoints``, ``constant``: the postures (``r0``/``r1``, ``points``,
  ``r``) are offsets added to the posture r(q0), coordinate by coordinate (m, rad); for a task
  with rotation rows (``"pose_so3"``) a ``constant``'s rotation entries are a rotation vector
  composed in E's frame, as below, not added to Log(R_WE);
- ``pose_point_to_point``: ``X0`` and ``X1`` are offset poses ``(Δp, R_Δ)`` (a position [m]
  and a rotation, nested rows), each standing for the pose ``(p_WE(q0) + Δp, R_WE(q0) R_Δ)``:
  Δp in the world frame W, R_Δ in the end effector's frame E at q0; ``X0`` may be left out
  (default: no offset, the move starts at X_WE(q0));
- ``pose_circle``: ``center`` is an offset [m] in W from p_WE(q0) (default
  ``−radius (cos phase, sin phase, 0)``: the circle passes through p_WE(q0) at t0), and
  ``orientation`` is R_Δ in E's frame (default the identity): the circle's R_0 is chosen so
  that R_d(t0) = R_WE(q0) R_Δ, i.e. R_0 = Rz(phase + π/2)ᵀ R_WE(q0) R_Δ (the nod is 0 at t0).
  With both defaults the desired pose starts exactly at X_WE(q0).

Where the run starts: ``q0`` (None: q = 0) and ``eta0`` (None: at rest). With
``initial_task_error`` r̃₀ (p numbers, m and rad), q0 is only the seed of a Gauss-Newton search
(minimum-norm steps on the error's Jacobian, by AutoDiffXd) for the configuration whose task
error at t = 0 is r̃₀: the error the control law drives to zero, r_d(0) − r(q0) with angles
wrapped, and for ``"pose_so3"`` (p_d − p_WE, Log(R_d R_WEᵀ)) (position, then rotation vector).

The limits of the robot's description (``limits``, one of ``mm_drake.robots.limits.LIMIT_MODES``,
passed to ``Simulate``): by default (``"default"``) a start outside the joint limits is refused
— q0 itself, or the configuration the search found for ``initial_task_error`` — with a
``LimitError`` (a ValueError) naming the joint, its value and its limits, and a run that
crosses a position, effort, speed or support limit warns; ``"warn"`` accepts such a start with
a ``LimitWarning``, ``"error"`` also makes a crossing during the run an error, ``"ignore"``
says nothing (the result's ``limits`` report is made in every mode).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from mm_drake import trajectories as _trajectories
from mm_drake.control.task_space import (
    DEFAULT_MANIPULABILITY_GAIN,
    DEFAULT_NULL_SPACE,
    DEFAULT_NULL_SPACE_DAMPING,
    LawOptions,
)
from mm_drake.files import (
    NONE_TEXT,
    AsNumber,
    DataFile,
    IsNumber,
    TypeName,
    UnknownField,
    WriteDataFile,
    WrongField,
)
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.kinematics.so3 import ExpSO3, LogSO3
from mm_drake.reference_filter import FilteredTargets
from mm_drake.validation import CheckedKeywords, FiniteVector, NonNegative, Positive, RealNumber

if TYPE_CHECKING:
    from mm_drake.control.qp import QpOptions
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import Scene
    from mm_drake.systems.closed_loop import ClosedLoop, SimulationResult
    from mm_drake.trajectories import DesiredTrajectory

__all__ = ["CONTROLLER_OPTIONS", "DEFAULT_NATURAL_FREQUENCY", "LoadScenario",
           "PlanFileTrajectory", "RELATIVE_KINDS", "SCENARIO_FIELDS", "Scenario",
           "ScenarioFromDict", "TRAJECTORY_KINDS"]


def PlanFileTrajectory(file: str, hold: bool = True) -> DesiredTrajectory:
    """The task posture of the plan in a plan file (the trajectory kind ``"plan"``):
    ``mm_drake.planning.LoadPlan(file).PostureTrajectory(hold=hold)``, the plan's own
    kinematics at its state; ``hold`` holds its end after its duration."""
    from mm_drake.planning import LoadPlan

    return LoadPlan(file).PostureTrajectory(hold=hold)


#: Trajectory kinds a scenario may name, and their classes.
TRAJECTORY_KINDS = {
    "circle": _trajectories.Circle,
    "lemniscate": _trajectories.Lemniscate,
    "point_to_point": _trajectories.PointToPoint,
    "waypoints": _trajectories.Waypoints,
    "constant": _trajectories.Constant,
    "pose_circle": _trajectories.PoseCircle,
    "pose_point_to_point": _trajectories.PosePointToPoint,
    "filtered_targets": FilteredTargets,
    "plan": PlanFileTrajectory,
}

_DURATION_KINDS = ("circle", "lemniscate", "constant", "pose_circle", "filtered_targets")
#: The keys of each kind's postures that ``relative = true`` shifts by r(q0).
_RELATIVE_KEYS = {"point_to_point": ("r0", "r1"), "waypoints": ("points",), "constant": ("r",)}
#: The pose kinds' keys that ``relative = true`` reads as offsets from X_WE(q0).
_RELATIVE_POSE_KEYS = {"pose_point_to_point": ("X0", "X1"),
                       "pose_circle": ("center", "orientation")}
#: The kinds a trajectory may be ``relative`` for.
RELATIVE_KINDS = (*_RELATIVE_KEYS, *_RELATIVE_POSE_KEYS)

#: The law's options that are a scenario's own fields.
_LAW_FIELDS = ("null_space", "null_space_damping", "manipulability_gain")
#: Options a scenario's ``controller_options`` may hold: the law's other options
#: (``mm_drake.control.task_space.LawOptions``).
CONTROLLER_OPTIONS = tuple(name for name in LawOptions.Names() if name not in _LAW_FIELDS)

#: ω_n [rad/s] of the gains when neither Kp/Kd nor natural_frequency is given: the paper
#: example's (K_p = 4, K_d = 4, critically damped).
DEFAULT_NATURAL_FREQUENCY = 2.0

# Initial-configuration search: converged when every |r̃ − r̃₀| entry is below this (m, rad).
_INITIAL_POSTURE_TOLERANCE = 1e-10
_INITIAL_POSTURE_ITERATIONS = 50


def _Thawed(value):
    """Tuples back to lists and dicts copied, recursively (what a QpOptions reads)."""
    if isinstance(value, dict):
        return {k: _Thawed(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_Thawed(v) for v in value]
    return value


def _Circle():
    return {"kind": "circle", "center": (0.0, 0.0), "radius": 1.0, "period": 20.0,
            "heading": "tangent"}


def _Frozen(value):
    """Lists and arrays as tuples, recursively (dicts kept): a scenario loaded from a file
    equals the one written."""
    if isinstance(value, dict):
        return {k: _Frozen(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return tuple(_Frozen(v) for v in value)
    if isinstance(value, np.ndarray):
        return _Frozen(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


_FLOAT_FIELDS = ("natural_frequency", "damping_ratio", "null_space_damping",
                 "manipulability_gain", "controller_mass_scale", "accuracy", "duration",
                 "log_period")


@CheckedKeywords
@dataclass(frozen=True)
class Scenario:
    """One closed-loop run (see the module docstring).

    Fields: ``robot`` (a preset name, e.g. ``"pioneer"``, or a robot file), ``robot_options``
    (keyword arguments of the preset, e.g. ``{"task": "position_xy"}``), ``trajectory`` (a dict
    with ``kind`` and the class's arguments), the gains: ``Kp`` and ``Kd`` (a number, p numbers
    or a p × p nested tuple; both or neither) or ``natural_frequency`` ω_n [rad/s] and
    ``damping_ratio`` ζ (K_p = ω_n² I, K_d = 2 ζ ω_n I; with neither, ω_n =
    :data:`DEFAULT_NATURAL_FREQUENCY`), the null-space options, ``controller_mass_scale`` (the
    controller's model of every mass and inertia relative to the plant's: 1.0 is a perfect
    model), ``q0`` and ``eta0`` (None: at rest at q = 0), ``initial_task_error`` (None, or the
    posture error r̃(0) to start from; q0 is then the search's seed), ``integrator``,
    ``accuracy``, ``duration`` [s], ``log_period`` [s] (None: no loggers), ``desired_input``
    and ``controller_options`` (more keywords of ``TaskSpaceController``, from
    :data:`CONTROLLER_OPTIONS`, e.g. the ``"joint_limits"`` null space's ``limit_gain``),
    ``limits`` (what is done about the limits of the robot's description: ``"default"``,
    ``"error"``, ``"warn"`` or ``"ignore"``; see the module docstring), ``controller``
    (``"analytic"``, eqs. 9-11, or ``"qp"``, the whole-body QP that keeps the robot's limits:
    ``BuildClosedLoop``'s), ``control_period`` [s] (a sampled controller's period; None: the
    continuous analytic law, or the QP's default 1 ms), ``qp`` (the QP's options,
    ``mm_drake.control.qp.QpOptions`` as a table, e.g. ``{"friction": {"mu": 0.5}}``) and
    ``scene`` (a scene file whose obstacles the QP keeps its distance from; relative to the
    scenario file's folder).
    """

    robot: str = "pioneer"
    robot_options: dict = field(default_factory=dict)
    trajectory: dict = field(default_factory=_Circle)
    Kp: object = None
    Kd: object = None
    natural_frequency: float | None = None
    damping_ratio: float = 1.0
    null_space: str = DEFAULT_NULL_SPACE
    null_space_damping: float = DEFAULT_NULL_SPACE_DAMPING
    manipulability_gain: float = DEFAULT_MANIPULABILITY_GAIN
    controller_mass_scale: float = 1.0
    q0: tuple | None = None
    eta0: tuple | None = None
    initial_task_error: tuple | None = None
    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    duration: float = 20.0
    log_period: float | None = 0.01
    desired_input: str = "stacked"
    controller_options: dict = field(default_factory=dict)
    limits: str = "default"
    controller: str = "analytic"
    control_period: float | None = None
    qp: dict = field(default_factory=dict)
    scene: str | None = None

    def __post_init__(self):
        for f in fields(self):
            value = _Frozen(getattr(self, f.name))
            if f.name in _FLOAT_FIELDS and value is not None and not isinstance(value, bool):
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    pass  # the checks below name the field
            object.__setattr__(self, f.name, value)
        Positive("duration", self.duration, "s", owner="Scenario")
        Positive("accuracy", self.accuracy, owner="Scenario")
        Positive("controller_mass_scale", self.controller_mass_scale, owner="Scenario")
        NonNegative("null_space_damping", self.null_space_damping, "1/s", owner="Scenario")
        Positive("damping_ratio", self.damping_ratio, owner="Scenario")
        from mm_drake.robots.limits import CheckLimitMode

        CheckLimitMode(self.limits, owner="Scenario")
        if self.log_period is not None:
            Positive("log_period", self.log_period, "s", owner="Scenario")
        from mm_drake.systems.closed_loop import CONTROLLERS

        if self.controller not in CONTROLLERS:
            raise ValueError(f"Scenario: controller must be one of {list(CONTROLLERS)}; got "
                             f"{self.controller!r}")
        if self.control_period is not None:
            Positive("control_period", self.control_period, "s", owner="Scenario")
        if not isinstance(self.qp, dict):
            raise ValueError(f"Scenario: qp must be a table of QP options; got {self.qp!r}")
        if self.controller != "qp" and (self.qp or self.scene is not None):
            raise ValueError("Scenario: qp options and a scene are for controller = 'qp'; got "
                             f"controller = {self.controller!r}")
        if self.qp:
            self.QpOptions()  # refuses unknown or bad options, naming them
        if self.scene is not None and (not isinstance(self.scene, str) or not self.scene):
            raise ValueError(f"Scenario: scene must be a scene file's path; got {self.scene!r}")
        unknown = sorted(set(self.controller_options) - set(CONTROLLER_OPTIONS)) if isinstance(
            self.controller_options, dict) else None
        if unknown is None or unknown:
            raise ValueError(
                f"Scenario: controller_options must be a dict with keys from "
                f"{list(CONTROLLER_OPTIONS)} (the other controller settings are the scenario's "
                f"own fields); got {self.controller_options!r}")
        try:
            self.LawOptions()
        except ValueError as error:
            raise ValueError(f"Scenario: {error}") from None
        if self.natural_frequency is not None:
            Positive("natural_frequency", self.natural_frequency, "rad/s", owner="Scenario")
            if self.Kp is not None or self.Kd is not None:
                raise ValueError(
                    "Scenario: give the gains either as Kp and Kd or as natural_frequency (and "
                    f"damping_ratio), not both; got Kp={self.Kp!r}, Kd={self.Kd!r}, "
                    f"natural_frequency={self.natural_frequency!r}")
        if (self.Kp is None) != (self.Kd is None):
            raise ValueError(f"Scenario: give both Kp and Kd, or neither (then K_p = ω_n² I, "
                             f"K_d = 2 ζ ω_n I); got Kp={self.Kp!r}, Kd={self.Kd!r}")
        for name in ("q0", "eta0", "initial_task_error"):
            value = getattr(self, name)
            if value is not None:
                FiniteVector(name, value, owner="Scenario")
        if not isinstance(self.robot_options, dict):
            raise ValueError(f"Scenario: robot_options must be a dict of the robot's options; "
                             f"got {self.robot_options!r}")
        kind = self.trajectory.get("kind") if isinstance(self.trajectory, dict) else None
        if kind not in TRAJECTORY_KINDS:
            raise ValueError(
                f"Scenario: trajectory must be a dict whose 'kind' is one of "
                f"{sorted(TRAJECTORY_KINDS)}; got {self.trajectory!r}")
        relative = self.trajectory.get("relative", False)
        if not isinstance(relative, (bool, np.bool_)):
            raise ValueError(f"Scenario: trajectory 'relative' must be true or false; got "
                             f"{relative!r}")
        if relative and kind not in RELATIVE_KINDS:
            raise ValueError(f"Scenario: trajectory 'relative' applies to the kinds "
                             f"{sorted(RELATIVE_KINDS)}; got kind {kind!r}")

    def AsDict(self) -> dict:
        """The fields as plain data."""
        return asdict(self)

    def LawOptions(self) -> LawOptions:
        """The control law's options (``mm_drake.control.task_space.LawOptions``): the
        scenario's ``null_space``, ``null_space_damping``, ``manipulability_gain`` and its
        ``controller_options``."""
        return LawOptions(**{name: getattr(self, name) for name in _LAW_FIELDS},
                          **_Thawed(self.controller_options))

    def QpOptions(self) -> QpOptions:
        """The QP's options (``mm_drake.control.qp.QpOptions``) the ``qp`` field describes, with
        the scenario's ``control_period`` as its period where given."""
        from mm_drake.control.qp import QpOptions

        data = _Thawed(self.qp)
        if self.control_period is not None:
            if "period" in data and data["period"] != self.control_period:
                raise ValueError(f"Scenario: qp.period {data['period']!r} s and control_period "
                                 f"{self.control_period!r} s differ; give one of them")
            data["period"] = self.control_period
        return QpOptions.FromDict(data, where="Scenario: qp")

    def MakeScene(self) -> Scene | None:
        """The ``mm_drake.scene.Scene`` of the ``scene`` file (None without one)."""
        if self.scene is None:
            return None
        from mm_drake.scene import LoadScene

        return LoadScene(self.scene)

    def Gains(self) -> tuple:
        """(K_p, K_d) as given, or from ω_n and ζ: (ω_n², 2 ζ ω_n) (numbers, times I)."""
        if self.Kp is not None:
            return self.Kp, self.Kd
        omega = (DEFAULT_NATURAL_FREQUENCY if self.natural_frequency is None
                 else self.natural_frequency)
        return omega * omega, 2.0 * self.damping_ratio * omega

    # ---- files ----------------------------------------------------------------------------
    def Save(self, path: str | os.PathLike[str], header: str = "") -> Path:
        """Writes the scenario as TOML or YAML (by the ending of ``path``), every field given,
        ``header`` as comment lines; :func:`LoadScenario` reads back an equal scenario."""
        return WriteDataFile(path, self.AsDict(), "scenario file", header=header)

    # ---- building -------------------------------------------------------------------------
    def MakeRobot(self) -> Robot:
        """The robot the scenario names."""
        from mm_drake.robots import MakeRobot

        return MakeRobot(self.robot, **self.robot_options)

    def _CheckRobot(self, robot: Robot) -> None:
        """Refuses a robot made already whose task is not the one the scenario's robot has
        (its ``robot_options``' task, or the preset's default): the run would track the
        scenario's trajectory as another task."""
        import inspect

        from mm_drake.robots import PRESETS

        task = self.robot_options.get("task")
        if task is None and self.robot in PRESETS:
            parameter = inspect.signature(PRESETS[self.robot]).parameters.get("task")
            task = None if parameter is None else parameter.default
        name = getattr(getattr(getattr(robot, "model", None), "task", None), "name", None)
        if isinstance(task, str) and name is not None and name != task:
            raise ValueError(
                f"Scenario: the robot given has the task {name!r}; the scenario's robot "
                f"{self.robot!r} has the task {task!r} (make it with scenario.MakeRobot(), or "
                f"give robot_options={{'task': {name!r}}})")

    def MakeTrajectory(self, model: MobileManipulatorModel | None = None) -> DesiredTrajectory:
        """The desired trajectory (a ``mm_drake.trajectories`` object); ``model`` (the robot's
        kinematic model) is needed for a ``relative`` trajectory, whose postures are offsets
        from r(q0)."""
        options = {k: v for k, v in self.trajectory.items() if k not in ("kind", "relative")}
        kind = self.trajectory["kind"]
        if kind in _DURATION_KINDS:
            options.setdefault("duration", self.duration)
        if self.trajectory.get("relative", False):
            if model is None:
                raise ValueError("Scenario: a relative trajectory needs the robot's model "
                                 "(MakeTrajectory(model)) to find r(q0)")
            if kind in _RELATIVE_POSE_KEYS or (kind == "constant" and model.task.rotation_rows):
                options = _RelativePoseOptions(kind, options, model, self._SeedQ(model))
            else:
                options = self._RelativeOptions(kind, options, model)
        try:
            return TRAJECTORY_KINDS[kind](**options)
        except TypeError as err:
            raise ValueError(f"Scenario: trajectory {self.trajectory!r}: {err}") from None

    def _RelativeOptions(self, kind: str, options: dict,
                         model: MobileManipulatorModel) -> dict:
        """The options of a relative planar-style kind: its postures shifted by r(q0)."""
        r_start = model.CalcPosture(self._SeedQ(model))
        for key in _RELATIVE_KEYS[kind]:
            if key not in options:
                continue
            try:
                offsets = np.array(options[key], dtype=float)
                options[key] = offsets + r_start
            except (TypeError, ValueError):
                raise ValueError(
                    f"Scenario: trajectory {key!r} must be offsets of the robot's "
                    f"{len(r_start)} task coordinates {list(model.task_coordinate_names())}"
                    f"; got {options[key]!r}") from None
        return options

    def _SeedQ(self, model: MobileManipulatorModel) -> np.ndarray:
        n = model.num_positions()
        if self.q0 is None:
            return np.zeros(n)
        return FiniteVector("q0", self.q0, n, model.position_names(), owner="Scenario")

    def InitialState(self, model: MobileManipulatorModel,
                     trajectory: DesiredTrajectory | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(q0, eta0) of the run: ``q0`` (zeros if None), or, with ``initial_task_error``, the
        configuration near it whose posture error at t = 0 is that error; ``eta0`` (zeros if
        None). ``trajectory`` (default: :meth:`MakeTrajectory`) gives r_d(0).

        Raises:
            ValueError: wrong sizes, or no configuration found with the initial error (the
                message says how close the search came).
        """
        q = self._SeedQ(model)
        m = model.num_actuators()
        eta0 = (np.zeros(m) if self.eta0 is None else
                FiniteVector("eta0", self.eta0, m, model.actuator_velocity_names(),
                             owner="Scenario"))
        if self.initial_task_error is None:
            return q, eta0
        p = model.num_task_coordinates()
        error0 = FiniteVector("initial_task_error", self.initial_task_error, p,
                              model.task_coordinate_names(), owner="Scenario")
        trajectory = trajectory if trajectory is not None else self.MakeTrajectory(model)
        r_d = trajectory.value(0.0)[:, 0]
        at_rest, no_rate = np.zeros(m), np.zeros(p)
        residual = None
        for _ in range(_INITIAL_POSTURE_ITERATIONS):
            e, _ = model.CalcTaskErrors(InitializeAutoDiff(q).ravel(), at_rest, r_d, no_rate)
            residual = ExtractValue(e).ravel() - error0
            if float(np.max(np.abs(residual))) < _INITIAL_POSTURE_TOLERANCE:
                return q, eta0
            q = q - np.linalg.lstsq(ExtractGradient(e), residual, rcond=None)[0]
        raise ValueError(
            f"Scenario: no configuration near q0 = {list(self._SeedQ(model))} starts with the "
            f"task error initial_task_error = {list(error0)} (the search's residual after "
            f"{_INITIAL_POSTURE_ITERATIONS} Gauss-Newton steps is "
            f"{float(np.max(np.abs(residual))):.3g}); give a smaller error or another q0")

    def Build(self, robot: Robot | None = None,
              trajectory: DesiredTrajectory | None = None) -> ClosedLoop:
        """The closed loop (``BuildClosedLoop``) of the scenario, on ``robot`` if given (one
        already made by :meth:`MakeRobot`, to build several loops on it), tracking
        ``trajectory`` if given instead of the scenario's own (a live session's, which grows
        while it runs: ``mm_drake.teleop``)."""
        from mm_drake.systems.closed_loop import BuildClosedLoop

        if robot is None:
            robot = self.MakeRobot()
        else:
            self._CheckRobot(robot)
        controller_dynamics = (None if self.controller_mass_scale == 1.0 else
                               robot.MakeDynamics(mass_scale=self.controller_mass_scale))
        Kp, Kd = self.Gains()
        sampled = {}
        if self.controller == "qp":
            sampled = {"controller": "qp", "qp": self.QpOptions(), "scene": self.MakeScene()}
        elif self.control_period is not None:
            sampled = {"control_period": self.control_period}
        if trajectory is None:
            trajectory = self.MakeTrajectory(robot.model)
        return BuildClosedLoop(
            robot, trajectory, Kp, Kd,
            controller_dynamics=controller_dynamics, law_options=self.LawOptions(),
            log_period=self.log_period, desired_input=self.desired_input, **sampled)

    def Run(self, robot: Robot | None = None, **simulate_options: object) -> SimulationResult:
        """Builds and simulates the scenario; returns the ``SimulationResult``
        (``simulate_options`` go to ``Simulate``, e.g. ``progress`` or a budget)."""
        return self.RunClosedLoop(self.Build(robot), **simulate_options)

    def RunClosedLoop(self, closed_loop: ClosedLoop,
                      **simulate_options: object) -> SimulationResult:
        """Simulates ``closed_loop`` (from :meth:`Build`) from the scenario's initial state,
        with the scenario's ``limits`` (unless ``simulate_options`` gives them).

        Raises:
            LimitError: a start outside the limits of the robot's description (the message
                says which field it came from: q0, or the search for initial_task_error), or
                what ``Simulate`` raises.
        """
        from mm_drake.robots.limits import LimitError
        from mm_drake.systems.closed_loop import Simulate

        q0, eta0 = self.InitialState(closed_loop.model, closed_loop.trajectory)
        simulate_options.setdefault("limits", self.limits)
        try:
            return Simulate(closed_loop, self.duration, q0=q0, eta0=eta0,
                            integrator=self.integrator, accuracy=self.accuracy,
                            **simulate_options)
        except LimitError as err:
            if err.result is not None:
                raise  # a crossing during the run: Simulate's message says it all
            where = ("starting from the configuration found for initial_task_error = "
                     f"{list(self.initial_task_error)} (q0 was the search's seed)" if
                     self.initial_task_error is not None else "starting from its q0")
            raise LimitError(f"Scenario, {where}: {err}; the scenario's field 'limits' is "
                             f"{simulate_options['limits']!r}", problems=err.problems) from None


def _OffsetRotation(kind: str, key: str, value) -> np.ndarray:
    """R_Δ of a relative pose trajectory's ``key`` (3 × 3 rows; see the module docstring)."""
    return _trajectories.RotationArgument(f"Scenario: relative {kind}", key, value)


def _OffsetPose(kind: str, key: str, value) -> tuple[np.ndarray, np.ndarray]:
    """(Δp, R_Δ) of a relative pose trajectory's ``key``: a pair (position offset, rotation)."""
    try:
        position, rotation = value
    except (TypeError, ValueError):
        position = rotation = None
    if position is None:
        raise ValueError(f"Scenario: relative {kind}: {key} must be an offset pose, a pair "
                         f"(position offset [m] in W, rotation in E's frame as 3 rows); got "
                         f"{value!r}")
    offset = FiniteVector(f"{key}'s position offset (m)", position, 3,
                          owner=f"Scenario: relative {kind}")
    return offset, _OffsetRotation(kind, f"{key}'s rotation", rotation)


def _RelativePoseOptions(kind: str, options: dict, model: MobileManipulatorModel,
                         q0: np.ndarray) -> dict:
    """A relative pose trajectory's options in absolute terms, from X_WE(q0) (module
    docstring): offsets Δp in W added to p_WE(q0), rotations R_Δ composed in E's frame."""
    X_WE = model.CalcEndEffectorPose(q0)
    p_WE, R_WE = X_WE.translation(), X_WE.rotation().matrix()
    if kind == "pose_point_to_point":
        for key in ("X0", "X1"):
            if key == "X0" and key not in options:
                options[key] = (p_WE.copy(), R_WE.copy())
                continue
            if key not in options:
                continue  # PosePointToPoint names what is missing
            offset, R_offset = _OffsetPose(kind, key, options[key])
            options[key] = (p_WE + offset, R_WE @ R_offset)
        return options
    if kind == "pose_circle":
        radius = Positive("radius", options.get("radius"), "m", owner="Scenario: pose_circle")
        phase = RealNumber("phase", options.get("phase", 0.0), "rad",
                           owner="Scenario: pose_circle")
        center = options.get("center")
        offset = (np.array([-radius * math.cos(phase), -radius * math.sin(phase), 0.0])
                  if center is None else
                  FiniteVector("center offset (m)", center, 3, owner="Scenario: relative "
                               "pose_circle"))
        options["center"] = p_WE + offset
        R_offset = (np.eye(3) if options.get("orientation") is None else
                    _OffsetRotation(kind, "orientation", options["orientation"]))
        psi0 = phase + 0.5 * math.pi
        c, s = math.cos(psi0), math.sin(psi0)
        Rz0 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        options["orientation"] = Rz0.T @ R_WE @ R_offset
        return options
    # A constant pose (task "pose_so3"): r = (p, Log R) with the same rules.
    r = options.get("r")
    p = model.num_task_coordinates()
    rows = model.task.rotation_rows
    try:
        offsets = FiniteVector("r", r, p, model.task_coordinate_names(),
                               owner="Scenario: relative constant")
    except ValueError as err:
        raise ValueError(f"{err} (offsets of the start posture: a position offset [m] in W "
                         f"and a rotation vector [rad] in E's frame)") from None
    position_rows = [i for i in range(p) if i not in rows]
    R_offset = np.array(ExpSO3([float(offsets[i]) for i in rows], FLOAT)).reshape(3, 3)
    R_d = R_WE @ R_offset
    value = model.CalcPosture(q0).copy()
    value[position_rows] += offsets[position_rows]
    value[list(rows)] = LogSO3([float(v) for v in R_d.reshape(9)], FLOAT)
    options["r"] = value
    return options


# ---- scenario files --------------------------------------------------------------------------

_STRING, _NUMBER, _OPTIONAL_NUMBER, _VECTOR, _GAIN, _TABLE, _TRAJECTORY = (
    "a string", "a number", f"a number or {NONE_TEXT!r}",
    f"an array of numbers or {NONE_TEXT!r}",
    f"a number, an array of numbers, an array of arrays of numbers, or {NONE_TEXT!r}",
    "a table", "a table with a 'kind' (one of " + ", ".join(sorted(TRAJECTORY_KINDS)) + ")")

_SCENE_PATH = f"a scene file's path or {NONE_TEXT!r}"

#: The fields of a scenario file and what each holds.
SCENARIO_FIELDS = {
    "robot": _STRING,
    "robot_options": _TABLE,
    "trajectory": _TRAJECTORY,
    "Kp": _GAIN,
    "Kd": _GAIN,
    "natural_frequency": _OPTIONAL_NUMBER,
    "damping_ratio": _NUMBER,
    "null_space": _STRING,
    "null_space_damping": _NUMBER,
    "manipulability_gain": _NUMBER,
    "controller_mass_scale": _NUMBER,
    "q0": _VECTOR,
    "eta0": _VECTOR,
    "initial_task_error": _VECTOR,
    "integrator": _STRING,
    "accuracy": _NUMBER,
    "duration": _NUMBER,
    "log_period": _OPTIONAL_NUMBER,
    "desired_input": _STRING,
    "controller_options": _TABLE,
    "limits": _STRING,
    "controller": _STRING,
    "control_period": _OPTIONAL_NUMBER,
    "qp": _TABLE,
    "scene": _SCENE_PATH,
}
# Range checks of the numbers, so that the message names the field: (minimum, strict, unit).
_RANGES = {"duration": (0.0, True, "s"), "accuracy": (0.0, True, ""),
           "controller_mass_scale": (0.0, True, ""), "natural_frequency": (0.0, True, "rad/s"),
           "damping_ratio": (0.0, True, ""), "log_period": (0.0, True, "s"),
           "null_space_damping": (0.0, False, "1/s"), "manipulability_gain": (0.0, False, ""),
           "control_period": (0.0, True, "s")}
assert set(SCENARIO_FIELDS) == {f.name for f in fields(Scenario)}


def _IsNone(value) -> bool:
    return value is None or (isinstance(value, str) and value.strip().lower() == NONE_TEXT)


def _Numbers(value, depth):
    """``value`` as numbers nested ``depth`` deep (0: a number), or None if it is not."""
    if depth == 0:
        return AsNumber(value) if IsNumber(value) else None
    if not isinstance(value, (list, tuple)) or not value:
        return None
    items = [_Numbers(v, depth - 1) for v in value]
    return None if any(v is None for v in items) else items


def _CheckField(name, value, where):
    """The value of field ``name`` read from a file, checked and converted (None for 'none')."""
    expected = SCENARIO_FIELDS[name]

    def Wrong():
        return WrongField(where, name, expected, value)

    if expected == _STRING:
        if not isinstance(value, str) or not value.strip():
            raise Wrong()
        return value
    if expected == _SCENE_PATH:
        if _IsNone(value):
            return None
        if not isinstance(value, str) or not value.strip():
            raise Wrong()
        return value
    if expected in (_TABLE, _TRAJECTORY):
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise Wrong()
        if expected == _TRAJECTORY and value.get("kind") not in TRAJECTORY_KINDS:
            raise ValueError(f"{where}: field 'trajectory' must be {expected}; got kind "
                             f"{value.get('kind')!r}")
        return {k: (AsNumber(v) if IsNumber(v) else v) for k, v in value.items()}
    if _IsNone(value) and expected != _NUMBER:
        return None
    if expected in (_NUMBER, _OPTIONAL_NUMBER):
        if not IsNumber(value):
            raise Wrong()
        x = float(AsNumber(value))
        if not math.isfinite(x):
            raise ValueError(f"{where}: field {name!r} must be finite; got {value!r}")
        if name in _RANGES:
            minimum, strict, unit = _RANGES[name]
            if x < minimum or (strict and x == minimum):
                sign = ">" if strict else ">="
                unit = f" {unit}" if unit else ""
                raise ValueError(f"{where}: field {name!r} must be {sign} {minimum:g}{unit}; "
                                 f"got {value!r}")
        return x
    depths = (1,) if expected == _VECTOR else (0, 1, 2)
    for depth in depths:
        numbers_ = _Numbers(value, depth)
        if numbers_ is not None:
            return numbers_
    raise Wrong()


def ScenarioFromDict(data: dict, where: str = "scenario", base: Scenario | None = None,
                     folder: str | os.PathLike[str] | None = None) -> Scenario:
    """The scenario a mapping read from a file describes: its fields replace those of ``base``
    (default: the defaults). ``where`` prefixes every message (e.g. ``"scenario file x.toml"``);
    ``folder`` is where a relative robot file is looked for.

    Raises:
        ValueError: an unknown field (with the close names), a value of the wrong type or out
            of range (the message names the field), or what :class:`Scenario` refuses.
    """
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a table of scenario fields; got {TypeName(data)}")
    values = {}
    for name, value in data.items():
        if name not in SCENARIO_FIELDS:
            raise UnknownField(where, name, SCENARIO_FIELDS)
        values[name] = _CheckField(name, value, where)
    robot = values.get("robot")
    if robot is not None and folder is not None:
        from mm_drake.robots import PRESETS, ROBOT_FILE_SUFFIXES

        if robot not in PRESETS and Path(robot).suffix.lower() in ROBOT_FILE_SUFFIXES:
            path = Path(robot).expanduser()
            if not path.is_absolute():
                values["robot"] = str((Path(folder) / path).resolve())
    trajectory = values.get("trajectory")
    if (folder is not None and isinstance(trajectory, dict) and trajectory.get("kind") == "plan"
            and isinstance(trajectory.get("file"), str)
            and not Path(trajectory["file"]).expanduser().is_absolute()):
        values["trajectory"] = {**trajectory, "file": str(
            (Path(folder) / Path(trajectory["file"]).expanduser()).resolve())}
    scene = values.get("scene")
    if scene is not None and folder is not None and not Path(scene).expanduser().is_absolute():
        values["scene"] = str((Path(folder) / Path(scene).expanduser()).resolve())
    merged = {**(base.AsDict() if base is not None else {}), **values}
    if "natural_frequency" in values and values["natural_frequency"] is not None:
        if "Kp" not in values and "Kd" not in values:
            merged["Kp"] = merged["Kd"] = None  # ω_n replaces the base's gains
    try:
        return Scenario(**merged)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def LoadScenario(path: str | os.PathLike[str]) -> Scenario:
    """The scenario of a TOML or YAML scenario file (see the module docstring).

    Raises:
        ValueError: naming the file and the field that is wrong.
    """
    file = DataFile.Read(path, "scenario file")
    return ScenarioFromDict(file.data, where=file.where, folder=file.folder)
