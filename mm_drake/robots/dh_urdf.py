"""A URDF from a DH table: the other direction of :func:`~mm_drake.robots.from_urdf.FromUrdf`,
for robots described the Robotics Toolbox way (a DH table and each link's m, r, I).

:func:`WriteUrdfFromDH` takes a DH ``SerialChain`` (standard or modified, with X_W0 and X_nE)
whose first three joints are the wheeled base's planar pose, and one :class:`LinkMassProperties`
(or None, a massless link) per DH row, and writes a URDF that urdfdom (ROS, Pinocchio) and
Drake's strict parser accept and from which :func:`FromUrdf` builds the same robot: the same
q, the same end-effector pose and Jacobian, A, S, B and Ḃη, and the dynamics D(q), C(q, q̇) q̇ of
the given masses and inertias. Example (a differential drive carrying a two-link arm)::

    from mm_drake.kinematics.bases import DifferentialDriveBase
    from mm_drake.kinematics.chain import DHJoint, SerialChain
    from mm_drake.robots import FromUrdf, LinkMassProperties, WriteUrdfFromDH
    from pydrake.math import RigidTransform, RotationMatrix
    import math

    chain = SerialChain([
        DHJoint.Prismatic(alpha=-math.pi / 2, name="x"),
        DHJoint.Prismatic(alpha=math.pi / 2, theta=-math.pi / 2, name="y"),
        DHJoint.Revolute(d=0.3, name="phi"),
        DHJoint.Revolute(a=0.4, name="shoulder"),
        DHJoint.Revolute(a=0.3, name="elbow"),
    ], X_W0=RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0, 0, 0]))
    links = [None, None,                                             # x, y: no bodies
             LinkMassProperties.UniformBox(20.0, (0.6, 0.4, 0.3), r=(0, 0, -0.15)),
             LinkMassProperties.UniformBox(2.0, (0.4, 0.05, 0.05), r=(-0.2, 0, 0)),
             LinkMassProperties.UniformBox(1.0, (0.3, 0.05, 0.05), r=(-0.15, 0, 0))]
    WriteUrdfFromDH(chain, links, name="two_link_cart", path="two_link_cart.urdf",
                    effort=50.0, velocity=2.0)
    robot = FromUrdf("two_link_cart.urdf", base=DifferentialDriveBase(),
                     end_effector="end_effector", task="planar_pose")

Conventions (SI units: m, rad, kg, kg m²):

- Mass properties, Corke's ``m``, ``r``, ``I`` of a Robotics Toolbox ``Link``: link i is the
  body that DH frame {i} is fixed on; ``r`` is its centre of mass in frame {i}, ``I`` its
  rotational inertia about the centre of mass, in the axes of frame {i}. ``I`` is a 3 x 3
  matrix, the diagonal (Ixx, Iyy, Izz) or, in Corke's order, (Ixx, Iyy, Izz, Ixy, Iyz, Ixz).
- The base. DH joints 1-3 (x, y, φ) are no joints of the file: the root link (``base_link``)
  is the base, DH link 3, with its frame R on the floor below the heading axis, x along the
  heading at φ = 0, so that X_WR = Trans(x, y, 0) · Rz(φ): the pose that FromUrdf's planar
  joint gives it. So joint 1 must translate along the world's X, joint 2 along Y and joint 3
  turn about the world's vertical through the point (x, y) (checked to 1e-12, at which the two
  models then agree); DH links 1 and 2 are virtual and must be massless.
- Frames. The URDF frame of the link that DH joint i moves lies on joint i's axis, z along it:
  in the standard convention frame {i-1} turned by θ_i and moved d_i along z_{i-1} (DH frame
  {i} is then a_i along its x, turned α_i about it), in the modified convention DH frame {i}
  itself. Joint i's ``<origin>`` is the constant part of its row (joint offsets included), its
  ``<axis>`` z, and the URDF joint's position is the DH joint coordinate q_i. The end effector
  E is a massless link on a fixed joint, at X_nE from DH frame {n}.
- Limits. The URDF specification requires ``<limit effort velocity>`` on every revolute and
  prismatic joint, and a prismatic or bounded revolute joint needs ``lower``/``upper``; a
  revolute joint without a range is written ``continuous``. A DH table has no limits, so they
  are the caller's: ``effort`` and ``velocity`` for every joint, ``limits`` per joint.
- Geometry (``geometry="visual"``, the default; ``"visual_and_collision"``; None): a cylinder
  along each rigid segment of the DH table (the common normals a and the offsets d, the tool
  transform), a housing on each arm joint's axis, each link's equivalent-inertia box (the
  uniform box of the link's mass and principal moments, at its centre of mass along its
  principal axes; sides at least ``link_radius``) and a marker sphere at E.

What is checked (ValueError, naming the link or joint, the value and what is expected): the
chain is a DH ``SerialChain`` whose first joints are a planar base as above, with at least one
arm joint; one entry per DH row; every mass finite and >= 0, a massless link without
inertia, every inertia symmetric and physically possible (positive semidefinite, triangle
inequality I1 + I2 >= I3, to Drake's tolerance); every arm joint moves some mass (else D(q)
has a zero row); names distinct; limits complete and consistent. A joint whose moved mass
lies on its axis with no inertia about it is not caught (D(q) is then singular).
"""

