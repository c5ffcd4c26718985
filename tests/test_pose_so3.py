"""The 6-D task "pose_so3" on TIAGo and the Ridgeback + UR5: its error e = (p_d − p_WE,
Log(R_d R_WEᵀ)) and rates, the control law imposing eq. 10 in those coordinates, the pose
trajectories (PoseCircle, PosePointToPoint), the closed-form derivatives of B, and the null-space
mode "joint_limits" with the robots' URDF limits.

References: Drake (RotationMatrix, AngleAxis) for the error; central differences along the motion
q(t) = q + S η t + ½ (S a + Ṡ η) t², η(t) = η + a t (exact to second order at t = 0) for ė and ë;
dual numbers and finite differences for D_j B and the gradients; numpy for the projector.

Tolerances: central differences with step h of O(1) smooth functions: 1e-7 for first derivatives
(h = 1e-5: truncation ~h² e''' and round-off ~ε/h, ~1e-10), 1e-5 for second differences
(h = 1e-4: round-off 4ε/h² ~ 1e-8 times |e| and truncation ~h²); exact formulas: 1e-12.
"""

import inspect
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from mm_drake.analysis import verification as V
from mm_drake.codegen import GenerationCounts
from mm_drake.control.task_space import SingularityDamping, TaskSpaceLaw
from mm_drake.kinematics import so3
from mm_drake.kinematics.scalar import AUTODIFF, FLOAT, Dual, DualOf, Tangent, Value
from mm_drake.robots import PioneerCyton5Dof, RidgebackUr5, Tiago
from mm_drake.robots.robot import Robot
from mm_drake.scenarios.scenario import Scenario
from mm_drake.systems.closed_loop import BuildClosedLoop
from mm_drake.systems.controller import TaskSpaceControl, TaskSpaceController
from mm_drake.trajectories import (
    Circle,
    Constant,
    PointToPoint,
    PoseCircle,
    PosePointToPoint,
    PoseTrajectory,
)

TOL = 1e-12


def _Circle(model, q):
    """A PoseCircle near the end effector at q (the tool's orientation nodding twice a lap)."""
    X = model.CalcEndEffectorPose(q)
    return PoseCircle(X.translation() + [0.1, 0.5, 0.05], 0.5, 8.0, phase=-math.pi / 2,
                      orientation=RollPitchYaw(0.2, -0.3, 0.4), tilt=0.3, tilt_cycles=2,
                      vertical_amplitude=0.1)


def _States(robot, num, seed):
    """(q, η, a) inside the joint limits (as the closed-loop checks start)."""
    rng = np.random.default_rng(seed)
    model = robot.model
    lower, upper = robot.position_limits()
    high = model.position_sampling_ranges()
    finite = np.isfinite(lower) & np.isfinite(upper)
    width = np.where(finite, upper - lower, 0.0)
    lo = np.where(finite, lower + 0.1 * width, -high)
    hi = np.where(finite, upper - 0.1 * width, high)
    m = model.num_actuators()
    for _ in range(num):
        yield rng.uniform(lo, hi), rng.uniform(-0.5, 0.5, m), rng.uniform(-1.0, 1.0, m)


def _Path(model, q, eta, a, t):
    """(q(t), η(t)) with q̇ = S η, η̇ = a at t = 0, exact to second order."""
    qdot = model.CalcQdot(q, eta)
    qddot = model.CalcS(q) @ a + model.CalcSdot(q, eta) @ eta
    return q + qdot * t + 0.5 * qddot * t * t, eta + a * t


def _ErrorByDrake(model, trajectory, q, t):
    """e = (p_d − p_WE, angle · axis of R_d R_WEᵀ), from Drake's RotationMatrix and AngleAxis."""
    X, X_d = model.CalcEndEffectorPose(q), trajectory.CalcPose(t)
    angle_axis = (X_d.rotation() @ X.rotation().inverse()).ToAngleAxis()
    return np.concatenate([X_d.translation() - X.translation(),
                           angle_axis.angle() * angle_axis.axis()])


def _Desired(trajectory, t):
    return [trajectory.EvalDerivative(t, k)[:, 0].tolist() for k in range(3)]


