"""URDF descriptions: reading and validating a URDF, the chain to an end effector as a
JointChain, the welded URDF for Drake, differential-drive wheels; on a small robot written
here and on PAL's TIAGo from the example-robot-data package.

References: Drake's own URDF parser and MultibodyPlant (CalcPoseInWorld,
CalcJacobianSpatialVelocity). Tolerance TOL = 1e-12: both sides are exact formulas in double
precision on lengths < 2 m (observed ~1e-15).
"""

import dataclasses
import logging
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, PlanarJoint
from pydrake.systems.framework import DiagramBuilder

from mm_drake.description.edit import WeldedUrdfString, WeldedValues
from mm_drake.description.packages import MakePackageMap, ResolvePackageUri
from mm_drake.description.read import ReadUrdfDescription, UrdfDescriptionFromString
from mm_drake.description.tree import ChainPath
from mm_drake.description.wheels import ReadDifferentialDriveWheels
from mm_drake.kinematics.bases import DifferentialDriveBase
from mm_drake.kinematics.joint_chain import JointChain, PlanarBaseJoints
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.robots.urdf_chain import ChainToJointChain

TOL = 1e-12

# Drake's parser warns about tags it ignores (gazebo, transmissions, safety controllers).
logging.getLogger("drake").setLevel(logging.ERROR)

_INERTIAL = ('<inertial><mass value="{m}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" '
             'ixz="0" iyz="0"/></inertial>')


def _Link(name, mass=1.0, extra=""):
    return f'<link name="{name}">{_INERTIAL.format(m=mass, i=0.01 * mass)}{extra}</link>'


def _Joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis=None, extra=""):
    axis_tag = f'<axis xyz="{axis}"/>' if axis else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_tag}{extra}</joint>')


_LIMIT = '<limit lower="-2" upper="2" effort="10" velocity="1"/>'

#: A small mobile manipulator: a root footprint, a base with two wheels (one mounted mirrored,
#: with its axis reversed) and a swivel caster, a head, a 4-joint arm (a general axis, a
#: continuous joint, a prismatic joint along -z, a wrist) with fixed mounts and a tool link, a
#: gripper whose second finger mimics the first, and a camera.
TOYBOT = "\n".join([
    '<?xml version="1.0"?>',
    '<robot name="toybot">',
    '<material name="grey"><color rgba="0.5 0.5 0.5 1"/>'
    '<texture filename="textures/grey.png"/></material>',
    '<link name="base_footprint"/>',
    _Link("base_link", 10.0,
          '<visual><origin xyz="0 0 0.1"/><geometry>'
          '<mesh filename="meshes/base.obj" scale="0.001 0.001 0.001"/></geometry></visual>'
          '<collision name="body"><origin xyz="0 0 0.1"/><geometry><box size="0.4 0.3 0.2"/>'
          '</geometry></collision>'
          '<collision><geometry><mesh filename="package://toy_pkg/meshes/base_collision.stl"/>'
          '</geometry></collision>'),
    _Joint("base_joint", "fixed", "base_footprint", "base_link", xyz="0 0 0.08"),
    _Link("wheel_left_link", 0.5, '<collision><geometry><cylinder radius="0.08" length="0.03"/>'
                                  '</geometry></collision>'),
    _Joint("wheel_left_joint", "continuous", "base_link", "wheel_left_link", xyz="-0.1 0.2 0",
           rpy="-1.5707963267948966 0 0", axis="0 0 1",
           extra='<limit effort="5" velocity="12"/>'),
    _Link("wheel_right_link", 0.5, '<collision><geometry><sphere radius="0.08"/></geometry>'
                                   '</collision>'),
    _Joint("wheel_right_joint", "continuous", "base_link", "wheel_right_link",
           xyz="-0.1 -0.2 0", rpy="1.5707963267948966 0 0", axis="0 0 -1",
           extra='<limit effort="4" velocity="12.5"/>'),
    '<transmission name="wheel_left_trans"><type>transmission_interface/SimpleTransmission'
    '</type><joint name="wheel_left_joint"><hardwareInterface>VelocityJointInterface'
    '</hardwareInterface></joint><actuator name="wheel_left_motor"><mechanicalReduction>1'
    '</mechanicalReduction></actuator></transmission>',
    _Link("caster_link", 0.1, '<collision><geometry><sphere radius="0.03"/></geometry>'
                              '</collision>'),
    _Joint("caster_joint", "continuous", "base_link", "caster_link", xyz="0.15 0 -0.05",
           axis="0 0 1"),
    _Link("head_link", 0.3),
    _Joint("head_pan", "revolute", "base_link", "head_link", xyz="0 0 0.5", axis="0 0 1",
           extra=_LIMIT),
    _Link("arm_base"),
    _Joint("arm_mount", "fixed", "base_link", "arm_base", xyz="0.1 0 0.2", rpy="0 0 0.5"),
    _Link("upper_arm"),
    _Joint("shoulder", "revolute", "arm_base", "upper_arm", xyz="0 0 0.1", axis="0 1 1",
           extra=_LIMIT),
    _Link("forearm"),
    _Joint("elbow", "continuous", "upper_arm", "forearm", xyz="0.3 0 0", rpy="0.1 0.2 0.3",
           axis="1 0 0"),
    _Link("slider"),
    _Joint("slide", "prismatic", "forearm", "slider", xyz="0.2 0 0", axis="0 0 -1",
           extra='<limit lower="0" upper="0.1" effort="50" velocity="0.2"/>'),
    _Link("hand", 0.4, '<visual><origin xyz="0 0 0.02" rpy="0.3 0 0"/><geometry>'
                       '<cylinder radius="0.02" length="0.04"/></geometry></visual>'),
    _Joint("wrist", "revolute", "slider", "hand", rpy="1.5707963267948966 0 0", axis="0 1 0",
           extra=_LIMIT + '<dynamics damping="0.1"/>'),
    _Link("tool_link", 0.05),
    _Joint("tool_joint", "fixed", "hand", "tool_link", xyz="0 0 0.05", rpy="0 0.2 0"),
    _Link("finger_left_link", 0.02),
    _Joint("finger_left", "prismatic", "hand", "finger_left_link", axis="0 1 0",
           extra='<limit lower="0" upper="0.04" effort="5" velocity="0.1"/>'),
    _Link("finger_right_link", 0.02),
    _Joint("finger_right", "prismatic", "hand", "finger_right_link", axis="0 1 0",
           extra='<limit lower="-0.04" upper="0" effort="5" velocity="0.1"/>'
                 '<mimic joint="finger_left" multiplier="-1" offset="0.001"/>'),
    _Link("camera_link", 0.01),
    _Joint("camera_joint", "fixed", "hand", "camera_link", xyz="0.03 0 0",
           rpy="-1.5707963267948966 0 -1.5707963267948966"),
    '</robot>',
])

