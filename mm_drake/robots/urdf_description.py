"""A URDF file as a validated, immutable description: links, joints and the kinematic tree, and
what a wheeled mobile manipulator is built from (the chain from the root link to an end
effector, the driven wheels).

Frames (monogram notation): R the root link's frame (the link that is no joint's child), L a
link's frame, P a joint's parent link frame, J a joint's frame (URDF's ``<origin>`` is X_PJ; the
child link's frame is J moved by the joint), G a geometry's frame, Cm a link's centre of mass.
SI units, angles in rad.

Reading:

- ``ReadUrdfDescription(path, package_paths)`` parses with the standard library's expat (so
  that every error names the file and the line), checks the tree (one root link; no link the
  child of two joints, no cycle; joints name known links; mimic joints name known joints; moving
  joints have a non-zero axis, normalized as Drake does) and resolves every mesh filename to an
  absolute path: relative names against the URDF's folder, ``file://`` URIs, and
  ``package://name/...`` (or ``model://``) through Drake's ``PackageMap``.
- ``MakePackageMap(package_paths)`` is the map used: Drake's own packages, the ``package_paths``
  given (name → folder), the ROS_PACKAGE_PATH environment variable, and the packages that
  installed software registers in an ament resource index (``share/ament_index/
  resource_index/packages/<name>``, the package then at ``share/<name>``) under the prefixes of
  AMENT_PREFIX_PATH, under ``sys.prefix`` and under every ``cmeel.prefix`` folder on
  ``sys.path`` (where wheels built with cmeel install, e.g. the PyPI package
  ``example-robot-data``), and last ``mm_drake`` itself (the installed package's folder, unless
  a package of that name is found first), so that ``package://mm_drake/robots/pmb2_base.urdf``
  names a description shipped here.

  Example: the PyPI package ``example-robot-data`` (5.x, 6.x) installs its robots under
  ``site-packages/cmeel.prefix/share/example-robot-data/robots`` and registers the ament
  package ``example-robot-data`` there; its URDFs name their meshes
  ``package://example-robot-data/robots/...``. Its ``package.xml`` calls the package
  ``example_robot_descriptions``, so a crawl for ``package.xml`` files
  (``PackageMap.PopulateFromFolder`` / ``PopulateFromEnvironment``) would register the wrong
  name: the ament index is what resolves it. Give the same map to a Drake ``Parser`` with
  ``parser.package_map().AddMap(MakePackageMap())``.

Building a robot from it:

- ``ChainPath(description, end_effector)``: the joints from the root link to a link;
- ``ChainToJointChain(description, path, locked_joints, base_joints)``: a ``JointChain`` of
  the chain's moving joints, fixed (and locked) joints folded into the next joint's X_PJ and
  into the tool transform;
- ``WeldedUrdfString(description, path, locked_joints)``: the URDF with the joints off the
  chain and the locked ones made ``fixed`` at their values, for Drake's
  ``Parser.AddModelsFromString``;
- ``ReadDifferentialDriveWheels(description, left, right)``: radius, track and reference
  offset of a differential drive from its wheel joints.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING
from xml.parsers import expat

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import PackageMap

from mm_drake.kinematics.joint_chain import ChainJoint, JointChain

if TYPE_CHECKING:
    from collections.abc import Collection, Iterable, Sequence

    import numpy.typing as npt

__all__ = [
    "GeometrySummary",
    "LinkDescription",
    "JointLimits",
    "MimicDescription",
    "JointDescription",
    "UrdfDescription",
    "DifferentialDriveWheels",
    "MakePackageMap",
    "ResolvePackageUri",
    "ResolveUrdfPath",
    "ParseUrdfXml",
    "ReadUrdfDescription",
    "UrdfDescriptionFromString",
    "WithFixedFrame",
    "ChainPath",
    "ChainToJointChain",
    "WeldedValues",
    "WeldedUrdfString",
    "ReadDifferentialDriveWheels",
    "JointPoseInRoot",
    "JOINT_TYPES",
    "MOVING_JOINT_TYPES",
]

#: The package name of mm_drake's own files (``package://mm_drake/robots/pmb2_base.urdf``).
MM_DRAKE_PACKAGE = "mm_drake"
#: URDF joint types.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Single-DOF joints: those a chain can move and that can be locked at a value.
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")
#: Mesh formats Drake can use for collision (it builds their convex hull); others (.stl,
#: .dae) are fine as visuals but make SceneGraph refuse the model as collision geometry.
DRAKE_COLLISION_MESH_EXTENSIONS = (".obj", ".vtk", ".gltf")
#: An axis shorter than this is zero (Drake's URDF parser refuses it too).
_ZERO_AXIS = 1e-8
#: Coaxiality and alignment tolerance of the wheel checks [m and unit-vector components].
WHEEL_TOLERANCE = 1e-6


# ---- the description ---------------------------------------------------------------------
@dataclass(frozen=True)
class GeometrySummary:
    """A ``<visual>`` or ``<collision>``: its shape and pose X_LG in the link frame.

    ``kind`` is the geometry tag (``"box"``, ``"cylinder"``, ``"sphere"``, ``"capsule"``,
    ``"mesh"``, or whatever other tag the file uses, then without dimensions). A cylinder or
    capsule lies along G's z axis (``radius``, ``length``); a box has ``size``; a mesh has its
    ``filename`` as written, the ``resolved_path`` (absolute) and ``scale``.
    """

    kind: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None
    radius: float | None = None
    length: float | None = None
    size: tuple[float, float, float] | None = None
    filename: str | None = None
    resolved_path: str | None = None
    scale: tuple[float, float, float] | None = None

    @property
    def X_LG(self) -> RigidTransform:
        return _Transform(self.xyz, self.rpy)


@dataclass(frozen=True)
class LinkDescription:
    """A ``<link>``: mass [kg], the inertial frame's pose (``inertial_xyz``/``inertial_rpy``,
    its origin the centre of mass Cm), the rotational inertia about Cm in that frame
    (``inertia`` = (ixx, iyy, izz, ixy, ixz, iyz) [kg m²]) and its geometry. A link without
    ``<inertial>`` has mass 0 and zero inertia (``has_inertial`` False)."""

    name: str
    mass: float = 0.0
    inertial_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertial_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    has_inertial: bool = False
    visuals: tuple[GeometrySummary, ...] = ()
    collisions: tuple[GeometrySummary, ...] = ()

    @property
    def p_LCm(self) -> np.ndarray:
        """Centre of mass in the link frame."""
        return np.array(self.inertial_xyz)

    @property
    def I_Cm_L(self) -> np.ndarray:
        """Rotational inertia about Cm, expressed in the link frame (3 x 3)."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        I_inertial = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        R = RollPitchYaw(*self.inertial_rpy).ToRotationMatrix().matrix()
        return R @ I_inertial @ R.T


