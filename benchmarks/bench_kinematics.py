"""Kinematics cost per call, as ratios to Drake's MultibodyPlant doing the same job in the same
process (the machines are shared and noisy: compare ratios, not microseconds).

    .venv/bin/python benchmarks/bench_kinematics.py

Rows: the generic scalar implementation (float), the float function generated from it for the
simulation's hot path, and AutoDiffXd; baseline: MultibodyPlant SetPositions +
CalcJacobianSpatialVelocity + EvalBodyPoseInWorld of the end effector.
"""

from __future__ import annotations

import statistics
import time
from importlib.metadata import version

import numpy as np
from pydrake.autodiffutils import InitializeAutoDiff
from pydrake.multibody.tree import JacobianWrtVariable
from timing import PerCall

from mm_drake.robots import PioneerCyton5Dof


def main():
    robot = PioneerCyton5Dof()
    model = robot.model
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    eta = np.array([0.3, 0.2, -0.1, 0.4])
    q_ad = InitializeAutoDiff(q).ravel()
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("end_effector")
    world = plant.world_frame()

    def Drake():
        plant.SetPositions(context, q)
        frame.CalcPoseInWorld(context)
        plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, frame,
                                          np.zeros(3), world, world)

    compiled = model.TaskKinematicsFunction()
    rows = [
        ("MultibodyPlant FK + J (baseline)", Drake),
        ("generic float: FK + J", lambda: (model.CalcEndEffectorPose(q), model.CalcJacobian(q))),
        ("generic float: (r, B, Bdot eta)", lambda: model.CalcTaskKinematics(q, eta)),
        ("generated float: (r, B, Bdot eta)", lambda: compiled(q, eta)),
        ("generic AutoDiffXd(5): J", lambda: model.CalcJacobian(q_ad)),
    ]
    base = None
    print(f"Paper robot, {version('drake')}: µs per call and ratio to MultibodyPlant FK + J")
    print(f"{'what':<36} {'us/call':>9} {'ratio':>7}")
    for name, fn in rows:
        us = PerCall(fn, number=200 if "AutoDiff" in name else 2000)
        base = base or us
        print(f"{name:<36} {us:>9.2f} {us / base:>7.2f}")
    print()
    BatchRows()


def BatchRows(count=10_000):
    """Batched FK, J, B and manipulability over ``count`` configurations (one vectorized call),
    per configuration, against MultibodyPlant's per-call CalcJacobianSpatialVelocity from
    Python (SetPositions + the Jacobian), for every preset."""
    from mm_drake.robots import PRESETS

    print(f"Batch kinematics over {count} configurations, µs per configuration:")
    print(f"{'robot':<16} {'batch (FK, J, B, w)':>20} {'MultibodyPlant J':>17} {'ratio':>7}")
    for name in ("pioneer", "tiago", "ridgeback_ur5"):
        per_batch, per_call = _BatchRow(PRESETS[name](), count)
        print(f"{name:<16} {per_batch * 1e6:>20.2f} {per_call * 1e6:>17.2f} "
              f"{per_batch / per_call:>7.2f}")
    print("(target: the batch faster than the per-call plant, ratio < 1)")


def _BatchRow(robot, count):
    """(s per configuration of the batch, s per call of the plant's Jacobian)."""
    model = robot.model
    rng = np.random.default_rng(0)
    high = model.position_sampling_ranges()
    Q = rng.uniform(-high, high, (count, model.num_positions()))
    model.CalcBatchKinematics(Q[:10])  # generate the code once, outside the timing
    batch = statistics.median(_Timed(lambda: model.CalcBatchKinematics(Q)) for _ in range(5))
    mb = robot.MakeMultibodyDynamics()
    plant = mb.plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(robot.end_effector)
    world = plant.world_frame()
    Q_plant = np.empty_like(Q)  # the model's q in the plant's order
    Q_plant[:, list(mb.position_order)] = Q

    def PlantJacobians():
        for q in Q_plant[:2000]:
            plant.SetPositions(context, q)
            plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, frame,
                                              np.zeros(3), world, world)

    per_call = statistics.median(_Timed(PlantJacobians) for _ in range(5)) / 2000
    return batch / count, per_call


def _Timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
