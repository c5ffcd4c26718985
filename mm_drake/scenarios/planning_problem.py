"""A planning problem as data: which robot, where it starts, where it must end, among which
obstacles, and how the plan is found (what ``mm-drake plan PROBLEM`` solves).

A :class:`PlanningProblem` holds plain values, as a :class:`~mm_drake.scenarios.scenario.Scenario`
does, and loads from / saves to a TOML or YAML file (:func:`LoadPlanningProblem`,
:meth:`PlanningProblem.Save`)::

    robot = "pioneer"
    q0 = [0.0, 0.0, 0.0, 0.6, -0.9]      # default: the robot's default start (at rest)

    [goal]                               # mm_drake.planning.problem: EndEffectorGoal or BaseGoal
    kind = "end_effector"
    target = [1.2, 0.6, 0.5]
    position_tolerance = 0.005

    [options]                            # mm_drake.planning.PlanOptions, every field optional
    knots = 12
    dynamics = "kinematic"

The scene is a scene file's path (``scene = "box.toml"``, relative to the problem's folder) or
the scene's table itself (``[scene]`` with ``obstacles``, as a plan file holds it). The goal's
and the options' tables are those a plan file holds (``GoalFromDict``,
``PlanOptions.FromDict``).

The problems the command line knows by name (:data:`PLANNING_PROBLEMS`):

- ``"pioneer"``: the paper's robot at the wheel level (its wheels' effort and speed limits, the
  published 1.2 m/s), from rest at the origin with the arm bent, (θ4, θ5) = (0.6, −0.9) rad, to
  the planar end-effector pose (x_E, y_E, φ_E) = (1.2 m, 0.6 m, 0.8 rad), at rest, in minimum
  time on the reduced dynamics (eq. 8);
- ``"pioneer_kinematic"``: the same move on the kinematic model, in minimum time under the
  wheels' speed limits and accelerations of 1 m/s² (per wheel, 1 m/s² / r in rad/s²);
- ``"tiago_box"``: TIAGo from its example's start (``tiago_example``) to the start's gripper
  orientation at a point 0.55 m behind a box 1.8 m tall, 1.2 m wide, its near face 1.15 m ahead
  (``tests/test_planning_tiago.py``'s problem): the base must drive around it; kinematic, 8
  knots, 12 s, least acceleration, 0.3 m from the box (the margin a tracking controller that
  resolves the redundancy its own way needs), SNOPT.

Units: SI (m, rad, s).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.files import DataFile, TypeName, UnknownField, WriteDataFile, WrongField
from mm_drake.validation import CheckedKeywords, FiniteVector

if TYPE_CHECKING:
    from collections.abc import Callable

    from mm_drake.planning import BaseGoal, EndEffectorGoal, Plan, PlanOptions
    from mm_drake.robots.robot import Robot
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.scene import Scene

__all__ = ["LoadPlanningProblem", "PLANNING_PROBLEMS", "PLANNING_PROBLEM_FIELDS",
           "PlanTrackingController", "PlanTrackingScenario", "PlanningProblem",
           "PlanningProblemFromDict", "PlanningProblemNamed", "TRACK_NATURAL_FREQUENCY"]

#: The fields of a planning problem file and what each holds.
PLANNING_PROBLEM_FIELDS = {
    "name": "a string",
    "robot": "a preset's name or a robot file",
    "robot_options": "a table of the robot's options",
    "q0": "the start configuration, n numbers (default: the robot's default start)",
    "eta0": "the start velocities, m numbers (default: at rest)",
    "goal": "a table with kind = 'end_effector' or 'base' and the goal's fields",
    "scene": "a scene file's path or a table with the scene's obstacles",
    "options": "a table of PlanOptions fields",
}


def _Numbers(value):
    return None if value is None else tuple(float(v) for v in value)


def _Lists(value):
    """Tuples as lists, recursively (a scene's table as a file holds it)."""
    if isinstance(value, dict):
        return {k: _Lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_Lists(v) for v in value]
    return value


@CheckedKeywords
@dataclass(frozen=True)
class PlanningProblem:
    """One planning problem (see the module docstring).

    Fields: ``robot`` (a preset or a robot file) and ``robot_options``; ``q0`` (None: the
    robot's default start, ``mm_drake.scenarios.default.DefaultStartPosture``) and ``eta0``
    (None: at rest); ``goal`` (the goal's table: ``kind`` and its fields); ``scene`` (None, a
    scene file's path, or the scene's table); ``options`` (a table of ``PlanOptions``
    fields); ``name`` (for the report). The goal and the options are checked when the problem
    is made (their errors name the field).
    """

    robot: str = "pioneer"
    robot_options: dict = field(default_factory=dict)
    q0: tuple | None = None
    eta0: tuple | None = None
    goal: dict = field(default_factory=dict)
    scene: str | dict | None = None
    options: dict = field(default_factory=dict)
    name: str = "plan"

    def __post_init__(self):
        owner = "PlanningProblem"
        if not isinstance(self.robot, str) or not self.robot.strip():
            raise ValueError(f"{owner}: robot must be a preset's name or a robot file; got "
                             f"{self.robot!r}")
        for name in ("robot_options", "goal", "options"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"{owner}: {name} must be a table; got "
                                 f"{getattr(self, name)!r}")
        for name in ("q0", "eta0"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _Numbers(FiniteVector(name, value, owner=owner)))
        if self.scene is not None and not isinstance(self.scene, (str, dict)):
            raise ValueError(f"{owner}: scene must be None, a scene file's path or a scene's "
                             f"table; got {self.scene!r}")
        # Tables as a file holds them (lists, not tuples), so a problem read back is equal.
        for name in ("robot_options", "goal", "options", "scene"):
            if isinstance(getattr(self, name), dict):
                object.__setattr__(self, name, _Lists(getattr(self, name)))
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"{owner}: name must be a non-empty string; got {self.name!r}")
        self.Goal()
        self.Options()

    # ---- what it is made of ----------------------------------------------------------------
    def Goal(self) -> EndEffectorGoal | BaseGoal:
        """The goal (``mm_drake.planning.problem.GoalFromDict`` of the ``goal`` table)."""
        from mm_drake.planning.problem import GoalFromDict

        if not self.goal:
            raise ValueError("PlanningProblem: goal is missing: give a table with kind = "
                             "'end_effector' (target, position_tolerance, rotation_tolerance, "
                             "rest) or 'base' (x, y, phi, ...)")
        return GoalFromDict(dict(self.goal), "PlanningProblem: goal")

    def Options(self) -> PlanOptions:
        """The ``PlanOptions`` of the ``options`` table."""
        from mm_drake.planning.problem import PlanOptions

        return PlanOptions.FromDict(dict(self.options), "PlanningProblem: options")

    def MakeRobot(self) -> Robot:
        """The robot the problem names."""
        from mm_drake.robots import MakeRobot

        return MakeRobot(self.robot, **self.robot_options)

    def MakeScene(self) -> Scene | None:
        """The scene (None without one)."""
        if self.scene is None:
            return None
        from mm_drake.scene import LoadScene
        from mm_drake.scene.scene import SceneFromDataFile

        if isinstance(self.scene, str):
            return LoadScene(self.scene)
        return SceneFromDataFile(DataFile(dict(self.scene), "PlanningProblem: scene",
                                          Path.cwd()))

    def StartState(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        """(q0, η0) on ``robot``: the fields, or the robot's default start at rest."""
        model = robot.model
        if self.q0 is None:
            from mm_drake.scenarios.default import DefaultStartPosture

            q0 = DefaultStartPosture(robot)
        else:
            q0 = FiniteVector("q0", self.q0, model.num_positions(), model.position_names(),
                              owner="PlanningProblem")
        eta0 = (np.zeros(model.num_actuators()) if self.eta0 is None else
                FiniteVector("eta0", self.eta0, model.num_actuators(),
                             model.actuator_velocity_names(), owner="PlanningProblem"))
        return q0, eta0

    # ---- solving and files ------------------------------------------------------------------
    def Solve(self, robot: Robot | None = None, **plan_options: object) -> Plan:
        """``mm_drake.planning.PlanTrajectory`` of the problem (on ``robot`` if given, one made
        by :meth:`MakeRobot`); ``plan_options``: more of its keywords (e.g.
        ``initial_guess``). The plan knows its robot's name, so it saves as a file.

        Raises:
            ValueError: a start or goal that does not fit the robot. PlanningError: no solver
                converged (what was tried).
        """
        from mm_drake.planning import PlanTrajectory

        robot = robot or self.MakeRobot()
        q0, eta0 = self.StartState(robot)
        return PlanTrajectory(robot, q0, self.Goal(), eta0=eta0, scene=self.MakeScene(),
                              options=self.Options(), robot_spec=self.robot,
                              robot_options=dict(self.robot_options), **plan_options)

    def AsDict(self) -> dict:
        """The fields as plain data (None fields left out: a file has no None)."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    def Save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the problem as TOML or YAML (by ``path``'s ending); :func:`LoadPlanningProblem`
        reads back an equal problem."""
        return WriteDataFile(path, self.AsDict(), "planning problem file",
                             header=f"mm_drake planning problem {self.name!r}; SI units")


def PlanningProblemFromDict(data: dict, where: str = "planning problem",
                            folder: str | os.PathLike[str] | None = None) -> PlanningProblem:
    """The problem a mapping read from a file describes; ``folder``: where a relative robot or
    scene file is looked for.

    Raises:
        ValueError: an unknown field (with the close names), a field of the wrong type, or
            what :class:`PlanningProblem` refuses, each naming ``where``.
    """
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a table of planning problem fields; got "
                         f"{TypeName(data)}")
    values = {}
    for key, value in data.items():
        if key not in PLANNING_PROBLEM_FIELDS:
            raise UnknownField(where, key, PLANNING_PROBLEM_FIELDS)
        values[key] = value
    for key in ("robot", "name"):
        if key in values and (not isinstance(values[key], str) or not values[key].strip()):
            raise WrongField(where, key, PLANNING_PROBLEM_FIELDS[key], values[key])
    for key in ("robot_options", "goal", "options"):
        if key in values and not isinstance(values[key], dict):
            raise WrongField(where, key, PLANNING_PROBLEM_FIELDS[key], values[key])
    if "goal" not in values:
        raise ValueError(f"{where}: the field 'goal' is missing ("
                         f"{PLANNING_PROBLEM_FIELDS['goal']})")
    if folder is not None:
        from mm_drake.robots import PRESETS, ROBOT_FILE_SUFFIXES

        robot = values.get("robot")
        if (isinstance(robot, str) and robot not in PRESETS
                and Path(robot).suffix.lower() in ROBOT_FILE_SUFFIXES
                and not Path(robot).expanduser().is_absolute()):
            values["robot"] = str((Path(folder) / Path(robot).expanduser()).resolve())
        scene = values.get("scene")
        if isinstance(scene, str) and not Path(scene).expanduser().is_absolute():
            values["scene"] = str((Path(folder) / Path(scene).expanduser()).resolve())
    scene = values.get("scene")
    if isinstance(scene, str) and not Path(scene).expanduser().is_file():
        raise ValueError(f"{where}: field 'scene': no such scene file {scene!r}")
    if isinstance(scene, dict):
        from mm_drake.scene.scene import SceneFromDataFile

        # Read here, where a mesh's path is known relative to the file; kept with it resolved.
        values["scene"] = SceneFromDataFile(DataFile(scene, f"{where}: scene",
                                                     Path(folder or Path.cwd()))).AsDict()
    try:
        return PlanningProblem(**values)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def LoadPlanningProblem(path: str | os.PathLike[str]) -> PlanningProblem:
    """The problem of a TOML or YAML planning problem file (see the module docstring).

    Raises:
        ValueError: naming the file and the field that is wrong.
    """
    file = DataFile.Read(path, "planning problem file")
    problem = PlanningProblemFromDict(file.data, file.where, file.folder)
    if "name" not in file.data:
        problem = PlanningProblem(**{**asdict(problem), "name": Path(path).stem})
    return problem