def _BTildeTimes(model, q, e_R, trajectory, t, x):
    """B̃ x = blockdiag(I, J_l(e_R)⁻¹ R_e) B x (numpy, R_e by Drake)."""
    X, X_d = model.CalcEndEffectorPose(q), trajectory.CalcPose(t)
    R_e = (X_d.rotation() @ X.rotation().inverse()).matrix()
    Bx = model.CalcB(q) @ x
    J_inv = np.array(so3.LeftJacobianInverseSO3(list(e_R), FLOAT))
    return np.concatenate([Bx[:3], J_inv @ R_e @ Bx[3:]])


@pytest.mark.parametrize("name", ["tiago", "ridgeback"])
def test_error_rates_are_the_derivatives_along_the_motion(name, request):
    """e = Drake's (p_d − p, angle·axis(R_d Rᵀ)); ė = d/dt e and ë = h − B̃ η̇ by central
    differences along the motion with η̇ = a and the desired pose moving (PoseCircle)."""
    robot = request.getfixturevalue(name)
    model = robot.model
    worst = [0.0, 0.0, 0.0]
    for q, eta, a in _States(robot, 12, seed=1):
        trajectory = _Circle(model, q)
        t0 = 1.3
        r_d, rdot_d, rddot_d = _Desired(trajectory, t0)
        e, ed, h, _, _ = model.TaskErrorTerms(list(q), list(eta), r_d, rdot_d, rddot_d, FLOAT)

        def E(dt, trajectory=trajectory, q=q, eta=eta, a=a, t0=t0):
            return _ErrorByDrake(model, trajectory, _Path(model, q, eta, a, dt)[0], t0 + dt)

        worst[0] = max(worst[0], np.max(np.abs(np.array(e) - E(0.0))))
        step = 1e-5
        ed_fd = (E(step) - E(-step)) / (2 * step)
        worst[1] = max(worst[1], np.max(np.abs(np.array(ed) - ed_fd)))
        step = 1e-4
        edd_fd = (E(step) - 2 * E(0.0) + E(-step)) / step**2
        edd = np.array(h) - _BTildeTimes(model, q, np.array(e[3:]), trajectory, t0, a)
        worst[2] = max(worst[2], np.max(np.abs(edd - edd_fd)) / (1 + np.max(np.abs(edd))))
    assert worst[0] < TOL and worst[1] < 1e-7 and worst[2] < 1e-5, worst


def test_to_velocity_solves_the_task_rows(tiago):
    """to_velocity maps v to u with B̃ a = v ⇔ B a = u: for a = B⁺ u, B̃ a = v."""
    model = tiago.model
    for q, eta, _ in _States(tiago, 5, seed=2):
        trajectory = _Circle(model, q)
        r_d, rdot_d, rddot_d = _Desired(trajectory, 0.7)
        e, _, _, to_velocity, _ = model.TaskErrorTerms(list(q), list(eta), r_d, rdot_d,
                                                        rddot_d, FLOAT)
        v = np.random.default_rng(3).normal(size=6)
        a = np.linalg.pinv(model.CalcB(q)) @ np.array(to_velocity(list(v)))
        np.testing.assert_allclose(_BTildeTimes(model, q, np.array(e[3:]), trajectory, 0.7, a),
                                   v, atol=1e-12)


@pytest.mark.parametrize("null_space", ["damping", "joint_limits", "manipulability"])
def test_the_law_imposes_eq_10_in_the_so3_coordinates(tiago, null_space):
    """With a = the law's acceleration (full SPD gains, no singularity damping), the error along
    the motion with η̇ = a satisfies ë + K_d ė + K_p e = 0 (second differences of Drake's e):
    eq. 10 holds exactly in e = (p_d − p, Log(R_d Rᵀ)), whatever the null-space term."""
    model = tiago.model
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6))
    Kp = A @ A.T + 3.0 * np.eye(6)
    Kd = np.diag(rng.uniform(2.0, 6.0, 6))
    law = TaskSpaceLaw(model, Kp, Kd, null_space=null_space,
                       damping=SingularityDamping(0.0, 0.0),
                       position_limits=tiago.position_limits())
    worst = 0.0
    for q, eta, _ in _States(tiago, 6, seed=5):
        trajectory = _Circle(model, q)
        t0 = 2.1
        r_d, rdot_d, rddot_d = _Desired(trajectory, t0)
        a = np.array(law.Acceleration(list(q), list(eta), r_d, rdot_d, rddot_d, FLOAT)[0])

        def E(dt, trajectory=trajectory, q=q, eta=eta, a=a, t0=t0):
            return _ErrorByDrake(model, trajectory, _Path(model, q, eta, a, dt)[0], t0 + dt)

        e0 = E(0.0)
        ed = (E(1e-5) - E(-1e-5)) / 2e-5
        edd = (E(1e-4) - 2 * e0 + E(-1e-4)) / 1e-8
        residual = edd + Kd @ ed + Kp @ e0
        worst = max(worst, np.max(np.abs(residual)) / (1 + np.max(np.abs(edd))))
    assert worst < 1e-5, worst


