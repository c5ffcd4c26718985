"""The rigid-body tree (mm_drake/dynamics/rigid_body.py) against Drake's MultibodyPlant, the
independent reference it is read from: D against ``CalcMassMatrix``, b = D v̇ + C v + g against
``CalcInverseDynamics`` with gravity (and without), AutoDiffXd derivatives against Drake's
AutoDiffXd plant, the generated functions against the generic implementation bit for bit, and
the hot paths of MultibodyDynamics / ReducedDynamics that now use it.

Tolerance, 1e-12 of the largest entry (D, b, their gradients): the tree and Drake compute the
same quantities by different sequences of a few thousand IEEE operations on numbers of order
one, so they differ by rounding, measured at most ~1e-15 here; 1e-12 leaves three orders of
margin and is ten orders below what a modelling difference gives (a wrong frame, axis or
inertia: 1e-2 and more).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, JointIndex, MultibodyForces_
from pydrake.symbolic import Expression, Variable

from mm_drake.codegen import UseCompiledCode
from mm_drake.dynamics import rigid_body
from mm_drake.dynamics.multibody import (
    RIGID_BODY_TERMS_VARIABLE,
    MultibodyDynamics,
)
from mm_drake.dynamics.reduced import ReducedDynamics
from mm_drake.dynamics.rigid_body import RigidBodyTree
from mm_drake.kinematics.scalar import AUTODIFF, FLOAT, SYMBOLIC
from mm_drake.robots import PioneerCyton5Dof, Pr2, RidgebackUr5, Tiago

RTOL = 1e-12

ROBOTS = {
    "pioneer": PioneerCyton5Dof,
    "pioneer_wheels": lambda: PioneerCyton5Dof(wheel_level=True),
    "tiago": Tiago,
    "tiago_wheels": lambda: Tiago(wheel_level=True),
    "pr2": Pr2,
    "ridgeback_ur5": RidgebackUr5,
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot_dynamics(request):
    """(name, MultibodyDynamics) of each preset, its tree read from its own plant."""
    return request.param, ROBOTS[request.param]().MakeMultibodyDynamics()


@pytest.fixture(scope="module")
def tiago_dynamics():
    return Tiago().MakeMultibodyDynamics()


def _States(n, count, seed):
    """Random (q, v, v̇): angles and slides in [-2, 2], the base's x, y in [-10, 10] m."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, v, vdot = rng.uniform(-2.0, 2.0, (3, n))
        q[:2] *= 5.0
        yield q, v, vdot


def _Relative(ours, theirs):
    ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
    return float(np.max(np.abs(ours - theirs)) / max(np.max(np.abs(theirs)), 1e-300))


def _DrakeWithoutDamping(plant):
    context = plant.CreateDefaultContext()
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities():
            joint.SetDampingVector(context, np.zeros(joint.num_velocities()))
    return context


def test_mass_matrix_and_inverse_dynamics_equal_drakes(robot_dynamics):
    """D and b (with gravity: Drake's inverse dynamics minus τ_g; without: Drake's with no
    applied force) at 12 random states, in the model's q order (TIAGo's wheel level orders q
    differently from its plant)."""
    name, mb = robot_dynamics
    tree = mb.rigid_body_tree
    n = mb.num_positions()
    assert tree.num_positions() == n
    assert sorted(m.coordinate for m in tree.mobilizers) == list(range(n))
    assert {m.name for m in tree.mobilizers} == set(mb.joint_names)
    plant, order = mb.plant, np.array(mb.position_order)
    to_plant = np.argsort(order)
    context = _DrakeWithoutDamping(plant)
    zero = MultibodyForces_[float](plant)
    ws = mb.CreateWorkspace()
    worst = {"D": 0.0, "b": 0.0, "b without gravity": 0.0}
    for q, v, vdot in _States(n, 12, seed=sorted(ROBOTS).index(name)):
        D, b = tree.MassMatrixAndInverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT)
        assert np.array_equal(np.array(D), np.array(D).T)
        worst["D"] = max(worst["D"], _Relative(D, mb.CalcMassMatrix(q, workspace=ws)))
        worst["b"] = max(worst["b"], _Relative(
            b, mb.CalcInverseDynamics(q, v, vdot, workspace=ws)))
        assert tree.InverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT) == b
        assert tree.MassMatrix(q.tolist(), FLOAT) == D
        plant.SetPositionsAndVelocities(context, np.concatenate([q[to_plant], v[to_plant]]))
        b_free = plant.CalcInverseDynamics(context, vdot[to_plant], zero)[order]
        ours = tree.InverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT, gravity=False)
        worst["b without gravity"] = max(worst["b without gravity"], _Relative(ours, b_free))
    assert max(worst.values()) < RTOL, (name, worst)