ARM = ("shoulder", "elbow", "slide", "wrist")

_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
_STL = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid t\n")


@pytest.fixture(scope="module")
def toy_files(tmp_path_factory):
    root = tmp_path_factory.mktemp("toybot")
    (root / "robot" / "meshes").mkdir(parents=True)
    (root / "robot" / "meshes" / "base.obj").write_text(_OBJ)
    (root / "robot" / "textures").mkdir()
    (root / "robot" / "textures" / "grey.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (root / "toy_pkg" / "meshes").mkdir(parents=True)
    (root / "toy_pkg" / "meshes" / "base_collision.stl").write_text(_STL)
    urdf = root / "robot" / "toybot.urdf"
    urdf.write_text(TOYBOT)
    return urdf, {"toy_pkg": root / "toy_pkg"}


@pytest.fixture(scope="module")
def toy(toy_files):
    urdf, packages = toy_files
    return ReadUrdfDescription(urdf, package_paths=packages)


def _Plant(text=None, path=None, packages=None, planar_root=None, weld_root=None,
           scene_graph=False):
    """A continuous MultibodyPlant of a URDF file or string; the root link attached to the
    world by a PlanarJoint named "planar_base" or welded at a pose (default: floating)."""
    if scene_graph:
        plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    else:
        plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    if packages is not None:
        parser.package_map().AddMap(MakePackageMap(packages))
    if text is None:
        parser.AddModels(str(path))
    else:
        parser.AddModelsFromString(text, "urdf")
    if planar_root is not None:
        plant.AddJoint(PlanarJoint("planar_base", plant.world_frame(),
                                   plant.GetBodyByName(planar_root).body_frame()))
    if weld_root is not None:
        name, X_WR = weld_root
        plant.WeldFrames(plant.world_frame(), plant.GetBodyByName(name).body_frame(), X_WR)
    plant.Finalize()
    return plant


def _SetJoints(plant, context, values):
    q = plant.GetPositions(context).copy()
    for name, value in values.items():
        joint = plant.GetJointByName(name)
        q[joint.position_start():joint.position_start() + joint.num_positions()] = value
    plant.SetPositions(context, q)


def _RandomArm(rng, names):
    return {n: rng.uniform(-math.pi, math.pi) if n != "slide" and "torso" not in n
            else rng.uniform(0.0, 0.3) for n in names}


def _AssertChainEqualsPlanarPlant(chain, plant, frame_name, arm, seed):
    """FK and J of ``frame_name`` from ``chain`` (x, y, φ, then ``arm``) equal Drake's
    ``plant`` (the root on the PlanarJoint "planar_base") at 200 random configurations, and
    the PlanarJoint's v is q̇ (its kQDot and kV Jacobians agree); returns the (q, X_WF)
    samples."""
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(frame_name)
    W = plant.world_frame()
    cols = [plant.GetJointByName("planar_base").velocity_start() + i for i in range(3)]
    cols += [plant.GetJointByName(n).velocity_start() for n in arm]
    rng = np.random.default_rng(seed)
    err_X = err_J = err_v = 0.0
    samples = []
    for _ in range(200):
        values = _RandomArm(rng, arm)
        base = [rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)]
        _SetJoints(plant, context, {"planar_base": base} | values)
        q = np.array(base + [values[n] for n in arm])
        X = frame.CalcPoseInWorld(context).GetAsMatrix4()
        samples.append((q, X))
        err_X = max(err_X, np.max(np.abs(chain.CalcFramePose(q).GetAsMatrix4() - X)))
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, frame,
                                              np.zeros(3), W, W)
        Jv = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                               np.zeros(3), W, W)
        err_J = max(err_J, np.max(np.abs(chain.CalcJacobian(q) - J[:, cols])))
        err_v = max(err_v, np.max(np.abs(J - Jv)))
    assert err_X < TOL and err_J < TOL and err_v == 0.0
    return samples


