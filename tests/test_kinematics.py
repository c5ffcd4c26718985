"""The kinematic model (issue 2): DH chains, bases, task postures, the paper's robot.

Tolerances: see ``mm_drake/analysis/verification.py`` (TOL_EXACT = 1e-12 for two exact formulas in
double precision on O(1) quantities; TOL_FD = 1e-8 for central differences with h = 1e-6).
"""

import math
import re

import numpy as np
import pytest
from offaxis import OffAxisChain
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.symbolic import Variable

from mm_drake.analysis import verification as V
from mm_drake.kinematics.bases import CarLikeBase, DifferentialDriveBase, OmnidirectionalBase
from mm_drake.kinematics.chain import DHJoint, SerialChain
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.robots import PaperTable1ReadAsModified, PioneerCyton5Dof

TOL = V.TOL_EXACT


def _Map(arr, fn):
    """fn applied to every entry of an object array, as a float array of the same shape."""
    return np.array([fn(v) for v in arr.reshape(-1)], dtype=float).reshape(arr.shape)


def _OffAxisRobot(task="planar_pose", base=None):
    """A different robot: base reference point 0.1 m ahead of the axle, arm mounted 0.05 m
    behind it and 0.3 m up, a 3-joint arm with a non-planar wrist (α ≠ 0)."""
    return MobileManipulatorModel(OffAxisChain(),
                                  base or DifferentialDriveBase(reference_offset=0.1), task=task)


MODELS = {
    "paper": lambda: PioneerCyton5Dof().model,
    "paper_xy": lambda: PioneerCyton5Dof(task="position_xy").model,
    "paper_modified": lambda: PioneerCyton5Dof(convention="modified").model,
    "offaxis_pose": lambda: _OffAxisRobot("planar_pose"),
    "offaxis_position": lambda: _OffAxisRobot("position"),
    "omni_pose6": lambda: _OffAxisRobot("pose", base=OmnidirectionalBase()),
    "car_pose": lambda: _OffAxisRobot("planar_pose", base=CarLikeBase(wheelbase=0.5)),
}


@pytest.fixture(scope="module", params=sorted(MODELS))
def any_model(request):
    return MODELS[request.param]()


# ---- checks shared with `mm-drake verify`, asserted here ---------------------------------
def test_jacobian_equals_autodiff_of_fk_every_frame(any_model):
    r = V.CheckJacobianAgainstAutoDiff(any_model, num=200)
    assert r.samples == 200 * (any_model.chain.num_joints() + 1)
    assert r.max_error < TOL, r


def test_jacobian_equals_finite_differences(any_model):
    r = V.CheckJacobianAgainstFiniteDifferences(any_model, num=40)
    assert r.max_error < V.TOL_FD, r


def test_fk_and_jacobian_equal_multibody_plant_on_the_urdf(robot):
    for r in V.CheckAgainstMultibodyPlant(robot, num=200):
        assert r.max_error < TOL, r


def test_modified_convention_preset_equals_urdf_too():
    for r in V.CheckAgainstMultibodyPlant(PioneerCyton5Dof(convention="modified"), num=50):
        assert r.max_error < TOL, r


def _ConstraintChecked(err, model):
    """A^T S = 0 holds where the base has a constraint, and is skipped (saying why) where it
    has none: a check that cannot fail is not counted as a pass."""
    if model.num_constraints():
        return err.skipped is None and err.max_error < TOL
    return err.skipped is not None and "k = 0" in err.skipped and err.passed


def test_constraints_annihilated_and_S_full_rank(any_model):
    err, rank = V.CheckConstraintAnnihilation(any_model, num=300)
    assert _ConstraintChecked(err, any_model), err
    assert rank.passed, rank


def test_B_equals_Jr_S(any_model):
    r = V.CheckBEqualsJrS(any_model, num=200)
    assert r.max_error < TOL, r


def test_Bdot_eta_equals_autodiff_time_derivative(any_model):
    r = V.CheckBdotEtaAgainstAutoDiff(any_model, num=100)
    assert r.max_error < TOL, r


def test_compiled_fast_path_equals_generic(any_model):
    r = V.CheckCompiledAgainstGeneric(any_model, num=100)
    assert r.max_error < TOL, r


def test_symbolic_end_effector_position_is_the_closed_form(paper):
    r = V.CheckSymbolicEndEffectorPosition(paper)
    assert r.max_error == 0.0 or r.max_error < TOL, r


def test_standard_and_modified_presets_agree(paper):
    r = V.CheckConventionsAgree(paper, PioneerCyton5Dof(convention="modified").model)
    assert r.max_error < TOL, r


def test_all_kinematic_checks_pass_and_table_says_so(robot):
    results = V.RunKinematicChecks(robot, quick=True)
    assert all(r.passed for r in results), V.FormatChecks(results)
    text = V.FormatChecks(results)
    assert f"{len(results)} of {len(results)} checks passed" in text