def test_composites_hold_every_body_and_all_the_mass(robot_dynamics):
    """Every body of the plant that has mass is in exactly one mobilizer's composite (nothing
    is welded to the world in these robots), and the masses add up to the plant's."""
    name, mb = robot_dynamics
    plant = mb.plant
    tree = mb.rigid_body_tree
    bodies = [b for m in tree.mobilizers for b in m.bodies]
    assert len(bodies) == len(set(bodies)), name
    total = plant.CalcTotalMass(plant.CreateDefaultContext())
    moved = sum(m.mass for m in tree.mobilizers)
    assert abs(moved - total) <= 1e-12 * total, (name, moved, total)


def test_autodiff_derivatives_equal_drakes_autodiff_plant(tiago_dynamics):
    """The tree run on AutoDiffXd (derivatives w.r.t. q, v and v̇) against Drake's
    ``MultibodyPlant_[AutoDiffXd]``: values and all 3n partial derivatives of D and b."""
    mb = tiago_dynamics
    tree = mb.rigid_body_tree
    n = mb.num_positions()
    plant = mb.plant.ToAutoDiffXd()
    context = _DrakeWithoutDamping(plant)
    forces = MultibodyForces_[AutoDiffXd](plant)

    def Grad(x):
        if isinstance(x, AutoDiffXd) and x.derivatives().size:
            return x.derivatives()
        return np.zeros(3 * n)

    def Value(x):
        return x.value() if isinstance(x, AutoDiffXd) else float(x)

    for q, v, vdot in _States(n, 3, seed=5):
        z = InitializeAutoDiff(np.concatenate([q, v, vdot])).ravel()
        D, b = tree.MassMatrixAndInverseDynamics(list(z[:n]), list(z[n:2 * n]),
                                                 list(z[2 * n:]), AUTODIFF)
        plant.SetPositionsAndVelocities(context, z[:2 * n])
        plant.CalcForceElementsContribution(context, forces)
        b_drake = plant.CalcInverseDynamics(context, z[2 * n:], forces)
        D_drake = plant.CalcMassMatrix(context)
        assert _Relative([Value(x) for x in b], [Value(x) for x in b_drake]) < RTOL
        assert _Relative([[Value(x) for x in r] for r in D],
                         [[Value(x) for x in r] for r in D_drake]) < RTOL
        assert _Relative([Grad(x) for x in b], [Grad(x) for x in b_drake]) < RTOL
        assert _Relative([[Grad(x) for x in r] for r in D],
                         [[Grad(x) for x in r] for r in D_drake]) < RTOL


def test_symbolic_tree_evaluates_to_the_float_one():
    """On symbolic Expressions (the paper's robot): D and b evaluated at random values equal
    the float tree's (the same operations; Drake's symbolic evaluation may reorder sums)."""
    mb = PioneerCyton5Dof().MakeMultibodyDynamics()
    tree = mb.rigid_body_tree
    n = tree.num_positions()
    variables = [Variable(f"{c}{i}") for c in "qva" for i in range(n)]
    z = [Expression(x) for x in variables]
    D, b = tree.MassMatrixAndInverseDynamics(z[:n], z[n:2 * n], z[2 * n:], SYMBOLIC)
    for q, v, vdot in _States(n, 3, seed=9):
        env = dict(zip(variables, np.concatenate([q, v, vdot]).tolist()))
        D_f, b_f = tree.MassMatrixAndInverseDynamics(q.tolist(), v.tolist(), vdot.tolist(),
                                                     FLOAT)
        D_s = [[x.Evaluate(env) if isinstance(x, Expression) else x for x in r] for r in D]
        b_s = [x.Evaluate(env) if isinstance(x, Expression) else x for x in b]
        assert _Relative(D_s, D_f) < RTOL and _Relative(b_s, b_f) < RTOL


