"""TIAGo's closed loop with the 6-D task on SO(3): the cost of one derivative evaluation and of its
parts, for each null-space term, and the orientation task's share.

    .venv/bin/python benchmarks/bench_tiago.py [--duration 20]

1. per call (median of repeated batches, µs; compiled and as Python, see
   ``mm_drake.codegen.compiled``): the generated control function (eqs. 9-11) for the
   tasks "pose" (roll-pitch-yaw) and "pose_so3" with each null-space term ("damping",
   "joint_limits": limit bands + ∇ ½ log det(B Bᵀ + ε² I) with the closed-form D_j B,
   "manipulability": ∇w by the adjugate of the 6 × 6 B Bᵀ and dual numbers through B), the
   plant's generated state derivative, and the desired pose (PoseCircle.EvalStacked: the
   function generated from PoseTrajectory.StackedRows);
2. the TIAGo scenario (mm_drake.scenarios.tiago_example) simulated for ``--duration`` s with each
   null-space term: derivative evaluations, wall time of AdvanceTo, µs per evaluation, and the
   smallest margin of any joint to its URDF limits (negative: a joint left its range).

The machine is shared and noisy: compare the ratios within one run.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from timing import PerCall as _PerCall


def PerCall(fn, repeats=7, number=300) -> float:
    return _PerCall(fn, repeats, number)


def _Both(f, call):
    """'compiled µs  Python µs' of a generated function ``f`` called by ``call(fn)`` (the
    compiled column empty where it runs as Python)."""
    python = getattr(f, "python", None)
    if python is None:
        return f"{'-':>8} {PerCall(lambda: call(f)):>8.1f}"
    return f"{PerCall(lambda: call(f)):>8.1f} {PerCall(lambda: call(python)):>8.1f}"


MODES = ("damping", "joint_limits", "manipulability")


def BenchCalls():
    from mm_drake.robots import Tiago
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
    from mm_drake.systems.controller import TaskSpaceController

    C = TIAGO_EXAMPLE
    trajectory = C.MakeTrajectory()
    print(f"{'per call':<58} {'C us':>8} {'Py us':>8} {'lines':>7}")
    for task in ("pose", "pose_so3"):
        robot = Tiago(task=task)
        model = robot.model
        q, eta = list(C.q0), [0.05] * 10
        desired = [list(model.CalcPosture(C.q0)), [0.0] * 6, [0.0] * 6]
        if task == "pose_so3":
            stacked = trajectory.EvalStacked(1.0)
            desired = [stacked[:6], stacked[6:12], stacked[12:]]
        for mode in MODES:
            c = TaskSpaceController(robot, *C.Gains(), null_space=mode)
            f = c.ControlFunction()
            ws = c.dynamics.CreateWorkspace()
            us = _Both(f, lambda fn, ws=ws, q=q, eta=eta, d=desired: fn(ws, q, eta, *d))
            print(f"{'control, ' + task + ', ' + mode:<58} {us} "
                  f"{f.source.count(chr(10)):>7}")
    dynamics = robot.MakeDynamics()
    f = dynamics.StateDerivativeFunction()
    ws = dynamics.CreateWorkspace()
    tau = [0.1] * 10
    print(f"{'plant state derivative (eq. 8)':<58} "
          f"{_Both(f, lambda fn: fn(ws, q, eta, tau))} {f.source.count(chr(10)):>7}")
    rows = trajectory.StackedRowsFunction()
    print(f"{'desired pose: PoseCircle rows (generated StackedRows)':<58} "
          f"{_Both(rows, lambda fn: fn((1.0,)))} {rows.source.count(chr(10)):>7}")
    print(f"{'desired pose: PoseCircle.EvalStacked (the source calls it)':<58} "
          f"{PerCall(lambda: trajectory.EvalStacked(1.0)):>8.1f}")


def BenchScenario(duration):
    from mm_drake.analysis.verification import JointLimitMargin
    from mm_drake.robots import Tiago
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    robot = Tiago()
    print(f"\nthe TIAGo scenario, {duration:g} s{'':<28} {'evals':>7} {'wall s':>7} "
          f"{'us/eval':>8} {'margin':>8}")
    for mode in MODES:
        result = replace(TIAGO_EXAMPLE, null_space=mode, duration=duration).Run(
            robot, limits="ignore")  # the margin column says how close the joints came
        n, wall = result.stats["derivative_evaluations"], result.stats["wall_time"]
        print(f"{mode:<58} {n:>7d} {wall:>7.2f} {1e6 * wall / n:>8.1f} "
              f"{JointLimitMargin(robot, result.q):>8.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    BenchCalls()
    BenchScenario(args.duration)


if __name__ == "__main__":
    main()