# ---- the paper's robot in closed form ------------------------------------------------------
def test_paper_fk_matches_the_closed_form(paper):
    for q in V.RandomConfigurations(paper, 200, seed=11):
        X = paper.CalcEndEffectorPose(q)
        x_E, y_E, z_E, phi_E = V.PaperClosedFormEndEffector(q)
        np.testing.assert_allclose(X.translation(), [x_E, y_E, z_E], atol=TOL, rtol=0)
        R_expected = RotationMatrix.MakeZRotation(phi_E).matrix()
        np.testing.assert_allclose(X.rotation().matrix(), R_expected, atol=TOL, rtol=0)
        r = paper.CalcPosture(q)
        assert abs(math.remainder(r[2] - phi_E, 2 * math.pi)) < TOL


def test_paper_frames_follow_the_chosen_reading(paper):
    """Frame {0} = Ry(π/2); frame {2} has the world's orientation at (x, y, 0); {3} at
    height 0.237 m turned by φ; joint axes 3, 4, 5 vertical."""
    q = np.array([0.4, -0.7, 0.3, 0.2, -0.5])
    X = paper.CalcFramePoses(q)
    assert len(X) == 7
    np.testing.assert_allclose(X[0].rotation().matrix(),
                               RotationMatrix.MakeYRotation(math.pi / 2).matrix(), atol=1e-15)
    np.testing.assert_allclose(X[2].rotation().matrix(), np.eye(3), atol=1e-15)
    np.testing.assert_allclose(X[2].translation(), [0.4, -0.7, 0.0], atol=1e-15)
    np.testing.assert_allclose(X[3].translation(), [0.4, -0.7, 0.237], atol=1e-15)
    np.testing.assert_allclose(X[3].rotation().matrix(),
                               RotationMatrix.MakeZRotation(0.3).matrix(), atol=1e-15)
    J = paper.CalcJacobian(q)
    np.testing.assert_array_equal(J[:3, 2:], np.vstack([np.zeros((2, 3)), np.ones((1, 3))]))


def test_paper_A_and_S_are_eq_12(paper):
    q = np.array([0.1, 0.2, 0.7, 0.3, 0.4])
    np.testing.assert_allclose(paper.CalcA(q).ravel(),
                               [math.sin(0.7), -math.cos(0.7), 0, 0, 0], atol=1e-16)
    S = np.zeros((5, 4))
    S[0, 0], S[1, 0] = math.cos(0.7), math.sin(0.7)
    S[2:, 1:] = np.eye(3)
    np.testing.assert_allclose(paper.CalcS(q), S, atol=1e-16)
    assert paper.actuator_velocity_names() == ("v", "phidot", "theta4dot", "theta5dot")
    assert paper.CalcA(q).shape == (5, 1) and paper.CalcS(q).shape == (5, 4)
    assert paper.CalcPosture(q).shape == (3,)
    assert paper.CalcB(q).shape == (3, 4)
    assert paper.CalcBdotTimesEta(q, np.ones(4)).shape == (3,)
    assert isinstance(paper.CalcManipulability(q), float)


def test_paper_B_closed_form_and_singularity(paper):
    """B's closed form; B loses rank exactly when link 4 is perpendicular to the heading."""
    rng = np.random.default_rng(12)
    for _ in range(50):
        x, y, phi, t4, t5 = q = rng.uniform(-3, 3, 5)
        s4, s45 = math.sin(phi + t4), math.sin(phi + t4 + t5)
        c4, c45 = math.cos(phi + t4), math.cos(phi + t4 + t5)
        B = np.array([
            [math.cos(phi), -0.15 * s4 - 0.168 * s45, -0.15 * s4 - 0.168 * s45, -0.168 * s45],
            [math.sin(phi), 0.15 * c4 + 0.168 * c45, 0.15 * c4 + 0.168 * c45, 0.168 * c45],
            [0, 1, 1, 1],
        ])
        np.testing.assert_allclose(paper.CalcB(q), B, atol=TOL, rtol=0)
        # det(B Bᵀ) for this B is 2·(0.15 cos θ4)² (closed form derived by hand).
        w = paper.CalcManipulability(q)
        assert abs(w - math.sqrt(2.0) * 0.15 * abs(math.cos(t4))) < TOL
    # At the singularity the smallest singular value is exact to about ε‖B‖ (‖B‖ < 2 here); a
    # square root of a rounded determinant of B Bᵀ would give ~1e-8 instead.
    singular = [0, 0, 0.3, math.pi / 2, 0.7]
    assert paper.CalcManipulability(singular) < 1e-15
    assert paper.CalcBatchKinematics(np.array([singular]))["manipulability"][0] < 1e-15


