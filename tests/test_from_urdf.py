"""FromUrdf: wheeled mobile manipulators from their URDF. Robots: the TIAGo preset (PAL's URDF
from example-robot-data), the Ridgeback + UR5 preset (a URDF the project composes), and cartbot
(tests/cartbot.py: a 3-link arm with a gripper whose second finger is a mimic joint, on a
differential drive with a caster).

References: Drake's MultibodyPlant of the same URDF (FK and J of the end effector at 200 random
configurations, ``CheckAgainstMultibodyPlant``), AutoDiffXd and central differences of the
model's FK, the KKT form of eq. 7, energy (kinetic + potential) along the dynamics, and Drake's
separate D, C q̇ and g. Tolerances are those of mm_drake.analysis.verification (1e-12 for two
exact formulas on quantities of order 1, 1e-8 for differences with h = 1e-6), and here:
TOL = 1e-12 for round-off on lengths < 2 m and masses < 200 kg relative to their size.
"""

import math
import struct

import numpy as np
import pytest
from cartbot import ARM, WHEELS, CartbotUrdf, Joint
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.geometry import Mesh, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from mm_drake.analysis import verification as V
from mm_drake.description.edit import WeldedValues
from mm_drake.description.packages import ResolvePackageUri
from mm_drake.description.read import ReadUrdfDescription
from mm_drake.description.wheels import ReadDifferentialDriveWheels
from mm_drake.dynamics.mass_properties import ValidateUrdfStringMassProperties
from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.reduced import ReducedDynamics
from mm_drake.kinematics.bases import DifferentialDriveBase, OmnidirectionalBase
from mm_drake.robots import (
    PRESETS,
    FromUrdf,
    PioneerCyton5Dof,
    RidgebackUr5,
    Tiago,
    UrdfRobot,
    from_urdf,
)
from mm_drake.robots.meshes import ReadStl, StlToObj
from mm_drake.robots.ridgeback_ur5 import RIDGEBACK_UR5_URDF
from mm_drake.robots.tiago import TIAGO_ARM_JOINTS

TOL = 1e-12


# ---- the robots ---------------------------------------------------------------------------------
def _WriteCartbot(folder, name="cartbot.urdf", **changes):
    path = folder / name
    path.write_text(CartbotUrdf(**changes))
    return path


@pytest.fixture(scope="module")
def cartbot_file(tmp_path_factory):
    return _WriteCartbot(tmp_path_factory.mktemp("cartbot"))


def _Cartbot(path, **kwargs):
    options = dict(base="differential_drive", end_effector="tool_link", task="position",
                   wheel_joints=WHEELS, name="cartbot")
    options.update(kwargs)
    return FromUrdf(path, **options)


@pytest.fixture(scope="module")
def cartbot(cartbot_file):
    return _Cartbot(cartbot_file)


ROBOTS = ("cartbot", "tiago", "ridgeback")


@pytest.fixture(scope="module", params=ROBOTS)
def any_robot(request):
    return request.getfixturevalue(request.param)


def test_coordinates_and_names(cartbot, tiago, ridgeback):
    assert isinstance(tiago, UrdfRobot) and tiago.name == "TIAGo"
    m = tiago.model
    assert m.position_names() == ("x", "y", "phi") + TIAGO_ARM_JOINTS
    assert m.actuator_velocity_names() == ("v", "phidot") + tuple(
        f"{j}dot" for j in TIAGO_ARM_JOINTS)
    assert (m.num_positions(), m.num_constraints(), m.num_actuators(),
            m.num_task_coordinates()) == (11, 1, 10, 6)
    assert m.task.name == "pose_so3" and tiago.end_effector == "arm_tool_link"
    m = ridgeback.model
    arm = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
           "wrist_2_joint", "wrist_3_joint")
    assert m.position_names() == ("x", "y", "phi") + arm
    assert m.actuator_velocity_names()[:3] == ("vx_B", "vy_B", "phidot")
    assert isinstance(m.base, OmnidirectionalBase)
    assert (m.num_positions(), m.num_constraints(), m.num_actuators()) == (9, 0, 9)
    assert cartbot.model.position_names() == ("x", "y", "phi") + ARM
    # The plant's coordinates: the planar joint's three, then the chain's joints.
    mb = tiago.MakeMultibodyDynamics()
    assert mb.joint_names == ("planar_base_x", "planar_base_y", "planar_base_theta") + \
        TIAGO_ARM_JOINTS
    assert mb.plant.num_positions() == 11


