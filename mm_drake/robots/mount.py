"""A mobile manipulator composed from an arm's URDF and a base's: :func:`MountArm`.

Published arms (example-robot-data's Panda, the UR arms, ...) are fixed-base descriptions; a
mobile manipulator is that arm fixed on a wheeled base. ``MountArm(arm, base, parent_link=...,
xyz=..., rpy=...)`` writes ONE URDF holding both: every element of the base's file, then every
element of the arm's, and a ``fixed`` joint from the base's ``parent_link`` to the arm's root
link at the pose X_PA = Trans(xyz) · RPY(rpy) (the arm's root frame A in the parent link's frame
P; m and rad). The file reads with :func:`~mm_drake.robots.from_urdf.FromUrdf` like any other
(its root link is the base's), and with Drake, ROS tools and Pinocchio.

Details:

- An arm whose root link is ``world`` (the UR files: a massless ``world`` link and a fixed
  ``world_joint`` to ``base_link``) loses that link: each joint from ``world`` (it must be
  fixed) hangs from ``parent_link`` instead, its origin the mounting pose times its own.
- ``prefix`` is put before every link, joint, transmission and actuator name of the arm, and
  before the references to them (``<parent>``, ``<child>``, ``<mimic>``, a transmission's
  ``<joint>``, a ``gazebo`` element's ``reference``, any ``link`` attribute); a name the base
  also uses is refused, naming it, so that no link or joint is silently shadowed.
- A material both files define with different colours or textures is renamed in the arm's
  elements (``<prefix or arm name>_<material>``); one they define alike is kept once.
- Mesh and texture filenames: ``package://`` (and ``model://``, ``file://``) URIs are kept as
  written — they resolve wherever the package is known, as they did for the source files (every
  one is resolved once when the result is read back); a relative path becomes a ``file://`` URI
  of the absolute path, since the result is written elsewhere.
- The result is read back (:func:`~mm_drake.description.read.ReadUrdfDescription`:
  one tree, every mesh resolved) before it is returned.
"""

from __future__ import annotations

import copy
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.description.elements import ParseUrdfXml
from mm_drake.description.packages import ResolveUrdfPath
from mm_drake.description.read import ReadUrdfDescription
from mm_drake.description.tree import UrdfDescription
from mm_drake.validation import FiniteVector

__all__ = ["MOUNTED_FOLDER", "MountArm"]

#: The sub-folder of mm_drake's cache folder where ``MountArm(..., out=None)`` writes.
MOUNTED_FOLDER = "mounted"


def _Resolve(what: str, urdf, package_paths) -> Path:
    try:
        return ResolveUrdfPath(urdf, package_paths)
    except ValueError as err:
        raise ValueError(f"MountArm: {what}: {err}") from None


def _FormatNumbers(values) -> str:
    return " ".join(repr(float(v) + 0.0) for v in values)


def _Rename(element: ET.Element, links: dict, joints: dict, others: dict) -> None:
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


def _Filenames(element: ET.Element, base_directory: Path) -> None:
    """Relative mesh and texture paths as file:// URIs of absolute paths."""
    for child in element.iter():
        if child.tag in ("mesh", "texture") and child.get("filename"):
            name = child.get("filename")
            if "://" in name:
                continue
            path = Path(name)
            path = path if path.is_absolute() else (base_directory / path).resolve()
            child.set("filename", "file://" + str(path))


def _Material(element: ET.Element) -> tuple:
    """A global material's content, to compare two of the same name."""
    return tuple((c.tag, tuple(sorted(c.attrib.items()))) for c in element)


def _Header(arm: UrdfDescription, base: UrdfDescription, parent_link, xyz, rpy, prefix,
            arm_roots) -> ET.Comment:
    text = f"""
  {arm.name} mounted on {base.name}: written by mm_drake (robots.mount.MountArm).
  Base: {base.path} (root link {base.root_link!r}).
  Arm: {arm.path} (root link {arm.root_link!r}), names prefixed {prefix!r}.
  Mount: {', '.join(arm_roots)} fixed to {parent_link!r} at xyz = ({_FormatNumbers(xyz)}) m,
  rpy = ({_FormatNumbers(rpy)}) rad.
"""
    return ET.Comment(text.replace("--", "- -"))


