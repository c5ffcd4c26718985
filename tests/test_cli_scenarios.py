"""The scenarios the command line runs, as library values: pose trajectories relative to the
start pose (``Scenario``'s ``relative = true`` for pose_circle, pose_point_to_point and a
pose_so3 constant) and the run of any robot (``mm_drake.scenarios.default``) on PR2, TIAGo Pro
and a composed arm-on-base robot file.

References: Drake's RigidTransform, RotationMatrix and AngleAxis for the relative poses; eq. 10
in closed form for the default run (it starts on its path at rest, so each task coordinate's
error is e(t) = ė(0) t e^(−ω t), ė(0) = (ṗ_d(0), ω_d(0)) of the circle in closed form); Drake's
MultibodyPlant for the gravity torques at the start; the URDF's limits. Tolerances: 1e-14 for
poses composed from numbers of order 1 (a few roundings); 2e-8 m (or rad) on the logged error,
the integrator's 1e-6 relative accuracy on errors of order 1e-2 (measured 6.3e-9).
"""

import math
import warnings

import numpy as np
import pytest
from cli_robots import WriteComposedRobotFile
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from mm_drake.scenarios import default as D
from mm_drake.scenarios.scenario import LoadScenario, Scenario

TIAGO_Q0 = (0.1, 0.2, 0.3, 0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0)
POSE_TOL = 1e-14


def _Close(X, Y, tol=POSE_TOL):
    np.testing.assert_allclose(X.GetAsMatrix4(), Y.GetAsMatrix4(), rtol=0, atol=tol)


# ---- relative pose trajectories ----------------------------------------------------------------
def test_a_relative_pose_circle_starts_at_the_start_pose(tiago):
    """Both defaults: X_d(0) = X_WE(q0). With offsets: p_d(0) = p_WE + Δc + ρ (cos φ, sin φ, 0),
    R_d(0) = R_WE R_Δ; with the tangent heading and no nod the tool then turns about the
    vertical with the path, R_d(t) = Rz(Ω t) R_d(0) (Drake's rotations)."""
    model = tiago.model
    X_WE = model.CalcEndEffectorPose(np.array(TIAGO_Q0))
    circle = {"kind": "pose_circle", "radius": 0.1, "period": 10.0, "relative": True,
              "tilt": 0.2, "phase": 0.7, "heading": "constant"}
    trajectory = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory=circle).MakeTrajectory(model)
    _Close(trajectory.CalcPose(0.0), X_WE)
    R_offset = RollPitchYaw(0.1, -0.2, 0.3).ToRotationMatrix()
    offset = {**circle, "center": (0.05, -0.02, 0.1), "orientation":
              R_offset.matrix().tolist(), "heading": "tangent", "tilt": 0.0}
    trajectory = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory=offset).MakeTrajectory(model)
    start = X_WE.translation() + (0.05, -0.02, 0.1) + 0.1 * np.array([math.cos(0.7),
                                                                       math.sin(0.7), 0.0])
    X0 = RigidTransform(X_WE.rotation() @ R_offset, start)
    _Close(trajectory.CalcPose(0.0), X0)
    t = 3.0
    turn = RotationMatrix.MakeZRotation(2 * math.pi / 10.0 * t)
    np.testing.assert_allclose(trajectory.CalcPose(t).rotation().matrix(),
                               (turn @ X0.rotation()).matrix(), rtol=0, atol=POSE_TOL)