@dataclass(frozen=True)
class JointLimits:
    """A joint's ``<limit>``: position bounds [rad or m], effort [N m or N], velocity [rad/s
    or m/s]; None where the file gives none."""

    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None


@dataclass(frozen=True)
class MimicDescription:
    """``<mimic>``: q = multiplier · q_joint + offset."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class JointDescription:
    """A ``<joint>``: type, parent and child links, origin (X_PJ), axis in J (as written;
    ``unit_axis`` normalized), limits and mimic."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    limits: JointLimits | None = None
    mimic: MimicDescription | None = None

    @property
    def X_PJ(self) -> RigidTransform:
        """The joint frame's pose in the parent link's frame (a new object each call)."""
        return _Transform(self.xyz, self.rpy)

    @property
    def is_moving(self) -> bool:
        """True for the single-DOF types (revolute, continuous, prismatic)."""
        return self.type in MOVING_JOINT_TYPES

    @property
    def unit_axis(self) -> tuple[float, float, float]:
        a = np.array(self.axis, dtype=float)
        norm = float(np.linalg.norm(a))
        if norm < _ZERO_AXIS:
            raise ValueError(f"joint {self.name!r} has a zero axis")
        return tuple(float(v) for v in a / norm)

    def MotionTransform(self, value: float) -> RigidTransform:
        """The joint's motion at ``value``: Rot(axis, value) or Trans(axis · value)."""
        if self.type in ("revolute", "continuous"):
            return RigidTransform(RotationMatrix(AngleAxis(value, np.array(self.unit_axis))),
                                  [0.0, 0.0, 0.0])
        if self.type == "prismatic":
            return RigidTransform(value * np.array(self.unit_axis))
        raise ValueError(f"joint {self.name!r} is {self.type}; it has no single value")