@pytest.mark.parametrize("null_space", ["joint_limits", "manipulability"])
def test_generated_control_equals_the_generic_law(tiago, null_space):
    """The float controller runs the function generated from TaskSpaceControl: the same bits as
    the generic law on floats, and the AutoDiffXd controller's values, at random states and
    moving desired poses."""
    c = TaskSpaceController(tiago, 4.0, [4.0, 5.0, 6.0, 4.0, 5.0, 6.0], null_space=null_space)
    c_ad = c.ToAutoDiffXd()
    ws = c.dynamics.CreateWorkspace()
    for q, eta, _ in _States(tiago, 6, seed=6):
        desired = _Desired(_Circle(tiago.model, q), 0.4)
        lists = [list(q), list(eta)] + desired
        got = c.CalcControl(*lists)
        generic = TaskSpaceControl(c.law, c.dynamics, ws, *lists, FLOAT)
        assert got["tau"] == list(generic[0]) and got["a"] == list(generic[5])
        ad = c_ad.CalcControl(*lists)
        np.testing.assert_allclose([Value(x) for x in ad["tau"]], got["tau"], rtol=1e-12,
                                   atol=1e-9)
        np.testing.assert_allclose([Value(x) for x in ad["posture_error"]],
                                   got["posture_error"], atol=1e-14)


def test_linearize_and_eq_10_checks_on_tiago_and_the_ridgeback(tiago, ridgeback):
    """`verify`'s closed-loop checks with the SO(3) task: the simulated error is eq. 10's
    analytic solution per coordinate, every joint stays inside its URDF limits, and Linearize
    gives the prescribed eigenvalues."""
    for robot in (tiago, ridgeback):
        eq10, limits = V.CheckClosedLoop(robot, duration=1.5)
        assert eq10.passed and eq10.max_error < 1e-7, eq10
        assert limits.passed and limits.max_error > 0.0, limits
        result = V.CheckLinearizedEigenvalues(robot)
        assert result.passed and result.max_error < 1e-9, result


def test_initial_check_state_is_inside_the_limits(tiago, ridgeback):
    for robot in (tiago, ridgeback):
        q0, eta0 = V.ClosedLoopCheckState(robot)
        lower, upper = robot.position_limits()
        finite = np.isfinite(lower)
        width = (upper - lower)[finite]
        assert np.all(q0[finite] >= lower[finite] + 0.15 * width - 1e-12)
        assert np.all(q0[finite] <= upper[finite] - 0.15 * width + 1e-12)
        assert np.all(eta0 == 0.05)


# ---- D_j B and the null-space gradients ---------------------------------------------------------
@pytest.mark.parametrize("task", ["pose_so3", "position", "pose"])
def test_B_directional_derivatives_equal_dual_numbers_and_differences(task):
    """D_j B = Σ_k ∂B/∂q_k S_kj: the closed form on the geometric Jacobian (pose_so3, position)
    or dual numbers (pose) equals dual numbers through B = J_r S, and central differences."""
    robots = [Tiago(task=task), RidgebackUr5(task=task)]
    for robot in robots:
        model = robot.model
        worst_dual = worst_fd = 0.0
        for q in V.RandomConfigurations(model, 10, seed=7):
            DB = model.BDirectionalDerivatives(list(q), FLOAT)
            S = model.CalcS(q)
            for j in range(model.num_actuators()):
                B_dual = model.BRows([Dual(x, t) for x, t in zip(q, S[:, j])], DualOf(FLOAT))
                ref = np.array([[Tangent(b) for b in row] for row in B_dual])
                worst_dual = max(worst_dual, np.max(np.abs(np.array(DB[j]) - ref)))
                fd = (model.CalcB(q + 1e-6 * S[:, j]) - model.CalcB(q - 1e-6 * S[:, j])) / 2e-6
                worst_fd = max(worst_fd, np.max(np.abs(np.array(DB[j]) - fd)))
        assert worst_dual < TOL and worst_fd < V.TOL_FD, (robot.name, worst_dual, worst_fd)


def _Projector(model, q):
    B = model.CalcB(q)
    return np.eye(model.num_actuators()) - np.linalg.pinv(B) @ B


