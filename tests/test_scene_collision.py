"""The robot's collision geometry (mm_drake.scene.collision): Collada vertices, convex-hull and
sphere substitutes, overrides, registration.

Independent checks: a hand-written Collada file with units, nested node transforms and a shared
vertex pool against the transformed points computed here; TIAGo's .dae hulls against the
bounding boxes of its visual STL meshes (read by ReadStl, another file and reader); every hull
holds its mesh's vertices (face planes); every sphere cover holds random points of its hull;
the URDF primitives kept are the ones Drake's own parser registers.
"""

import numpy as np
import pytest
from pydrake.geometry import Convex
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from mm_drake.robots.meshes import ReadStl
from mm_drake.scene import Box, Sphere
from mm_drake.scene.collision import (
    ReadColladaVertices,
    RobotCollisionGeometry,
    SphereCover,
)

_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id="g"><mesh>
      <source id="g-pos"><float_array id="g-arr" count="18">
        0 0 0  10 0 0  0 10 0  0 0 10  99 99 99  5 5 5</float_array>
        <technique_common><accessor source="#g-arr" count="6" stride="3"/></technique_common>
      </source>
      <source id="g-nrm"><float_array id="g-n" count="3">0 0 1</float_array>
        <technique_common><accessor source="#g-n" count="1" stride="3"/></technique_common>
      </source>
      <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
      <triangles count="2">
        <input semantic="VERTEX" source="#g-v" offset="0"/>
        <input semantic="NORMAL" source="#g-nrm" offset="1"/>
        <p>0 0 1 0 2 0  0 0 2 0 3 0</p>
      </triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s">
    <node id="outer"><translate>1 2 3</translate>
      <node id="inner"><rotate>0 0 1 90</rotate><scale>2 1 1</scale>
        <instance_geometry url="#g"/></node>
    </node>
    <node id="plain"><matrix>1 0 0 100 0 1 0 0 0 0 1 0 0 0 0 1</matrix>
      <instance_geometry url="#g"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def test_collada_vertices_through_units_nodes_and_the_vertices_used(tmp_path):
    path = tmp_path / "part.dae"
    path.write_text(_DAE)
    points = ReadColladaVertices(path)
    used = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]], dtype=float)  # not 4, 5
    # outer · inner: translate(1,2,3) · Rz(90°) · scale(2,1,1); plain: translate(100,0,0).
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    first = (used * [2.0, 1.0, 1.0]) @ Rz.T + [1.0, 2.0, 3.0]
    second = used + [100.0, 0.0, 0.0]
    expected = 0.01 * np.vstack([first, second])
    assert points.shape == (8, 3)
    np.testing.assert_allclose(points, expected, rtol=0, atol=1e-15)


def test_collada_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.dae"
    path.write_text("<COLLADA><library_geometries/></COLLADA>")
    with pytest.raises(ValueError, match="bad.dae: no <geometry>"):
        ReadColladaVertices(path)
    path.write_text("not xml")
    with pytest.raises(ValueError, match="bad.dae: not a readable Collada file"):
        ReadColladaVertices(path)


@pytest.fixture(scope="module")
def hulls(tiago):
    return RobotCollisionGeometry(tiago)


def test_tiago_hulls_match_the_visual_meshes(tiago, hulls):
    description = tiago.Description()
    checked = rotations = 0
    for link_name, link in description.links.items():
        meshes = [c for c in link.collisions if c.kind == "mesh"
                  and c.resolved_path.endswith(".dae")]
        visuals = [v for v in link.visuals if v.kind == "mesh"]
        if not meshes or len(visuals) != 1:
            continue
        visual = ReadStl(visuals[0].resolved_path)[0]
        points = np.vstack([ReadColladaVertices(c.resolved_path) for c in meshes])
        # PAL's collision meshes are simplified copies of the visuals, a few mm apart; a wrong
        # unit (x1000), a Y-up rotation or a missing node transform would be off by far more.
        np.testing.assert_allclose(points.min(axis=0), visual.min(axis=0), atol=6e-3,
                                   err_msg=link_name)
        np.testing.assert_allclose(points.max(axis=0), visual.max(axis=0), atol=6e-3,
                                   err_msg=link_name)
        # Applying the files' <up_axis>Y_UP</up_axis> (y -> z) would not match (where the
        # part's y and z extents differ).
        extent = visual.max(axis=0) - visual.min(axis=0)
        if abs(extent[1] - extent[2]) > 0.05:
            rotated = points[:, [0, 2, 1]] * [1.0, -1.0, 1.0]
            assert np.max(np.abs(np.r_[rotated.min(axis=0) - visual.min(axis=0),
                                       rotated.max(axis=0) - visual.max(axis=0)])) > 0.03
            rotations += 1
        checked += 1
    assert checked == 9  # torso_lift_link, head_1/2_link, arm_1 ... arm_6_link
    assert rotations >= 4