@pytest.mark.parametrize("compiled", ["auto", "off"])
def test_generated_functions_equal_the_generic_tree_bit_for_bit(compiled):
    """The generated functions (compiled where a compiler is found, and Python) return
    exactly the generic implementation's floats, with and without gravity and a mass scale."""
    for make in (PioneerCyton5Dof, Tiago):
        tree = make().MakeMultibodyDynamics().rigid_body_tree
        # A tree of its own: generated functions are cached per tree.
        tree = RigidBodyTree(tree.mobilizers, tree.gravity_vector)
        n = tree.num_positions()
        with UseCompiledCode(compiled):
            functions = {g: (tree.MassMatrixAndInverseDynamicsFunction(g),
                             tree.InverseDynamicsFunction(g)) for g in (True, False)}
        for q, v, vdot in _States(n, 4, seed=11):
            x, a = q.tolist() + v.tolist(), vdot.tolist()
            for gravity, (both, only_b) in functions.items():
                for scale in (1.0, 1.3):
                    D, b = tree.MassMatrixAndInverseDynamics(
                        x[:n], x[n:], a, FLOAT, gravity=gravity, mass_scale=scale)
                    assert both(x, a, [scale]) == tuple(sum(D, []) + b)
                    assert only_b(x, a, [scale]) == tuple(tree.InverseDynamics(
                        x[:n], x[n:], a, FLOAT, gravity=gravity, mass_scale=scale))


def test_reflected_inertia_as_drake_has_it():
    """A joint actuator's rotor inertia and gear ratio: Drake adds J_r = ρ² I_rotor to D's
    diagonal and J_r v̇ to b; so does the tree (FromPlant's own check compares them too)."""
    robot = Tiago()
    plant = robot.MakeMultibodyPlant()
    mb = robot.MakeMultibodyDynamics()
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        actuator.set_default_rotor_inertia(0.01 * (i + 1))
        actuator.set_default_gear_ratio(10.0 + i)
    tree = RigidBodyTree.FromPlant(plant, mb.position_order)
    reflected = {m.name: m.reflected_inertia for m in tree.mobilizers}
    assert reflected["torso_lift_joint"] == 0.01 * 10.0**2
    assert sum(v > 0.0 for v in reflected.values()) == plant.num_actuators()
    with_rotors = MultibodyDynamics(plant, end_effector=mb.end_effector,
                                    position_order=mb.position_order, rigid_body_terms="drake")
    for q, v, vdot in _States(mb.num_positions(), 4, seed=13):
        D, b = tree.MassMatrixAndInverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT)
        D_drake = with_rotors.CalcMassMatrix(q)
        assert _Relative(D, D_drake) < RTOL
        assert _Relative(b, with_rotors.CalcInverseDynamics(q, v, vdot)) < RTOL
        added = np.array(D) - mb.CalcMassMatrix(q)  # the rotors' share: diagonal
        expected = np.diag([reflected[name] for name in mb.joint_names])
        assert np.max(np.abs(added - expected)) < RTOL * np.max(np.abs(D_drake))


def test_hot_paths_use_the_tree_with_the_mass_scale_at_run_time(tiago_dynamics):
    """MultibodyDynamics' float hot paths return the tree's generated values; a mass-scaled
    copy shares the same generated functions (the scale is read from the workspace) and equals
    Drake's scaled plant; ReducedDynamics' generated eq. 8 and eq. 9 agree with the same
    equations on Drake's calls."""
    mb = tiago_dynamics
    assert mb.rigid_body_terms == "tree"
    scaled = mb.ScaleMassesAndInertias(1.3)
    assert scaled.rigid_body_tree is mb.rigid_body_tree
    assert scaled.generated_code_key == mb.generated_code_key
    drake = MultibodyDynamics(mb.plant, end_effector=mb.end_effector,
                              position_order=mb.position_order, rigid_body_terms="drake")
    assert drake.generated_code_key != mb.generated_code_key
    n = mb.num_positions()
    ws, ws_scaled = mb.CreateWorkspace(), scaled.CreateWorkspace()
    for q, v, vdot in _States(n, 4, seed=17):
        x, a = q.tolist() + v.tolist(), vdot.tolist()
        D, b = mb.MassMatrixAndInverseDynamics(ws, x, a)
        assert (D, b) == tuple(mb.rigid_body_tree.MassMatrixAndInverseDynamics(
            x[:n], x[n:], a, FLOAT))
        assert mb.InverseDynamics(ws, x, a) == b
        D13, b13 = scaled.MassMatrixAndInverseDynamics(ws_scaled, x, a)
        assert _Relative(D13, scaled.CalcMassMatrix(q, workspace=ws_scaled)) < RTOL
        assert _Relative(b13, scaled.CalcInverseDynamics(q, v, vdot, workspace=ws_scaled)) < RTOL
    robot = Tiago()
    model = robot.model
    for factor in (1.0, 1.3):
        ours = ReducedDynamics(model, mb.ScaleMassesAndInertias(factor))
        theirs = ReducedDynamics(model, drake.ScaleMassesAndInertias(factor))
        rng = np.random.default_rng(19)
        m = model.num_actuators()
        for _ in range(3):
            q = rng.uniform(-1.0, 1.0, n)
            eta, tau = rng.uniform(-1.0, 1.0, (2, m))
            for got, want in zip(ours.CalcStateDerivative(q, eta, tau),
                                 theirs.CalcStateDerivative(q, eta, tau)):
                assert _Relative(got, want) < 1e-10  # η̇ = M⁻¹(...): cond(M) ~ 1e2 amplifies
            assert _Relative(ours.CalcInverseDynamicsTorque(q, eta, tau),
                             theirs.CalcInverseDynamicsTorque(q, eta, tau)) < RTOL
    assert (ReducedDynamics(model, mb.ScaleMassesAndInertias(1.3)).StateDerivativeFunction()
            is ReducedDynamics(model, mb).StateDerivativeFunction())