def test_null_space_terms_are_the_gradients_projected(tiago):
    """a(k) − a(0) = (I − B⁺ B) (k g) for each term of "joint_limits" alone: g the gradient of
    ½ log det(B Bᵀ + ε² I) along S's columns by central differences, and −Sᵀ∇V of the limit
    bands (the depth of each joint in the band next to its nearer limit, by numpy)."""
    model = tiago.model
    lower, upper = tiago.position_limits()
    width = np.where(np.isfinite(lower), upper - lower, np.inf)
    options = dict(null_space="joint_limits", null_space_damping=0.0,
                   damping=SingularityDamping(0.0, 0.0), position_limits=(lower, upper))
    base = TaskSpaceLaw(model, 4.0, 4.0, limit_gain=0.0, log_manipulability_gain=0.0, **options)
    logdet = TaskSpaceLaw(model, 4.0, 4.0, limit_gain=0.0, log_manipulability_gain=3.0,
                          **options)
    bands = TaskSpaceLaw(model, 4.0, 4.0, limit_gain=50.0, log_manipulability_gain=0.0,
                         **options)
    rng = np.random.default_rng(8)
    pushed = 0
    for q, eta, _ in _States(tiago, 8, seed=9):
        # Put some joints into their bands (β = 0.1 of the range next to a limit).
        for i in (3, 5, 9):
            q[i] = (lower[i] + 0.03 * width[i]) if rng.uniform() < 0.5 else (
                upper[i] - 0.05 * width[i])
        r_d, rdot_d, rddot_d = _Desired(_Circle(model, q), 0.2)
        args = (list(q), list(eta), r_d, rdot_d, rddot_d, FLOAT)
        a0 = np.array(base.Acceleration(*args)[0])
        P = _Projector(model, q)
        S = model.CalcS(q)

        def F(x):
            B = model.CalcB(x)
            return 0.5 * np.linalg.slogdet(B @ B.T + 1e-6 * np.eye(6))[1]

        g = np.array([(F(q + 1e-6 * S[:, j]) - F(q - 1e-6 * S[:, j])) / 2e-6 for j in range(10)])
        np.testing.assert_allclose(np.array(logdet.Acceleration(*args)[0]) - a0, P @ (3.0 * g),
                                   atol=1e-6)
        finite = np.isfinite(width)
        low_band = np.where(finite, lower + 0.1 * np.where(finite, width, 0.0), -np.inf)
        high_band = np.where(finite, upper - 0.1 * np.where(finite, width, 0.0), np.inf)
        depth = np.maximum(q - high_band, 0.0) + np.minimum(q - low_band, 0.0)
        pushed += int(np.count_nonzero(depth))
        np.testing.assert_allclose(np.array(bands.Acceleration(*args)[0]) - a0,
                                   P @ (-50.0 * S.T @ depth), atol=1e-9)
    assert pushed >= 24


def test_joint_limit_mode_options_are_checked(tiago):
    model = tiago.model
    with pytest.raises(ValueError, match="needs position_limits"):
        TaskSpaceLaw(model, 4.0, 4.0, null_space="joint_limits")
    with pytest.raises(ValueError, match="each 11 numbers with lower <= upper"):
        TaskSpaceLaw(model, 4.0, 4.0, null_space="joint_limits",
                     position_limits=(np.zeros(10), np.ones(10)))
    with pytest.raises(ValueError, match="lower <= upper"):
        TaskSpaceLaw(model, 4.0, 4.0, null_space="joint_limits",
                     position_limits=(np.ones(11), np.zeros(11)))
    with pytest.raises(ValueError, match=r"limit_margin β must be in \(0, 0.5\)"):
        TaskSpaceLaw(model, 4.0, 4.0, null_space="joint_limits", limit_margin=0.5,
                     position_limits=tiago.position_limits())
    with pytest.raises(ValueError, match="limit_gain k_l"):
        TaskSpaceLaw(model, 4.0, 4.0, limit_gain=-1.0)
    # The controller takes its robot's limits, and its copies keep them.
    c = TaskSpaceController(tiago, 4.0, 4.0, null_space="joint_limits")
    for got, want in zip(c.law.position_limits, tiago.position_limits()):
        assert np.array_equal(got, want)
    c_ad = c.ToAutoDiffXd()
    assert c_ad.law.Key() == c.law.Key()