def test_manipulability_generic_scalars(paper):
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    q_ad = InitializeAutoDiff(q).ravel()
    w_ad = paper.CalcManipulability(q_ad)
    assert abs(w_ad.value() - paper.CalcManipulability(q)) < TOL
    # d w / d θ4 = -√2 · 0.15 sin θ4 for cos θ4 > 0.
    assert abs(w_ad.derivatives()[3] + math.sqrt(2) * 0.15 * math.sin(0.4)) < TOL


# ---- every scalar type ---------------------------------------------------------------------
def test_every_method_works_for_float_autodiff_and_symbolic(any_model):
    n, m = any_model.num_positions(), any_model.num_actuators()
    q = V.RandomConfigurations(any_model, 1, seed=13)[0]
    eta = V.RandomActuatorVelocities(any_model, 1, seed=14)[0]
    q_ad = InitializeAutoDiff(q).ravel()
    q_sym = np.array([Variable(f"q{i}") for i in range(n)])
    env = {v: float(x) for v, x in zip(q_sym, q)}
    for name in ["CalcA", "CalcS", "CalcPosture", "CalcB", "CalcJacobian",
                 "CalcPostureJacobian"]:
        f = getattr(any_model, name)
        ref = np.asarray(f(q), dtype=float)
        ad = f(q_ad)
        assert ad.dtype == object and ad.shape == ref.shape, name
        np.testing.assert_allclose(_Map(ad, lambda a: a.value()), ref, atol=TOL, err_msg=name)
        sym = f(q_sym)
        assert sym.shape == ref.shape, name
        if sym.size:
            val = _Map(sym, lambda e: e.Evaluate(env))
            np.testing.assert_allclose(val, ref, atol=TOL, err_msg=name)
    # The derivative of the posture w.r.t. q is J_r.
    np.testing.assert_allclose(ExtractGradient(any_model.CalcPosture(q_ad)),
                               any_model.CalcPostureJacobian(q), atol=TOL)
    # Functions of (q, η): AutoDiffXd q with float η is promoted.
    for name in ["CalcSdot", "CalcQdot", "CalcPostureVelocity"]:
        f = getattr(any_model, name)
        ref = np.asarray(f(q, eta), dtype=float)
        ad = f(q_ad, eta)
        np.testing.assert_allclose(_Map(ad, lambda a: a.value()), ref, atol=TOL)
    X_sym = any_model.CalcEndEffectorPose(q_sym)
    p = np.array([e.Evaluate(env) for e in X_sym.translation()])
    np.testing.assert_allclose(p, any_model.CalcEndEffectorPose(q).translation(), atol=TOL)
    assert m == len(any_model.actuator_velocity_names())


def test_Sdot_equals_autodiff_time_derivative_of_S(any_model):
    for q, eta in zip(V.RandomConfigurations(any_model, 50, seed=15),
                      V.RandomActuatorVelocities(any_model, 50, seed=16)):
        qdot = any_model.CalcQdot(q, eta)
        q_ad = np.array([AutoDiffXd(a, np.array([b])) for a, b in zip(q, qdot)])
        S_ad = any_model.CalcS(q_ad)
        Sdot = _Map(S_ad, lambda s: s.derivatives()[0] if s.derivatives().size else 0.0)
        np.testing.assert_allclose(any_model.CalcSdot(q, eta), Sdot, atol=TOL)


def test_posture_velocity_is_B_eta(any_model):
    for q, eta in zip(V.RandomConfigurations(any_model, 20, seed=17),
                      V.RandomActuatorVelocities(any_model, 20, seed=18)):
        np.testing.assert_allclose(any_model.CalcPostureVelocity(q, eta),
                                   any_model.CalcB(q) @ eta, atol=TOL)
        # and ṙ = J_r q̇ = J_r S η
        np.testing.assert_allclose(any_model.CalcPostureJacobian(q)
                                   @ any_model.CalcQdot(q, eta),
                                   any_model.CalcB(q) @ eta, atol=TOL)


def test_symbolic_B_prints_the_closed_form(paper):
    from mm_drake.analysis.printing import FormatModel, ModelLatex

    text = FormatModel(paper)
    assert "x + 0.15*cos(phi + theta4) + 0.168*cos(phi + theta4 + theta5)" in text
    assert "y + 0.15*sin(phi + theta4) + 0.168*sin(phi + theta4 + theta5)" in text
    assert "-0.168*sin(phi + theta4 + theta5)" in text
    latex = ModelLatex(paper)
    assert "\\cos{(\\varphi + \\theta_{4})}" in latex
    assert latex.count("\\begin{bmatrix}") == 4


