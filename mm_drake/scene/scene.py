"""Obstacles and the scene they make: plain data, saved to and loaded from TOML or YAML files,
and registered as Drake geometry anchored to a plant's world body.

Every obstacle is a frozen dataclass of plain numbers (it pickles, compares by value and is
validated when made): its ``name`` (unique in a scene), its shape's sizes [m] and its pose
X_WO in the world W (``xyz`` [m], ``rpy`` [rad], roll-pitch-yaw as Drake's ``RollPitchYaw``):

- :class:`Box` (``size`` = (lx, ly, lz), the full side lengths, centred on O);
- :class:`Cylinder` (``radius``, ``length``; its axis along O's z, centred on O, as Drake's);
- :class:`Capsule` (``radius``, ``length`` of the axis segment between the two half-sphere
  centres, along O's z, as Drake's);
- :class:`Sphere` (``radius``; no orientation);
- :class:`MeshObstacle` (``path`` to a mesh Drake can query: ``.obj``, ``.gltf`` or ``.vtk``,
  or an ``.stl``, converted to ``.obj`` when registered; ``scale``). Drake's signed-distance
  and contact queries use the *convex hull* of a mesh's vertices (it is registered as a Drake
  ``Convex``): a concave object (an L-shaped desk, a shelf with its compartments) must be
  given as several convex parts, one obstacle each.

A :class:`Scene` is a name and a tuple of obstacles. ``Scene.Save(path)`` and
:func:`LoadScene` write and read it through :mod:`mm_drake.files` (TOML or YAML by the file's
ending); errors name the file and the field::

    name = "table"
    [[obstacles]]
    kind = "box"
    name = "table_top"
    size = [0.8, 1.2, 0.04]
    xyz = [1.0, 0.0, 0.72]
    rpy = [0.0, 0.0, 0.0]

A mesh's ``path`` is kept absolute in the object; a file stores it relative to the file's
folder where it lies below it, and a relative path read from a file is taken from the file's
folder, so a loaded scene equals the saved one.

:meth:`Scene.AddToPlant` registers each obstacle on a plant's world body (anchored geometry: a
SceneGraph never queries anchored geometry against anchored geometry, so obstacles never pair
with each other): collision geometry with the proximity properties given (empty by default,
enough for distance queries; the contact twin gives friction and stiffness) and visual geometry
(the illustration role, which Meshcat draws).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Union

import numpy as np
from pydrake import geometry as drake_geometry
from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.files import DataFile, IsNumber, UnknownField, WriteDataFile, WrongField
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    from pydrake.geometry import ProximityProperties
    from pydrake.multibody.plant import MultibodyPlant

__all__ = [
    "Box",
    "Capsule",
    "Cylinder",
    "DEFAULT_OBSTACLE_RGBA",
    "LoadScene",
    "MESH_EXTENSIONS",
    "MeshObstacle",
    "OBSTACLE_KINDS",
    "Obstacle",
    "Scene",
    "SceneFromDataFile",
    "SceneGeometry",
]

#: Mesh files an obstacle can be: what Drake's ``Convex`` reads, and STL (converted to OBJ).
MESH_EXTENSIONS = (".obj", ".gltf", ".vtk", ".stl")
#: The colour obstacles are drawn in (RGBA).
DEFAULT_OBSTACLE_RGBA = (0.55, 0.45, 0.35, 1.0)


def _Name(owner, value):
    if not isinstance(value, str) or not value.strip() or value != value.strip() or \
            "\n" in value:
        raise ValueError(f"{owner}: name must be a non-empty string without surrounding spaces "
                         f"or line breaks; got {value!r}")
    return value


def _Vector3(owner, name, value, unit):
    vector = FiniteVector(name, value, 3, owner=owner)
    return tuple(float(v) for v in vector)


def _Length(owner, name, value):
    return Positive(name, value, "m", owner=owner)


@dataclass(frozen=True)
class _Posed:
    """The pose fields shared by the obstacles (``xyz`` [m], ``rpy`` [rad])."""

    kind: ClassVar[str] = ""

    def pose(self) -> RigidTransform:
        """X_WO: the obstacle's frame O in the world (for a robot link's shape given as an
        override, :class:`~mm_drake.scene.collision.RobotCollisionGeometry`: X_LO in the
        link's frame L)."""
        rpy = getattr(self, "rpy", (0.0, 0.0, 0.0))
        return RigidTransform(RollPitchYaw(*rpy), np.array(self.xyz))

    def _CheckPose(self):
        owner = f"{type(self).__name__} {self.name!r}"
        object.__setattr__(self, "xyz", _Vector3(owner, "xyz", self.xyz, "m"))
        if hasattr(self, "rpy"):
            object.__setattr__(self, "rpy", _Vector3(owner, "rpy", self.rpy, "rad"))
        return owner

    def AsDict(self) -> dict:
        """The obstacle as a file's table: ``kind`` and the fields."""
        return {"kind": self.kind, **{f.name: getattr(self, f.name) for f in fields(self)}}


