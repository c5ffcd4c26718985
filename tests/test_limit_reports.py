"""Limits are never silently crossed (mm_drake.robots.limits, mm_drake.robots.support, Simulate's
``limits``): a start outside the joint limits is refused or warned about, a run that crosses a
position, speed, effort or support limit says when and by how much, gravity beyond the
controller's effort limits is said before the run, and a declared counterbalance counts.

The robots are small variants of the cartbot URDF (tests/cartbot.py): joint limits ±2.5 rad,
efforts 20 N m, speeds 2 rad/s. Every number is checked against something independent: a run
built so that a joint must cross at a known time (the wrist turns at a constant rate in the
task's null space), gravity from a Drake plant parsed straight from the URDF text, support
margins from closed-form geometry, the zero-moment point of a uniformly accelerated base in
closed form.
"""

from __future__ import annotations

import json
import math
import re
import warnings

import numpy as np
import pytest
from cartbot import WHEELS, CartbotUrdf
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from mm_drake import BuildClosedLoop, Constant, Scenario, Simulate
from mm_drake.robots import FromUrdf, LoadRobotFile, PioneerCyton5Dof
from mm_drake.robots.limits import (
    LIMIT_MODES,
    CheckLimitMode,
    GravityProblems,
    HeldJointProblems,
    HoldingEfforts,
    LimitError,
    LimitWarning,
    ReportLimits,
    StartProblems,
)
from mm_drake.robots.support import (
    GRAVITY,
    CalcSupportMargins,
    PolygonMargin,
    PolygonMargins,
    SupportPolygonOf,
)

LOG = 0.01  # s, the default log period
# The tool on the wrist's axis (y of the hand): the wrist does not move the tool point, so for
# the position task it is the null space, and with r_d = r(q0), e = 0 and no null-space term
# the law commands η̇ = 0 (Ḃη = 0 too: B does not depend on the wrist angle). The wrist then
# turns at its initial rate exactly: q_wrist(t) = q0 + ω t.
ON_AXIS = ('xyz="0.08 0 0" rpy="0 0.2 0"', 'xyz="0 0.05 0" rpy="0 0 0"')
Q0 = np.array([0.0, 0.0, 0.0, 0.3, 0.4, 1.0])  # x, y, φ, shoulder, elbow, wrist


def _Write(folder, name, text):
    path = folder / f"{name}.urdf"
    path.write_text(text)
    return path


def _Robot(path, **options):
    return FromUrdf(path, **{"base": "differential_drive", "end_effector": "tool_link",
                             "task": "position", "wheel_joints": WHEELS,
                             "name": path.stem, **options})


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("limit_reports")


@pytest.fixture(scope="module")
def wristbot_file(folder):
    return _Write(folder, "wristbot", CartbotUrdf().replace(*ON_AXIS))


@pytest.fixture(scope="module")
def wristbot(wristbot_file):
    return _Robot(wristbot_file)


@pytest.fixture(scope="module")
def weak_elbow_file(folder):
    """The wristbot with an elbow of 0.5 N m: less than gravity needs (about 1.45 N m)."""
    text = CartbotUrdf(elbow_extra="").replace(*ON_AXIS)
    limit = '<limit lower="-2.5" upper="2.5" effort="20" velocity="2"/>'
    head, tail = text.split('<joint name="elbow"', 1)
    tail = tail.replace(limit, '<limit lower="-2.5" upper="2.5" effort="0.5" velocity="2"/>', 1)
    return _Write(folder, "weak_elbow", head + '<joint name="elbow"' + tail)


def _HoldLoop(robot, **options):
    """r_d = r(Q0), constant; no null-space term."""
    return BuildClosedLoop(robot, Constant(robot.model.CalcPosture(Q0)), 4.0, 4.0,
                           null_space="none", **options)


