"""Obstacles and scenes (mm_drake.scene.scene): validation, files, Drake geometry.

Distances to the registered obstacles are checked against closed forms (a sphere on a free body
against each obstacle kind, Drake's exact sphere-X path) and a mesh obstacle against the box it
is a mesh of (Drake's GJK path, tolerance 1e-6 relative: Drake's proximity engine's distance
tolerance), which also shows that a mesh is used as its convex hull.
"""

import pickle

import numpy as np
import pytest
from pydrake.geometry import GeometrySet, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from mm_drake.scene import Box, Capsule, Cylinder, LoadScene, MeshObstacle, Scene, Sphere


def _CubeObj(path, half=0.1):
    corners = [(x, y, z) for x in (-half, half) for y in (-half, half) for z in (-half, half)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x} {y} {z}" for x, y, z in corners] + [f"f {a} {b} {c} {d}"
                                                         for a, b, c, d in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def _LObj(path):
    """An L-shaped prism (concave): the unit square less its quadrant x > 0.5, y > 0.5, 0.2
    thick. Its convex hull is the square less the triangle beyond the line x + y = 1.5."""
    outline = [(0, 0), (1, 0), (1, 0.5), (0.5, 0.5), (0.5, 1), (0, 1)]
    vertices = [(x, y, z) for z in (0.0, 0.2) for x, y in outline]
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines.append("f 6 5 4 3 2 1")
    lines.append("f 7 8 9 10 11 12")
    for i in range(6):
        j = (i + 1) % 6
        lines.append(f"f {i + 1} {j + 1} {j + 7} {i + 7}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def table_scene(tmp_path):
    (tmp_path / "meshes").mkdir()
    mesh = _CubeObj(tmp_path / "meshes" / "cube.obj")
    return Scene((
        Box("table_top", (0.8, 1.2, 0.04), (1.0, 0.0, 0.72), (0.0, 0.0, 0.3)),
        Cylinder("post", 0.05, 1.0, (2.0, 0.5, 0.5), (0.1, 0.2, 0.0)),
        Capsule("rail", 0.02, 0.6, (0.0, 2.0, 1.0), (1.5707963267948966, 0.0, 0.0)),
        Sphere("lamp", 0.1, (0.0, 1.0, 1.8)),
        MeshObstacle("crate", str(mesh), 2.0, (-1.0, 0.0, 0.2), (0.0, 0.0, 0.7)),
    ), "table")


# ---- validation ----------------------------------------------------------------------------------
@pytest.mark.parametrize("make, message", [
    (lambda: Box("b", (0.1, -0.2, 0.3)), "size must be three side lengths > 0"),
    (lambda: Box("b", (0.1, 0.0, 0.3)), "size must be three side lengths > 0"),
    (lambda: Box("b", (0.1, 0.2)), "size must have shape (3,)"),
    (lambda: Box("b", (0.1, np.nan, 0.2)), "size must be finite"),
    (lambda: Box("b", (0.1, 0.1, 0.1), (0.0, np.inf, 0.0)), "xyz must be finite"),
    (lambda: Box("b", (0.1, 0.1, 0.1), rpy=(0.0, 0.0)), "rpy must have shape (3,)"),
    (lambda: Box("", (0.1, 0.1, 0.1)), "name must be a non-empty string"),
    (lambda: Box(" b", (0.1, 0.1, 0.1)), "without surrounding spaces"),
    (lambda: Cylinder("c", 0.0, 1.0), "radius must be > 0"),
    (lambda: Cylinder("c", 0.1, -1.0), "length must be > 0"),
    (lambda: Capsule("c", 0.1, np.nan), "length must be finite"),
    (lambda: Sphere("s", -0.1), "radius must be > 0"),
    (lambda: Sphere("s", True), "radius must be a real number"),
    (lambda: MeshObstacle("m", "/no/such/file.obj"), "does not exist"),
    (lambda: MeshObstacle("m", "/tmp/x.dae"), "must be a mesh Drake can query"),
])
def test_obstacles_refuse_bad_values(make, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_scene_refuses_duplicate_names_and_non_obstacles():
    with pytest.raises(ValueError, match="two obstacles are named 'a'"):
        Scene((Sphere("a", 0.1), Box("a", (1, 1, 1))))
    with pytest.raises(ValueError, match="must be Box, Cylinder"):
        Scene((Sphere("a", 0.1), "b"))
    with pytest.raises(ValueError, match="obstacles must be a sequence"):
        Scene("ab")


def test_obstacle_pose_is_its_rigid_transform():
    box = Box("b", (1.0, 2.0, 3.0), (0.1, -0.2, 0.3), (0.4, -0.5, 0.6))
    X = box.pose()
    expected = RigidTransform(RollPitchYaw(0.4, -0.5, 0.6), [0.1, -0.2, 0.3])
    assert np.array_equal(X.GetAsMatrix4(), expected.GetAsMatrix4())
    assert np.array_equal(Sphere("s", 0.1, (1, 2, 3)).pose().GetAsMatrix4(),
                          RigidTransform([1.0, 2.0, 3.0]).GetAsMatrix4())


# ---- files ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".toml", ".yaml"])
def test_scene_file_round_trip(table_scene, tmp_path, suffix):
    path = table_scene.Save(tmp_path / f"scene{suffix}")
    loaded = LoadScene(path)
    assert loaded == table_scene
    assert loaded.names == ("table_top", "post", "rail", "lamp", "crate")
    # The mesh below the file's folder is stored relative to it.
    text = path.read_text()
    assert "meshes/cube.obj" in text and str(tmp_path) not in text
    assert pickle.loads(pickle.dumps(table_scene)) == table_scene


def test_scene_file_in_the_documented_format(tmp_path):
    path = tmp_path / "table.toml"
    path.write_text('name = "table"\n[[obstacles]]\nkind = "box"\nname = "table_top"\n'
                    'size = [0.8, 1.2, 0.04]\nxyz = [1.0, 0.0, 0.72]\nrpy = [0.0, 0.0, 0.0]\n')
    assert LoadScene(path) == Scene((Box("table_top", (0.8, 1.2, 0.04), (1.0, 0.0, 0.72)),),
                                    "table")


@pytest.mark.parametrize("body, message", [
    ('[[obstacles]]\nkind = "box"\nname = "t"\nsize = [1, 1, 1]\ncolour = 3\n',
     "unknown field 'obstacles[0].colour'"),
    ('[[obstacles]]\nkind = "cone"\nname = "t"\n', "field 'obstacles[0].kind' must be one of"),
    ('[[obstacles]]\nkind = "box"\nname = "t"\nsize = [1, 1]\n',
     "field 'obstacles[0].size' must be an array of 3 numbers"),
    ('[[obstacles]]\nkind = "sphere"\nname = "t"\nradius = "big"\n',
     "field 'obstacles[0].radius' must be a number"),
    ('[[obstacles]]\nkind = "sphere"\nname = "t"\n', "lacks the field"),
    ('[[obstacles]]\nkind = "sphere"\nname = "t"\nradius = -1.0\n', "radius must be > 0"),
    ('[[obstacles]]\nkind = "sphere"\nname = "t"\nradius = 1.0\n'
     '[[obstacles]]\nkind = "sphere"\nname = "t"\nradius = 1.0\n', "two obstacles are named"),
    ('[[obstacles]]\nkind = "mesh"\nname = "t"\npath = "missing.obj"\n', "does not exist"),
    ('shape = 1\n', "unknown field 'shape'"),
    ('obstacles = 3\n', "field 'obstacles' must be an array of tables"),
])
def test_scene_file_errors_name_the_file_and_field(tmp_path, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    with pytest.raises(ValueError) as info:
        LoadScene(path)
    assert str(path.resolve()) in str(info.value)
    assert message in str(info.value)


# ---- Drake geometry ------------------------------------------------------------------------------
def _ProbePlant(scene, radius=0.05):
    """A plant with the scene and a free sphere (radius) to probe it with."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody("probe", SpatialInertia.SolidSphereWithMass(1.0, radius))
    from pydrake.geometry import ProximityProperties
    from pydrake.geometry import Sphere as DrakeSphere

    probe = plant.RegisterCollisionGeometry(body, RigidTransform(), DrakeSphere(radius), "probe",
                                            ProximityProperties())
    ids = scene.AddToPlant(plant)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, scene_graph, body, probe, ids, plant.GetMyMutableContextFromRoot(context)


def _BoxDistance(p, size, X):
    """Signed distance from the point p (W) to a box of full sides size at pose X."""
    p_B = X.inverse().multiply(p)
    h = np.array(size) / 2
    q = np.abs(p_B) - h
    outside = np.linalg.norm(np.maximum(q, 0.0))
    return outside + min(q.max(), 0.0)


def _CylinderDistance(p, radius, length, X):
    p_C = X.inverse().multiply(p)
    radial = np.hypot(p_C[0], p_C[1]) - radius
    axial = abs(p_C[2]) - length / 2
    return np.hypot(max(radial, 0.0), max(axial, 0.0)) + min(max(radial, axial), 0.0)


def _CapsuleDistance(p, radius, length, X):
    p_C = X.inverse().multiply(p)
    z = np.clip(p_C[2], -length / 2, length / 2)
    return np.linalg.norm(p_C - [0.0, 0.0, z]) - radius


def test_scene_in_a_plant_gives_closed_form_distances(table_scene):
    plant, scene_graph, body, probe, ids, context = _ProbePlant(table_scene)
    assert set(ids.collision) == set(table_scene.names) == set(ids.visual)
    inspector = scene_graph.model_inspector()
    for name in table_scene.names:
        assert inspector.GetName(ids.collision[name]) == f"table/{name}"
        assert inspector.GetProperties(ids.visual[name], Role.kIllustration) is not None
    obstacle_of = ids.ObstacleOf()
    rng = np.random.default_rng(5)
    r = 0.05
    worst = {}
    for _ in range(60):
        name = table_scene.names[rng.integers(0, 4)]
        obstacle = table_scene[name]
        X = obstacle.pose()
        p = X.multiply(rng.uniform(-0.4, 0.4, 3))
        plant.SetFreeBodyPose(context, body, RigidTransform(p))
        query = plant.get_geometry_query_input_port().Eval(context)
        pairs = {obstacle_of[pair.id_B if pair.id_A == probe else pair.id_A]: pair
                 for pair in query.ComputeSignedDistancePairwiseClosestPoints(10.0)}
        # No obstacle ever pairs with another obstacle: every pair holds the probe.
        assert len(pairs) == len(table_scene)
        if isinstance(obstacle, Box):
            expected = _BoxDistance(p, obstacle.size, X)
        elif isinstance(obstacle, Cylinder):
            expected = _CylinderDistance(p, obstacle.radius, obstacle.length, X)
        elif isinstance(obstacle, Capsule):
            expected = _CapsuleDistance(p, obstacle.radius, obstacle.length, X)
        else:
            expected = np.linalg.norm(p - obstacle.xyz) - obstacle.radius
        error = abs(pairs[name].distance - (expected - r))
        worst[name] = max(worst.get(name, 0.0), error)
    # The sphere-box/cylinder/capsule/sphere distances are Drake's closed forms.
    assert max(worst.values()) < 1e-12, worst


def test_mesh_obstacle_is_its_convex_hull(tmp_path):
    cube = _CubeObj(tmp_path / "cube.obj", half=0.1)
    box = Box("box", (0.4, 0.4, 0.4), (0.3, -0.2, 0.5), (0.2, 0.1, -0.3))
    mesh = MeshObstacle("mesh", str(cube), 2.0, box.xyz, box.rpy)
    for obstacle in (box, mesh):
        assert obstacle.pose().IsExactlyEqualTo(box.pose())
    scene_box, scene_mesh = Scene((box,), "a"), Scene((mesh,), "b")
    rng = np.random.default_rng(7)
    points = [box.pose().multiply(rng.uniform(-0.6, 0.6, 3)) for _ in range(20)]

    def Distances(scene):
        plant, _, body, _, _, context = _ProbePlant(scene)
        out = []
        for p in points:
            plant.SetFreeBodyPose(context, body, RigidTransform(p))
            query = plant.get_geometry_query_input_port().Eval(context)
            (pair,) = query.ComputeSignedDistancePairwiseClosestPoints(10.0)
            out.append(pair.distance)
        return np.array(out)

    # The box: closed form; the mesh: FCL's GJK, stopped by Drake's tolerance (1e-6, on its
    # own measure of progress): it closes in on the distance from above, here (a 0.4 m cube,
    # distances up to 0.4 m) within 3.5e-6 m of it; 1e-5 m is the bound this test holds it to.
    exact, hull = Distances(scene_box), Distances(scene_mesh)
    outside = exact > 1e-3
    excess = hull[outside] - exact[outside]
    assert np.all(excess >= -1e-12)
    assert np.all(excess <= 1e-5), np.max(excess)
    # An L-shaped (concave) mesh: a point in its notch is inside its hull.
    ell = MeshObstacle("ell", str(_LObj(tmp_path / "ell.obj")))
    plant, _, body, _, _, context = _ProbePlant(Scene((ell,)), radius=0.01)
    plant.SetFreeBodyPose(context, body, RigidTransform([0.6, 0.6, 0.1]))
    query = plant.get_geometry_query_input_port().Eval(context)
    (pair,) = query.ComputeSignedDistancePairwiseClosestPoints(10.0)
    # The probe's centre is 0.1 inside the hull's top and bottom faces (0.21 from its face
    # x + y = 1.5), so the sphere overlaps the hull by 0.1 + its radius; the L itself is
    # 0.14 - 0.01 m away from it (its notch's corner at (0.5, 0.5)).
    assert pair.distance == pytest.approx(-0.1 - 0.01, abs=1e-6)


def test_stl_mesh_obstacle(tmp_path):
    # A binary STL of a tetrahedron.
    import struct

    from mm_drake.robots.meshes import ReadStl

    corners = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.3]], dtype=float)
    triangles = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = bytearray(80) + struct.pack("<I", len(triangles))
    for t in triangles:
        data += struct.pack("<3f", 0, 0, 0)
        for i in t:
            data += struct.pack("<3f", *corners[i])
        data += struct.pack("<H", 0)
    path = tmp_path / "tet.stl"
    path.write_bytes(bytes(data))
    assert ReadStl(path)[0].shape == (4, 3)
    tet = MeshObstacle("tet", str(path))
    plant, _, body, _, _, context = _ProbePlant(Scene((tet,)), radius=0.01)
    plant.SetFreeBodyPose(context, body, RigidTransform([0.1, 0.1, -0.5]))
    query = plant.get_geometry_query_input_port().Eval(context)
    (pair,) = query.ComputeSignedDistancePairwiseClosestPoints(10.0)
    assert pair.distance == pytest.approx(0.5 - 0.01, rel=1e-6)


def test_add_to_plant_refuses_a_finalized_plant_or_no_scene_graph(table_scene):
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match="not registered with a SceneGraph"):
        table_scene.AddToPlant(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="not finalized"):
        table_scene.AddToPlant(plant)


def test_meshcat_animation_draws_the_scene(robot, table_scene):
    from pydrake.geometry import SceneGraph

    from mm_drake.analysis.animation import RecordMeshcatAnimation, VisualPlant

    scene_graph = SceneGraph()
    plant = VisualPlant(robot, scene_graph, table_scene)
    inspector = scene_graph.model_inspector()
    names = {inspector.GetName(i) for i in inspector.GetGeometryIds(
        GeometrySet(inspector.GetAllFrameIds()), Role.kIllustration)}
    assert {f"table/{name}" for name in table_scene.names} <= names
    assert plant.num_positions() == robot.model.num_positions()
    with pytest.raises(ValueError, match="scene must be an mm_drake.scene.Scene"):
        VisualPlant(robot, SceneGraph(), "table")
    times = np.linspace(0.0, 0.5, 3)
    meshcat, html = RecordMeshcatAnimation(times, np.zeros((3, 5)), robot=robot,
                                           scene=table_scene, frames_per_second=8.0)
    try:
        for name in table_scene.names:
            assert meshcat.HasPath(f"/drake/visualizer/table/{name}")
        assert len(html) > 100_000
    finally:
        del meshcat
