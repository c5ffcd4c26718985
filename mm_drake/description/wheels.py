"""Wheels in a description: a differential drive's wheels read from their joints, and wheels
split out of a lumped base body.

**Reading.** :func:`WheelJoint` is the one check of a joint named as a wheel's (a revolute or
continuous joint of the description), :func:`IsWheelJoint` tells a joint that looks like a
wheel's (round collision geometry about its axis); :func:`ReadDifferentialDriveWheels` reads
radius, track and reference offset of a differential drive from its two wheel joints.

**Splitting.** A base-level description (the paper's Pioneer 3-DX) lumps the wheels into the
base body: the wheel angles are no coordinates and the wheels' spin inertia is not in D(q). The
wheel-level model needs each driven wheel as a link of its own on a ``continuous`` joint about
its axle, and the contact twin needs collision geometry for the wheels and the caster.
:func:`SplitWheels` makes that description from the base-level text, so that nothing else
changes:

- each wheel's mass properties (a uniform cylinder of the wheel's radius, width and mass, unless
  given) are subtracted from the body's, so the body plus its wheels welded at any angle is the
  original body exactly (in exact arithmetic; the file's numbers are written to 17 digits). The
  base-level D(q) is therefore that of the wheel-level description with the wheels welded, and
  the wheel-level D(q) is it plus each wheel's spin inertia on its own coordinate (tested);
- each wheel link's frame is at the wheel's centre with the body's orientation, its joint turns
  about the axle (the link's y axis), with the wheel's ``<limit>`` (effort in N m, velocity in
  rad/s), a visual and a collision cylinder of the wheel's radius and width;
- extra collision spheres (e.g. a caster, rigid with the body) are added to the body, massless
  (their mass is the body's already).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.description.elements import (
    AddInertial,
    ElementFromText,
    FormatNumbers,
    SubElement,
    UrdfText,
)
from mm_drake.description.tree import (
    CloseNames,
    JointDescription,
    JointPoseInRoot,
    UrdfDescription,
)

if TYPE_CHECKING:
    from collections.abc import Collection, Sequence

    from pydrake.math import RigidTransform

__all__ = [
    "CollisionSphere",
    "DifferentialDriveWheels",
    "IsWheelJoint",
    "ReadDifferentialDriveWheels",
    "SplitWheels",
    "WheelJoint",
    "WheelPart",
    "WHEEL_JOINT_TYPES",
    "WHEEL_TOLERANCE",
]

#: The joint types a wheel turns on.
WHEEL_JOINT_TYPES = ("revolute", "continuous")
#: Coaxiality and alignment tolerance of the wheel checks [m and unit-vector components].
WHEEL_TOLERANCE = 1e-6


# ---- reading a differential drive's wheels -----------------------------------------------------
def WheelJoint(description: UrdfDescription, name: object, role: str = "") -> JointDescription:
    """The joint ``name`` of ``description``, checked to be one a wheel can turn on (revolute or
    continuous); ``role`` (``"left"``, ``"right"``) words the error. The one check of a wheel
    joint.

    Raises:
        ValueError: ``name`` is not a joint of the description (close names listed), or names
            a joint of another type.
    """
    who = f"{role} wheel joint" if role else "wheel joint"
    if not isinstance(name, str) or name not in description.joints:
        raise ValueError(f"{who} {name!r} is not a joint of {description.Where()}; "
                         f"{CloseNames(name, description.joints)}")
    joint = description.joints[name]
    if joint.type not in WHEEL_JOINT_TYPES:
        raise ValueError(f"{who} {name!r} is {joint.type}; a wheel turns on a revolute or "
                         "continuous joint")
    return joint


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




def IsWheelJoint(description: UrdfDescription, joint: JointDescription) -> bool:
    """Whether ``joint`` looks like a wheel's: a revolute or continuous joint whose child has a
    sphere, or a cylinder along the joint's axis, as collision geometry."""
    if joint.type not in WHEEL_JOINT_TYPES:
        return False
    axis_J = np.array(joint.unit_axis)
    for geometry in description.links[joint.child].collisions:
        if geometry.kind == "sphere":
            return True
        if geometry.kind == "cylinder":
            z_G = geometry.X_LG.rotation().matrix()[:, 2]
            if np.linalg.norm(np.cross(z_G, axis_J)) <= WHEEL_TOLERANCE:
                return True
    return False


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
        joint = WheelJoint(description, name, role)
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