def test_a_relative_pose_point_to_point_moves_by_its_offsets(tiago):
    """X0 left out: the move starts at X_WE(q0); X1 = (p_WE + Δp, R_WE R_Δ); half-way the
    rotation from the start is half R_Δ's angle (a minimum-jerk profile is 1/2 at the middle),
    about the axis R_WE u_Δ (Drake's AngleAxis)."""
    model = tiago.model
    X_WE = model.CalcEndEffectorPose(np.array(TIAGO_Q0))
    R_offset = RollPitchYaw(0.3, -0.1, 0.2).ToRotationMatrix()
    move = {"kind": "pose_point_to_point", "X1": ((0.1, 0.0, -0.05), R_offset.matrix().tolist()),
            "duration": 2.0, "relative": True, "hold": True}
    trajectory = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory=move).MakeTrajectory(model)
    _Close(trajectory.CalcPose(0.0), X_WE)
    _Close(trajectory.CalcPose(2.0), RigidTransform(X_WE.rotation() @ R_offset,
                                                    X_WE.translation() + (0.1, 0.0, -0.05)))
    half = trajectory.CalcPose(1.0).rotation() @ X_WE.rotation().inverse()
    full = R_offset.ToAngleAxis()
    np.testing.assert_allclose(half.ToAngleAxis().angle(), 0.5 * full.angle(), rtol=0,
                               atol=POSE_TOL)
    np.testing.assert_allclose(half.ToAngleAxis().axis(),
                               X_WE.rotation().matrix() @ full.axis(), rtol=0, atol=1e-13)
    # An X0 offset moves the start too.
    moved = {**move, "X0": ((0.0, 0.02, 0.0), np.eye(3).tolist())}
    trajectory = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory=moved).MakeTrajectory(model)
    np.testing.assert_allclose(trajectory.CalcPose(0.0).translation(),
                               X_WE.translation() + (0.0, 0.02, 0.0), rtol=0, atol=POSE_TOL)


