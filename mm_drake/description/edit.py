"""Changing a description's URDF text: every edit mm_drake makes before Drake reads a
description, in one place.

- ``WithFixedFrame``: one more link, a massless frame fixed to a link (a tool's centre point).
- ``WeldedValues`` / ``WeldedUrdfString``: the joints off a chain, and those locked, made
  ``fixed`` at their values, every filename an absolute ``file://`` URI, for Drake's
  ``Parser.AddModelsFromString``.
- inertias: ``ChainBodies`` (the bodies a moving joint turns, and what every other link is
  welded to), ``WithInertials`` (a link's centre of mass and rotational inertia replaced, as
  :mod:`mm_drake.robots.repairs` repairs them), ``WithWeldedSphere`` (a payload).
- ``WithoutElements``, ``WithRobotName``, ``WithVisualMeshes``, ``JointChildLinks``,
  ``ContactText`` (the contact twin's text and contact spheres).
- ``WithoutWhatDrakeIgnores``: what Drake's URDF parser warns about and then ignores, at every
  plant made (a PR2 plant: 34 warnings), removed and counted: joints' ``<safety_controller>``
  and ``<calibration>``; the ``friction`` of ``<dynamics>`` (neither Drake's plant nor eq. 7 has
  joint friction); a ``<link>``'s ``type`` attribute (a legacy attribute, e.g. PR2's
  ``type="laser"``); ``<mechanicalReduction>`` (Drake does not support a reduction other than 1
  and ignores it); transmissions of other types than ``SimpleTransmission`` and transmissions of
  joints that are fixed (Drake skips both).

The edits take URDF text (or a description) and return new text (``WithFixedFrame``: a new
description), never changing their input, so that what went into a plant can be read and
compared.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.description.elements import (
    AddFixedJoint,
    AddInertial,
    ElementFromText,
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
    "ChainBodies",
    "ContactText",
    "JointChildLinks",
    "WeldedUrdfString",
    "WeldedValues",
    "WithFixedFrame",
    "WithInertials",
    "WithRobotName",
    "WithVisualMeshes",
    "WithWeldedSphere",
    "WithoutElements",
    "WithoutWhatDrakeIgnores",
]

#: Mesh formats Drake can use for collision (it builds their convex hull); others (.stl,
#: .dae) are fine as visuals but make SceneGraph refuse the model as collision geometry.
DRAKE_COLLISION_MESH_EXTENSIONS = (".obj", ".vtk", ".gltf")
#: The entries of ``<inertia>``, in the order of a rotational inertia's moments then products.
_INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")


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


# ---- inertias ----------------------------------------------------------------------------------
def ChainBodies(text: str) -> tuple[set[str], dict[str, str]]:
    """(the chain bodies of URDF text: its root link and the child of every joint that is not
    fixed; for every other link, the chain body it is welded to)."""
    root = ElementFromText(text)
    parent_of, moving_child = {}, set()
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        parent_of[child.get("link")] = parent.get("link")
        if joint.get("type") != "fixed":
            moving_child.add(child.get("link"))
    links = [link.get("name") for link in root.findall("link")]
    bodies = {name for name in links if name not in parent_of} | moving_child
    welded_to = {}
    for name in links:
        current = name
        while current not in bodies and current in parent_of:
            current = parent_of[current]
        welded_to[name] = current
    return bodies, welded_to


def WithInertials(text: str, inertials: Mapping[str, tuple[Iterable[float], np.ndarray]]) -> str:
    """URDF text with the ``<inertial>`` of each link named in ``inertials`` given a new centre of
    mass p_LCm [m] (its origin, rpy 0) and rotational inertia I about it [kg m², 3 x 3]; the mass
    stays. Each link must have an ``<inertial>`` with an ``<inertia>``."""
    root = ElementFromText(text)
    for link in root.findall("link"):
        if link.get("name") not in inertials:
            continue
        p_LCm, I = inertials[link.get("name")]
        inertial = link.find("inertial")
        SetOrigin(inertial, p_LCm, "0 0 0")
        inertia = inertial.find("inertia")
        values = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        for key, value in zip(_INERTIA_KEYS, values):
            inertia.set(key, repr(float(value) + 0.0))
    return UrdfText(root)


def WithWeldedSphere(text: str, parent_link: str, link: str, joint: str, mass: float,
                     radius: float) -> str:
    """URDF text with one more link, ``link``: a uniform solid sphere of ``mass`` [kg] and
    ``radius`` [m] (its visual a sphere), welded to ``parent_link`` at its origin by the fixed
    joint ``joint``."""
    root = ElementFromText(text)
    element = SubElement(root, "link", {"name": link})
    moment = repr(0.4 * mass * radius**2)
    AddInertial(element, repr(float(mass)), {"ixx": moment, "ixy": "0", "ixz": "0",
                                             "iyy": moment, "iyz": "0", "izz": moment})
    visual = SubElement(element, "visual", {"name": link})
    geometry = SubElement(visual, "geometry")
    SubElement(geometry, "sphere", {"radius": repr(radius)})
    AddFixedJoint(root, joint, parent_link, link)
    return UrdfText(root)


# ---- elements removed, renamed, replaced ---------------------------------------------------------
def WithoutElements(text: str, joints: Collection[str] = (), links: Collection[str] = ()
                    ) -> str:
    """URDF text without the ``<joint>`` elements named in ``joints`` and the ``<link>`` elements
    named in ``links`` (nothing else changes: the caller keeps the tree whole)."""
    root = ElementFromText(text)
    for tag, names in (("joint", joints), ("link", links)):
        for element in list(root.findall(tag)):
            if element.get("name") in names:
                root.remove(element)
    return UrdfText(root)


def WithRobotName(text: str, name: Callable[[str], str]) -> str:
    """URDF text with the ``<robot>``'s name replaced by ``name(old name)`` (``"robot"`` where it
    has none)."""
    root = ElementFromText(text)
    root.set("name", name(root.get("name", "robot")))
    return UrdfText(root)


def JointChildLinks(text: str) -> dict[str, str]:
    """Each ``<joint>``'s name → its child link, in URDF text."""
    return {joint.get("name"): joint.find("child").get("link")
            for joint in ElementFromText(text).findall("joint")}