def test_presets_are_registered():
    assert PRESETS["pioneer"] is PRESETS["pioneer_cyton_5dof"] is PioneerCyton5Dof
    assert PRESETS["tiago"] is Tiago and PRESETS["ridgeback_ur5"] is RidgebackUr5


# ---- kinematics against Drake, AutoDiffXd, finite differences ------------------------------------
def test_end_effector_pose_and_jacobian_equal_drakes_plant(any_robot):
    for result in V.CheckAgainstMultibodyPlant(any_robot, num=200):
        assert result.samples == 200
        assert result.passed and result.max_error < 1e-12, result


def test_jacobian_against_autodiff_and_finite_differences(any_robot):
    model = any_robot.model
    for result in (V.CheckJacobianAgainstAutoDiff(model, 30),
                   V.CheckJacobianAgainstFiniteDifferences(model, 10),
                   V.CheckBEqualsJrS(model, 30), V.CheckBdotEtaAgainstAutoDiff(model, 30),
                   V.CheckCompiledAgainstGeneric(model, 30)):
        assert result.passed, result


def test_constraints_annihilate_s(any_robot):
    annihilation, rank = V.CheckConstraintAnnihilation(any_robot.model, 200)
    assert annihilation.passed and rank.passed, (annihilation, rank)


def test_planar_joint_conventions(tiago):
    """Drake's PlanarJoint from the world to the root link: q = (x, y, θ) of the root link's
    origin on the floor (z = 0) and its turn about z, q̇ = v (kQDot = kV), the same X_WR as the
    model's first three joints."""
    mb = tiago.MakeMultibodyDynamics()
    plant = mb.plant
    context = plant.CreateDefaultContext()
    root = plant.GetBodyByName("base_footprint")
    frame, world = root.body_frame(), plant.world_frame()
    rng = np.random.default_rng(11)
    for q in V.RandomConfigurations(tiago.model, 30, seed=12):
        x_plant = np.zeros(2 * mb.num_positions())
        x_plant[:11][list(mb.position_order)] = q
        x_plant[11:][list(mb.position_order)] = rng.uniform(-1, 1, 11)
        plant.SetPositionsAndVelocities(context, x_plant)
        X_WR = root.EvalPoseInWorld(context).GetAsMatrix4()
        expected = RigidTransform(RollPitchYaw(0, 0, q[2]), [q[0], q[1], 0.0]).GetAsMatrix4()
        assert np.max(np.abs(X_WR - expected)) < TOL
        X_model = tiago.model.CalcFramePose(q, 3).GetAsMatrix4()
        assert np.max(np.abs(X_WR - X_model)) < TOL
        J = [plant.CalcJacobianSpatialVelocity(context, w, frame, np.zeros(3), world, world)
             for w in (JacobianWrtVariable.kQDot, JacobianWrtVariable.kV)]
        assert np.array_equal(J[0], J[1])


# ---- dynamics ------------------------------------------------------------------------------------
def test_reduced_equals_kkt(any_robot):
    result = V.CheckReducedVsConstrained(any_robot, num=40)
    assert result.passed, result


def test_inverse_dynamics_include_gravity(any_robot):
    """D q̈ + C q̇ + g from one inverse-dynamics evaluation equals Drake's separate
    CalcMassMatrix, CalcBiasTerm and CalcGravityGeneralizedForces; g = ∂V/∂q (AutoDiffXd of
    the potential energy); and g matters for these robots (joints that move masses up and
    down). Eq. 9's τ equals (SᵀS)⁻¹ Sᵀ (D (S a + Ṡη) + C q̇ + g) from the same separate terms."""
    mb = any_robot.MakeMultibodyDynamics()
    dynamics = any_robot.MakeDynamics()
    model = any_robot.model
    n = model.num_positions()
    rng = np.random.default_rng(13)
    largest_g = 0.0
    for q in V.RandomConfigurations(model, 20, seed=14):
        qdot, qddot = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        D, Cv, g = mb.CalcDynamicsTerms(q, qdot)
        b = mb.CalcInverseDynamics(q, qdot, qddot)
        scale = max(1.0, np.max(np.abs(D @ qddot)), np.max(np.abs(g)))
        assert np.max(np.abs(b - (D @ qddot + Cv + g))) < TOL * scale
        V_ad = mb.ToAutoDiffXd().CalcPotentialEnergy(InitializeAutoDiff(q).reshape(-1))
        assert np.max(np.abs(ExtractGradient(np.array([V_ad]))[0] - g)) < TOL * scale
        largest_g = max(largest_g, np.max(np.abs(g[3:])))
        eta = rng.uniform(-1, 1, model.num_actuators())
        a = rng.uniform(-1, 1, model.num_actuators())
        S, Sdot = model.CalcS(q), model.CalcSdot(q, eta)
        D, Cv, g = mb.CalcDynamicsTerms(q, S @ eta)
        expected = np.linalg.solve(S.T @ S, S.T @ (D @ (S @ a + Sdot @ eta) + Cv + g))
        tau = dynamics.CalcInverseDynamicsTorque(q, eta, a)
        assert np.max(np.abs(tau - expected)) < 1e-10 * max(1.0, np.max(np.abs(expected)))
    assert largest_g > 1.0  # N or N m: gravity is not negligible here