# ---- the problems known by name --------------------------------------------------------------


def _Pioneer(dynamics: str) -> PlanningProblem:
    options = {"knots": 12, "dynamics": dynamics, "objective": "time"}
    if dynamics == "kinematic":
        from mm_drake.robots.pioneer_cyton import WHEEL_RADIUS

        # 1 m/s² at the rim per wheel, in rad/s²; the arm's joints 5 rad/s².
        options["acceleration_limits"] = (1.0 / WHEEL_RADIUS, 1.0 / WHEEL_RADIUS, 5.0, 5.0)
    return PlanningProblem(
        robot="pioneer", robot_options={"wheel_level": True},
        q0=(0.0, 0.0, 0.0, 0.6, -0.9, 0.0, 0.0),
        goal={"kind": "end_effector", "target": (1.2, 0.6, 0.8)}, options=options,
        name="pioneer" if dynamics == "reduced" else "pioneer_kinematic")


def _TiagoBox() -> PlanningProblem:
    from mm_drake.kinematics.scalar import FLOAT
    from mm_drake.kinematics.so3 import LogSO3
    from mm_drake.robots import Tiago
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    q0 = tuple(float(v) for v in TIAGO_EXAMPLE.q0)
    R0 = Tiago().model.CalcEndEffectorPose(np.array(q0)).rotation().matrix()
    box = {"kind": "box", "name": "box", "size": [0.3, 1.2, 1.8], "xyz": [1.3, 0.0, 0.9],
           "rpy": [0.0, 0.0, 0.0]}
    return PlanningProblem(
        robot="tiago", q0=q0,
        goal={"kind": "end_effector",
              "target": [2.0, 0.0, 0.9, *LogSO3([float(v) for v in R0.reshape(9)], FLOAT)]},
        scene={"name": "box", "obstacles": [box]},
        options={"knots": 8, "dynamics": "kinematic", "duration": 12.0, "objective": "effort",
                 "minimum_distance": 0.3, "influence_distance": 0.5, "solver": "snopt",
                 "max_iterations": 400},
        name="tiago_box")


