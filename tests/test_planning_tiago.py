"""TIAGo around a box (issue 15, must show 2): from rest at the TIAGo example's start to a
gripper pose behind a box 1.8 m tall that stands between the robot and the target. The guess
(GoalConfiguration, BaseRoute, InterpolatedGuess) routes around the box; PlanTrajectory plans
on the kinematic model; the whole-body QP with the same scene tracks the plan's pose in the
contact twin (Drake's MultibodyPlant with SAP contact, the box real collision geometry), which
reaches the goal without touching the box.

Why the kinematic variant: the motion is slow against TIAGo's motors (its efforts are checked
from eq. 9 in the plan, and kept by the QP when it runs), and the kinematic program is solved
in seconds at this size (eight knots, 120 distance rows per point: 3 584 inequality rows).
Why SNOPT: IPOPT (its linear solver SPRAL) spent most of a minute per iteration on this
program; SNOPT converges within the 400 major iterations allowed (60 left it at 7.5e-6).

Why the plan keeps 0.3 m and the QP 0.05 m: the QP tracks the end effector's pose only, and
resolves the redundancy its own way (eq. 11's damped null space), so the twin's base does not
follow the plan's exactly (measured 0.26 m of tracking error on the way, at 0.8 m/s); a
plan that kept the QP's own 5 cm ran the twin's arm into the QP's distance barrier at the box's
corner, where it stopped. The margin is the plan's allowance for that.
"""

import time
import warnings
from dataclasses import replace

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from mm_drake.contact.closed_loop import BuildContactClosedLoop, SimulateContact
from mm_drake.control.qp import QpOptions
from mm_drake.planning import (
    BaseRoute,
    EndEffectorGoal,
    GoalConfiguration,
    InterpolatedGuess,
    PlacementGrid,
    PlanOptions,
    PlanTrajectory,
)
from mm_drake.planning.transcription import DistanceRows
from mm_drake.robots import Tiago
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
from mm_drake.scene import Box, DistanceQuery, Scene

#: The box: 0.3 m deep, 1.2 m wide, 1.8 m tall (TIAGo's tool reaches about 1.70 m at most:
#: 20 000 configurations within the joint limits sampled, the highest climbed by gradient
#: steps), its near face 1.15 m ahead of the start.
BOX = Scene((Box("box", size=(0.3, 1.2, 1.8), xyz=(1.3, 0.0, 0.9)),), name="box")
#: The target: 0.55 m behind the box's far face, at the start's tool orientation.
TARGET_POSITION = (2.0, 0.0, 0.9)
PLAN_D_MIN = 0.3
QP_D_MIN = QpOptions().minimum_distance
DURATION = 12.0
SETTLE = 2.0


def _Quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def problem():
    robot = Tiago()
    q0 = np.array(TIAGO_EXAMPLE.q0, dtype=float)
    X0 = robot.model.CalcEndEffectorPose(q0)
    target = RigidTransform(RotationMatrix(X0.rotation().matrix()), TARGET_POSITION)
    goal = EndEffectorGoal(target)
    options = PlanOptions(knots=8, dynamics="kinematic", duration=DURATION,
                          objective="effort", minimum_distance=PLAN_D_MIN,
                          influence_distance=PLAN_D_MIN + 0.2, solver="snopt",
                          max_iterations=400)
    return robot, q0, target, goal, options


@pytest.fixture(scope="module")
def guess(problem):
    robot, q0, _, goal, options = problem
    start = time.perf_counter()
    # The goal configuration keeps the controller's distance: the robot ends at rest there,
    # where the QP tracks exactly; the plan moves it as far as its own margin needs.
    q_goal = GoalConfiguration(robot, q0, goal, scene=BOX, options=replace(
        options, minimum_distance=QP_D_MIN, influence_distance=0.3))
    goal_seconds = time.perf_counter() - start
    rows = DistanceRows(robot, BOX, options.influence_distance)
    start = time.perf_counter()
    route = BaseRoute(robot, q0, q_goal, rows, options.minimum_distance)
    print(f"\nguess: goal configuration {goal_seconds:.1f} s, route "
          f"{time.perf_counter() - start:.1f} s through {np.round(route, 3).tolist()}")
    return q_goal, route, rows


