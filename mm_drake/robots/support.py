"""Tip-over over a run: the margins of the centre of mass and of the zero-moment point against
the base's support polygon, at every logged sample.

The ideal model keeps the base on the floor by construction (its planar joint): it never tips,
whatever the arm does. A real base stays on its wheels only while the floor can push where it
must, i.e. while the zero-moment point (ZMP: the point of the floor about which the floor's
reaction has no horizontal moment) lies inside the convex hull of the ground contacts. At rest
the ZMP is the centre of mass projected on the floor.

- The ground contacts and their polygon are the base's, from its description
  (:func:`mm_drake.robots.stance.BaseSupport`: the lowest points of the round collision
  geometry rigid with the base, in the root link's frame R). They are rigid with R, so one
  polygon serves every configuration.
- :func:`CalcSupportMargins` evaluates, at each logged sample (q, η), the signed distance [m]
  from the polygon (:func:`PolygonMargin`: > 0 inside, the distance to the nearest edge;
  outside, minus the largest distance beyond an edge's line, the definition ``BaseSupport``
  uses) of
  - the centre of mass C projected on the floor (Drake's ``CalcCenterOfMassPositionInWorld``
    of the robot's MultibodyPlant), and
  - the ZMP, from Newton-Euler for the whole robot: with h_O = (L_O, P) its spatial momentum
    about the world origin O (Drake's ``CalcSpatialMomentumInWorldAboutPoint``), the floor's
    force is F = Ṗ − m g and its moment about O is M_O = L̇_O − p_OC × m g, so on the floor
    plane z = z_f the ZMP is p_x = (z_f F_x − M_O,y) / F_z, p_y = (z_f F_y + M_O,x) / F_z.
    L̇_O and Ṗ are differences over the logged samples (``numpy.gradient``: central, second
    order in the log period, inside; first order at the two ends), so the ZMP needs at least 3
    samples and is as good as the log resolves the accelerations.

A negative margin says a real robot would tip (C outside: even at rest) or lift a contact (the
ZMP outside: under these accelerations). :class:`SupportMargins` reports the smallest margin of
each and the first time it went negative, and its crossings join the run's ``LimitReport``
(``mm_drake.robots.limits``), so ``Simulate`` warns about them as about any limit crossed.

Units: m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.robots.limits import LimitCrossing

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.robots.robot import Robot
    from mm_drake.robots.stance import SupportPolygon

__all__ = ["CalcSupportMargins", "GRAVITY", "PolygonMargin", "PolygonMargins", "SupportMargins",
           "SupportPolygonOf"]

#: Standard gravity [m/s²], the magnitude of Drake's default gravity field.
GRAVITY = 9.81


def PolygonMargins(vertices: npt.ArrayLike, points: npt.ArrayLike) -> np.ndarray:
    """The signed margins [m] (N,) of ``points`` (N, 2 or more: x, y first) in the convex
    polygon of ``vertices`` (h >= 3, counter-clockwise): for each point, the least distance
    from an edge's line, > 0 on the inner side. Inside, the distance to the nearest edge;
    outside, minus the largest distance beyond an edge's line."""
    V = np.asarray(vertices, dtype=float)
    P = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    E = np.roll(V, -1, axis=0) - V
    inward = np.column_stack([-E[:, 1], E[:, 0]]) / np.hypot(E[:, 0], E[:, 1])[:, None]
    offsets = np.einsum("ij,ij->i", inward, V)
    return np.min(P @ inward.T - offsets, axis=1)


def PolygonMargin(vertices: npt.ArrayLike, p: npt.ArrayLike) -> float:
    """:func:`PolygonMargins` of one point ``p`` (x, y)."""
    return float(PolygonMargins(vertices, np.asarray(p, dtype=float).reshape(1, -1))[0])