def test_position_limits_from_the_urdf_equal_drakes(tiago, ridgeback):
    """UrdfRobot reads the limits from the URDF's <limit>; Robot's (from Drake's plant) agree;
    the base pose is unbounded; TIAGo's torso lift is [0, 0.35] m."""
    for robot in (tiago, ridgeback):
        lower, upper = robot.position_limits()
        lo_drake, hi_drake = Robot.position_limits(robot)
        assert np.array_equal(lower, lo_drake) and np.array_equal(upper, hi_drake)
        assert np.all(np.isinf(lower[:3])) and np.all(np.isinf(upper[:3]))
        assert np.all(np.isfinite(lower[3:])) and np.all(upper[3:] > lower[3:])
    lower, upper = tiago.position_limits()
    assert (lower[3], upper[3]) == (0.0, 0.35)
    lower[3] = 5.0  # a copy
    assert tiago.position_limits()[0][3] == 0.0
    lower, upper = PioneerCyton5Dof().position_limits()
    assert list(upper) == [1000.0, 1000.0, np.inf, np.inf, np.inf]


# ---- pose trajectories ------------------------------------------------------------------------
def _Vee(W):
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


_TRAJECTORIES = {
    "circle": lambda: PoseCircle([0.2, -0.1, 0.8], 1.0, 20.0,
                                 orientation=RollPitchYaw(0.3, -0.5, 0.7), tilt=0.4,
                                 tilt_cycles=2, vertical_amplitude=0.1, vertical_cycles=3,
                                 phase=0.3),
    "circle_constant_heading": lambda: PoseCircle([0.0, 0.0, 1.0], 0.5, 10.0, tilt=0.2,
                                                  heading="constant", tilt_cycles=1.5),
    "circle_one_nod": lambda: PoseCircle([0.0, 0.0, 1.0], 0.5, 10.0, tilt=0.2, tilt_cycles=1),
    "point_to_point": lambda: PosePointToPoint(
        RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [0, 0, 1]),
        ([1, 2, 0.5], RollPitchYaw(-1, 0.5, 2).ToRotationMatrix().matrix()), 4.0),
}


@pytest.mark.parametrize("name", sorted(_TRAJECTORIES))
def test_pose_trajectory_rows_and_derivatives(name):
    """Rows: r_d = (p_d, Log R_d), ṙ_d = (ṗ_d, ω_d) with Ṙ_d = [ω_d]× R_d (central differences of
    CalcPose), and every higher derivative the central difference of the one below (orders 1-5:
    the closed forms of orders 0-2 and the general ones above agree)."""
    trajectory = _TRAJECTORIES[name]()
    assert isinstance(trajectory, PoseTrajectory) and trajectory.rows() == 6
    h = 1e-5
    for t in np.linspace(0.3, 3.7, 6):
        X = trajectory.CalcPose(t)
        rows = [trajectory.EvalDerivative(t, k)[:, 0] for k in range(7)]
        np.testing.assert_allclose(rows[0][:3], X.translation(), atol=TOL)
        R = np.array(so3.ExpSO3(list(rows[0][3:]), FLOAT)).reshape(3, 3)
        np.testing.assert_allclose(R, X.rotation().matrix(), atol=TOL)

        def Rot(s):
            return trajectory.CalcPose(s).rotation().matrix()

        w = _Vee((Rot(t + h) - Rot(t - h)) / (2 * h) @ Rot(t).T)
        np.testing.assert_allclose(rows[1][3:], w, atol=1e-9)
        p_dot = (trajectory.CalcPose(t + h).translation()
                 - trajectory.CalcPose(t - h).translation()) / (2 * h)
        np.testing.assert_allclose(rows[1][:3], p_dot, atol=1e-9)
        for k in range(1, 6):
            fd = (trajectory.EvalDerivative(t + h, k)[:, 0]
                  - trajectory.EvalDerivative(t - h, k)[:, 0]) / (2 * h)
            if k == 1:
                fd = fd[:3]
            want = rows[k + 1][: len(fd)]
            np.testing.assert_allclose(want, fd, atol=1e-7 * (1 + np.max(np.abs(want))))
        stacked = trajectory.EvalStacked(t)
        assert stacked == [*rows[0], *rows[1], *rows[2]]


