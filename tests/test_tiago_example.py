"""The TIAGo scenario (mm_drake.scenarios.tiago_example): its stated numbers, its convergence
(eq. 10 per coordinate), its joint limits over a whole lap, its figures and its plain-data
Scenario.

Tolerances: the logged error follows eq. 10's analytic solution to the integrator's accuracy
(1e-6 relative; seen 2e-8 on errors of 0.1): 1e-6. The final error after 5 s is the analytic
solution's, e^(−10) (e0 + (ė0 + 2 e0) 5) <= 1.2e-4 per coordinate: bound 2e-4.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from mm_drake.analysis import verification as V
from mm_drake.analysis.plots import DrawJointLimits, DrawPostureError
from mm_drake.robots import Tiago
from mm_drake.scenarios.example_run import RunExample
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE, TIAGO_TOP_SPEED
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.trajectories import PoseCircle


def test_the_stated_start(tiago):
    """The module docstring's numbers: p_WE(q0), the initial error (0.099, −0.049, 0.050) m and
    0.158 rad about (0.45, 0, 0.89), every arm joint >= 0.8 rad and the torso 0.15 m inside its
    limits, the initial rates ṙ_d(0) = (0.31 m/s along x; 0.31 rad/s about z, 0.19 rad/s nod)."""
    model, C = tiago.model, TIAGO_EXAMPLE
    q0 = np.array(C.q0)
    X = model.CalcEndEffectorPose(q0)
    np.testing.assert_allclose(X.translation(), [0.601, 0.369, 0.880], atol=5e-4)
    trajectory = C.MakeTrajectory()
    X_d = trajectory.CalcPose(0.0)
    np.testing.assert_allclose(X_d.translation() - X.translation(), [0.099, -0.049, 0.050],
                               atol=5e-4)
    angle_axis = (X_d.rotation() @ X.rotation().inverse()).ToAngleAxis()
    assert angle_axis.angle() == pytest.approx(0.158, abs=5e-4)
    np.testing.assert_allclose(angle_axis.axis(), [0.45, 0.0, 0.89], atol=5e-3)
    lower, upper = tiago.position_limits()
    margin = np.minimum(q0 - lower, upper - q0)
    assert margin[3] == pytest.approx(0.15) and np.all(margin[4:] >= 0.8)
    rates = trajectory.EvalDerivative(0.0, 1)[:, 0]
    np.testing.assert_allclose(rates[:3], [2 * math.pi / 20, 0.0, 2 * math.pi / 20 * 0.1],
                               atol=1e-12)
    assert rates[5] == pytest.approx(2 * math.pi / 20)
    assert math.hypot(rates[3], rates[4]) == pytest.approx(0.3 * 2 * 2 * math.pi / 20)
    # The tool's approach axis (its z) points along the direction of travel at the start.
    np.testing.assert_allclose(X_d.rotation().matrix()[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    assert isinstance(X_d.rotation(), RotationMatrix)


def test_a_whole_lap_keeps_every_joint_inside_its_limits(tiago):
    """The whole 20 s lap: every logged joint position inside the URDF's limits (the torso, the
    closest, stays 0.04 m away), the error converged to eq. 10's analytic solution, the base
    below TIAGo's top speed."""
    C = TIAGO_EXAMPLE
    result = C.Run(robot=tiago)
    margin = V.JointLimitMargin(tiago, result.q)
    assert margin > 0.03, margin
    e, ed = result.posture_error, result.posture_error_rate
    kp, kd = C.natural_frequency**2, 2 * C.natural_frequency
    analytic = np.column_stack([V.AnalyticErrorOfEq10(result.times, e[0, i], ed[0, i], kp, kd)
                                for i in range(6)])
    assert np.max(np.abs(e - analytic)) < 1e-6
    assert np.max(np.abs(e[result.times > 10.0])) < 1e-7
    assert np.max(np.abs(result.eta[:, 0])) < 0.6 * TIAGO_TOP_SPEED
    assert np.min(result.manipulability) > 1.5


def test_short_run_converges_and_writes_its_figures(tiago, tmp_path):
    run = RunExample(TIAGO_EXAMPLE, tmp_path, "tiago_example", duration=5.0, robot=tiago)
    names = {p.name for p in run.files}
    for stem in ("posture_error", "path", "actuators", "constraint_and_manipulability",
                 "joint_limits"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    assert {"tiago_example.npz", "tiago_example.csv"} <= names
    summary = run.summary
    assert max(map(abs, summary["final_error"])) < 2e-4
    assert max(map(abs, summary["initial_error"])) > 0.1
    assert summary["joint_limit_margin"] > 0.03
    # The 6-D error figure: a position panel in m and an orientation panel in rad.
    fig = DrawPostureError(run.result)
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
    assert labels == ["position error [m]", "orientation error [rad]"]
    legends = [t.get_text() for ax in fig.axes if ax.get_legend()
               for t in ax.get_legend().get_texts()]
    assert legends == ["e x_E", "e y_E", "e z_E", "e θ_x_E", "e θ_y_E", "e θ_z_E"]
    assert "Log(R_d R_WEᵀ)" in fig.axes[0].get_title()
    # The joint-limit figure: the 8 limited joints, each inside [0, 1] of its range.
    fig = DrawJointLimits(run.result, tiago.position_limits(), margin=0.1)
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label().endswith("joint")]
    assert len(lines) == 8
    assert all(0.0 < ln.get_ydata().min() and ln.get_ydata().max() < 1.0 for ln in lines)


def test_the_scenario_is_the_run_its_numbers_describe(tiago):
    """The Scenario builds the closed loop its numbers describe, built by hand: the same
    samples, bit for bit."""
    C = replace(TIAGO_EXAMPLE, duration=1.0)
    options = {k: v for k, v in C.trajectory.items() if k != "kind"}
    by_hand = BuildClosedLoop(tiago, PoseCircle(**options, duration=1.0), 4.0 * np.eye(6),
                              4.0 * np.eye(6), null_space="joint_limits",
                              null_space_damping=2.0, limit_gain=100.0, limit_margin=0.1,
                              log_manipulability_gain=2.0, desired_input="stacked")
    direct = Simulate(by_hand, 1.0, q0=C.q0, eta0=C.eta0, accuracy=C.accuracy)
    via = C.Run(robot=tiago)
    np.testing.assert_array_equal(direct.q, via.q)
    np.testing.assert_array_equal(direct.posture_error, via.posture_error)


def test_the_scenario_refuses_a_robot_of_another_task():
    with pytest.raises(ValueError, match="the robot given has the task 'pose'; the scenario's "
                                         "robot 'tiago' has the task 'pose_so3'"):
        TIAGO_EXAMPLE.Build(Tiago(task="pose"))