def test_one_pass_inverse_dynamics_has_gravity_and_no_joint_damping(tiago, ridgeback):
    """Where gravity does work and is the plant's only force element, a float workspace computes
    b = D v̇ + C q̇ + g in one inverse-dynamics pass, gravity an applied force: it equals Drake's
    separate D, C q̇ and g, with no joint damping (TIAGo's URDF has up to 1000 N s/m on the
    torso: ~1e2 N at these rates), and the two-pass form (inverse dynamics minus τ_g) to
    round-off. The paper's robot, on which gravity does no work, has neither pass. (Drake's
    calls, rigid_body_terms="drake": the default rigid-body tree is tested against them in
    test_rigid_body.py.)"""
    assert PioneerCyton5Dof().MakeMultibodyDynamics().CreateWorkspace().gravity_forces is None
    rng = np.random.default_rng(21)
    for robot in (tiago, ridgeback):
        nominal = robot.MakeMultibodyDynamics()
        mb = MultibodyDynamics(nominal.plant, end_effector=nominal.end_effector,
                               position_order=nominal.position_order, rigid_body_terms="drake")
        ws, two_pass = mb.CreateWorkspace(), mb.CreateWorkspace()
        assert ws.gravity_forces is not None
        two_pass.gravity_forces = None
        n = mb.num_positions()
        for q in V.RandomConfigurations(robot.model, 10, seed=22):
            qdot, qddot = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
            x = [*q, *qdot]
            _, b = mb.MassMatrixAndInverseDynamics(ws, x, qddot.tolist())
            assert mb.InverseDynamics(ws, x, qddot.tolist()) == b
            D, Cv, g = mb.CalcDynamicsTerms(q, qdot)
            scale = max(1.0, np.max(np.abs(D @ qddot)), np.max(np.abs(g)))
            assert np.max(np.abs(np.array(b) - (D @ qddot + Cv + g))) < TOL * scale
            b2 = mb.InverseDynamics(two_pass, x, qddot.tolist())
            assert np.max(np.abs(np.array(b) - b2)) < TOL * scale


def test_energy_rate_with_gravity(any_robot):
    result = V.CheckEnergyRate(any_robot, num=40)
    assert result.passed, result


def test_energy_and_constraint_along_a_trajectory(any_robot):
    for result in V.CheckEnergyAndConstraintAlongTrajectory(any_robot, duration=1.0):
        assert result.passed, result


def test_generated_dynamics_equal_the_generic_ones(any_robot):
    for result in V.CheckGeneratedDynamicsAgainstGeneric(any_robot, num=30):
        if result.skipped is not None:  # lambda of a base without a constraint: none to check
            assert any_robot.model.num_constraints() == 0 and "lambda" in result.name, result
            continue
        assert result.passed and result.max_error == 0.0, result


def test_closed_loop(cartbot, any_robot):
    """The robots run in the closed loop (BuildClosedLoop: plant, controller, desired posture):
    linearized, its task eigenvalues are the roots of s² + k_d s + k_p; cartbot's simulated
    task error is eq. 10's analytic solution (TIAGo's: test_cli, through `verify`)."""
    result = V.CheckLinearizedEigenvalues(any_robot)
    assert result.passed, result
    if any_robot is cartbot:
        result = V.CheckClosedLoopAgainstEq10(cartbot, duration=1.0)
        assert result.passed, result