@pytest.fixture(scope="module")
def plan(problem, guess):
    robot, q0, _, goal, options = problem
    q_goal, _, _ = guess
    start = time.perf_counter()
    plan = PlanTrajectory(robot, q0, goal, scene=BOX, options=options,
                          goal_configuration=q_goal)
    print(f"\nplan: {time.perf_counter() - start:.1f} s; {plan!r}; {plan.attempts[-1].Words()}")
    return plan


@pytest.fixture(scope="module")
def twin(plan):
    robot = Tiago(wheel_level=True)
    q0 = np.concatenate([plan.q[0], [0.0, 0.0]])  # the wheels' angles start at 0
    loop = BuildContactClosedLoop(robot, plan.PostureTrajectory(), 4.0, 4.0, controller="qp",
                                  scene=BOX, null_space="damping")
    start = time.perf_counter()
    run = _Quiet(SimulateContact, loop, DURATION + SETTLE, q0=q0)
    print(f"\ntwin: {time.perf_counter() - start:.1f} s for {DURATION + SETTLE} s "
          f"(real-time factor {run.stats['real_time_factor']:.2f})")
    return robot, loop, run


def test_the_box_is_in_the_way_and_too_far_to_reach_over(problem, guess):
    robot, q0, _, _, options = problem
    q_goal, _, rows = guess
    # Straight from the start to the goal configuration, the robot goes through the box.
    Q, _, _ = InterpolatedGuess(robot, q0, q_goal, np.linspace(0.0, 1.0, 41))
    assert min(float(np.min(rows(q)[0])) for q in Q) < 0.0
    # From every base position in front of the box (its near face at x = 1.15 m, the base's
    # radius 0.27 m) the target is out of the arm's reach, box or no box.
    grid = PlacementGrid(robot, TARGET_POSITION, np.linspace(-0.5, 0.85, 10),
                         np.linspace(-0.6, 0.6, 7), iterations=100)
    assert not grid["reached"].any()
    assert np.min(grid["error"]) > 0.1


def test_the_guess_routes_around_the_box(problem, guess):
    robot, q0, _, _, options = problem
    q_goal, route, rows = guess
    assert len(route) >= 3  # at least one way-point
    Q, H, _ = InterpolatedGuess(robot, q0, q_goal, np.linspace(0.0, 1.0, 97), route)
    # It goes around: a way-point beside the box (|y| beyond its half width 0.6 m and the
    # base's radius 0.27 m), and its whole path, where the straight one went through the box,
    # is clear of it (the planner's spheres, and the hulls by a query of its own). It keeps
    # less than the 5 cm its ends keep (measured 2.7 cm: the arm, interpolated from the start's
    # posture to the goal's, swings near the box's corner on the last leg; the plan fixes that).
    assert any(abs(p[1]) > 0.6 + 0.27 for p in route[1:-1])
    assert min(float(np.min(rows(q)[0])) for q in Q) > 0.0
    check = DistanceQuery(robot, BOX, influence_distance=5.0)
    assert min(check.Calc(q, np.zeros_like(q)).distance.min() for q in Q) > 0.0
    # ... and it starts and ends where it should, at rest.
    assert np.array_equal(Q[0], q0) and np.allclose(Q[-1], q_goal, rtol=0, atol=1e-12)
    assert np.max(np.abs(H[[0, -1]])) <= 1e-12


def test_the_plan_keeps_its_constraints_and_ends_at_the_goal(problem, plan):
    robot, q0, target, _, _ = problem
    assert plan.attempts[-1].success and plan.attempts[-1].solver == "SNOPT"
    assert max(plan.violations["knots"].values()) <= 1e-6
    # Distances at the knots from a query of its own (the controller's hulls, which the
    # planner's spheres cover): at least the plan's d_min.
    check = DistanceQuery(robot, BOX, influence_distance=5.0)
    d = [check.Calc(q, np.zeros_like(q)).distance.min() for q in plan.q]
    assert min(d) >= PLAN_D_MIN - 1e-6
    # Between the knots the cubic dips below the knots' bound: measured 9.7 mm at 8 knots.
    assert plan.violations["between"]["distances"] <= 0.02
    # The base goes around the box: beside it (|y| > its half width 0.6 m + the base's radius)
    # somewhere between the box's faces.
    times = np.linspace(0.0, plan.duration, 121)
    beside = [abs(plan.State(t)[0][1]) for t in times if 1.0 < plan.State(t)[0][0] < 1.6]
    assert beside and min(beside) > 0.6 + 0.27
    # The last knot's tool pose (Drake's plant of the URDF) is the target.
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    positions = np.zeros(plant.num_positions())
    positions[robot.PlantPositionOrder(plant)] = plan.q[-1]
    plant.SetPositions(context, positions)
    X = plant.GetFrameByName(robot.end_effector).CalcPoseInWorld(context)
    assert np.linalg.norm(X.translation() - target.translation()) <= 1e-6
    angle = (target.rotation() @ X.rotation().inverse()).ToAngleAxis().angle()
    assert angle <= 1e-6
    assert np.max(np.abs(plan.eta[-1])) <= 1e-9  # at rest


