"""The world a mobile manipulator keeps its distance from: obstacles and scenes (``scene.py``),
the robot's collision geometry with substitutes for the meshes Drake cannot use
(``collision.py``), and signed distances between the robot and the scene with their Jacobians
(``distance.py``)."""

from mm_drake.scene.collision import (
    LinkShape,
    ReadColladaVertices,
    RobotCollisionGeometry,
    SphereCover,
)
from mm_drake.scene.distance import DistanceQuery, DistanceResult
from mm_drake.scene.scene import (
    Box,
    Capsule,
    Cylinder,
    LoadScene,
    MeshObstacle,
    Scene,
    SceneGeometry,
    Sphere,
)

__all__ = ["Box", "Capsule", "Cylinder", "DistanceQuery", "DistanceResult", "LinkShape",
           "LoadScene", "MeshObstacle", "ReadColladaVertices", "RobotCollisionGeometry", "Scene",
           "SceneGeometry", "Sphere", "SphereCover"]