def test_welded_links_keep_their_inertia(any_robot):
    """Every link's mass is in the plant (welded joints included), and a push along x or y
    moves the whole robot: D[0, 0] = D[1, 1] = the URDF's total mass at every q."""
    plant = any_robot.MakeMultibodyDynamics().plant
    total = any_robot.description.total_mass()
    masses = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(
        plant.GetModelInstanceByName(any_robot.description.name)))
    assert masses == pytest.approx(total, rel=1e-14)
    mb = any_robot.MakeMultibodyDynamics()
    for q in V.RandomConfigurations(any_robot.model, 5, seed=15):
        D = mb.CalcMassMatrix(q)
        assert abs(D[0, 0] - total) < TOL * total and abs(D[1, 1] - total) < TOL * total
        assert abs(D[0, 1]) < TOL * total


def test_pairing_check(cartbot, tiago, ridgeback, tmp_path):
    """Each robot's model and its own dynamics pair (MakeDynamics checks them); a model paired
    with another robot's dynamics is refused."""
    for robot in (cartbot, tiago, ridgeback):
        assert robot.MakeDynamics().model is robot.model
    longer = _Cartbot(_WriteCartbot(tmp_path, arm_length=0.26))
    with pytest.raises(ValueError, match="describe different robots"):
        ReducedDynamics(cartbot.model, longer.MakeMultibodyDynamics())
    with pytest.raises(ValueError, match=r"the model has n = 11 positions .* but the "
                                         r"MultibodyPlant has 9"):
        ReducedDynamics(tiago.model, ridgeback.MakeMultibodyDynamics())


# ---- what FromUrdf reads and welds ---------------------------------------------------------------
def test_off_chain_joints_are_welded(cartbot, tiago, cartbot_file):
    assert cartbot.welded_joints == {"wheel_left_joint": 0.0, "wheel_right_joint": 0.0,
                                     "caster_swivel": 0.0, "caster_axle": 0.0,
                                     "finger_left": 0.0, "finger_right": 0.0}
    assert set(tiago.welded_joints) == {"head_1_joint", "head_2_joint", "wheel_left_joint",
                                        "wheel_right_joint"}
    # A gripper held open: the mimic finger follows (q = -1 · 0.02 + 0).
    robot = _Cartbot(cartbot_file, locked_joints={"finger_left": 0.02})
    assert robot.welded_joints["finger_right"] == -0.02
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    X_HF = plant.GetBodyByName("finger_right_link").EvalPoseInWorld(context).translation() - \
        plant.GetBodyByName("hand").EvalPoseInWorld(context).translation()
    R_WH = plant.GetBodyByName("hand").EvalPoseInWorld(context).rotation().matrix()
    np.testing.assert_allclose(R_WH.T @ X_HF, [0.06, -0.03, 0.0], atol=TOL)


def test_a_locked_chain_joint_folds_into_the_chain(cartbot, cartbot_file):
    robot = _Cartbot(cartbot_file, locked_joints={"elbow": 0.4})
    assert robot.model.position_names() == ("x", "y", "phi", "shoulder", "wrist")
    for q in V.RandomConfigurations(robot.model, 20, seed=16):
        full = np.concatenate([q[:4], [0.4], q[4:]])
        X = robot.model.CalcEndEffectorPose(q).GetAsMatrix4()
        assert np.max(np.abs(X - cartbot.model.CalcEndEffectorPose(full).GetAsMatrix4())) < TOL
    for result in V.CheckAgainstMultibodyPlant(robot, num=50):
        assert result.passed, result


def test_differential_drive_wheel_data(cartbot, tiago, cartbot_file):
    wheels = cartbot.wheels
    assert (wheels.radius, wheels.track) == (0.05, pytest.approx(0.36, abs=1e-15))
    assert wheels.reference_offset == pytest.approx(0.1, abs=1e-15)
    assert cartbot.model.base.reference_offset == wheels.reference_offset
    assert cartbot.wheel_joints == WHEELS
    assert (tiago.wheels.radius, tiago.wheels.reference_offset) == (0.0985, 0.0)
    assert tiago.wheels.track == pytest.approx(0.4044, abs=1e-15)
    custom = _Cartbot(cartbot_file, wheel_radius=0.06, track=0.4, reference_offset=0.12)
    assert (custom.wheels.radius, custom.wheels.track, custom.wheels.reference_offset) == (
        0.06, 0.4, 0.12)
    assert custom.model.base.reference_offset == 0.12
    # Without wheel joints: the reference offset as given (default 0), no wheel data.
    plain = _Cartbot(cartbot_file, wheel_joints=None, reference_offset=0.1)
    assert plain.wheels is None and plain.model.base.reference_offset == 0.1