def test_a_model_read_from_a_urdf_prints_its_joint_table():
    from mm_drake.analysis.printing import FormatModel
    from mm_drake.kinematics.joint_chain import JointChain, PlanarBaseJoints

    chain = JointChain([*PlanarBaseJoints(),
                        ("shoulder", "revolute", RigidTransform([0.1, 0.0, 0.3]), (0, 1, 0)),
                        ("elbow", "revolute", RigidTransform([0.4, 0.0, 0.0]), (0, 1, 0))],
                       X_nE=RigidTransform([0.3, 0.0, 0.0]))
    model = MobileManipulatorModel(chain, DifferentialDriveBase(), task="position")
    text = FormatModel(model)
    assert "Joints (origin X_PJ" in text and "DH table" not in text
    assert re.search(r"shoulder\s+revolute\s+100\.0, 0\.0, 300\.0", text), text
    assert "(0, 1, 0)" in text
    # p_WE(q) in closed form: x_E = x + cos(phi) (0.1 + 0.4 cos(q) + 0.3 cos(q + q')) ...
    assert "cos(phi)" in text


# ---- both DH conventions on chains with hand-computed results --------------------------------
def test_standard_dh_hand_computed():
    # One row (α = π/2, a = 1, θ = q, d = 0.5): A = Rz(q) Tz(0.5) Tx(1) Rx(π/2).
    chain = SerialChain([(math.pi / 2, 1.0, 0.0, 0.5, "R")])
    q = 0.3
    X = chain.CalcFramePose([q], 1)
    np.testing.assert_allclose(X.translation(), [math.cos(q), math.sin(q), 0.5], atol=1e-15)
    R = RotationMatrix.MakeZRotation(q).multiply(RotationMatrix.MakeXRotation(math.pi / 2))
    np.testing.assert_allclose(X.rotation().matrix(), R.matrix(), atol=1e-15)
    # Planar 2R arm, standard DH: p = (l1 c1 + l2 c12, l1 s1 + l2 s12, 0).
    arm = SerialChain([(0, 0.7, 0, 0, "R"), (0, 0.4, 0, 0, "R")])
    q = np.array([0.5, -1.1])
    np.testing.assert_allclose(
        arm.CalcFramePose(q).translation(),
        [0.7 * math.cos(0.5) + 0.4 * math.cos(-0.6), 0.7 * math.sin(0.5) + 0.4 * math.sin(-0.6),
         0], atol=1e-15)
    J = arm.CalcJacobian(q)
    np.testing.assert_allclose(J[3:5], [
        [-0.7 * math.sin(0.5) - 0.4 * math.sin(-0.6), -0.4 * math.sin(-0.6)],
        [0.7 * math.cos(0.5) + 0.4 * math.cos(-0.6), 0.4 * math.cos(-0.6)]], atol=1e-15)
    np.testing.assert_allclose(J[2], [1, 1])
    # Frame 1 moves only with joint 1.
    np.testing.assert_array_equal(arm.CalcJacobian(q, 1)[:, 1], np.zeros(6))