def test_choosing_drakes_calls(monkeypatch, tiago_dynamics):
    """``rigid_body_terms`` and the environment variable choose; anything else is refused
    with the valid values."""
    mb = tiago_dynamics
    monkeypatch.setenv(RIGID_BODY_TERMS_VARIABLE, "drake")
    from_env = MultibodyDynamics(mb.plant, end_effector=mb.end_effector)
    assert from_env.rigid_body_terms == "drake" and from_env.rigid_body_tree is None
    assert MultibodyDynamics(mb.plant, rigid_body_terms="tree").rigid_body_terms == "tree"
    monkeypatch.setenv(RIGID_BODY_TERMS_VARIABLE, "pinocchio")
    with pytest.raises(ValueError, match=f"{RIGID_BODY_TERMS_VARIABLE} must be 'tree'"):
        MultibodyDynamics(mb.plant)
    monkeypatch.delenv(RIGID_BODY_TERMS_VARIABLE)
    with pytest.raises(ValueError, match=r"rigid_body_terms must be 'tree' .* got 'Drake'"):
        MultibodyDynamics(mb.plant, rigid_body_terms="Drake")
    assert MultibodyDynamics(mb.plant).rigid_body_terms == "tree"


def test_bad_trees_and_plants_are_refused(tiago_dynamics):
    mb = tiago_dynamics
    tree = mb.rigid_body_tree
    mobs = list(tree.mobilizers)
    with pytest.raises(ValueError, match="must be finalized"):
        RigidBodyTree.FromPlant(MultibodyPlant(time_step=0.0))
    with pytest.raises(ValueError, match=r"MultibodyPlant_\[float\]; got"):
        RigidBodyTree.FromPlant(mb.plant.ToAutoDiffXd())
    with pytest.raises(ValueError, match="position_order must be a permutation"):
        RigidBodyTree.FromPlant(mb.plant, [0] * mb.num_positions())
    with pytest.raises(ValueError, match="needs at least one mobilizer"):
        RigidBodyTree([])
    with pytest.raises(ValueError, match=r"mobilizer 1 .*parent must be -1 .* got 1"):
        RigidBodyTree([mobs[0], dataclasses.replace(mobs[1], parent=1)] + mobs[2:])
    with pytest.raises(ValueError, match="kind must be 'revolute' or 'prismatic'; got 'screw'"):
        RigidBodyTree([dataclasses.replace(mobs[0], kind="screw")] + mobs[1:])
    with pytest.raises(ValueError, match="axis must be a unit vector"):
        RigidBodyTree([dataclasses.replace(mobs[0], axis=(2.0, 0.0, 0.0))] + mobs[1:])
    with pytest.raises(ValueError, match="mass must be a finite float >= 0"):
        RigidBodyTree(mobs[:-1] + [dataclasses.replace(mobs[-1], mass=-1.0)])
    with pytest.raises(ValueError, match="R_PF is not a rotation matrix"):
        RigidBodyTree([dataclasses.replace(mobs[0], R_PF=(2.0,) + mobs[0].R_PF[1:])] + mobs[1:])
    with pytest.raises(ValueError, match="coordinates must be 0..10, each once"):
        RigidBodyTree([dataclasses.replace(mobs[0], coordinate=1)] + mobs[1:])
    with pytest.raises(ValueError, match="gravity_vector must be 3 finite numbers"):
        RigidBodyTree(mobs, (0.0, float("nan"), -9.81))
    # A tree that does not describe the plant (one link 1 % heavier) fails the check against
    # Drake, naming the state and the difference.
    wrong = RigidBodyTree(mobs[:-1] + [dataclasses.replace(mobs[-1], mass=mobs[-1].mass * 1.01)],
                          tree.gravity_vector)
    with pytest.raises(ValueError, match="disagrees with Drake's CalcMassMatrix: max"):
        rigid_body._CheckAgainstPlant(wrong, mb.plant, mb.position_order)