from __future__ import annotations

import math
import numbers
import os
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from mm_drake.description.elements import Comment, DocumentText, Element, SubElement, XmlElement
from mm_drake.description.tree import JointLimits
from mm_drake.dynamics.mass_properties import (
    INERTIA_RELATIVE_TOLERANCE,
    ValidateUrdfStringMassProperties,
)
from mm_drake.kinematics.chain import STANDARD, SerialChain
from mm_drake.kinematics.kinematic_chain import (
    PRISMATIC,
    REVOLUTE,
    SnappedRotationAndTranslation,
)
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.scalar import SnapTrig

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = ["LinkMassProperties", "WriteUrdfFromDH", "PLANAR_BASE_TOLERANCE", "GEOMETRY_KINDS"]

#: How far (m, and unit-vector components) the chain's first joints may be from an exact planar
#: base: the written file's planar joint is exact, so the DH model and the model read back
#: differ by about this times the robot's size.
PLANAR_BASE_TOLERANCE = 1e-12
#: The values of ``geometry``.
GEOMETRY_KINDS = (None, "visual", "visual_and_collision")
#: The number of DH joints that are the base's planar pose (x, y, φ).
_BASE_JOINTS = 3
_ROOT_LINK = "base_link"
# Segments shorter than this get no cylinder.
_MIN_SEGMENT = 1e-9
_COLORS = {
    "base": ("mm_drake_base", "0.75 0.1 0.1 1"),
    "link": ("mm_drake_link", "0.85 0.85 0.85 1"),
    "joint": ("mm_drake_joint", "0.3 0.3 0.35 1"),
    "inertia": ("mm_drake_inertia_box", "0.2 0.4 0.8 0.35"),
    "tip": ("mm_drake_tip", "0.95 0.8 0.1 1"),
}


