"""Real robots as they come: PR2 and TIAGo Pro from example-robot-data, and arms from
example-robot-data (its UR5 and Panda) mounted on the PMB-2 base (mm_drake/robots/pmb2_base.urdf,
itself PAL's figures from example-robot-data), from Python and from the command line.

References: the files' own numbers read with ElementTree (masses, inertias, joint origins), a
Drake MultibodyPlant of the bare arm's own file (the composed robot's end effector at random
configurations), closed forms (a box's inertia; the PMB-2's support polygon from its contact
points; a support margin as the distance to the front edge), Drake's parser log (no warning
left that the project knowingly ignores; one it does not know passes through). Tolerances:
1e-12 m for poses of a robot < 2 m tall through a dozen transforms (round-off ~1e-15 per
product), 1e-12 relative for masses and inertias read back (the text keeps 17 digits).
"""

import json
import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from cartbot import WHEELS, CartbotUrdf
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from mm_drake.analysis import verification as V
from mm_drake.cli import main
from mm_drake.description.packages import MakePackageMap, ResolveUrdfPath
from mm_drake.description.read import ReadUrdfDescription
from mm_drake.robots import (
    PMB2_BASE_URDF,
    PRESETS,
    FromUrdf,
    LoadRobotFile,
    MountArm,
    Pr2,
    RobotDescriptionWarning,
    Tiago,
    TiagoPro,
)
from mm_drake.robots.pr2 import PR2_ARM_JOINTS, PR2_POINT_MASS_LINKS, PR2_URDF_URI
from mm_drake.robots.repairs import InertiaFromGeometry
from mm_drake.robots.tiago_pro import TIAGO_PRO_ARM_JOINTS, TIAGO_PRO_URDF_URI

TOL = 1e-12
ERD = "package://example-robot-data/robots/"
UR5 = ERD + "ur_description/urdf/ur5_robot.urdf"
UR10 = ERD + "ur_description/urdf/ur10_robot.urdf"
PANDA = ERD + "panda_description/urdf/panda.urdf"
PMB2_WHEELS = ("wheel_left_joint", "wheel_right_joint")


def _NoWarnings(build):
    """``build()`` with every warning an error (a preset loads silently)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return build()


# ---- the robots, once per module --------------------------------------------------------------
@pytest.fixture(scope="module")
def pr2():
    return _NoWarnings(Pr2)


@pytest.fixture(scope="module")
def tiago_pro():
    return _NoWarnings(TiagoPro)


@pytest.fixture(scope="module")
def composed_file(tmp_path_factory):
    """A robot file: example-robot-data's UR5 mounted on the PMB-2 (named through
    package://mm_drake/), its 'world' link dropped, its names prefixed, 5 cm ahead of the
    mounting frame and turned 30° about z."""
    folder = tmp_path_factory.mktemp("composed")
    path = folder / "ur5_on_pmb2.toml"
    path.write_text(f"""\
name = "UR5 on PMB-2"
urdf = "package://mm_drake/robots/pmb2_base.urdf"
base = "differential_drive"
end_effector = "ur5_tool0"
wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
angle_snap = 1e-10
[mount]
arm = "{UR5}"
parent_link = "mount_link"
xyz = [0.05, 0.0, 0.0]
rpy = [0.0, 0.0, 0.5235987755982988]
prefix = "ur5_"
""")
    return path


@pytest.fixture(scope="module")
def composed(composed_file):
    return _NoWarnings(lambda: LoadRobotFile(composed_file))


@pytest.fixture(scope="module")
def panda_urdf(tmp_path_factory):
    """example-robot-data's Panda mounted on the PMB-2's mount_link (no 'world' link, no
    prefix), at a pose with every component non-zero."""
    return MountArm(PANDA, PMB2_BASE_URDF, parent_link="mount_link", xyz=(0.03, -0.02, 0.01),
                    rpy=(0.1, -0.2, 0.3), out=tmp_path_factory.mktemp("panda") / "panda.urdf")


@pytest.fixture(scope="module")
def panda(panda_urdf):
    return _NoWarnings(lambda: FromUrdf(panda_urdf, base="differential_drive",
                                        end_effector="panda_hand_tcp", wheel_joints=PMB2_WHEELS))


def _FileMasses(path):
    """Each link's mass as the file writes it (ElementTree, no mm_drake code)."""
    root = ET.parse(path).getroot()
    return {link.get("name"): float(link.find("inertial/mass").get("value"))
            if link.find("inertial/mass") is not None else 0.0 for link in root.findall("link")}


