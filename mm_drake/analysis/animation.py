"""3-D animations in Meshcat: the description's visual geometry driven by sampled q(t) (or a
plan), recorded, with the desired and actual end-effector paths as lines, and saved as one
self-contained HTML file that plays without a server (``Meshcat.StaticHtml()``;
:func:`RecordMeshcatAnimation`, :func:`SaveAnimationHtml`, :func:`SavePlanAnimationHtml`); the
plant that draws a robot and a scene (:func:`VisualPlant`). Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    SceneGraph,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.trajectories import PiecewisePolynomial

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    import numpy.typing as npt

    from mm_drake.planning.plan import Plan
    from mm_drake.robots.robot import Robot
    from mm_drake.scene.scene import Scene

__all__ = [
    "AddPositionsSource",
    "RecordMeshcatAnimation",
    "RecordSceneAnimation",
    "SaveAnimationHtml",
    "SavePlanAnimationHtml",
    "VisualPlant",
    "WriteAnimationHtml",
]


#: Meshcat path (under Drake's "/drake" root) of the end-effector path lines.
MESHCAT_PATHS_PREFIX = "/drake/end_effector_paths"
_DESIRED_RGBA = (0.10, 0.35, 0.95, 1.0)  # blue
_ACTUAL_RGBA = (0.95, 0.45, 0.05, 1.0)  # orange


def _CheckTimes(times) -> np.ndarray:
    try:
        t = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"times must be a 1-D array of real numbers: {err}") from err
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"times must be a 1-D array of at least 2 sample times; "
                         f"got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        bad = np.flatnonzero(~np.isfinite(t))
        raise ValueError(f"times must be finite; entries {bad.tolist()} are {t[bad].tolist()}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(
            f"times must be strictly increasing; times[{k}] = {t[k]!r} >= times[{k + 1}] = "
            f"{t[k + 1]!r}"
        )
    return t


def _CheckSamples(q_samples, num_times: int, nq: int) -> np.ndarray:
    try:
        Q = np.asarray(q_samples, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"q_samples must be an array of real numbers: {err}") from err
    if Q.shape != (num_times, nq):
        hint = " (it looks transposed: pass q_samples.T)" if Q.shape == (nq, num_times) else ""
        raise ValueError(
            f"q_samples must have shape (N, nq) = ({num_times}, {nq}): one row of the plant's "
            f"{nq} positions per sample time; got shape {Q.shape}{hint}"
        )
    if not np.all(np.isfinite(Q)):
        rows = sorted(set(np.argwhere(~np.isfinite(Q))[:, 0].tolist()))
        raise ValueError(f"q_samples must be finite; rows {rows[:10]} hold NaN or inf")
    return Q


def _CheckPath(path, name: str, z: float | None) -> np.ndarray | None:
    if path is None:
        return None
    try:
        P = np.asarray(path, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an N x 2 or N x 3 array of positions: {err}") from err
    if P.ndim != 2 or P.shape[1] not in (2, 3) or P.shape[0] < 2:
        raise ValueError(
            f"{name} must be an N x 2 (x, y) or N x 3 (x, y, z) array of end-effector positions "
            f"in W with N >= 2; got shape {P.shape}"
        )
    if not np.all(np.isfinite(P)):
        raise ValueError(f"{name} must be finite; it holds NaN or inf")
    if P.shape[1] == 2:
        if z is None:
            raise ValueError(
                f"{name} has 2 columns (x, y) but the plant has no end-effector frame to take "
                "the height from; pass N x 3 positions or name the frame (end_effector_frame)"
            )
        P = np.column_stack([P, np.full(P.shape[0], z)])
    return P


def _MakeMeshcat():
    # Listen on the loopback interface only (Drake's default host "*" is every interface).
    return Meshcat(MeshcatParams(host="localhost"))


def VisualPlant(robot: Robot, scene_graph: SceneGraph, scene: Scene | None = None
                ) -> MultibodyPlant:
    """The robot's continuous plant, its description's geometry registered with
    ``scene_graph`` (and, given a ``scene``, the obstacles' visual geometry, fixed in the
    world), finalized: only its kinematics are used (it is not added to a diagram)."""
    from mm_drake.robots.robot import Robot
    from mm_drake.scene.scene import Scene

    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
    if scene is not None and not isinstance(scene, Scene):
        raise ValueError(f"scene must be an mm_drake.scene.Scene or None; got "
                         f"{type(scene).__name__}")
    plant = MultibodyPlant(time_step=0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    robot.AddToPlant(plant)
    if scene is not None:
        scene.AddToPlant(plant, collision=False, visual=True)
    plant.Finalize()
    return plant


def _EndEffectorHeight(plant, frame_name, q0):
    if frame_name is None or not plant.HasFrameNamed(frame_name):
        return None
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    return float(plant.GetFrameByName(frame_name).CalcPoseInWorld(context).translation()[2])


def _AutoCamera(points):
    """A camera above and behind-right of everything to show, looking at its middle."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lo + hi)
    target[2] = 0.15
    size = max(float(np.max(hi[:2] - lo[:2])), 0.8)
    camera = target + size * np.array([0.75, -1.45, 0.95])
    return camera, target