def test_the_twin_reaches_the_goal_without_touching_the_box(problem, twin):
    _, _, target, _, _ = problem
    robot, loop, run = twin
    # The box's force on the robot, every plant step (1 ms): none, ever.
    steps = round((DURATION + SETTLE) / loop.twin.parameters.time_step) + 1
    assert run.obstacle_force.shape == (steps, 3)
    assert np.all(run.obstacle_force == 0.0)
    # The distance at every logged step (a query of its own on the twin's logged state): the
    # QP keeps its d_min (its barrier at the 1 ms hold; measured the plan's margin kept).
    check = DistanceQuery(robot, BOX, influence_distance=5.0)
    d = np.array([check.Calc(q, np.zeros_like(q)).distance.min() for q in run.q])
    print(f"\ntwin: minimum clearance {d.min():.4f} m")
    assert d.min() > QP_D_MIN - 1e-3
    # The tool's final pose in the twin's own kinematics (its plant, its logged positions):
    # measured 1.0 mm and 6 mrad from the target after 2 s of settling.
    context = loop.plant.CreateDefaultContext()
    loop.plant.SetPositions(context, run.plant_positions[-1])
    X = loop.plant.GetFrameByName(robot.end_effector).CalcPoseInWorld(context)
    position_error = np.linalg.norm(X.translation() - target.translation())
    angle = (target.rotation() @ X.rotation().inverse()).ToAngleAxis().angle()
    print(f"twin: final tool error {position_error * 1e3:.2f} mm, {angle * 1e3:.2f} mrad; "
          f"largest tracking error on the way "
          f"{np.max(np.linalg.norm(run.posture_error[:, :3], axis=1)):.3f} m")
    assert position_error <= 5e-3
    assert angle <= 0.02


def test_the_guess_refuses_bad_input(problem):
    robot, q0, _, goal, options = problem
    with pytest.raises(ValueError, match=r"GoalConfiguration: q0 must have shape \(11,\)"):
        GoalConfiguration(robot, q0[:5], goal)
    with pytest.raises(ValueError, match=r"GoalConfiguration: q0 must be finite; entries \[3\]"):
        GoalConfiguration(robot, np.where(np.arange(11) == 3, np.nan, q0), goal)
    with pytest.raises(ValueError, match="goal must be an EndEffectorGoal or a BaseGoal"):
        GoalConfiguration(robot, q0, TARGET_POSITION)
    with pytest.raises(ValueError, match="EndEffectorGoal: target has 3 numbers"):
        GoalConfiguration(robot, q0, EndEffectorGoal(TARGET_POSITION))
    with pytest.raises(ValueError, match=r"BaseRoute: q_goal must have shape \(11,\)"):
        BaseRoute(robot, q0, q0[:3], None, 0.05)
    with pytest.raises(ValueError, match="BaseRoute: minimum_distance must be > 0"):
        BaseRoute(robot, q0, q0, None, 0.0)
    with pytest.raises(ValueError, match="times must be at least 2 increasing numbers from 0"):
        InterpolatedGuess(robot, q0, q0, [0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="times must be at least 2 increasing numbers from 0"):
        InterpolatedGuess(robot, q0, q0, [0.5, 1.0])
    with pytest.raises(ValueError, match=r"route\[1\] must have shape \(2,\)"):
        InterpolatedGuess(robot, q0, q0, [0.0, 1.0], [(0.0, 0.0), (1.0, 0.0, 0.0)])