def _Bodies(robot):
    plant = robot.MakeMultibodyPlant()
    return plant, {plant.get_body(i).name(): plant.get_body(i) for i in plant.GetBodyIndices(
        plant.GetBodyByName(robot.root_link).model_instance())}


# ---- descriptions as they are published: inertias ------------------------------------------------
def test_pr2_loads_as_published_in_one_step_every_repair_in_one_warning(pr2):
    with pytest.warns(RobotDescriptionWarning) as caught:
        robot = FromUrdf(PR2_URDF_URI, base="omnidirectional",
                         end_effector="r_gripper_tool_frame")
    messages = [str(w.message) for w in caught if w.category is RobotDescriptionWarning]
    assert len(messages) == 1, messages
    assert "sensor_mount_link" in messages[0] and "double_stereo_link" in messages[0]
    assert {r.link for r in robot.repaired_inertias} == set(PR2_POINT_MASS_LINKS)
    for repair in robot.repaired_inertias:
        assert repair.method == "point_mass" and repair.welded_to == "torso_lift_link"
        np.testing.assert_allclose(repair.file_moments, (0.001, 0.001, 0.01), rtol=1e-12)
    # The repair keeps each link's mass and centre of mass and drops its rotational inertia.
    file_masses = _FileMasses(ResolveUrdfPath(PR2_URDF_URI))
    plant, bodies = _Bodies(robot)
    for link in PR2_POINT_MASS_LINKS:
        M = bodies[link].default_spatial_inertia()
        assert M.get_mass() == file_masses[link]
        assert np.array_equal(M.get_com(), robot.description.links[link].p_LCm)
        assert np.array_equal(M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3(),
                              np.zeros((3, 3)))
    for name, body in bodies.items():
        assert body.default_mass() == pytest.approx(file_masses[name], rel=1e-15, abs=0.0)
    # The preset names the two links itself (no warning) and has the same dynamics.
    assert pr2.repaired_inertias == () and pr2.point_mass_links == PR2_POINT_MASS_LINKS
    a, b = robot.MakeMultibodyDynamics(), pr2.MakeMultibodyDynamics()
    for q in V.RandomConfigurations(pr2.model, 5, seed=2):
        assert np.max(np.abs(a.CalcMassMatrix(q) - b.CalcMassMatrix(q))) <= 1e-13
        assert np.max(np.abs(a.CalcGravity(q) - b.CalcGravity(q))) <= 1e-11


def test_refuse_names_every_non_physical_inertia_at_once():
    with pytest.raises(ValueError) as error:
        FromUrdf(PR2_URDF_URI, base="omnidirectional", end_effector="r_gripper_tool_frame",
                 inertia_repair="refuse")
    message = str(error.value)
    assert "2 links refused for a non-physical inertia (sensor_mount_link, double_stereo_link)" \
        in message
    assert message.count("violate the triangle inequality I1 + I2 >= I3 by 0.008 kg m^2") == 2
    assert "inertia_repair='point_mass'" in message and "\n" not in message
    with pytest.raises(ValueError, match=r"inertia_repair must be one of \['point_mass', "
                                         r"'geometry', 'refuse'\]; got 'fix'"):
        FromUrdf(PR2_URDF_URI, base="omnidirectional", end_effector="r_gripper_tool_frame",
                 inertia_repair="fix")