def test_modified_dh_hand_computed():
    # One row (α0 = π/2, a0 = 1, θ1 = q, d1 = 0.5): A = Rx(π/2) Tx(1) Rz(q) Tz(0.5):
    # p = (1, -sin(π/2)·0.5, cos(π/2)·0.5) = (1, -0.5, 0), R = Rx(π/2) Rz(q).
    chain = SerialChain([(math.pi / 2, 1.0, 0.0, 0.5, "R")], convention="modified")
    q = 0.3
    X = chain.CalcFramePose([q], 1)
    np.testing.assert_allclose(X.translation(), [1.0, -0.5, 0.0], atol=1e-15)
    R = RotationMatrix.MakeXRotation(math.pi / 2).multiply(RotationMatrix.MakeZRotation(q))
    np.testing.assert_allclose(X.rotation().matrix(), R.matrix(), atol=1e-15)
    # Its joint axis is z1 = Rx(π/2) e_z = (0, -1, 0), through (1, -0.5, 0).
    J = chain.CalcJacobian([q], 1)
    np.testing.assert_allclose(J[:3, 0], [0, -1, 0], atol=1e-15)
    # Planar 2R arm in modified DH: rows (0,0,θ1,0), (0,l1,θ2,0), tool Tx(l2).
    arm = SerialChain([(0, 0, 0, 0, "R"), (0, 0.7, 0, 0, "R")], convention="modified",
                      X_nE=RigidTransform([0.4, 0, 0]))
    q = np.array([0.5, -1.1])
    np.testing.assert_allclose(
        arm.CalcFramePose(q).translation(),
        [0.7 * math.cos(0.5) + 0.4 * math.cos(-0.6), 0.7 * math.sin(0.5) + 0.4 * math.sin(-0.6),
         0], atol=1e-15)
    # A prismatic joint: rows (0,0,0,q1,P), (π/2, 0.2, q2, 0, R).
    pr = SerialChain([(0, 0, 0, 0, "P"), (math.pi / 2, 0.2, 0, 0, "R")], convention="modified")
    X = pr.CalcFramePose([0.3, 0.0], 2)
    np.testing.assert_allclose(X.translation(), [0.2, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(pr.CalcJacobian([0.3, 0.0])[3:, 0], [0, 0, 1], atol=1e-15)


def test_the_two_conventions_differ_on_the_same_numbers():
    table = [(0.4, 0.3, 0.0, 0.1, "R"), (-0.8, 0.2, 0.0, 0.05, "R")]
    q = [0.3, 0.6]
    a = SerialChain(table).CalcFramePose(q).translation()
    b = SerialChain(table, convention="modified").CalcFramePose(q).translation()
    assert np.max(np.abs(a - b)) > 1e-2


def test_table_1_read_as_modified_is_refused_as_a_base():
    chain = PaperTable1ReadAsModified()
    with pytest.raises(ValueError, match="must translate along the world's X"):
        MobileManipulatorModel(chain, DifferentialDriveBase())


def test_joint_offsets_and_tool_transform():
    # offset of a revolute joint adds to θ; a prismatic offset adds to d.
    a = SerialChain([DHJoint.Revolute(a=1.0, offset=0.2)])
    b = SerialChain([DHJoint.Revolute(a=1.0)])
    np.testing.assert_allclose(a.CalcFramePose([0.1]).translation(),
                               b.CalcFramePose([0.3]).translation(), atol=1e-15)
    c = SerialChain([DHJoint.Prismatic(offset=0.25)])
    np.testing.assert_allclose(c.CalcFramePose([0.5]).translation(), [0, 0, 0.75])
    tool = RigidTransform(RotationMatrix.MakeZRotation(0.4), [0.1, 0.2, 0.3])
    d = SerialChain([DHJoint.Revolute(a=1.0)], X_nE=tool)
    X = d.CalcFramePose([0.3])
    X_expected = b.CalcFramePose([0.3]).multiply(tool)
    np.testing.assert_allclose(X.GetAsMatrix4(), X_expected.GetAsMatrix4(), atol=1e-15)


def test_other_bases_satisfy_their_constraints():
    for base in [DifferentialDriveBase(0.0), DifferentialDriveBase(0.12),
                 DifferentialDriveBase(-0.3), OmnidirectionalBase(), CarLikeBase(0.4)]:
        model = _OffAxisRobot("planar_pose", base=base)
        n = model.num_positions()
        assert model.num_constraints() == base.num_constraints()
        assert model.CalcA(np.zeros(n)).shape == (n, base.num_constraints())
        err, rank = V.CheckConstraintAnnihilation(model, num=50)
        assert _ConstraintChecked(err, model) and rank.passed
        # The chain's reference point moves as the base model says: for the differential
        # drive, the axle midpoint (offset metres behind the reference point) moves along
        # the heading only.
        if isinstance(base, DifferentialDriveBase):
            for q, eta in zip(V.RandomConfigurations(model, 20, seed=19),
                              V.RandomActuatorVelocities(model, 20, seed=20)):
                qd = model.CalcQdot(q, eta)
                phi = q[2]
                axle_vel = qd[:2] - base.reference_offset * qd[2] * np.array(
                    [-math.sin(phi), math.cos(phi)])
                lateral = -axle_vel[0] * math.sin(phi) + axle_vel[1] * math.cos(phi)
                assert abs(lateral) < TOL
                assert abs(axle_vel @ [math.cos(phi), math.sin(phi)] - eta[0]) < TOL


def test_car_like_base_steering_is_a_coordinate_outside_the_chain():
    """q = (x, y, φ, j1, j2, j3, δ): δ moves no frame, so its Jacobian columns are zero; the
    bicycle's front wheel does not slip; φ̇ = v tan δ / L."""
    base = CarLikeBase(wheelbase=0.5)
    model = _OffAxisRobot("planar_pose", base=base)
    assert model.num_positions() == 7 and model.num_actuators() == 5
    assert model.position_names()[-1] == "delta"
    assert model.actuator_velocity_names() == ("v", "deltadot", "j1dot", "j2dot", "j3dot")
    for q, eta in zip(V.RandomConfigurations(model, 20, seed=21),
                      V.RandomActuatorVelocities(model, 20, seed=22)):
        q[-1] = 0.4 * math.tanh(q[-1])
        np.testing.assert_array_equal(model.CalcJacobian(q)[:, -1], np.zeros(6))
        qd = model.CalcQdot(q, eta)
        phi, delta = q[2], q[-1]
        assert abs(qd[2] - eta[0] * math.tan(delta) / 0.5) < TOL
        assert abs(qd[-1] - eta[1]) < TOL
        front = qd[:2] + 0.5 * qd[2] * np.array([-math.sin(phi), math.cos(phi)])
        assert abs(-front[0] * math.sin(phi + delta) + front[1] * math.cos(phi + delta)) < TOL
        np.testing.assert_allclose(qd[3:6], eta[2:], atol=TOL)
    with pytest.raises(ValueError, match="wheelbase must be a positive finite number"):
        CarLikeBase(0.0)


# ---- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("row, match", [
    ((0, 0, 0, "R"), "must have 5 entries"),
    ((0, 0, 0, 0, "helical"), "unknown joint kind 'helical'"),
    ((0, "a", 0, 0, "R"), "DH parameter a .*must be a real number"),
    ((float("nan"), 0, 0, 0, "R"), "DH parameter alpha .*must be finite"),
    ((0, 0, 0, math.inf, "P"), "DH parameter d .*must be finite"),
    (42, "must be a DHJoint or a tuple"),
])
def test_malformed_dh_rows(row, match):
    with pytest.raises(ValueError, match=match):
        SerialChain([row])