#: The problems ``mm-drake plan NAME`` solves: name -> a function making the problem.
PLANNING_PROBLEMS: dict[str, Callable[[], PlanningProblem]] = {
    "pioneer": lambda: _Pioneer("reduced"),
    "pioneer_kinematic": lambda: _Pioneer("kinematic"),
    "tiago_box": _TiagoBox,
}


def PlanningProblemNamed(name: str) -> PlanningProblem:
    """The problem of :data:`PLANNING_PROBLEMS` called ``name``.

    Raises:
        ValueError: an unknown name (with the known ones).
    """
    if name not in PLANNING_PROBLEMS:
        raise ValueError(f"no planning problem is called {name!r}; the known ones are "
                         f"{sorted(PLANNING_PROBLEMS)} (or give a planning problem file, "
                         ".toml or .yaml)")
    return PLANNING_PROBLEMS[name]()


#: The gains of a plan tracked (:func:`PlanTrackingScenario`, ``mm-drake plan --track``): ω_n
#: [rad/s] of K_p = ω_n² I, K_d = 2 ω_n I (the plan starts on its path, so the gains act only on
#: what the plan's own rates leave; stiffer than the runs' 2 rad/s, as a plan at its limits
#: leaves no time to catch up). The null space is the scenario's default: no null-space term
#: follows the plan's own self-motion.
TRACK_NATURAL_FREQUENCY = 10.0