def test_geometry_repair_is_a_uniform_box_at_the_file_mass():
    """PR2's two links are boxes: the repaired inertia is m/12 (b² + c², a² + c², a² + b²)."""
    with pytest.warns(RobotDescriptionWarning, match=r"double_stereo_link .* -> the inertia of "
                                                     r"its geometry"):
        robot = FromUrdf(PR2_URDF_URI, base="omnidirectional",
                         end_effector="r_gripper_tool_frame", inertia_repair="geometry",
                         point_mass_links=["sensor_mount_link"])
    (repair,) = robot.repaired_inertias  # the other one named: a point mass, no repair
    assert repair.link == "double_stereo_link" and repair.method == "geometry"
    link = robot.description.links["double_stereo_link"]
    (box,) = link.collisions
    a, b, c = box.size
    expected = sorted(repair.mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b]))
    np.testing.assert_allclose(repair.moments, expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(repair.p_LCm, box.xyz, rtol=0, atol=1e-15)
    plant, bodies = _Bodies(robot)
    M = bodies["double_stereo_link"].default_spatial_inertia()
    assert M.get_mass() == repair.mass and M.IsPhysicallyValid()
    np.testing.assert_allclose(np.linalg.eigvalsh(
        M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()), expected, rtol=1e-12)
    # A link without geometry Drake can use is refused under this policy.
    assert InertiaFromGeometry(robot.description.links["r_gripper_tool_frame"]) is None


def test_a_chain_bodys_non_physical_inertia_is_refused_under_every_policy(tmp_path):
    bad = ('<inertial><mass value="0.8"/><inertia ixx="0.001" iyy="0.001" izz="0.005" '
           'ixy="0" ixz="0" iyz="0"/></inertial>')
    path = tmp_path / "cartbot.urdf"
    path.write_text(CartbotUrdf(forearm_inertial=bad))
    for policy in ("point_mass", "geometry", "refuse"):
        with pytest.raises(ValueError, match=r"link 'forearm': the inertia \(ixx=0.001, ixy=0, "
                                             r"ixz=0, iyy=0.001, iyz=0, izz=0.005\) has principal "
                                             r"moments 0.001, 0.001, 0.005 kg m\^2.* It is a "
                                             r"chain body"):
            FromUrdf(path, base="differential_drive", end_effector="tool_link", task="position",
                     wheel_joints=WHEELS, inertia_repair=policy)
    # Named knowingly, it is a point mass.
    robot = FromUrdf(path, base="differential_drive", end_effector="tool_link",
                     task="position", wheel_joints=WHEELS, point_mass_links=["forearm"])
    assert robot.repaired_inertias == ()


# ---- descriptions as they are published: Drake's parser ------------------------------------------
def test_what_drake_ignores_is_removed_and_counted_the_rest_passes_through(pr2, caplog,
                                                                          tmp_path):
    with caplog.at_level("WARNING", logger="drake"):
        pr2.MakeMultibodyPlant()
        TiagoPro().MakeMultibodyPlant()
    assert [r.getMessage() for r in caplog.records] == []
    text = pr2.welded_urdf
    assert "mechanicalReduction" not in text and "safety_controller" not in text
    assert all(link.get("type") is None for link in ET.fromstring(text).findall("link"))
    source = ET.parse(ResolveUrdfPath(PR2_URDF_URI)).getroot()
    typed = sum(link.get("type") is not None for link in source.findall("link"))
    removed = pr2.removed_elements
    assert removed["link 'type' attributes"] == typed == 4
    assert removed["transmissions of fixed joints"] == 12  # the casters' rotation and wheels
    line = pr2.Summary().Format()
    assert "removed (Drake's parser ignores them): " in line and "4 link 'type' attributes" \
        in line
    # What the project does not know of reaches the log: a transmission's <leftActuator>.
    urdf = CartbotUrdf(extra_links='<transmission name="t"><type>SimpleTransmission</type>'
                                   '<joint name="shoulder"/><actuator name="m"/>'
                                   '<leftActuator name="x"/></transmission>')
    (tmp_path / "c.urdf").write_text(urdf)
    robot = FromUrdf(tmp_path / "c.urdf", base="differential_drive", end_effector="tool_link",
                     task="position", wheel_joints=WHEELS)
    caplog.clear()
    with caplog.at_level("WARNING", logger="drake"):
        robot.MakeMultibodyPlant()
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 1 and "leftActuator" in messages[0], messages


# ---- descriptions as they are published: the base ----------------------------------------------
def test_a_differential_drive_with_four_wheels_gets_a_warning():
    with pytest.warns(RobotDescriptionWarning, match=r"declared a differential drive, but 2 more "
                      r"wheel joint\(s\) turn about axes parallel to the axle of "
                      r"\['wheel_front_left_joint', 'wheel_front_right_joint'\] and off it "
                      r"\(wheel_rear_right_joint at x = -0.244 m, wheel_rear_left_joint at x = "
                      r"-0.244 m\)"):
        robot = FromUrdf(TIAGO_PRO_URDF_URI, base="differential_drive",
                         end_effector="arm_right_tool_link",
                         wheel_joints=["wheel_front_left_joint", "wheel_front_right_joint"])
    assert len(robot.description_warnings) == 1
    # Declared omnidirectional (the preset), the same four wheels give none.
    assert _NoWarnings(TiagoPro).description_warnings == ()


def _PMB2Contacts():
    """The PMB-2's ground contacts in closed form (its header's figures): each wheel's lowest
    line (0, ±0.2022 ± 0.02), each caster ball below its fork (x_fork - 0.016, ±0.102)."""
    wheels = [(0.0, s * 0.2022 + d) for s in (1, -1) for d in (0.02, -0.02)]
    casters = [(x - 0.016, s * 0.102) for x in (0.1695, -0.1735) for s in (1, -1)]
    return np.array(wheels + casters)


def test_the_support_polygon_and_a_centre_of_mass_outside_it(composed):
    """The UR10 stretched out (q = 0) over the PMB-2's front casters tips it; the UR5 does
    not."""
    with pytest.warns(RobotDescriptionWarning, match=r"centre of mass \(x, y\) = \(0.189, "
                      r"0.05345\) m is 0.0355 m outside the support polygon"):
        ur10 = FromUrdf(MountArm(UR10, PMB2_BASE_URDF, parent_link="mount_link", prefix="ur_"),
                        base="differential_drive", end_effector="ur_tool0",
                        wheel_joints=PMB2_WHEELS)
    for robot in (ur10, composed):
        support = robot.Support()
        contacts = np.array([c[1:3] for c in support.contacts])
        assert all(abs(c[3]) <= 1e-15 for c in support.contacts)  # on the floor, z = 0
        expected = _PMB2Contacts()
        assert len(contacts) == len(expected) and all(
            np.min(np.linalg.norm(contacts - p, axis=1)) <= 1e-15 for p in expected)
        # The hull: the 4 wheel-patch corners and the 4 caster balls are all its vertices.
        assert len(support.hull) == 6 or len(support.hull) == 8
        # The centre of mass, from the masses and poses of the links (not Drake's CoM call).
        plant, bodies = _Bodies(robot)
        context = plant.CreateDefaultContext()
        positions = np.zeros(plant.num_positions())
        positions[robot.PlantPositionOrder(plant)] = support.q
        plant.SetPositions(context, positions)
        total, moment = 0.0, np.zeros(3)
        for body in bodies.values():
            M = body.default_spatial_inertia()
            total += M.get_mass()
            moment += M.get_mass() * (plant.EvalBodyPoseInWorld(context, body) @ M.get_com())
        np.testing.assert_allclose(support.p_RCm, moment / total, rtol=0, atol=TOL)
    # Outside, the nearest edge is the one through the front casters, x = 0.1535 m.
    assert ur10.Support().margin == pytest.approx(0.1535 - ur10.Support().p_RCm[0], abs=TOL)
    assert composed.Support().margin > 0.0 and composed.description_warnings == ()


def _Cart(tmp_path, *, caster=True, caster_drop=0.0):
    """A one-link arm (its tool 0.3 m out) on a two-wheel base (wheels of radius 0.05 m at
    z = 0.05), with or without a caster ball (centre 0.02 m up, radius 0.02 m, ``caster_drop``
    lower)."""
    inertial = ('<inertial><mass value="{m}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" '
                'ixz="0" iyz="0"/></inertial>')
    wheel = ('<link name="{n}">' + inertial.format(m=0.4, i=0.004) + '<collision><geometry>'
             '<cylinder radius="0.05" length="0.03"/></geometry></collision></link>'
             '<joint name="{n}_joint" type="continuous"><parent link="base_link"/><child '
             'link="{n}"/><origin xyz="0 {y} 0.05" rpy="-1.5707963267948966 0 0"/><axis '
             'xyz="0 0 1"/></joint>')
    parts = ['<robot name="cart">', '<link name="base_link">' + inertial.format(m=5.0, i=0.1)
             + '</link>', wheel.format(n="left", y=0.2), wheel.format(n="right", y=-0.2),
             '<link name="arm">' + inertial.format(m=1.0, i=0.01) + '</link>',
             '<joint name="shoulder" type="revolute"><parent link="base_link"/><child link="arm"'
             '/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" '
             'effort="5" velocity="1"/></joint>', '<link name="tool"/><joint name="tool_joint" '
             'type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0.3 0 0"/>'
             '</joint>']
    if caster:
        parts.append('<link name="caster">' + inertial.format(m=0.05, i=1e-5) + '<collision>'
                     '<geometry><sphere radius="0.02"/></geometry></collision></link><joint '
                     'name="caster_joint" type="fixed"><parent link="base_link"/><child '
                     f'link="caster"/><origin xyz="0.2 0 {0.02 - caster_drop}"/></joint>')
    path = tmp_path / f"cart_{caster}_{caster_drop}.urdf"
    path.write_text("".join(parts) + "</robot>")
    return path


def test_a_support_on_one_line_and_a_wheel_off_the_floor_get_warnings(tmp_path):
    options = dict(base="differential_drive", end_effector="tool", task="position_xy",
                   wheel_joints=["left_joint", "right_joint"])
    assert _NoWarnings(lambda: FromUrdf(_Cart(tmp_path), **options)).Support().margin > 0.0
    with pytest.warns(RobotDescriptionWarning, match=r"ground contacts \(left, right\) lie on "
                                                     r"one line \(or in one point\)"):
        robot = FromUrdf(_Cart(tmp_path, caster=False), **options)
    assert robot.Support().degenerate and math.isnan(robot.Support().margin)
    # A caster 1 cm lower than the wheels: the base stands on it alone.
    with pytest.warns(RobotDescriptionWarning) as caught:
        robot = FromUrdf(_Cart(tmp_path, caster_drop=0.01), **options)
    messages = [str(w.message) for w in caught]
    assert messages == list(robot.description_warnings) and len(messages) == 3
    assert "ground contacts (caster) lie on one line (or in one point)" in messages[0]
    for wheel, message in zip(("left", "right"), messages[1:]):
        assert f"the driven wheel {wheel!r} (joint '{wheel}_joint') does not touch the floor" \
            in message


def test_the_pmb2_base_is_made_of_pals_figures():
    """Every link and joint of pmb2_base.urdf that TIAGo's file has carries TIAGo's numbers
    (mass, centre of mass, inertia, geometry; joint type, origin, axis, limits), π/2 written to
    double precision where the file writes 1.57079632679; the rest is the mount frame."""
    tiago = ReadUrdfDescription(ResolveUrdfPath(
        ERD + "tiago_description/robots/tiago_no_hand.urdf"))
    base = ReadUrdfDescription(PMB2_BASE_URDF)
    assert set(base.links) - set(tiago.links) == {"mount_link"}
    assert base.total_mass() == pytest.approx(32.72302, rel=1e-15)
    for name, link in base.links.items():
        if name == "mount_link":
            continue
        theirs = tiago.links[name]
        assert (link.mass, link.inertial_xyz, link.inertia) == \
            (theirs.mass, theirs.inertial_xyz, theirs.inertia), name
        for ours, published in zip(link.collisions, theirs.collisions, strict=True):
            assert (ours.kind, ours.radius, ours.length, ours.filename) == \
                (published.kind, published.radius, published.length, published.filename)
    for name, joint in base.joints.items():
        if name == "mount_joint":
            continue
        theirs = tiago.joints[name]
        assert (joint.type, joint.parent, joint.child, joint.xyz, joint.limits) == \
            (theirs.type, theirs.parent, theirs.child, theirs.xyz, theirs.limits), name
        np.testing.assert_allclose(joint.rpy, theirs.rpy, rtol=0, atol=5e-12)  # 1.57079632679
        if joint.is_moving:
            assert joint.axis == theirs.axis


# ---- composing a mobile manipulator --------------------------------------------------------------
def test_mount_arm_writes_one_urdf_that_fromurdf_reads(panda, panda_urdf):
    arm = ReadUrdfDescription(ResolveUrdfPath(PANDA))
    base = ReadUrdfDescription(PMB2_BASE_URDF)
    both = ReadUrdfDescription(panda_urdf)
    assert set(both.links) == set(arm.links) | set(base.links)
    assert set(both.joints) == set(arm.joints) | set(base.joints) | {"panda_link0_mount_joint"}
    assert both.root_link == "base_footprint"
    assert both.total_mass() == pytest.approx(arm.total_mass() + base.total_mass(), rel=1e-15)
    assert "package://example-robot-data/robots/panda_description/meshes/" in both.source
    # The end effector against a Drake plant of the bare Panda's own file (link0 welded to the
    # world): X_WE = X_WR(x, y, φ) X_R,mount X_PA X_link0,E(q_arm).
    bare = MultibodyPlant(0.0)
    parser = Parser(bare)
    parser.package_map().AddMap(MakePackageMap())
    parser.AddModels(str(ResolveUrdfPath(PANDA)))
    bare.WeldFrames(bare.world_frame(), bare.GetFrameByName("panda_link0"))
    bare.Finalize()
    context = bare.CreateDefaultContext()
    X_RM = RigidTransform([0.0, 0.0, 0.0985 + 0.193])  # base_footprint -> mount_link
    X_MA = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.03, -0.02, 0.01])
    model, err = panda.model, 0.0
    for q in V.RandomConfigurations(model, 20, seed=5):
        arm_q = dict(zip(model.position_names()[3:], q[3:]))
        bare.SetPositions(context, [arm_q.get(bare.get_joint(j).name(), 0.0)
                                    for j in bare.GetJointIndices()
                                    if bare.get_joint(j).num_positions() == 1])
        X_AE = bare.CalcRelativeTransform(context, bare.world_frame(),
                                          bare.GetFrameByName("panda_hand_tcp"))
        X_WR = RigidTransform(RollPitchYaw(0.0, 0.0, q[2]), [q[0], q[1], 0.0])
        expected = X_WR @ X_RM @ X_MA @ X_AE
        err = max(err, np.max(np.abs(model.CalcEndEffectorPose(q).GetAsMatrix34()
                                     - expected.GetAsMatrix34())))
    assert err <= TOL, err
    for result in V.CheckAgainstMultibodyPlant(panda, num=20):
        assert result.passed, result


