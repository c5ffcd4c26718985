"""The receding-horizon controller (mm_drake/planning/mpc.py): TIAGo drives its gripper 1.2 m
forward while a pole appears beside its path; the distance is checked from the logged states by
a separate DistanceQuery of the world as it is (the pole placed in W), the goal from the logged
q by the model's forward kinematics, the rate from the records; the pieces of the QP against
independent computations (finite differences, the planner's AutoDiffXd goal rows, eq. 9, a
query with the obstacle in the world)."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial

from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.planning import EndEffectorGoal
from mm_drake.planning.mpc import (
    MPC_STATUS_CODES,
    BuildMpcClosedLoop,
    MovingObstacle,
    MpcOptions,
    ObstacleAt,
    RecedingHorizonQp,
    SimulateMpc,
)
from mm_drake.planning.transcription import GoalRows
from mm_drake.robots import Tiago
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
from mm_drake.scene import Cylinder, DistanceQuery, RobotCollisionGeometry, Scene

DURATION = 6.0  # s of simulated time
APPEARS = 0.6  # s: the pole appears then, 0.6 m ahead of the base's front
POLE_XY = (0.9, -0.35)  # m: on the straight route the base would overlap it by ~2 cm
REQUIRED_CLEARANCE = 0.05  # m, checked at every logged step
# The MPC keeps 0.08 m at its knots (every other knot of 0.1 s); the 3 cm between that and the
# required clearance is the margin for what the knots do not see: the state moving between
# them, the linearization of d along the plan, and the first knot's state after a sudden
# appearance.
MPC_DISTANCE = 0.08
GOAL_TIME = 4.5  # s: from then on (to DURATION) the gripper stays within the tolerances below
POSITION_TOLERANCE = 0.01  # m
ROTATION_TOLERANCE = 0.01  # rad


@pytest.fixture(scope="module")
def tiago():
    return Tiago()


def _Limits(robot):
    # TIAGo's description gives the base no limits: its published top speed (1 m/s) and 1 rad/s.
    lim = robot.ActuatorLimits()
    return ActuatorLimits(lim.names, lim.effort, (1.0, 1.0) + tuple(lim.velocity[2:]))


def _Goal(robot):
    q0 = np.array(TIAGO_EXAMPLE.q0)
    X0 = robot.model.CalcEndEffectorPose(q0)
    return EndEffectorGoal(target=RigidTransform(RotationMatrix(X0.rotation().matrix()),
                                                 np.array(X0.translation()) + [1.2, 0.0, 0.0]))


POLE = Cylinder("pole", radius=0.1, length=1.6, xyz=(0.0, 0.0, 0.8))


@pytest.fixture(scope="module")
def mpc_run(tiago):
    options = MpcOptions(limits=_Limits(tiago), acceleration_limits=(1.0, 1.0) + (2.0,) * 8,
                         minimum_distance=MPC_DISTANCE, intervals=10, distance_stride=2)
    still = PiecewisePolynomial.ZeroOrderHold([0.0, 10.0], np.array(
        [[POLE_XY[0]] * 2, [POLE_XY[1]] * 2, [0.0, 0.0]]))
    moving = MovingObstacle(POLE, still, appears=APPEARS)
    q0 = np.array(TIAGO_EXAMPLE.q0)
    loop = BuildMpcClosedLoop(tiago, _Goal(tiago), options=options, moving_obstacles=[moving],
                              posture=q0, log_period=0.01)
    run = SimulateMpc(loop, DURATION, q0=q0)
    print("\n" + run.summary.Words())
    return loop, run


def test_keeps_the_distance_from_the_appearing_pole(tiago, mpc_run):
    loop, run = mpc_run
    # The world as it is after the pole appeared, in a query of its own (the MPC reads the pole
    # from its port and moves the robot into the pole's frame instead).
    pole = loop.moving_obstacles[0]
    assert pole.PoseInWorld(APPEARS - 0.01) is None
    world = Scene((pole.PoseInWorld(APPEARS),), name="world")
    assert world.obstacles[0].xyz == (*POLE_XY, 0.8)
    check = DistanceQuery(tiago, world, influence_distance=5.0,
                          collision=RobotCollisionGeometry(tiago))
    after = run.times >= APPEARS
    assert after.sum() >= 400
    d = np.array([check.Calc(q, np.zeros(len(q))).Closest() for q in run.q[after]])
    assert np.all(np.isfinite(d))
    print(f"closest approach {d.min():.4f} m (required {REQUIRED_CLEARANCE} m)")
    assert d.min() >= REQUIRED_CLEARANCE
    # The pole mattered: the straight route to the goal's base position passes within the
    # required clearance.
    straight = np.array(TIAGO_EXAMPLE.q0)
    straight[0] = POLE_XY[0]
    assert check.Calc(straight, np.zeros(len(straight))).Closest() < REQUIRED_CLEARANCE
    # The MPC's own clearance at its samples is the same distance (its moved-robot query).
    records = run.records
    seen = records["clearance"][:, 0][records["t"] >= APPEARS]
    assert seen.min() >= REQUIRED_CLEARANCE


def test_reaches_the_goal(tiago, mpc_run):
    loop, run = mpc_run
    goal = _Goal(tiago)
    rows = GoalRows(tiago.model, goal)
    late = run.times >= GOAL_TIME
    errors = np.array([rows.Error(q) for q in run.q[late]])
    position = np.linalg.norm(errors[:, :3], axis=1)
    rotation = np.linalg.norm(errors[:, 3:], axis=1)
    print(f"goal error after {GOAL_TIME} s: position <= {position.max():.4f} m, rotation <= "
          f"{rotation.max():.4f} rad")
    assert position.max() <= POSITION_TOLERANCE
    assert rotation.max() <= ROTATION_TOLERANCE


def test_rate_solves_and_torques(tiago, mpc_run):
    loop, run = mpc_run
    options = loop.controller.options
    records = run.records
    t = records["t"]
    # One solve per period in [0, DURATION): the run ends at DURATION before its update.
    assert len(t) == round(DURATION * options.rate)
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), options.period, rtol=0, atol=1e-9)
    status = records["status"][:, 0]
    assert set(status.tolist()) <= set(MPC_STATUS_CODES.values())
    summary = run.summary
    assert summary.solves == len(t)
    assert sum(summary.status_counts.values()) == len(t)
    assert math.isclose(summary.achieved_rate, options.rate, rel_tol=1e-9)
    assert summary.median_solve_time > 0.0 and summary.max_solve_time >= \
        summary.median_solve_time
    assert 0.0 < summary.median_cpu_time <= summary.max_cpu_time
    np.testing.assert_allclose(summary.median_solve_time,
                               np.median(records["solve_time"][:, 0]), rtol=0, atol=0)
    # Every torque keeps the effort limits, and a solved step's is eq. 9 at the measured state
    # for the planned a0 (knot 0 is the measured state: the limits hold exactly there).
    dynamics = tiago.MakeDynamics()
    effort = np.array(_Limits(tiago).effort)
    n = tiago.model.num_positions()
    tau = records["tau"]
    assert np.all(np.abs(tau) <= effort * (1.0 + 1e-9))
    for k in range(0, len(t), 25):
        if status[k] == MPC_STATUS_CODES["fallback"]:
            continue
        x = records["x"][k]
        expected = dynamics.CalcInverseDynamicsTorque(x[:n], x[n:], records["etadot"][k])
        np.testing.assert_allclose(tau[k], expected, rtol=1e-9, atol=1e-9)


def test_pieces_against_independent_computations(tiago):
    q0 = np.array(TIAGO_EXAMPLE.q0)
    problem = RecedingHorizonQp(tiago, _Goal(tiago), moving_obstacles=[POLE],
                                options=MpcOptions(intervals=4, limits=_Limits(tiago),
                                                   collision_geometry="spheres"))
    ws = problem.CreateWorkspace()
    rng = np.random.default_rng(3)
    N, m, n = problem.N, problem.m, problem.n
    q = q0 + rng.normal(0.0, 0.1, n)
    eta = rng.normal(0.0, 0.3, m)
    a = rng.normal(0.0, 0.5, (N, m))
    # The rollout's linearization against central differences of the rollout itself (step
    # 1e-6: truncation ~1e-12, round-off ~1e-10).
    Q, H, Qz, Hz = problem.Rollout(q, eta, a)
    worst = 0.0
    for z in range(N * m):
        da = np.zeros(N * m)
        da[z] = 1e-6
        Qp, Hp, _, _ = problem.Rollout(q, eta, a + da.reshape(N, m))
        Qm, Hm, _, _ = problem.Rollout(q, eta, a - da.reshape(N, m))
        worst = max(worst, np.max(np.abs((Qp - Qm) / 2e-6 - Qz[:, :, z])),
                    np.max(np.abs((Hp - Hm) / 2e-6 - Hz[:, :, z])))
    assert worst <= 1e-8
    # The goal's error and its Jacobian against the planner's rows on AutoDiffXd.
    E, D = problem.GoalErrors(Q)
    rows = GoalRows(tiago.model, _Goal(tiago))
    for k in range(len(Q)):
        e, J = rows(Q[k])
        np.testing.assert_allclose(E[k], e, rtol=0, atol=1e-12)
        np.testing.assert_allclose(D[k], J, rtol=0, atol=1e-12)
    # The torque rows are eq. 9.
    T, t0 = problem.TorqueRows(ws, q, eta)
    expected = tiago.MakeDynamics().CalcInverseDynamicsTorque(q, eta, a[0])
    np.testing.assert_allclose(T @ a[0] + t0, expected, rtol=1e-10, atol=1e-9)
    # The moving obstacle's distances (the robot moved into the pole's frame) against a query
    # of the pole placed in the world, its pose after 0.3 s at its rates: sphere covers against
    # a cylinder are closed forms in Drake, so both agree to round-off (GJK's convex hulls
    # would differ by its tolerance, ~1e-6 m).
    state = np.array([0.9, 0.2, 0.7, 0.3, -0.2, 0.5, 1.0])
    pose = state[:3] + 0.3 * state[3:6]
    world = DistanceQuery(tiago, Scene((ObstacleAt(POLE, pose),), name="w"),
                          collision=RobotCollisionGeometry(tiago, "spheres"),
                          influence_distance=0.3,
                          closest_per_link=True)
    near = q0.copy()
    near[:3] = (pose[0] - 0.55, pose[1] + 0.1, 0.3)
    d, Jd = problem.DistanceRows(ws, near, 0.3, state)
    reference = world.Calc(near, np.zeros(n))
    assert len(reference) >= 3
    order, ref_order = np.argsort(d), np.argsort(reference.distance)
    np.testing.assert_allclose(d[order], reference.distance[ref_order], rtol=0, atol=1e-12)
    np.testing.assert_allclose(Jd[order], reference.Jd[ref_order], rtol=0, atol=1e-12)
    # An absent obstacle has no rows.
    state[6] = 0.0
    assert problem.DistanceRows(ws, near, 0.3, state)[0].size == 0


@pytest.mark.parametrize("kwargs, words", [
    (dict(rate=0.0), "rate must be > 0"),
    (dict(rate=-5.0), "rate must be > 0"),
    (dict(rate=float("nan")), "rate must be finite"),
    (dict(horizon=0.0), "horizon must be > 0"),
    (dict(horizon=float("nan")), "horizon must be finite"),
    (dict(horizon=0.005), "shorter than one control step"),
    (dict(intervals=0), "intervals must be an integer >= 1"),
    (dict(acceleration_limits=float("nan")), "acceleration_limits must be a finite number"),
    (dict(minimum_distance=0.4), "influence_distance"),
    (dict(solver="cplex"), "solver must be one of"),
    (dict(speeds="yes"), "speeds must be True or False"),
])
def test_bad_options(kwargs, words):
    with pytest.raises(ValueError, match=words):
        MpcOptions(**kwargs)


def test_bad_arguments(tiago):
    goal = _Goal(tiago)
    with pytest.raises(ValueError, match="trajectory must have 3 rows"):
        MovingObstacle(POLE, PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((2, 2))))
    with pytest.raises(ValueError, match="appears"):
        MovingObstacle(POLE, None, appears=float("nan"))
    with pytest.raises(ValueError, match="goal must be an EndEffectorGoal or a BaseGoal"):
        RecedingHorizonQp(tiago, "forward")
    with pytest.raises(ValueError, match="options must be an MpcOptions"):
        RecedingHorizonQp(tiago, goal, options={"rate": 100})
    with pytest.raises(ValueError, match="posture"):
        RecedingHorizonQp(tiago, goal, posture=[0.0, float("nan")])
    loop = BuildMpcClosedLoop(tiago, goal, options=MpcOptions(intervals=2))
    with pytest.raises(ValueError, match="q0"):
        SimulateMpc(loop, 0.05, q0=[math.nan] * tiago.model.num_positions())
    with pytest.raises(ValueError, match="duration must be > 0"):
        SimulateMpc(loop, 0.0, q0=TIAGO_EXAMPLE.q0)
    with pytest.raises(ValueError, match="unknown integrator 'rk45'"):
        SimulateMpc(loop, 0.05, q0=TIAGO_EXAMPLE.q0, integrator="rk45")


def test_bad_ports(tiago):
    from pydrake.systems.analysis import Simulator

    from mm_drake.planning.mpc import RecedingHorizonController

    controller = RecedingHorizonController(tiago, _Goal(tiago), moving_obstacles=[POLE],
                                           options=MpcOptions(intervals=2))
    x = np.concatenate([TIAGO_EXAMPLE.q0, np.zeros(tiago.model.num_actuators())])

    def Initialize(x, obstacles):
        # The initialization event is the first solve.
        context = controller.CreateDefaultContext()
        controller.get_plant_state_input_port().FixValue(context, x)
        if obstacles is not None:
            controller.get_obstacles_input_port().FixValue(context, obstacles)
        Simulator(controller, context).Initialize()
        return context

    far = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="'obstacles' is not connected"):
        Initialize(x, None)
    with pytest.raises(ValueError, match="'obstacles' holds non-finite values"):
        Initialize(x, far[:5] + [math.nan, 1.0])
    bad = x.copy()
    bad[3] = math.nan
    with pytest.raises(ValueError, match="'plant_state' holds non-finite values"):
        Initialize(bad, far)
    # With good inputs the first solve's record holds a finite τ, solved.
    context = Initialize(x, far)
    record = controller.record_layout.Split(controller.GetOutputPort("record").Eval(context))
    assert np.all(np.isfinite(record["tau"])) and record["status"][0] == 0


def test_moving_obstacle_states():
    from pydrake.systems.analysis import Simulator

    from mm_drake.planning.mpc import MovingObstacleSource

    # A pole crossing at (0, -0.8, 0.1) m/s from t = 0 to 10 s, present from 1 s to 4 s.
    line = PiecewisePolynomial.FirstOrderHold([0.0, 10.0], np.array([[1.5, 1.5], [1.5, -6.5],
                                                                     [0.0, 1.0]]))
    pole = MovingObstacle(POLE, line, appears=1.0, vanishes=4.0)
    np.testing.assert_allclose(pole.State(2.0), [1.5, -0.1, 0.2, 0.0, -0.8, 0.1, 1.0],
                               rtol=0, atol=1e-12)
    assert pole.State(0.5)[6] == 0.0 and pole.State(4.0)[6] == 0.0
    # Held outside the trajectory's span, at rest.
    np.testing.assert_allclose(pole.State(12.0)[:6], [1.5, -6.5, 1.0, 0, 0, 0], rtol=0,
                               atol=1e-12)
    placed = pole.PoseInWorld(2.0)
    assert placed.xyz == pytest.approx((1.5, -0.1, 0.8), abs=1e-12)
    assert placed.rpy == pytest.approx((0.0, 0.0, 0.2), abs=1e-12)
    source = MovingObstacleSource([pole, MovingObstacle(POLE, line)])
    context = source.CreateDefaultContext()
    context.SetTime(2.0)
    simulator = Simulator(source, context)
    simulator.Initialize()
    value = source.GetOutputPort("obstacles").Eval(context)
    np.testing.assert_array_equal(value[:7], pole.State(2.0))
    assert value[13] == 1.0
    with pytest.raises(ValueError, match="with a trajectory"):
        MovingObstacleSource([MovingObstacle(POLE)])
    with pytest.raises(ValueError, match="must be before vanishes"):
        MovingObstacle(POLE, line, appears=3.0, vanishes=2.0)