def test_other_bases(cartbot_file):
    omni = _Cartbot(cartbot_file, base="omnidirectional", wheel_joints=None)
    assert omni.model.num_constraints() == 0 and omni.wheels is None
    for result in V.CheckAgainstMultibodyPlant(omni, num=50):
        assert result.passed, result
    assert V.CheckReducedVsConstrained(omni, num=10).passed
    given = _Cartbot(cartbot_file, base=DifferentialDriveBase(0.1))
    assert given.model.base.reference_offset == 0.1 and given.wheels.track == \
        pytest.approx(0.36)
    with pytest.raises(ValueError, match=r"puts the root link 0 m ahead of the axle, but the "
                                         r"wheel joints .* put it 0.1 m ahead"):
        _Cartbot(cartbot_file, base=DifferentialDriveBase(0.0))
    with pytest.raises(ValueError, match="reference_offset is given by the base object"):
        _Cartbot(cartbot_file, base=DifferentialDriveBase(0.1), reference_offset=0.1)


def test_car_like_kinematics_work_and_dynamics_are_refused(cartbot_file):
    car = _Cartbot(cartbot_file, base="car_like", wheel_joints=None, wheelbase=0.3)
    model = car.model
    assert model.position_names() == ("x", "y", "phi") + ARM + ("delta",)
    assert V.CheckJacobianAgainstAutoDiff(model, 10).passed
    assert V.CheckConstraintAnnihilation(model, 50)[0].passed
    for call in (car.MakeDynamics, car.MakeMultibodyDynamics,
                 lambda: car.PlantPositionOrder(car.MakeMultibodyPlant())):
        with pytest.raises(ValueError, match=r"coordinates \['delta'\] that are no joint of the "
                                             r"URDF .* steering angle .*robot.model"):
            call()
    with pytest.raises(ValueError, match="a car_like base needs wheelbase="):
        _Cartbot(cartbot_file, base="car_like", wheel_joints=None)


def test_angle_snap(tiago):
    """TIAGo's π/2 written as 1.57079632679: snapped (the preset's choice) in the model and the
    plant alike, the model still equals its plant to round-off, moves by < 1e-10 from the file's
    numbers, and its generated task kinematics are shorter."""
    exact = Tiago(angle_snap=0.0)
    assert exact.angle_snap == 0.0 and tiago.angle_snap == 1e-10
    for result in V.CheckAgainstMultibodyPlant(exact, num=50):
        assert result.passed, result
    diff = max(np.max(np.abs(exact.model.CalcEndEffectorPose(q).GetAsMatrix4()
                             - tiago.model.CalcEndEffectorPose(q).GetAsMatrix4()))
               for q in V.RandomConfigurations(tiago.model, 20, seed=17))
    assert 0.0 < diff < 1e-10
    lines = [r.model.TaskKinematicsFunction().source.count("\n") for r in (exact, tiago)]
    assert lines[1] < 0.85 * lines[0], lines


def test_real_urdfs_with_grippers_casters_sensors_and_mimic_joints_load(cartbot, tiago):
    description = cartbot.description
    assert description.joints["finger_right"].mimic.joint == "finger_left"
    assert {"caster_swivel", "caster_axle", "lidar_joint"} <= set(description.joints)
    assert cartbot.MakeMultibodyPlant().num_positions() == 6
    assert len(tiago.description.links) == 38


def test_tiago_with_its_hand_loads():
    """tiago.urdf carries PAL's Hey5 hand (36 joints off the chain, welded) at the tool."""
    robot = FromUrdf("package://example-robot-data/robots/tiago_description/robots/tiago.urdf",
                     base="differential_drive", end_effector="arm_tool_link",
                     wheel_joints=("wheel_left_joint", "wheel_right_joint"),
                     locked_joints={"head_1_joint": 0.0, "head_2_joint": 0.0},
                     point_mass_links=("base_antenna_left_link", "base_antenna_right_link"),
                     angle_snap=1e-10)
    assert robot.model.position_names() == ("x", "y", "phi") + TIAGO_ARM_JOINTS
    hand = [j for j in robot.welded_joints if j.startswith("hand_")]
    assert len(hand) == 36 and len(robot.description.links) == 78
    for result in V.CheckAgainstMultibodyPlant(robot, num=50):
        assert result.passed, result
    assert V.CheckEnergyRate(robot, num=10).passed