def test_mount_arm_drops_a_world_link_and_prefixes_the_arms_names(composed):
    both = composed.description
    arm = ReadUrdfDescription(ResolveUrdfPath(UR5))
    assert "world" not in both.links and "ur5_world" not in both.links
    assert {n for n in both.links if n.startswith("ur5_")} == {f"ur5_{n}" for n in arm.links
                                                               if n != "world"}
    joint = both.joints["ur5_world_joint"]
    assert (joint.type, joint.parent, joint.child) == ("fixed", "mount_link", "ur5_base_link")
    X = RigidTransform(RollPitchYaw(0.0, 0.0, math.pi / 6), [0.05, 0.0, 0.0]) @ \
        arm.joints["world_joint"].X_PJ
    np.testing.assert_allclose(joint.X_PJ.GetAsMatrix34(), X.GetAsMatrix34(), rtol=0, atol=TOL)
    mimic_free = [j for j in both.joints.values() if j.name.startswith("ur5_") and j.is_moving]
    assert [j.name for j in mimic_free] == [f"ur5_{j.name}" for j in arm.moving_joints()]
    assert composed.model.position_names()[3:] == tuple(f"ur5_{j.name}"
                                                        for j in arm.moving_joints())


def test_mount_arm_refuses_clashes_and_bad_input(tmp_path):
    with pytest.raises(ValueError, match=r"MountArm: the arm .*ur5_robot.urdf and the base "
                                         r".*pmb2_base.urdf both name \['base_link'\]; pass "
                                         r"prefix="):
        MountArm(UR5, PMB2_BASE_URDF, parent_link="mount_link", out=tmp_path / "a.urdf")
    with pytest.raises(ValueError, match=r"unknown link 'mount' in .*pmb2_base.urdf; close "
                                         r"names: \['mount_link'"):
        MountArm(PANDA, PMB2_BASE_URDF, parent_link="mount")
    with pytest.raises(ValueError, match=r"MountArm: xyz must be finite"):
        MountArm(PANDA, PMB2_BASE_URDF, parent_link="mount_link", xyz=(0, float("nan"), 0))
    with pytest.raises(ValueError, match=r"is a folder; name the URDF file"):
        MountArm(PANDA, PMB2_BASE_URDF, parent_link="mount_link", out=tmp_path)


