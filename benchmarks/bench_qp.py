"""What one control step of the whole-body QP costs, against the analytic law and against pink.

Prints, per robot (the paper's Pioneer and TIAGo), the median µs of one control step:

- the analytic law (eqs. 9-11, the generated function the sampled controller runs);
- the QP (``TaskSpaceQp.Solve``: the step's terms, the problem's assembly, the solve) with each
  solver (DAQP, the default; Drake's OSQP and Clarabel through MathematicalProgram), and how the
  DAQP step splits into its parts;
- on TIAGo, pink's differential-IK step (``pink.solve_ik`` with DAQP on Pinocchio: a frame task
  on the same tool frame, a posture task and configuration limits, the base as a planar joint),
  the peer the QP is measured against, in the same process: a kinematic step against our
  torque-level one;

and the real-time factor of TIAGo's closed loop under the QP at 1 kHz (simulated seconds per
wall-clock second, one core), with and without loggers, and of the analytic law sampled at the
same period. Ratios are printed against the baseline measured in the same run (these machines
are shared: absolute microseconds vary by 2x from run to run, ratios much less).

Run: ``.venv/bin/python benchmarks/bench_qp.py`` (pink from the ``bench`` extra:
``pip install -e '.[bench]'``).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import replace

import numpy as np
from timing import PerCall

from mm_drake.control.qp import QpOptions, TaskSpaceQp
from mm_drake.robots import PioneerCyton5Dof, Tiago
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.systems.controller import MakeTaskSpaceLaw, TaskSpaceControlFunction

TIAGO_Q0 = np.array((0.0, 0.0, 0.0, 0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0))


def _State(robot):
    """A state inside the limits with a small task error (no constraint binds) and one with
    the efforts scaled down so that some bind."""
    model = robot.model
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
    q = TIAGO_Q0 if n == 11 else np.array((0.9, -0.4, 1.45, 0.25, -0.25))
    rng = np.random.default_rng(1)
    eta = rng.uniform(-0.05, 0.05, m)
    r_d = model.CalcPosture(q) + 0.01
    return q.tolist(), eta.tolist(), r_d.tolist(), [0.0] * p, [0.0] * p


def StepCosts(robot, label):
    law = MakeTaskSpaceLaw(robot, 4.0, 4.0, null_space="damping")
    dynamics = robot.MakeDynamics()
    ws = dynamics.CreateWorkspace()
    args = _State(robot)
    analytic = TaskSpaceControlFunction(law, dynamics)
    base = PerCall(lambda: analytic(ws, *args))
    print(f"\n{label}: one control step, median µs (ratio to the analytic law)")
    print(f"  analytic law (eqs. 9-11)            {base:8.1f}   1.00")
    out = {"analytic": base}
    for solver in ("daqp", "osqp", "clarabel"):
        for limits, what in ((robot.ActuatorLimits(), "limits inactive"),
                             (robot.ActuatorLimits().WithScale(effort=0.05), "efforts bind")):
            qp = TaskSpaceQp(robot, law, dynamics, QpOptions(solver=solver),
                             actuator_limits=limits, position_limits=robot.position_limits())
            qws = qp.CreateWorkspace()
            step = qp.Solve(qws, ws, *args)
            cost = PerCall(lambda: qp.Solve(qws, ws, *args), number=200)  # noqa: B023
            out[(solver, what)] = cost
            print(f"  QP, {solver:8s} ({what:15s}, {step.status}) {cost:8.1f}   "
                  f"{cost / base:4.2f}")
    qp = TaskSpaceQp(robot, law, dynamics, QpOptions(), actuator_limits=robot.ActuatorLimits(),
                     position_limits=robot.position_limits())
    qws = qp.CreateWorkspace()
    terms = PerCall(lambda: qp.ProblemFunction()(ws, *args, qp.parameters))
    step = qp.Solve(qws, ws, *args)
    solve = PerCall(lambda: qws.solver.Solve(qws.H, qws.f, qws.A), number=200)
    total = out[("daqp", "limits inactive")]
    print(f"  DAQP step = terms {terms:.1f} (generated: law, eq. 8, the problem data) + "
          f"solve {solve:.1f} + "
          f"assembly {total - terms - solve:.1f} µs; {qp.num_variables} variables, "
          f"{qp.num_rows} rows")
    return out


def PinkStep():
    """pink's differential-IK step on TIAGo (tiago_no_hand.urdf with a planar root joint)."""
    try:
        import pink
        import pinocchio as pin
        from pink.limits import ConfigurationLimit
        from pink.tasks import FrameTask, PostureTask
    except ImportError:
        print("\npink is not installed (pip install -e '.[bench]'): no peer measured")
        return None
    robot = Tiago()
    model = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelPlanar())
    data = model.createData()
    q = pin.neutral(model)
    configuration = pink.Configuration(model, data, q)
    tool = FrameTask("arm_tool_link", position_cost=1.0, orientation_cost=1.0)
    tool.set_target(configuration.get_transform_frame_to_world("arm_tool_link"))
    posture = PostureTask(cost=1e-3)
    posture.set_target(q)
    limits = [ConfigurationLimit(model)]
    tasks = [tool, posture]

    def Step():
        return pink.solve_ik(configuration, tasks, 1e-3, solver="daqp", limits=limits)

    Step()
    cost = PerCall(Step, number=200)
    print(f"\npink {pink.__version__} on Pinocchio {pin.__version__}, TIAGo (nv = {model.nv}): "
          f"solve_ik step (frame task, posture, configuration limits; DAQP) {cost:.1f} µs")
    return cost


def RealTimeFactors():
    robot = Tiago()
    trajectory = replace(TIAGO_EXAMPLE, duration=5.0).MakeTrajectory()
    print("\nTIAGo's closed loop, 5 s of its 6-D circle (scenarios.tiago_example), real-time "
          "factor (simulated / wall s)")
    for label, kwargs, log_period in (
            ("QP at 1 kHz, no loggers", {"controller": "qp"}, None),
            ("QP at 1 kHz, loggers", {"controller": "qp"}, 0.01),
            ("analytic law sampled at 1 kHz", {"control_period": 1e-3}, None),
            ("analytic law, continuous", {}, None)):
        loop = BuildClosedLoop(robot, trajectory, 4.0, 4.0, null_space="joint_limits",
                               desired_input="stacked", log_period=log_period, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.perf_counter()
            Simulate(loop, 5.0, q0=TIAGO_Q0, limits="ignore")
            wall = time.perf_counter() - start
        print(f"  {label:32s} {5.0 / wall:6.2f}")


def main():
    print(f"Python {sys.version.split()[0]}")
    pioneer = StepCosts(PioneerCyton5Dof(), "Pioneer 3-DX + Cyton (m = 4, p = 3)")
    tiago = StepCosts(Tiago(), "TIAGo (m = 10, p = 6)")
    pink_cost = PinkStep()
    if pink_cost:
        qp = tiago[("daqp", "limits inactive")]
        print(f"  our torque-level QP step on TIAGo / pink's kinematic step: {qp / pink_cost:.2f}")
    del pioneer
    RealTimeFactors()


if __name__ == "__main__":
    main()