def WithVisualMeshes(text: str, replace: Callable[[str], str | None]) -> str:
    """URDF text with every visual mesh's filename ``f`` replaced by ``replace(f)`` where that is
    not None; ``text`` itself if none is replaced."""
    root = ElementFromText(text)
    changed = False
    for mesh in root.findall("link/visual/geometry/mesh"):
        new = replace(mesh.get("filename", ""))
        if new is not None:
            mesh.set("filename", new)
            changed = True
    return UrdfText(root) if changed else text


def ContactText(text: str, root_link: str, wheel_links: Collection[str], wheel_radius: float
                ) -> tuple[str, list[tuple[str, tuple[float, ...], float, bool]]]:
    """(the text without collision geometry and transmissions, the contact spheres as (link,
    centre in the link's frame, radius, is a wheel)): one per driven wheel (its collision's
    centre, the wheel radius; the link's origin if it has no collision), and every collision
    sphere rigid with the root link (joined to it by fixed joints only)."""
    root = ElementFromText(text)
    rigid = _RigidWithRoot(root, root_link)
    spheres = []
    for link in root.findall("link"):
        name = link.get("name")
        for collision in link.findall("collision"):
            shape = collision.find("geometry")
            shape = shape[0] if shape is not None and len(shape) else None
            if name in wheel_links:
                spheres.append((name, _Xyz(collision), wheel_radius, True))
            elif name in rigid and shape is not None and shape.tag == "sphere":
                spheres.append((name, _Xyz(collision), float(shape.get("radius")), False))
            link.remove(collision)
    for link_name in wheel_links:
        if not any(s[0] == link_name for s in spheres):
            spheres.append((link_name, (0.0, 0.0, 0.0), wheel_radius, True))
    for transmission in root.findall("transmission"):
        root.remove(transmission)
    return UrdfText(root), spheres


def _RigidWithRoot(root, root_link):
    """Links joined to the root link by fixed joints only."""
    children = {}
    for joint in root.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(
            (joint.get("type"), joint.find("child").get("link")))
    rigid, stack = {root_link}, [root_link]
    while stack:
        for kind, child in children.get(stack.pop(), []):
            if kind == "fixed" and child not in rigid:
                rigid.add(child)
                stack.append(child)
    return rigid


def _Xyz(element):
    origin = element.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0)
    return tuple(float(v) for v in origin.get("xyz", "0 0 0").split())


# ---- what Drake's parser ignores -----------------------------------------------------------------
def WithoutWhatDrakeIgnores(text: str) -> tuple[str, dict[str, int]]:
    """(the URDF text without the elements and attributes Drake's parser ignores with a warning,
    how many of each kind went); see the module docstring. The keys of the counts are plain
    words (``"<mechanicalReduction>"``, ...); kinds not found are left out."""
    root = ElementFromText(text)
    removed: dict[str, int] = {}

    def Count(what, k=1):
        if k:
            removed[what] = removed.get(what, 0) + k

    fixed = set()
    for joint in root.findall("joint"):
        if joint.get("type") == "fixed":
            fixed.add(joint.get("name"))
        for tag in ("safety_controller", "calibration"):
            for child in joint.findall(tag):
                joint.remove(child)
                Count(f"<{tag}>")
        for dynamics in joint.findall("dynamics"):
            if dynamics.attrib.pop("friction", None) is not None:
                Count("joint friction")
    for link in root.findall("link"):
        if link.attrib.pop("type", None) is not None:
            Count("link 'type' attributes")
    for transmission in root.findall("transmission"):
        kind = transmission.find("type")
        kind = (kind.text or "") if kind is not None else transmission.get("type", "")
        if "SimpleTransmission" not in kind:
            root.remove(transmission)
            Count("transmissions not of type SimpleTransmission")
            continue
        joints = {j.get("name") for j in transmission.findall("joint")}
        if joints and joints <= fixed:
            root.remove(transmission)
            Count("transmissions of fixed joints")
            continue
        for holder in (transmission, *transmission.findall("actuator")):
            for child in holder.findall("mechanicalReduction"):
                holder.remove(child)
                Count("<mechanicalReduction>")
    return UrdfText(root), removed
