"""The ideal model and the contact twin side by side in Meshcat.

:func:`RecordComparisonAnimation` records one Meshcat animation of a
:class:`~mm_drake.contact.compare.PhysicsComparison`: the ideal robot (its plant of the
wheel-level description, moved through its logged q) and the twin (its free-base description,
moved through its logged plant positions), shifted by ``offset`` so the two stand side by side,
each with its end effector's path (ideal blue, contact orange) and the desired one (grey) drawn
at each. Only kinematics are used: nothing is simulated but the clock.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from mm_drake.analysis.animation import (
    AddPositionsSource,
    RecordSceneAnimation,
    VisualPlant,
    WriteAnimationHtml,
)
from mm_drake.description.edit import WithRobotName
from mm_drake.robots.meshes import MeshcatVisualUrdf

if TYPE_CHECKING:
    import os
    from pathlib import Path

    import numpy.typing as npt

    from mm_drake.contact.compare import PhysicsComparison
    from mm_drake.scene.scene import Scene

__all__ = ["RecordComparisonAnimation", "SaveComparisonAnimationHtml"]

#: Where the paths are drawn in Meshcat's tree.
PATHS_PREFIX = "/compare_physics_paths"
_COLORS = {"desired": (0.5, 0.5, 0.5, 1.0), "ideal": (0.12, 0.47, 0.71, 1.0),
           "contact": (1.0, 0.5, 0.05, 1.0)}


def _Quaternion(plant_positions, start):
    """Normalized quaternions (interpolated samples of a unit quaternion are not unit)."""
    q = plant_positions.copy()
    block = q[:, start:start + 4]
    q[:, start:start + 4] = block / np.linalg.norm(block, axis=1, keepdims=True)
    return q


def RecordComparisonAnimation(comparison: PhysicsComparison, *,
                              offset: npt.ArrayLike | None = None,
                              meshcat: Meshcat | None = None,
                              frames_per_second: float = 32.0,
                              scene: Scene | None = None) -> tuple[Meshcat, str]:
    """(meshcat, html): the animation of the module docstring. ``offset`` (3-vector, m; default
    3 m to the side of the circle's width) shifts the twin; ``meshcat`` an existing Meshcat
    (None: a new one on localhost, the caller's to delete); ``scene`` obstacles drawn at the
    ideal robot (an ``mm_drake.scene.Scene``, or None)."""
    robot = comparison.robot
    ideal, contact = comparison.ideal, comparison.contact
    if contact.plant_positions is None:
        raise ValueError("the contact result holds no plant positions to draw")
    ii, ic = comparison.CommonTimes()
    t = ideal.times[ii] - ideal.times[ii][0]
    if offset is None:
        width = np.ptp(ideal.q[:, 1]) + 1.5
        offset = (0.0, float(width), 0.0)
    offset = np.asarray(offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"offset must be a finite 3-vector (m); got {offset!r}")

    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    # The ideal robot: its own description and position order.
    plant_i = VisualPlant(robot, scene_graph, scene)
    Qi = np.zeros((len(ii), plant_i.num_positions()))
    Qi[:, robot.PlantPositionOrder(plant_i)] = ideal.q[ii]
    # The twin: its free-base description, shifted by the offset (its free body's position).
    plant_c = MultibodyPlant(time_step=0.0)
    plant_c.RegisterAsSourceForSceneGraph(scene_graph)
    twin = _TwinText(comparison)
    (instance,) = Parser(plant_c).AddModelsFromString(MeshcatVisualUrdf(twin[0]), "urdf")
    plant_c.Finalize()
    root = plant_c.GetBodyByName(twin[1], instance)
    start = root.floating_positions_start()
    Qc = _Quaternion(contact.plant_positions[ic], start)
    Qc[:, start + 4:start + 7] += offset
    for plant, Q, name in ((plant_i, Qi, "ideal"), (plant_c, Qc, "contact")):
        AddPositionsSource(builder, scene_graph, plant, t, Q, f"{name}_positions",
                           f"{name}_to_geometry_pose")
    context = plant_i.CreateDefaultContext()
    plant_i.SetPositions(context, Qi[0])
    z = plant_i.GetFrameByName(robot.end_effector).CalcPoseInWorld(context).translation()[2]
    position = [k for k, a in enumerate(robot.model.task.angular) if not a][:2]
    lines = []
    for name, r, shift in (("desired", ideal.r_d[ii], np.zeros(3)),
                           ("ideal", ideal.r[ii], np.zeros(3)),
                           ("desired_at_contact", ideal.r_d[ii], offset),
                           ("contact", contact.r[ic], offset)):
        P = np.column_stack([r[:, position], np.full(len(r), z)]) + shift
        lines.append((name, P, _COLORS["desired" if name.startswith("desired") else name]))
    points = np.vstack([ideal.q[:, :2], contact.q[:, :2] + offset[:2]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    middle = np.r_[0.5 * (lo + hi), 0.1]
    size = max(float(np.max(hi - lo)), 1.0)
    camera = (middle + size * np.array([0.15, -0.9, 0.7]), middle)
    return RecordSceneAnimation(builder, scene_graph, float(t[-1]), meshcat=meshcat,
                                frames_per_second=frames_per_second, paths_prefix=PATHS_PREFIX,
                                lines=lines, camera=camera)


def _TwinText(comparison):
    """(URDF text, root link) of the twin, as its plant was built (collisions dropped), its
    robot renamed ``<name>_contact`` (Meshcat names geometry by model instance: the two robots
    must not share a name)."""
    from mm_drake.contact.twin import ContactTwin

    twin = ContactTwin(comparison.robot, comparison.parameters)
    return WithRobotName(twin.text, lambda name: f"{name}_contact"), twin.root_link


def SaveComparisonAnimationHtml(path: str | os.PathLike[str], comparison: PhysicsComparison,
                                **options) -> Path:
    """Records :func:`RecordComparisonAnimation` and writes its self-contained HTML page to
    ``path``; returns the path (the Meshcat made here is deleted)."""
    return WriteAnimationHtml(path, lambda: RecordComparisonAnimation(comparison, **options))