def AddPositionsSource(builder: DiagramBuilder, scene_graph: SceneGraph, plant: MultibodyPlant,
                       times: np.ndarray, positions: np.ndarray, source_name: str,
                       pose_name: str) -> None:
    """Moves ``plant``'s geometry in ``scene_graph`` through ``positions`` (N × the plant's
    positions, one row per time of ``times``, linearly interpolated): a ``TrajectorySource``
    (named ``source_name``) → ``MultibodyPositionToGeometryPose`` (``pose_name``) → the
    plant's pose port of ``scene_graph``."""
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, positions.T)))
    source.set_name(source_name)
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
    to_pose.set_name(pose_name)
    builder.Connect(source.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))


def RecordSceneAnimation(builder: DiagramBuilder, scene_graph: SceneGraph, duration: float, *,
                         meshcat: Meshcat | None, frames_per_second: float, paths_prefix: str,
                         lines: Sequence[tuple[str, np.ndarray, Sequence[float]]],
                         camera: tuple[npt.ArrayLike, npt.ArrayLike]) -> tuple[Meshcat, str]:
    """Records in Meshcat what ``builder``'s diagram (its sources moving ``scene_graph``'s
    geometry, :func:`AddPositionsSource`) shows over [0, ``duration``] s: adds a
    ``MeshcatVisualizer`` publishing at ``frames_per_second``, builds the diagram, replaces
    what is under ``paths_prefix`` by the static ``lines`` (``(name, 3 × M points in W, RGBA)``
    each, 3 px wide) and Meshcat's recording by this one, advances a ``Simulator`` through the
    duration (nothing is simulated but the clock), publishes the recording and sets the camera
    (``(p_WC, p_WT)``, position and target).

    Returns:
        (meshcat, html): ``meshcat``, or a new one listening on localhost only when it is None
        (the caller's to delete; deleted here on an error), and ``meshcat.StaticHtml()``.
    """
    owned = meshcat is None
    if owned:
        meshcat = _MakeMeshcat()
    simulator = diagram = visualizer = None
    try:
        params = MeshcatVisualizerParams()
        params.publish_period = 1.0 / frames_per_second
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        diagram = builder.Build()

        meshcat.Delete(paths_prefix)
        meshcat.DeleteRecording()
        for name, P, rgba in lines:
            meshcat.SetLine(f"{paths_prefix}/{name}", P.T.copy(), 3.0, Rgba(*rgba))

        simulator = Simulator(diagram)
        meshcat.StartRecording(frames_per_second=frames_per_second,
                               set_visualizations_while_recording=False)
        simulator.Initialize()
        simulator.AdvanceTo(duration)
        # The last sample, in case the duration is not a whole number of frames.
        visualizer.ForcedPublish(visualizer.GetMyContextFromRoot(simulator.get_context()))
        meshcat.StopRecording()
        meshcat.PublishRecording()
        meshcat.SetCameraPose(*camera)
        html = meshcat.StaticHtml()
    except BaseException:
        del simulator, diagram, visualizer
        if owned:
            del meshcat
        raise
    # The visualizer holds a reference to meshcat: drop the diagram so that the caller's
    # reference is the last one and `del meshcat` stops the server.
    del simulator, diagram, visualizer
    return meshcat, html