def _RawPlant(text):
    """The URDF text parsed by Drake as it stands (floating base at the origin)."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "urdf")
    plant.Finalize()
    return plant


def _RawHoldingTorque(text, q, joint):
    """−(gravity's generalized force) at ``joint``, the arm at q[3:] (independent of mm_drake's
    inverse dynamics)."""
    plant = _RawPlant(text)
    context = plant.CreateDefaultContext()
    for name, value in zip(("shoulder", "elbow", "wrist"), q[3:]):
        plant.GetJointByName(name).set_angle(context, value)
    g = plant.CalcGravityGeneralizedForces(context)
    return -g[plant.GetJointByName(joint).velocity_start()]


def _Run(loop, duration, mode="default", **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = Simulate(loop, duration, limits=mode, **options)
    return result, [w for w in caught if issubclass(w.category, LimitWarning)]


# ---- a run that crosses at a known time ---------------------------------------------------------
OMEGA = 2.3  # rad/s: beyond the 2 rad/s limit, and the wrist reaches 2.5 rad at (2.5 − 1) / 2.3


@pytest.fixture(scope="module")
def wrist_run(wristbot):
    loop = _HoldLoop(wristbot)
    eta0 = np.array([0.0, 0.0, 0.0, 0.0, OMEGA])
    return loop, eta0, _Run(loop, 1.0, q0=Q0, eta0=eta0)


def test_a_joint_driven_past_its_limit_is_reported_at_the_known_time(wrist_run):
    loop, eta0, (result, caught) = wrist_run
    # The construction holds: the wrist turns at a constant rate, nothing else moves.
    assert np.max(np.abs(result.eta - eta0)) < 1e-12
    np.testing.assert_allclose(result.q[:, 5], 1.0 + OMEGA * result.times, atol=1e-12)
    report = result.limits
    t_cross = (2.5 - 1.0) / OMEGA
    wrist = report.Find("position", "wrist")
    assert t_cross <= wrist.first_time < t_cross + LOG + 1e-12
    assert wrist.first_value == pytest.approx(1.0 + OMEGA * wrist.first_time, abs=1e-12)
    assert (wrist.lower, wrist.upper, wrist.unit, wrist.joint) == (-2.5, 2.5, "rad", "wrist")
    assert wrist.largest_excess == pytest.approx(1.0 + OMEGA - 2.5, abs=1e-12)
    assert wrist.largest_excess_time == result.times[-1] == 1.0
    speed = report.Find("velocity", "wristdot")
    assert speed.first_time == 0.0 and speed.largest_excess == pytest.approx(OMEGA - 2.0,
                                                                             abs=1e-12)
    # Nothing else crossed (the wrist's torque is the fingers' gravity and inertia, ≪ 20 N m).
    assert [c.kind for c in report.crossings] == ["velocity", "position"]
    assert report.checked["position"] == ("shoulder", "elbow", "wrist")
    assert report.checked["effort"] == ("shoulderdot", "elbowdot", "wristdot")
    # One warning after the run, naming both, with their limits and times.
    (warning,) = caught
    text = str(warning.message)
    assert "wrist left its position limits ([-2.5, 2.5] rad) at t = 0.66 s" in text
    assert "|wristdot| <= 2 rad/s" in text and "largest excess 0.8 rad at t = 1 s" in text


def test_the_modes(wrist_run):
    loop, eta0, (reference, _) = wrist_run
    with pytest.raises(LimitError) as err:
        Simulate(loop, 1.0, q0=Q0, eta0=eta0, limits="error")
    assert isinstance(err.value, ValueError)
    assert err.value.result is not None and err.value.report is err.value.result.limits
    assert err.value.report.crossings == reference.limits.crossings
    assert "wrist left its position limits" in str(err.value)
    for mode, warns in (("warn", 1), ("ignore", 0)):
        result, caught = _Run(loop, 1.0, mode, q0=Q0, eta0=eta0)
        assert len(caught) == warns and result.limits.crossings == reference.limits.crossings
    with pytest.raises(ValueError, match=r"limits must be one of \['default', 'error', 'warn', "
                                         r"'ignore'\].*got 'loud'"):
        Simulate(loop, 1.0, q0=Q0, limits="loud")
    assert CheckLimitMode("warn") == "warn" and LIMIT_MODES[0] == "default"


def test_the_report_goes_into_the_files(wrist_run, wristbot, tmp_path):
    from mm_drake.systems.run_metrics import Summarize

    _, _, (result, _) = wrist_run
    data = np.load(result.SaveNpz(tmp_path / "run.npz"))
    saved = json.loads(str(data["limits"]))
    assert saved == json.loads(json.dumps(result.limits.AsDict()))
    first = saved["crossings"][0]
    assert first["kind"] == "velocity" and first["lower"] == -2.0 and first["upper"] == 2.0
    np.testing.assert_array_equal(data["support_margin"], result.support_margin)
    summary = Summarize(result, wristbot.model)
    json.dumps(summary, allow_nan=False)  # strict JSON: no infinity anywhere
    assert summary["limits"]["crossings"][1]["name"] == "wrist"
    header = result.SaveCsv(tmp_path / "run.csv").read_text().splitlines()[0].split(",")
    assert "support_margin [m]" in header and "zmp_margin [m]" in header


# ---- the start -------------------------------------------------------------------------------
def test_a_start_outside_the_joint_limits_is_refused_or_warned(wristbot, wrist_run):
    loop, _, _ = wrist_run
    q0 = Q0.copy()
    q0[3] = 2.6
    message = r"q0: shoulder = 2\.6 rad is outside its limits \[-2\.5, 2\.5\] rad \(0\.1 rad above"
    with pytest.raises(LimitError, match=message) as err:
        Simulate(loop, 0.05, q0=q0)
    assert isinstance(err.value, ValueError) and err.value.result is None
    for mode in ("error",):
        with pytest.raises(LimitError, match=message):
            Simulate(loop, 0.05, q0=q0, limits=mode)
    result, caught = _Run(loop, 0.05, "warn", q0=q0)
    assert len(caught) == 2  # the start, then the run (the shoulder stays outside)
    assert re.search(message, str(caught[0].message))
    assert re.search(message, result.limits.start[0])
    assert result.limits.Find("position", "shoulder").first_time == 0.0
    result, caught = _Run(loop, 0.05, "ignore", q0=q0)
    assert not caught and re.search(message, result.limits.start[0])
    # The base's planar pose is not a joint: the Pioneer's URDF gives base_x ±1000 m, which
    # is not a limit of the model's x.
    pioneer = PioneerCyton5Dof()
    assert StartProblems(pioneer, [5000.0, -5000.0, 40.0, 0.25, -0.25]) == []


def test_locked_and_welded_joints_outside_their_limits(folder, wristbot_file):
    with pytest.raises(LimitError, match="locked joint: 'finger_left' = 0.05 m is outside"):
        _Robot(wristbot_file, locked_joints={"finger_left": 0.05})  # refused when built
    with pytest.warns(LimitWarning, match="'finger_left' = 0.05 m is outside"):
        locked = _Robot(wristbot_file, locked_joints={"finger_left": 0.05}, limits="warn")
    problem, mimic = StartProblems(locked, Q0)
    assert problem.endswith("'finger_left' = 0.05 m is outside its limits [0, 0.03] m (0.02 m "
                            "above the upper)")
    if hasattr(locked, "locked_joints"):  # FromUrdf's record of the joints it locked
        assert problem.startswith("locked joint: ")
    # finger_right mimics finger_left with multiplier −1: welded at −0.05 m.
    assert mimic.endswith("'finger_right' = -0.05 m is outside its limits [-0.03, 0] m "
                          "(0.02 m below the lower)")
    with pytest.raises(LimitError, match="'finger_left' = 0.05 m is outside"):
        Simulate(_HoldLoop(locked), 0.05, q0=Q0)
    description = locked.Description()
    assert HeldJointProblems(description, {"finger_left": 0.02, "wrist": -2.5}) == []
    with pytest.raises(ValueError, match="'grip' is not a joint of"):
        HeldJointProblems(description, {"grip": 0.0})
    # A joint off the chain welded at 0 whose limits do not hold 0.
    text = CartbotUrdf().replace('<limit lower="0" upper="0.03"', '<limit lower="0.01" '
                                 'upper="0.03"')
    welded = _Robot(_Write(folder, "welded", text))
    (problem,) = StartProblems(welded, Q0)
    assert problem == ("joint welded off the chain (at 0, or following the joint it mimics; "
                       "lock joints inside their limits with locked_joints): 'finger_left' = "
                       "0 m is outside its limits [0.01, 0.03] m (0.01 m below the lower)")


def test_a_scenario_refuses_or_warns_about_its_start(folder, wristbot_file, wristbot):
    robot_file = folder / "wristbot.toml"
    robot_file.write_text(f'urdf = "{wristbot_file.name}"\nbase = "differential_drive"\n'
                          'end_effector = "tool_link"\ntask = "position"\n'
                          f'wheel_joints = {list(WHEELS)!r}\n'.replace("'", '"'))
    q0 = tuple(Q0[:3]) + (0.3, -2.7, 1.0)
    scenario = Scenario(robot=str(robot_file), q0=q0, duration=0.05, null_space="none",
                        trajectory={"kind": "constant", "r": (0.0, 0.0, 0.0), "relative": True})
    loop = scenario.Build(wristbot)
    with pytest.raises(LimitError, match=r"Scenario, starting from its q0: .*elbow = -2\.7 rad "
                                         r"is outside its limits \[-2\.5, 2\.5\] rad.*field "
                                         r"'limits' is 'default'"):
        scenario.RunClosedLoop(loop)
    # From initial_task_error's search: r̃₀ = 0 on r_d = r(q0) finds q0 itself, outside.
    searched = Scenario(**{**scenario.AsDict(), "initial_task_error": (0.0, 0.0, 0.0)})
    with pytest.raises(LimitError, match=r"Scenario, starting from the configuration found for "
                                         r"initial_task_error = \[0\.0, 0\.0, 0\.0\] \(q0 was "
                                         r"the search's seed\): .*elbow = -2\.7 rad"):
        searched.RunClosedLoop(loop)
    warned = Scenario(**{**scenario.AsDict(), "limits": "warn"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = warned.RunClosedLoop(warned.Build(wristbot))
    start, run = (str(w.message) for w in caught)
    assert re.search(r"at the start: q0: elbow = -2\.7 rad is outside", start)
    assert "elbow left its position limits" in run
    assert result.limits.Find("position", "elbow").first_value == -2.7
    # The field in files, and a bad value refused naming it.
    from mm_drake.scenarios.scenario import LoadScenario

    assert LoadScenario(warned.Save(folder / "warned.toml")) == warned
    with pytest.raises(ValueError, match=r"Scenario: limits must be one of .*got 'lenient'"):
        Scenario(limits="lenient")


# ---- gravity and efforts ---------------------------------------------------------------------
def test_gravity_beyond_an_effort_limit(weak_elbow_file):
    text = weak_elbow_file.read_text()
    robot = _Robot(weak_elbow_file)
    need = _RawHoldingTorque(text, Q0, "elbow")
    assert abs(need) > 1.0  # about 1.45 N m against the 0.5 N m limit
    # Without actuator limits the controller gives what gravity needs: held at rest, the
    # elbow's effort is past its limit from t = 0 by |g| − 0.5.
    result, caught = _Run(_HoldLoop(robot), 0.1, q0=Q0)
    np.testing.assert_allclose(result.tau[:, 3], need, rtol=1e-9)
    (effort,) = result.limits.crossings
    assert (effort.kind, effort.name, effort.joint, effort.first_time) == (
        "effort", "elbowdot", "elbow", 0.0)
    assert effort.largest_excess == pytest.approx(abs(need) - 0.5, rel=1e-9)
    assert "elbow's effort went beyond its effort limit (|elbowdot| <= 0.5 N m)" in str(
        caught[0].message)
    # With the controller's actuator limits, it is said before the run, with both numbers.
    limited = _HoldLoop(robot, actuator_limits=True)
    (problem,) = GravityProblems(robot, Q0, limited.controller.actuator_limits)
    number = float(re.match(r"elbow needs ([0-9.]+) N m against gravity at q0; its effort "
                            r"limit is 0\.5 N m", problem).group(1))
    assert number == pytest.approx(abs(need), rel=1e-5)  # printed to 6 digits
    with pytest.raises(LimitError, match="elbow needs .* against gravity at q0") as err:
        Simulate(limited, 0.1, q0=Q0, limits="error")
    assert err.value.result is None
    result, caught = _Run(limited, 0.1, q0=Q0)
    assert "before the run: elbow needs" in str(caught[0].message)
    # The controller clips τ at the limit: no effort beyond it, and the arm gives way.
    assert np.max(np.abs(result.tau[:, 3])) == pytest.approx(0.5, rel=1e-12)
    assert result.limits.Of("effort") == [] and result.limits.start == (problem,)
    assert abs(result.q[-1, 4] - Q0[4]) > 1e-3


def test_a_declared_counterbalance_counts_against_the_effort_limit(weak_elbow_file):
    text = weak_elbow_file.read_text()
    robot = _Robot(weak_elbow_file)
    robot.DeclareGravityCompensation(["elbow"])
    assert robot.gravity_compensated_joints == ("elbow",)
    # At rest its motor gives nothing: no crossing.
    result, caught = _Run(_HoldLoop(robot), 0.1, q0=Q0)
    assert not caught and result.limits.crossings == ()
    assert result.limits.gravity_compensated == ("elbowdot",)
    # Arbitrary samples: the motor's share is τ − τ_g(q), τ_g from the raw Drake plant.
    rng = np.random.default_rng(7)
    Q = np.tile(Q0, (5, 1))
    Q[:, 3:] = rng.uniform(-2.0, 2.0, (5, 3))
    motor = np.array([0.2, 0.7, -0.9, 0.1, -0.3])
    tau = np.zeros((5, 5))
    tau[:, 3] = [_RawHoldingTorque(text, q, "elbow") + d for q, d in zip(Q, motor)]
    report = ReportLimits(robot, np.arange(5) * 0.1, Q, np.zeros((5, 5)), tau)
    (effort,) = report.crossings
    assert effort.first_time == pytest.approx(0.1) and effort.largest_excess_time == (
        pytest.approx(0.2))
    assert effort.first_value == pytest.approx(0.7, abs=1e-9)
    assert effort.largest_excess == pytest.approx(0.4, abs=1e-9)
    # The controller's effort limits bound the whole τ: said so before the run.
    (problem,) = GravityProblems(robot, Q0, robot.ActuatorLimits())
    assert "declared gravity compensation does not count here" in problem
    with pytest.raises(ValueError, match=r"gravity compensation of 'caster_swivel': not a "
                                         r"joint of 'weak_elbow' that an actuator drives; "
                                         r"those are \['shoulder', 'elbow', 'wrist'\]"):
        robot.DeclareGravityCompensation(["caster_swivel"])


PR2 = "package://example-robot-data/robots/pr2_description/urdf/pr2.urdf"


def test_pr2_shoulder_against_gravity_and_its_counterbalance(tmp_path):
    """PR2's right shoulder needs ~52 N m at q = 0 against its 30 N m limit; its arm is
    spring-counterbalanced (gravity_compensated_joints in a robot file)."""
    options = dict(base="omnidirectional", end_effector="r_gripper_tool_frame",
                   point_mass_links=["sensor_mount_link", "double_stereo_link"])
    robot_file = tmp_path / "pr2.toml"
    robot_file.write_text(
        f'urdf = "{PR2}"\nbase = "omnidirectional"\nend_effector = "r_gripper_tool_frame"\n'
        'point_mass_links = ["sensor_mount_link", "double_stereo_link"]\n'
        'gravity_compensated_joints = ["r_shoulder_lift_joint", "r_upper_arm_roll_joint"]\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Drake's parser's notes on PR2's file
        pr2 = FromUrdf(PR2, **options)
        balanced = LoadRobotFile(robot_file)
    assert balanced.gravity_compensated_joints == ("r_shoulder_lift_joint",
                                                   "r_upper_arm_roll_joint")
    q0 = np.zeros(pr2.model.num_positions())
    # Independent: gravity's generalized force from the robot's MultibodyPlant (not the
    # reduced inverse dynamics that HoldingEfforts uses).
    plant = pr2.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    shoulder = -plant.CalcGravityGeneralizedForces(context)[
        plant.GetJointByName("r_shoulder_lift_joint").velocity_start()]
    problems = GravityProblems(pr2, q0, pr2.ActuatorLimits())
    (problem,) = [p for p in problems if p.startswith("r_shoulder_lift_joint")]
    assert problem.startswith(f"r_shoulder_lift_joint needs {abs(shoulder):.6g} N m against "
                              "gravity at q0; its effort limit is 30 N m")
    assert 50.0 < abs(shoulder) < 55.0
    # Held at q0 against gravity for 1 s: beyond the limit unless counterbalanced.
    times = np.array([0.0, 0.5, 1.0])
    Q = np.tile(q0, (3, 1))
    m = pr2.model.num_actuators()
    tau = np.tile(HoldingEfforts(pr2.MakeDynamics(), q0), (3, 1))
    plain = ReportLimits(pr2, times, Q, np.zeros((3, m)), tau)
    lift = plain.Find("effort", "r_shoulder_lift_joint")
    assert lift.largest_excess == pytest.approx(abs(shoulder) - 30.0, rel=1e-9)
    counterbalanced = ReportLimits(balanced, times, Q, np.zeros((3, m)), tau)
    assert counterbalanced.Find("effort", "r_shoulder_lift_joint") is None
    assert counterbalanced.gravity_compensated == ("r_shoulder_lift_jointdot",
                                                   "r_upper_arm_roll_jointdot")
    bad = tmp_path / "bad.toml"
    bad.write_text(robot_file.read_text().replace("r_upper_arm_roll_joint", "r_wheel"))
    with pytest.raises(ValueError, match=r"bad\.toml: field 'gravity_compensated_joints': "
                                         r"gravity compensation of 'r_wheel'"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            LoadRobotFile(bad)


# ---- support polygon, centre of mass, zero-moment point ---------------------------------------
def test_polygon_margins_in_closed_form():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    points = np.array([[1.0, 0.5], [0.2, 0.6], [1.0, -0.3], [2.5, 0.5], [3.0, 2.0]])
    np.testing.assert_allclose(PolygonMargins(square, points),
                               [0.5, 0.2, -0.3, -0.5, -1.0], atol=1e-15)
    # A triangle: the distance to the line through (−0.1, 0.195), (0.15, 0).
    triangle = np.array([[-0.1, -0.195], [0.15, 0.0], [-0.1, 0.195]])
    a, b = triangle[1], triangle[2]
    p = np.array([0.05, 0.05])
    d = abs((b[0] - a[0]) * (a[1] - p[1]) - (a[0] - p[0]) * (b[1] - a[1])) / math.dist(a, b)
    assert PolygonMargin(triangle, p) == pytest.approx(min(d, p[0] + 0.1), abs=1e-15)


def _TriangleMargin(p):
    """The wristbot's support triangle (wheels' outer edges at x = −0.1, y = ±0.195; the caster
    at (0.15, 0)), in closed form."""
    rear = p[0] + 0.1
    sides = [abs(0.195 * (0.15 - p[0]) - 0.25 * (s * p[1])) / math.hypot(0.195, 0.25)
             for s in (1, -1)]
    return min(rear, *sides)


def test_the_support_polygon_and_the_centre_of_mass(wristbot, wristbot_file):
    support = SupportPolygonOf(wristbot)
    hull = np.asarray(support.hull)
    expected = {(-0.1, -0.195), (0.15, 0.0), (-0.1, 0.195)}
    assert {tuple(np.round(v, 12) + 0.0) for v in hull} == expected
    # At rest, the margin of the raw plant's centre of mass; the ZMP is on it.
    Q = np.tile(Q0, (4, 1))
    Q[:, 2] = 0.7  # the base turned: the margin is the same in the base's frame
    Q[:, :2] = [1.0, -2.0]
    margins = CalcSupportMargins(wristbot, np.arange(4) * LOG, Q, np.zeros((4, 5)))
    plant = _RawPlant(wristbot_file.read_text())
    context = plant.CreateDefaultContext()
    for name, value in zip(("shoulder", "elbow", "wrist"), Q0[3:]):
        plant.GetJointByName(name).set_angle(context, value)
    c = plant.CalcCenterOfMassPositionInWorld(context)
    np.testing.assert_allclose(margins.com_margin, _TriangleMargin(c), atol=1e-12)
    np.testing.assert_allclose(margins.zmp_margin, margins.com_margin, atol=1e-12)
    R = np.array([[math.cos(0.7), -math.sin(0.7)], [math.sin(0.7), math.cos(0.7)]])
    np.testing.assert_allclose(margins.com_W, np.tile(R @ c[:2] + [1.0, -2.0], (4, 1)),
                               atol=1e-12)
    # The same margin as the stance check's (mm_drake.robots.stance) at its home configuration.
    home = CalcSupportMargins(wristbot, [0.0], [support.q])
    assert home.com_margin[0] == pytest.approx(support.margin, abs=1e-12)


def test_the_zero_moment_point_of_an_accelerating_base(wristbot, wristbot_file):
    """The base drives straight along its heading φ0 with the arm still: every body translates
    with the acceleration a(t) e, so the floor's force passes through the centre of mass C
    along m (a e − g) and the ZMP is C − h a(t) e / g (h: C's height). With a = k t (the
    momentum quadratic in t, which central differences take exactly) the ZMP reaches the rear
    edge x = −0.1 at t* = (c_x + 0.1) g / (h k)."""
    phi0, k = 0.4, 20.0
    times = np.arange(0.0, 1.0 + LOG / 2, LOG)
    e = np.array([math.cos(phi0), math.sin(phi0)])
    Q = np.tile(Q0, (len(times), 1))
    Q[:, 2] = phi0
    Q[:, :2] = (k * times ** 3 / 6.0)[:, None] * e
    ETA = np.zeros((len(times), 5))
    ETA[:, 0] = k * times ** 2 / 2.0
    margins = CalcSupportMargins(wristbot, times, Q, ETA)
    plant = _RawPlant(wristbot_file.read_text())
    context = plant.CreateDefaultContext()
    for name, value in zip(("shoulder", "elbow", "wrist"), Q0[3:]):
        plant.GetJointByName(name).set_angle(context, value)
    c = plant.CalcCenterOfMassPositionInWorld(context)  # in the base's frame
    zmp_B = c[:2][None, :] - (c[2] * k * times / GRAVITY)[:, None] * [1.0, 0.0]
    inside = slice(1, -1)  # the ends are one-sided differences
    np.testing.assert_allclose(margins.zmp_margin[inside],
                               [_TriangleMargin(p) for p in zmp_B[inside]], atol=1e-9)
    R = np.array([[math.cos(phi0), -math.sin(phi0)], [math.sin(phi0), math.cos(phi0)]])
    np.testing.assert_allclose(margins.zmp_W[inside], (zmp_B @ R.T + Q[:, :2])[inside],
                               atol=1e-9)
    np.testing.assert_allclose(margins.com_margin, _TriangleMargin(c), atol=1e-12)
    t_star = (c[0] + 0.1) * GRAVITY / (c[2] * k)
    assert 0.2 < t_star < 0.9
    (tip,) = margins.Crossings()
    assert tip.kind == "zero_moment_point" and tip.name == "zmp_margin"
    assert t_star <= tip.first_time < t_star + LOG
    assert margins.Summary()["zero_moment_point"]["first_negative_time"] == tip.first_time
    assert margins.Summary()["center_of_mass"]["first_negative_time"] is None
    # The report of a run counts it as a crossing.
    report = ReportLimits(wristbot, times, Q, ETA, np.zeros((len(times), 5)), support=margins)
    assert report.First() == tip and report.crossings == (tip,)


def test_a_run_reports_its_support_margins(wrist_run, wristbot):
    _, _, (result, _) = wrist_run
    margins = CalcSupportMargins(wristbot, result.times, result.q, result.eta)
    np.testing.assert_array_equal(result.support_margin, margins.com_margin)
    np.testing.assert_array_equal(result.zmp_margin, margins.zmp_margin)
    assert result.units["support_margin"] == "m"
    summary = result.limits.AsDict()["support"]
    assert summary["center_of_mass"]["smallest"] == pytest.approx(np.min(result.support_margin))
    # A robot without a support polygon says why.
    loop = BuildClosedLoop(PioneerCyton5Dof(), Constant([0.0, 0.0, 0.0]), 4.0, 4.0)
    bare = Simulate(loop, 0.05, q0=[0.9, -0.4, 1.45, 0.25, -0.25])
    assert bare.support_margin is None and "ground contacts are not read" in (
        bare.limits.support_note)



def test_from_urdf_refuses_a_locked_joint_outside_its_limits():
    """A locked joint's value outside its <limit> is refused when the robot is built, naming
    the joint, the value and the limits; limits="warn" builds it with a LimitWarning."""
    import warnings

    from mm_drake.robots import FromUrdf
    from mm_drake.robots.limits import LimitError, LimitWarning
    from mm_drake.robots.tiago import TIAGO_URDF_URI

    options = dict(base="differential_drive", end_effector="arm_tool_link",
                   locked_joints={"head_1_joint": 5.0},
                   wheel_joints=("wheel_left_joint", "wheel_right_joint"),
                   point_mass_links=("base_antenna_left_link", "base_antenna_right_link"))
    with pytest.raises(LimitError, match=r"'head_1_joint' = 5 rad is outside its limits "
                                         r"\[-1.309, 1.309\] rad"):
        FromUrdf(TIAGO_URDF_URI, **options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = FromUrdf(TIAGO_URDF_URI, limits="warn", **options)
    assert robot.locked_joints == {"head_1_joint": 5.0}
    assert any(issubclass(w.category, LimitWarning) and "head_1_joint" in str(w.message)
               for w in caught)
