"""The contact twin (mm_drake.contact) and its comparison with the ideal model.

Runs are short and coarse (10 ms steps), which the twin's error budget allows: at 0.3 m/s on a
1 m circle its base stays within 0.04 % of the distance travelled from the ideal model's at
10 ms (0.025 % at 1 ms; measured, see benchmarks/bench_contact.py)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from mm_drake.contact.closed_loop import BuildContactClosedLoop
from mm_drake.contact.compare import ComparePhysics, Odometry
from mm_drake.contact.scenarios import CircleScenario, RampedCircle, RampedPoseCircle
from mm_drake.contact.twin import GRAVITY, ContactParameters, ContactTwin
from mm_drake.robots import PioneerCyton5Dof, Tiago

COARSE = 0.01  # [s] the twin's step in these tests


@pytest.fixture(scope="module")
def robot():
    return PioneerCyton5Dof(wheel_level=True)


def test_the_twin_needs_a_wheel_level_robot():
    with pytest.raises(ValueError, match="wheel-level model"):
        ContactTwin(PioneerCyton5Dof())
    with pytest.raises(ValueError, match="approximation must be one of"):
        ContactParameters(approximation="tamsi")
    with pytest.raises(ValueError, match="mu must be"):
        ContactParameters(mu=-0.1)
    with pytest.raises(ValueError, match="at most"):
        ContactParameters(mu=2.5)


def test_the_twin_is_built_from_the_description(robot):
    twin = ContactTwin(robot)
    builder = DiagramBuilder()
    plant, _ = twin.AddToBuilder(builder)
    # The free base and every joint of the description; one motor per entry of τ.
    assert twin.root_link == "base_link" and twin.root_body.is_floating_base_body()
    assert plant.num_velocities() == 6 + 4 and plant.num_actuators() == 4
    assert [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()] \
        == ["left_wheel_joint", "right_wheel_joint", "joint4", "joint5"]
    assert [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()] \
        == [2.925, 2.925, 2.5, 2.5]
    # 11 kg, as the base-level URDF; the two wheel spheres and the caster touch the floor.
    assert twin.mass == pytest.approx(11.0, abs=1e-12)
    wheels = sorted((s.link, s.radius) for s in twin.spheres if s.is_wheel)
    assert wheels == [("left_wheel", 0.0975), ("right_wheel", 0.0975)]
    (caster,) = [s for s in twin.spheres if not s.is_wheel]
    assert caster.xyz == (-0.2, 0.0, 0.0375) and caster.radius == 0.0375


def test_state_map_reads_the_model_state_back(robot):
    traj = RampedCircle([0.0, 0.0], 1.0, 0.3, 3.0)
    loop = BuildContactClosedLoop(robot, traj, 4.0, 4.0,
                                  parameters=ContactParameters(time_step=COARSE))
    context = loop.diagram.CreateDefaultContext()
    q = np.array([0.4, -0.7, 2.9, 0.3, -0.2, 1.1, -4.0])
    eta = np.array([2.0, 3.0, 0.1, -0.2])
    loop.twin.SetModelState(loop.plant.GetMyMutableContextFromRoot(context), q, eta)
    x = loop.state_map.get_output_port(0).Eval(loop.state_map.GetMyContextFromRoot(context))
    np.testing.assert_allclose(x[:7], q, atol=1e-14)
    np.testing.assert_allclose(x[7:], eta, atol=1e-14)
    # The base moves as the wheels roll: its velocity is q̇ = S η's.
    plant_context = loop.plant.GetMyContextFromRoot(context)
    V = loop.twin.root_body.EvalSpatialVelocityInWorld(plant_context)
    qdot = robot.model.CalcQdot(q, eta)
    np.testing.assert_allclose(V.translational()[:2], qdot[:2], atol=1e-14)
    assert V.rotational()[2] == pytest.approx(qdot[2], abs=1e-14)


def test_the_weight_rests_on_the_wheels_and_caster_by_statics(robot):
    """0.5 s with zero torque: the normal forces carry the weight, split between the axle and
    the caster by the centre of mass (moments about the axle)."""
    twin = ContactTwin(robot, ContactParameters(time_step=1e-3))
    builder = DiagramBuilder()
    plant, _ = twin.AddToBuilder(builder)
    monitor = builder.AddSystem(twin.MakeContactMonitor())
    builder.Connect(plant.get_body_poses_output_port(), monitor.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    monitor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_contact_results_output_port(),
                    monitor.GetInputPort("contact_results"))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    twin.SetModelState(plant.GetMyMutableContextFromRoot(context), np.zeros(7), np.zeros(4))
    simulator.AdvanceTo(0.5)
    out = monitor.get_output_port(0).Eval(monitor.GetMyContextFromRoot(context))
    normal_wheels, caster = out[4] + out[9], out[10]
    weight = twin.mass * GRAVITY
    assert normal_wheels + caster == pytest.approx(weight, rel=1e-4)
    plant_context = plant.GetMyContextFromRoot(context)
    x_com = plant.CalcCenterOfMassPositionInWorld(plant_context)[0]
    # (The contacts sink by ~0.1 mm, the caster less than the wheels: the base pitches by
    # ~5e-4 rad, which moves the centre of mass, 0.12 m up, by ~0.6 % of its 11 mm lever.)
    assert caster == pytest.approx(weight * (-x_com) / 0.2, rel=1e-2)
    assert out[4] == pytest.approx(out[9], rel=1e-6)  # left and right alike
    # At rest: no slip, no traction.
    assert np.max(np.abs(out[[0, 1, 5, 6]])) < 1e-5 and np.max(np.abs(out[[2, 3, 7, 8]])) < 1e-3


def test_odometry_of_a_rolling_base_is_its_pose(robot):
    base = robot.model.base
    t = np.linspace(0.0, 5.0, 501)
    v, w = 0.4, 0.3
    eta = base.BaseVelocityToWheelRates(v, w)
    angles = np.outer(t, eta)
    q0 = np.array([0.5, 0.2, 0.7])
    pose = Odometry(base, q0, angles)
    phi = q0[2] + w * t
    x = q0[0] + v / w * (np.sin(phi) - math.sin(q0[2]))
    y = q0[1] - v / w * (np.cos(phi) - math.cos(q0[2]))
    np.testing.assert_allclose(pose, np.stack([x, y, phi], 1), atol=1e-6)


def test_at_low_acceleration_the_twin_follows_the_ideal_model(robot):
    """μ = 1, a 1 m circle at 0.3 m/s (0.11 m/s² lateral, 0.19 m/s² peak along): over 10 s
    the twin's base stays within 1 % of the distance travelled from the ideal model's, the
    wheels slip sideways only by the discrete plant's v·ω·dt, the lateral force is the ideal
    λ, and odometry from the wheel angles drifts by the contact's compliance (its 0.13 mm
    sinkage shrinks the rolling radius by 0.13 %, plus the step's slip artefact)."""
    scenario = CircleScenario(robot, radius=1.0, speed=0.3, ramp_time=3.0, duration=10.0)
    comparison = ComparePhysics(robot, scenario, ContactParameters(mu=1.0, time_step=COARSE))
    s = comparison.Summary()
    assert s["distance_travelled"] > 2.5
    assert s["ideal_model_holds"]
    assert s["prediction_error"]["base_max_percent_of_distance"] < 1.0
    assert s["prediction_error"]["end_effector_max_percent_of_distance"] < 1.0
    assert s["tracking_error"]["contact_max"] < 0.01 * s["distance_travelled"]
    assert s["friction_budget"]["peak_over_budget"] < 0.05
    assert s["friction_budget"]["wheel_weight_share"] == pytest.approx(0.94, abs=0.01)
    assert max(s["slip"]["lateral_max"]) < 1.1 * s["slip"]["discrete_artefact_max"] + 1e-5
    lateral = s["lateral_force"]
    assert lateral["ideal_minus_contact_rms"] < 0.05 * lateral["lambda_ideal_rms"]
    traction = s["traction"]
    for ideal, error in zip(traction["lambda_ideal_rms"],
                            traction["model_at_contact_minus_contact_rms"]):
        assert error < 0.05 * ideal
    assert 0.05 < s["odometry_drift"]["position_final_percent_of_distance"] < 0.5


