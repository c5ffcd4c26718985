"""The live Meshcat page of a teleoperation session: what the user sees and what they move.

Shown (Drake's ``Meshcat``, served on the loopback interface):

- the robot's visual geometry (its description's meshes, ``analysis.animation.VisualPlant``)
  at the simulated q, and a scene's obstacles;
- three frames as triads (x red, y green, z blue): the **target** the user moves (large,
  translucent, under ``/teleop/target``), the **desired** pose the controller tracks (the
  filtered reference r_d, ``/teleop/desired``) and the end effector's **actual** pose
  (``/teleop/actual``, thick);
- in the control panel: the target's offset from the start pose as sliders (Drake's
  ``MeshcatPoseSliders``: x, y, z [m] along W's axes and roll, pitch, yaw [rad] about them,
  only those the task moves; keys J/L, K/I, U/O move x, y, z and Q/E, W/S, A/D roll, pitch,
  yaw), the buttons **Stop** (Escape) and **Reset target** (R: the target back to the start),
  and the status: the margin of each constraint group to its bound
  (``analysis.qp_plots.ConstraintMargins``) and the solve time as gauges (:data:`GAUGES`,
  sliders whose bars show the value), and text lines (:data:`STATUS_PREFIX`): which of the
  QP's constraints are active and which the last step relaxed
  (:attr:`QpTaskSpaceController.constraint_names
  <mm_drake.systems.sampled.QpTaskSpaceController.constraint_names>`), the time and the
  achieved real-time rate. Meshcat's controls are sliders and buttons, so the text lines are
  buttons whose labels are the text (pressing them, or moving a gauge, does nothing).

A gamepad connected to the browser (press one of its buttons on the page once: browsers expose
gamepads only then) moves the target too (:func:`GamepadCommand`): left stick x and y, right
stick z (vertical) and yaw (horizontal), at :data:`GAMEPAD_SPEED` and
:data:`GAMEPAD_TURN_RATE` at full deflection; its "back"/"select" button resets the target.

Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.visualization import MeshcatPoseSliders

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mm_drake.robots.robot import Robot
    from mm_drake.scene.scene import Scene

__all__ = [
    "GAMEPAD_SPEED",
    "GAMEPAD_TURN_RATE",
    "DesiredPose",
    "GAUGES",
    "GamepadCommand",
    "PageInput",
    "RESET_BUTTON",
    "SLIDER_PREFIX",
    "STATUS_PREFIX",
    "STOP_BUTTON",
    "TeleopPage",
    "TargetPose",
]

#: The buttons' labels (and their keys).
STOP_BUTTON = "Stop"
RESET_BUTTON = "Reset target"
_STOP_KEY, _RESET_KEY = "Escape", "KeyR"
#: The sliders' prefix: ``target_offset_x`` ... ``target_offset_yaw``.
SLIDER_PREFIX = "target_offset"
#: The status lines' labels start with this.
STATUS_PREFIX = "▸ "
#: The status's numbers, shown as sliders (their bars fill as a margin grows): name -> (the
#: range's low and high ends, the step): the effort and speed margins in % of the limits, the
#: joint margin in % of the joints' ranges, the clearance (closest distance beyond d_min) in m,
#: the QP's solve time in µs; see ``TeleopSession.Status``. Names fit the control panel.
GAUGES = {
    "effort margin %": (0.0, 100.0, 1.0),
    "speed margin %": (0.0, 100.0, 1.0),
    "joint margin %": (0.0, 50.0, 0.5),
    "clearance m": (-0.05, 0.3, 0.001),
    "solve time us": (0.0, 1000.0, 1.0),
}
#: Meshcat paths of the frames.
TELEOP_PATH = "/teleop"
#: A pose or a configuration that moved less than this [m, rad, per entry] since it was last
#: drawn is not sent to the page again.
SHOW_TOLERANCE = 1e-5
#: The sliders' ranges: ± this much around the start [m] and [rad], and their steps.
SLIDER_RANGE = (1.5, math.pi)
SLIDER_STEP = (0.005, 0.01)
#: The gamepad's full-deflection speed [m/s] and turn rate [rad/s], and its dead zone.
GAMEPAD_SPEED = 0.25
GAMEPAD_TURN_RATE = 0.6
GAMEPAD_DEAD_ZONE = 0.1
_GAMEPAD_RESET_BUTTON = 8  # "back" / "select" in the standard mapping

# Which of (roll, pitch, yaw, x, y, z) each task moves (any other task: all six).
_VISIBLE = {
    "planar_pose": (False, False, True, True, True, False),
    "position_xy": (False, False, False, True, True, False),
    "position": (False, False, False, True, True, True),
}


def TargetPose(X_start: RigidTransform, offset: RigidTransform) -> RigidTransform:
    """The target pose of a slider offset: p = p_start + p_offset, R = R_offset R_start (the
    offset's rotation about W's axes, through the end effector's point)."""
    return RigidTransform(offset.rotation().multiply(X_start.rotation()),
                          X_start.translation() + offset.translation())


def GamepadCommand(axes: Sequence[float]) -> np.ndarray:
    """The target's velocity a gamepad's sticks ask for, (v_x, v_y, v_z [m/s], ω_z [rad/s]) in
    W, from the standard mapping's axes (left stick 0, 1; right stick 2, 3; each in [−1, 1],
    up is −1): left stick up/right = +x/−y, right stick up = +z, right stick right = −yaw; a
    deflection within :data:`GAMEPAD_DEAD_ZONE` is none."""
    a = [float(v) for v in list(axes)[:4]] + [0.0] * max(0, 4 - len(list(axes)))

    def Stick(v):
        return 0.0 if abs(v) < GAMEPAD_DEAD_ZONE else max(-1.0, min(1.0, v))

    return np.array([-Stick(a[1]) * GAMEPAD_SPEED, -Stick(a[0]) * GAMEPAD_SPEED,
                     -Stick(a[3]) * GAMEPAD_SPEED, -Stick(a[2]) * GAMEPAD_TURN_RATE])


@dataclass
class PageInput:
    """What the page asked for since it was last read: the Stop button pressed, the Reset
    button pressed (or the gamepad's), and the target's offset from the start pose."""

    stop: bool
    reset: bool
    offset: RigidTransform


def _Triad(meshcat, path, length, radius, opacity):
    """An RGB triad (x red, y green, z blue) of cylinders under ``path``."""
    axes = (("x", RotationMatrix.MakeYRotation(math.pi / 2), (length / 2, 0, 0),
             Rgba(1, 0, 0, opacity)),
            ("y", RotationMatrix.MakeXRotation(math.pi / 2), (0, length / 2, 0),
             Rgba(0, 1, 0, opacity)),
            ("z", RotationMatrix(), (0, 0, length / 2), Rgba(0, 0, 1, opacity)))
    for name, R, p, rgba in axes:
        meshcat.SetObject(f"{path}/{name}", Cylinder(radius, length), rgba)
        meshcat.SetTransform(f"{path}/{name}", RigidTransform(R, np.array(p, dtype=float)))


class TeleopPage:
    """The robot, the scene, the frames and the controls of a session on ``meshcat`` (see the
    module docstring).

    Args:
        meshcat: the ``pydrake.geometry.Meshcat`` to draw into.
        robot: the ``Robot`` (its description's visual geometry is drawn).
        X_start: the end effector's start pose, which the sliders' offsets are from.
        scene: a ``mm_drake.scene.Scene`` to draw, or None.
        constraint_names: the QP's constraint names (None: the controller keeps none).
        focus: more points [m, in W] the camera keeps in view (e.g. the base's).
    """

    def __init__(self, meshcat: Meshcat, robot: Robot, X_start: RigidTransform, *,
                 scene: Scene | None = None,
                 constraint_names: Sequence[str] | None = None,
                 focus: Sequence[Sequence[float]] = ()) -> None:
        from mm_drake.analysis.animation import VisualPlant

        if not isinstance(meshcat, Meshcat):
            raise ValueError(f"meshcat must be a pydrake.geometry.Meshcat; got "
                             f"{type(meshcat).__name__}")
        if not isinstance(X_start, RigidTransform):
            raise ValueError(f"X_start must be a RigidTransform; got {type(X_start).__name__}")
        self._meshcat = meshcat
        self._robot = robot
        self._X_start = X_start
        self._task = robot.model.task.name
        builder = DiagramBuilder()
        scene_graph = builder.AddSystem(SceneGraph())
        plant = VisualPlant(robot, scene_graph, scene)
        to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
        builder.Connect(to_pose.get_output_port(),
                        scene_graph.get_source_pose_port(plant.get_source_id()))
        # The diagram is never simulated: Show() publishes it (ForcedPublish).
        self._visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                                          MeshcatVisualizerParams())
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._to_pose, self._plant = to_pose, plant
        self._order = robot.PlantPositionOrder(plant)
        self._q_plant = np.zeros(plant.num_positions())
        self._constraint_names = (None if constraint_names is None else
                                  tuple(constraint_names))
        self._status = []
        self._gauges = {}
        self._shown = {}
        meshcat.Delete(TELEOP_PATH)
        self._owned_controls = []
        _Triad(meshcat, f"{TELEOP_PATH}/target", 0.16, 0.012, 0.35)
        meshcat.SetObject(f"{TELEOP_PATH}/target/origin", Sphere(0.02), Rgba(1, 0.8, 0, 0.6))
        _Triad(meshcat, f"{TELEOP_PATH}/desired", 0.11, 0.004, 0.9)
        _Triad(meshcat, f"{TELEOP_PATH}/actual", 0.08, 0.008, 1.0)
        visible = _VISIBLE.get(self._task, (True,) * 6)
        span, rate = SLIDER_RANGE
        self._sliders = MeshcatPoseSliders(
            meshcat, initial_pose=RigidTransform(),
            lower_limit=np.array([-rate] * 3 + [-span] * 3),
            upper_limit=np.array([rate] * 3 + [span] * 3),
            step=np.array([SLIDER_STEP[1]] * 3 + [SLIDER_STEP[0]] * 3),
            prefix=SLIDER_PREFIX, visible=np.array(visible))
        self._sliders_context = self._sliders.CreateDefaultContext()
        self._visible = visible
        for name, key in ((STOP_BUTTON, _STOP_KEY), (RESET_BUTTON, _RESET_KEY)):
            meshcat.AddButton(name, key)
            self._owned_controls.append(name)
        self._clicks = {STOP_BUTTON: 0, RESET_BUTTON: 0}
        self._gamepad_reset = False
        self._SetCamera([X_start.translation(), *focus], scene)

    @property
    def meshcat(self) -> Meshcat:
        return self._meshcat

    @property
    def slider_names(self) -> list[str]:
        """The target's sliders (``target_offset_x`` ...), those the task moves."""
        names = ("roll", "pitch", "yaw", "x", "y", "z")
        return [f"{SLIDER_PREFIX}_{n}" for n, shown in zip(names, self._visible) if shown]

    def _SetCamera(self, points, scene):
        """The camera in front of the robot's left, above, looking at everything to keep in
        view (``points`` and the scene's obstacles, each within 0.3 m of its centre), which
        appears left of the middle: the control panel covers the page's right side."""
        points = [np.asarray(p, dtype=float) for p in points]
        if scene is not None:
            points += [np.asarray(o.xyz, dtype=float) for o in scene.obstacles]
        points = np.array(points)
        lo, hi = points.min(axis=0) - 0.3, points.max(axis=0) + 0.3
        lo[2] = 0.0
        size = float(np.linalg.norm(hi - lo))
        # +x of W points to the page's left from this side, so the robot reaches leftwards.
        direction = np.array([0.45, 1.0, 0.65]) / np.linalg.norm([0.45, 1.0, 0.65])
        right = np.array([-1.0, 0.45, 0.0]) / np.linalg.norm([-1.0, 0.45, 0.0])
        target = 0.5 * (lo + hi) + 0.15 * size * right
        self._meshcat.SetCameraPose(target + 0.95 * size * direction, target)

    # ---- input ---------------------------------------------------------------------------
    def Read(self, dt: float = 0.0) -> PageInput:
        """What the page asks for now (``dt`` [s]: the wall time since the last read, over
        which a connected gamepad moves the target)."""
        meshcat = self._meshcat
        pressed = {}
        for name in (STOP_BUTTON, RESET_BUTTON):
            clicks = meshcat.GetButtonClicks(name)
            pressed[name] = clicks > self._clicks[name]
            self._clicks[name] = clicks
        reset = pressed[RESET_BUTTON] or self._Gamepad(dt)
        if reset:
            self.ResetTarget()
        offset = self._sliders.get_output_port().Eval(self._sliders_context)
        return PageInput(stop=pressed[STOP_BUTTON], reset=reset, offset=offset)

    def _Gamepad(self, dt):
        """Moves the sliders as the gamepad's sticks ask; True when its reset button is
        newly pressed."""
        pad = self._meshcat.GetGamepad()
        if pad.index is None:
            return False
        buttons = list(pad.button_values)
        down = len(buttons) > _GAMEPAD_RESET_BUTTON and buttons[_GAMEPAD_RESET_BUTTON] > 0.5
        newly = down and not self._gamepad_reset
        self._gamepad_reset = down
        velocity = GamepadCommand(pad.axes)
        if dt > 0.0 and np.any(velocity):
            meshcat = self._meshcat
            for name, rate in zip(("x", "y", "z", "yaw"), velocity):
                slider = f"{SLIDER_PREFIX}_{name}"
                if rate and slider in self.slider_names:
                    meshcat.SetSliderValue(slider, meshcat.GetSliderValue(slider) + rate * dt)
        return newly

    def SetOffset(self, offset: RigidTransform) -> None:
        """Moves the sliders to ``offset`` (from the start pose), as the user would."""
        self._sliders.SetPose(offset)

    def ResetTarget(self) -> None:
        """The sliders back to no offset: the target at the start pose."""
        self._sliders.SetPose(RigidTransform())

    # ---- output --------------------------------------------------------------------------
    def Show(self, q: Sequence[float], X_desired: RigidTransform, X_actual: RigidTransform,
             X_target: RigidTransform, t: float) -> None:
        """Draws the robot at the model's q and the three frames; ``t`` [s] the simulated time
        (Meshcat's own real-time-rate plot follows it; it never goes back). What moved less
        than :data:`SHOW_TOLERANCE` since it was last drawn is not sent again: a robot at rest
        costs the page nothing."""
        meshcat = self._meshcat
        for name, X in (("target", X_target), ("desired", X_desired), ("actual", X_actual)):
            M = X.GetAsMatrix34()
            last = self._shown.get(name)
            if last is None or np.max(np.abs(M - last)) > SHOW_TOLERANCE:
                meshcat.SetTransform(f"{TELEOP_PATH}/{name}", X)
                self._shown[name] = M
        self._context.SetTime(t)
        last = self._shown.get("q")
        q = np.asarray(q, dtype=float)
        if last is None or np.max(np.abs(q - last)) > SHOW_TOLERANCE:
            self._q_plant[self._order] = q
            self._to_pose.get_input_port().FixValue(
                self._to_pose.GetMyMutableContextFromRoot(self._context), self._q_plant)
            # The visualizer also tells Meshcat the time (its real-time-rate plot).
            self._visualizer.ForcedPublish(self._visualizer.GetMyContextFromRoot(self._context))
            self._shown["q"] = q.copy()
        else:
            meshcat.SetSimulationTime(t)

    def SetStatus(self, lines: Sequence[str], gauges: dict[str, float] | None = None) -> None:
        """The status: ``lines`` of text (each a button labelled :data:`STATUS_PREFIX` + line,
        redrawn from the first that changed on: Meshcat appends a new control at the end, so
        lines that change often go last) and ``gauges``, numbers shown as sliders of
        :data:`GAUGES` (name -> value; updated in place, no redrawing; a value outside the
        gauge's range is shown at its end)."""
        meshcat = self._meshcat
        for name, value in (gauges or {}).items():
            low, high, step = GAUGES[name]
            value = min(max(float(value), low), high)
            if name not in self._gauges:
                meshcat.AddSlider(name, low, high, step, value)
                self._gauges[name] = None
            if value != self._gauges[name]:
                meshcat.SetSliderValue(name, value)
                self._gauges[name] = value
        labels = list(dict.fromkeys(f"{STATUS_PREFIX}{line}" for line in lines))  # unique
        keep = 0  # the lines before the first that changed stay
        while (keep < min(len(labels), len(self._status))
               and labels[keep] == self._status[keep]):
            keep += 1
        for label in self._status[keep:]:
            meshcat.DeleteButton(label)
        for label in labels[keep:]:
            meshcat.AddButton(label)
        self._status = labels

    def Close(self, lines: Sequence[str] = ()) -> None:
        """Removes the page's controls (sliders, buttons, gauges), leaving the robot, the frames
        and the status ``lines`` (e.g. that the session ended)."""
        self._sliders.Delete()
        for name in self._owned_controls:
            self._meshcat.DeleteButton(name)
        for name in self._gauges:
            self._meshcat.DeleteSlider(name)
        self._owned_controls, self._gauges = [], {}
        self.SetStatus(lines)


def DesiredPose(task: str, r_d: Sequence[float], X_actual: RigidTransform) -> RigidTransform:
    """The pose the desired posture r_d stands for, to draw it: the task's coordinates from
    r_d, the others from the actual pose (a planar task's height, a position task's
    orientation)."""
    r = [float(v) for v in r_d]
    p, R = X_actual.translation().copy(), X_actual.rotation()
    if task == "pose_so3":
        from mm_drake.kinematics.scalar import FLOAT
        from mm_drake.kinematics.so3 import ExpSO3

        return RigidTransform(RotationMatrix(np.array(ExpSO3(r[3:6], FLOAT)).reshape(3, 3)),
                              np.array(r[:3]))
    if task == "pose":
        return RigidTransform(RollPitchYaw(r[3], r[4], r[5]), np.array(r[:3]))
    if task == "planar_pose":
        yaw = math.atan2(R.matrix()[1, 0], R.matrix()[0, 0])
        return RigidTransform(RotationMatrix.MakeZRotation(r[2] - yaw).multiply(R),
                              np.array([r[0], r[1], p[2]]))
    p[:min(len(r), 3)] = r[:3]
    return RigidTransform(R, p)