def test_mount_arm_resolves_relative_meshes_and_renames_clashing_materials(tmp_path):
    (tmp_path / "arm" / "meshes").mkdir(parents=True)
    (tmp_path / "arm" / "meshes" / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "arm" / "arm.urdf").write_text(
        '<robot name="stick"><material name="pmb2_white"><color rgba="1 0 0 1"/></material>'
        '<link name="root"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" '
        'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial><visual><geometry><mesh '
        'filename="meshes/a.obj"/></geometry><material name="pmb2_white"/></visual></link>'
        '</robot>')
    out = MountArm(tmp_path / "arm" / "arm.urdf", PMB2_BASE_URDF, parent_link="mount_link",
                   out=tmp_path / "elsewhere" / "out.urdf")
    root = ET.parse(out).getroot()
    assert f'file://{tmp_path / "arm" / "meshes" / "a.obj"}' in out.read_text()
    materials = {m.get("name"): m.find("color").get("rgba") for m in root.findall("material")}
    assert materials["pmb2_white"] == "0.9 0.9 0.9 1" and materials["stick_pmb2_white"] == \
        "1 0 0 1"
    visual = root.find("link[@name='root']/visual/material")
    assert visual.get("name") == "stick_pmb2_white"


def test_a_bare_fixed_base_arm_is_refused_pointing_to_mount_arm():
    with pytest.raises(ValueError, match=r"panda.urdf looks like a fixed-base arm, not a mobile "
                                         r"manipulator: its root link 'panda_link0' \(0.629769 "
                                         r"kg\) has no wheel, caster or other part and carries "
                                         r"16.8221 kg of arm.*mm_drake.robots.MountArm\("):
        FromUrdf(PANDA, base="differential_drive", end_effector="panda_hand_tcp")
    with pytest.raises(ValueError, match=r"named 'world'.*mm_drake.robots.MountArm\("):
        FromUrdf(UR5, base="omnidirectional", end_effector="tool0")


