"""One description from two: an arm's URDF mounted on a base's, the text
:func:`~mm_drake.robots.mount.MountArm` writes.

The arm's links, joints, transmissions and actuators are renamed with a prefix (and every
reference to them inside its elements), its ``world`` link (if it has one) dropped and the
joints from it hung on the base's link, the materials both files define differently renamed
(the same ones kept once), every relative mesh and texture filename made a ``file://`` URI of
the absolute path (the result is written elsewhere), and a comment at the top says where each
part came from.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING

from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.description.elements import (
    AddFixedJoint,
    Comment,
    DocumentText,
    Element,
    FormatNumbers,
    ParseUrdfXml,
    SetOrigin,
    XmlElement,
)
from mm_drake.description.tree import UrdfDescription

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = ["MountedText"]


def _Rename(element: XmlElement, links: dict, joints: dict, others: dict) -> None:
    """Applies the arm's renaming (old name -> prefixed) to one top-level element and to every
    reference inside it."""
    tag = element.tag
    if tag == "link":
        element.set("name", links[element.get("name")])
    elif tag == "joint" or tag.endswith(":joint"):
        element.set("name", joints[element.get("name")])
    elif tag == "transmission" and element.get("name"):
        element.set("name", others[element.get("name")])
    for child in element.iter():
        if child.get("link") in links:  # <parent>, <child>, drake:member, ...
            child.set("link", links[child.get("link")])
        if child.tag == "mimic" and child.get("joint") in joints:
            child.set("joint", joints[child.get("joint")])
        if tag == "transmission" and child is not element:
            if child.tag == "joint" and child.get("name") in joints:
                child.set("name", joints[child.get("name")])
            elif child.tag == "actuator" and child.get("name") in others:
                child.set("name", others[child.get("name")])
        reference = child.get("reference")
        if reference in links:
            child.set("reference", links[reference])
        elif reference in joints:
            child.set("reference", joints[reference])


def _Filenames(element: XmlElement, base_directory: Path) -> None:
    """Relative mesh and texture paths as file:// URIs of absolute paths."""
    for child in element.iter():
        if child.tag in ("mesh", "texture") and child.get("filename"):
            name = child.get("filename")
            if "://" in name:
                continue
            path = Path(name)
            path = path if path.is_absolute() else (base_directory / path).resolve()
            child.set("filename", "file://" + str(path))


def _Material(element: XmlElement) -> tuple:
    """A global material's content, to compare two of the same name."""
    return tuple((c.tag, tuple(sorted(c.attrib.items()))) for c in element)


def _Header(arm: UrdfDescription, base: UrdfDescription, parent_link, xyz, rpy, prefix,
            arm_roots) -> XmlElement:
    text = f"""
  {arm.name} mounted on {base.name}: written by mm_drake (robots.mount.MountArm).
  Base: {base.path} (root link {base.root_link!r}).
  Arm: {arm.path} (root link {arm.root_link!r}), names prefixed {prefix!r}.
  Mount: {', '.join(arm_roots)} fixed to {parent_link!r} at xyz = ({FormatNumbers(xyz)}) m,
  rpy = ({FormatNumbers(rpy)}) rad.
"""
    return Comment(text.replace("--", "- -"))


def MountedText(arm: UrdfDescription, base: UrdfDescription, parent_link: str,
                X_PA: RigidTransform, xyz: npt.ArrayLike, rpy: npt.ArrayLike, prefix: str,
                name: str | None) -> str:
    """The URDF text of ``arm`` fixed to the link ``parent_link`` of ``base`` at X_PA (``xyz``
    [m] and ``rpy`` [rad] as given, for the mounting joint and the comment), the arm's names
    prefixed by ``prefix``, the robot named ``name`` (default ``<arm>_on_<base>``); see the
    module docstring. The caller has checked the arguments.

    Raises:
        ValueError: a name both files use (after the prefix), a mounting joint's name that is
            taken, a joint from the arm's ``world`` link that is not fixed.
    """
    arm_tree = ParseUrdfXml(arm.source.encode("utf-8"), str(arm.path))
    base_tree = ParseUrdfXml(base.source.encode("utf-8"), str(base.path))
    # The arm's names, prefixed; its world link dropped.
    world = arm.root_link == "world"
    links = {n: prefix + n for n in arm.links if not (world and n == "world")}
    joints = {n: prefix + n for n in arm.joints}
    others = {}
    for element in arm_tree.findall("transmission"):
        if element.get("name"):
            others[element.get("name")] = prefix + element.get("name")
        for actuator in element.findall("actuator"):
            if actuator.get("name"):
                others[actuator.get("name")] = prefix + actuator.get("name")
    clashes = sorted(set(links.values()) & set(base.links)) + \
        sorted(set(joints.values()) & set(base.joints))
    if clashes:
        raise ValueError(f"MountArm: the arm {arm.path} and the base {base.path} both name "
                         f"{clashes}; pass prefix= (e.g. prefix='arm_') to rename the arm's")
    mount_name = f"{prefix}{arm.root_link}_mount_joint"
    if mount_name in base.joints or mount_name in joints.values():
        raise ValueError(f"MountArm: the mounting joint's name {mount_name!r} is taken; pass "
                         "another prefix=")

    robot = Element("robot", {"name": name or f"{arm.name}_on_{base.name}"})
    mount_roots = [arm.root_link] if not world else \
        [j.child for j in arm.ChildJoints("world")]
    robot.append(_Header(arm, base, parent_link, xyz, rpy, prefix,
                         [prefix + r for r in mount_roots]))
    base_materials = {}
    for element in base_tree:
        element = copy.deepcopy(element)
        _Filenames(element, base.base_directory)
        if element.tag == "material" and element.get("name"):
            base_materials[element.get("name")] = _Material(element)
        robot.append(element)
    materials = {}
    for element in arm_tree.findall("material"):
        material = element.get("name")
        if material in base_materials and base_materials[material] != _Material(element):
            materials[material] = f"{prefix or arm.name + '_'}{material}"
    for element in arm_tree:
        element = copy.deepcopy(element)
        tag = element.tag
        if tag == "link" and world and element.get("name") == "world":
            continue
        if tag == "material" and element.get("name") in base_materials and \
                element.get("name") not in materials:
            continue  # the same material as the base's: kept once
        if tag == "joint" and world and element.find("parent") is not None and \
                element.find("parent").get("link") == "world":
            joint = arm.joints[element.get("name")]
            if joint.type != "fixed":
                raise ValueError(f"MountArm: the arm {arm.path} hangs {joint.name!r} "
                                 f"({joint.type}) from its 'world' link; only a fixed joint "
                                 "there can be mounted")
            X_PJ = X_PA.multiply(joint.X_PJ)
            SetOrigin(element, X_PJ.translation(), RollPitchYaw(X_PJ.rotation()).vector())
        _Rename(element, links, joints, others)  # "world" is no name of the arm's any more
        if tag == "joint" and world and element.find("parent").get("link") == "world":
            element.find("parent").set("link", parent_link)
        for child in element.iter():
            if child.tag == "material" and child.get("name") in materials:
                child.set("name", materials[child.get("name")])
        _Filenames(element, arm.base_directory)
        robot.append(element)
    if not world:
        AddFixedJoint(robot, mount_name, parent_link, links[arm.root_link], FormatNumbers(xyz),
                      FormatNumbers(rpy), origin_first=True)
    return DocumentText(robot)
