"""A robot's description (URDF) in Drake's MultibodyPlant, checked to be a mobile manipulator
as this package models one: a *stationary* serial chain whose base's planar pose is given by
joints (prismatic x, prismatic y, revolute heading, or one Drake ``PlanarJoint``), then the
arm's joints; every joint a weld, a single-DOF prismatic or revolute joint, or a planar joint,
so that Drake's generalized positions and velocities are the paper's q and q̇ (q̇ = v), up to the
order (:func:`PositionNames`). The masses and inertias are checked physical when the file is
parsed and again in the plant (:mod:`mm_drake.dynamics.mass_properties`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant, MultibodyPlant_
from pydrake.multibody.tree import JointIndex, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from mm_drake.dynamics.mass_properties import (
    ValidateParsedMasses,
    ValidatePlantMassProperties,
    ValidateUrdfMassProperties,
)

if TYPE_CHECKING:
    from pydrake.geometry import SceneGraph

__all__ = [
    "AddMobileManipulatorToBuilder",
    "CheckTimeStep",
    "LoadMobileManipulatorPlant",
    "ParseUrdf",
    "PositionNames",
    "ValidateMobileManipulatorPlant",
]

# Drake's type names of the joints whose one position is their one velocity.
_SINGLE_DOF_JOINT_TYPES = ("prismatic", "revolute")


# ... and the planar joint (x, y, θ), whose velocities are the time derivatives of its positions.
_PLANAR_JOINT_TYPE = "planar"


def CheckTimeStep(time_step: float) -> float:
    """``time_step`` as a float >= 0 (0: a continuous plant); ValueError otherwise."""
    try:
        time_step = float(time_step)
    except (TypeError, ValueError) as e:
        raise ValueError(f"time_step must be a number >= 0; got {time_step!r}") from e
    if not (math.isfinite(time_step) and time_step >= 0.0):
        raise ValueError(
            f"time_step must be finite and >= 0 (0 for a continuous plant); got {time_step!r}"
        )
    return time_step


def ParseUrdf(plant: MultibodyPlant, urdf_path: str | os.PathLike[str], strict_parsing: bool,
              parser: Parser | None = None) -> ModelInstanceIndex:
    """Adds the one model in ``urdf_path`` to ``plant``; ValueError for anything malformed or
    not physical (see :mod:`mm_drake.dynamics.mass_properties`)."""
    path = Path(urdf_path).expanduser().resolve()
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: {path}")
    # Before Drake reads it: its parser replaces a non-physical inertia with a warning only.
    masses = ValidateUrdfMassProperties(path)
    parser = parser or Parser(plant)
    if strict_parsing:
        # Turns the parser's warnings into errors.
        parser.SetStrictParsing()
    try:
        model_instances = parser.AddModels(str(path))
    except (RuntimeError, ValueError) as e:
        # Drake raises RuntimeError for its parse diagnostics, ValueError for some attributes.
        raise ValueError(f"Could not parse the URDF {path}: {e}") from e
    if len(model_instances) != 1:
        raise ValueError(
            f"The URDF {path} holds {len(model_instances)} models; expected exactly one robot."
        )
    ValidateParsedMasses(plant, model_instances[0], masses, path)
    return model_instances[0]


def _JointsInPositionOrder(plant) -> list:
    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    joints = [j for j in joints if j.num_positions() > 0]
    return sorted(joints, key=lambda j: j.position_start())


def ValidateMobileManipulatorPlant(
    plant: MultibodyPlant_, expected_joint_names: Sequence[str] | None = None
) -> None:
    """Checks that a finalized plant's q and v are the paper's q and qdot.

    Every joint must be a weld, a single-DOF ``prismatic``/``revolute`` joint or a ``planar``
    joint (so that num_positions == num_velocities and qdot = v); every body's mass properties
    must be physical and every joint must move some mass (:func:`ValidatePlantMassProperties`);
    and, unless ``expected_joint_names`` is None, the joints named there must be the plant's
    positions 0, 1, ... in that order and the only ones.

    Works for any scalar type of MultibodyPlant.

    Raises:
        ValueError: naming the offending joint, its type, or the order found.
    """
    if not plant.is_finalized():
        raise ValueError("The MultibodyPlant must be finalized (call plant.Finalize()) first.")
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_positions() == 0 and joint.num_velocities() == 0:
            continue  # A weld (URDF "fixed") joint adds no coordinates.
        if joint.type_name() == _PLANAR_JOINT_TYPE:
            continue
        if joint.type_name() not in _SINGLE_DOF_JOINT_TYPES or joint.num_positions() != 1:
            raise ValueError(
                f"Joint {joint.name()!r} is of type {joint.type_name()!r} with "
                f"{joint.num_positions()} positions and {joint.num_velocities()} velocities; only "
                "single-DOF prismatic or revolute joints, planar joints and fixed joints are "
                "supported, so that "
                "Drake's q and v are the paper's q and qdot. (A link without a joint to its parent "
                "becomes a free body with a floating joint named after the link.)"
            )
    if plant.num_positions() != plant.num_velocities():
        raise ValueError(
            f"The plant has {plant.num_positions()} positions but {plant.num_velocities()} "
            "velocities; the paper's model needs q and qdot of the same size."
        )
    ValidatePlantMassProperties(plant)
    if expected_joint_names is None:
        return
    expected = tuple(expected_joint_names)
    found = tuple(j.name() for j in _JointsInPositionOrder(plant))
    if found != expected:
        raise ValueError(
            f"The plant's positions are the joints {list(found)} (in this order); expected exactly "
            f"{list(expected)}, the order of the paper's q."
        )


def LoadMobileManipulatorPlant(
    urdf_path: str | os.PathLike[str],
    time_step: float = 0.0,
    *,
    expected_joint_names: Sequence[str] | None = None,
    strict_parsing: bool = False,
) -> MultibodyPlant:
    """A finalized MultibodyPlant (float) of the robot in ``urdf_path``, without a SceneGraph.

    Args:
        urdf_path: the URDF (a robot's ``urdf_path``).
        time_step: 0 for a continuous plant (the default), > 0 for a discrete one.
        expected_joint_names: the joints that must be positions 0, 1, ... in this order (None:
            accept any order). See :func:`ValidateMobileManipulatorPlant`.
        strict_parsing: make the parser's warnings errors (then raised as ValueError).

    Raises:
        FileNotFoundError: ``urdf_path`` does not exist.
        ValueError: the URDF is malformed (the message names the file and quotes the parser),
            a link's mass properties are not physical (named, with the value and the rule, see
            :mod:`mm_drake.dynamics.mass_properties`), a joint is not single-DOF
            prismatic/revolute (named, with its type), or the positions are not in the expected
            order.
    """
    time_step = CheckTimeStep(time_step)
    plant = MultibodyPlant(time_step=time_step)
    ParseUrdf(plant, urdf_path, strict_parsing)
    plant.Finalize()
    ValidateMobileManipulatorPlant(plant, expected_joint_names)
    return plant


def AddMobileManipulatorToBuilder(
    builder: DiagramBuilder,
    urdf_path: str | os.PathLike[str],
    time_step: float = 0.0,
    *,
    expected_joint_names: Sequence[str] | None = None,
    strict_parsing: bool = False,
    finalize: bool = True,
) -> tuple[MultibodyPlant, SceneGraph, ModelInstanceIndex]:
    """Adds a MultibodyPlant and a SceneGraph (``AddMultibodyPlantSceneGraph``) to ``builder``
    and the robot in ``urdf_path`` to the plant, with its visual geometry (e.g. for Meshcat).

    Args are those of :func:`LoadMobileManipulatorPlant`, and ``finalize``: finalize the plant
    and validate it (default). With ``finalize=False`` the caller may add more to the plant, then
    calls ``plant.Finalize()`` and :func:`ValidateMobileManipulatorPlant` itself.

    Returns:
        (plant, scene_graph, model_instance).

    Raises:
        As :func:`LoadMobileManipulatorPlant`.
    """
    time_step = CheckTimeStep(time_step)
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    model_instance = ParseUrdf(plant, urdf_path, strict_parsing)
    if finalize:
        plant.Finalize()
        ValidateMobileManipulatorPlant(plant, expected_joint_names)
    return plant, scene_graph, model_instance


def PositionNames(plant: MultibodyPlant_) -> list[str]:
    """The name of each of ``plant``'s positions, in Drake's order: a one-position joint's name;
    a planar joint's ``<name>_x``, ``_y``, ``_theta``."""
    names = [""] * plant.num_positions()
    for joint in _JointsInPositionOrder(plant):
        if joint.num_positions() == 1:
            names[joint.position_start()] = joint.name()
        else:
            suffixes = ("x", "y", "theta") if joint.type_name() == _PLANAR_JOINT_TYPE else [
                str(i) for i in range(joint.num_positions())]
            for k, suffix in enumerate(suffixes):
                names[joint.position_start() + k] = f"{joint.name()}_{suffix}"
    return names