def test_robot_file_mount_and_offset_fields_are_checked(tmp_path):
    head = ('urdf = "package://mm_drake/robots/pmb2_base.urdf"\nbase = "differential_drive"\n'
            'end_effector = "panda_hand"\n')
    for body, match in [
            ('[mount]\nparent_link = "mount_link"\n', r"field 'mount' needs 'arm'"),
            (f'[mount]\narm = "{PANDA}"\nparent_link = "mount_link"\nheight = 1\n',
             r"unknown field 'mount.height'"),
            (f'[mount]\narm = "{PANDA}"\nparent_link = "mount_link"\nxyz = [0, 1]\n',
             r"field 'mount.xyz'.*an array of 3 numbers"),
            (f'[mount]\narm = "{PANDA}"\nparent_link = "top"\n',
             r"field 'mount': unknown link 'top'"),
            ('[mount]\narm = "no_arm.urdf"\nparent_link = "mount_link"\n',
             r"field 'mount.arm': the URDF 'no_arm.urdf' was not found"),
            ('end_effector_offset = {xyz = [0, 0, "a"]}\n',
             r"field 'end_effector_offset.xyz'.*an array of 3 numbers"),
            ('inertia_repair = "ignore"\n', r"inertia_repair must be one of")]:
        path = tmp_path / "r.toml"
        path.write_text(head + body)
        with pytest.raises(ValueError, match=match) as error:
            LoadRobotFile(path)
        assert str(path) in str(error.value)