def RecordMeshcatAnimation(
    times: npt.ArrayLike,
    q_samples: npt.ArrayLike,
    *,
    r_desired_path: npt.ArrayLike | None = None,
    r_actual_path: npt.ArrayLike | None = None,
    robot: Robot,
    meshcat: Meshcat | None = None,
    frames_per_second: float = 64.0,
    camera_pose: npt.ArrayLike | None = None,
    scene: Scene | None = None,
) -> tuple[Meshcat, str]:
    """Records a 3-D animation of the robot following q(t) in Meshcat.

    The diagram: ``TrajectorySource`` (``PiecewisePolynomial.FirstOrderHold(times, q_samples.T)``,
    time shifted to start at 0) → ``MultibodyPositionToGeometryPose`` → ``SceneGraph`` →
    ``MeshcatVisualizer``. The plant (parsed from the URDF, visual geometry only) is not in the
    diagram: only its kinematics are used, so nothing is simulated but the clock. A
    ``Simulator`` advances through the times while Meshcat records every publish
    (``frames_per_second``), and the recording is published as Meshcat's animation. The desired
    and actual end-effector paths are drawn as static lines (desired blue, actual orange).

    Args:
        times: N >= 2 strictly increasing, finite sample times (s). The animation's time is
            ``times - times[0]``.
        q_samples: N x n configurations q of the robot's model, one row per time; linearly
            interpolated between.
        r_desired_path, r_actual_path: None or M x 2 (x, y) / M x 3 (x, y, z) end-effector
            positions in W. Two columns are drawn at the end-effector height, the height of
            the robot's end effector at ``q_samples[0]`` (0.237 m for the paper's robot).
        robot: the ``Robot`` (its URDF's geometry is drawn).
        meshcat: an existing ``pydrake.geometry.Meshcat`` to draw into (its recording is
            replaced, its other content kept); None starts a new one listening on localhost
            only, on a free port.
        frames_per_second: the recording's rate (also the visualizer's publish rate).
        camera_pose: None to look at the whole motion from above and behind, or a pair
            (p_WC camera position, p_WT target) in W.
        scene: an ``mm_drake.scene.Scene`` whose obstacles are drawn (fixed in the world), or
            None.

    Returns:
        (meshcat, html): the Meshcat instance, holding the animation (the caller owns it: drop
        every reference, ``del meshcat``, to stop its server), and ``meshcat.StaticHtml()``, one
        self-contained HTML page that plays the animation without a server.

    Raises:
        ValueError: wrong shapes, times not strictly increasing, NaN/inf values, a bad robot,
            meshcat, frames_per_second or camera_pose, or a URDF that Drake cannot parse.
    """
    t = _CheckTimes(times)
    if meshcat is not None and not isinstance(meshcat, Meshcat):
        raise ValueError(
            f"meshcat must be None or a pydrake.geometry.Meshcat; got {type(meshcat).__name__}"
        )
    if not (isinstance(frames_per_second, (int, float)) and math.isfinite(frames_per_second)
            and frames_per_second > 0):
        raise ValueError(f"frames_per_second must be a finite number > 0; "
                         f"got {frames_per_second!r}")
    if camera_pose is not None:
        try:
            cam = np.asarray(camera_pose, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise ValueError(f"camera_pose must be (p_WC, p_WT), two 3-vectors: {err}") from err
        if cam.shape != (2, 3) or not np.all(np.isfinite(cam)) or np.allclose(cam[0], cam[1]):
            raise ValueError(
                "camera_pose must be (p_WC, p_WT): two different finite 3-vectors (the camera's "
                f"position and its target in W); got {camera_pose!r}"
            )

    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    plant = VisualPlant(robot, scene_graph, scene)
    Q_model = _CheckSamples(q_samples, t.size, robot.model.num_positions())
    Q = np.zeros((Q_model.shape[0], plant.num_positions()))
    Q[:, robot.PlantPositionOrder(plant)] = Q_model
    z_E = _EndEffectorHeight(plant, robot.end_effector, Q[0])
    desired = _CheckPath(r_desired_path, "r_desired_path", z_E)
    actual = _CheckPath(r_actual_path, "r_actual_path", z_E)

    AddPositionsSource(builder, scene_graph, plant, t - t[0], Q, "q_trajectory",
                       "q_to_geometry_pose")
    if camera_pose is None:
        context = plant.CreateDefaultContext()
        points = []
        for q in Q[:: max(1, Q.shape[0] // 50)]:
            plant.SetPositions(context, q)
            points += [X.translation() for X in _AllBodyPoses(plant, context)]
        for P in (desired, actual):
            if P is not None:
                points += list(P)
        cam = _AutoCamera(np.array(points))
    lines = [(name, P, rgba) for name, P, rgba in (("desired", desired, _DESIRED_RGBA),
                                                   ("actual", actual, _ACTUAL_RGBA))
             if P is not None]
    return RecordSceneAnimation(builder, scene_graph, t[-1] - t[0], meshcat=meshcat,
                                frames_per_second=frames_per_second,
                                paths_prefix=MESHCAT_PATHS_PREFIX, lines=lines, camera=cam)


def _AllBodyPoses(plant, context):
    return [plant.EvalBodyPoseInWorld(context, plant.get_body(BodyIndex(i)))
            for i in range(plant.num_bodies())]


def SaveAnimationHtml(path: str | os.PathLike[str], times: npt.ArrayLike, q_samples: npt.ArrayLike,
                      **options) -> Path:
    """Records :func:`RecordMeshcatAnimation` (``options`` are its keywords) and writes the
    self-contained HTML page to ``path`` (UTF-8). Returns the path.

    A Meshcat started here (``meshcat=None``) is deleted before returning, so no server is left
    running; a Meshcat passed in is left to its owner.
    """
    return WriteAnimationHtml(path, lambda: RecordMeshcatAnimation(times, q_samples, **options))


#: Frames per second of a plan's recording (:func:`SavePlanAnimationHtml`).
PLAN_ANIMATION_FPS = 64.0


def SavePlanAnimationHtml(plan: Plan, path: str | os.PathLike[str],
                          frames_per_second: float = PLAN_ANIMATION_FPS) -> Path:
    """A plan (``mm_drake.planning.Plan``) recorded in Meshcat (:func:`SaveAnimationHtml`): its
    state trajectory sampled at ``frames_per_second``, the end effector's path as the desired
    one, the plan's scene. Returns the path."""
    model = plan.robot.model
    n = model.num_positions()
    x = plan.StateTrajectory()
    times = np.linspace(0.0, plan.duration, max(2, int(math.ceil(plan.duration
                                                               * frames_per_second)) + 1))
    q = np.array([x.value(t)[:n, 0] for t in times])
    p_WE = np.array([np.asarray(model.CalcEndEffectorPose(qk).translation()) for qk in q])
    return SaveAnimationHtml(path, times, q, robot=plan.robot, r_desired_path=p_WE,
                             scene=plan.scene, frames_per_second=frames_per_second)


def WriteAnimationHtml(path: str | os.PathLike[str],
                       record: Callable[[], tuple[Meshcat, str]]) -> Path:
    """Writes the self-contained HTML page of the animation ``record()`` returns (as
    ``(meshcat, html)``, :func:`RecordMeshcatAnimation`) to ``path`` (UTF-8), dropping the
    Meshcat before writing; returns the path.

    Raises:
        ValueError: ``path`` does not end in .html (checked before recording).
    """
    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"path must end in .html; got {str(path)!r}")
    meshcat, html = record()
    del meshcat
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path