@dataclass(frozen=True)
class UrdfDescription:
    """A validated URDF: read with ``ReadUrdfDescription``.

    ``links`` and ``joints`` are read-only mappings by name, in file order; ``root_link`` the
    one link that is no joint's child; ``packages`` the packages the file's URIs used (name →
    folder). ``source`` is the file's text, ``path`` its absolute path (None for a string).
    """

    name: str
    links: Mapping[str, LinkDescription]
    joints: Mapping[str, JointDescription]
    root_link: str
    source: str
    path: Path | None
    base_directory: Path
    packages: Mapping[str, str]
    _parent_joint: Mapping[str, str]
    _child_joints: Mapping[str, tuple[str, ...]]

    def ParentJoint(self, link: str) -> JointDescription | None:
        """The joint whose child is ``link`` (None for the root link)."""
        self._CheckLink(link)
        name = self._parent_joint.get(link)
        return None if name is None else self.joints[name]

    def ChildJoints(self, link: str) -> tuple[JointDescription, ...]:
        """The joints whose parent is ``link``, in file order."""
        self._CheckLink(link)
        return tuple(self.joints[j] for j in self._child_joints.get(link, ()))

    def total_mass(self) -> float:
        return float(sum(link.mass for link in self.links.values()))

    def moving_joints(self) -> tuple[JointDescription, ...]:
        return tuple(j for j in self.joints.values() if j.is_moving)

    def _CheckLink(self, link):
        if link not in self.links:
            raise ValueError(
                f"unknown link {link!r} in {self._Where()}; {_Close(link, self.links)}")

    def _Where(self) -> str:
        return str(self.path) if self.path is not None else f"URDF string {self.name!r}"

    def __repr__(self):
        return (f"UrdfDescription({self.name!r}, {len(self.links)} links, {len(self.joints)} "
                f"joints, root {self.root_link!r})")


# ---- package map ---------------------------------------------------------------------------
def _AmentPrefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    for entry in sys.path:
        if entry:
            prefixes.append(Path(entry) / "cmeel.prefix")
    out, seen = [], set()
    for p in prefixes:
        key = str(p)
        if key not in seen and (p / "share" / "ament_index").is_dir():
            seen.add(key)
            out.append(p)
    return out


def MakePackageMap(package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> PackageMap:
    """Drake's PackageMap with the packages URDF files may name (see the module docstring).

    ``package_paths`` (name → folder) come first and win over what the environment provides.
    Raises ValueError for a folder that does not exist or a name Drake already maps elsewhere.
    """
    package_map = PackageMap()
    for name, folder in (package_paths or {}).items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"package names must be non-empty strings; got {name!r}")
        folder_path = Path(folder).expanduser()
        if not folder_path.is_dir():
            raise ValueError(f"the folder {str(folder)!r} given for package {name!r} does not "
                             "exist")
        try:
            package_map.Add(name, str(folder_path.resolve()))
        except RuntimeError as err:
            raise ValueError(f"package {name!r} cannot be mapped to {str(folder)!r}: {err}") \
                from None
    if os.environ.get("ROS_PACKAGE_PATH"):
        package_map.PopulateFromRosPackagePath()
    for prefix in _AmentPrefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "packages"
        if not index.is_dir():
            continue
        for marker in sorted(index.iterdir()):
            folder = prefix / "share" / marker.name
            if folder.is_dir() and not package_map.Contains(marker.name):
                package_map.Add(marker.name, str(folder))
    if not package_map.Contains(MM_DRAKE_PACKAGE):
        package_map.Add(MM_DRAKE_PACKAGE, str(Path(__file__).resolve().parents[1]))
    return package_map