# ---- mass properties -------------------------------------------------------------------------
def _Real(name, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
            not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite real number; got {value!r}")
    return float(value)


def _Vector3(name, value) -> tuple[float, float, float]:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 finite numbers; got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be 3 finite numbers; got {value!r}")
    return tuple(float(x) + 0.0 for x in v)


def _InertiaMatrix(value) -> np.ndarray:
    """I from a 3 x 3 matrix, a 3-vector (diagonal) or Corke's (Ixx, Iyy, Izz, Ixy, Iyz, Ixz)."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"I must be a 3x3 matrix, 3 principal moments or 6 numbers "
                         f"(Ixx, Iyy, Izz, Ixy, Iyz, Ixz); got {value!r}") from None
    if a.shape == (3,):
        I = np.diag(a)
    elif a.shape == (6,):
        xx, yy, zz, xy, yz, xz = a
        I = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    elif a.shape == (3, 3):
        I = a.copy()
    else:
        raise ValueError(f"I must be a 3x3 matrix, 3 numbers (Ixx, Iyy, Izz) or 6 numbers "
                         f"(Ixx, Iyy, Izz, Ixy, Iyz, Ixz, Corke's order); got shape {a.shape}")
    if not np.all(np.isfinite(I)):
        raise ValueError(f"I must be finite; got\n{I}")
    scale = max(float(np.max(np.abs(I))), np.finfo(float).tiny)
    if np.max(np.abs(I - I.T)) > 1e-12 * scale:
        raise ValueError(f"I must be symmetric (to 1e-12 of its largest entry); got\n{I}")
    return 0.5 * (I + I.T)


@dataclass(frozen=True)
class LinkMassProperties:
    """The mass properties of one DH link, as a Robotics Toolbox ``Link`` holds them.

    Args:
        m: the mass [kg], >= 0 (0: a massless link, which then has no inertia).
        r: the centre of mass in the link's DH frame {i} [m].
        I: the rotational inertia about the centre of mass, in the axes of frame {i} [kg m²]: a
            3 x 3 symmetric matrix, 3 numbers (the diagonal) or 6 numbers in Corke's order
            (Ixx, Iyy, Izz, Ixy, Iyz, Ixz). Physically possible: principal moments >= 0 that
            satisfy the triangle inequality I1 + I2 >= I3 (to Drake's tolerance).

    ``I`` is stored as a 3 x 3 tuple of rows; :attr:`I_matrix` is a numpy copy.
    """

    m: float
    r: tuple = (0.0, 0.0, 0.0)
    I: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def __post_init__(self):
        m = _Real("the mass m", self.m)
        if m < 0.0:
            raise ValueError(f"the mass m must be >= 0 kg; got {self.m!r}")
        r = _Vector3("the centre of mass r", self.r)
        I = _InertiaMatrix(self.I)
        if m == 0.0:
            if np.any(I != 0.0):
                raise ValueError(
                    f"a massless link (m = 0) has no rotational inertia; got I =\n{I}\nexpected "
                    "a positive mass, or I = 0")
        else:
            moments = np.linalg.eigvalsh(I)
            tolerance = INERTIA_RELATIVE_TOLERANCE * 0.5 * abs(float(np.trace(I)))
            principal = ", ".join(f"{v:.9g}" for v in moments)
            if moments[0] < -tolerance:
                raise ValueError(
                    f"the inertia I is not positive semidefinite: its principal moments are "
                    f"{principal} kg m^2; expected all >= 0")
            excess = moments[2] - (moments[0] + moments[1])
            if excess > tolerance:
                raise ValueError(
                    f"the inertia I has principal moments {principal} kg m^2, which violate the "
                    f"triangle inequality I1 + I2 >= I3 by {excess:.3g} kg m^2: no body has such "
                    "an inertia (I3 = I1 + I2 is a flat plate)")
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "I", tuple(tuple(float(v) + 0.0 for v in row) for row in I))

    @property
    def I_matrix(self) -> np.ndarray:
        """I as a 3 x 3 numpy array (a copy)."""
        return np.array(self.I)

    @staticmethod
    def UniformBox(m: float, size: npt.ArrayLike,
                   r: npt.ArrayLike = (0.0, 0.0, 0.0)) -> LinkMassProperties:
        """A uniform box of mass ``m`` and edges ``size`` = (a, b, c) along the x, y, z axes of
        frame {i}, centred at ``r``: I = m/12 diag(b² + c², a² + c², a² + b²)."""
        a, b, c = _Vector3("the box size", size)
        if min(a, b, c) < 0.0:
            raise ValueError(f"the box size must be >= 0 m along each axis; got {size!r}")
        m = _Real("the mass m", m)
        return LinkMassProperties(
            m, r, np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * (m / 12.0))

    def IsMassless(self) -> bool:
        return self.m == 0.0

    @staticmethod
    def From(entry: object) -> LinkMassProperties:
        """A link's entry as :func:`WriteUrdfFromDH` takes it: a LinkMassProperties, a dict
        with Corke's keys ``m``, ``r``, ``I`` (``m`` required), an object with attributes
        ``m``, ``r``, ``I`` (a Robotics Toolbox ``Link``), or None (a massless link)."""
        if entry is None:
            return LinkMassProperties(0.0)
        if isinstance(entry, LinkMassProperties):
            return entry
        if isinstance(entry, Mapping):
            unknown = sorted(set(entry) - {"m", "r", "I"})
            if unknown:
                raise ValueError(f"unknown keys {unknown}; expected 'm', 'r', 'I' (Corke's "
                                 "names)")
            if "m" not in entry:
                raise ValueError("no mass 'm' among the keys; expected 'm', 'r', 'I'")
            return LinkMassProperties(**entry)
        if all(hasattr(entry, key) for key in ("m", "r", "I")):
            return LinkMassProperties(entry.m, entry.r, entry.I)
        raise ValueError(f"expected a LinkMassProperties, a dict with 'm', 'r', 'I', an object "
                         f"with attributes m, r, I (a Robotics Toolbox Link) or None (massless); "
                         f"got {type(entry).__name__} {entry!r}")


def _AsMassProperties(entry, index, joint_name) -> LinkMassProperties:
    try:
        return LinkMassProperties.From(entry)
    except ValueError as err:
        raise ValueError(f"link {index} (moved by joint {joint_name!r}): {err}") from None


# ---- DH rows as transforms ---------------------------------------------------------------------
def _RotZ(angle) -> RotationMatrix:
    s, c = SnapTrig(angle)
    return RotationMatrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


def _RotX(angle) -> RotationMatrix:
    s, c = SnapTrig(angle)
    return RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]))


def _Snapped(X: RigidTransform) -> RigidTransform:
    """X with entries within 1e-15 of 0 or ±1 made exact, as the DH chain uses it."""
    R, p = SnappedRotationAndTranslation(X)
    return RigidTransform(RotationMatrix(np.array(R).reshape(3, 3)), np.array(p))


def _Rot(R: RotationMatrix) -> RigidTransform:
    return RigidTransform(R, np.zeros(3))


def _Trans(x=0.0, y=0.0, z=0.0) -> RigidTransform:
    return RigidTransform(np.array([x, y, z], dtype=float))


def _RowParts(joint, convention):
    """(B, C, K): row i's transform is A_i(q) = B · M(q) · C, M = Rz(q) (revolute) or Tz(q)
    (prismatic), joint offsets in B; K the points of B's path (the corner of a modified row)."""
    Z = _Rot(_RotZ(joint.theta)).multiply(_Trans(z=joint.d))
    if convention == STANDARD:
        # Rz(θ) Tz(d) Tx(a) Rx(α)
        return Z, _Trans(x=joint.a).multiply(_Rot(_RotX(joint.alpha))), []
    # Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ) Tz(d)
    corner = _Rot(_RotX(joint.alpha)).multiply(_Trans(x=joint.a))
    return corner.multiply(Z), RigidTransform(), [corner]


# ---- checks ------------------------------------------------------------------------------------
def _CheckChain(chain) -> SerialChain:
    if isinstance(chain, MobileManipulatorModel):
        chain = chain.chain
    if not isinstance(chain, SerialChain):
        raise ValueError(
            f"chain must be a DH SerialChain (or a MobileManipulatorModel built on one); got "
            f"{type(chain).__name__}: a JointChain already comes from a URDF (FromUrdf)")
    n = chain.num_joints()
    if n <= _BASE_JOINTS:
        raise ValueError(
            f"the chain has {n} joints; expected the base's planar pose (x, y, φ: joints 1-3) "
            "and at least one arm joint")
    kinds, names = chain.joint_kinds(), chain.joint_names()
    wanted = ((PRISMATIC, [1.0, 0.0, 0.0], "translate along the world's X"),
              (PRISMATIC, [0.0, 1.0, 0.0], "translate along the world's Y"),
              (REVOLUTE, [0.0, 0.0, 1.0], "turn about the world's vertical Z"))
    X = _Snapped(chain.X_W0)
    for i, (kind, axis, what) in enumerate(wanted):
        joint = chain.joints[i]
        B, C, _ = _RowParts(joint, chain.convention)
        X_WJ = X.multiply(B)
        got = X_WJ.rotation().matrix()[:, 2]
        if kinds[i] != kind or np.max(np.abs(got - axis)) > PLANAR_BASE_TOLERANCE:
            raise ValueError(
                f"DH joint {i + 1} ({names[i]!r}) is {kinds[i]} about/along "
                f"{np.round(got, 12).tolist()} in the world at q = 0; the first three joints "
                f"must be the base's planar pose, and joint {i + 1} must {what} (a {kind} "
                f"joint, to {PLANAR_BASE_TOLERANCE:g}): check X_W0 and the first rows")
        if i == _BASE_JOINTS - 1:
            p = X_WJ.translation()
            if max(abs(p[0]), abs(p[1])) > PLANAR_BASE_TOLERANCE:
                raise ValueError(
                    f"the heading joint {i + 1} ({names[i]!r}) turns about the vertical through "
                    f"({p[0]:.12g}, {p[1]:.12g}) m at q = 0, not through the point (x, y) = "
                    "(0, 0) that joints 1 and 2 move: the base's pose (x, y) must be a point of "
                    "the heading axis (the root link's origin). Move the offset into the arm's "
                    "rows (a or d of joint 3 or later) or into X_W0's height only")
        X = X_WJ.multiply(C)
    return chain


def _CheckName(what, value) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{what} must be a non-empty string; got {value!r}")
    return value


def _LinkNames(link_names, chain, end_effector) -> list[str]:
    n = chain.num_joints()
    count = n - _BASE_JOINTS + 1
    if link_names is None:
        names = [_ROOT_LINK] + [f"link{i}" for i in range(_BASE_JOINTS + 1, n + 1)]
    else:
        if isinstance(link_names, str) or not isinstance(link_names, Sequence):
            raise ValueError(f"link_names must be a sequence of {count} names (the root link, "
                             f"then links {_BASE_JOINTS + 1}..{n}); got {link_names!r}")
        names = [_CheckName("a link name", s) for s in link_names]
        if len(names) != count:
            raise ValueError(f"link_names must hold {count} names (the root link = DH link "
                             f"{_BASE_JOINTS}, then links {_BASE_JOINTS + 1}..{n}); got "
                             f"{len(names)}: {names}")
    every = names + [end_effector]
    if len(set(every)) != len(every):
        raise ValueError(f"the link names {names} and the end effector {end_effector!r} must "
                         "all differ")
    if "world" in every:
        raise ValueError("no link may be named 'world': Drake welds a link of that name to the "
                         "world")
    return names


def _Limits(chain, limits, effort, velocity) -> dict[str, JointLimits]:
    names = chain.joint_names()
    arm = names[_BASE_JOINTS:]
    given = {}
    for key, value in (limits or {}).items():
        if key in names[:_BASE_JOINTS]:
            raise ValueError(
                f"limits given for base joint {key!r}: the base's pose (x, y, φ) is the root "
                "link's planar joint, which the file does not hold; limits apply to the arm "
                f"joints {list(arm)}")
        if key not in arm:
            raise ValueError(f"limits given for an unknown joint {key!r}; the arm joints are "
                             f"{list(arm)}")
        if isinstance(value, JointLimits):
            value = {f: getattr(value, f) for f in ("lower", "upper", "effort", "velocity")}
        if not isinstance(value, Mapping):
            raise ValueError(f"limits[{key!r}] must be a JointLimits or a dict with keys "
                             f"lower, upper, effort, velocity; got {value!r}")
        unknown = sorted(set(value) - {"lower", "upper", "effort", "velocity"})
        if unknown:
            raise ValueError(f"limits[{key!r}] has unknown keys {unknown}; expected lower, "
                             "upper, effort, velocity")
        # None: not given (as JointLimits has it).
        given[key] = {k: v for k, v in value.items() if v is not None}
    out, missing = {}, []
    for i, name in enumerate(arm, start=_BASE_JOINTS):
        entry = given.get(name, {})
        lower, upper = entry.get("lower"), entry.get("upper")
        if (lower is None) != (upper is None):
            raise ValueError(f"joint {name!r}: give both lower and upper (a position range) or "
                             "neither")
        if lower is not None:
            lower = _Real(f"the lower limit of joint {name!r}", lower)
            upper = _Real(f"the upper limit of joint {name!r}", upper)
            if not lower < upper:
                raise ValueError(f"joint {name!r}: lower limit {lower:g} must be below the "
                                 f"upper limit {upper:g}")
        elif chain.joint_kinds()[i] == PRISMATIC:
            raise ValueError(
                f"prismatic joint {name!r} needs a position range (URDF has no unbounded "
                f"prismatic joint): pass limits={{{name!r}: {{'lower': ..., 'upper': ...}}}} "
                "in m")
        values = {}
        for field, default in (("effort", effort), ("velocity", velocity)):
            value = entry.get(field, default)
            if value is None:
                missing.append((name, field))
                continue
            value = _Real(f"the {field} limit of joint {name!r}", value)
            if value <= 0.0:
                raise ValueError(f"the {field} limit of joint {name!r} must be > 0; got "
                                 f"{value:g}")
            values[field] = value
        out[name] = JointLimits(lower, upper, values.get("effort"), values.get("velocity"))
    if missing:
        joints = sorted({name for name, _ in missing}, key=arm.index)
        fields = sorted({field for _, field in missing})
        raise ValueError(
            f"the URDF specification requires an effort and a velocity limit on every revolute "
            f"and prismatic joint; joints {joints} have no {' or '.join(fields)} limit: pass "
            "effort= [N m or N] and velocity= [rad/s or m/s] for every joint, or per joint in "
            "limits={name: {'effort': ..., 'velocity': ...}}")
    return out


def _CheckMassesMove(chain, masses):
    n = chain.num_joints()
    names = chain.joint_names()
    for i in range(_BASE_JOINTS, n):
        if all(masses[k].IsMassless() for k in range(i, n)):
            raise ValueError(
                f"joint {i + 1} ({names[i]!r}) moves only massless links ({i + 1}..{n}); "
                "expected a joint to move some mass (else D(q) has a zero row): give one of "
                "those links a positive mass")


# ---- writing -------------------------------------------------------------------------------------
def _Number(v) -> str:
    v = float(v)
    if abs(v) < 1e-15:
        v = 0.0
    return repr(v + 0.0)


def _Short(v) -> str:
    """A geometry dimension (drawn only: 12 significant digits)."""
    return f"{float(v):.12g}"


def _Numbers(values) -> str:
    return " ".join(_Number(v) for v in values)


def _OriginElement(X: RigidTransform) -> XmlElement:
    rpy = RollPitchYaw(X.rotation()).vector()
    return Element("origin", {"xyz": _Numbers(X.translation()), "rpy": _Numbers(rpy)})


def _CommentText(text: str) -> str:
    # "--" may not appear inside an XML comment.
    while "--" in text:
        text = text.replace("--", "- -")
    return text


def _Material(kind) -> XmlElement:
    name, rgba = _COLORS[kind]
    material = Element("material", {"name": name})
    SubElement(material, "color", {"rgba": rgba})
    return material


def _Shape(X, shape, attributes, name, color, collision):
    """A <visual> (and a <collision>) of one shape at X in the link frame."""
    out = []
    for kind in ("visual", "collision") if collision else ("visual",):
        element = Element(kind, {"name": f"{name}" if kind == "visual" else f"{name}_c"})
        element.append(_OriginElement(X))
        geometry = SubElement(element, "geometry")
        SubElement(geometry, shape, attributes)
        if kind == "visual":
            element.append(_Material(color))
        out.append(element)
    return out


def _Segments(link, points, radius, color, collision):
    out, k = [], 0
    for p0, p1 in zip(points, points[1:]):
        d = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
        length = float(np.linalg.norm(d))
        if length < _MIN_SEGMENT:
            continue
        R = RotationMatrix.MakeFromOneVector(d / length, 2)
        X = RigidTransform(R, 0.5 * (np.asarray(p0, dtype=float) + np.asarray(p1, dtype=float)))
        out += _Shape(X, "cylinder", {"radius": _Short(radius), "length": _Short(length)},
                      f"{link}_segment_{k}", color, collision)
        k += 1
    return out


def _InertiaBox(link, mass: LinkMassProperties, X_LF: RigidTransform, radius, collision):
    """The uniform box with the link's mass and principal moments, at its centre of mass."""
    I = mass.I_matrix
    if np.all(I - np.diag(np.diag(I)) == 0.0):
        moments, V = np.diag(I).copy(), np.eye(3)
    else:
        moments, V = np.linalg.eigh(I)
        if np.linalg.det(V) < 0.0:
            V[:, 2] = -V[:, 2]
    total = float(np.sum(moments))
    sides = [math.sqrt(max(6.0 * (total - 2.0 * moments[k]) / mass.m, 0.0)) for k in range(3)]
    sides = [max(s, radius) for s in sides]
    X_FBox = RigidTransform(RotationMatrix(V), np.array(mass.r))
    return _Shape(X_LF.multiply(X_FBox), "box", {"size": " ".join(_Short(v) for v in sides)},
                  f"{link}_inertia_box", "inertia", collision)


def _Inertial(mass: LinkMassProperties, X_LF: RigidTransform) -> XmlElement:
    """<inertial> in the link frame L of mass properties given in DH frame F."""
    R = X_LF.rotation().matrix()
    p = X_LF.translation() + R @ np.array(mass.r)
    I = R @ mass.I_matrix @ R.T
    I = 0.5 * (I + I.T)
    inertial = Element("inertial")
    inertial.append(Element("origin", {"xyz": _Numbers(p), "rpy": "0 0 0"}))
    SubElement(inertial, "mass", {"value": _Number(mass.m)})
    SubElement(inertial, "inertia", {
        "ixx": _Number(I[0, 0]), "ixy": _Number(I[0, 1]), "ixz": _Number(I[0, 2]),
        "iyy": _Number(I[1, 1]), "iyz": _Number(I[1, 2]), "izz": _Number(I[2, 2])})
    return inertial


def _MassComment(index, joint_name, mass) -> XmlElement:
    if mass.IsMassless():
        return Comment(f" DH link {index} (joint {joint_name!r}): massless ")
    I = mass.I_matrix
    moments = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[1, 2], I[0, 2]]
    text = (f"DH link {index} (joint {joint_name!r}) as given, in DH frame {{{index}}}: "
            f"m = {_Number(mass.m)} kg, r = ({', '.join(_Number(v) for v in mass.r)}) m, I "
            f"about the centre of mass (Ixx, Iyy, Izz, Ixy, Iyz, Ixz) = "
            f"({', '.join(_Number(v) for v in moments)}) kg m^2; written below in the link's "
            "frame.")
    lines = textwrap.wrap(text, width=88)
    return Comment(_CommentText(" " + "\n       ".join(lines) + " "))


def _Header(chain, name, root, end_effector) -> str:
    table = chain.FormatDHTable()
    names = chain.joint_names()
    return _CommentText(f"""
  {name}: written by mm_drake (robots.dh_urdf.WriteUrdfFromDH) from a {chain.convention} DH
  table, SI units (m, rad, kg, kg m^2); the table (lengths in mm):

{table}

  The base: DH joints 1-3 ({', '.join(names[:3])}) are the base's planar pose and are not in
  this file. The root link "{root}" is the base (DH link 3); its frame is on the floor below
  the heading axis, x along the heading at phi = 0: X_WR = Trans(x, y, 0) Rz(phi). mm_drake's
  FromUrdf(path, base=..., end_effector="{end_effector}") attaches it to the world with a planar
  joint; another tool sees a free root link (Drake) or one fixed to the world (Pinocchio, unless
  given a planar root joint).
  Frames: the frame of the link that DH joint i moves is on joint i's axis, z along it (standard
  DH: frame (i-1) turned by theta_i and moved d_i along its z; modified DH: frame (i)); a joint's
  origin is the constant part of its DH row, its axis z, its position the DH coordinate q_i.
  Each link's mass properties were given in its DH frame (as noted at the link) and are written
  in the link's frame. "{end_effector}" is the end-effector frame E (X_nE from DH frame n).
""")


def WriteUrdfFromDH(chain: SerialChain | MobileManipulatorModel, links: Sequence[object], *,
                    name: str, path: str | os.PathLike[str] | None = None,
                    effort: float | None = None, velocity: float | None = None,
                    limits: Mapping[str, JointLimits | Mapping[str, Any]] | None = None,
                    end_effector: str = "end_effector", link_names: Sequence[str] | None = None,
                    geometry: str | None = "visual", link_radius: float = 0.02) -> str:
    """The URDF text of a wheeled mobile manipulator given by a DH table and its links' mass
    properties (see the module docstring for the conventions); written to ``path`` too if
    given.

    Args:
        chain: a DH ``SerialChain`` (standard or modified; X_W0 and X_nE as the model uses
            them), or a ``MobileManipulatorModel`` built on one. Its first three joints are the
            base's planar pose (x, y, φ).
        links: one entry per DH row (n in all): a :class:`LinkMassProperties`, a dict with
            Corke's keys ``m``, ``r``, ``I``, an object with those attributes (a Robotics
            Toolbox ``Link``), or None (massless). Entries 1 and 2 (the base's translations)
            must be massless; entry 3 is the base's body.
        name: the robot's name (``<robot name>``).
        path: a file to write (its folder must exist); None: only return the text.
        effort, velocity: the effort [N m or N] and velocity [rad/s or m/s] limits of every arm
            joint without its own in ``limits`` (the URDF specification requires both).
        limits: arm joint name → :class:`~mm_drake.description.tree.JointLimits` or a
            dict with ``lower``, ``upper`` (the joint's range in q, rad or m; required for a
            prismatic joint; a revolute joint without one is ``continuous``), ``effort``,
            ``velocity``.
        end_effector: the name of the end-effector link E.
        link_names: the names of the root link (DH link 3) and of links 4..n (default
            ``base_link``, ``link4``, ...). The joints keep the chain's joint names.
        geometry: None, ``"visual"`` or ``"visual_and_collision"`` (see the module docstring).
        link_radius: the radius of the segment cylinders [m].

    Returns:
        The URDF text.

    Raises:
        ValueError: see the module docstring's list; naming the link, joint or argument.
    """
    chain = _CheckChain(chain)
    name = _CheckName("name", name)
    end_effector = _CheckName("end_effector", end_effector)
    if geometry not in GEOMETRY_KINDS:
        raise ValueError(f"geometry must be one of {list(GEOMETRY_KINDS)}; got {geometry!r}")
    radius = _Real("link_radius", link_radius)
    if radius <= 0.0:
        raise ValueError(f"link_radius must be > 0 m; got {link_radius!r}")
    n = chain.num_joints()
    joint_names = chain.joint_names()
    if isinstance(links, (str, bytes)) or not isinstance(links, Sequence):
        raise ValueError(f"links must be a sequence of {n} entries, one per DH row; got "
                         f"{type(links).__name__}")
    if len(links) != n:
        raise ValueError(
            f"links holds {len(links)} entries; expected {n}, one per DH row "
            f"({', '.join(joint_names)}): None for the base's virtual links 1 and 2, the base's "
            "body for link 3, then each arm link")
    masses = [_AsMassProperties(entry, i + 1, joint_names[i]) for i, entry in enumerate(links)]
    for i in range(_BASE_JOINTS - 1):
        if not masses[i].IsMassless():
            raise ValueError(
                f"link {i + 1} (joint {joint_names[i]!r}) has mass {masses[i].m:g} kg: DH links "
                "1 and 2 are the base's translations, no bodies (the file's root link is the "
                "whole base). Give them None and put the base's mass properties on link 3 "
                f"(joint {joint_names[_BASE_JOINTS - 1]!r}), in DH frame {{3}}")
    _CheckMassesMove(chain, masses)
    if f"{end_effector}_joint" in joint_names:
        raise ValueError(f"the end effector's fixed joint {end_effector + '_joint'!r} would have "
                         "the name of a chain joint; choose another end_effector name")
    urdf_links = _LinkNames(link_names, chain, end_effector)
    joint_limits = _Limits(chain, limits, effort, velocity)
    collision = geometry == "visual_and_collision"

    parts = [_RowParts(j, chain.convention) for j in chain.joints]
    X_nE = _Snapped(chain.X_nE)
    # X_R{3}: the root frame R is the world frame at q = 0.
    X = _Snapped(chain.X_W0)
    for B, C, _ in parts[:_BASE_JOINTS - 1]:
        X = X.multiply(B).multiply(C)
    X_RL3 = X.multiply(parts[_BASE_JOINTS - 1][0])
    X_LF = [None] * n  # X_{L_i, {i}}: link i's DH frame in its URDF link frame.
    X_LF[_BASE_JOINTS - 1] = X_RL3.multiply(parts[_BASE_JOINTS - 1][1])
    for i in range(_BASE_JOINTS, n):
        X_LF[i] = parts[i][1]

    robot = Element("robot", {"name": name})
    robot.append(Comment(_Header(chain, name, urdf_links[0], end_effector)))

    def Link(i):  # 0-based DH index i >= 2
        link_name = urdf_links[i - (_BASE_JOINTS - 1)]
        element = Element("link", {"name": link_name})
        mass = masses[i]
        element.append(_MassComment(i + 1, joint_names[i], mass))
        if not mass.IsMassless():
            element.append(_Inertial(mass, X_LF[i]))
        if geometry is not None:
            color = "base" if i == _BASE_JOINTS - 1 else "link"
            # The rigid segments: joint i's axis point, frame {i}, the path to the next joint.
            F = X_LF[i]
            points = [np.zeros(3)]
            if i == _BASE_JOINTS - 1:
                points.append(X_RL3.translation())
            points.append(F.translation())
            if i + 1 < n:
                B, _, corners = parts[i + 1]
                points += [F.multiply(K).translation() for K in corners]
                points.append(F.multiply(B).translation())
            else:
                points.append(F.multiply(X_nE).translation())
            for shape in _Segments(link_name, points, radius, color, collision):
                element.append(shape)
            if i >= _BASE_JOINTS:
                if chain.joint_kinds()[i] == REVOLUTE:
                    housing = ("cylinder", {"radius": _Short(1.5 * radius),
                                            "length": _Short(3.0 * radius)})
                else:
                    size = (2.5 * radius, 2.5 * radius, 3.0 * radius)
                    housing = ("box", {"size": " ".join(_Short(v) for v in size)})
                for shape in _Shape(RigidTransform(), housing[0], housing[1],
                                    f"{link_name}_joint_housing", "joint", False):
                    element.append(shape)
            if not mass.IsMassless():
                for shape in _InertiaBox(link_name, mass, F, radius, collision):
                    element.append(shape)
        return element, link_name

    root, parent = Link(_BASE_JOINTS - 1)
    robot.append(root)
    for i in range(_BASE_JOINTS, n):
        element, link_name = Link(i)
        robot.append(element)
        jname = joint_names[i]
        lim = joint_limits[jname]
        if chain.joint_kinds()[i] == PRISMATIC:
            kind = "prismatic"
        else:
            kind = "continuous" if lim.lower is None else "revolute"
        joint = SubElement(robot, "joint", {"name": jname, "type": kind})
        SubElement(joint, "parent", {"link": parent})
        SubElement(joint, "child", {"link": link_name})
        joint.append(_OriginElement(X_LF[i - 1].multiply(parts[i][0])))
        SubElement(joint, "axis", {"xyz": "0 0 1"})
        attributes = {}
        if lim.lower is not None:
            attributes.update(lower=_Number(lim.lower), upper=_Number(lim.upper))
        attributes.update(effort=_Number(lim.effort), velocity=_Number(lim.velocity))
        SubElement(joint, "limit", attributes)
        parent = link_name
    tip = SubElement(robot, "link", {"name": end_effector})
    tip.append(Comment(" the end-effector frame E: massless "))
    if geometry is not None:
        for shape in _Shape(RigidTransform(), "sphere", {"radius": _Short(radius)},
                            f"{end_effector}_marker", "tip", False):
            tip.append(shape)
    joint = SubElement(robot, "joint", {"name": f"{end_effector}_joint", "type": "fixed"})
    SubElement(joint, "parent", {"link": parent})
    SubElement(joint, "child", {"link": end_effector})
    joint.append(_OriginElement(X_LF[n - 1].multiply(X_nE)))

    text = DocumentText(robot)
    # The same checks every URDF gets before Drake reads it (a guard on the arithmetic above).
    ValidateUrdfStringMassProperties(text, f"the URDF written for {name!r}")
    if path is not None:
        file = Path(path).expanduser()
        if not file.parent.is_dir():
            raise ValueError(f"cannot write {str(path)!r}: the folder {str(file.parent)!r} does "
                             "not exist")
        file.write_text(text)
    return text