def _LinkPoseGap(links, original, c_o, modified, c_m):
    """The largest entry of X_WL(original) − X_WL(modified) over the links."""
    return max(np.max(np.abs(original.GetBodyByName(name).EvalPoseInWorld(c_o).GetAsMatrix4()
                             - modified.GetBodyByName(name).EvalPoseInWorld(c_m).GetAsMatrix4()))
               for name in links)


# ---- the description ---------------------------------------------------------------------
def test_links_joints_and_tree_are_read(toy, toy_files):
    urdf, packages = toy_files
    assert toy.name == "toybot" and toy.path == urdf.resolve()
    assert len(toy.links) == 15 and len(toy.joints) == 14
    assert toy.root_link == "base_footprint"
    assert toy.ParentJoint("base_footprint") is None
    assert toy.ParentJoint("hand").name == "wrist"
    assert [j.name for j in toy.ChildJoints("hand")] == [
        "tool_joint", "finger_left", "finger_right", "camera_joint"]
    assert toy.total_mass() == pytest.approx(10 + 0.5 + 0.5 + 0.1 + 0.3 + 4 + 0.4 + 0.05
                                             + 0.02 + 0.02 + 0.01, abs=1e-12)
    assert toy.packages == {"toy_pkg": str(Path(packages["toy_pkg"]).resolve())}
    base = toy.links["base_link"]
    assert base.mass == 10.0 and base.has_inertial
    assert not toy.links["base_footprint"].has_inertial and toy.links["base_footprint"].mass == 0
    box, mesh = base.collisions
    assert box.kind == "box" and box.size == (0.4, 0.3, 0.2) and box.name == "body"
    np.testing.assert_array_equal(box.X_LG.translation(), [0, 0, 0.1])
    assert mesh.kind == "mesh" and mesh.filename.startswith("package://toy_pkg/")
    assert mesh.resolved_path == str(Path(packages["toy_pkg"]).resolve()
                                     / "meshes" / "base_collision.stl")
    (visual,) = base.visuals
    assert visual.resolved_path == str(urdf.parent.resolve() / "meshes" / "base.obj")
    assert visual.scale == (0.001, 0.001, 0.001)
    wheel = toy.links["wheel_left_link"].collisions[0]
    assert (wheel.kind, wheel.radius, wheel.length) == ("cylinder", 0.08, 0.03)
    assert toy.links["wheel_right_link"].collisions[0].radius == 0.08
    hand = toy.links["hand"].visuals[0]
    np.testing.assert_allclose(hand.X_LG.GetAsMatrix4(),
                               RigidTransform(RollPitchYaw(0.3, 0, 0), [0, 0, 0.02])
                               .GetAsMatrix4(), atol=0)


def test_joint_fields(toy):
    elbow = toy.joints["elbow"]
    assert (elbow.type, elbow.parent, elbow.child) == ("continuous", "upper_arm", "forearm")
    np.testing.assert_allclose(elbow.X_PJ.GetAsMatrix4(),
                               RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [0.3, 0, 0])
                               .GetAsMatrix4(), atol=0)
    assert elbow.limits is None and elbow.mimic is None and elbow.is_moving
    shoulder = toy.joints["shoulder"]
    assert shoulder.axis == (0.0, 1.0, 1.0)
    np.testing.assert_allclose(shoulder.unit_axis, [0, 1 / math.sqrt(2), 1 / math.sqrt(2)],
                               atol=1e-16)
    assert shoulder.limits.lower == -2 and shoulder.limits.upper == 2
    assert shoulder.limits.effort == 10 and shoulder.limits.velocity == 1
    slide = toy.joints["slide"].limits
    assert (slide.lower, slide.upper, slide.effort, slide.velocity) == (0, 0.1, 50, 0.2)
    wheel = toy.joints["wheel_left_joint"].limits
    assert (wheel.lower, wheel.upper, wheel.effort, wheel.velocity) == (None, None, 5, 12)
    mimic = toy.joints["finger_right"].mimic
    assert (mimic.joint, mimic.multiplier, mimic.offset) == ("finger_left", -1.0, 0.001)
    assert not toy.joints["tool_joint"].is_moving
    assert toy.joints["base_joint"].axis == (1.0, 0.0, 0.0)  # URDF's default


def test_inertia_in_the_link_frame():
    text = ('<robot name="r"><link name="a"><inertial><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 '
            '0.5"/><mass value="2"/><inertia ixx="0.5" iyy="0.6" izz="0.7" ixy="0.01" '
            'ixz="0.02" iyz="0.03"/></inertial></link></robot>')
    link = UrdfDescriptionFromString(text).links["a"]
    np.testing.assert_array_equal(link.p_LCm, [0.1, 0.2, 0.3])
    plant = _Plant(text)
    spatial = plant.GetBodyByName("a").default_spatial_inertia()
    np.testing.assert_allclose(spatial.get_com(), link.p_LCm, atol=1e-15)
    I_Bo = spatial.CalcRotationalInertia().CopyToFullMatrix3()  # about the body origin
    p = link.p_LCm
    I_Cm = I_Bo - 2.0 * (np.dot(p, p) * np.eye(3) - np.outer(p, p))
    np.testing.assert_allclose(link.I_Cm_L, I_Cm, atol=1e-14)