# ---- the composed Ridgeback + UR5 ---------------------------------------------------------------
def test_ridgeback_ur5_urdf_is_made_of_the_published_parts():
    composed = ReadUrdfDescription(RIDGEBACK_UR5_URDF)
    ur5 = ReadUrdfDescription(ResolvePackageUri(
        "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    links = {"base_link": "ur5_base_link", "base": "ur5_base"}
    joints = {"base_link-base_fixed_joint": "ur5_base_link-ur5_base_fixed_joint"}
    for name, link in ur5.links.items():
        if name == "world":
            continue
        mine = composed.links[links.get(name, name)]
        assert (mine.mass, mine.inertial_xyz, mine.inertial_rpy, mine.inertia) == (
            link.mass, link.inertial_xyz, link.inertial_rpy, link.inertia), name
        assert mine.visuals == link.visuals and mine.collisions == link.collisions
    for name, joint in ur5.joints.items():
        if name == "world_joint":
            continue
        mine = composed.joints[joints.get(name, name)]
        assert (mine.type, mine.xyz, mine.rpy, mine.axis, mine.limits) == (
            joint.type, joint.xyz, joint.rpy, joint.axis, joint.limits), name
        assert (mine.parent, mine.child) == (links.get(joint.parent, joint.parent),
                                             links.get(joint.child, joint.child))
    assert set(composed.packages) == {"example-robot-data"}
    # The base: the Ridgeback's published figures (see the URDF's header).
    base_mass = composed.total_mass() - ur5.total_mass()
    assert base_mass == pytest.approx(165.304 + 2 * 10.267 + 4 * 2.3, abs=1e-9)
    chassis = composed.links["chassis_link"]
    assert chassis.mass == 165.304 and chassis.collisions[0].size == (0.96, 0.793, 0.216)
    for axle in ("front", "rear"):
        wheels = ReadDifferentialDriveWheels(composed, f"{axle}_left_wheel",
                                             f"{axle}_right_wheel")
        assert wheels.radius == 0.0759
        assert wheels.axle_height == pytest.approx(0.0759, abs=1e-15)  # on the floor
        assert wheels.track == pytest.approx(2 * 0.2755, abs=1e-15)
        assert wheels.reference_offset == pytest.approx(-0.319 if axle == "front" else 0.319)


# ---- visual geometry -----------------------------------------------------------------------------
def test_visual_geometry_for_meshcat(tiago, caplog):
    """With a SceneGraph every visual of the welded URDF is registered, STL meshes as OBJ
    copies (Meshcat draws no STL), and the Meshcat animation records without warnings."""
    builder = DiagramBuilder()
    plant, scene_graph = tiago.AddToBuilder(builder)
    inspector = scene_graph.model_inspector()
    visuals = [g for body in plant.GetBodyIndices(plant.GetModelInstanceByName("tiago"))
               for g in plant.GetVisualGeometriesForBody(plant.get_body(body))]
    assert len(visuals) == sum(len(link.visuals) for link in tiago.description.links.values())
    meshes = [inspector.GetShape(g) for g in visuals if isinstance(inspector.GetShape(g), Mesh)]
    assert len(meshes) == 24 and all(m.extension() == ".obj" for m in meshes)
    assert all(inspector.GetProperties(g, Role.kIllustration) is not None for g in visuals)
    assert plant.num_positions() == 11

    from mm_drake.analysis.animation import RecordMeshcatAnimation

    times = np.linspace(0.0, 0.5, 3)
    Q = np.zeros((3, 11))
    Q[:, 0] = times
    Q[:, 4] = times
    with caplog.at_level("WARNING", logger="drake"):
        meshcat, html = RecordMeshcatAnimation(times, Q, robot=tiago, frames_per_second=8)
    del meshcat
    assert len(html) > 1_000_000
    assert not [r for r in caplog.records if "will not be visualized" in r.getMessage()]


def _BinaryStl(triangles):
    data = bytearray(b"\0" * 80) + struct.pack("<I", len(triangles))
    for tri in triangles:
        data += struct.pack("<3f", 0, 0, 1) + struct.pack("<9f", *np.ravel(tri)) + b"\0\0"
    return bytes(data)


def test_stl_to_obj(tmp_path):
    triangles = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]],
                         dtype=float)
    binary = tmp_path / "square.stl"
    binary.write_bytes(_BinaryStl(triangles))
    ascii_text = "solid sq\n" + "".join(
        "facet normal 0 0 1\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in t)
        + "endloop\nendfacet\n" for t in triangles) + "endsolid sq\n"
    ascii_file = tmp_path / "square_ascii.stl"
    ascii_file.write_text(ascii_text)
    for path in (binary, ascii_file):
        vertices, faces = ReadStl(path)
        assert vertices.shape == (4, 3) and faces.shape == (2, 3)
        np.testing.assert_array_equal(vertices[faces], triangles)
        obj = StlToObj(path)
        lines = obj.read_text().splitlines()
        assert sum(line.startswith("v ") for line in lines) == 4
        assert sum(line.startswith("f ") for line in lines) == 2
        assert StlToObj(path) == obj  # converted once
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"not a mesh")
    with pytest.raises(ValueError, match="bad.stl is neither a binary STL"):
        ReadStl(bad)
    empty = tmp_path / "empty.stl"
    empty.write_bytes(_BinaryStl([]))
    with pytest.raises(ValueError, match="empty.stl holds no triangle"):
        ReadStl(empty)