# ---- wheels split out of a lumped body ----------------------------------------------------------
def _Check(owner, name, value, positive=True):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or (positive and value <= 0.0):
        raise ValueError(f"{owner}: {name} must be a finite number{' > 0' if positive else ''}; "
                         f"got {value!r}")
    return float(value)


@dataclass(frozen=True)
class WheelPart:
    """A driven wheel to split out of a body.

    ``xyz`` is the wheel's centre in the body's frame (m); the axle is the body's y axis.
    ``radius``, ``width`` (m) and ``mass`` (kg) give a uniform cylinder's inertia unless
    ``spin_inertia`` and ``transverse_inertia`` (kg m², about the centre) are given.
    ``effort_limit`` (N m) and ``velocity_limit`` (rad/s) go into the joint's ``<limit>``.
    """

    link: str
    joint: str
    xyz: tuple[float, float, float]
    radius: float
    width: float
    mass: float
    effort_limit: float
    velocity_limit: float
    spin_inertia: float | None = None
    transverse_inertia: float | None = None
    rgba: str = "0.1 0.1 0.1 1"

    def __post_init__(self):
        owner = f"WheelPart {self.link!r}"
        if len(tuple(self.xyz)) != 3:
            raise ValueError(f"{owner}: xyz must be a 3-vector (m); got {self.xyz!r}")
        for v in self.xyz:
            _Check(owner, "xyz", v, positive=False)
        for name in ("radius", "width", "mass", "effort_limit", "velocity_limit"):
            _Check(owner, name, getattr(self, name))

    def Inertia(self) -> tuple[float, float]:
        """(spin, transverse) moments about the centre (kg m²)."""
        m, r, w = self.mass, self.radius, self.width
        spin = self.spin_inertia if self.spin_inertia is not None else 0.5 * m * r * r
        transverse = self.transverse_inertia if self.transverse_inertia is not None else \
            m * (3.0 * r * r + w * w) / 12.0
        return float(spin), float(transverse)


@dataclass(frozen=True)
class CollisionSphere:
    """A collision sphere rigid with the body (e.g. a caster's wheel as a ball), centre ``xyz``
    in the body's frame, massless."""

    name: str
    xyz: tuple[float, float, float]
    radius: float