def test_the_description_is_immutable(toy):
    with pytest.raises(dataclasses.FrozenInstanceError):
        toy.root_link = "base_link"
    with pytest.raises(TypeError):
        toy.links["x"] = toy.links["hand"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        toy.joints["elbow"].type = "fixed"
    X = toy.joints["elbow"].X_PJ
    X.set_translation([1.0, 2.0, 3.0])
    assert toy.joints["elbow"].X_PJ.translation()[0] == 0.3


# ---- the chain ---------------------------------------------------------------------------------
def test_chain_path_and_joint_chain(toy):
    path = ChainPath(toy, "tool_link")
    assert [j.name for j in path] == ["base_joint", "arm_mount", *ARM, "tool_joint"]
    chain, names = ChainToJointChain(toy, path)
    assert names == ARM == chain.joint_names()
    assert chain.joint_kinds() == ("revolute", "revolute", "prismatic", "revolute")
    assert ChainToJointChain(toy, "tool_link")[1] == names
    assert ChainToJointChain(toy, [j.name for j in path])[1] == names


def test_joint_chain_equals_drake_with_a_planar_base(toy, toy_files):
    """FK and J of the tool link from the JointChain (planar base joints x, y, φ, then the URDF
    chain) equal Drake's plant of the file with the root on a PlanarJoint, at 200 random
    configurations; the PlanarJoint's v is q̇ (the kQDot and kV Jacobians agree)."""
    urdf, packages = toy_files
    chain, names = ChainToJointChain(toy, "tool_link", base_joints=PlanarBaseJoints())
    assert names == ("x", "y", "phi", *ARM)
    plant = _Plant(path=urdf, packages=packages, planar_root="base_footprint")
    _AssertChainEqualsPlanarPlant(chain, plant, "tool_link", ARM, seed=0)


def test_joint_chain_equals_drake_with_the_root_welded(toy, toy_files):
    urdf, packages = toy_files
    rng = np.random.default_rng(1)
    for _ in range(3):
        X_WR = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        chain, _ = ChainToJointChain(toy, "tool_link", X_W0=X_WR)
        plant = _Plant(path=urdf, packages=packages, weld_root=("base_footprint", X_WR))
        context = plant.CreateDefaultContext()
        for _ in range(20):
            arm = _RandomArm(rng, ARM)
            _SetJoints(plant, context, arm)
            X = plant.GetFrameByName("tool_link").CalcPoseInWorld(context).GetAsMatrix4()
            q = np.array([arm[n] for n in ARM])
            assert np.max(np.abs(chain.CalcFramePose(q).GetAsMatrix4() - X)) < TOL


def test_locked_joints_on_the_chain_fold_into_the_next_transform(toy, toy_files):
    urdf, packages = toy_files
    locked = {"elbow": 0.4, "slide": 0.07, "head_pan": 1.0}
    chain, names = ChainToJointChain(toy, "tool_link", locked_joints=locked)
    assert names == ("shoulder", "wrist")
    plant = _Plant(path=urdf, packages=packages, weld_root=("base_footprint", RigidTransform()))
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 2)
        _SetJoints(plant, context, {"elbow": 0.4, "slide": 0.07, "shoulder": q[0], "wrist": q[1]})
        X = plant.GetFrameByName("tool_link").CalcPoseInWorld(context).GetAsMatrix4()
        assert np.max(np.abs(chain.CalcFramePose(q).GetAsMatrix4() - X)) < TOL


def test_a_model_on_the_urdf_chain_is_a_mobile_manipulator(toy):
    chain, _ = ChainToJointChain(toy, "tool_link", base_joints=PlanarBaseJoints())
    model = MobileManipulatorModel(chain, DifferentialDriveBase(), task="position")
    assert model.num_positions() == 7 and model.num_actuators() == 6


# ---- the welded URDF ---------------------------------------------------------------------------
def test_welded_values(toy):
    path = ChainPath(toy, "tool_link")
    values = WeldedValues(toy, path, {"head_pan": 0.3, "wrist": -0.5, "finger_left": 0.02})
    assert values == {"head_pan": 0.3, "wrist": -0.5, "finger_left": 0.02,
                      "wheel_left_joint": 0.0, "wheel_right_joint": 0.0, "caster_joint": 0.0,
                      "finger_right": -0.02 + 0.001}
    assert WeldedValues(toy, None, {"finger_left": 0.01}) == {
        "finger_left": 0.01, "finger_right": -1 * 0.01 + 0.001}
    assert WeldedValues(toy) == {}


