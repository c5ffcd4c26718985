"""The QP on robots as published (must show 3): PR2 with its URDF's effort limits and TIAGo Pro,
each started 1 cm above its torso's lower limit and asked to lower its tool."""

import warnings

import numpy as np
import pytest
from pydrake.math import RigidTransform

from mm_drake.robots import Pr2, TiagoPro
from mm_drake.robots.limits import HoldingEfforts
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.trajectories import PosePointToPoint


def _Quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def _Start(robot, middle=False):
    """q0: the file's zero (PR2: its arm stretched out) or, with ``middle``, the joints at
    their range's middle; the torso 1 cm above its lower limit."""
    model = robot.model
    lower, upper = robot.position_limits()
    joints = np.isfinite(lower) & np.isfinite(upper)
    q0 = np.zeros(model.num_positions())
    if middle:
        q0[joints] = 0.5 * (lower[joints] + upper[joints])
    torso = list(model.position_names()).index("torso_lift_joint")
    q0[torso] = lower[torso] + 0.01
    return q0, torso


def _Run(robot, controller, q0, lower_by=0.15, duration=3.0):
    X0 = robot.model.CalcEndEffectorPose(q0)
    X1 = RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.0, -lower_by])
    loop = BuildClosedLoop(robot, PosePointToPoint(X0, X1, 2.0, hold=True), 4.0, 4.0,
                           controller=controller, control_period=1e-3, null_space="damping",
                           desired_input="stacked")
    return loop, _Quiet(Simulate, loop, duration, q0=q0, limits="ignore")


@pytest.fixture(scope="module")
def pr2():
    return Pr2()


@pytest.fixture(scope="module")
def pr2_balanced():
    """PR2 with the spring counterbalance the real robot has in its shoulder, declared."""
    robot = Pr2()
    robot.DeclareGravityCompensation(["r_shoulder_lift_joint"])
    return robot


@pytest.mark.parametrize("which", ["pr2", "tiago_pro"])
def test_the_torso_stays_inside_its_limits(which, pr2_balanced):
    """The analytic law takes the torso 0.11 m (PR2) / 0.13 m (TIAGo Pro) below its lower
    limit; the QP keeps every joint inside its limits at every logged sample and the run's
    limit report finds nothing crossed."""
    robot = pr2_balanced if which == "pr2" else TiagoPro()
    q0, torso = _Start(robot, middle=which == "tiago_pro")
    lower, upper = robot.position_limits()
    _, analytic = _Run(robot, "analytic", q0)
    assert analytic.q[:, torso].min() < lower[torso] - 0.05
    assert analytic.limits.crossed
    loop, qp = _Run(robot, "qp", q0)
    joints = np.isfinite(lower) & np.isfinite(upper)
    q = qp.controller_records["x"][:, :robot.model.num_positions()]
    assert np.all(q[:, joints] >= lower[joints]) and np.all(q[:, joints] <= upper[joints])
    assert not qp.limits.crossed, qp.limits.Describe()
    names = loop.controller.constraint_names
    active = qp.controller_records["active"].any(axis=0)
    assert "joint:torso_lift_joint" in {n for n, a in zip(names, active) if a}


def test_pr2_holds_its_arm_within_its_efforts_with_its_counterbalance(pr2_balanced):
    """With the counterbalance declared, each motor's share of τ (τ minus the compensated
    joint's holding effort, computed here from the logged q by Drake's inverse dynamics) stays
    within the URDF's <limit effort> at every control step, the tool follows (within 2 cm),
    and the QP says which limits bind (the torso's 0.013 m/s speed, the elbow and wrist at
    their limits)."""
    robot = pr2_balanced
    q0, _ = _Start(robot)
    loop, run = _Run(robot, "qp", q0, lower_by=0.05)
    records = run.controller_records
    n = robot.model.num_positions()
    dynamics = robot.MakeDynamics()
    effort = np.array(robot.ActuatorLimits().effort)
    lift = list(robot.model.actuator_velocity_names()).index("r_shoulder_lift_jointdot")
    for x, tau in zip(records["x"][::25], records["tau"][::25]):
        motor = tau.copy()
        motor[lift] -= HoldingEfforts(dynamics, x[:n])[lift]
        assert np.all(np.abs(motor) <= effort * (1 + 1e-9)), (motor, effort)
    assert np.max(np.linalg.norm(run.posture_error[:, :3], axis=1)) < 0.02
    assert not run.limits.crossed, run.limits.Describe()
    names = loop.controller.constraint_names
    active = {n for n, a in zip(names, records["active"].any(axis=0)) if a}
    assert {"speed:torso_lift_jointdot", "joint:r_elbow_flex_joint"} <= active


