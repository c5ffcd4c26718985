"""A run for any robot: the robot's own scenario where it has one, else a default run placed at
its start pose (what ``mm-drake simulate --robot ROBOT`` runs without ``--scenario``).

Own scenarios (:data:`OWN_SCENARIOS`): the paper's Figure 2 for the Pioneer
(``mm_drake.scenarios.paper_example``) and the 6-D circle for TIAGo
(``mm_drake.scenarios.tiago_example``), each with its reasons in its module.

The default run (:func:`DefaultScenario`) of every other robot (a preset or a robot file):

- **start** (:func:`DefaultStartPosture`): the base at the origin, heading along x, at rest;
  the joints at the best-conditioned of :data:`START_CANDIDATES` + 1 postures: the mid-range
  posture (each joint halfway between its ``<limit>`` values; 0 for a joint whose range is wider
  than 2π or unlimited) and :data:`START_CANDIDATES` postures drawn (seed 0) uniformly within
  the middle half of each joint's range (±π/2 about 0 for the joints without such a range).
  Of those whose end effector is at least :data:`MIN_START_HEIGHT` above the floor and whose
  weight the joints hold with at most :data:`MAX_START_EFFORT_SHARE` of each effort limit
  (less a declared passive gravity compensation; where none does, with at most the whole
  limit, then any), the one with the largest manipulability √det(B Bᵀ). So every joint starts
  at least a quarter of its range inside its limits, away from the singular postures a
  mid-range or zero posture can be (a UR arm's limits are ±2π: all joints at 0 is its wrist
  and elbow singularity), and not hanging on its motors (PR2's arm, whose spring
  counterbalance its URDF lacks, needs 52 N m of its shoulder's 30 N m at q = 0); wheel
  angles (at the wheel level) start at 0.
- **trajectory**, placed relative to the start so that the desired posture starts where the
  end effector is (no initial error; the error rate starts at ṙ_d(0), the robot being at rest):

  - task ``"pose_so3"``: a relative ``pose_circle`` (``Scenario``'s relative pose kinds):
    a horizontal circle of radius :data:`RADIUS` through p_WE(q0), one lap in :data:`PERIOD`
    (0.031 m/s), the tool's orientation held at R_WE(q0) (``heading = "constant"``) but
    nodding by ±:data:`TILT` once per lap, so that all six task coordinates move;
  - ``"planar_pose"`` (x_E, y_E, φ_E) and ``"position_xy"``: a ``circle`` of the same radius
    and period through the start position, the yaw held at φ_E(q0);
  - any other task (``"position"``, ``"pose"``): a relative ``point_to_point`` move of
    :data:`MOVE` m along x and y in half the duration, then held.
- **controller**: eqs. 9-11 with K_p = ω_n² I, K_d = 2 ω_n I, ω_n = 2 rad/s (critically
  damped, the examples' gains: the error settles in ~3 s, e(t) = ė(0) t e^(−ω_n t) from this
  start, peak ρΩ/(ω_n e) = 5.8 mm at t = 0.5 s); the null-space term :data:`NULL_SPACE`, the
  self-motion damping alone: over the lap it leaves no limit crossed on PR2, TIAGo Pro and
  arms mounted on the PMB-2 base, while ``"joint_limits"`` (its log-manipulability gradient)
  carries PR2's shoulder past its effort limit and the paper's manipulability gradient TIAGo
  Pro's torso out of its range.
- **run**: :data:`DURATION` s (one lap), ``runge_kutta3`` at accuracy 1e-6, logged at 100 Hz,
  the description's limits checked as in every run (``limits = "default"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.scenarios.scenario import Scenario

if TYPE_CHECKING:
    from mm_drake.robots.robot import Robot

__all__ = [
    "DURATION",
    "DefaultScenario",
    "DefaultStartPosture",
    "MAX_START_EFFORT_SHARE",
    "MIN_START_HEIGHT",
    "MOVE",
    "NATURAL_FREQUENCY",
    "NULL_SPACE",
    "OWN_SCENARIOS",
    "PERIOD",
    "RADIUS",
    "RobotScenario",
    "START_CANDIDATES",
    "ScenarioOrigin",
    "TILT",
]

#: The default circle's radius [m] and period [s]; the run lasts one lap [s].
RADIUS = 0.1
PERIOD = 20.0
DURATION = 20.0
#: The pose circle's nod [rad] (once per lap).
TILT = 0.1
#: The point-to-point move along x and along y [m] (tasks without a circle).
MOVE = 0.1
#: ω_n [rad/s] of the default gains (K_p = ω_n² I, K_d = 2 ω_n I).
NATURAL_FREQUENCY = 2.0
#: The controller's null-space term (see the module docstring).
NULL_SPACE = "damping"
#: Random start postures tried besides the mid-range one, and their seed.
START_CANDIDATES = 200
_START_SEED = 0
#: The end effector starts at least this high above the floor [m] where a candidate allows.
MIN_START_HEIGHT = 0.1
#: The start holds its weight with at most this share of each effort limit where a candidate
#: allows (then with at most the whole limit).
MAX_START_EFFORT_SHARE = 0.5


def _OwnPaper(duration=None):
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    return PAPER_EXAMPLE if duration is None else replace(PAPER_EXAMPLE, duration=duration)


def _OwnTiago(duration=None):
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    return TIAGO_EXAMPLE if duration is None else replace(TIAGO_EXAMPLE, duration=duration)


#: The presets with a scenario of their own: name -> (what it is, a function of the duration
#: (None: the scenario's own) giving the Scenario).
OWN_SCENARIOS: dict[str, tuple[str, Callable[..., Scenario]]] = {
    "pioneer": ("the paper's Figure 2 scenario (mm_drake/scenarios/paper_example.py)",
                _OwnPaper),
    "pioneer_cyton_5dof": ("the paper's Figure 2 scenario (mm_drake/scenarios/paper_example.py)",
                           _OwnPaper),
    "tiago": ("TIAGo's 6-D circle (mm_drake/scenarios/tiago_example.py)", _OwnTiago),
}


def _ChainJoints(model) -> range:
    """Indices in q of the chain's joints after the base's (x, y, φ)."""
    return range(3, model.chain.num_joints())


def DefaultStartPosture(robot: Robot) -> np.ndarray:
    """q0 of the default run (see the module docstring): the base at the origin, the joints at
    the best-conditioned of the mid-range posture and :data:`START_CANDIDATES` postures in the
    middle half of each joint's range; deterministic."""
    model = robot.model
    lower, upper = robot.position_limits()
    joints = list(_ChainJoints(model))
    q_mid = np.zeros(model.num_positions())
    half = np.full(model.num_positions(), 0.5 * math.pi)
    for i in joints:
        if np.isfinite(lower[i]) and np.isfinite(upper[i]) and upper[i] - lower[i] <= 2 * math.pi:
            q_mid[i] = 0.5 * (lower[i] + upper[i])
            half[i] = 0.25 * (upper[i] - lower[i])
    candidates = np.tile(q_mid, (START_CANDIDATES + 1, 1))
    rng = np.random.default_rng(_START_SEED)
    for i in joints:
        candidates[1:, i] += rng.uniform(-half[i], half[i], START_CANDIDATES)
    batch = model.CalcBatchKinematics(candidates)
    high = batch["X_WE"][:, 2, 3] >= MIN_START_HEIGHT
    load = _GravityLoad(robot, candidates)
    for tier in (high & (load <= MAX_START_EFFORT_SHARE), high & (load <= 1.0), high,
                 np.ones(len(candidates), dtype=bool)):
        if np.any(tier):
            break
    score = np.where(tier, batch["manipulability"], -np.inf)
    return candidates[int(np.argmax(score))]


