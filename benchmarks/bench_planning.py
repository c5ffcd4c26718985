"""What planning and replanning cost: PlanTrajectory's solves, cold and warm-started, and the
MPC's achieved rate against its target.

Prints

- for the planning problems ``pioneer`` (the paper's robot at the wheel level, minimum time on
  the reduced dynamics, eq. 8; ``mm_drake.scenarios.planning_problem``) and ``tiago_forward``
  (TIAGo's gripper 1.2 m forward, minimum time on the kinematic model; ``--plans`` adds
  ``tiago_box``, around a box, many times slower): the knots and the nonlinear program's
  variables, the wall time of a cold solve (the planner's own guess: for the reduced
  dynamics a kinematic plan first) and of a solve warm-started from that solution
  (``initial_guess=plan``), and their ratio;
- for the MPC (``mm_drake.planning.mpc``) on TIAGo driving its gripper 1.2 m forward, with a
  pole appearing beside its path (the run of ``tests/test_mpc.py``), with a pole crossing its
  path and with no obstacle: the solves per simulated second against the target rate, the
  step's wall time (median, max) against the period 1 / rate as a ratio (< 1: the step fits
  in its period, the rate is sustainable in real time), the QP's share, the closest approach
  and the goal's error after 5 s; and one step split into its parts (the rollout and its
  linearization, the goal's rows, the distance queries, DAQP warm and cold).

Ratios are against the baseline measured in the same run (these machines are shared: absolute
times vary by 2x from run to run, ratios much less).

Run: ``.venv/bin/python benchmarks/bench_planning.py [--skip-plans | --plans pioneer,...]``
(TIAGo's plans take minutes: ``--plans pioneer`` or ``--skip-plans`` for a quick run).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial
from timing import PerCall

from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.planning import EndEffectorGoal, PlanOptions, PlanTrajectory
from mm_drake.planning.mpc import (
    BuildMpcClosedLoop,
    MovingObstacle,
    MpcOptions,
    RecedingHorizonQp,
    SimulateMpc,
)
from mm_drake.planning.transcription import GoalRows
from mm_drake.robots import Tiago
from mm_drake.scenarios.planning_problem import PlanningProblemNamed
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
from mm_drake.scene import Cylinder


def _TiagoForward():
    """TIAGo's gripper 1.2 m forward at its start's orientation (within 5 mm, 0.05 rad), no
    obstacle: kinematic, minimum time with |η̇_j| <= 1, 10 knots."""
    robot = Tiago()
    q0 = np.array(TIAGO_EXAMPLE.q0)
    X0 = robot.model.CalcEndEffectorPose(q0)
    goal = EndEffectorGoal(target=RigidTransform(RotationMatrix(X0.rotation().matrix()),
                                                 np.array(X0.translation()) + [1.2, 0.0, 0.0]),
                           position_tolerance=0.005, rotation_tolerance=0.05)
    options = PlanOptions(knots=10, dynamics="kinematic", objective="time",
                          acceleration_limits=1.0)

    def Solve(initial_guess="auto"):
        return PlanTrajectory(robot, q0, goal, options=options, initial_guess=initial_guess)

    return robot, options, Solve


def _Named(name):
    problem = PlanningProblemNamed(name)
    robot = problem.MakeRobot()

    def Solve(initial_guess="auto"):
        return problem.Solve(robot, initial_guess=initial_guess)

    return robot, problem.Options(), Solve


#: The plans timed: the paper's robot (``mm-drake plan pioneer``), TIAGo's free move, and
#: (``--plans``) ``tiago_box``, TIAGo around a box (``mm-drake plan tiago_box``).
PLANS = {"pioneer": lambda: _Named("pioneer"), "tiago_forward": _TiagoForward,
         "tiago_box": lambda: _Named("tiago_box")}


def Plans(names: list[str]) -> None:
    print("PlanTrajectory, cold (the planner's guess) and warm-started (initial_guess = the "
          "cold solution):", flush=True)
    for name in names:
        robot, options, Solve = PLANS[name]()
        start = time.perf_counter()
        cold = Solve()
        cold_s = time.perf_counter() - start
        variables = cold.num_variables
        start = time.perf_counter()
        warm = Solve(cold)
        warm_s = time.perf_counter() - start
        print(f"  {name:13s} {options.dynamics:9s} {options.knots} knots, {variables} "
              f"variables: cold {cold_s:7.2f} s (T = {cold.duration:.3f} s, "
              f"{cold.attempts[-1].solver}), warm {warm_s:7.2f} s (T = {warm.duration:.3f} s): "
              f"warm/cold = {warm_s / cold_s:.2f}", flush=True)


def _Tiago():
    robot = Tiago()
    lim = robot.ActuatorLimits()
    limits = ActuatorLimits(lim.names, lim.effort, (1.0, 1.0) + tuple(lim.velocity[2:]))
    q0 = np.array(TIAGO_EXAMPLE.q0)
    X0 = robot.model.CalcEndEffectorPose(q0)
    goal = EndEffectorGoal(target=RigidTransform(RotationMatrix(X0.rotation().matrix()),
                                                 np.array(X0.translation()) + [1.2, 0.0, 0.0]))
    options = MpcOptions(limits=limits, acceleration_limits=(1.0, 1.0) + (2.0,) * 8,
                         minimum_distance=0.08)
    return robot, q0, goal, options


POLE = Cylinder("pole", radius=0.1, length=1.6, xyz=(0.0, 0.0, 0.8))


def Mpc() -> None:
    robot, q0, goal, options = _Tiago()
    print(f"MPC on TIAGo: target {options.rate:g} Hz (period {1e3 * options.period:g} ms), "
          f"horizon {options.horizon:g} s in {options.intervals} intervals, distances every "
          f"{options.distance_stride} knots, DAQP:")
    still = PiecewisePolynomial.ZeroOrderHold([0.0, 10.0], np.array([[0.9, 0.9],
                                                                     [-0.35, -0.35], [0, 0]]))
    # A pole crossing the path 1.5 m ahead from the left at 0.8 m/s.
    crossing = PiecewisePolynomial.FirstOrderHold([0.0, 10.0], np.array([[1.5, 1.5],
                                                                         [1.5, -6.5], [0, 0]]))
    cases = (("pole appearing at 0.6 s", [MovingObstacle(POLE, still, appears=0.6)]),
             ("pole crossing at 0.8 m/s", [MovingObstacle(POLE, crossing)]),
             ("no obstacle", []))
    rows = GoalRows(robot.model, goal)
    for label, moving in cases:
        loop = BuildMpcClosedLoop(robot, goal, options=options, moving_obstacles=moving,
                                  posture=q0)
        run = SimulateMpc(loop, 5.0, q0=q0)
        s = run.summary
        error = rows.Error(run.q[-1])
        clearance = float(np.min(run.records["clearance"]))
        print(f"  {label}: {s.Words()}")
        print(f"    step/period = {s.median_solve_time / options.period:.2f} (median wall), "
              f"{s.max_solve_time / options.period:.2f} (max wall), "
              f"{s.median_cpu_time / options.period:.2f} (median CPU); QP/step = "
              f"{s.median_qp_time / s.median_solve_time:.2f}; closest approach at the solves "
              f"{clearance:.4f} m (MPC d_min {options.minimum_distance} m); goal error at 5 s "
              f"{np.linalg.norm(error[:3]):.4f} m, {np.linalg.norm(error[3:]):.4f} rad")
    # One step's parts, at a state with the pole 0.25 m from the arm.
    problem = RecedingHorizonQp(robot, goal, options=options, moving_obstacles=[POLE],
                                posture=q0)
    ws = problem.CreateWorkspace()
    eta = np.zeros(problem.m)
    eta[0] = 0.5
    obstacles = np.array([1.0, 0.3, 0.0, 0.0, 0.0, 0.0, 1.0])
    step = problem.Solve(ws, q0, eta, np.zeros((problem.N, problem.m)), obstacles)
    for _ in range(5):
        step = problem.Solve(ws, q0, eta, step.a, obstacles)
    a = step.a
    Q, H, _, _ = problem.Rollout(q0, eta, a)
    whole = PerCall(lambda: problem.Solve(ws, q0, eta, a, obstacles), repeats=5, number=20)
    parts = {
        "rollout + linearization": PerCall(lambda: problem.Rollout(q0, eta, a), 5, 20),
        "goal rows (N + 1 knots)": PerCall(lambda: problem.GoalErrors(Q), 5, 20),
        "distances (one knot)": PerCall(lambda: problem.DistanceRows(ws, Q[2], 0.2,
                                                                     obstacles), 5, 20),
        "effort rows (knot 0)": PerCall(lambda: problem.TorqueRows(ws, q0, eta), 5, 20),
    }
    print(f"  one step near the pole: {whole / 1e3:.2f} ms = "
          f"{whole * 1e-6 / options.period:.2f} x the period; parts:")
    for name, us in parts.items():
        print(f"    {name:26s} {us / 1e3:7.3f} ms  ({us / whole:.2f} of the step)")
    warm = []
    for _ in range(20):
        warm.append(problem.Solve(ws, q0, eta, a, obstacles).qp_time)
    cold = []
    for _ in range(20):
        ws.solver = problem.MakeSolver()
        cold.append(problem.Solve(ws, q0, eta, a, obstacles).qp_time)
    print(f"    DAQP warm-started {1e3 * np.median(warm):.3f} ms, cold "
          f"{1e3 * np.median(cold):.3f} ms: cold/warm = "
          f"{np.median(cold) / np.median(warm):.2f} ({problem.num_variables} variables, "
          f"{problem.num_rows} rows)")


if __name__ == "__main__":
    start = time.perf_counter()
    if "--skip-plans" not in sys.argv:
        names = ["pioneer", "tiago_forward"]
        if "--plans" in sys.argv:
            names = sys.argv[sys.argv.index("--plans") + 1].split(",")
        Plans(names)
    Mpc()
    print(f"(benchmark wall time {time.perf_counter() - start:.0f} s)")