@pytest.mark.parametrize("name", sorted(_TRAJECTORIES))
def test_pose_rows_are_generated_from_the_generic_implementation(name):
    """The rows of orders 0-2 (EvalStacked, EvalDerivative, the source's hot path) are the
    function generated from PoseTrajectory.StackedRows: bit for bit its float evaluation; its
    source is registered under the trajectory's kind."""
    trajectory = _TRAJECTORIES[name]()
    generated = trajectory.StackedRowsFunction()
    assert trajectory.Clone().StackedRowsFunction() is generated  # clones share it
    assert generated.__name__ == type(trajectory)._GENERATED_NAME + "_rows"
    assert "StackedRows" in inspect.getsource(generated)
    for t in np.linspace(0.0, 4.0, 17):
        rows = trajectory.StackedRows(float(t), FLOAT)
        assert list(generated((float(t),))) == rows
        assert trajectory.EvalStacked(float(t)) == rows
        assert trajectory.EvalDerivative(float(t), 2)[:, 0].tolist() == rows[12:]


# Pairs of one structure (class, heading, which numbers are 0, 1 or -1) and other numbers.
_SAME_STRUCTURE = {
    "circle": (
        lambda: PoseCircle([0.2, -0.1, 0.8], 0.7, 20.0, orientation=RollPitchYaw(0.3, -0.5, 0.7),
                           tilt=0.4, tilt_cycles=2, vertical_amplitude=0.1, vertical_cycles=3,
                           phase=0.3, t0=0.25),
        lambda: PoseCircle([-1.3, 2.4, 1.1], 1.6, 9.0, orientation=RollPitchYaw(-0.4, 0.2, 2.1),
                           tilt=-0.15, tilt_cycles=3.5, vertical_amplitude=0.04,
                           vertical_cycles=1.5, phase=-2.0, t0=0.5)),
    "point_to_point": (
        lambda: PosePointToPoint(RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [0.3, 0.2, 0.9]),
                                 ([1.4, 2.2, 0.5], RollPitchYaw(-0.7, 0.5, 2.0)), 4.0, t0=0.2),
        lambda: PosePointToPoint(RigidTransform(RollPitchYaw(-0.6, 0.4, 1.3), [-0.8, 0.4, 1.2]),
                                 ([0.6, -1.7, 0.7], RollPitchYaw(0.2, -0.3, -0.9)), 2.5, t0=0.5)),
}


@pytest.mark.parametrize("name", sorted(_SAME_STRUCTURE))
def test_pose_rows_of_other_numbers_share_one_generated_function(name):
    """Two pose trajectories of one structure and other numbers (radius, period, tilt, centre,
    orientation, ...): the second traces and compiles nothing (its numbers are the bound vector
    of the function generated for the first, mm_drake.codegen.Generated) and runs the same code,
    and each one's rows equal its generic StackedRows bit for bit (compiled and Python)."""
    first, second = (make() for make in _SAME_STRUCTURE[name])
    assert first.code_structure == second.code_structure
    assert first.parameters != second.parameters
    generated = first.StackedRowsFunction()
    before = GenerationCounts()
    other = second.StackedRowsFunction()
    assert GenerationCounts() == before  # nothing traced, compiled or loaded
    assert other.code_key == generated.code_key
    assert getattr(other, "python", other).__code__ is getattr(generated, "python",
                                                               generated).__code__
    assert type(other) is type(generated)  # compiled: the same C module
    for trajectory, fn in ((first, generated), (second, other)):
        for t in np.linspace(0.5, 2.5, 9):
            rows = trajectory.StackedRows(float(t), FLOAT)
            assert list(fn((float(t),))) == rows
            assert list(getattr(fn, "python", fn)((float(t),))) == rows
            assert trajectory.EvalStacked(float(t)) == rows
    # Another structure (a constant heading) is another function.
    if name == "circle":
        constant = PoseCircle([0.2, -0.1, 0.8], 0.7, 20.0, heading="constant", tilt=0.4,
                              tilt_cycles=2, phase=0.3, t0=0.25)
        assert constant.code_structure != first.code_structure
        assert constant.StackedRowsFunction().code_key != generated.code_key


def test_pose_circle_rotation_is_drakes_product():
    """R_d = Rz(ψ) Ry(β) R_0, the scalar product of the implementation against Drake's
    RotationMatrix products (ψ = θ + π/2, β = tilt sin(k (θ − phase)))."""
    R0 = RollPitchYaw(0.3, -0.5, 0.7).ToRotationMatrix()
    c = PoseCircle([1.0, 2.0, 0.8], 0.5, 10.0, orientation=R0, tilt=0.3, tilt_cycles=2,
                   phase=0.4)
    for t in np.linspace(0.0, 10.0, 11):
        theta = 0.4 + 2 * math.pi / 10.0 * t
        beta = 0.3 * math.sin(2 * (theta - 0.4))
        want = (RotationMatrix.MakeZRotation(theta + math.pi / 2)
                @ RotationMatrix.MakeYRotation(beta) @ R0).matrix()
        # Two products of unit-size entries in different orders: a few ulps apart.
        np.testing.assert_allclose(c.CalcPose(t).rotation().matrix(), want, atol=1e-15)