def ResolveUrdfPath(path: str | os.PathLike[str],
                    package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> Path:
    """The file a URDF argument names: a path (``~`` expanded), or a ``package://`` (or
    ``model://``) URI resolved by :func:`ResolvePackageUri`. Raises ValueError for anything
    else."""
    if isinstance(path, (str, os.PathLike)):
        text = os.fspath(path)
        if text.startswith(("package://", "model://")):
            return Path(ResolvePackageUri(text, package_paths))
        return Path(text).expanduser()
    raise ValueError(f"the URDF must be a file path or a package:// URI; got {path!r}")


def ParseUrdfXml(data: bytes, where: str) -> ET.Element:
    """The root element of URDF text, read with expat without namespace processing (so that
    prefixed tags such as gazebo's ``sensor:ray`` stay as written, as Drake's parser reads them);
    a ValueError naming ``where`` and the line if the XML is malformed. Comments are dropped."""
    return _Tree(data, where).root


def ResolvePackageUri(uri: str, package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
                      package_map: PackageMap | None = None) -> str:
    """The absolute path of a ``package://name/relative/path`` (or ``model://``) URI.

    Raises ValueError naming the package if the map does not know it."""
    package_map = package_map or MakePackageMap(package_paths)
    name, rest = _SplitPackageUri(uri)
    if not package_map.Contains(name):
        raise ValueError(f"cannot resolve {uri!r}: unknown package {name!r}; "
                         f"{_PackageHelp(package_map)}")
    return str(Path(package_map.GetPath(name)) / rest)


def _SplitPackageUri(uri: str) -> tuple[str, str]:
    scheme, rest = uri.split("://", 1)
    if scheme not in ("package", "model"):
        raise ValueError(f"{uri!r} is not a package:// URI")
    name, _, relative = rest.partition("/")
    if not name:
        raise ValueError(f"{uri!r} names no package")
    return name, relative


def _PackageHelp(package_map: PackageMap) -> str:
    known = sorted(package_map.GetPackageNames())
    return (f"known packages: {known}; pass package_paths={{name: folder}} or install the "
            "package that provides it")


# ---- reading -------------------------------------------------------------------------------
class _Tree:
    """An ElementTree built with expat, with every element's line number."""

    def __init__(self, data: bytes, where: str):
        self.lines = {}
        builder = ET.TreeBuilder()
        parser = expat.ParserCreate()

        def Start(tag, attrs):
            self.lines[id(builder.start(tag, attrs))] = parser.CurrentLineNumber

        parser.StartElementHandler = Start
        parser.EndElementHandler = builder.end
        parser.CharacterDataHandler = builder.data
        parser.buffer_text = True
        try:
            parser.Parse(data, True)
        except expat.ExpatError as err:
            raise ValueError(f"{where}:{err.lineno}: malformed XML: "
                             f"{expat.ErrorString(err.code)} (column {err.offset + 1})") from None
        self.root = builder.close()
        self.where = where

    def At(self, element) -> str:
        return f"{self.where}:{self.lines.get(id(element), '?')}"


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


def _Transform(xyz, rpy) -> RigidTransform:
    return RigidTransform(RollPitchYaw(*rpy), np.array(xyz, dtype=float))


class _Resolver:
    """Mesh filenames to absolute paths, recording the packages used."""

    def __init__(self, base_directory: Path, package_map: PackageMap, where: str):
        self.base = base_directory
        self.package_map = package_map
        self.where = where
        self.packages = {}

    @classmethod
    def FromPackages(cls, base_directory: Path, packages: Mapping[str, str], where: str):
        package_map = PackageMap.MakeEmpty()
        for name, folder in packages.items():
            package_map.Add(name, folder)
        return cls(base_directory, package_map, where)

    def __call__(self, filename: str, at: str) -> str:
        if "://" in filename:
            scheme = filename.split("://", 1)[0]
            if scheme in ("package", "model"):
                name, rest = _SplitPackageUri(filename)
                if name not in self.packages:
                    if not self.package_map.Contains(name):
                        raise ValueError(
                            f"{at}: cannot resolve {filename!r}: unknown package {name!r} "
                            f"(file {self.where}); {_PackageHelp(self.package_map)}")
                    self.packages[name] = self.package_map.GetPath(name)
                return str(Path(self.packages[name]) / rest)
            if scheme == "file":
                return str(Path(filename[len("file://"):]))
            raise ValueError(f"{at}: cannot resolve {filename!r}: only package://, model://, "
                             "file:// URIs and file paths are supported")
        path = Path(filename)
        return str(path if path.is_absolute() else (self.base / path).resolve())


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
            float(np.linalg.norm(axis)) < _ZERO_AXIS:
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


def _Close(name, names) -> str:
    close = difflib.get_close_matches(str(name), list(names), n=5, cutoff=0.5)
    if close:
        return f"close names: {close}"
    names = list(names)
    return f"known: {names[:20]}" + (" …" if len(names) > 20 else "")


def ReadUrdfDescription(path: str | os.PathLike[str],
                        package_paths: Mapping[str, str | os.PathLike[str]] | None = None
                        ) -> UrdfDescription:
    """Reads and validates a URDF file (see the module docstring). Raises ValueError naming
    the file and line of what is wrong."""
    file_path = Path(path).expanduser()
    if not file_path.is_file():
        raise ValueError(f"URDF file {str(path)!r} does not exist")
    file_path = file_path.resolve()
    return _Parse(file_path.read_bytes(), str(file_path), file_path.parent, file_path,
                  package_paths)


def UrdfDescriptionFromString(text: str, base_directory: str | os.PathLike[str] | None = None,
                              package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
                              name: str = "<string>") -> UrdfDescription:
    """Reads and validates URDF text; relative mesh filenames resolve against
    ``base_directory`` (default the current folder)."""
    base = Path(base_directory).expanduser().resolve() if base_directory else Path.cwd()
    return _Parse(text.encode("utf-8"), name, base, None, package_paths)


def _Parse(data, where, base_directory, path, package_paths) -> UrdfDescription:
    tree = _Tree(data, where)
    root = tree.root
    if root.tag != "robot":
        raise ValueError(f"{tree.At(root)}: the root element is <{root.tag}>; a URDF's is "
                         "<robot>")
    for element in root.iter():
        if element.tag.startswith("xacro:"):
            raise ValueError(f"{tree.At(element)}: <{element.tag}> is a xacro macro; expand "
                             "the file with xacro first")
    resolver = _Resolver(base_directory, MakePackageMap(package_paths), where)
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
                                 f"{_Close(link, links)}")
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
                                 f"{joint.mimic.joint!r}; {_Close(joint.mimic.joint, joints)}")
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
    description._CheckLink(parent_link)
    if not isinstance(name, str) or not name:
        raise ValueError(f"the frame's name must be a non-empty string; got {name!r}")
    if name in description.links:
        raise ValueError(f"{description._Where()} already has a link named {name!r}; name the "
                         "new frame otherwise")
    joint_name = f"{name}_joint"
    if joint_name in description.joints:
        raise ValueError(f"{description._Where()} already has a joint named {joint_name!r}; "
                         "name the new frame otherwise")
    if not isinstance(X_PF, RigidTransform):
        raise ValueError(f"the frame's pose must be a pydrake RigidTransform; got {X_PF!r}")
    root = _Tree(description.source.encode("utf-8"), description._Where()).root
    ET.SubElement(root, "link", {"name": name})
    joint = ET.SubElement(root, "joint", {"name": joint_name, "type": "fixed"})
    ET.SubElement(joint, "origin", {
        "xyz": _FormatNumbers(X_PF.translation()),
        "rpy": _FormatNumbers(RollPitchYaw(X_PF.rotation()).vector())})
    ET.SubElement(joint, "parent", {"link": parent_link})
    ET.SubElement(joint, "child", {"link": name})
    data = ET.tostring(root, encoding="unicode").encode("utf-8")
    return _Parse(data, description._Where(), description.base_directory, description.path,
                  dict(description.packages))