def SupportPolygonOf(robot: Robot) -> SupportPolygon:
    """The base's support (``mm_drake.robots.stance.BaseSupport`` at the home configuration:
    its contacts and hull in the root link's frame), made once per robot.

    Raises:
        ValueError: a robot whose description gives no ground contacts (no round collision
            geometry rigid with the base, or a robot not built from a URDF by ``FromUrdf``),
            or contacts on one line (no polygon: a base on two wheels and no caster).
    """
    from mm_drake.codegen import Cached

    return Cached(robot, "support_polygon", lambda: _Support(robot))


def _Support(robot):
    from mm_drake.robots.stance import BaseSupport

    if not hasattr(robot, "description") or not hasattr(robot, "wheel_joints"):
        raise ValueError(f"robot {robot.name!r} ({type(robot).__name__}) was not made from a "
                         "URDF by FromUrdf: its ground contacts are not read")
    support = BaseSupport(robot)
    if support is None:
        raise ValueError(f"the description of {robot.name!r} has no round collision geometry "
                         "rigid with the base (spheres, horizontal cylinders): its ground "
                         "contacts are unknown")
    if support.degenerate:
        raise ValueError(f"the ground contacts of {robot.name!r} ({support.Describe()}) span "
                         "no area: no support polygon")
    return support


@dataclass(frozen=True)
class SupportMargins:
    """The support margins over a logged run (:func:`CalcSupportMargins`).

    Attributes:
        vertices: the support polygon (counter-clockwise) in the root link's frame R [m].
        contacts: the contacts' links.
        floor_height: the floor's height in R [m] (the contacts' lowest points).
        times: (N,) [s].
        com_margin: (N,) the margin [m] of the centre of mass projected on the floor.
        zmp_margin: (N,) the margin [m] of the zero-moment point, or None (fewer than 3
            samples, or no η).
        com_W, zmp_W: (N, 2) the points on the floor in the world [m] (zmp_W None as
            zmp_margin).
    """

    vertices: np.ndarray
    contacts: tuple
    floor_height: float
    times: np.ndarray
    com_margin: np.ndarray
    zmp_margin: np.ndarray | None
    com_W: np.ndarray
    zmp_W: np.ndarray | None

    def Crossings(self) -> list[LimitCrossing]:
        """The stretches with a negative margin as ``LimitCrossing``s (kinds
        ``"center_of_mass"`` and ``"zero_moment_point"``, names ``support_margin`` and
        ``zmp_margin``; the limit is 0 and the excess −margin)."""
        crossings = []
        for kind, name, margin in (("center_of_mass", "support_margin", self.com_margin),
                                   ("zero_moment_point", "zmp_margin", self.zmp_margin)):
            if margin is None or not np.any(margin < 0.0):
                continue
            first = int(np.argmax(margin < 0.0))
            worst = int(np.argmin(margin))
            crossings.append(LimitCrossing(
                kind=kind, name=name, joint=None, unit="m", lower=0.0, upper=math.inf,
                first_time=float(self.times[first]), first_value=float(margin[first]),
                largest_excess=float(-margin[worst]),
                largest_excess_time=float(self.times[worst])))
        return crossings

    def Summary(self) -> dict:
        """JSON-ready: the polygon, and per margin its smallest value, when, and the first time
        it went negative (None: never)."""
        def Of(margin):
            if margin is None:
                return None
            worst = int(np.argmin(margin))
            negative = np.flatnonzero(margin < 0.0)
            return {"smallest": float(margin[worst]), "smallest_time": float(self.times[worst]),
                    "first_negative_time": (float(self.times[negative[0]]) if negative.size
                                            else None)}

        return {"vertices": self.vertices.tolist(), "contacts": list(self.contacts),
                "floor_height": self.floor_height, "center_of_mass": Of(self.com_margin),
                "zero_moment_point": Of(self.zmp_margin), "unit": "m"}