def test_pose_circle_geometry():
    """Heading "tangent": the tool turns with the travel direction (ω_d's z row = 2π/period)
    and nods about the heading frame's y axis; R_d(0) = Rz(phase + π/2) R_0 (the nod starts
    level); the circle is horizontal without a vertical amplitude."""
    R0 = RollPitchYaw(0.3, -0.5, 0.7).ToRotationMatrix()
    c = PoseCircle([1.0, 2.0, 0.8], 0.5, 10.0, orientation=R0, tilt=0.3, phase=-math.pi / 2)
    X = c.CalcPose(0.0)
    np.testing.assert_allclose(X.translation(), [1.0, 1.5, 0.8], atol=TOL)
    np.testing.assert_allclose(X.rotation().matrix(), R0.matrix(), atol=TOL)  # Rz(0) R_0
    for t in (0.0, 1.0, 3.3):
        rows = c.EvalDerivative(t, 1)[:, 0]
        assert rows[5] == pytest.approx(2 * math.pi / 10.0, abs=1e-15)
        assert rows[2] == 0.0
        # The nod's axis, H's y, points to the centre.
        p = c.CalcPose(t).translation()
        to_centre = (np.array([1.0, 2.0]) - p[:2]) / 0.5
        w_xy = rows[3:5]
        assert abs(w_xy @ np.array([to_centre[1], -to_centre[0]])) < 1e-12
    # Held: constant after its end, zero rates.
    held = PoseCircle([0, 0, 1], 0.5, 10.0, tilt=0.3, duration=2.0, hold=True)
    assert held.EvalStacked(5.0)[6:] == [0.0] * 12
    np.testing.assert_allclose(held.EvalStacked(5.0)[:6], held.EvalStacked(2.0)[:6], atol=TOL)


def test_pose_trajectories_refuse_bad_input():
    with pytest.raises(ValueError, match=r"center \(c_x, c_y, c_z\), m must have shape \(3,\)"):
        PoseCircle([0, 0], 1.0, 10.0)
    with pytest.raises(ValueError, match="orientation must be a rotation matrix"):
        PoseCircle([0, 0, 1], 1.0, 10.0, orientation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="orientation must be a rotation"):
        PoseCircle([0, 0, 1], 1.0, 10.0, orientation="up")
    with pytest.raises(ValueError, match="heading must be 'tangent' or 'constant'"):
        PoseCircle([0, 0, 1], 1.0, 10.0, heading=0.3)
    with pytest.raises(ValueError, match="tilt_cycles must be > 0"):
        PoseCircle([0, 0, 1], 1.0, 10.0, tilt_cycles=0)
    with pytest.raises(ValueError, match="half turn"):
        PosePointToPoint(RigidTransform(), RigidTransform(RotationMatrix.MakeZRotation(math.pi)),
                         1.0)
    with pytest.raises(ValueError, match="X1 must be a pose"):
        PosePointToPoint(RigidTransform(), [1, 2, 3], 1.0)
    # Rows given to 7 digits pass (projected to a rotation).
    R = np.round(RollPitchYaw(0.1, 0.2, 0.3).ToRotationMatrix().matrix(), 7)
    c = PoseCircle([0, 0, 1], 1.0, 10.0, orientation=R, phase=-math.pi / 2)
    np.testing.assert_allclose(c.CalcPose(0.0).rotation().matrix(), R, atol=1e-6)


def test_the_so3_task_needs_angular_rates_in_its_trajectory(tiago):
    """A PointToPoint's rate rows are its rows' derivatives, not (ω_d, ω̇_d): refused for
    "pose_so3", naming the fix; a Constant (zero rates) and a PoseTrajectory are accepted; the
    planar task takes any trajectory as before."""
    r0 = tiago.model.CalcPosture(np.zeros(11))
    with pytest.raises(ValueError, match="use a mm_drake.trajectories.PoseTrajectory"):
        BuildClosedLoop(tiago, PointToPoint(r0, r0 + 0.1, 1.0), 4.0, 4.0, null_space="damping")
    BuildClosedLoop(tiago, Constant(r0), 4.0, 4.0, null_space="damping", log_period=None)
    BuildClosedLoop(PioneerCyton5Dof(), Circle([0, 0], 1.0, 20.0), 4.0, 4.0, log_period=None)