def test_tiago_keeps_drakes_primitives_and_hulls_every_mesh(tiago, hulls):
    # The primitives kept are those Drake's own parser registers from the robot's URDF.
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    instance = tiago.AddToPlant(plant)
    parsed = sum(len(plant.GetCollisionGeometriesForBody(plant.get_body(i)))
                 for i in plant.GetBodyIndices(instance))
    primitives = [s for s in hulls.shapes if not isinstance(s.shape, Convex)]
    assert parsed == len(primitives) == 14
    meshes = sum(1 for link in tiago.Description().links.values() for c in link.collisions
                 if c.kind == "mesh")
    convex = [s for s in hulls.shapes if isinstance(s.shape, Convex)]
    assert len(convex) == meshes == 12
    for link in [f"arm_{i}_link" for i in range(1, 7)]:
        (shape,) = hulls.ShapesOf(link)
        assert isinstance(shape.shape, Convex)
        assert ".dae" in shape.source and "Drake cannot use .dae" in shape.source
    text = str(hulls)
    assert "26 shapes on 23 links" in text and "arm_4_collision.dae" in text
    # substitute "none": what Drake keeps.
    assert len(RobotCollisionGeometry(tiago, "none").shapes) == 14


def test_each_hull_holds_its_mesh(tiago, hulls):
    description = tiago.Description()
    from mm_drake.scene.collision import ReadMeshVertices

    for shape in hulls.shapes:
        if not isinstance(shape.shape, Convex):
            continue
        k = int(shape.name.rsplit("_", 1)[1])
        element = description.links[shape.link].collisions[k]
        points = ReadMeshVertices(element.resolved_path)
        hull = shape.shape.GetConvexHull()
        worst = -np.inf
        for f in range(hull.num_faces()):
            n = hull.face_normal(f)
            v0 = hull.vertex(hull.element(f).vertex(0))
            worst = max(worst, float(np.max((points - v0) @ n)))
        assert worst < 1e-9, (shape.link, worst)


def test_sphere_cover_holds_its_hull():
    rng = np.random.default_rng(11)
    for shape in range(20):
        scale = rng.uniform([0.02, 0.02, 0.01], [0.5, 0.2, 0.1])
        points = rng.normal(size=(40, 3)) * scale
        points = points @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
        cover = SphereCover(points, max_spheres=int(rng.integers(1, 12)))
        # Random points of the hull: convex combinations of its vertices.
        weights = rng.dirichlet(np.full(len(points), 0.3), size=2000)
        samples = np.vstack([weights @ points, points])
        inside = np.zeros(len(samples), dtype=bool)
        for centre, radius in cover:
            inside |= np.linalg.norm(samples - centre, axis=1) <= radius + 1e-12
        assert inside.all(), shape
    with pytest.raises(ValueError, match="max_spheres must be an integer >= 1"):
        SphereCover(points, 0)


def test_spheres_substitute_and_overrides(tiago):
    collision = RobotCollisionGeometry(
        tiago, "spheres", overrides={"base_link": "convex_hull", "head_1_link": None,
                                     "arm_7_link": Sphere("tip", 0.04, (0.0, 0.0, 0.05)),
                                     "head_2_link": (Box("a", (0.1, 0.1, 0.1)),
                                                     Sphere("b", 0.05))},
        max_spheres=4)
    assert all(isinstance(s.shape, DrakeSphere) for s in collision.shapes
               if s.link not in ("base_link", "head_2_link"))
    (base,) = collision.ShapesOf("base_link")
    assert isinstance(base.shape, Convex)
    assert collision.ShapesOf("head_1_link") == ()
    (tip,) = collision.ShapesOf("arm_7_link")
    assert tip.X_LG.translation().tolist() == [0.0, 0.0, 0.05] and "override" in tip.source
    assert [s.name for s in collision.ShapesOf("head_2_link")] == ["head_2_link::a",
                                                                   "head_2_link::b"]
    assert len(collision.ShapesOf("arm_3_link")) <= 4
    assert "head_1_link" in str(collision) and "excluded (override)" in str(collision)


@pytest.mark.parametrize("kwargs, message", [
    ({"substitute": "boxes"}, "substitute must be one of"),
    ({"overrides": {"arm_9_link": None}}, "has no link 'arm_9_link'; its links: "),
    ({"overrides": {"arm_1_link": "boxes"}}, "a substitute must be one of"),
    ({"overrides": {"arm_1_link": 3}}, "expected a Box, Cylinder"),
    ({"max_spheres": 0}, "max_spheres must be an integer >= 1"),
])
def test_bad_collision_arguments(tiago, kwargs, message):
    with pytest.raises(ValueError, match=message):
        RobotCollisionGeometry(tiago, **kwargs)
    with pytest.raises(ValueError, match="must be an mm_drake Robot"):
        RobotCollisionGeometry("tiago")


def test_visual_fallback_and_registration(robot):
    assert RobotCollisionGeometry(robot).shapes == ()  # the paper's URDF has visuals only
    collision = RobotCollisionGeometry(robot, visual_fallback=True)
    assert collision.links == ("base_link", "link4", "link5", "end_effector")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    instance = robot.AddToPlant(plant)
    ids = collision.AddToPlant(plant, instance)
    assert sorted(ids.values()) == sorted(s.link for s in collision.shapes)
    inspector = scene_graph.model_inspector()
    for geometry_id, link in ids.items():
        assert f"mm::{link}::visual_" in inspector.GetName(geometry_id)
    with pytest.raises(ValueError, match="are not links of"):
        collision.AddToPlant(plant, instance, links=["wheel"])
