"""The robot's collision geometry: what each link's shape is when it is kept from obstacles.

Drake's URDF parser uses collision meshes only in the formats it reads (``.obj``, ``.gltf``,
``.vtk``); mm_drake drops the others (``.stl``, ``.dae``) from the text it parses
(``FromUrdf``), so a plant of TIAGo holds only its 14 primitive collision shapes (wheels,
casters, antennas, torso boxes, tool cylinders) and its arm none. :class:`RobotCollisionGeometry`
says, per link, which shapes stand for it, from the robot's description:

- a URDF primitive (box, cylinder, sphere, capsule) is kept as it is;
- a collision mesh (``substitute="convex_hull"``, the default) becomes the convex hull of its
  vertices: an STL's vertices (:func:`~mm_drake.robots.meshes.ReadStl`), a Collada file's
  (:func:`ReadColladaVertices`: the vertices its triangles use, through its nodes' transforms
  and its unit), Drake's own reading for ``.obj``/``.gltf``/``.vtk``; each times the URDF's
  ``scale``. They are registered as a Drake ``Convex`` made from those points in memory (Drake
  computes the hull: ``Convex.GetConvexHull``; no file is written). A hull covers the mesh, so
  distances to it are never larger than to the mesh; where the mesh is concave the hull is
  larger (a gripper's open jaws become a solid block);
- ``substitute="spheres"``: every shape but a sphere (meshes and the URDF's boxes, cylinders
  and capsules alike) becomes a few spheres whose union holds its hull (:func:`SphereCover`:
  a grid of cells about as wide as the shape is thick across its two longest axes, one sphere
  each). Larger than the hull (by up to about half a cell's diagonal beyond a flat face: a
  flat base is covered badly, an arm's link well), but every pair with a primitive obstacle is
  then Drake's closed form: exact, smooth distances and normals (see below); more pairs to
  compute (``DistanceQuery(closest_per_link=True)`` keeps one per link and obstacle);
- ``substitute="none"`` drops meshes, as Drake does;
- a link without any ``<collision>`` has no shape unless ``visual_fallback`` (then its visual
  geometry stands for it, by the same rules: e.g. the paper's robot, whose URDF has visuals
  only);
- ``overrides`` replace a link's shapes: link name → a shape or a sequence of shapes
  (:class:`~mm_drake.scene.scene.Box`, ``Cylinder``, ``Capsule``, ``Sphere``, ``MeshObstacle``,
  their ``xyz``/``rpy`` the pose X_LG in the link's frame L), None or ``()`` to give the link
  no shape at all, or a substitute's name for that link alone (spheres suit long links such as
  an arm's, badly a flat base: keep its hull).

``print(collision)`` (:meth:`RobotCollisionGeometry.Summary`) lists each link's shapes and
where they come from; :meth:`RobotCollisionGeometry.AddToPlant` registers them on a plant that
holds the robot.

Which pairs Drake's ``QueryObject.ComputeSignedDistancePairwiseClosestPoints`` supports (drake
1.51, checked shape by shape): every pair of Sphere, Box, Cylinder, Capsule, Ellipsoid and
Convex; a HalfSpace only with a Sphere (any other pair with a HalfSpace throws). A sphere
against a sphere, box, cylinder, capsule or half space is computed in closed form (exact to
round-off, smooth in the poses). Every other pair (a Convex hull against anything, a sphere
against a Convex, box–box, box–cylinder, ...) goes to FCL's GJK/EPA, stopped at Drake's
tolerance 1e-6 on its own measure of progress: measured here, its distances come out above the
true ones by up to ~4e-6 m, and its witness points and normal (n̂ = (p_WCa − p_WCb)/d) are off
by ~2e-3 rad typically and up to ~1.5e-2 rad (TIAGo's hulls against a sphere), which is the
accuracy of a distance's Jacobian on that path. The substitutes here (Convex hulls, spheres and
the URDF's primitives) therefore work against every obstacle kind of :mod:`mm_drake.scene.scene`
(which has no half space); ``"spheres"`` (or sphere overrides) gives exact distances and
Jacobians against primitive obstacles.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake import geometry as drake_geometry
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from mm_drake.robots.meshes import ReadStl
from mm_drake.robots.robot import Robot
from mm_drake.scene.scene import OBSTACLE_KINDS

if TYPE_CHECKING:
    from pydrake.geometry import GeometryId, ProximityProperties
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import ModelInstanceIndex

    from mm_drake.description.tree import GeometrySummary

__all__ = [
    "CONVEX_HULL",
    "LinkShape",
    "NONE",
    "ReadColladaVertices",
    "ReadMeshVertices",
    "RobotCollisionGeometry",
    "SPHERES",
    "SUBSTITUTES",
    "SphereCover",
]

CONVEX_HULL = "convex_hull"
SPHERES = "spheres"
NONE = "none"
#: What a collision mesh becomes (see the module docstring).
SUBSTITUTES = (CONVEX_HULL, SPHERES, NONE)
#: The most spheres :func:`SphereCover` puts on one shape (by default).
MAX_SPHERES = 8
#: Sides of the polygon circumscribing a cylinder's rims in :func:`SphereCover`'s input.
_RIM_SIDES = 24
#: Mesh formats whose vertices Drake reads itself (``Convex(path)``).
_DRAKE_MESHES = (".obj", ".gltf", ".vtk")
#: Mesh formats read here.
_OWN_MESHES = (".stl", ".dae")


# ---- Collada -----------------------------------------------------------------------------------
def _Local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _Children(element, name):
    return [child for child in element if _Local(child.tag) == name]


def _Child(element, name):
    children = _Children(element, name)
    return children[0] if children else None


def _Floats(text, where):
    try:
        return np.array((text or "").split(), dtype=np.float64)
    except ValueError:
        raise ValueError(f"{where}: expected numbers; got {(text or '')[:60]!r}") from None


def _NodeTransform(node, where) -> np.ndarray:
    """The 4 × 4 transform of a <node>: its transform elements composed in the order written
    (COLLADA 1.4/1.5: local = T₁ · T₂ · … · Tₙ)."""
    T = np.eye(4)
    for child in node:
        tag = _Local(child.tag)
        if tag == "matrix":
            values = _Floats(child.text, where)
            if values.size != 16:
                raise ValueError(f"{where}: a <matrix> holds 16 numbers; got {values.size}")
            M = values.reshape(4, 4)  # row-major, as written
        elif tag == "translate":
            values = _Floats(child.text, where)
            M = np.eye(4)
            M[:3, 3] = values[:3]
        elif tag == "rotate":
            values = _Floats(child.text, where)
            axis, angle = values[:3], np.radians(values[3])
            M = np.eye(4)
            norm = np.linalg.norm(axis)
            if norm > 0:
                M[:3, :3] = RotationMatrix(AngleAxis(angle, axis / norm)).matrix()
        elif tag == "scale":
            values = _Floats(child.text, where)
            M = np.diag([values[0], values[1], values[2], 1.0])
        elif tag in ("lookat", "skew"):
            raise ValueError(f"{where}: a node's <{tag}> transform is not supported")
        else:
            continue
        T = T @ M
    return T


def _MeshVertices(mesh, where) -> np.ndarray:
    """The positions a <mesh>'s primitives use (all of them if none uses any)."""
    sources = {}
    for source in _Children(mesh, "source"):
        array = _Child(source, "float_array")
        if array is None:
            continue
        values = _Floats(array.text, where)
        stride = 3
        common = _Child(source, "technique_common")
        accessor = _Child(common, "accessor") if common is not None else None
        if accessor is not None:
            stride = int(accessor.get("stride", "1"))
        sources[source.get("id")] = (values, stride)
    vertices = _Child(mesh, "vertices")
    if vertices is None:
        raise ValueError(f"{where}: a <mesh> without <vertices>")
    position = None
    for item in _Children(vertices, "input"):
        if item.get("semantic") == "POSITION":
            position = item.get("source", "").lstrip("#")
    if position not in sources:
        raise ValueError(f"{where}: the <vertices> POSITION source {position!r} is not a "
                         "<source> of the mesh")
    values, stride = sources[position]
    if stride < 3 or values.size % stride:
        raise ValueError(f"{where}: the positions source {position!r} has stride {stride} and "
                         f"{values.size} numbers")
    points = values.reshape(-1, stride)[:, :3]
    used = []
    for primitive in mesh:
        inputs = _Children(primitive, "input")
        if not inputs:
            continue
        offsets = [int(item.get("offset", "0")) for item in inputs]
        vertex = [int(item.get("offset", "0")) for item in inputs
                  if item.get("semantic") == "VERTEX"]
        if not vertex:
            continue
        step = max(offsets) + 1
        for p in _Children(primitive, "p") + [x for ph in _Children(primitive, "ph")
                                               for x in _Children(ph, "p")]:
            indices = np.array((p.text or "").split(), dtype=np.int64)
            used.append(indices[vertex[0]::step])
    if used:
        index = np.unique(np.concatenate(used))
        if index.size and (index.min() < 0 or index.max() >= points.shape[0]):
            raise ValueError(f"{where}: a primitive indexes vertex {int(index.max())}; the mesh "
                             f"has {points.shape[0]}")
        points = points[index]
    return points