def test_welded_urdf_gives_drakes_link_poses_of_the_original(toy, toy_files):
    """Drake's plant of the original file with the welded joints at their values places every
    link where the plant of the welded string does, the other joints random; the string needs
    no package map, welded joints lose their mimic, and their transmissions go."""
    urdf, packages = toy_files
    path = ChainPath(toy, "tool_link")
    locked = {"head_pan": 0.3, "wrist": -0.5, "finger_left": 0.02, "wheel_left_joint": 2.0}
    text = WeldedUrdfString(toy, path, locked)
    welded = WeldedValues(toy, path, locked)
    xml = ET.fromstring(text)
    for joint in xml.findall("joint"):
        if joint.get("name") in welded:
            assert joint.get("type") == "fixed"
            assert joint.find("mimic") is None and joint.find("limit") is None
    assert xml.find("transmission") is None
    for element in list(xml.iter("mesh")) + list(xml.iter("texture")):
        uri = element.get("filename")
        assert uri.startswith("file:///") and Path(uri[len("file://"):]).is_file(), uri
    reread = UrdfDescriptionFromString(text)
    assert {j.name for j in reread.moving_joints()} == set(ARM) - {"wrist"}

    original = _Plant(path=urdf, packages=packages)
    modified = _Plant(text)  # no package map needed
    assert modified.num_positions() == original.num_positions() - len(welded)
    c_o, c_m = original.CreateDefaultContext(), modified.CreateDefaultContext()
    rng = np.random.default_rng(3)
    err = 0.0
    for _ in range(50):
        free = _RandomArm(rng, ("shoulder", "elbow", "slide"))
        X_WR = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        for plant, context, values in ((original, c_o, free | welded), (modified, c_m, free)):
            _SetJoints(plant, context, values)
            plant.SetFreeBodyPose(context, plant.GetBodyByName("base_footprint"), X_WR)
        err = max(err, _LinkPoseGap(toy.links, original, c_o, modified, c_m))
    assert err < TOL


def test_unsupported_collision_meshes_can_be_dropped_for_scene_graph(toy):
    text = WeldedUrdfString(toy, "tool_link")
    with pytest.raises(RuntimeError, match="unsupported extension '.stl'"):
        _Plant(text, scene_graph=True)
    text = WeldedUrdfString(toy, "tool_link", drop_unsupported_collision_meshes=True)
    plant = _Plant(text, scene_graph=True)
    assert plant.num_bodies() == len(toy.links) + 1
    assert "base_collision.stl" not in text and "base.obj" in text


# ---- differential-drive wheels -----------------------------------------------------------------
def test_differential_drive_wheels(toy):
    wheels = ReadDifferentialDriveWheels(toy, "wheel_left_joint", "wheel_right_joint")
    assert wheels.radius == 0.08
    assert wheels.track == pytest.approx(0.4, abs=1e-15)
    assert wheels.reference_offset == pytest.approx(0.1, abs=1e-15)
    assert wheels.axle_height == pytest.approx(0.08, abs=1e-15)
    np.testing.assert_allclose(wheels.p_RA, [-0.1, 0, 0.08], atol=1e-15)
    assert (wheels.effort_limit, wheels.velocity_limit) == (4.0, 12.0)
    assert ReadDifferentialDriveWheels(toy, "wheel_left_joint", "wheel_right_joint",
                                       radius=0.1).radius == 0.1


def _WheelBot(left="0 0.2 0", right="0 -0.2 0", right_rpy="-1.5707963267948966 0 0",
              right_kind="continuous", cylinder_rpy="0 0 0", mount="fixed"):
    wheel = ('<collision><origin rpy="{rpy}"/><geometry><cylinder radius="0.1" length="0.02"/>'
             '</geometry></collision>')
    return "\n".join([
        '<robot name="w">', '<link name="root"/>', _Link("body"),
        _Joint("mount", mount, "root", "body", axis="0 0 1"),
        _Link("left", 1.0, wheel.format(rpy=cylinder_rpy)),
        _Joint("wheel_l", "continuous", "body", "left", xyz=left,
               rpy="-1.5707963267948966 0 0", axis="0 0 1"),
        _Link("right", 1.0, wheel.format(rpy="0 0 0")),
        _Joint("wheel_r", right_kind, "body", "right", xyz=right, rpy=right_rpy, axis="0 0 1",
               extra=_LIMIT if right_kind != "continuous" else ""),
        '</robot>'])


@pytest.mark.parametrize("kwargs, match", [
    (dict(right="0.05 -0.2 0"), r"wheel joints 'wheel_l' and 'wheel_r' are not coaxial: their "
                                r"origins .* are 0.05 m off"),
    (dict(right_rpy="-1.5707963267948966 0 0.2"),
     r"wheel joints 'wheel_l' and 'wheel_r' are not coaxial: their axes"),
    (dict(left="0 -0.2 0", right="0 0.2 0"), r"left wheel joint 'wheel_l' is at y = -0.2 m, not "
                                             r"to the left"),
    (dict(left="0 0.3 0", right="0 -0.2 0"), "axle midpoint .* is 0.05 m to the side"),
    (dict(right_kind="prismatic"), "right wheel joint 'wheel_r' is prismatic"),
    (dict(cylinder_rpy="0 1.5707963267948966 0"), "collision cylinder of wheel link 'left' "
                                                  "lies along"),
    (dict(mount="revolute"), "wheel joint 'wheel_l' must hang from the root link 'root' through "
                             "fixed joints; joint 'mount' above it is revolute"),
])
def test_bad_wheels_are_refused_naming_the_joints(kwargs, match):
    description = UrdfDescriptionFromString(_WheelBot(**kwargs))
    with pytest.raises(ValueError, match=match):
        ReadDifferentialDriveWheels(description, "wheel_l", "wheel_r")


