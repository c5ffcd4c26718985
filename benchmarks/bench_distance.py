"""Benchmark of ``DistanceQuery.Calc`` on TIAGo with a table scene: the per-call cost a
whole-body controller pays at each control step, and where it goes.

The scene: a table top (0.8 × 1.2 × 0.04 m at 0.72 m), a post (cylinder) and a lamp (sphere)
beside it. TIAGo's arm reaches over the table at five configurations (seeded); for each
collision model (the default convex hulls; sphere covers of every shape, all pairs and only the
closest per link and obstacle: ``closest_per_link``), influence distance and
configuration the script prints the median µs per ``Calc``, the number of pairs reported and the
parts:

- Drake's query: writing the state, evaluating the geometry query (poses) and
  ``ComputeSignedDistancePairwiseClosestPoints`` (broad phase + narrow phase);
- the Jacobian and bias calls after it (one ``CalcJacobianTranslationalVelocity`` and one
  ``CalcBiasTranslationalAcceleration`` per witness point, which recompute the kinematics the
  new state needs), the same calls as Calc's, from Python;
- the rest: the Python that reads the pairs and assembles the result (also per pair).

Medians over ``--repeats`` batches (the machine is shared and noisy). Usage:
``.venv/bin/python benchmarks/bench_distance.py [--repeats 7]``
"""

from __future__ import annotations

import argparse
from importlib.metadata import version

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from timing import PerCall

from mm_drake.robots import Tiago
from mm_drake.scene import Box, Cylinder, RobotCollisionGeometry, Scene, Sphere
from mm_drake.scene.distance import DistanceQuery

TABLE = Scene((Box("table_top", (0.8, 1.2, 0.04), (0.9, 0.0, 0.72)),
               Cylinder("post", 0.05, 1.5, (0.6, -0.7, 0.75)),
               Sphere("lamp", 0.1, (0.5, 0.45, 1.1))), "table")


def Configurations(robot, count=5, seed=0):
    """Arm over the table: shoulder forward, elbow bent, random wrist; torso half up."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        q = np.zeros(11)
        q[3] = 0.2
        q[4:] = [0.2, 0.3, -1.0, 1.5, 0.0, 0.5, 0.0] + rng.normal(scale=0.3, size=7)
        out.append((q, rng.normal(scale=0.3, size=11)))
    return out


def Parts(query, q, qdot, repeats):
    """(µs of Drake's query alone, µs of all of Calc's Drake calls, pairs): the same calls as
    Calc makes, from Python, without the reading and assembling."""
    plant, context = query.plant, query.plant_context
    port = plant.get_geometry_query_input_port()
    result = query.Calc(q, qdot)
    x = plant.GetPositionsAndVelocities(context).copy()
    points = []
    for link, p_W in zip(result.links, result.p_WCa):
        frame = plant.GetBodyByName(link).body_frame()
        points.append((frame, frame.CalcPoseInWorld(context).inverse().multiply(p_W)))
    world = plant.world_frame()
    kv = JacobianWrtVariable.kV
    influence = query.influence_distance

    def DrakeQuery():
        plant.SetPositionsAndVelocities(context, x)
        return port.Eval(context).ComputeSignedDistancePairwiseClosestPoints(influence)

    def DrakeCalls():
        DrakeQuery()
        for frame, p_B in points:
            plant.CalcJacobianTranslationalVelocity(context, kv, frame, p_B, world, world)
            plant.CalcBiasTranslationalAcceleration(context, kv, frame, p_B, world, world)

    return PerCall(DrakeQuery, repeats, 200), PerCall(DrakeCalls, repeats, 200), len(points)

def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    robot = Tiago()
    print(f"drake {version('drake')}, numpy {np.__version__}; TIAGo ({robot.model.num_positions()}"
          f" coordinates), scene {TABLE.name!r} ({len(TABLE)} obstacles)")
    print(f"{'collision':<10} {'influence':>9} {'config':>6} {'pairs':>6} {'Calc µs':>8} "
          f"{'query':>7} {'+J,bias':>8} {'Python':>7} {'/pair':>6}")
    hulls, spheres = RobotCollisionGeometry(robot), RobotCollisionGeometry(robot, "spheres")
    for label, collision, closest in (("hulls", hulls, False), ("spheres", spheres, False),
                                      ("spheres*", spheres, True)):
        for influence in (0.1, 0.3):
            query = DistanceQuery(robot, TABLE, collision=collision,
                                  influence_distance=influence, closest_per_link=closest)
            for k, (q, qdot) in enumerate(Configurations(robot)):
                calc = PerCall(lambda f=query.Calc, q=q, v=qdot: f(q, v), args.repeats, 200)
                drake_query, drake_calls, count = Parts(query, q, qdot, args.repeats)
                python = calc - drake_calls
                per_pair = f"{python / count:6.1f}" if count else f"{'':>6}"
                print(f"{label:<10} {influence:>9.2f} {k:>6} {count:>6} {calc:>8.1f} "
                      f"{drake_query:>7.1f} {drake_calls - drake_query:>8.1f} {python:>7.1f} "
                      f"{per_pair}")
    print("query: writing the state, the poses and the signed-distance query; +J,bias: one "
          "Jacobian and one bias call per pair after it; Python: the rest of Calc (reading the "
          "pairs, assembling the result); /pair: Python per pair; spheres*: closest_per_link")


if __name__ == "__main__":
    main()