def test_bad_chain_arguments():
    with pytest.raises(ValueError, match="at least one joint"):
        SerialChain([])
    with pytest.raises(ValueError, match="unknown DH convention 'craig'"):
        SerialChain([(0, 1, 0, 0, "R")], convention="craig")
    with pytest.raises(ValueError, match="unknown joint kind"):
        DHJoint("spherical")
    with pytest.raises(ValueError, match="joint_names must be 2 distinct names"):
        SerialChain([(0, 1, 0, 0, "R")] * 2, joint_names=["a", "a"])


@pytest.mark.parametrize("X, match", [
    (np.diag([2.0, 1, 1, 1]), "not a rigid transform"),
    (np.diag([1.0, 1, -1, 1]), "not a rigid transform"),
    (np.eye(3), "4x4 homogeneous matrix; got shape \\(3, 3\\)"),
    (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "last row"),
    (np.full((4, 4), np.nan), "must be finite"),
])
def test_base_transform_must_be_rigid(X, match):
    with pytest.raises(ValueError, match=match):
        SerialChain([(0, 1, 0, 0, "R")], X_W0=X)
    with pytest.raises(ValueError, match=match):
        SerialChain([(0, 1, 0, 0, "R")], X_nE=X)


def test_wrong_size_or_non_finite_q_and_eta(paper):
    with pytest.raises(ValueError, match=r"q must have shape \(5,\); got shape \(4,\)"):
        paper.CalcJacobian(np.zeros(4))
    with pytest.raises(ValueError, match=r"q must have shape \(5,\); got shape \(2, 5\)"):
        paper.CalcB(np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"eta must have shape \(4,\); got shape \(5,\)"):
        paper.CalcBdotTimesEta(np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match=r"q must be finite; entries \[2\]"):
        paper.CalcPosture([0, 0, np.nan, 0, 0])
    with pytest.raises(ValueError, match="eta must be finite"):
        paper.CalcQdot(np.zeros(5), [0, np.inf, 0, 0])
    with pytest.raises(ValueError, match="q must be finite"):
        paper.CalcA(InitializeAutoDiff(np.array([0, 0, np.nan, 0, 0])).ravel())
    with pytest.raises(ValueError, match="must hold numbers"):
        paper.CalcS(np.array(["a"] * 5))
    with pytest.raises(ValueError, match="unknown frame 'F'"):
        paper.CalcJacobian(np.zeros(5), "F")
    with pytest.raises(ValueError, match="unknown frame 6"):
        paper.CalcJacobian(np.zeros(5), 6)


def test_impossible_task_postures_are_refused():
    with pytest.raises(ValueError, match=r"cannot move the task coordinate\(s\) \['z_E'\]"):
        PioneerCyton5Dof(task="position")
    with pytest.raises(ValueError, match="p = 6 coordinates but the robot only m = 4"):
        PioneerCyton5Dof(task="pose")
    with pytest.raises(ValueError, match="unknown task posture 'joint_space'"):
        PioneerCyton5Dof(task="joint_space")
    with pytest.raises(ValueError, match="unknown DH convention"):
        PioneerCyton5Dof(convention="distal")


def test_chain_inconsistent_with_base_is_refused():
    # Without the Ry(π/2) base transform joint 1 moves along the world's Z, not X.
    chain = SerialChain([row[:5] for row in
                         __import__("mm_drake.robots.pioneer_cyton", fromlist=["x"]).PAPER_TABLE_1])
    with pytest.raises(ValueError, match="chain joint 1 .* must translate along the world's X"):
        MobileManipulatorModel(chain, DifferentialDriveBase())
    # A revolute first joint cannot carry a base's x.
    chain = SerialChain([(0, 1, 0, 0, "R")] * 4)
    with pytest.raises(ValueError, match="chain joint 1 .* is revolute but .* needs a prismatic"):
        MobileManipulatorModel(chain, DifferentialDriveBase())
    with pytest.raises(ValueError, match="base must be a WheeledBase"):
        MobileManipulatorModel(chain, "unicycle")
    with pytest.raises(ValueError, match="reference_offset must be a finite distance"):
        DifferentialDriveBase(float("nan"))