def test_bad_wheel_arguments(toy):
    with pytest.raises(ValueError, match="left wheel joint 'wheel_lef' is not a joint .* close "
                                         "names: \\['wheel_left_joint'"):
        ReadDifferentialDriveWheels(toy, "wheel_lef", "wheel_right_joint")
    with pytest.raises(ValueError, match="must differ"):
        ReadDifferentialDriveWheels(toy, "wheel_left_joint", "wheel_left_joint")
    with pytest.raises(ValueError, match="radius must be a finite length > 0"):
        ReadDifferentialDriveWheels(toy, "wheel_left_joint", "wheel_right_joint", radius=-1)
    no_geometry = UrdfDescriptionFromString(_WheelBot().replace(
        '<collision><origin rpy="0 0 0"/><geometry><cylinder radius="0.1" length="0.02"/>'
        '</geometry></collision>', "", 1))
    with pytest.raises(ValueError, match="wheel link 'left' .* has no collision cylinder or "
                                         "sphere to take the wheel radius from; pass radius="):
        ReadDifferentialDriveWheels(no_geometry, "wheel_l", "wheel_r")


# ---- bad URDFs -----------------------------------------------------------------------------------
def _Robot(*parts):
    return "\n".join(['<robot name="bad">', *parts, '</robot>'])


_AB = [_Link("a"), _Link("b"), _Joint("j", "revolute", "a", "b", axis="0 0 1", extra=_LIMIT)]


@pytest.mark.parametrize("text, match", [
    (_Robot(_Link("a"), "<link name='b'>", "</robot>"),
     r"bad.urdf:4: malformed XML: mismatched tag"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "fixed", "bb", "b")),
     r"bad.urdf:4: joint 'j' names an unknown parent link 'bb'; close names: \['b'"),
    (_Robot(_Link("a"), _Link("b"), _Link("c"), _Joint("j", "fixed", "a", "b")),
     r"several root links \['a', 'c'\]"),
    (_Robot(_Link("a"), _Link("b"), _Link("c"), _Joint("j1", "fixed", "a", "b"),
            _Joint("j2", "fixed", "a", "c"), _Joint("j3", "fixed", "b", "c")),
     r"bad.urdf:7: link 'c' is the child of two joints, 'j2' and 'j3': that closes a "
     r"kinematic loop"),
    (_Robot(_Link("a"), _Link("b"), _Link("c"), _Joint("j1", "fixed", "b", "c"),
            _Joint("j2", "fixed", "c", "b")),
     r"the links \['b', 'c'\] form a closed chain .* not connected to the root link 'a'"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j1", "fixed", "a", "b"),
            _Joint("j2", "fixed", "b", "a")), "every link is some joint's child"),
    (_Robot(*_AB, _Link("a")), r"bad.urdf:5: link name 'a' appears twice"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "ball", "a", "b")),
     r"bad.urdf:4: joint 'j' has unknown type 'ball'"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "revolute", "a", "b", axis="0 0 0")),
     r"joint 'j' \(revolute\) has a zero axis"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "fixed", "a", "b", xyz="1 2")),
     r"bad.urdf:4: joint 'j' <origin>: xyz='1 2' must be 3 finite numbers"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "fixed", "a", "b", rpy="0 nan 0")),
     r"rpy='0 nan 0' must be 3 finite numbers"),
    (_Robot(*_AB, _Link("c"), _Joint("k", "revolute", "a", "c", axis="0 0 1",
                                     extra='<mimic joint="jj"/>')),
     r"joint 'k' mimics an unknown joint 'jj'; close names: \['j'"),
    (_Robot('<xacro:include filename="arm.xacro"/>', *_AB), "is a xacro macro"),
    (_Robot(_Link("a"), _Link("b"), _Joint("j", "revolute", "a", "b", axis="0 0 1",
                                           extra='<limit lower="1" upper="-1"/>')),
     "lower limit 1.0 > upper -1.0"),
    (_Robot('<link name="a"><inertial><mass value="-1"/></inertial></link>'),
     "link 'a' has a negative mass"),
    (_Robot(_Link("a"), _Link("b"), '<joint name="j" type="fixed"><child link="b"/></joint>'),
     r"joint 'j' needs <parent link=\"...\"/>"),
    ('<sdf version="1.7"><model name="m"/></sdf>', "the root element is <sdf>"),
    (_Robot(_Link("a", 1.0, '<visual><geometry><mesh filename="package://nopkg/m.obj"/>'
                            '</geometry></visual>')),
     r"bad.urdf:2: cannot resolve 'package://nopkg/m.obj': unknown package 'nopkg' \(file "
     r".*bad.urdf\)"),
    (_Robot(_Link("a", 1.0, '<visual><geometry><mesh filename="http://x.org/m.obj"/>'
                            '</geometry></visual>')), "only package://, model://, file://"),
    (_Robot(_Link("a", 1.0, '<visual><geometry></geometry></visual>')),
     "link 'a' <visual> must hold one <geometry> with one shape; got 0"),
])
def test_bad_urdfs_are_refused_naming_file_and_line(tmp_path, text, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        ReadUrdfDescription(path)


def test_missing_file_and_bad_package_paths(tmp_path):
    with pytest.raises(ValueError, match="URDF file .*nothing.urdf' does not exist"):
        ReadUrdfDescription(tmp_path / "nothing.urdf")
    with pytest.raises(ValueError, match="the folder .* given for package 'p' does not exist"):
        MakePackageMap({"p": tmp_path / "missing"})
    with pytest.raises(ValueError, match="package 'drake' cannot be mapped"):
        MakePackageMap({"drake": tmp_path})
    with pytest.raises(ValueError, match="unknown package 'nopkg'; known packages: .*'drake'"):
        ResolvePackageUri("package://nopkg/a.urdf")


def _ChainBot(kind="revolute", extra=""):
    return UrdfDescriptionFromString(_Robot(
        _Link("root"), _Link("a"), _Link("b"), _Link("tool"),
        _Joint("j1", "revolute", "root", "a", axis="0 0 1", extra=_LIMIT),
        _Joint("j2", kind, "a", "b", axis="0 0 1", extra=extra),
        _Joint("j3", "fixed", "b", "tool")))


def test_bad_chains_are_refused():
    with pytest.raises(ValueError, match=r"unknown end effector 'tol'.* close names: \['tool'\]"):
        ChainPath(_ChainBot(), "tol")
    with pytest.raises(ValueError, match="joint 'j2' on the chain from 'root' to 'tool' is "
                                         "floating"):
        ChainPath(_ChainBot("floating"), "tool")
    with pytest.raises(ValueError, match="joint 'j2' on the chain .* is planar"):
        ChainPath(_ChainBot("planar"), "tool")
    with pytest.raises(ValueError, match="joint 'j2' on the chain .* mimics joint 'j1'"):
        ChainPath(_ChainBot(extra=_LIMIT + '<mimic joint="j1"/>'), "tool")
    # Off the chain, floating, planar and mimic joints are fine.
    assert [j.name for j in ChainPath(_ChainBot("floating"), "a")] == ["j1"]
    description = _ChainBot()
    with pytest.raises(ValueError, match="locked joint 'j3' is fixed"):
        ChainToJointChain(description, "tool", locked_joints={"j3": 0.0})
    with pytest.raises(ValueError, match="locked joint 'j9' is not a joint"):
        ChainToJointChain(description, "tool", locked_joints={"j9": 0.0})
    with pytest.raises(ValueError, match="locked joint 'j1' needs a finite value"):
        ChainToJointChain(description, "tool", locked_joints={"j1": math.nan})
    with pytest.raises(ValueError, match="has no moving joint"):
        ChainToJointChain(description, "tool", locked_joints={"j1": 0.0, "j2": 0.0})
    with pytest.raises(ValueError, match="the path is broken: joint 'j3' hangs from 'b', not "
                                         "from 'a'"):
        ChainToJointChain(description, ["j1", "j3"])
    with pytest.raises(ValueError, match="must start at the root link 'root'"):
        ChainToJointChain(description, ["j2", "j3"])
    with pytest.raises(ValueError, match="joint name 'j1' appears twice"):
        ChainToJointChain(description, "tool", base_joints=PlanarBaseJoints(("x", "y", "j1")))
    with pytest.raises(ValueError, match="angle_snap must be a tolerance"):
        ChainToJointChain(description, "tool", angle_snap=0.1)


# ---- the real robot: PAL's TIAGo (no hand) from example-robot-data ---------------------------
TIAGO_URI = "package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf"
TIAGO_ARM = ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8))
TIAGO_LOCKED = {"head_1_joint": 0.0, "head_2_joint": 0.0}


