"""A URDF as a validated, immutable description: its links, joints and kinematic tree
(``UrdfDescription``, read by :mod:`.read`), and the questions asked of the tree: the chain from
the root link to a link (``ChainPath``, ``JointPath``), a joint's pose in the root link's frame
(``JointPoseInRoot``), the joints that can be locked at a value (``CheckLockedJoints``).

Frames (monogram notation): R the root link's frame (the link that is no joint's child), L a
link's frame, P a joint's parent link frame, J a joint's frame (URDF's ``<origin>`` is X_PJ; the
child link's frame is J moved by the joint), G a geometry's frame, Cm a link's centre of mass.
SI units, angles in rad.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

if TYPE_CHECKING:
    from collections.abc import Iterable

__all__ = [
    "GeometrySummary",
    "LinkDescription",
    "JointLimits",
    "MimicDescription",
    "JointDescription",
    "UrdfDescription",
    "ChainPath",
    "CheckAngleSnap",
    "CheckLockedJoints",
    "CloseNames",
    "JointPath",
    "JointPoseInRoot",
    "SnapAngles",
    "Transform",
    "JOINT_TYPES",
    "MOVING_JOINT_TYPES",
    "ZERO_AXIS",
]

#: URDF joint types.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Single-DOF joints: those a chain can move and that can be locked at a value.
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")
#: An axis shorter than this is zero (Drake's URDF parser refuses it too).
ZERO_AXIS = 1e-8


def Transform(xyz: Iterable[float], rpy: Iterable[float]) -> RigidTransform:
    """X from a URDF ``<origin>``'s xyz [m] and roll-pitch-yaw [rad]."""
    return RigidTransform(RollPitchYaw(*rpy), np.array(xyz, dtype=float))


def CloseNames(name: object, names: Iterable[str]) -> str:
    """The names close to ``name`` (for an error about an unknown one), or the first 20."""
    close = difflib.get_close_matches(str(name), list(names), n=5, cutoff=0.5)
    if close:
        return f"close names: {close}"
    names = list(names)
    return f"known: {names[:20]}" + (" …" if len(names) > 20 else "")


# ---- the description ---------------------------------------------------------------------------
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
        return Transform(self.xyz, self.rpy)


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
        return Transform(self.xyz, self.rpy)

    @property
    def is_moving(self) -> bool:
        """True for the single-DOF types (revolute, continuous, prismatic)."""
        return self.type in MOVING_JOINT_TYPES

    @property
    def unit_axis(self) -> tuple[float, float, float]:
        a = np.array(self.axis, dtype=float)
        norm = float(np.linalg.norm(a))
        if norm < ZERO_AXIS:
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
        self.CheckLink(link)
        name = self._parent_joint.get(link)
        return None if name is None else self.joints[name]

    def ChildJoints(self, link: str) -> tuple[JointDescription, ...]:
        """The joints whose parent is ``link``, in file order."""
        self.CheckLink(link)
        return tuple(self.joints[j] for j in self._child_joints.get(link, ()))

    def total_mass(self) -> float:
        return float(sum(link.mass for link in self.links.values()))

    def moving_joints(self) -> tuple[JointDescription, ...]:
        return tuple(j for j in self.joints.values() if j.is_moving)

    def CheckLink(self, link: str) -> None:
        """Refuses a link the description does not have, naming close ones."""
        if link not in self.links:
            raise ValueError(
                f"unknown link {link!r} in {self.Where()}; {CloseNames(link, self.links)}")

    def Where(self) -> str:
        """The file's path, or ``URDF string <name>``: how errors name the description."""
        return str(self.path) if self.path is not None else f"URDF string {self.name!r}"

    def __repr__(self):
        return (f"UrdfDescription({self.name!r}, {len(self.links)} links, {len(self.joints)} "
                f"joints, root {self.root_link!r})")


# ---- the tree ----------------------------------------------------------------------------------
def ChainPath(description: UrdfDescription, end_effector: str) -> tuple[JointDescription, ...]:
    """The joints from the root link to the link ``end_effector`` (fixed ones included), in
    order. Refuses an unknown link (listing close names), and floating, planar or mimic joints
    on the way (the base pose comes from the wheeled base, and a mimic joint has no
    coordinate of its own)."""
    if end_effector not in description.links:
        raise ValueError(f"unknown end effector {end_effector!r}: no such link in "
                         f"{description.Where()}; {CloseNames(end_effector, description.links)}")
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


def CheckLockedJoints(description: UrdfDescription,
                      locked_joints: Mapping[str, float] | None) -> dict[str, float]:
    """``locked_joints`` (name → value) checked: each a revolute, continuous or prismatic joint of
    the description, at a finite value; the values as floats."""
    out = {}
    for name, value in (locked_joints or {}).items():
        if name not in description.joints:
            raise ValueError(f"locked joint {name!r} is not a joint of {description.Where()}; "
                             f"{CloseNames(name, description.joints)}")
        joint = description.joints[name]
        if not joint.is_moving:
            raise ValueError(f"locked joint {name!r} is {joint.type}; only revolute, continuous "
                             "and prismatic joints can be locked at a value")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or \
                not math.isfinite(value):
            raise ValueError(f"locked joint {name!r} needs a finite value; got {value!r}")
        out[name] = float(value)
    return out


def JointPath(description: UrdfDescription, path: str | Iterable[str | JointDescription]
              ) -> tuple[JointDescription, ...]:
    """The joints of a path from the root link: ``ChainPath(description, path)`` for a link's
    name, else the joints (or names) given, checked to start at the root link and to be
    unbroken, with ``ChainPath``'s checks of joint types."""
    if isinstance(path, str):
        return ChainPath(description, path)
    joints = []
    for j in path:
        name = j.name if isinstance(j, JointDescription) else j
        if name not in description.joints:
            raise ValueError(f"joint {name!r} of the path is not a joint of "
                             f"{description.Where()}; {CloseNames(name, description.joints)}")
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


def CheckAngleSnap(angle_snap: float) -> None:
    """Refuses an ``angle_snap`` outside [0, 1e-6] rad."""
    if isinstance(angle_snap, bool) or not isinstance(angle_snap, (int, float)) or \
            not 0.0 <= angle_snap <= 1e-6:
        raise ValueError(f"angle_snap must be a tolerance in [0, 1e-6] rad; got {angle_snap!r}")




def SnapAngles(rpy: tuple[float, ...], tolerance: float) -> tuple[float, ...]:
    """Each angle within ``tolerance`` of a multiple of π/2 made that multiple (``rpy`` itself
    for a tolerance of 0)."""
    if tolerance == 0.0:
        return rpy
    out = []
    for angle in rpy:
        k = round(angle / (0.5 * math.pi))
        out.append(k * 0.5 * math.pi if abs(angle - k * 0.5 * math.pi) <= tolerance else angle)
    return tuple(out)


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