def MountArm(arm_urdf: str | os.PathLike[str], base_urdf: str | os.PathLike[str], *,
             parent_link: str, xyz: Sequence[float] = (0.0, 0.0, 0.0),
             rpy: Sequence[float] = (0.0, 0.0, 0.0), prefix: str = "",
             out: str | os.PathLike[str] | None = None, name: str | None = None,
             package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> Path:
    """Writes the URDF of an arm fixed on a base (see the module docstring) and returns its
    path.

    Args:
        arm_urdf, base_urdf: the two URDF files (paths, or ``package://`` URIs).
        parent_link: the base's link the arm is fixed to.
        xyz, rpy: the pose X_PA of the arm's root frame in that link's frame (m; rad, URDF's
            roll-pitch-yaw).
        prefix: put before every name of the arm (e.g. ``"arm_"``); needed when the two files
            share a link or joint name.
        out: the file to write (its folder is created); default: a file named by the inputs'
            hash in mm_drake's cache folder (``MM_DRAKE_CACHE_DIR``, else the user's cache
            folder), sub-folder ``mounted``.
        name: the robot's name (default ``<arm>_on_<base>``).
        package_paths: package name → folder for ``package://`` URIs of either file.

    Raises:
        ValueError: naming the file and what is wrong: a file that does not read, an unknown
            parent link (with close names), a bad pose, a name both files use, an arm whose
            ``world`` link holds a joint that is not fixed, an output that cannot be written.
    """
    arm_file = _Resolve("the arm", arm_urdf, package_paths)
    base_file = _Resolve("the base", base_urdf, package_paths)
    arm = ReadUrdfDescription(arm_file, package_paths=package_paths)
    base = ReadUrdfDescription(base_file, package_paths=package_paths)
    if not isinstance(parent_link, str) or parent_link not in base.links:
        base.CheckLink(str(parent_link))
    xyz = FiniteVector("xyz", xyz, 3, ("x", "y", "z"), owner="MountArm")
    rpy = FiniteVector("rpy", rpy, 3, ("roll", "pitch", "yaw"), owner="MountArm")
    if not isinstance(prefix, str):
        raise ValueError(f"MountArm: prefix must be a string; got {prefix!r}")
    X_PA = RigidTransform(RollPitchYaw(rpy), xyz)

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

    robot = ET.Element("robot", {"name": name or f"{arm.name}_on_{base.name}"})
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
            for origin in element.findall("origin"):
                element.remove(origin)
            element.insert(0, ET.Element("origin", {
                "xyz": _FormatNumbers(X_PJ.translation()),
                "rpy": _FormatNumbers(RollPitchYaw(X_PJ.rotation()).vector())}))
        _Rename(element, links, joints, others)  # "world" is no name of the arm's any more
        if tag == "joint" and world and element.find("parent").get("link") == "world":
            element.find("parent").set("link", parent_link)
        for child in element.iter():
            if child.tag == "material" and child.get("name") in materials:
                child.set("name", materials[child.get("name")])
        _Filenames(element, arm.base_directory)
        robot.append(element)
    if not world:
        joint = ET.SubElement(robot, "joint", {"name": mount_name, "type": "fixed"})
        ET.SubElement(joint, "origin", {"xyz": _FormatNumbers(xyz), "rpy": _FormatNumbers(rpy)})
        ET.SubElement(joint, "parent", {"link": parent_link})
        ET.SubElement(joint, "child", {"link": links[arm.root_link]})
    ET.indent(robot, space="  ")
    text = '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"

    if out is None:
        from mm_drake.codegen.compiled import CacheFolder

        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
        path = CacheFolder(MOUNTED_FOLDER) / f"{robot.get('name')}-{digest}.urdf"
    else:
        path = Path(out).expanduser()
        if path.is_dir():
            raise ValueError(f"MountArm: out={str(out)!r} is a folder; name the URDF file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not (out is None and path.is_file() and path.read_text() == text):
            # Whole or not at all (another process may be reading it: campaign workers loading
            # the same robot file): a temporary file in the folder, then renamed.
            with tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent,
                                             suffix=".tmp", delete=False) as handle:
                handle.write(text)
            try:
                os.replace(handle.name, path)
            finally:
                if os.path.exists(handle.name):
                    os.unlink(handle.name)
    except OSError as err:
        raise ValueError(f"MountArm: cannot write {str(path)!r} ({err.strerror or err})") \
            from None
    ReadUrdfDescription(path, package_paths=package_paths)  # one tree, every mesh resolved
    return path.resolve()