# ---- a tool offset -------------------------------------------------------------------------------
def test_end_effector_offset_is_a_frame_in_the_model_and_the_plant(tmp_path):
    X_LE = RigidTransform(RollPitchYaw(0.2, -0.1, 0.4), [0.01, -0.02, 0.15])
    plain = Tiago()
    tool = _NoWarnings(lambda: FromUrdf(
        plain.urdf_path, base="differential_drive", end_effector="arm_tool_link",
        wheel_joints=["wheel_left_joint", "wheel_right_joint"],
        locked_joints={"head_1_joint": 0.0, "head_2_joint": 0.0},
        point_mass_links=["base_antenna_left_link", "base_antenna_right_link"],
        angle_snap=plain.angle_snap, end_effector_offset=X_LE, end_effector_frame="tcp"))
    assert (tool.end_effector, tool.end_effector_link) == ("tcp", "arm_tool_link")
    err = 0.0
    for q in V.RandomConfigurations(plain.model, 20, seed=7):
        expected = plain.model.CalcEndEffectorPose(q) @ X_LE
        err = max(err, np.max(np.abs(tool.model.CalcEndEffectorPose(q).GetAsMatrix34()
                                     - expected.GetAsMatrix34())))
    assert err <= TOL, err
    for result in V.CheckAgainstMultibodyPlant(tool, num=20):  # the plant's "tcp" frame
        assert result.passed, result
    # The robot file's field gives the same robot.
    (tmp_path / "t.toml").write_text(f"""\
urdf = "{plain.urdf_path}"
base = "differential_drive"
end_effector = "arm_tool_link"
wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
point_mass_links = ["base_antenna_left_link", "base_antenna_right_link"]
end_effector_offset = {{xyz = [0.01, -0.02, 0.15], rpy = [0.2, -0.1, 0.4]}}
angle_snap = 1e-10
[locked_joints]
head_1_joint = 0.0
head_2_joint = 0.0
""")
    loaded = LoadRobotFile(tmp_path / "t.toml")
    q = V.RandomConfigurations(plain.model, 1, seed=8)[0]
    assert np.max(np.abs(loaded.model.CalcEndEffectorPose(q).GetAsMatrix34()
                         - tool.model.CalcEndEffectorPose(q).GetAsMatrix34())) <= TOL
    assert loaded.end_effector == "arm_tool_link_offset"
    for kwargs, match in [
            (dict(end_effector_offset=[0, 0, 0.1]), r"end_effector_offset must be a pydrake "
                                                    r"RigidTransform X_LE"),
            (dict(end_effector_frame="tcp"), r"end_effector_frame='tcp' names the frame of an "
                                             r"end_effector_offset"),
            (dict(end_effector_offset=X_LE, end_effector_frame="arm_1_link"),
             r"already has a link named 'arm_1_link'")]:
        with pytest.raises(ValueError, match=match):
            FromUrdf(plain.urdf_path, base="differential_drive", end_effector="arm_tool_link",
                     point_mass_links=["base_antenna_left_link", "base_antenna_right_link"],
                     **kwargs)


