"""Benchmark of the rigid-body terms of eq. 7: the rigid-body tree's generated recursive
algorithms (mm_drake/dynamics/rigid_body.py: RNEA for b = D v̇ + C v + g, CRBA for D) against
the Drake calls the generated code made before (``MultibodyDynamics.MassMatrixAndInverseDynamics``
and ``InverseDynamics`` with ``rigid_body_terms="drake"``: one write of the state, then
``CalcMassMatrix`` and ``CalcInverseDynamics``, gravity as an applied force), on the paper's robot
and TIAGo.

Prints, per robot:

1. the largest difference of the tree's D and b from Drake's over random states (relative to
   the largest entry);
2. µs per call, median of repeated batches: Drake's calls as the generated code called them
   (D and b; b alone) against the tree's generated function, compiled to C and as Python, and
   the ratio Drake / tree;
3. µs per call of the functions systems run every evaluation, generated from the whole
   equation, with the rigid-body terms from Drake's calls and from the tree inlined: the
   plant's eq. 8 (``ReducedDynamics.StateDerivativeFunction``) and eq. 9
   (``InverseDynamicsTorqueFunction``), compiled and as Python.

Usage: ``.venv/bin/python benchmarks/bench_rigid_body.py [--robot pioneer|tiago|both]
[--repeats 7]``
"""

from __future__ import annotations

import argparse
from importlib.metadata import version

import numpy as np
from timing import PerCall

from mm_drake.codegen import CompiledCodeStatus, UseCompiledCode
from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.reduced import ReducedDynamics
from mm_drake.dynamics.rigid_body import RigidBodyTree
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.robots import PioneerCyton5Dof, Tiago

ROBOTS = {"pioneer": PioneerCyton5Dof, "tiago": Tiago}


def Accuracy(mb: MultibodyDynamics, samples: int = 50) -> tuple[float, float]:
    """Largest relative difference of D and of b from Drake's over random states."""
    tree = mb.rigid_body_tree
    n = mb.num_positions()
    rng = np.random.default_rng(1)
    ws = mb.CreateWorkspace()
    worst_D = worst_b = 0.0
    for _ in range(samples):
        q, v, vdot = rng.uniform(-2.0, 2.0, (3, n))
        D, b = tree.MassMatrixAndInverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT)
        D_drake = mb.CalcMassMatrix(q, workspace=ws)
        b_drake = mb.CalcInverseDynamics(q, v, vdot, workspace=ws)
        worst_D = max(worst_D, np.max(np.abs(np.array(D) - D_drake)) / np.max(np.abs(D_drake)))
        worst_b = max(worst_b, np.max(np.abs(np.array(b) - b_drake)) / np.max(np.abs(b_drake)))
    return float(worst_D), float(worst_b)


def Row(label: str, drake_us: float, tree_us: float) -> str:
    return f"   {label:<44} {drake_us:9.2f} {tree_us:9.2f} {drake_us / tree_us:8.1f}x"


def Bench(name: str, repeats: int) -> None:
    robot = ROBOTS[name]()
    nominal = robot.MakeMultibodyDynamics()
    n = nominal.num_positions()
    drake = MultibodyDynamics(nominal.plant, end_effector=nominal.end_effector,
                              position_order=nominal.position_order, rigid_body_terms="drake")
    print(f"\n{robot.model.name}: n = {n}, {nominal.plant.num_bodies() - 1} bodies, gravity does "
          f"work: {nominal.gravity_does_work}")
    worst_D, worst_b = Accuracy(nominal)
    print(f"1. largest difference from Drake over 50 random states: D {worst_D:.2e}, "
          f"b {worst_b:.2e} (relative to the largest entry)")

    rng = np.random.default_rng(2)
    q, v, vdot = rng.uniform(-1.0, 1.0, (3, n))
    x, a = q.tolist() + v.tolist(), vdot.tolist()
    ws_drake = drake.CreateWorkspace()
    scale = [1.0]
    print("2. µs per call                                    Drake      tree  Drake/tree")
    drake_both = PerCall(lambda: drake.MassMatrixAndInverseDynamics(ws_drake, x, a), repeats)
    drake_b = PerCall(lambda: drake.InverseDynamics(ws_drake, x, a), repeats)
    for mode in ("auto", "off"):
        # A tree of its own per mode: generated functions are cached per tree.
        tree = RigidBodyTree(nominal.rigid_body_tree.mobilizers,
                             nominal.rigid_body_tree.gravity_vector)
        with UseCompiledCode(mode):
            both = tree.MassMatrixAndInverseDynamicsFunction(nominal.gravity_does_work)
            only_b = tree.InverseDynamicsFunction(nominal.gravity_does_work)
        label = "compiled" if mode == "auto" and hasattr(both, "python") else "Python"
        number = 500 if label == "compiled" else 100
        print(Row(f"D and b ({label})", drake_both,
                  PerCall(lambda f=both: f(x, a, scale), repeats, number)))
        print(Row(f"b alone ({label})", drake_b,
                  PerCall(lambda f=only_b: f(x, a, scale), repeats, number)))

    model = robot.model
    m = model.num_actuators()
    eta, tau = rng.uniform(-1.0, 1.0, (2, m))
    ql, el, tl = q.tolist(), eta.tolist(), tau.tolist()
    print("3. µs per call of the generated equations       Drake      tree  Drake/tree")
    for mode in ("auto", "off"):
        times = {}
        for terms in ("drake", "tree"):
            mb = MultibodyDynamics(nominal.plant, end_effector=nominal.end_effector,
                                   position_order=nominal.position_order, rigid_body_terms=terms)
            dynamics = ReducedDynamics(model, mb)
            ws = mb.CreateWorkspace()
            with UseCompiledCode(mode):
                eq8 = _Fresh(dynamics, "StateDerivativeFunction")
                eq9 = _Fresh(dynamics, "InverseDynamicsTorqueFunction")
            number = 500 if mode == "auto" else 200
            times[terms] = (PerCall(lambda f=eq8, ws=ws: f(ws, ql, el, tl), repeats, number),
                            PerCall(lambda f=eq9, ws=ws: f(ws, ql, el, tl), repeats,
                                    number))
        label = "compiled" if hasattr(eq8, "python") else "Python"
        print(Row(f"eq. 8, the plant's (q̇, η̇) ({label})", times["drake"][0], times["tree"][0]))
        print(Row(f"eq. 9, the controller's τ ({label})", times["drake"][1], times["tree"][1]))


def _Fresh(dynamics: ReducedDynamics, getter: str):
    """The generated function, traced anew under the compiled-code mode in force (the model's
    memo of generated functions is set aside and restored)."""
    model = dynamics.model
    saved = model.__dict__.pop("_generated_functions", None)
    try:
        return getattr(dynamics, getter)()
    finally:
        if saved is None:
            model.__dict__.pop("_generated_functions", None)
        else:
            model.__dict__["_generated_functions"] = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=["pioneer", "tiago", "both"], default="both")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    status = CompiledCodeStatus()
    print(f"drake {version('drake')}; generated code: {status}")
    for name in (["pioneer", "tiago"] if args.robot == "both" else [args.robot]):
        Bench(name, args.repeats)


if __name__ == "__main__":
    main()