@pytest.fixture(scope="module")
def tiago():
    return ReadUrdfDescription(ResolvePackageUri(TIAGO_URI))


def test_tiago_description(tiago):
    assert tiago.name == "tiago"
    assert (len(tiago.links), len(tiago.joints)) == (38, 37)
    assert tiago.root_link == "base_footprint"
    assert tiago.total_mass() == pytest.approx(64.961867, abs=1e-6)
    assert tiago.links["base_link"].mass == 28.26649
    assert set(tiago.packages) == {"example-robot-data"}
    types = [j.type for j in tiago.joints.values()]
    assert (types.count("fixed"), types.count("revolute"), types.count("continuous"),
            types.count("prismatic")) == (25, 9, 2, 1)
    # Casters, head and sensors hang off the chain.
    assert tiago.ParentJoint("caster_front_left_2_link").type == "fixed"
    assert tiago.ParentJoint("xtion_rgb_optical_frame").parent == "xtion_rgb_frame"
    assert all(j.mimic is None for j in tiago.joints.values())
    for link in tiago.links.values():
        for geometry in link.visuals + link.collisions:
            if geometry.kind == "mesh":
                assert Path(geometry.resolved_path).is_file(), geometry


def test_tiago_chain_and_limits(tiago):
    path = ChainPath(tiago, "arm_tool_link")
    assert [j.name for j in path if j.is_moving] == list(TIAGO_ARM)
    assert [j.name for j in path if not j.is_moving] == [
        "base_footprint_joint", "torso_fixed_joint", "arm_tool_joint"]
    torso = tiago.joints["torso_lift_joint"].limits
    assert (torso.lower, torso.upper, torso.effort, torso.velocity) == (0.0, 0.35, 2000.0, 0.07)
    arm1 = tiago.joints["arm_1_joint"].limits
    assert (arm1.lower, arm1.upper, arm1.effort, arm1.velocity) == (0.0, 2.74889357189, 39.0, 2.7)
    arm7 = tiago.joints["arm_7_joint"].limits
    assert (arm7.lower, arm7.upper, arm7.effort, arm7.velocity) == (
        -2.09439510239, 2.09439510239, 6.6, 1.76)