def test_past_the_friction_budget_the_comparison_reports_the_break(robot):
    """At 1 m/s on a 1 m circle (1.3 m/s² lateral): μ = 1 holds (a budget of 9 m/s²);
    μ = 0.1 (0.9 m/s²) does not, and the summary says so: the peak acceleration is past the
    budget and the twin's base leaves the ideal's by a large part of the distance.

    (5 ms steps: a wheel that spins free has only its own inertia, ~1 % of what the controller's
    model gives it through the base, so the sampled loop on its rate needs a finer step than
    rolling does; at 10 ms this run diverges.)"""
    scenario = CircleScenario(robot, radius=1.0, speed=1.0, ramp_time=3.0, duration=6.0)
    held = ComparePhysics(robot, scenario, ContactParameters(mu=1.0, time_step=0.005))
    broke = ComparePhysics(robot, scenario, ContactParameters(mu=0.1, time_step=0.005))
    a, b = held.Summary(), broke.Summary()
    assert a["ideal_model_holds"] and a["friction_budget"]["peak_over_budget"] < 0.2
    assert a["prediction_error"]["base_max_percent_of_distance"] < 0.1
    assert not b["ideal_model_holds"]
    assert b["friction_budget"]["peak_over_budget"] > 1.2
    assert b["prediction_error"]["base_max_percent_of_distance"] > 10.0
    assert b["prediction_error"]["end_effector_max_percent_of_distance"] > 10.0
    assert max(b["slip"]["lateral_max"]) > 100 * max(a["slip"]["lateral_max"])