def test_a_relative_constant_pose_composes_its_rotation_in_the_tool_frame(tiago):
    """For "pose_so3" a relative constant's rotation entries are a rotation vector Δθ in E's
    frame: R = R_WE Exp(Δθ), not Log(R_WE) + Δθ; zero offsets hold the start exactly."""
    model = tiago.model
    q0 = np.array(TIAGO_Q0)
    X_WE = model.CalcEndEffectorPose(q0)
    still = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory={
        "kind": "constant", "r": (0.0,) * 6, "relative": True}).MakeTrajectory(model)
    np.testing.assert_array_equal(still.value(0.0)[:, 0], model.CalcPosture(q0))
    axis, angle = np.array([0.6, 0.0, 0.8]), 0.4
    turned = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory={
        "kind": "constant", "r": (0.01, 0.0, 0.0, *(angle * axis)), "relative": True}
    ).MakeTrajectory(model)
    r = turned.value(0.0)[:, 0]
    from pydrake.common.eigen_geometry import AngleAxis

    expected = X_WE.rotation() @ RotationMatrix(AngleAxis(angle, axis))
    got = RotationMatrix(AngleAxis(np.linalg.norm(r[3:]), r[3:] / np.linalg.norm(r[3:])))
    np.testing.assert_allclose(got.matrix(), expected.matrix(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(r[:3], X_WE.translation() + (0.01, 0, 0), rtol=0, atol=POSE_TOL)


def test_a_relative_pose_scenario_file_round_trips(tmp_path, tiago):
    scenario = Scenario(robot="tiago", q0=TIAGO_Q0, duration=2.0, trajectory={
        "kind": "pose_point_to_point", "X1": ((0.1, 0.0, 0.0), np.eye(3).tolist()),
        "duration": 2.0, "relative": True})
    for suffix in (".toml", ".yaml"):
        loaded = LoadScenario(scenario.Save(tmp_path / f"s{suffix}"))
        assert loaded == scenario
        _Close(loaded.MakeTrajectory(tiago.model).CalcPose(2.0),
               scenario.MakeTrajectory(tiago.model).CalcPose(2.0), tol=0.0)


@pytest.mark.parametrize("trajectory, message", [
    ({"kind": "circle", "radius": 1.0, "period": 5.0, "relative": True},
     r"'relative' applies to the kinds \['constant', 'point_to_point', 'pose_circle', "
     r"'pose_point_to_point', 'waypoints'\]; got kind 'circle'"),
    ({"kind": "pose_circle", "radius": 0.1, "period": 5.0, "relative": "yes"},
     "'relative' must be true or false; got 'yes'"),
])
def test_bad_relative_trajectories_are_refused_when_made(trajectory, message):
    with pytest.raises(ValueError, match=message):
        Scenario(robot="tiago", trajectory=trajectory)


@pytest.mark.parametrize("trajectory, message", [
    ({"kind": "pose_point_to_point", "X1": (0.1, 0.0, 0.0), "duration": 1.0},
     r"X1 must be an offset pose, a pair \(position offset \[m\] in W, rotation in E's frame"),
    ({"kind": "pose_point_to_point", "X1": ((0.1, 0.0), np.eye(3).tolist()), "duration": 1.0},
     r"X1's position offset \(m\) must have shape \(3,\)"),
    ({"kind": "pose_circle", "radius": 0.1, "period": 5.0, "orientation": [[1, 0], [0, 1]]},
     "orientation must be a rotation"),
    ({"kind": "pose_circle", "radius": 0.1, "period": 5.0, "center": (0.0, 0.1)},
     r"center offset \(m\) must have shape \(3,\)"),
    ({"kind": "pose_circle", "period": 5.0}, "radius must be"),
    ({"kind": "constant", "r": (0.0,) * 3}, r"r must have shape \(6,\)"),
])
def test_bad_relative_pose_offsets_name_what_is_wrong(trajectory, message, tiago):
    scenario = Scenario(robot="tiago", q0=TIAGO_Q0, trajectory={**trajectory, "relative": True})
    with pytest.raises(ValueError, match=message):
        scenario.MakeTrajectory(tiago.model)


# ---- the robots' runs ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def composed_file(tmp_path_factory):
    return WriteComposedRobotFile(tmp_path_factory.mktemp("composed"))


@pytest.fixture(scope="module", params=["pr2", "tiago_pro", "composed"])
def default_run(request, composed_file):
    """(spec, robot, scenario, result): the default run, its whole lap."""
    spec = str(composed_file) if request.param == "composed" else request.param
    scenario = D.RobotScenario(spec)
    robot = scenario.MakeRobot()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no limit of the description is crossed
        result = scenario.Run(robot)
    return spec, robot, scenario, result


def test_the_default_start_is_inside_the_limits_and_well_conditioned(default_run):
    """q0: the base at the origin; each chain joint at least a quarter of its (finite, at most
    2π) range from its limits; the end effector above MIN_START_HEIGHT; gravity held with at
    most half of each effort limit (Drake's plant's gravity forces, independently of the
    model's dynamics); at least as well conditioned as the mid-range posture, which for the
    UR5 (limits ±2π: all joints at 0) is singular."""
    spec, robot, scenario, _ = default_run
    model = robot.model
    q0 = np.array(scenario.q0)
    assert scenario.robot == spec and q0.shape == (model.num_positions(),)
    np.testing.assert_array_equal(q0[:3], 0.0)
    lower, upper = robot.position_limits()
    joints = range(3, model.chain.num_joints())
    for i in joints:
        width = upper[i] - lower[i]
        if np.isfinite(width) and width <= 2 * math.pi:
            assert min(q0[i] - lower[i], upper[i] - q0[i]) >= 0.25 * width - 1e-12, i
        else:
            assert abs(q0[i]) <= 0.5 * math.pi, i
    assert model.CalcEndEffectorPose(q0).translation()[2] >= D.MIN_START_HEIGHT
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    order = robot.PlantPositionOrder(plant)
    effort = np.asarray(robot.ActuatorLimits().effort)
    names = model.position_names()

    def GravityShares(q):
        """|g_j(q)| / effort_j of each chain joint, from Drake's plant."""
        positions = np.zeros(plant.num_positions())
        positions[order] = q
        plant.SetPositions(context, positions)
        tau_g = -plant.CalcGravityGeneralizedForces(context)[order]
        shares = []
        for j, name in enumerate(model.actuator_velocity_names()):
            coordinate = name[:-3] if name.endswith("dot") else name
            if coordinate in names[3:] and np.isfinite(effort[j]):
                shares.append(abs(tau_g[names.index(coordinate)]) / effort[j])
        assert len(shares) == model.chain.num_joints() - 3
        return max(shares)

    # PR2's arm is counterbalanced by springs its URDF does not have: no posture in the middle
    # half of its shoulder's range holds it with half of the 30 N m (at q = 0 it needs 52 N m).
    share = 1.0 if spec == "pr2" else D.MAX_START_EFFORT_SHARE
    assert GravityShares(q0) <= share
    mid = np.zeros_like(q0)
    for i in joints:
        if np.isfinite(upper[i] - lower[i]) and upper[i] - lower[i] <= 2 * math.pi:
            mid[i] = 0.5 * (lower[i] + upper[i])
    if GravityShares(mid) <= share:
        assert model.CalcManipulability(q0) >= model.CalcManipulability(mid)
    else:  # PR2: the mid-range arm would need more than its shoulder's effort limit
        assert spec == "pr2" and GravityShares(mid) > 1.0
    if spec.endswith(".toml"):  # the UR5
        assert model.CalcManipulability(mid) < 1e-9 < 1.0 < model.CalcManipulability(q0)
    # Deterministic: the same start every time.
    np.testing.assert_array_equal(D.DefaultStartPosture(robot), q0)


def test_the_default_run_follows_eq10_in_closed_form(default_run):
    """The run starts on its path at rest, so e(0) = 0 and ė(0) = (ṗ_d(0), ω_d(0)) =
    (0, ρΩ, 0, −tilt Ω, 0, 0) (Ω = 2π/period; the nod about y_H = −x_W at ψ0 = π/2), and eq. 10
    gives e(t) = ė(0) t e^(−ω_n t) in every coordinate: peak ρΩ/(ω_n e) at t = 1/ω_n."""
    _, robot, scenario, result = default_run
    assert scenario.trajectory["kind"] == "pose_circle" and scenario.trajectory["relative"]
    assert scenario.null_space == D.NULL_SPACE and scenario.Gains() == (4.0, 4.0)
    assert scenario.duration == D.DURATION == D.PERIOD
    Omega = 2 * math.pi / D.PERIOD
    rate0 = np.array([0.0, D.RADIUS * Omega, 0.0, -D.TILT * Omega, 0.0, 0.0])
    t = result.times
    expected = rate0[None, :] * (t * np.exp(-D.NATURAL_FREQUENCY * t))[:, None]
    np.testing.assert_allclose(result.posture_error, expected, rtol=0, atol=2e-8)
    peak = D.RADIUS * Omega / (D.NATURAL_FREQUENCY * math.e)
    assert np.max(np.abs(result.posture_error[:, 1])) == pytest.approx(peak, abs=2e-8)
    # The start is where the end effector is, and the joints stay inside their limits.
    assert np.max(np.abs(result.posture_error[0])) < 1e-15
    assert result.limits is not None and not result.limits.crossings
    assert np.min(result.manipulability) > 0.9 * result.manipulability[0]


def test_the_default_run_pickles_and_saves_as_a_file(default_run, tmp_path):
    """It is a plain Scenario: a file of it reruns as it is (the robot file by its path)."""
    import pickle

    _, _, scenario, _ = default_run
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    assert LoadScenario(scenario.Save(tmp_path / "default.toml")) == scenario


def test_robot_options_give_the_default_run_even_to_a_robot_with_its_own():
    """The pioneer's own scenario is for its planar pose; with task="position_xy" it gets the
    default run: a circle of RADIUS through its start position, no initial error."""
    scenario = D.RobotScenario("pioneer", task="position_xy")
    assert scenario.robot_options == {"task": "position_xy"}
    assert scenario.trajectory["kind"] == "circle" and scenario.trajectory["dim"] == 2
    result = D.DefaultScenario("pioneer", duration=1.0, task="position_xy").Run()
    assert result.posture_error.shape[1] == 2 and np.max(np.abs(result.posture_error[0])) < 1e-15
    assert "default run" in D.ScenarioOrigin("pioneer", task="position_xy")
    assert "Figure 2" in D.ScenarioOrigin("pioneer")


def test_the_lemniscate_scenario_starts_off_its_path_by_the_stated_offset(robot):
    """PaperLemniscateScenario: at rest, the heading the path's at t = 0, the
    end effector (+0.1, −0.05) m from r_d(0)."""
    from mm_drake.scenarios.paper_example import PaperLemniscateScenario
    from mm_drake.trajectories import Lemniscate

    scenario = PaperLemniscateScenario(2.0)
    trajectory = scenario.MakeTrajectory(robot.model)
    assert isinstance(trajectory, Lemniscate) and scenario.duration == 2.0
    r_d0 = trajectory.value(0.0)[:, 0]
    r0 = robot.model.CalcPosture(np.array(scenario.q0))
    np.testing.assert_allclose(r0[:2] - r_d0[:2], (0.1, -0.05), rtol=0, atol=1e-15)
    assert scenario.q0[2] == r_d0[2] and scenario.q0[3:] == (0.25, -0.25)
