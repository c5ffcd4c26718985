"""Where a wheeled base stands: its ground contacts, their support polygon and the robot's
centre of mass over it, and the wheels a differential drive cannot have.

The base-level model has no ground contact: the wheels' no-slip condition is a constraint on
q̇, and nothing in eq. 7 holds the base up. Whether the robot it describes could stand is read
here from the description, at the *home configuration* (every chain joint at 0, or at the limit
nearest to 0; locked and welded joints at their values):

- **ground contacts**: the lowest points, in the root link's frame R, of the round collision
  geometry rigid with the base (spheres; cylinders and capsules lying with their axis
  horizontal: the driven wheels and the caster wheels), those within :data:`CONTACT_TOLERANCE`
  of the lowest one (the floor). A cylinder touches along its width: both ends of its lowest
  line count. Meshes and boxes are not taken as contacts (a chassis mesh's bottom is not where
  the robot stands); a description whose wheels are meshes only (PR2's) has no support here;
  :func:`BaseSupport` then returns None.
- **support polygon**: the convex hull of the contacts in the floor's plane (Drake's
  ``VPolytope.GetMinimalRepresentation``, qhull).
- **margin**: the signed distance from the centre of mass's floor projection (Drake's
  ``CalcCenterOfMassPositionInWorld`` of the robot's plant) to the polygon's nearest edge,
  positive inside; outside, minus the largest distance beyond an edge's line. Where the
  accelerations matter the zero-moment point, not the centre of mass, must stay inside; this
  static margin is the first check.

A differential drive rolls on its two coaxial driven wheels; its other ground contacts must be
casters that swivel. A wheel that turns about an axis parallel to the driven axle but off it
(a skid-steering robot's second axle, a mecanum base declared a differential drive) would slide
sideways whenever the base turns: the model's no-lateral-slip constraint is then wrong
(:func:`WheelsOffTheAxle`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.description.tree import JointPoseInRoot
from mm_drake.description.wheels import WHEEL_JOINT_TYPES, IsWheelJoint

if TYPE_CHECKING:
    from collections.abc import Collection

    from mm_drake.description.tree import UrdfDescription
    from mm_drake.robots.from_urdf import UrdfRobot

__all__ = [
    "CONTACT_TOLERANCE",
    "BaseSupport",
    "HomeConfiguration",
    "SupportPolygon",
    "WheelsOffTheAxle",
]

#: Geometry points within this of the lowest one touch the floor [m].
CONTACT_TOLERANCE = 0.005
#: An axis is horizontal, or parallel to another, within this (unit-vector components).
_AXIS_TOLERANCE = 1e-6


@dataclass(frozen=True)
class SupportPolygon:
    """The ground contacts of a base and the centre of mass over them (see the module
    docstring), in the root link's frame R at the home configuration q (R on the world's
    origin).

    ``contacts``: (link, x, y, z) of each contact point [m]; ``hull``: the support polygon's
    vertices (K × 2, counter-clockwise; for a degenerate support, the ends of the line or the
    one point); ``p_RCm``: the robot's centre of mass [m]; ``margin``: its signed distance to the
    polygon's edges [m] (> 0 inside; nan for a degenerate support); ``degenerate``: the contacts
    lie on one line (or in one point)."""

    contacts: tuple[tuple[str, float, float, float], ...]
    hull: np.ndarray
    p_RCm: np.ndarray
    margin: float
    degenerate: bool
    q: np.ndarray

    @property
    def contact_links(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c[0] for c in self.contacts))

    def Describe(self) -> str:
        """One line: the contacts, the polygon and the margin."""
        com = f"centre of mass ({self.p_RCm[0]:.4g}, {self.p_RCm[1]:.4g}) m"
        if self.degenerate:
            return (f"{len(self.contacts)} ground contacts on one line "
                    f"({', '.join(self.contact_links)}): no support polygon; {com}")
        return (f"{len(self.contacts)} ground contacts ({', '.join(self.contact_links)}), a "
                f"{len(self.hull)}-gon; {com}, {self.margin:+.4g} m from its nearest edge "
                f"({'inside' if self.margin >= 0 else 'OUTSIDE'})")

    def as_dict(self) -> dict:
        return {"contacts": [list(c) for c in self.contacts], "hull": self.hull.tolist(),
                "p_RCm": self.p_RCm.tolist(),
                "margin": None if np.isnan(self.margin) else self.margin,
                "degenerate": self.degenerate}


def HomeConfiguration(robot: UrdfRobot) -> np.ndarray:
    """The model's q with the base at the origin and every other coordinate at 0, or at the
    limit nearest to 0 (``robot.position_limits()``)."""
    lower, upper = robot.position_limits()
    return np.clip(np.zeros(robot.model.num_positions()), lower, upper)


def _LowestPoints(geometry, X_WL) -> list[np.ndarray]:
    """The lowest points of a round geometry in W (empty for other shapes or a cylinder that
    does not lie horizontally)."""
    X_WG = X_WL.multiply(geometry.X_LG)
    center = X_WG.translation()
    down = np.array([0.0, 0.0, -1.0])
    if geometry.kind == "sphere":
        return [center + geometry.radius * down]
    if geometry.kind in ("cylinder", "capsule"):
        axis = X_WG.rotation().matrix()[:, 2]
        if abs(axis[2]) > _AXIS_TOLERANCE:
            return []
        half = 0.5 * geometry.length * axis
        return [center + half + geometry.radius * down, center - half + geometry.radius * down]
    return []


def _Hull(points: np.ndarray):
    """(vertices counter-clockwise, A, b of the half-planes A p <= b), or (ends, None, None) for
    points on one line."""
    from pydrake.geometry.optimization import HPolyhedron, VPolytope

    centered = points - points.mean(axis=0)
    s = np.linalg.svd(centered, compute_uv=False) if len(points) > 1 else np.zeros(1)
    if len(points) < 3 or s[-1] <= 1e-9 * max(1.0, s[0]):
        if len(points) == 1:
            return points.copy(), None, None
        direction = np.linalg.svd(centered)[2][0]
        t = centered @ direction
        return points[[int(np.argmin(t)), int(np.argmax(t))]], None, None
    polytope = VPolytope(points.T).GetMinimalRepresentation()
    vertices = polytope.vertices().T
    middle = vertices.mean(axis=0)
    order = np.argsort(np.arctan2(vertices[:, 1] - middle[1], vertices[:, 0] - middle[0]))
    halfplanes = HPolyhedron(polytope)
    return vertices[order], halfplanes.A(), halfplanes.b()


def BaseSupport(robot: UrdfRobot, q: np.ndarray | None = None) -> SupportPolygon | None:
    """The base's ground contacts, support polygon and the centre of mass over it at ``q``
    (default :func:`HomeConfiguration`), or None if no round geometry rigid with the base is
    found, or the robot has no plant (a car-like base; see the module docstring)."""
    from pydrake.multibody.tree import JointIndex

    if not getattr(robot, "has_dynamics", True):
        return None  # no plant: a car-like base's steering angle has no joint
    description = robot.Description()
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    q = HomeConfiguration(robot) if q is None else np.asarray(q, dtype=float)
    positions = np.zeros(plant.num_positions())
    positions[robot.PlantPositionOrder(plant)] = q
    plant.SetPositions(context, positions)
    # The bodies the chain's joints move (beyond the base's planar joint) are not the base.
    base_coordinates = set(robot.wheel_joints)
    chain = [JointIndex(i) for i in range(plant.num_joints())
             if plant.get_joint(JointIndex(i)).num_positions() == 1
             and plant.get_joint(JointIndex(i)).name() not in base_coordinates]
    moved = {int(b) for b in plant.GetBodiesKinematicallyAffectedBy(chain)} if chain else set()
    candidates = []
    instance = plant.GetBodyByName(description.root_link).model_instance()
    for i in plant.GetBodyIndices(instance):
        body = plant.get_body(i)
        if int(i) in moved or body.name() not in description.links:
            continue
        X_WL = plant.EvalBodyPoseInWorld(context, body)
        for geometry in description.links[body.name()].collisions:
            candidates.extend((body.name(), p) for p in _LowestPoints(geometry, X_WL))
    if not candidates:
        return None
    floor = min(p[2] for _, p in candidates)
    contacts = [(link, *(float(v) + 0.0 for v in p)) for link, p in candidates
                if p[2] <= floor + CONTACT_TOLERANCE]
    points = np.array([[c[1], c[2]] for c in contacts])
    hull, A, b = _Hull(points)
    p_RCm = plant.CalcCenterOfMassPositionInWorld(context)
    if A is None:
        margin, degenerate = float("nan"), True
    else:
        norms = np.linalg.norm(A, axis=1)
        margin, degenerate = float(np.min((b - A @ p_RCm[:2]) / norms)), False
    return SupportPolygon(tuple(contacts), hull, np.asarray(p_RCm, dtype=float), margin,
                          degenerate, q)


def WheelsOffTheAxle(description: UrdfDescription, wheel_joints: Collection[str] = (),
                     on_path: Collection[str] = ()) -> dict[str, tuple[float, float, float]]:
    """The wheel joints hanging from the base (through fixed joints, off the chain) whose axis
    is parallel to the root frame's y (a differential drive's axle) but which are not on the
    driven axle: joint name -> its origin (x, y, z) in R [m]. The driven axle is the line
    through the named ``wheel_joints``; without them, every such wheel is listed when there are
    more than two, or two that are not coaxial."""
    found = {}
    for joint in description.joints.values():
        if joint.name in on_path or joint.type not in WHEEL_JOINT_TYPES:
            continue
        X_RJ, _ = JointPoseInRoot(description, joint)
        if X_RJ is None:
            continue
        axis_R = X_RJ.rotation().matrix() @ np.array(joint.unit_axis)
        if abs(axis_R[0]) > _AXIS_TOLERANCE or abs(axis_R[2]) > _AXIS_TOLERANCE:
            continue
        if IsWheelJoint(description, joint):
            found[joint.name] = X_RJ.translation()
    driven = [found[w] for w in wheel_joints if w in found]
    if driven:
        x0, z0 = np.mean([p[0] for p in driven]), np.mean([p[2] for p in driven])
        off = {name: p for name, p in found.items() if name not in wheel_joints and
               (abs(p[0] - x0) > 1e-6 or abs(p[2] - z0) > 1e-6)}
    else:
        xz = {(round(p[0], 6), round(p[2], 6)) for p in found.values()}
        off = dict(found) if len(found) > 2 or len(xz) > 1 else {}
    return {name: tuple(float(v) + 0.0 for v in p) for name, p in off.items()}