def test_meshcat_shows_both_robots_side_by_side(robot):
    from mm_drake.contact.visualization import RecordComparisonAnimation

    scenario = CircleScenario(robot, radius=1.0, speed=0.3, ramp_time=1.0, duration=1.0)
    comparison = ComparePhysics(robot, scenario, ContactParameters(time_step=COARSE))
    meshcat, html = RecordComparisonAnimation(comparison, offset=(0.0, 2.0, 0.0))
    try:
        # The twin's model is renamed, so that the two robots' geometry does not collide.
        assert meshcat.HasPath("/drake/visualizer/pioneer_cyton_5dof/base_link")
        assert meshcat.HasPath("/drake/visualizer/pioneer_cyton_5dof_contact/base_link")
        for name in ("desired", "ideal", "contact"):
            assert meshcat.HasPath(f"/compare_physics_paths/{name}")
        assert html.startswith("<!DOCTYPE html>")
        with pytest.raises(ValueError, match="offset must be"):
            RecordComparisonAnimation(comparison, offset=(0.0, 1.0), meshcat=meshcat)
    finally:
        del meshcat


def test_the_twins_motors_give_at_most_their_effort_limit(robot):
    """A frictionless floor, 10 N m asked of the left wheel for 0.1 s: it spins up as its
    2.925 N m limit drives its spin inertia (Drake clamps the actuation), not as 10 N m would."""
    J = 0.5 * 0.5 * 0.0975**2
    speeds = {}
    for limits in (True, False):
        twin = ContactTwin(robot, ContactParameters(mu=0.0, effort_limits=limits))
        builder = DiagramBuilder()
        plant, _ = twin.AddToBuilder(builder)
        source = builder.AddSystem(ConstantVectorSource(np.array([10.0, 0.0, 0.0, 0.0])))
        builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
        simulator = Simulator(builder.Build())
        context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        twin.SetModelState(context, np.zeros(7), np.zeros(4))
        simulator.AdvanceTo(0.1)
        speeds[limits] = plant.GetVelocities(context)[twin._v_index[0]]
    assert speeds[True] == pytest.approx(2.925 / J * 0.1, rel=1e-3)
    assert speeds[False] == pytest.approx(10.0 / J * 0.1, rel=1e-3)