def test_scenarios_name_pose_trajectories(tiago):
    """A Scenario builds pose trajectories from plain data (rotations as nested tuples) and
    passes controller options (the joint-limit gains) through."""
    scenario = Scenario(robot="tiago", trajectory={
        "kind": "pose_circle", "center": (0.5, 0.8, 0.9), "radius": 0.6, "period": 20.0,
        "orientation": ((0, 0, 1), (1, 0, 0), (0, 1, 0)), "tilt": 0.2},
        null_space="joint_limits", controller_options={"limit_gain": 80.0}, duration=2.0)
    trajectory = scenario.MakeTrajectory()
    assert isinstance(trajectory, PoseCircle) and trajectory.end_time() == 2.0
    loop = scenario.Build(tiago)
    assert loop.controller.law.limit_gain == 80.0
    p2p = Scenario(robot="tiago", trajectory={
        "kind": "pose_point_to_point", "X0": ((0, 0, 1), ((1, 0, 0), (0, 1, 0), (0, 0, 1))),
        "X1": ((0.1, 0, 1), ((1, 0, 0), (0, 1, 0), (0, 0, 1))), "duration": 1.0})
    assert isinstance(p2p.MakeTrajectory(), PosePointToPoint)
    with pytest.raises(ValueError, match="controller_options"):
        Scenario(controller_options={"null_space": "none"})


def test_autodiff_controller_through_the_so3_task(tiago):
    """The AutoDiffXd law at e = 0 (Log at the identity, J_l⁻¹ and its dual derivative at 0):
    finite derivatives, as Linearize needs."""
    model = tiago.model
    q = V.ClosedLoopCheckState(tiago)[0]
    law = TaskSpaceLaw(model, 4.0, 4.0, null_space="damping")
    from pydrake.autodiffutils import InitializeAutoDiff

    x = InitializeAutoDiff(np.concatenate([q, np.zeros(10)])).reshape(-1)
    r = model.CalcPosture(q).tolist()
    a = law.Acceleration(list(x[:11]), list(x[11:]), r, [0.0] * 6, [0.0] * 6, AUTODIFF)[0]
    G = np.array([v.derivatives() for v in a])
    assert G.shape == (10, 21) and np.all(np.isfinite(G)) and np.max(np.abs(G)) > 1.0


def test_error_terms_for_every_scalar_type(ridgeback):
    """TaskErrorTerms of pose_so3 on symbolic Expressions (selections as if_then_else) and on
    AutoDiffXd give the float values (and AutoDiffXd's derivatives those of differences)."""
    from pydrake.autodiffutils import InitializeAutoDiff
    from pydrake.symbolic import Expression, Variable

    from mm_drake.kinematics.scalar import SYMBOLIC

    model = ridgeback.model
    q, eta, _ = next(_States(ridgeback, 1, seed=11))
    desired = _Desired(_Circle(model, q), 0.9)
    e, ed, h, _, _ = model.TaskErrorTerms(list(q), list(eta), *desired, FLOAT)
    variables = [Variable(f"q{i}") for i in range(9)]
    symbolic = model.TaskErrorTerms([Expression(v) for v in variables],
                                    [Expression(float(x)) for x in eta], *desired, SYMBOLIC)
    env = dict(zip(variables, q))
    for got, want in zip(symbolic[:3], (e, ed, h)):
        np.testing.assert_allclose([x.Evaluate(env) for x in got], want, atol=1e-14)
    q_ad = InitializeAutoDiff(q).reshape(-1)
    e_ad = model.TaskErrorTerms(list(q_ad), list(eta), *desired, AUTODIFF)[0]
    np.testing.assert_allclose([x.value() for x in e_ad], e, atol=1e-15)
    G = np.array([x.derivatives() for x in e_ad])

    def E(x):
        return np.array(model.TaskErrorTerms(list(x), list(eta), *desired, FLOAT)[0])

    fd = np.column_stack([(E(q + 1e-6 * d) - E(q - 1e-6 * d)) / 2e-6 for d in np.eye(9)])
    np.testing.assert_allclose(G, fd, atol=V.TOL_FD)
