"""Reading a URDF into a :class:`~mm_drake.description.tree.UrdfDescription`.

``ReadUrdfDescription(path, package_paths)`` parses with the standard library's expat (so that
every error names the file and the line), checks the tree (one root link; no link the child of
two joints, no cycle; joints name known links; mimic joints name known joints; moving joints
have a non-zero axis, normalized as Drake does) and resolves every mesh filename to an absolute
path: relative names against the URDF's folder, ``file://`` URIs, and ``package://name/...``
(or ``model://``) through Drake's ``PackageMap`` (:mod:`.packages`).
``UrdfDescriptionFromString`` does the same for text.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from mm_drake.description.elements import LineTree
from mm_drake.description.packages import MakePackageMap, Resolver
from mm_drake.description.tree import (
    JOINT_TYPES,
    ZERO_AXIS,
    CloseNames,
    GeometrySummary,
    JointDescription,
    JointLimits,
    LinkDescription,
    MimicDescription,
    UrdfDescription,
)

__all__ = ["DescriptionFromXml", "ReadUrdfDescription", "UrdfDescriptionFromString"]


def _Numbers(tree, element, attribute, count, default, what):
    text = element.get(attribute) if element is not None else None
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{tree.At(element)}: {what}: {attribute}={text!r} must be {count} "
                         "finite number" + ("s" if count > 1 else ""))
    return values if count > 1 else values[0]


def _Origin(tree, parent, what):
    origin = parent.find("origin")
    xyz = _Numbers(tree, origin, "xyz", 3, (0.0, 0.0, 0.0), f"{what} <origin>")
    rpy = _Numbers(tree, origin, "rpy", 3, (0.0, 0.0, 0.0), f"{what} <origin>")
    return xyz, rpy


def _Geometry(tree, element, resolver, what) -> GeometrySummary:
    xyz, rpy = _Origin(tree, element, what)
    geometry = element.find("geometry")
    shapes = [] if geometry is None else list(geometry)
    if len(shapes) != 1:
        raise ValueError(f"{tree.At(element)}: {what} must hold one <geometry> with one shape; "
                         f"got {len(shapes)}")
    shape = shapes[0]
    kind = shape.tag
    name = element.get("name")
    where = f"{what} <{kind}>"
    if kind == "box":
        return GeometrySummary(kind, xyz, rpy, name,
                               size=_Numbers(tree, shape, "size", 3, None, where))
    if kind in ("cylinder", "capsule"):
        radius = _Numbers(tree, shape, "radius", 1, None, where)
        length = _Numbers(tree, shape, "length", 1, None, where)
        if radius is None or length is None:
            raise ValueError(f"{tree.At(shape)}: {where} needs radius and length")
        return GeometrySummary(kind, xyz, rpy, name, radius=radius, length=length)
    if kind == "sphere":
        radius = _Numbers(tree, shape, "radius", 1, None, where)
        if radius is None:
            raise ValueError(f"{tree.At(shape)}: {where} needs a radius")
        return GeometrySummary(kind, xyz, rpy, name, radius=radius)
    if kind == "mesh":
        filename = shape.get("filename")
        if not filename:
            raise ValueError(f"{tree.At(shape)}: {where} needs a filename")
        scale = _Numbers(tree, shape, "scale", 3, (1.0, 1.0, 1.0), where)
        return GeometrySummary(kind, xyz, rpy, name, filename=filename,
                               resolved_path=resolver(filename, tree.At(shape)), scale=scale)
    return GeometrySummary(kind, xyz, rpy, name)


def _Link(tree, element, resolver) -> LinkDescription:
    name = element.get("name")
    what = f"link {name!r}"
    inertial = element.find("inertial")
    mass, ixyz, irpy, inertia = 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 6
    if inertial is not None:
        ixyz, irpy = _Origin(tree, inertial, f"{what} <inertial>")
        mass = _Numbers(tree, inertial.find("mass"), "value", 1, 0.0, f"{what} <mass>")
        if mass < 0:
            raise ValueError(f"{tree.At(inertial)}: {what} has a negative mass {mass}")
        el = inertial.find("inertia")
        inertia = tuple(_Numbers(tree, el, key, 1, 0.0, f"{what} <inertia>")
                        for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
    visuals = tuple(_Geometry(tree, v, resolver, f"{what} <visual>")
                    for v in element.findall("visual"))
    collisions = tuple(_Geometry(tree, c, resolver, f"{what} <collision>")
                       for c in element.findall("collision"))
    return LinkDescription(name, mass, ixyz, irpy, inertia, inertial is not None, visuals,
                           collisions)


def _Joint(tree, element) -> JointDescription:
    name = element.get("name")
    what = f"joint {name!r}"
    joint_type = element.get("type")
    if joint_type not in JOINT_TYPES:
        raise ValueError(f"{tree.At(element)}: {what} has unknown type {joint_type!r}; "
                         f"expected one of {list(JOINT_TYPES)}")
    links = {}
    for tag in ("parent", "child"):
        el = element.find(tag)
        if el is None or not el.get("link"):
            raise ValueError(f"{tree.At(element)}: {what} needs <{tag} link=\"...\"/>")
        links[tag] = el.get("link")
    xyz, rpy = _Origin(tree, element, what)
    axis = _Numbers(tree, element.find("axis"), "xyz", 3, (1.0, 0.0, 0.0), f"{what} <axis>")
    if joint_type in ("revolute", "continuous", "prismatic", "planar") and \
            float(np.linalg.norm(axis)) < ZERO_AXIS:
        raise ValueError(f"{tree.At(element)}: {what} ({joint_type}) has a zero axis "
                         f"{list(axis)}; give a unit vector")
    limits = None
    el = element.find("limit")
    if el is not None:
        values = {key: _Numbers(tree, el, key, 1, None, f"{what} <limit>")
                  for key in ("lower", "upper", "effort", "velocity")}
        limits = JointLimits(**values)
        if limits.lower is not None and limits.upper is not None and limits.lower > limits.upper:
            raise ValueError(f"{tree.At(el)}: {what} has lower limit {limits.lower} > upper "
                             f"{limits.upper}")
    mimic = None
    el = element.find("mimic")
    if el is not None:
        if not el.get("joint"):
            raise ValueError(f"{tree.At(el)}: {what} <mimic> needs joint=\"...\"")
        mimic = MimicDescription(el.get("joint"),
                                 _Numbers(tree, el, "multiplier", 1, 1.0, f"{what} <mimic>"),
                                 _Numbers(tree, el, "offset", 1, 0.0, f"{what} <mimic>"))
    return JointDescription(name, joint_type, links["parent"], links["child"], xyz, rpy, axis,
                            limits, mimic)


def ReadUrdfDescription(path: str | os.PathLike[str],
                        package_paths: Mapping[str, str | os.PathLike[str]] | None = None
                        ) -> UrdfDescription:
    """Reads and validates a URDF file (see the module docstring). Raises ValueError naming
    the file and line of what is wrong."""
    file_path = Path(path).expanduser()
    if not file_path.is_file():
        raise ValueError(f"URDF file {str(path)!r} does not exist")
    file_path = file_path.resolve()
    return DescriptionFromXml(file_path.read_bytes(), str(file_path), file_path.parent, file_path,
                  package_paths)


def UrdfDescriptionFromString(text: str, base_directory: str | os.PathLike[str] | None = None,
                              package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
                              name: str = "<string>") -> UrdfDescription:
    """Reads and validates URDF text; relative mesh filenames resolve against
    ``base_directory`` (default the current folder)."""
    base = Path(base_directory).expanduser().resolve() if base_directory else Path.cwd()
    return DescriptionFromXml(text.encode("utf-8"), name, base, None, package_paths)


def DescriptionFromXml(data: bytes, where: str, base_directory: Path, path: Path | None,
                       package_paths: Mapping[str, str | os.PathLike[str]] | None
                       ) -> UrdfDescription:
    """The description of URDF bytes (see the module docstring): ``where`` names them in errors,
    relative filenames resolve against ``base_directory``, ``path`` is the file (or None)."""
    tree = LineTree(data, where)
    root = tree.root
    if root.tag != "robot":
        raise ValueError(f"{tree.At(root)}: the root element is <{root.tag}>; a URDF's is "
                         "<robot>")
    for element in root.iter():
        if element.tag.startswith("xacro:"):
            raise ValueError(f"{tree.At(element)}: <{element.tag}> is a xacro macro; expand "
                             "the file with xacro first")
    resolver = Resolver(base_directory, MakePackageMap(package_paths), where)
    links, joints = {}, {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise ValueError(f"{tree.At(element)}: a <link> needs a name")
        if name in links:
            raise ValueError(f"{tree.At(element)}: link name {name!r} appears twice")
        links[name] = _Link(tree, element, resolver)
    joint_elements = {}
    for element in root.findall("joint"):
        name = element.get("name")
        if not name:
            raise ValueError(f"{tree.At(element)}: a <joint> needs a name")
        if name in joints:
            raise ValueError(f"{tree.At(element)}: joint name {name!r} appears twice")
        joints[name] = _Joint(tree, element)
        joint_elements[name] = element
    if not links:
        raise ValueError(f"{where}: the robot has no links")
    # The tree.
    parent_joint, child_joints = {}, {}
    for name, joint in joints.items():
        at = tree.At(joint_elements[name])
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise ValueError(f"{at}: joint {name!r} names an unknown {role} link {link!r}; "
                                 f"{CloseNames(link, links)}")
        if joint.parent == joint.child:
            raise ValueError(f"{at}: joint {name!r} connects link {joint.parent!r} to itself")
        if joint.child in parent_joint:
            raise ValueError(
                f"{at}: link {joint.child!r} is the child of two joints, "
                f"{parent_joint[joint.child]!r} and {name!r}: that closes a kinematic loop, "
                "and a URDF describes a tree")
        parent_joint[joint.child] = name
        child_joints.setdefault(joint.parent, []).append(name)
        if joint.mimic is not None:
            if joint.mimic.joint not in joints:
                raise ValueError(f"{at}: joint {name!r} mimics an unknown joint "
                                 f"{joint.mimic.joint!r}; {CloseNames(joint.mimic.joint, joints)}")
            if joint.mimic.joint == name:
                raise ValueError(f"{at}: joint {name!r} mimics itself")
    for name, joint in joints.items():
        if joint.mimic is not None and not joints[joint.mimic.joint].is_moving:
            raise ValueError(f"{tree.At(joint_elements[name])}: joint {name!r} mimics joint "
                             f"{joint.mimic.joint!r}, which is {joints[joint.mimic.joint].type}")
    roots = [link for link in links if link not in parent_joint]
    if not roots:
        raise ValueError(f"{where}: every link is some joint's child: the joints form a cycle "
                         "(a URDF describes a tree with one root link)")
    if len(roots) > 1:
        raise ValueError(f"{where}: several root links {roots} (links that are no joint's "
                         "child); a URDF describes one tree: connect them with joints")
    reached, stack = set(), [roots[0]]
    while stack:
        link = stack.pop()
        reached.add(link)
        stack.extend(joints[j].child for j in child_joints.get(link, ()))
    if len(reached) != len(links):
        cycle = [link for link in links if link not in reached]
        raise ValueError(f"{where}: the links {cycle} form a closed chain (a cycle of joints) "
                         f"not connected to the root link {roots[0]!r}")
    return UrdfDescription(
        name=root.get("name") or "", links=MappingProxyType(links),
        joints=MappingProxyType(joints), root_link=roots[0],
        source=data.decode("utf-8", errors="replace"), path=path,
        base_directory=base_directory, packages=MappingProxyType(dict(resolver.packages)),
        _parent_joint=MappingProxyType(parent_joint),
        _child_joints=MappingProxyType({k: tuple(v) for k, v in child_joints.items()}),
    )