def ReadColladaVertices(path: str | os.PathLike[str]) -> np.ndarray:
    """The vertices (N × 3, metres) of a Collada (.dae) file's geometry as its scene places it:
    each ``<instance_geometry>`` of the scene's nodes through the nodes' transforms
    (``<matrix>``, ``<translate>``, ``<rotate>``, ``<scale>``, nested nodes and
    ``<instance_node>``), times the asset's ``<unit meter>``; only the vertices the mesh's
    primitives use (a file may hold a shared pool of which each part uses some). Without a
    scene, every geometry unmoved. ``<up_axis>`` is not applied, as ROS's tools (rviz, Gazebo)
    do not apply it to URDF meshes.

    Raises:
        ValueError: naming the file: not XML, no geometry, inconsistent indices.
    """
    path = Path(path)
    where = str(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as err:
        raise ValueError(f"{where}: not a readable Collada file: {err}") from None
    unit = 1.0
    asset = _Child(root, "asset")
    if asset is not None and _Child(asset, "unit") is not None:
        unit = float(_Child(asset, "unit").get("meter", "1"))
    geometries = {}
    for library in _Children(root, "library_geometries"):
        for geometry in _Children(library, "geometry"):
            mesh = _Child(geometry, "mesh")
            if mesh is not None:
                geometries[geometry.get("id")] = _MeshVertices(mesh, where)
    if not geometries:
        raise ValueError(f"{where}: no <geometry> with a <mesh>")
    library_nodes = {node.get("id"): node for library in _Children(root, "library_nodes")
                     for node in _Children(library, "node")}
    scenes = {s.get("id"): s for library in _Children(root, "library_visual_scenes")
              for s in _Children(library, "visual_scene")}
    scene = None
    instance = _Child(_Child(root, "scene"), "instance_visual_scene") \
        if _Child(root, "scene") is not None else None
    if instance is not None:
        scene = scenes.get(instance.get("url", "").lstrip("#"))
    if scene is None and scenes:
        scene = next(iter(scenes.values()))
    parts = []

    def Visit(node, T_parent, depth):
        if depth > 64:
            raise ValueError(f"{where}: nodes nested more than 64 deep (a cycle?)")
        T = T_parent @ _NodeTransform(node, where)
        for item in _Children(node, "instance_geometry"):
            points = geometries.get(item.get("url", "").lstrip("#"))
            if points is None:
                raise ValueError(f"{where}: <instance_geometry> of unknown geometry "
                                 f"{item.get('url')!r}")
            parts.append(points @ T[:3, :3].T + T[:3, 3])
        for item in _Children(node, "instance_node"):
            target = library_nodes.get(item.get("url", "").lstrip("#"))
            if target is not None:
                Visit(target, T, depth + 1)
        for child in _Children(node, "node"):
            Visit(child, T, depth + 1)

    if scene is not None:
        for node in _Children(scene, "node"):
            Visit(node, np.eye(4), 0)
    if not parts:
        parts = list(geometries.values())
    points = np.vstack(parts) * unit
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{where}: vertices that are not finite numbers")
    return points


def ReadMeshVertices(path: str | os.PathLike[str]) -> np.ndarray:
    """The vertices (N × 3, in the file's units) of an STL (:func:`ReadStl`) or Collada
    (:func:`ReadColladaVertices`) file; for the formats Drake reads (.obj, .gltf, .vtk), the
    vertices of Drake's convex hull of it."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".stl":
        return ReadStl(path)[0]
    if suffix == ".dae":
        return ReadColladaVertices(path)
    if suffix in _DRAKE_MESHES:
        hull = drake_geometry.Convex(path).GetConvexHull()
        return np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    raise ValueError(f"{path}: unknown mesh format {suffix!r}; expected one of "
                     f"{list(_OWN_MESHES + _DRAKE_MESHES)}")


# ---- sphere covers ----------------------------------------------------------------------------
def _Slab(V: np.ndarray, u: np.ndarray, a: float, b: float) -> np.ndarray:
    """Points whose convex hull is conv(V) ∩ {a ≤ u·x ≤ b}: the points of V in the slab and
    where the segments between points of V cross its two planes (all pairs: a superset of the
    hull's edges, so every vertex of the cut is among them, and every point is in the cut)."""
    t = V @ u
    out = [V[(t >= a) & (t <= b)]]
    i, j = np.triu_indices(len(V), 1)
    for plane in (a, b):
        cross = (np.minimum(t[i], t[j]) < plane) & (np.maximum(t[i], t[j]) > plane)
        if np.any(cross):
            ii, jj = i[cross], j[cross]
            w = ((plane - t[ii]) / (t[jj] - t[ii]))[:, None]
            out.append(V[ii] + w * (V[jj] - V[ii]))
    return np.vstack(out)


def _HullVertices(P: np.ndarray) -> np.ndarray:
    """The vertices of conv(P) (P itself where Drake cannot make a hull of it: a flat set)."""
    if len(P) < 5:
        return P
    try:
        hull = drake_geometry.Convex(P.T.copy(), "cell").GetConvexHull()
    except RuntimeError:
        return P
    return np.array([hull.vertex(i) for i in range(hull.num_vertices())])


def SphereCover(points: np.ndarray, max_spheres: int = MAX_SPHERES) -> list[tuple]:
    """Spheres whose union holds the convex hull of ``points`` (N × 3): [(centre (3,),
    radius), ...], at most ``max_spheres``.

    The hull is cut into a grid of cells across its two longest principal axes (extents
    L₁ ≥ L₂ ≥ L₃): m₁ × m₂ cells of about L₃ square (so a long link gets a row of spheres, a
    flat plate a grid), fewer where ``max_spheres`` caps them. Each cell of the hull is the
    convex hull of known points (:func:`_Slab`, applied once per axis); its sphere is centred
    on the middle of their bounding box and reaches the farthest of them, so it holds the cell
    (a ball is convex). The cover is conservative: distances to it are never larger than to
    the hull, and smaller by up to about the cell's half-diagonal less the hull's half
    thickness there."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 4:
        raise ValueError(f"SphereCover needs N >= 4 points (N x 3); got shape {points.shape}")
    if not isinstance(max_spheres, int) or isinstance(max_spheres, bool) or max_spheres < 1:
        raise ValueError(f"max_spheres must be an integer >= 1; got {max_spheres!r}")
    V = _HullVertices(points)
    centre = V.mean(axis=0)
    _, _, axes = np.linalg.svd(V - centre)
    t = (V - centre) @ axes.T
    lo, hi = t.min(axis=0), t.max(axis=0)
    extent = hi - lo
    cell = max(extent[2], 1e-3 * extent[0])
    m1 = max(1, int(np.ceil(extent[0] / cell - 1e-9)))
    m2 = max(1, int(np.ceil(extent[1] / cell - 1e-9)))
    while m1 * m2 > max_spheres:  # coarsen the finer direction first
        if m2 > 1 and extent[1] / m2 <= extent[0] / m1:
            m2 -= 1
        else:
            m1 -= 1
    cuts1 = centre @ axes[0] + np.linspace(lo[0], hi[0], m1 + 1)
    cuts2 = centre @ axes[1] + np.linspace(lo[1], hi[1], m2 + 1)
    spheres = []
    for j in range(m1):
        row = _HullVertices(_Slab(V, axes[0], cuts1[j], cuts1[j + 1]))
        for k in range(m2):
            P = _Slab(row, axes[1], cuts2[k], cuts2[k + 1])
            if len(P) == 0:
                continue
            c = 0.5 * (P.min(axis=0) + P.max(axis=0))
            spheres.append((c, float(np.linalg.norm(P - c, axis=1).max())))
    return spheres


def _CylinderPoints(radius, length):
    """Corners of a prism that holds the cylinder (radius, length; axis z): polygons
    circumscribing its two rims."""
    k = np.arange(_RIM_SIDES)
    outer = radius / np.cos(np.pi / _RIM_SIDES)
    ring = np.column_stack([outer * np.cos(2 * np.pi * k / _RIM_SIDES),
                            outer * np.sin(2 * np.pi * k / _RIM_SIDES)])
    return np.vstack([np.column_stack([ring, np.full(_RIM_SIDES, z)])
                      for z in (-length / 2, length / 2)])


def _CapsuleCover(radius, length, max_spheres):
    """Spheres along the capsule's segment (axis z) that hold it: m centres w apart, each of
    radius r + w/2 (every point of the segment is within w/2 of a centre)."""
    m = int(min(max_spheres, max(1, np.ceil(length / radius))))
    w = length / m
    return [(np.array([0.0, 0.0, -length / 2 + (j + 0.5) * w]), radius + 0.5 * w)
            for j in range(m)]


# ---- the shapes ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinkShape:
    """One shape standing for (part of) a link: the Drake ``shape`` at X_LG in the link's
    frame L, its geometry ``name`` and where it comes from (``source``, for printing)."""

    link: str
    name: str
    shape: drake_geometry.Shape
    X_LG: RigidTransform
    source: str

    def Describe(self) -> str:
        return f"{_ShapeText(self.shape)}: {self.source}"


def _ShapeText(shape) -> str:
    if isinstance(shape, drake_geometry.Box):
        return f"box {shape.width():.4g} x {shape.depth():.4g} x {shape.height():.4g} m"
    if isinstance(shape, drake_geometry.Sphere):
        return f"sphere r {shape.radius():.4g} m"
    if isinstance(shape, drake_geometry.Cylinder):
        return f"cylinder r {shape.radius():.4g} m, length {shape.length():.4g} m"
    if isinstance(shape, drake_geometry.Capsule):
        return f"capsule r {shape.radius():.4g} m, length {shape.length():.4g} m"
    if isinstance(shape, drake_geometry.Convex):
        return "convex"
    return type(shape).__name__


def _Transform(xyz, rpy) -> RigidTransform:
    return RigidTransform(RollPitchYaw(*rpy), np.array(xyz, dtype=float))


class RobotCollisionGeometry:
    """Per link, the shapes that stand for a robot (see the module docstring).

    Args:
        robot: an mm_drake ``Robot`` (its description: ``robot.Description()``).
        substitute: what a collision mesh becomes: ``"convex_hull"`` (default), ``"spheres"``
            (every shape but a sphere becomes spheres covering it, :func:`SphereCover`) or
            ``"none"``.
        overrides: link name → a shape or a sequence of shapes (``Box``, ``Cylinder``,
            ``Capsule``, ``Sphere``, ``MeshObstacle`` of :mod:`mm_drake.scene.scene`, posed in
            the link's frame), None / ``()``: the link has no shape, or a substitute's name:
            that link's description with that substitute (e.g. ``{"base_link":
            "convex_hull"}`` with ``substitute="spheres"``).
        visual_fallback: a link with no ``<collision>`` at all takes its visual geometry.
        max_spheres: the most spheres covering one shape (``"spheres"``).

    Raises:
        ValueError: a robot that is not a Robot, an unknown substitute, an override for a link
            the robot does not have (the message lists its links) or that is not a shape, a
            mesh file that cannot be read.
    """

    def __init__(self, robot: Robot, substitute: str = CONVEX_HULL,
                 overrides: Mapping[str, object] | None = None, *,
                 visual_fallback: bool = False, max_spheres: int = MAX_SPHERES) -> None:
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
        if substitute not in SUBSTITUTES:
            raise ValueError(f"substitute must be one of {list(SUBSTITUTES)}; got "
                             f"{substitute!r}")
        if not isinstance(max_spheres, int) or isinstance(max_spheres, bool) or max_spheres < 1:
            raise ValueError(f"max_spheres must be an integer >= 1; got {max_spheres!r}")
        self.robot = robot
        self.substitute = substitute
        self.max_spheres = max_spheres
        self.visual_fallback = bool(visual_fallback)
        description = robot.Description()
        self.link_names = tuple(name for name in description.links if name != "world")
        overrides = dict(overrides or {})
        for link, value in overrides.items():
            if link not in self.link_names:
                raise ValueError(f"overrides: robot {robot.name!r} has no link {link!r}; its "
                                 f"links: {list(self.link_names)}")
            if isinstance(value, str):
                if value not in SUBSTITUTES:
                    raise ValueError(f"overrides[{link!r}]: a substitute must be one of "
                                     f"{list(SUBSTITUTES)}; got {value!r}")
                continue
            for shape in self._OverrideShapes(link, value):
                if not isinstance(shape, tuple(OBSTACLE_KINDS.values())):
                    raise ValueError(f"overrides[{link!r}]: expected a Box, Cylinder, Capsule, "
                                     f"Sphere or MeshObstacle (posed in the link's frame), a "
                                     f"sequence of them, or None; got {shape!r}")
        self.overrides = overrides
        shapes, dropped = [], []
        for link in self.link_names:
            substitute = self.substitute
            if isinstance(overrides.get(link), str):
                substitute = overrides[link]
            elif link in overrides:
                for shape in self._OverrideShapes(link, overrides[link]):
                    shapes.append(LinkShape(link, f"{link}::{shape.name}", shape.Shape(),
                                            shape.pose(), f"override {shape.name!r}"))
                continue
            elements = description.links[link].collisions
            role = "collision"
            if not elements and self.visual_fallback:
                elements = description.links[link].visuals
                role = "visual"
            for k, element in enumerate(elements):
                made = self._FromElement(link, k, element, role, substitute)
                if not made:
                    dropped.append((link, f"{role} {element.kind} {_FileName(element)}"))
                shapes += made
        self.shapes = tuple(shapes)
        self.dropped = tuple(dropped)

    @staticmethod
    def _OverrideShapes(link, value):
        if value is None:
            return ()
        if isinstance(value, tuple(OBSTACLE_KINDS.values())):
            return (value,)
        if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
            return tuple(value)
        return (value,)

    def _FromElement(self, link, k, element: GeometrySummary, role,
                     substitute) -> list[LinkShape]:
        """The shapes standing for one ``<collision>`` (or ``<visual>``) element (empty: it
        is dropped)."""
        name = f"{link}::{role}_{k}"
        X_LG = _Transform(element.xyz, element.rpy)
        kind = element.kind
        what = f"URDF {role} {kind}"
        spheres = substitute == SPHERES
        if kind == "sphere":
            return [LinkShape(link, name, drake_geometry.Sphere(element.radius), X_LG, what)]
        if kind == "box":
            if spheres:
                h = np.array(element.size) / 2
                corners = np.array([[x, y, z] for x in (-h[0], h[0]) for y in (-h[1], h[1])
                                    for z in (-h[2], h[2])])
                return self._Cover(link, name, X_LG, SphereCover(corners, self.max_spheres),
                                   what)
            return [LinkShape(link, name, drake_geometry.Box(*element.size), X_LG, what)]
        if kind == "cylinder":
            if spheres:
                cover = SphereCover(_CylinderPoints(element.radius, element.length),
                                    self.max_spheres)
                return self._Cover(link, name, X_LG, cover, what)
            return [LinkShape(link, name, drake_geometry.Cylinder(element.radius,
                                                                  element.length), X_LG, what)]
        if kind == "capsule":
            if spheres:
                cover = _CapsuleCover(element.radius, element.length, self.max_spheres)
                return self._Cover(link, name, X_LG, cover, what)
            return [LinkShape(link, name, drake_geometry.Capsule(element.radius,
                                                                 element.length), X_LG, what)]
        if kind != "mesh" or substitute == NONE:
            return []
        path = Path(element.resolved_path)
        scale = np.array(element.scale or (1.0, 1.0, 1.0), dtype=float)
        suffix = path.suffix.lower()
        if suffix not in _OWN_MESHES + _DRAKE_MESHES:
            raise ValueError(f"link {link!r}: {role} mesh {path} has the format {suffix!r}; "
                             f"expected one of {list(_OWN_MESHES + _DRAKE_MESHES)}")
        if suffix in _DRAKE_MESHES and not spheres:
            shape = drake_geometry.Convex(path, scale)
            return [LinkShape(link, name, shape, X_LG,
                              f"convex hull of {path.name} ({what}, read by Drake)")]
        points = ReadMeshVertices(path) * scale
        why = "" if suffix in _DRAKE_MESHES else f"; Drake cannot use {suffix} for collision"
        if spheres:
            return self._Cover(link, name, X_LG, SphereCover(points, self.max_spheres),
                               f"{path.name} ({what}{why})")
        shape = drake_geometry.Convex(np.ascontiguousarray(points.T), f"{link} {path.name}")
        count = shape.GetConvexHull().num_vertices()
        return [LinkShape(link, name, shape, X_LG,
                          f"convex hull ({count} vertices) of {path.name} ({what}{why})")]

    @staticmethod
    def _Cover(link, name, X_LG, cover, what):
        return [LinkShape(link, f"{name}_s{j}", drake_geometry.Sphere(radius),
                          X_LG.multiply(RigidTransform(centre)),
                          f"sphere {j + 1} of {len(cover)} covering the hull of {what}")
                for j, (centre, radius) in enumerate(cover)]

    # ---- what it holds -----------------------------------------------------------------------
    def ShapesOf(self, link: str) -> tuple[LinkShape, ...]:
        """The shapes of ``link`` (empty for a link without any)."""
        if link not in self.link_names:
            raise ValueError(f"robot {self.robot.name!r} has no link {link!r}; its links: "
                             f"{list(self.link_names)}")
        return tuple(s for s in self.shapes if s.link == link)

    @property
    def links(self) -> tuple[str, ...]:
        """The links that have at least one shape, in the description's order."""
        have = {s.link for s in self.shapes}
        return tuple(link for link in self.link_names if link in have)

    def Summary(self) -> str:
        """One line per shape (link, shape, where it comes from), then what was dropped."""
        lines = [f"collision geometry of {self.robot.name} (substitute {self.substitute!r}"
                 f"{', visual fallback' if self.visual_fallback else ''}): "
                 f"{len(self.shapes)} shapes on {len(self.links)} links"]
        width = max((len(s.link) for s in self.shapes), default=0)
        for s in self.shapes:
            lines.append(f"  {s.link:<{width}}  {s.Describe()}")
        for link, value in self.overrides.items():
            if not isinstance(value, str) and not self._OverrideShapes(link, value):
                lines.append(f"  {link:<{width}}  excluded (override)")
        for link, what in self.dropped:
            lines.append(f"  {link:<{width}}  dropped: {what}")
        return "\n".join(lines)

    def __str__(self):
        return self.Summary()

    def __repr__(self):
        return (f"RobotCollisionGeometry({self.robot.name!r}, {len(self.shapes)} shapes on "
                f"{len(self.links)} links)")

    # ---- Drake --------------------------------------------------------------------------------
    def AddToPlant(self, plant: MultibodyPlant, instance: ModelInstanceIndex | None = None, *,
                   properties: ProximityProperties | None = None,
                   links: Sequence[str] | None = None) -> dict[GeometryId, str]:
        """Registers the shapes as collision geometry of the robot's bodies in ``plant`` (not
        finalized, registered with a SceneGraph; ``instance`` the robot's model instance, None:
        the bodies found by name), each with a copy of ``properties`` (None: empty proximity
        properties). ``links`` limits it to those links. Returns GeometryId → link name."""
        if plant.is_finalized():
            raise ValueError("RobotCollisionGeometry.AddToPlant needs a plant that is not "
                             "finalized")
        if not plant.geometry_source_is_registered():
            raise ValueError("RobotCollisionGeometry.AddToPlant: the plant is not registered "
                             "with a SceneGraph")
        wanted = None
        if links is not None:
            wanted = set(links)
            unknown = sorted(wanted - set(self.link_names))
            if unknown:
                raise ValueError(f"links {unknown} are not links of {self.robot.name!r}; its "
                                 f"links: {list(self.link_names)}")
        ids = {}
        for s in self.shapes:
            if wanted is not None and s.link not in wanted:
                continue
            body = plant.GetBodyByName(s.link, instance) if instance is not None \
                else plant.GetBodyByName(s.link)
            props = drake_geometry.ProximityProperties(properties) if properties is not None \
                else drake_geometry.ProximityProperties()
            ids[plant.RegisterCollisionGeometry(body, s.X_LG, s.shape, f"mm::{s.name}",
                                                props)] = s.link
        return ids


def _FileName(element) -> str:
    return Path(element.filename).name if element.filename else ""