def test_pose_task_bdot_is_generic_over_scalar_types():
    # The 6-D pose task has no closed-form J̇_r q̇: it is differentiated along q̇ with dual
    # numbers, for every scalar type. AutoDiffXd and symbolic runs equal the float one.
    model = _OffAxisRobot("pose", base=OmnidirectionalBase())
    rng = np.random.default_rng(5)
    q, eta = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    expected = model.CalcBdotTimesEta(q, eta)
    ad = model.CalcBdotTimesEta(InitializeAutoDiff(q).ravel(), eta)
    assert np.max(np.abs(_Map(ad, lambda v: v.value()) - expected)) < TOL
    q_sym = np.array([Variable(f"q{i}") for i in range(6)])
    sym = model.CalcBdotTimesEta(q_sym, eta)
    env = dict(zip(q_sym, q))
    assert np.max(np.abs(_Map(sym, lambda e: e.Evaluate(env)) - expected)) < TOL


# ---- numeric parameters: numpy real scalars in, bools, strings, NaN and inf out -----------------
NUMPY_REALS = [np.float32(0.25), np.float64(0.25), np.float16(0.25), np.int64(2), np.int32(-1),
               np.uint8(3)]
NOT_REAL = [True, False, np.bool_(True), "0.1", None, 1j, np.array([0.1])]
NOT_FINITE = [math.nan, math.inf, -math.inf, np.float32("nan"), np.float64("inf")]


@pytest.mark.parametrize("value", NUMPY_REALS, ids=repr)
def test_numeric_parameters_accept_numpy_reals(value):
    assert DifferentialDriveBase(reference_offset=value).reference_offset == float(value)
    if value > 0:
        base = CarLikeBase(wheelbase=value, max_steering=np.float32(0.5))
        assert base.wheelbase == float(value) and base.max_steering == float(np.float32(0.5))
        assert type(base.wheelbase) is float and type(base.max_steering) is float
    joint = DHJoint("revolute", alpha=value, a=value, theta=value, d=value)
    assert (joint.alpha, joint.a, joint.theta, joint.d) == (float(value),) * 4
    assert all(type(v) is float for v in (joint.alpha, joint.a, joint.theta, joint.d))
    chain = SerialChain([(value, value, 0.0, value, "R")])
    assert chain.joints[0].a == float(value)
    # The np.float32 offset gives the same model as its float64 value.
    model = _OffAxisRobot(base=DifferentialDriveBase(np.float32(0.1)))
    reference = _OffAxisRobot(base=DifferentialDriveBase(float(np.float32(0.1))))
    q = np.linspace(-0.5, 0.5, model.num_positions())
    np.testing.assert_array_equal(model.CalcS(q), reference.CalcS(q))


@pytest.mark.parametrize("value", NOT_REAL, ids=repr)
def test_numeric_parameters_refuse_non_numbers(value):
    with pytest.raises(ValueError, match=r"reference_offset must be a finite distance in m .*"
                                         rf"got {re.escape(repr(value))}"):
        DifferentialDriveBase(reference_offset=value)
    with pytest.raises(ValueError, match="wheelbase must be a positive finite number"):
        CarLikeBase(wheelbase=value)
    with pytest.raises(ValueError, match="max_steering must be a steering limit in rad"):
        CarLikeBase(wheelbase=0.5, max_steering=value)
    with pytest.raises(ValueError, match="DH parameter a must be a real number"):
        DHJoint("revolute", a=value)
    with pytest.raises(ValueError, match="DH row 1: DH parameter d must be a real number"):
        SerialChain([(0.0, 0.1, 0.0, value, "R")])


@pytest.mark.parametrize("value", NOT_FINITE, ids=repr)
def test_numeric_parameters_refuse_nan_and_inf(value):
    with pytest.raises(ValueError, match="reference_offset must be a finite distance"):
        DifferentialDriveBase(value)
    with pytest.raises(ValueError, match="wheelbase must be a positive finite number"):
        CarLikeBase(value)
    with pytest.raises(ValueError, match="max_steering must be a steering limit"):
        CarLikeBase(0.5, value)
    with pytest.raises(ValueError, match="DH parameter theta must be finite"):
        DHJoint("prismatic", theta=value)