def _GravityLoad(robot: Robot, candidates: np.ndarray) -> np.ndarray:
    """Per candidate, the largest share of an effort limit that holding it against gravity
    takes (less a declared passive compensation): 0 without effort limits or dynamics."""
    from mm_drake.robots.limits import HoldingEfforts, PassiveEfforts

    effort = np.asarray(robot.ActuatorLimits().effort, dtype=float)
    limited = np.isfinite(effort) & (effort > 0.0)
    if not np.any(limited):
        return np.zeros(len(candidates))
    try:
        dynamics = robot.MakeDynamics()
    except ValueError:  # a robot without dynamics (a car-like base)
        return np.zeros(len(candidates))
    held = np.array([HoldingEfforts(dynamics, q) for q in candidates])
    held -= PassiveEfforts(robot, dynamics, candidates)
    return np.max(np.abs(held[:, limited]) / effort[limited], axis=1)


def DefaultScenario(spec: str, robot: Robot | None = None, *,
                    duration: float | None = None, **robot_options: object) -> Scenario:
    """The default run of the robot ``spec`` (a preset name or a robot file) built with
    ``robot_options`` (see the module docstring); ``robot``: that robot, if made already (its
    start posture and task are read from it). ``duration`` [s] (default :data:`DURATION`)."""
    if robot is None:
        from mm_drake.robots import MakeRobot

        robot = MakeRobot(spec, **robot_options)
    model = robot.model
    q0 = DefaultStartPosture(robot)
    duration = DURATION if duration is None else float(duration)
    task = model.task.name
    if task == "pose_so3":
        trajectory = {"kind": "pose_circle", "relative": True, "radius": RADIUS,
                      "period": PERIOD, "heading": "constant", "tilt": TILT,
                      "tilt_cycles": 1.0}
    elif task in ("planar_pose", "position_xy"):
        r0 = model.CalcPosture(q0)
        trajectory = {"kind": "circle", "center": (float(r0[0]) - RADIUS, float(r0[1])),
                      "radius": RADIUS, "period": PERIOD}
        if task == "planar_pose":
            trajectory.update(heading=float(r0[2]), dim=3)
        else:
            trajectory.update(dim=2)
    else:
        offsets = np.zeros(model.num_task_coordinates())
        positions = [i for i, angular in enumerate(model.task.angular) if not angular][:2]
        offsets[positions] = MOVE
        trajectory = {"kind": "point_to_point", "relative": True,
                      "r0": tuple([0.0] * len(offsets)), "r1": tuple(offsets.tolist()),
                      "duration": 0.5 * duration, "hold": True}
    return Scenario(robot=spec, robot_options=dict(robot_options), trajectory=trajectory,
                    natural_frequency=NATURAL_FREQUENCY, damping_ratio=1.0,
                    null_space=NULL_SPACE, q0=tuple(q0.tolist()), duration=duration,
                    desired_input="stacked")


def _Own(spec: str, robot_options: dict) -> tuple[str, Callable[..., Scenario]] | None:
    """The preset's own scenario, if ``spec`` names one built as the scenario builds it (no
    options that change the robot)."""
    return None if robot_options else OWN_SCENARIOS.get(spec)


def RobotScenario(spec: str, robot: Robot | None = None, *, duration: float | None = None,
                  **robot_options: object) -> Scenario:
    """The run of the robot ``spec``: its own scenario (:data:`OWN_SCENARIOS`, for the preset
    without ``robot_options``) or its :func:`DefaultScenario`; ``duration`` [s] (default: the
    scenario's own)."""
    own = _Own(spec, robot_options)
    if own is not None:
        return own[1](duration)
    return DefaultScenario(spec, robot, duration=duration, **robot_options)


def ScenarioOrigin(spec: str, **robot_options: object) -> str:
    """What :func:`RobotScenario` runs for ``spec``, in words (the command line prints it)."""
    own = _Own(spec, robot_options)
    if own is not None:
        return own[0]
    return (f"the default run for a robot without a scenario of its own "
            f"(mm_drake/scenarios/default.py): a {RADIUS:g} m circle placed at its start pose, "
            f"{PERIOD:g} s per lap")