# ---- presets and what verify prints --------------------------------------------------------------
def test_presets_are_registered_with_their_choices(pr2, tiago_pro):
    assert PRESETS["pr2"] is Pr2 and PRESETS["tiago_pro"] is TiagoPro
    assert pr2.model.position_names() == ("x", "y", "phi") + PR2_ARM_JOINTS
    assert tiago_pro.model.position_names() == ("x", "y", "phi") + TIAGO_PRO_ARM_JOINTS
    for robot in (pr2, tiago_pro):
        m = robot.model
        assert (m.num_positions(), m.num_actuators(), m.num_constraints(),
                m.num_task_coordinates()) == (11, 11, 0, 6)
    assert pr2.welded_joints["head_pan_joint"] == 0.0 and "l_shoulder_pan_joint" in \
        pr2.welded_joints
    assert set(tiago_pro.wheel_joints) <= set(tiago_pro.welded_joints)


def test_summary_against_the_files(pr2, tiago_pro, composed):
    for robot, chain in ((pr2, PR2_ARM_JOINTS), (tiago_pro, TIAGO_PRO_ARM_JOINTS),
                         (composed, composed.model.position_names()[3:])):
        summary = robot.Summary()
        assert summary.total_mass == pytest.approx(sum(_FileMasses(robot.urdf_path).values()),
                                                   rel=1e-13)
        assert summary.urdf_mass == pytest.approx(summary.total_mass, rel=1e-13)
        assert summary.chain_joints == chain
        assert (summary.n, summary.m, summary.k) == (robot.model.num_positions(),
                                                     robot.model.num_actuators(),
                                                     robot.model.num_constraints())
        json.dumps(summary.as_dict())  # JSON-ready
    s = composed.Summary()
    assert (s.wheel_radius, s.track, s.reference_offset) == (0.0985, 0.4044, 0.0)
    assert s.total_mass == pytest.approx(32.72302 + 20.9939, rel=1e-12)  # PMB-2 + UR5
    text = pr2.Summary().Format()
    assert "n = 11 coordinates, m = 11 actuators, k = 0 constraints" in text
    assert "mass 257.164 kg in the plant; the URDF's links sum to 257.164 kg" in text
    assert "point masses (given): sensor_mount_link, double_stereo_link" in text
    assert "support: not found" in text  # PR2's wheels are meshes only


@pytest.mark.parametrize("robot", ["pr2", "tiago_pro", "composed"])
def test_verify_on_the_command_line(robot, composed_file, capsys):
    spec = str(composed_file) if robot == "composed" else robot
    assert main(["verify", "--robot", spec, "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True and all(c["passed"] for c in out["checks"])
    summary = out["robot"]
    assert summary["total_mass"] == pytest.approx(summary["urdf_mass"], rel=1e-13)
    assert summary["chain_joints"] == summary["positions"][3:]
    if robot == "composed":
        assert summary["wheel_radius"] == 0.0985 and summary["k"] == 1
        assert summary["warnings"] == []
    if robot == "pr2":
        assert summary["point_mass_links"] == list(PR2_POINT_MASS_LINKS)


def test_verify_prints_the_summary_first(capsys, monkeypatch):
    # The order of the output, not the checks (run above): one stand-in check.
    monkeypatch.setattr("mm_drake.analysis.verification.RunChecks", lambda robot, quick: [
        V.CheckResult("stand-in check", 0.0, 1.0, 1, "none")])
    assert main(["verify", "--robot", "tiago_pro", "--quick"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("robot TIAGo Pro (") and "check" in lines[lines.index("") + 1]
    assert lines[1] == ("  n = 11 coordinates, m = 11 actuators, k = 0 constraints, p = 6 task "
                        "coordinates (pose_so3)")