def test_tiago_wheels(tiago):
    wheels = ReadDifferentialDriveWheels(tiago, "wheel_left_joint", "wheel_right_joint")
    assert wheels.radius == 0.0985
    assert wheels.track == pytest.approx(0.4044, abs=1e-15)
    assert wheels.reference_offset == 0.0 and wheels.axle_height == pytest.approx(0.0985)
    assert wheels.effort_limit == 6.0 and wheels.velocity_limit == 10.152284264


def test_tiago_joint_chain_equals_drake(tiago):
    """The welded TIAGo (head locked at 0, wheels welded; the casters are fixed in the file)
    loads in Drake; FK and J of arm_tool_link from the JointChain (x, y, φ, torso, arm 1-7)
    equal Drake's plant with base_footprint on a PlanarJoint at 200 random configurations,
    and with base_footprint welded at the same planar pose at a few."""
    path = ChainPath(tiago, "arm_tool_link")
    chain, names = ChainToJointChain(tiago, path, TIAGO_LOCKED, base_joints=PlanarBaseJoints())
    assert names == ("x", "y", "phi") + TIAGO_ARM
    text = WeldedUrdfString(tiago, path, TIAGO_LOCKED)
    assert set(WeldedValues(tiago, path, TIAGO_LOCKED)) == {
        "head_1_joint", "head_2_joint", "wheel_left_joint", "wheel_right_joint"}
    plant = _Plant(text, planar_root="base_footprint")
    assert plant.num_positions() == 3 + len(TIAGO_ARM)
    samples = _AssertChainEqualsPlanarPlant(chain, plant, "arm_tool_link", TIAGO_ARM, seed=4)
    for q, X in samples[:4]:
        X_WR = RigidTransform(RollPitchYaw(0, 0, q[2]), [q[0], q[1], 0.0])
        welded = _Plant(text, weld_root=("base_footprint", X_WR))
        c = welded.CreateDefaultContext()
        _SetJoints(welded, c, dict(zip(TIAGO_ARM, q[3:])))
        X_w = welded.GetFrameByName("arm_tool_link").CalcPoseInWorld(c).GetAsMatrix4()
        assert np.max(np.abs(X_w - X)) < TOL


def test_tiago_welded_urdf_gives_the_original_link_poses(tiago):
    path = ChainPath(tiago, "arm_tool_link")
    locked = {"head_1_joint": 0.3, "head_2_joint": -0.2, "wheel_left_joint": 0.4,
              "wheel_right_joint": 1.0}
    original = _Plant(path=ResolvePackageUri(TIAGO_URI), packages={})
    modified = _Plant(WeldedUrdfString(tiago, path, locked))
    c_o, c_m = original.CreateDefaultContext(), modified.CreateDefaultContext()
    rng = np.random.default_rng(5)
    err = 0.0
    for _ in range(20):
        arm = _RandomArm(rng, TIAGO_ARM)
        _SetJoints(original, c_o, arm | locked)
        _SetJoints(modified, c_m, arm)
        err = max(err, _LinkPoseGap(tiago.links, original, c_o, modified, c_m))
    assert err < TOL


def test_tiago_angle_snap_makes_the_rotations_exact(tiago):
    """TIAGo writes π/2 as 1.57079632679 (4.9e-12 off): with angle_snap = 1e-10 every X_PJ
    rotation entry of the chain is exactly 0 or ±1, and FK moves by less than 1e-10 m."""
    exact, _ = ChainToJointChain(tiago, "arm_tool_link", base_joints=PlanarBaseJoints())
    snapped, _ = ChainToJointChain(tiago, "arm_tool_link", base_joints=PlanarBaseJoints(),
                                   angle_snap=1e-10)
    entries = np.concatenate([j.X_PJ.rotation().matrix().ravel() for j in exact.joints])
    assert np.any((np.abs(entries) > 1e-13) & (np.abs(entries) < 1e-10))
    for joint in snapped.joints:
        R = joint.X_PJ.rotation().matrix()
        assert np.all((np.abs(R) < 1e-15) | (np.abs(np.abs(R) - 1) < 1e-15)), joint
    rng = np.random.default_rng(6)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, exact.num_joints())
        diff = exact.CalcFramePose(q).GetAsMatrix4() - snapped.CalcFramePose(q).GetAsMatrix4()
        assert 0.0 < np.max(np.abs(diff)) < 1e-10


def test_tiago_mobile_manipulator_model(tiago):
    """A MobileManipulatorModel on TIAGo's chain with the wheels' reference offset."""
    chain, _ = ChainToJointChain(tiago, "arm_tool_link", TIAGO_LOCKED,
                                 base_joints=PlanarBaseJoints())
    wheels = ReadDifferentialDriveWheels(tiago, "wheel_left_joint", "wheel_right_joint")
    model = MobileManipulatorModel(chain, DifferentialDriveBase(wheels.reference_offset),
                                   task="pose", name="TIAGo")
    assert (model.num_positions(), model.num_actuators()) == (11, 10)
    assert isinstance(model.chain, JointChain)