# ---- the chain -----------------------------------------------------------------------------
def ChainPath(description: UrdfDescription, end_effector: str) -> tuple[JointDescription, ...]:
    """The joints from the root link to the link ``end_effector`` (fixed ones included), in
    order. Refuses an unknown link (listing close names), and floating, planar or mimic joints
    on the way (the base pose comes from the wheeled base, and a mimic joint has no
    coordinate of its own)."""
    if end_effector not in description.links:
        raise ValueError(f"unknown end effector {end_effector!r}: no such link in "
                         f"{description._Where()}; {_Close(end_effector, description.links)}")
    path = []
    link = end_effector
    while True:
        joint = description.ParentJoint(link)
        if joint is None:
            break
        path.append(joint)
        link = joint.parent
    path.reverse()
    for joint in path:
        if joint.type in ("floating", "planar"):
            raise ValueError(
                f"joint {joint.name!r} on the chain from {description.root_link!r} to "
                f"{end_effector!r} is {joint.type}: a chain has single-DOF joints only (the "
                "base's planar pose is given by the wheeled base's joints)")
        if joint.mimic is not None:
            raise ValueError(
                f"joint {joint.name!r} on the chain from {description.root_link!r} to "
                f"{end_effector!r} mimics joint {joint.mimic.joint!r}: a chain joint needs its "
                "own coordinate")
    return tuple(path)


def _CheckLocked(description, locked_joints) -> dict[str, float]:
    out = {}
    for name, value in (locked_joints or {}).items():
        if name not in description.joints:
            raise ValueError(f"locked joint {name!r} is not a joint of {description._Where()}; "
                             f"{_Close(name, description.joints)}")
        joint = description.joints[name]
        if not joint.is_moving:
            raise ValueError(f"locked joint {name!r} is {joint.type}; only revolute, continuous "
                             "and prismatic joints can be locked at a value")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or \
                not math.isfinite(value):
            raise ValueError(f"locked joint {name!r} needs a finite value; got {value!r}")
        out[name] = float(value)
    return out


def _AsPath(description, path) -> tuple[JointDescription, ...]:
    if isinstance(path, str):
        return ChainPath(description, path)
    joints = []
    for j in path:
        name = j.name if isinstance(j, JointDescription) else j
        if name not in description.joints:
            raise ValueError(f"joint {name!r} of the path is not a joint of "
                             f"{description._Where()}; {_Close(name, description.joints)}")
        joints.append(description.joints[name])
    if not joints:
        raise ValueError("the path holds no joint")
    if joints[0].parent != description.root_link:
        raise ValueError(f"the path must start at the root link {description.root_link!r}; its "
                         f"first joint {joints[0].name!r} hangs from {joints[0].parent!r}")
    for a, b in zip(joints, joints[1:]):
        if b.parent != a.child:
            raise ValueError(f"the path is broken: joint {b.name!r} hangs from {b.parent!r}, "
                             f"not from {a.child!r} (the child of {a.name!r})")
    ChainPath(description, joints[-1].child)  # the same checks of joint types
    return tuple(joints)


def _CheckAngleSnap(angle_snap):
    if isinstance(angle_snap, bool) or not isinstance(angle_snap, (int, float)) or \
            not 0.0 <= angle_snap <= 1e-6:
        raise ValueError(f"angle_snap must be a tolerance in [0, 1e-6] rad; got {angle_snap!r}")