@dataclass(frozen=True)
class Box(_Posed):
    """A box of full side lengths ``size`` = (lx, ly, lz) [m] along O's axes, centred on O."""

    name: str
    size: tuple[float, float, float]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "box"

    def __post_init__(self):
        owner = f"Box {_Name('Box', self.name)!r}"
        size = FiniteVector("size", self.size, 3, ["lx", "ly", "lz"], owner=owner)
        if np.any(size <= 0.0):
            raise ValueError(f"{owner}: size must be three side lengths > 0 m; got "
                             f"{size.tolist()}")
        object.__setattr__(self, "size", tuple(float(v) for v in size))
        self._CheckPose()

    def Shape(self) -> drake_geometry.Shape:
        return drake_geometry.Box(*self.size)


@dataclass(frozen=True)
class Cylinder(_Posed):
    """A cylinder of ``radius`` and ``length`` [m], its axis along O's z, centred on O."""

    name: str
    radius: float
    length: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self):
        owner = f"Cylinder {_Name('Cylinder', self.name)!r}"
        object.__setattr__(self, "radius", _Length(owner, "radius", self.radius))
        object.__setattr__(self, "length", _Length(owner, "length", self.length))
        self._CheckPose()

    def Shape(self) -> drake_geometry.Shape:
        return drake_geometry.Cylinder(self.radius, self.length)


@dataclass(frozen=True)
class Capsule(_Posed):
    """A capsule: the points within ``radius`` [m] of the segment of ``length`` [m] along O's
    z, centred on O (Drake's ``Capsule``)."""

    name: str
    radius: float
    length: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "capsule"

    def __post_init__(self):
        owner = f"Capsule {_Name('Capsule', self.name)!r}"
        object.__setattr__(self, "radius", _Length(owner, "radius", self.radius))
        object.__setattr__(self, "length", _Length(owner, "length", self.length))
        self._CheckPose()

    def Shape(self) -> drake_geometry.Shape:
        return drake_geometry.Capsule(self.radius, self.length)


@dataclass(frozen=True)
class Sphere(_Posed):
    """A sphere of ``radius`` [m] centred on ``xyz``."""

    name: str
    radius: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "sphere"

    def __post_init__(self):
        owner = f"Sphere {_Name('Sphere', self.name)!r}"
        object.__setattr__(self, "radius", _Length(owner, "radius", self.radius))
        self._CheckPose()

    def Shape(self) -> drake_geometry.Shape:
        return drake_geometry.Sphere(self.radius)


@dataclass(frozen=True)
class MeshObstacle(_Posed):
    """The convex hull of a mesh file's vertices (see the module docstring), each vertex times
    ``scale``, posed at X_WO. ``path`` is made absolute; the file must exist."""

    name: str
    path: str
    scale: float = 1.0
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "mesh"

    def __post_init__(self):
        owner = f"MeshObstacle {_Name('MeshObstacle', self.name)!r}"
        if not isinstance(self.path, (str, os.PathLike)) or not os.fspath(self.path):
            raise ValueError(f"{owner}: path must be a mesh file's path; got {self.path!r}")
        path = Path(self.path).expanduser().resolve()
        if path.suffix.lower() not in MESH_EXTENSIONS:
            raise ValueError(f"{owner}: path must be a mesh Drake can query "
                             f"({', '.join(MESH_EXTENSIONS)}); got {str(path)!r}")
        if not path.is_file():
            raise ValueError(f"{owner}: the mesh file {str(path)!r} does not exist")
        object.__setattr__(self, "path", str(path))
        object.__setattr__(self, "scale", Positive("scale", self.scale, owner=owner))
        self._CheckPose()

    def Shape(self) -> drake_geometry.Shape:
        path = Path(self.path)
        if path.suffix.lower() == ".stl":
            from mm_drake.robots.meshes import StlToObj

            path = StlToObj(path)
        return drake_geometry.Convex(path, self.scale)