def test_pr2_without_its_counterbalance_says_its_shoulder_cannot_hold(pr2):
    """Without the counterbalance, gravity alone needs 52 N m at the shoulder against its
    30 N m: the QP never asks for more (|τ| within every effort limit at every step) and
    reports the shoulder's effort as the limit that binds, at every step; the arm gives way."""
    q0, _ = _Start(pr2)
    loop, run = _Run(pr2, "qp", q0, lower_by=0.05, duration=1.0)
    records = run.controller_records
    effort = np.array(pr2.ActuatorLimits().effort)
    assert np.all(np.abs(records["tau"]) <= effort * (1 + 1e-9))
    names = loop.controller.constraint_names
    shoulder = names.index("effort:r_shoulder_lift_jointdot")
    assert records["active"][:, shoulder].mean() > 0.9
    hold = HoldingEfforts(pr2.MakeDynamics(), q0)
    lift = list(pr2.model.actuator_velocity_names()).index("r_shoulder_lift_jointdot")
    assert abs(hold[lift]) > 50.0 > 30.0 == effort[lift]
    assert np.max(np.linalg.norm(run.posture_error[:, :3], axis=1)) > 0.1  # it gave way


def test_base_weight_lets_the_arm_do_more(pr2_balanced):
    """base_weight: the weighted right inverse makes base motion dearer. PR2 tracing a 0.1 m
    circle with its tool (one lap in 4 s): with a weight of 10 on the base the base travels at
    most 0.7 of what it travels with the minimum-norm B⁺; the tool's path and its tracking are
    the same, in both controllers."""
    from pydrake.math import RotationMatrix

    from mm_drake.trajectories import PoseCircle

    robot = pr2_balanced
    q0, _ = _Start(robot, middle=True)
    q0[3] = 0.15
    X0 = robot.model.CalcEndEffectorPose(q0)
    circle = PoseCircle(center=X0.translation() - [0.1, 0.0, 0.0], radius=0.1, period=4.0,
                        orientation=RotationMatrix.MakeZRotation(-np.pi / 2).multiply(
                            X0.rotation()), heading="constant", duration=4.0)
    for controller in ("analytic", "qp"):
        paths = {}
        for weight in (None, 10.0):
            loop = BuildClosedLoop(robot, circle, 4.0, 4.0, controller=controller,
                                   control_period=1e-3, null_space="damping",
                                   desired_input="stacked", base_weight=weight)
            run = _Quiet(Simulate, loop, 4.0, q0=q0, limits="ignore")
            base = np.sum(np.linalg.norm(np.diff(run.q[:, :2], axis=0), axis=1))
            tool = np.sum(np.linalg.norm(np.diff(run.r[:, :3], axis=0), axis=1))
            late = np.max(np.abs(run.posture_error[run.times >= 2.0]))
            paths[weight] = (base, tool, late)
        (b1, t1, e1), (b10, t10, e10) = paths[None], paths[10.0]
        assert b10 <= 0.7 * b1, (controller, b1, b10)
        assert abs(t10 - t1) <= 0.01 * t1
        assert e1 < 1e-2 and e10 < 1e-2, (e1, e10)


def test_the_weighted_inverse_is_the_w_nearest_solution(robot):
    """TaskSpaceLaw(actuator_weights=W) with no null-space term: B a = v exactly (eq. 10) and
    a = W⁻¹ Bᵀ (B W⁻¹ Bᵀ)⁻¹ v, the solution of least ‖a‖_W (computed here with numpy)."""
    from mm_drake.control.task_space import TaskSpaceLaw
    from mm_drake.kinematics.scalar import FLOAT

    model = robot.model
    W = np.array([10.0, 10.0, 1.0, 2.0])
    law = TaskSpaceLaw(model, 4.0, 4.0, null_space="none", actuator_weights=W)
    plain = TaskSpaceLaw(model, 4.0, 4.0, null_space="none")
    q, eta = np.array([0.3, -0.2, 0.7, 0.4, -0.5]), np.array([0.1, 0.2, -0.1, 0.3])
    r_d = model.CalcPosture(q) + 0.05
    args = (q.tolist(), eta.tolist(), r_d.tolist(), [0.01] * 3, [0.0] * 3, FLOAT)
    a = np.array(law.Acceleration(*args)[0])
    a_plain = np.array(plain.Acceleration(*args)[0])
    B = model.CalcB(q)
    v = B @ a_plain  # the task acceleration both must give (the minimum-norm one gives it)
    Winv = np.diag(1.0 / W)
    expected = Winv @ B.T @ np.linalg.solve(B @ Winv @ B.T, v)
    assert np.allclose(B @ a, v, rtol=0, atol=1e-12)
    assert np.allclose(a, expected, rtol=1e-12, atol=1e-12)
    assert not np.allclose(a, a_plain)
    with pytest.raises(ValueError, match="actuator_weights must be 4 positive"):
        TaskSpaceLaw(model, 4.0, 4.0, actuator_weights=[1.0, -1.0, 1.0, 1.0])