def _CheckPointMassLinks(description, links) -> frozenset:
    if isinstance(links, str):
        links = (links,)
    out = set()
    for name in links:
        if name not in description.links:
            raise ValueError(f"point-mass link {name!r} is not a link of "
                             f"{description._Where()}; {_Close(name, description.links)}")
        if description.links[name].mass <= 0.0:
            raise ValueError(f"point-mass link {name!r} has no mass; a point mass needs a "
                             "positive <mass>")
        out.add(name)
    return frozenset(out)


def _SnapAngles(rpy, tolerance):
    if tolerance == 0.0:
        return rpy
    out = []
    for angle in rpy:
        k = round(angle / (0.5 * math.pi))
        out.append(k * 0.5 * math.pi if abs(angle - k * 0.5 * math.pi) <= tolerance else angle)
    return tuple(out)


def ChainToJointChain(description: UrdfDescription, path: str | Iterable[str | JointDescription],
                      locked_joints: Mapping[str, float] | None = None,
                      base_joints: Sequence[ChainJoint] = (),
                      X_W0: RigidTransform | npt.ArrayLike | None = None,
                      angle_snap: float = 0.0) -> tuple[JointChain, tuple[str, ...]]:
    """A ``JointChain`` of the path's moving joints, and their names (the chain's joint
    names).

    Args:
        description: the URDF.
        path: ``ChainPath``'s result, joint names from the root link, or an end-effector link.
        locked_joints: name → value of joints held at a value: on the path they are folded
            into the next X_PJ like fixed joints (revolute/continuous: origin · Rot(axis,
            value); prismatic: origin · Trans(axis · value)). Joints off the path do not move
            the chain; they are checked and otherwise ignored here (``WeldedUrdfString`` welds
            them for the dynamics).
        base_joints: joints put before the URDF's (e.g. ``PlanarBaseJoints()``); their last
            child frame is the root link's frame.
        X_W0: the chain's base transform (default identity).
        angle_snap: if > 0 (at most 1e-6 rad), origin roll/pitch/yaw angles within this of a
            multiple of π/2 become that multiple. Files often write π/2 with 11 digits
            (1.57079632679, 4.9e-12 off), which leaves 4.9e-12 entries in X_PJ instead of exact
            zeros and so terms in a symbolic model; snapping moves frames by about angle_snap
            times the lengths involved, so the chain then differs from the file (and from
            Drake's plant of it) by that much.

    Fixed joints fold into the next moving joint's X_PJ and, after the last one, into the tool
    transform X_nE, so E is the end link's frame. ``continuous`` joints become revolute.
    """
    joints = _AsPath(description, path)
    locked = _CheckLocked(description, locked_joints)
    _CheckAngleSnap(angle_snap)
    chain_joints = list(base_joints)
    X = RigidTransform()
    for joint in joints:
        X = X.multiply(_Transform(joint.xyz, _SnapAngles(joint.rpy, angle_snap)))
        if joint.type == "fixed":
            continue
        if joint.name in locked:
            X = X.multiply(joint.MotionTransform(locked[joint.name]))
            continue
        kind = "prismatic" if joint.type == "prismatic" else "revolute"
        chain_joints.append(ChainJoint(joint.name, kind, X, joint.unit_axis))
        X = RigidTransform()
    if len(chain_joints) == len(tuple(base_joints)):
        raise ValueError(f"the chain from {description.root_link!r} to {joints[-1].child!r} "
                         "has no moving joint (all are fixed or locked)")
    chain = JointChain(chain_joints, X_W0=X_W0, X_nE=X)
    return chain, chain.joint_names()


# ---- the welded URDF ---------------------------------------------------------------------------
def _FileUri(path: str) -> str:
    return "file://" + path


def _FormatNumbers(values) -> str:
    return " ".join(repr(float(v) + 0.0) for v in values)