def _Inertial(element):
    inertial = element.find("inertial")
    origin = inertial.find("origin")
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    if any(a != 0.0 for a in rpy):
        raise ValueError("SplitWheels: the body's <inertial> origin must have rpy = 0")
    mass = float(inertial.find("mass").get("value"))
    e = {k: float(inertial.find("inertia").get(k)) for k in
         ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    I = np.array([[e["ixx"], e["ixy"], e["ixz"]], [e["ixy"], e["iyy"], e["iyz"]],
                  [e["ixz"], e["iyz"], e["izz"]]])
    return inertial, mass, xyz, I


def _Shift(mass, p):
    """m (|p|² I − p pᵀ): the parallel-axis term of a mass m at offset p."""
    p = np.asarray(p, dtype=float)
    return mass * (float(p @ p) * np.eye(3) - np.outer(p, p))


def SplitWheels(urdf_text: str, body: str, wheels: Sequence[WheelPart],
                spheres: Sequence[CollisionSphere] = (),
                remove_visuals: Collection[str] = ()) -> str:
    """The URDF text with ``wheels`` (:class:`WheelPart`) split out of the link ``body`` and
    ``spheres`` (:class:`CollisionSphere`) added to it (see the module docstring).

    ``remove_visuals`` names ``<visual>`` elements of the body to drop (the wheels' visuals of the
    lumped description, now drawn by the wheel links).

    Raises ValueError if the body is not in the text, has no ``<inertial>``, the wheels weigh as
    much as it, or the remainder is not a physical rigid body."""
    root = ElementFromText(urdf_text)
    links = {link.get("name"): link for link in root.findall("link")}
    if body not in links:
        raise ValueError(f"SplitWheels: no link {body!r} in the description; links: "
                         f"{sorted(links)}")
    element = links[body]
    if element.find("inertial") is None:
        raise ValueError(f"SplitWheels: link {body!r} has no <inertial> to split wheels from")
    inertial, mass, com, I_com = _Inertial(element)
    names = [w.link for w in wheels] + [w.joint for w in wheels]
    taken = set(links) | {j.get("name") for j in root.findall("joint")}
    clash = sorted(set(names) & taken)
    if clash or len(set(names)) != len(names):
        raise ValueError(f"SplitWheels: the wheel names {clash or names} are taken or repeated")
    # The body about its own origin Bo: I_Bo = I_com + shift; subtract each wheel's.
    I_Bo = I_com + _Shift(mass, com)
    first_moment = mass * com
    rest_mass = mass
    for wheel in wheels:
        spin, transverse = wheel.Inertia()
        I_wheel = np.diag([transverse, spin, transverse])
        p = np.array(wheel.xyz, dtype=float)
        I_Bo = I_Bo - (I_wheel + _Shift(wheel.mass, p))
        first_moment = first_moment - wheel.mass * p
        rest_mass -= wheel.mass
    if not rest_mass > 0.0:
        raise ValueError(f"SplitWheels: the wheels weigh {mass - rest_mass:g} kg, not less than "
                         f"the body {body!r} ({mass:g} kg) they are split from")
    rest_com = first_moment / rest_mass
    rest_I = I_Bo - _Shift(rest_mass, rest_com)
    rest_I = 0.5 * (rest_I + rest_I.T)
    moments = np.linalg.eigvalsh(rest_I)
    if moments[0] <= 0.0 or moments[0] + moments[1] < moments[2]:
        raise ValueError(f"SplitWheels: what remains of {body!r} without its wheels has the "
                         f"principal moments {moments.tolist()} kg m², which no rigid body has; "
                         "the wheels' masses or positions do not fit inside the body")
    inertial.find("origin").set("xyz", FormatNumbers(rest_com))
    inertial.find("mass").set("value", repr(float(rest_mass)))
    inertia = inertial.find("inertia")
    for key, (i, j) in {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1),
                        "iyz": (1, 2), "izz": (2, 2)}.items():
        inertia.set(key, repr(float(rest_I[i, j]) + 0.0))
    for visual in list(element.findall("visual")):
        if visual.get("name") in remove_visuals:
            element.remove(visual)
    for sphere in spheres:
        collision = SubElement(element, "collision", {"name": sphere.name})
        SubElement(collision, "origin", {"xyz": FormatNumbers(sphere.xyz), "rpy": "0 0 0"})
        geometry = SubElement(collision, "geometry")
        SubElement(geometry, "sphere", {"radius": repr(float(sphere.radius))})
    for wheel in wheels:
        spin, transverse = wheel.Inertia()
        link = SubElement(root, "link", {"name": wheel.link})
        AddInertial(link, repr(float(wheel.mass)), {
            "ixx": repr(transverse), "ixy": "0", "ixz": "0", "iyy": repr(spin), "iyz": "0",
            "izz": repr(transverse)})
        for tag in ("visual", "collision"):
            shape = SubElement(link, tag, {"name": f"{wheel.link}_{tag}"})
            # A URDF cylinder lies along its z; roll π/2 turns it onto the axle (y).
            SubElement(shape, "origin", {"xyz": "0 0 0",
                                         "rpy": FormatNumbers((math.pi / 2, 0.0, 0.0))})
            geometry = SubElement(shape, "geometry")
            SubElement(geometry, "cylinder", {"radius": repr(float(wheel.radius)),
                                              "length": repr(float(wheel.width))})
            if tag == "visual":
                material = SubElement(shape, "material", {"name": f"{wheel.link}_tyre"})
                SubElement(material, "color", {"rgba": wheel.rgba})
        joint = SubElement(root, "joint", {"name": wheel.joint, "type": "continuous"})
        SubElement(joint, "parent", {"link": body})
        SubElement(joint, "child", {"link": wheel.link})
        SubElement(joint, "origin", {"xyz": FormatNumbers(wheel.xyz), "rpy": "0 0 0"})
        SubElement(joint, "axis", {"xyz": "0 1 0"})
        SubElement(joint, "limit", {"effort": repr(float(wheel.effort_limit)),
                                    "velocity": repr(float(wheel.velocity_limit))})
    return UrdfText(root)