# ---- the car-like base's steering limit ------------------------------------------------------
def test_car_like_base_steering_limit():
    # Backwards compatible: CarLikeBase(L) still has the 0.6 rad default, now also its limit.
    assert CarLikeBase(0.5).max_steering == 0.6
    base = CarLikeBase(wheelbase=0.5, max_steering=0.45)
    assert base.extra_position_ranges() == (0.45,)
    assert base.extra_position_limits() == ((-0.45, 0.45),)
    assert "max_steering=0.45 rad" in base.description()
    model = _OffAxisRobot("planar_pose", base=base)
    lower, upper = model.position_limits()
    n = model.num_positions()
    assert lower.shape == upper.shape == (n,)
    np.testing.assert_array_equal(lower, [-np.inf] * (n - 1) + [-0.45])
    np.testing.assert_array_equal(upper, [np.inf] * (n - 1) + [0.45])
    # The checks sample δ within the limit, over most of it.
    samples = V.RandomConfigurations(model, 500, seed=41)
    assert np.abs(samples[:, -1]).max() <= 0.45
    assert np.abs(samples[:, -1]).max() > 0.4
    for q in samples[:20]:
        model.CheckPositionLimits(q)
    q = np.zeros(n)
    q[-1] = 0.45
    model.CheckPositionLimits(q)  # On the stop is inside.
    q[-1] = -0.46
    with pytest.raises(ValueError, match=r"q coordinate 'delta' = -0.46 is outside its limits "
                                         r"\[-0.45, 0.45\]"):
        model.CheckPositionLimits(q)
    q[-1] = math.nan
    with pytest.raises(ValueError, match="q must be finite"):
        model.CheckPositionLimits(q)
    with pytest.raises(ValueError, match="needs a float q"):
        model.CheckPositionLimits(InitializeAutoDiff(np.zeros(n)).ravel())
    for bad in (math.pi / 2, 2.0, 0.0, -0.3):
        with pytest.raises(ValueError, match=r"0 < max_steering < π/2 \(S_b is singular"):
            CarLikeBase(0.5, max_steering=bad)


def test_bases_without_extra_coordinates_are_unbounded(paper):
    lower, upper = paper.position_limits()
    assert np.all(np.isneginf(lower)) and np.all(np.isposinf(upper))
    paper.CheckPositionLimits([1e6, -1e6, 40.0, -40.0, 1e3])
    assert OmnidirectionalBase().extra_position_limits() == ()


# ---- batches of configurations ----------------------------------------------------------------
def test_batch_kinematics_equal_the_single_configuration_methods(any_model):
    # The batch is numpy code generated from the same implementation: the same operations on
    # arrays, so the same numbers as the per-configuration methods (to round-off of numpy's
    # vectorized sin/cos against math's, which are both correctly rounded here: 1e-15).
    rng = np.random.default_rng(12)
    high = any_model.position_sampling_ranges()
    Q = rng.uniform(-high, high, (50, any_model.num_positions()))
    out = any_model.CalcBatchKinematics(Q)
    n, m, p = any_model.num_positions(), any_model.num_actuators(), any_model.num_task_coordinates()
    assert out["X_WE"].shape == (50, 4, 4) and out["J"].shape == (50, 6, n)
    assert out["r"].shape == (50, p) and out["B"].shape == (50, p, m)
    assert out["manipulability"].shape == (50,)
    for i, q in enumerate(Q):
        np.testing.assert_allclose(out["X_WE"][i], any_model.CalcEndEffectorPose(q).GetAsMatrix4(),
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(out["J"][i], any_model.CalcJacobian(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(out["B"][i], any_model.CalcB(q), rtol=0, atol=1e-15)
        r_err = any_model.WrapPostureError(out["r"][i] - any_model.CalcPosture(q))
        np.testing.assert_allclose(r_err, 0.0, atol=1e-15)
        assert out["manipulability"][i] == pytest.approx(any_model.CalcManipulability(q),
                                                         abs=1e-14)


def test_batch_kinematics_refuse_bad_arrays(paper):
    out = paper.CalcBatchKinematics(np.zeros(5))  # one configuration
    assert out["J"].shape == (1, 6, 5)
    with pytest.raises(ValueError, match=r"Q must be an \(N, 5\) array.*got shape \(3, 4\)"):
        paper.CalcBatchKinematics(np.zeros((3, 4)))
    Q = np.zeros((4, 5))
    Q[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"Q must be finite; rows \[2\]"):
        paper.CalcBatchKinematics(Q)


def test_each_base_names_its_constraint_forces():
    from mm_drake.robots import PioneerCyton5Dof

    assert DifferentialDriveBase().constraint_names() == ("lateral",)
    assert OmnidirectionalBase().constraint_names() == ()
    assert CarLikeBase(wheelbase=0.5).constraint_names() == ("rear_lateral", "front_lateral")
    for robot in (PioneerCyton5Dof(), PioneerCyton5Dof(wheel_level=True)):
        names = robot.model.constraint_names()
        assert len(names) == robot.model.num_constraints() == robot.model.CalcA(
            np.zeros(robot.model.num_positions())).shape[1]
    assert PioneerCyton5Dof(wheel_level=True).model.constraint_names()[0] == "lateral"