def WeldedValues(description: UrdfDescription,
                 path: str | Iterable[str | JointDescription] | None = None,
                 locked_joints: Mapping[str, float] | None = None,
                 moving_joints: Collection[str] = ()) -> dict[str, float | None]:
    """Which joints ``WeldedUrdfString`` welds, at which values: every locked joint; with a
    path, every moving joint off it (at its locked value, else 0) except those in
    ``moving_joints`` (joints off the path that keep moving, e.g. a wheel-level model's wheels);
    a mimic joint whose joint is welded (at multiplier · value + offset, unless locked itself).
    Floating and planar joints off the path are welded at their origin (value None here)."""
    locked = _CheckLocked(description, locked_joints)
    on_path = set()
    if path is not None:
        on_path = {j.name for j in _AsPath(description, path)}
    for name in moving_joints:
        if name not in description.joints or not description.joints[name].is_moving:
            raise ValueError(f"moving joint {name!r} is not a revolute, continuous or prismatic "
                             f"joint of {description._Where()}; {_Close(name, description.joints)}")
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
    _CheckAngleSnap(angle_snap)
    point_masses = _CheckPointMassLinks(description, point_mass_links)
    welded = WeldedValues(description, path, locked_joints, moving_joints)
    at = description._Where()
    # expat without namespace processing keeps prefixed tags (drake:..., gazebo's) literally,
    # as Drake's parser reads them.
    root = _Tree(description.source.encode("utf-8"), at).root
    resolver = _Resolver.FromPackages(description.base_directory, description.packages, at)
    for element in root.findall("joint"):
        name = element.get("name")
        joint = description.joints[name]
        rpy = _SnapAngles(joint.rpy, angle_snap)
        if name not in welded:
            if rpy != joint.rpy:
                for child in element.findall("origin"):
                    element.remove(child)
                element.insert(0, ET.Element("origin", {"xyz": _FormatNumbers(joint.xyz),
                                                        "rpy": _FormatNumbers(rpy)}))
            continue
        value = welded[name]
        X = _Transform(joint.xyz, rpy)
        if value is not None and value != 0.0:
            X = X.multiply(joint.MotionTransform(value))
        element.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for child in element.findall(tag):
                element.remove(child)
        for child in element.findall("origin"):
            element.remove(child)
        if value is None or value == 0.0:
            xyz = joint.xyz
        else:
            xyz, rpy = X.translation(), RollPitchYaw(X.rotation()).vector()
        origin = ET.Element("origin", {"xyz": _FormatNumbers(xyz), "rpy": _FormatNumbers(rpy)})
        element.insert(0, origin)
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
                element.set("filename", _FileUri(resolver(element.get("filename"), at)))
    for material in root.findall("material"):
        for texture in material.findall("texture"):
            if texture.get("filename"):
                texture.set("filename", _FileUri(resolver(texture.get("filename"), at)))
    return ET.tostring(root, encoding="unicode")


# ---- differential-drive wheels -------------------------------------------------------------------
@dataclass(frozen=True)
class DifferentialDriveWheels:
    """The driven wheels of a differential drive, from their joints.

    ``radius`` [m] from the wheel links' collision cylinder (or sphere); ``track`` [m] the
    distance between the two wheel joint origins along their common axis; ``p_RA`` the axle
    midpoint in the root link's frame R; ``reference_offset`` how far the root link's origin
    is ahead of the axle midpoint along the heading (R's x axis), as
    ``DifferentialDriveBase(reference_offset=...)`` takes it; ``axle_height`` the midpoint's
    height above R's origin. ``effort_limit`` [N m] and ``velocity_limit`` [rad/s] are the
    smaller of the two wheels' ``<limit>`` values (None if a wheel gives none).
    ``axis_signs`` (left, right): +1 where the wheel joint's axis is the root frame's +y (its
    angle grows when the wheel rolls forward), −1 where it is −y.
    """

    left_joint: str
    right_joint: str
    radius: float
    track: float
    reference_offset: float
    axle_height: float
    p_RA: tuple[float, float, float]
    effort_limit: float | None
    velocity_limit: float | None
    axis_signs: tuple[float, float] = (1.0, 1.0)


def JointPoseInRoot(description: UrdfDescription, joint: JointDescription
                    ) -> tuple[RigidTransform | None, JointDescription | None]:
    """(X_RJ, None): the pose of ``joint``'s frame in the root link's frame R, when every joint
    above it is fixed; else (None, the first joint above it that moves)."""
    X = joint.X_PJ
    link = joint.parent
    while True:
        parent = description.ParentJoint(link)
        if parent is None:
            return X, None
        if parent.type != "fixed":
            return None, parent
        X = parent.X_PJ.multiply(X)
        link = parent.parent


def _PoseInRoot(description, joint) -> RigidTransform:
    """X_RJ of a wheel joint's frame at zero configuration; every joint above it must be
    fixed."""
    X, moving = JointPoseInRoot(description, joint)
    if moving is not None:
        raise ValueError(
            f"wheel joint {joint.name!r} must hang from the root link "
            f"{description.root_link!r} through fixed joints; joint {moving.name!r} above "
            f"it is {moving.type}")
    return X


def _WheelRadius(description, joint, axis_J) -> float:
    link = description.links[joint.child]
    for geometry in link.collisions:
        if geometry.kind == "sphere":
            return geometry.radius
        if geometry.kind == "cylinder":
            z_G = geometry.X_LG.rotation().matrix()[:, 2]
            if np.linalg.norm(np.cross(z_G, axis_J)) > WHEEL_TOLERANCE:
                raise ValueError(
                    f"the collision cylinder of wheel link {link.name!r} lies along "
                    f"{np.round(z_G, 6).tolist()} in the link frame, not along the wheel joint "
                    f"{joint.name!r}'s axis {np.round(axis_J, 6).tolist()}")
            return geometry.radius
    raise ValueError(f"wheel link {link.name!r} (of joint {joint.name!r}) has no collision "
                     "cylinder or sphere to take the wheel radius from; pass radius=")


