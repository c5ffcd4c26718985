"""Changing a description's URDF text: every edit mm_drake makes before Drake reads a
description, in one place.

- ``WithFixedFrame``: one more link, a massless frame fixed to a link (a tool's centre point).
- ``WeldedValues`` / ``WeldedUrdfString``: the joints off a chain, and those locked, made
  ``fixed`` at their values, every filename an absolute ``file://`` URI, for Drake's
  ``Parser.AddModelsFromString``.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from pathlib import Path

from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.description.elements import (
    AddFixedJoint,
    FormatNumbers,
    LineTree,
    RemoveChildren,
    SetOrigin,
    SubElement,
    UrdfText,
)
from mm_drake.description.packages import FileUri, Resolver
from mm_drake.description.read import DescriptionFromXml
from mm_drake.description.tree import (
    CheckAngleSnap,
    CheckLockedJoints,
    CloseNames,
    JointDescription,
    JointPath,
    SnapAngles,
    Transform,
    UrdfDescription,
)

__all__ = [
    "DRAKE_COLLISION_MESH_EXTENSIONS",
    "WeldedUrdfString",
    "WeldedValues",
    "WithFixedFrame",
]

#: Mesh formats Drake can use for collision (it builds their convex hull); others (.stl,
#: .dae) are fine as visuals but make SceneGraph refuse the model as collision geometry.
DRAKE_COLLISION_MESH_EXTENSIONS = (".obj", ".vtk", ".gltf")


def WithFixedFrame(description: UrdfDescription, parent_link: str, name: str,
                   X_PF: RigidTransform) -> UrdfDescription:
    """The description with one more link, ``name``: a massless frame F fixed to
    ``parent_link`` at X_PF (a ``fixed`` joint ``<name>_joint``), e.g. a tool's centre point on
    the flange the file ends at. The same file (``path``) and packages; the text is the file's
    with the two elements added.

    Raises:
        ValueError: an unknown parent link (with close names), a name the file already uses
            for a link or that joint, or X_PF not a RigidTransform.
    """
    description.CheckLink(parent_link)
    if not isinstance(name, str) or not name:
        raise ValueError(f"the frame's name must be a non-empty string; got {name!r}")
    if name in description.links:
        raise ValueError(f"{description.Where()} already has a link named {name!r}; name the "
                         "new frame otherwise")
    joint_name = f"{name}_joint"
    if joint_name in description.joints:
        raise ValueError(f"{description.Where()} already has a joint named {joint_name!r}; "
                         "name the new frame otherwise")
    if not isinstance(X_PF, RigidTransform):
        raise ValueError(f"the frame's pose must be a pydrake RigidTransform; got {X_PF!r}")
    root = LineTree(description.source.encode("utf-8"), description.Where()).root
    SubElement(root, "link", {"name": name})
    AddFixedJoint(root, joint_name, parent_link, name, FormatNumbers(X_PF.translation()),
                  FormatNumbers(RollPitchYaw(X_PF.rotation()).vector()), origin_first=True)
    data = UrdfText(root).encode("utf-8")
    return DescriptionFromXml(data, description.Where(), description.base_directory,
                              description.path, dict(description.packages))


def _CheckPointMassLinks(description, links) -> frozenset:
    if isinstance(links, str):
        links = (links,)
    out = set()
    for name in links:
        if name not in description.links:
            raise ValueError(f"point-mass link {name!r} is not a link of "
                             f"{description.Where()}; {CloseNames(name, description.links)}")
        if description.links[name].mass <= 0.0:
            raise ValueError(f"point-mass link {name!r} has no mass; a point mass needs a "
                             "positive <mass>")
        out.add(name)
    return frozenset(out)



def WeldedValues(description: UrdfDescription,
                 path: str | Iterable[str | JointDescription] | None = None,
                 locked_joints: Mapping[str, float] | None = None,
                 moving_joints: Collection[str] = ()) -> dict[str, float | None]:
    """Which joints ``WeldedUrdfString`` welds, at which values: every locked joint; with a
    path, every moving joint off it (at its locked value, else 0) except those in
    ``moving_joints`` (joints off the path that keep moving, e.g. a wheel-level model's wheels);
    a mimic joint whose joint is welded (at multiplier · value + offset, unless locked itself).
    Floating and planar joints off the path are welded at their origin (value None here)."""
    locked = CheckLockedJoints(description, locked_joints)
    on_path = set()
    if path is not None:
        on_path = {j.name for j in JointPath(description, path)}
    for name in moving_joints:
        if name not in description.joints or not description.joints[name].is_moving:
            raise ValueError(f"moving joint {name!r} is not a revolute, continuous or prismatic "
                             f"joint of {description.Where()}; "
                             f"{CloseNames(name, description.joints)}")
        if name in locked:
            raise ValueError(f"joint {name!r} cannot both keep moving and be locked")
    on_path |= set(moving_joints)
    welded = dict(locked)
    if path is not None:
        for joint in description.joints.values():
            if joint.name in on_path or joint.type == "fixed" or joint.name in welded:
                continue
            if joint.type in ("floating", "planar"):
                welded[joint.name] = None
            elif joint.mimic is None:
                welded[joint.name] = 0.0
    # Mimic joints follow their joint when it is welded; off the path they are welded anyway
    # (at the value their joint has at 0 if that joint moves).
    changed = True
    while changed:
        changed = False
        for joint in description.joints.values():
            if joint.mimic is None or joint.name in welded:
                continue
            master = joint.mimic.joint
            if master in welded:
                value = welded[master] or 0.0
            elif path is not None and joint.name not in on_path:
                value = 0.0
            else:
                continue
            welded[joint.name] = joint.mimic.multiplier * value + joint.mimic.offset
            changed = True
    return welded


def WeldedUrdfString(description: UrdfDescription,
                     path: str | Iterable[str | JointDescription] | None = None,
                     locked_joints: Mapping[str, float] | None = None,
                     drop_unsupported_collision_meshes: bool = False, angle_snap: float = 0.0,
                     point_mass_links: str | Iterable[str] = (),
                     moving_joints: Collection[str] = ()) -> str:
    """The URDF text with joints welded at their values (see ``WeldedValues``): each becomes
    ``fixed`` with its value folded into its origin (revolute/continuous: origin · Rot(axis,
    value); prismatic: origin · Trans(axis · value)), loses its axis, limit, dynamics, mimic and
    the ``<transmission>`` that drives it. Every mesh and texture filename becomes an absolute
    ``file://`` URI (Drake refuses relative and plain absolute paths in a string), so Drake's
    ``Parser.AddModelsFromString(text, "urdf")`` reads it without a package map.

    ``drop_unsupported_collision_meshes`` removes ``<collision>`` meshes whose format Drake
    cannot use for collision (anything but .obj, .vtk, .gltf: Drake's SceneGraph refuses
    .stl and .dae there); visuals stay.

    ``angle_snap`` (as in ``ChainToJointChain``, at most 1e-6 rad): every joint origin's
    roll/pitch/yaw within this of a multiple of π/2 becomes that multiple, so that a plant of
    this text and a chain made with the same ``angle_snap`` describe the same robot.

    ``point_mass_links`` (link names): each keeps its mass and centre of mass but gets a zero
    rotational inertia, a point mass (for tiny links, sensors or antennas of a few mg, whose file
    gives an inertia no body can have).

    ``moving_joints``: joints off the path that are not welded (see ``WeldedValues``).
    """
    CheckAngleSnap(angle_snap)
    point_masses = _CheckPointMassLinks(description, point_mass_links)
    welded = WeldedValues(description, path, locked_joints, moving_joints)
    at = description.Where()
    # expat without namespace processing keeps prefixed tags (drake:..., gazebo's) literally,
    # as Drake's parser reads them.
    root = LineTree(description.source.encode("utf-8"), at).root
    resolver = Resolver.FromPackages(description.base_directory, description.packages, at)
    for element in root.findall("joint"):
        name = element.get("name")
        joint = description.joints[name]
        rpy = SnapAngles(joint.rpy, angle_snap)
        if name not in welded:
            if rpy != joint.rpy:
                SetOrigin(element, joint.xyz, rpy)
            continue
        value = welded[name]
        X = Transform(joint.xyz, rpy)
        if value is not None and value != 0.0:
            X = X.multiply(joint.MotionTransform(value))
        element.set("type", "fixed")
        RemoveChildren(element, ("axis", "limit", "dynamics", "mimic", "safety_controller",
                                 "calibration"))
        if value is None or value == 0.0:
            xyz = joint.xyz
        else:
            xyz, rpy = X.translation(), RollPitchYaw(X.rotation()).vector()
        SetOrigin(element, xyz, rpy)
    for transmission in root.findall("transmission"):
        names = {j.get("name") for j in transmission.findall("joint")}
        if names & set(welded):
            root.remove(transmission)
    for link in root.findall("link"):
        if link.get("name") in point_masses:
            inertia = link.find("inertial/inertia")
            if inertia is not None:
                for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                    inertia.set(key, "0")
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if drop_unsupported_collision_meshes and mesh is not None and \
                    Path(mesh.get("filename", "")).suffix.lower() \
                    not in DRAKE_COLLISION_MESH_EXTENSIONS:
                link.remove(collision)
        for element in link.iter():
            if element.tag in ("mesh", "texture") and element.get("filename"):
                element.set("filename", FileUri(resolver(element.get("filename"), at)))
    for material in root.findall("material"):
        for texture in material.findall("texture"):
            if texture.get("filename"):
                texture.set("filename", FileUri(resolver(texture.get("filename"), at)))
    return UrdfText(root)