# ---- refusals ------------------------------------------------------------------------------------
BAD_FOREARM = ('<inertial><mass value="0.8"/><inertia ixx="0.001" iyy="0.001" izz="0.005" '
               'ixy="0" ixz="0" iyz="0"/></inertial>')


@pytest.mark.parametrize("changes, match", [
    (dict(right_wheel_xyz="-0.05 -0.18 0"), r"wheel joints 'wheel_left_joint' and "
                                            r"'wheel_right_joint' are not coaxial"),
    (dict(elbow_kind="floating"), r"joint 'elbow' on the chain from 'base_footprint' to "
                                  r"'tool_link' is floating"),
    (dict(elbow_kind="planar"), r"joint 'elbow' on the chain .* is planar"),
    (dict(elbow_extra='<mimic joint="shoulder"/>'), r"joint 'elbow' on the chain .* mimics "
                                                    r"joint 'shoulder'"),
    (dict(extra_links=Joint("loop", "fixed", "hand", "upper_arm")),
     r"link 'upper_arm' is the child of two joints, 'shoulder' and 'loop'"),
    (dict(forearm_inertial=BAD_FOREARM), r"link 'forearm': the inertia .* violate the triangle "
                                         r"inequality .* point_mass_links"),
    (dict(base_visual_mesh="package://no_such_package/base.obj"),
     r"cannot resolve 'package://no_such_package/base.obj': unknown package 'no_such_package'"),
], ids=["non-coaxial wheels", "floating joint on the chain", "planar joint on the chain",
        "mimic joint on the chain", "closed chain", "non-physical inertia on the chain",
        "unresolvable package"])
def test_bad_urdfs_are_refused_naming_the_joint_or_link(tmp_path, changes, match):
    with pytest.raises(ValueError, match=match):
        _Cartbot(_WriteCartbot(tmp_path, **changes))


@pytest.mark.parametrize("kwargs, match", [
    (dict(end_effector="tool"), r"unknown end effector 'tool': no such link .* close names: "
                                r"\['tool_link'"),
    (dict(wheel_joints=("wheel_left_joint",)), "a differential drive has two driven wheel "
                                               "joints"),
    (dict(wheel_joints=("wheel_left_joint", "shoulder")), "wheel joint 'shoulder' is on the "
                                                          "chain to the end effector"),
    (dict(wheel_joints=("wheel_left_joint", "nope")), "wheel joint 'nope' is not a joint"),
    (dict(wheel_joints=("finger_left", "finger_right")), "wheel joint 'finger_left' is "
                                                         "prismatic"),
    (dict(locked_joints={"wheel_left_joint": 0.1}), "wheel joint 'wheel_left_joint' is also in "
                                                    "locked_joints"),
    (dict(locked_joints={"nope": 0.1}), "locked joint 'nope' is not a joint"),
    (dict(base="tank"), r"base must be one of \['differential_drive', 'omnidirectional', "
                        r"'car_like'\] or a WheeledBase; got 'tank'"),
    (dict(base="omnidirectional", wheel_radius=0.1), "wheel_radius describe a differential "
                                                     "drive's wheels"),
    (dict(wheel_joints=None, track=0.4), "pass wheel_joints=\\(left, right\\) too"),
    (dict(wheel_radius=-0.1), "wheel_radius must be a finite length > 0 m"),
    (dict(task="pose"), "has p = 6 coordinates but the robot only m = 5"),
    (dict(angle_snap=1e-3), r"angle_snap must be a tolerance in \[0, 1e-6\] rad"),
    (dict(point_mass_links=("nope",)), "point-mass link 'nope' is not a link"),
])
def test_bad_arguments_are_refused(cartbot_file, kwargs, match):
    with pytest.raises(ValueError, match=match):
        _Cartbot(cartbot_file, **kwargs)