def ReadDifferentialDriveWheels(description: UrdfDescription, left_joint: str, right_joint: str,
                                radius: float | None = None) -> DifferentialDriveWheels:
    """Wheel radius, track and reference offset of a differential drive from its two wheel
    joints (revolute or continuous, hanging from the root link through fixed joints).

    Checks that the wheels are coaxial (axes parallel and both joint origins on one line along
    the axis, within 1e-6), that the axle is along the root link's y axis (the heading is x, z
    is up) through a point on its x-z plane, that the left wheel is on the left (+y) and that
    both radii agree. ``radius`` overrides the one read from the collision geometry.
    """
    if left_joint == right_joint:
        raise ValueError(f"the two wheel joints must differ; got {left_joint!r} twice")
    wheels = []
    for role, name in (("left", left_joint), ("right", right_joint)):
        if name not in description.joints:
            raise ValueError(f"{role} wheel joint {name!r} is not a joint of "
                             f"{description._Where()}; {_Close(name, description.joints)}")
        joint = description.joints[name]
        if joint.type not in ("revolute", "continuous"):
            raise ValueError(f"{role} wheel joint {name!r} is {joint.type}; a wheel turns on a "
                             "revolute or continuous joint")
        X_RJ = _PoseInRoot(description, joint)
        axis_J = np.array(joint.unit_axis)
        wheels.append((joint, X_RJ.translation(), X_RJ.rotation().matrix() @ axis_J, axis_J))
    (jl, p_l, a_l, ax_l), (jr, p_r, a_r, ax_r) = wheels
    names = f"{left_joint!r} and {right_joint!r}"
    if np.linalg.norm(np.cross(a_l, a_r)) > WHEEL_TOLERANCE:
        raise ValueError(f"wheel joints {names} are not coaxial: their axes in the root frame "
                         f"are {np.round(a_l, 6).tolist()} and {np.round(a_r, 6).tolist()}")
    offset = p_l - p_r
    off_axis = np.linalg.norm(np.cross(offset, a_l))
    if off_axis > WHEEL_TOLERANCE:
        raise ValueError(f"wheel joints {names} are not coaxial: their origins "
                         f"{np.round(p_l, 6).tolist()} and {np.round(p_r, 6).tolist()} are "
                         f"{off_axis:.6g} m off one line along the axis")
    if abs(a_l[0]) > WHEEL_TOLERANCE or abs(a_l[2]) > WHEEL_TOLERANCE:
        raise ValueError(f"the axle of wheel joints {names} lies along "
                         f"{np.round(a_l, 6).tolist()} in the root link's frame; a differential "
                         "drive's axle is along the root frame's y (x the heading, z up)")
    p_mid = 0.5 * (p_l + p_r)
    if abs(p_mid[1]) > WHEEL_TOLERANCE:
        raise ValueError(f"the axle midpoint of wheel joints {names} is {p_mid[1]:.6g} m to the "
                         "side of the root link's origin; the reference point must lie on the "
                         "line through the midpoint along the heading")
    if p_l[1] <= p_r[1]:
        raise ValueError(f"the left wheel joint {left_joint!r} is at y = {p_l[1]:.6g} m, not to "
                         f"the left (+y) of the right one {right_joint!r} at y = {p_r[1]:.6g} "
                         "m; swap them")
    if radius is None:
        r_l = _WheelRadius(description, jl, ax_l)
        r_r = _WheelRadius(description, jr, ax_r)
        if abs(r_l - r_r) > WHEEL_TOLERANCE:
            raise ValueError(f"wheels {names} have different radii {r_l} and {r_r} m")
        radius = 0.5 * (r_l + r_r)
    elif isinstance(radius, bool) or not isinstance(radius, (int, float)) or \
            not math.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius must be a finite length > 0 m; got {radius!r}")

    def Smaller(field):
        values = [getattr(j.limits, field) if j.limits is not None else None for j in (jl, jr)]
        return None if any(v is None for v in values) else float(min(values))

    return DifferentialDriveWheels(
        left_joint=left_joint, right_joint=right_joint, radius=float(radius),
        track=float(abs(offset @ a_l)), reference_offset=float(-p_mid[0]) + 0.0,
        axle_height=float(p_mid[2]), p_RA=tuple(float(v) for v in p_mid),
        effort_limit=Smaller("effort"), velocity_limit=Smaller("velocity"),
        axis_signs=(1.0 if a_l[1] > 0.0 else -1.0, 1.0 if a_r[1] > 0.0 else -1.0))
