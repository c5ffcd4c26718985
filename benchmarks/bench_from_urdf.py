"""Robots from their URDF: the time to build one and its generated functions, their size, and the
cost of the generated state derivative per call against Drake's own calls inside it.

    .venv/bin/python benchmarks/bench_from_urdf.py [--robot tiago|ridgeback_ur5|pioneer|all]

For each robot, in a fresh process state (the first robot also pays for the imports, reported
apart):

1. build: the preset (URDF read, chain, model, welded text, mass checks), the dynamics (the
   plant, the model/plant pairing check), and every generated function a closed loop uses
   (state derivative, eq. 9's τ, λ, the plant outputs, the task and configuration kinematics),
   each timed on its own;
2. size of each generated function (lines and characters of its source);
3. µs per call (median of repeated batches) of the generated state derivative, of the generic
   implementation on floats, and of the Drake calls the derivative makes (one write of the state,
   CalcMassMatrix, CalcInverseDynamics, CalcGravityGeneralizedForces) as the baseline; the
   machine is shared and noisy, so compare the ratios.
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import PerCall, Timed


def Bench(name):
    from mm_drake.robots import PRESETS

    robot, t_robot = Timed(PRESETS[name])
    model = robot.model
    dynamics, t_dynamics = Timed(robot.MakeDynamics)
    generated = {
        "state derivative (eq. 8)": dynamics.StateDerivativeFunction,
        "inverse dynamics tau (eq. 9)": dynamics.InverseDynamicsTorqueFunction,
        "constraint force lambda": dynamics.ConstraintForceFunction,
        "plant outputs (qdot, r, rdot)": model.PlantOutputsFunction,
        "task kinematics (r, B, Bdot eta)": model.TaskKinematicsFunction,
        "configuration kinematics (S, Sdot eta)": model.ConfigurationKinematicsFunction,
    }
    print(f"\n== {robot.name}: n = {model.num_positions()}, m = {model.num_actuators()}, "
          f"k = {model.num_constraints()}, p = {model.num_task_coordinates()}")
    print(f"{'build':<42} {'s':>8}")
    print(f"{'robot (URDF, model, welded text)':<42} {t_robot:>8.3f}")
    print(f"{'dynamics (plant, pairing check)':<42} {t_dynamics:>8.3f}")
    functions = {}
    total = t_robot + t_dynamics
    for what, make in generated.items():
        functions[what], seconds = Timed(make)
        total += seconds
        print(f"{what:<42} {seconds:>8.3f}")
    print(f"{'total':<42} {total:>8.3f}")
    print(f"\n{'generated function':<42} {'lines':>7} {'chars':>8}")
    for what, fn in functions.items():
        print(f"{what:<42} {fn.source.count(chr(10)):>7} {len(fn.source):>8}")

    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, model.num_positions()).tolist()
    eta = rng.uniform(-1.0, 1.0, model.num_actuators()).tolist()
    tau = rng.uniform(-1.0, 1.0, model.num_actuators()).tolist()
    ws = dynamics.CreateWorkspace()
    f = functions["state derivative (eq. 8)"]
    plant = dynamics.multibody_dynamics.plant
    context = plant.CreateDefaultContext()
    n = plant.num_positions()
    x, vdot = np.zeros(2 * n), np.zeros(n)
    forces = ws.forces

    def Drake():
        plant.SetPositionsAndVelocities(context, x)
        plant.CalcMassMatrix(context)
        plant.CalcInverseDynamics(context, vdot, forces)
        plant.CalcGravityGeneralizedForces(context)

    rows = [("Drake calls inside it (baseline)", Drake, 2000),
            ("generated state derivative", lambda: f(ws, q, eta, tau), 2000),
            ("generic state derivative (floats)",
             lambda: dynamics.CalcStateDerivative(q, eta, tau, workspace=ws), 200)]
    print(f"\n{'per call':<42} {'us':>8} {'ratio':>7}")
    base = None
    for what, fn, number in rows:
        us = PerCall(fn, number=number)
        base = base or us
        print(f"{what:<42} {us:>8.1f} {us / base:>7.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="tiago",
                        choices=["tiago", "ridgeback_ur5", "pioneer", "all"])
    args = parser.parse_args()
    _, t_import = Timed(lambda: __import__("mm_drake.robots"))
    print(f"import mm_drake.robots: {t_import:.3f} s")
    for name in (["tiago", "ridgeback_ur5", "pioneer"] if args.robot == "all" else [args.robot]):
        Bench(name)


if __name__ == "__main__":
    main()