def test_a_fixed_base_arm_is_refused():
    ur5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    with pytest.raises(ValueError, match=r"ur5_robot.urdf is named 'world', which Drake welds "
                                         r"to the world: that URDF describes a fixed-base arm"):
        FromUrdf(ur5, base="omnidirectional", end_effector="tool0")


def test_point_mass_links_repair_a_non_physical_inertia(tmp_path):
    path = _WriteCartbot(tmp_path, forearm_inertial=BAD_FOREARM)
    robot = _Cartbot(path, point_mass_links=("forearm",))
    forearm = robot.MakeMultibodyPlant().GetBodyByName("forearm").default_spatial_inertia()
    assert forearm.get_mass() == 0.8
    assert np.array_equal(forearm.CalcRotationalInertia().CopyToFullMatrix3(), np.zeros((3, 3)))
    for result in V.CheckAgainstMultibodyPlant(robot, num=20):
        assert result.passed


def test_mass_checks_run_on_the_welded_text(cartbot, monkeypatch, cartbot_file):
    with pytest.raises(ValueError, match=r"where.urdf: link 'a': the inertia .* not positive "
                                         r"semidefinite"):
        ValidateUrdfStringMassProperties(
            '<robot name="r"><link name="a"><inertial><mass value="1"/><inertia ixx="-1" '
            'iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>', "where.urdf")
    assert ValidateUrdfStringMassProperties("<not-a-urdf/>", "x") == {}
    # After Drake parses the welded text, each link's mass is checked against the file's.
    monkeypatch.setattr(from_urdf, "ValidateUrdfStringMassProperties",
                        lambda text, where: {"forearm": 2.0})
    # (FromUrdf builds the plant once, for the base's support polygon: the check fails there.)
    with pytest.raises(ValueError, match=r"link 'forearm' has mass 2 kg in the file but 0.8 kg "
                                         r"in Drake's plant"):
        _Cartbot(cartbot_file)


def test_package_uris_and_paths(tmp_path):
    package = tmp_path / "cart_pkg"
    (package / "meshes").mkdir(parents=True)
    (package / "meshes" / "base.obj").write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    path = _WriteCartbot(tmp_path, base_visual_mesh="package://cart_pkg/meshes/base.obj")
    robot = _Cartbot(path, package_paths={"cart_pkg": package})
    assert f"file://{package / 'meshes' / 'base.obj'}" in robot.welded_urdf
    assert robot.MakeMultibodyPlant().num_positions() == 6
    # The URDF itself through a package:// URI.
    (package / "cartbot.urdf").write_text(path.read_text())
    robot = _Cartbot("package://cart_pkg/cartbot.urdf", package_paths={"cart_pkg": package})
    assert robot.urdf_path == (package / "cartbot.urdf").resolve()
    assert WeldedValues(robot.description, "tool_link") == robot.welded_joints


def test_drake_parser_warnings_are_not_repeated(tiago, caplog):
    """The welded text holds nothing Drake's parser ignores with a warning (TIAGo's safety
    controllers, calibrations, joint friction, non-simple transmissions)."""
    with caplog.at_level("WARNING", logger="drake"):
        tiago.MakeMultibodyPlant()
    assert [r.getMessage() for r in caplog.records] == []
    assert "safety_controller" not in tiago.welded_urdf and "friction" not in tiago.welded_urdf


def test_mass_matrix_is_positive_definite(any_robot):
    mb = any_robot.MakeMultibodyDynamics()
    for q in V.RandomConfigurations(any_robot.model, 10, seed=18):
        assert np.min(np.linalg.eigvalsh(mb.CalcMassMatrix(q))) > 0.0
    assert math.isfinite(mb.CalcPotentialEnergy(np.zeros(any_robot.model.num_positions())))