def test_the_ramped_pose_circle_is_consistent_with_its_rates():
    """For "pose_so3": R_d(0) = R_0, the rotation rows are Log R_d, ω_d with Ṙ_d = [ω_d]× R_d
    and ω̇_d = dω_d/dt (central differences, h = 1e-6: error ~h² + ε/h), positions likewise, on
    the ramp and after it; the same path as the planar RampedCircle."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RollPitchYaw, RotationMatrix

    R0 = RollPitchYaw(0.3, -0.4, 1.1).ToRotationMatrix().matrix()
    traj = RampedPoseCircle([0.2, -0.1], 1.5, 0.3, 3.0, z=0.8, orientation=R0)
    planar = RampedCircle([0.2, -0.1], 1.5, 0.3, 3.0)
    assert traj.peak_tangential_acceleration == planar.peak_tangential_acceleration
    np.testing.assert_allclose(traj.CalcPose(0.0).rotation().matrix(), R0, rtol=0, atol=1e-15)
    h = 1e-6
    for t in (0.7, 2.2, 4.0):
        rows = traj.value(t)[:, 0]
        X = traj.CalcPose(t)
        np.testing.assert_allclose(rows[:2], planar.value(t)[:2, 0], rtol=0, atol=1e-15)
        assert rows[2] == 0.8
        aa = AngleAxis(np.linalg.norm(rows[3:]), rows[3:] / np.linalg.norm(rows[3:]))
        np.testing.assert_allclose(RotationMatrix(aa).matrix(), X.rotation().matrix(), rtol=0,
                                   atol=1e-12)
        v, a = traj.EvalDerivative(t, 1)[:, 0], traj.EvalDerivative(t, 2)[:, 0]
        Rp, Rm = (traj.CalcPose(t + d).rotation().matrix() for d in (h, -h))
        W = (Rp - Rm) / (2 * h) @ X.rotation().matrix().T
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], v[3:], rtol=0, atol=1e-8)
        fd = (traj.EvalDerivative(t + h, 1)[:, 0] - traj.EvalDerivative(t - h, 1)[:, 0]) / (2 * h)
        np.testing.assert_allclose(a, fd, rtol=0, atol=1e-8)
        pos = (traj.value(t + h)[:3, 0] - traj.value(t - h)[:3, 0]) / (2 * h)
        np.testing.assert_allclose(v[:3], pos, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="RampedPoseCircle: orientation must be a rotation matrix"):
        RampedPoseCircle([0.0, 0.0], 1.0, 0.3, 3.0, z=0.5, orientation=2 * np.eye(3))


def test_the_twin_has_the_ideal_models_joints_without_damping():
    """TIAGo's URDF gives its joints viscous damping (1 N m s/rad on the arm, 1000 N s/m on
    the torso), which eq. 7 does not have: the twin zeroes it unless asked to keep it."""
    robot = Tiago(wheel_level=True)
    for keep in (False, True):
        twin = ContactTwin(robot, ContactParameters(joint_damping=keep))
        plant, _ = twin.AddToBuilder(DiagramBuilder())
        damping = {plant.get_joint(i).name(): plant.get_joint(i).default_damping_vector()
                   for i in plant.GetJointIndices(twin.instance)
                   if plant.get_joint(i).num_velocities()}
        largest = max(float(np.max(np.abs(d))) for d in damping.values())
        if keep:
            assert largest >= 1.0 and float(damping["arm_1_joint"][0]) == 1.0
        else:
            assert largest == 0.0