def CalcSupportMargins(robot: Robot, times: npt.ArrayLike, q: npt.ArrayLike,
                       eta: npt.ArrayLike | None = None, *, gravity: float = GRAVITY
                       ) -> SupportMargins:
    """The margins of the centre of mass and of the zero-moment point in the robot's support
    polygon (module docstring) at the samples ``times`` (N,, increasing), ``q`` (N, n) and
    ``eta`` (N, m; None: the centre of mass only). ``gravity`` [m/s²]: g along −z.

    Raises:
        ValueError: as :func:`SupportPolygonOf`, or arrays of the wrong shapes.
    """
    support = SupportPolygonOf(robot)
    vertices = np.asarray(support.hull, dtype=float)
    floor = float(min(c[3] for c in support.contacts))
    model = robot.model
    times = np.asarray(times, dtype=float).ravel()
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    count, n, m = times.shape[0], model.num_positions(), model.num_actuators()
    if Q.shape != (count, n):
        raise ValueError(f"CalcSupportMargins: q must have shape ({count}, {n}); got {Q.shape}")
    H = ETA = None
    if eta is not None:
        ETA = np.atleast_2d(np.asarray(eta, dtype=float))
        if ETA.shape != (count, m):
            raise ValueError(f"CalcSupportMargins: eta must have shape ({count}, {m}); got "
                             f"{ETA.shape}")
        if count >= 3:
            if np.any(np.diff(times) <= 0.0):
                raise ValueError("CalcSupportMargins: times must increase")
            H = np.zeros((count, 6))
    dynamics = robot.MakeMultibodyDynamics()
    plant = dynamics.plant
    if H is not None and plant.num_positions() != plant.num_velocities():
        raise ValueError(f"the plant of {robot.name!r} has {plant.num_positions()} positions "
                         f"and {plant.num_velocities()} velocities; the ZMP needs v = q̇")
    order = list(dynamics.position_order)
    context = plant.CreateDefaultContext()
    body_R = plant.GetBodyByName(robot.description.root_link)
    x = np.zeros(plant.num_positions())
    v = np.zeros(plant.num_velocities())
    com_W = np.zeros((count, 3))
    R_WR = np.zeros((count, 3, 3))
    p_WR = np.zeros((count, 3))
    origin = np.zeros(3)
    for k in range(count):
        x[order] = Q[k]
        plant.SetPositions(context, x)
        if H is not None:
            v[order] = np.asarray(model.CalcS(Q[k]), dtype=float) @ ETA[k]  # q̇ = S η
            plant.SetVelocities(context, v)
            h = plant.CalcSpatialMomentumInWorldAboutPoint(context, origin)
            H[k, :3] = h.rotational()
            H[k, 3:] = h.translational()
        com_W[k] = plant.CalcCenterOfMassPositionInWorld(context)
        X_WR = plant.EvalBodyPoseInWorld(context, body_R)
        R_WR[k] = X_WR.rotation().matrix()
        p_WR[k] = X_WR.translation()

    def InR(p_W):  # p_R = R_WRᵀ (p_W − p_WR), per sample
        return np.einsum("kji,kj->ki", R_WR, p_W - p_WR)

    com_margin = PolygonMargins(vertices, InR(com_W))
    zmp_W = zmp_margin = None
    if H is not None:
        mass = plant.CalcTotalMass(context)
        g_W = np.array([0.0, 0.0, -gravity])
        Hdot = np.gradient(H, times, axis=0)
        F = Hdot[:, 3:] - mass * g_W
        M = Hdot[:, :3] - np.cross(com_W, mass * g_W)
        z_f = p_WR[:, 2] + R_WR[:, 2, 2] * floor  # the floor's height in W (R level)
        p_W = np.column_stack([(z_f * F[:, 0] - M[:, 1]) / F[:, 2],
                               (z_f * F[:, 1] + M[:, 0]) / F[:, 2], z_f])
        zmp_W = p_W[:, :2].copy()
        zmp_margin = PolygonMargins(vertices, InR(p_W))
    return SupportMargins(vertices=vertices, contacts=tuple(support.contact_links),
                          floor_height=floor, times=times, com_margin=com_margin,
                          zmp_margin=zmp_margin, com_W=com_W[:, :2].copy(), zmp_W=zmp_W)