#: Any obstacle.
Obstacle = Union[Box, Cylinder, Capsule, Sphere, MeshObstacle]
#: The obstacle classes by their ``kind`` in a file.
OBSTACLE_KINDS = {cls.kind: cls for cls in (Box, Cylinder, Capsule, Sphere, MeshObstacle)}


@dataclass(frozen=True)
class SceneGeometry:
    """What :meth:`Scene.AddToPlant` registered: obstacle name → its collision GeometryId and
    its visual GeometryId (empty mappings for what was not registered)."""

    collision: dict = field(default_factory=dict)
    visual: dict = field(default_factory=dict)

    def ObstacleOf(self) -> dict:
        """Collision GeometryId → obstacle name."""
        return {geometry_id: name for name, geometry_id in self.collision.items()}


@dataclass(frozen=True)
class Scene:
    """Obstacles fixed in the world (see the module docstring). ``obstacles`` is kept as a
    tuple; names must be unique."""

    obstacles: tuple = ()
    name: str = "scene"

    def __post_init__(self):
        _Name("Scene", self.name)
        if isinstance(self.obstacles, (str, bytes)) or not hasattr(self.obstacles, "__iter__"):
            raise ValueError(f"Scene {self.name!r}: obstacles must be a sequence of obstacles "
                             f"(Box, Cylinder, Capsule, Sphere, MeshObstacle); got "
                             f"{self.obstacles!r}")
        obstacles = tuple(self.obstacles)
        seen = set()
        for obstacle in obstacles:
            if not isinstance(obstacle, tuple(OBSTACLE_KINDS.values())):
                raise ValueError(f"Scene {self.name!r}: obstacles must be Box, Cylinder, "
                                 f"Capsule, Sphere or MeshObstacle objects; got {obstacle!r}")
            if obstacle.name in seen:
                raise ValueError(f"Scene {self.name!r}: two obstacles are named "
                                 f"{obstacle.name!r}; names must be unique")
            seen.add(obstacle.name)
        object.__setattr__(self, "obstacles", obstacles)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.obstacles)

    def __getitem__(self, name: str) -> Obstacle:
        for obstacle in self.obstacles:
            if obstacle.name == name:
                return obstacle
        raise KeyError(f"scene {self.name!r} has no obstacle {name!r}; its obstacles: "
                       f"{list(self.names)}")

    def __len__(self):
        return len(self.obstacles)

    # ---- files ---------------------------------------------------------------------------
    def AsDict(self, folder: str | os.PathLike[str] | None = None) -> dict:
        """The scene as a file's data; mesh paths relative to ``folder`` where they lie below
        it."""
        tables = []
        for obstacle in self.obstacles:
            table = obstacle.AsDict()
            if isinstance(obstacle, MeshObstacle) and folder is not None:
                path = Path(obstacle.path)
                try:
                    table["path"] = path.relative_to(Path(folder).resolve()).as_posix()
                except ValueError:
                    pass
            tables.append(table)
        return {"name": self.name, "obstacles": tables}

    def Save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the scene as TOML or YAML (by ``path``'s ending); returns the path."""
        file = Path(path).expanduser()
        return WriteDataFile(file, self.AsDict(file.resolve().parent), "scene file",
                             header=f"mm_drake scene {self.name!r}: {len(self)} obstacles, "
                                    "SI units (m, rad)")

    # ---- Drake ---------------------------------------------------------------------------
    def AddToPlant(self, plant: MultibodyPlant, *, collision: bool = True, visual: bool = True,
                   contact: ProximityProperties | None = None,
                   rgba: tuple = DEFAULT_OBSTACLE_RGBA) -> SceneGeometry:
        """Registers every obstacle on ``plant``'s world body (the plant registered with a
        SceneGraph, not finalized): collision geometry with a copy of ``contact`` (its
        proximity properties; None: empty ones, which distance queries need no more than) and
        visual geometry in ``rgba``. Geometry names are ``<scene name>/<obstacle name>``.
        Returns the GeometryIds (:class:`SceneGeometry`)."""
        if plant.is_finalized():
            raise ValueError(f"Scene {self.name!r}: AddToPlant needs a plant that is not "
                             "finalized")
        if not plant.geometry_source_is_registered():
            raise ValueError(f"Scene {self.name!r}: the plant is not registered with a "
                             "SceneGraph (use AddMultibodyPlantSceneGraph or "
                             "RegisterAsSourceForSceneGraph)")
        color = np.array(FiniteVector("rgba", rgba, 4, owner=f"Scene {self.name!r}"))
        world = plant.world_body()
        collision_ids, visual_ids = {}, {}
        for obstacle in self.obstacles:
            shape = obstacle.Shape()
            X_WO = obstacle.pose()
            label = f"{self.name}/{obstacle.name}"
            if collision:
                properties = drake_geometry.ProximityProperties(contact) if contact is not None \
                    else drake_geometry.ProximityProperties()
                collision_ids[obstacle.name] = plant.RegisterCollisionGeometry(
                    world, X_WO, shape, label, properties)
            if visual:
                visual_ids[obstacle.name] = plant.RegisterVisualGeometry(world, X_WO, shape,
                                                                         label, color)
        return SceneGeometry(collision_ids, visual_ids)


def _ObstacleFromTable(table, index, file):
    where = file.where
    prefix = f"obstacles[{index}]."
    if not isinstance(table, dict):
        raise WrongField(where, f"obstacles[{index}]", "a table (one obstacle)", table)
    kind = table.get("kind")
    if kind not in OBSTACLE_KINDS:
        raise WrongField(where, f"{prefix}kind", f"one of {list(OBSTACLE_KINDS)}", kind)
    cls = OBSTACLE_KINDS[kind]
    known = ["kind"] + [f.name for f in fields(cls)]
    values = {}
    for key, value in table.items():
        if key not in known:
            raise UnknownField(where, key, known, prefix)
        if key == "kind":
            continue
        if key in ("name", "path"):
            if not isinstance(value, str):
                raise WrongField(where, f"{prefix}{key}", "a string", value)
        elif key in ("size", "xyz", "rpy"):
            if not isinstance(value, list) or len(value) != 3 or \
                    not all(IsNumber(v) for v in value):
                raise WrongField(where, f"{prefix}{key}", "an array of 3 numbers", value)
            value = [float(v) for v in value]
        elif not IsNumber(value):
            raise WrongField(where, f"{prefix}{key}", "a number", value)
        else:
            value = float(value)
        values[key] = value
    if kind == "mesh" and "path" in values and not Path(values["path"]).expanduser().is_absolute():
        values["path"] = str((file.folder / values["path"]).resolve())
    missing = [f.name for f in fields(cls)
               if f.default is dataclasses.MISSING and f.name not in values]
    if missing:
        raise ValueError(f"{where}: obstacle {prefix[:-1]} ({kind}) lacks the field(s) "
                         f"{[prefix + m for m in missing]}")
    try:
        return cls(**values)
    except ValueError as err:
        raise ValueError(f"{where}: obstacles[{index}]: {err}") from None


def LoadScene(path: str | os.PathLike[str]) -> Scene:
    """The scene of a TOML or YAML scene file (see the module docstring).

    Raises:
        ValueError: naming the file and the field that is wrong (an unknown field, a value of
            the wrong type, a size that is not > 0, a duplicate name, a missing mesh file).
    """
    return SceneFromDataFile(DataFile.Read(path, "scene file"))


def SceneFromDataFile(file: DataFile) -> Scene:
    """The scene of a data file's table (``file.data``: ``name`` and ``obstacles``, as a scene
    file holds them; errors name ``file.where``, mesh paths are taken from ``file.folder``):
    what :func:`LoadScene` reads, also where a scene is one table of another file (a plan
    file's ``[scene]``)."""
    data = file.data
    for key in data:
        if key not in ("name", "obstacles"):
            raise UnknownField(file.where, key, ["name", "obstacles"])
    name = data.get("name", "scene")
    if not isinstance(name, str):
        raise WrongField(file.where, "name", "a string", name)
    tables = data.get("obstacles", [])
    if not isinstance(tables, list):
        raise WrongField(file.where, "obstacles", "an array of tables", tables)
    obstacles = [_ObstacleFromTable(t, i, file) for i, t in enumerate(tables)]
    try:
        return Scene(tuple(obstacles), name)
    except ValueError as err:
        raise ValueError(f"{file.where}: {err}") from None