def PlanTrackingController(plan: Plan) -> str:
    """The controller that tracks ``plan`` by default: the QP (keeping the plan's scene) if the
    plan has obstacles, else the analytic law."""
    return "qp" if plan.scene is not None and len(plan.scene) else "analytic"


def PlanTrackingScenario(plan: Plan, plan_file: str, *, controller: str, settle: float = 1.0,
                         scene_file: str | None = None) -> Scenario:
    """The scenario that runs ``plan`` through ``controller`` (``"analytic"`` or ``"qp"``): its
    trajectory the plan file ``plan_file`` (the kind ``"plan"``; a relative path is read from
    the scenario file's folder), from the plan's start for its duration and ``settle`` s after,
    critically damped at :data:`TRACK_NATURAL_FREQUENCY`, the limits of the description
    warned of; ``scene_file``: the obstacles the QP keeps its distance from."""
    from mm_drake.scenarios.scenario import Scenario

    fields = {"robot": plan.robot_spec, "robot_options": dict(plan.robot_options),
              "trajectory": {"kind": "plan", "file": plan_file},
              "q0": tuple(plan.q[0]), "eta0": tuple(plan.eta[0]),
              "duration": plan.duration + settle, "controller": controller,
              "natural_frequency": TRACK_NATURAL_FREQUENCY, "limits": "warn"}
    if scene_file is not None:
        fields["scene"] = scene_file
    return Scenario(**fields)
