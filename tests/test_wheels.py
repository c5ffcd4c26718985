"""The wheel-level model (mm_drake.kinematics.wheel_base): the wheel angles as coordinates, the
wheel motors as actuators, one rolling constraint per wheel; and its agreement with the base-level
model.

Independent references: the base-level model of the same robot (its S, D, τ of eq. 9, λ), the
kinetic energy of a wheel spinning about a horizontal axle (½ J θ̇², no coupling with the yaw),
and each wheel joint's torque balance J θ̈ = τ − s r λ.

Tolerances. The Pioneer's wheel-level description is its base-level body with the wheels split
out exactly (17-digit numbers), so D, τ and λ agree to round-off: 1e-12 relative. TIAGo's
wheels, as its URDF gives them, are not quite axisymmetric (products of inertia up to 4.5e-8
kg m², ixx − iyy = 1.4e-8 kg m²), so its welded and spinning wheels differ by ~1e-7 kg m² in D:
1e-6 there.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from mm_drake.kinematics.bases import DifferentialDriveBase
from mm_drake.kinematics.wheel_base import ActuatedJointsInputMatrix, DifferentialDriveWheelBase
from mm_drake.robots import FromUrdf, PioneerCyton5Dof, Tiago
from mm_drake.systems.closed_loop import GuardAgainstStaleCaches
from mm_drake.systems.plant import MobileManipulatorPlant

RNG_SEED = 11


@pytest.fixture(scope="module")
def pioneer_pair():
    return PioneerCyton5Dof(), PioneerCyton5Dof(wheel_level=True)


@pytest.fixture(scope="module")
def tiago_pair():
    return Tiago(), Tiago(wheel_level=True)


def _Spin(robot_w):
    """The wheels' spin inertia J (D's entry on a wheel angle)."""
    n = robot_w.model.num_positions()
    D = robot_w.MakeMultibodyDynamics().CalcMassMatrix(np.zeros(n))
    return D[n - 2, n - 2], D[n - 1, n - 1]


def _T(base_w):
    """(v, φ̇) = T (θ̇_L, θ̇_R)."""
    return np.array(base_w.WheelRatesToBaseVelocity())


def _BlockT(model_w):
    """η_b = T η_w for the whole η (arm rates unchanged)."""
    m = model_w.num_actuators()
    T = np.eye(m)
    T[:2, :2] = _T(model_w.base)
    return T


def _BaseQ(q_w):
    return q_w[:-2]


# ---- the base ------------------------------------------------------------------------------
@pytest.mark.parametrize("offset, signs", [(0.0, (1, 1)), (0.07, (1, -1)), (-0.05, (-1, 1))])
def test_wheel_base_kinematics_against_the_base_level_model(offset, signs):
    base = DifferentialDriveWheelBase(0.1, 0.4, offset, wheel_signs=signs)
    unicycle = DifferentialDriveBase(offset)
    rng = np.random.default_rng(RNG_SEED)
    T = _T(base)
    for _ in range(50):
        q = rng.uniform(-3, 3, 5)
        eta = rng.uniform(-5, 5, 2)
        S = np.array(base.CalcS(q, np.sin, np.cos))
        A = np.array(base.CalcA(q, np.sin, np.cos))
        np.testing.assert_allclose(A.T @ S, 0.0, atol=1e-15)
        qdot = S @ eta
        # The pose moves as the unicycle at (v, φ̇) = T η.
        S_u = np.array(unicycle.CalcS(q[:3], np.sin, np.cos))
        np.testing.assert_allclose(qdot[:3], S_u @ (T @ eta), atol=1e-14)
        # Each wheel's contact point: its forward speed is s_i r θ̇_i.
        v, phidot = T @ eta
        b = 0.2
        np.testing.assert_allclose([v - b * phidot, v + b * phidot],
                                   [signs[0] * 0.1 * eta[0], signs[1] * 0.1 * eta[1]],
                                   atol=1e-14)
        np.testing.assert_allclose(base.BaseVelocityToWheelRates(v, phidot), eta, atol=1e-13)
        # Ṡ by central differences along q̇ = S η.
        h = 1e-6
        Sd = (np.array(base.CalcS(q + h * qdot, np.sin, np.cos))
              - np.array(base.CalcS(q - h * qdot, np.sin, np.cos))) / (2 * h)
        np.testing.assert_allclose(np.array(base.CalcSdot(q, eta, np.sin, np.cos)), Sd,
                                   atol=1e-8)


@pytest.mark.parametrize("kwargs, message", [
    (dict(wheel_radius=0.0, track=0.3), "wheel_radius"),
    (dict(wheel_radius=0.1, track=-1.0), "track"),
    (dict(wheel_radius=0.1, track=0.3, reference_offset=float("nan")), "reference_offset"),
    (dict(wheel_radius=0.1, track=0.3, wheel_signs=(1, 0)), "wheel_signs"),
    (dict(wheel_radius=0.1, track=0.3, wheel_signs=(1,)), "two signs"),
    (dict(wheel_radius=0.1, track=0.3, wheel_names=("a", "a")), "wheel_names"),
])
def test_wheel_base_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DifferentialDriveWheelBase(**kwargs)


def test_wheel_level_models_have_the_wheels_as_coordinates(pioneer_pair, tiago_pair):
    _, pioneer = pioneer_pair
    m = pioneer.model
    assert m.position_names() == ("x", "y", "phi", "theta4", "theta5", "theta_L", "theta_R")
    assert m.actuator_velocity_names() == ("theta_Ldot", "theta_Rdot", "theta4dot", "theta5dot")
    assert (m.num_positions(), m.num_constraints(), m.num_actuators()) == (7, 3, 4)
    _, tiago = tiago_pair
    t = tiago.model
    assert t.position_names()[-2:] == ("wheel_left_joint", "wheel_right_joint")
    assert (t.num_positions(), t.num_constraints(), t.num_actuators()) == (13, 3, 10)
    base = t.base
    assert (base.wheel_radius, base.track) == (0.0985, 0.4044)
    assert tiago.wheels.effort_limit == 6.0 and tiago.wheels.velocity_limit == 10.152284264
    from mm_drake.kinematics.units import SignalUnits

    units = SignalUnits(m)
    assert units["q"][-2:] == ("rad", "rad") and units["tau"][:2] == ("N m", "N m")
    assert units["lambda"] == ("N", "N", "N")


def test_actuated_joints_input_matrix():
    robot = PioneerCyton5Dof(wheel_level=True)
    E = np.array(robot.MakeDynamics().CalcInputMatrix(np.zeros(7)))
    expected = np.zeros((7, 4))
    expected[5, 0] = expected[6, 1] = expected[3, 2] = expected[4, 3] = 1.0
    np.testing.assert_array_equal(E, expected)
    with pytest.raises(ValueError, match="not the rate of one coordinate"):
        ActuatedJointsInputMatrix(PioneerCyton5Dof().model)


def test_from_urdf_wheel_level_needs_wheel_joints():
    with pytest.raises(ValueError, match="wheel_level=True needs"):
        FromUrdf("package://example-robot-data/robots/tiago_description/robots/"
                 "tiago_no_hand.urdf", base="differential_drive", end_effector="arm_tool_link",
                 locked_joints={"head_1_joint": 0.0, "head_2_joint": 0.0}, wheel_level=True)


# ---- the dynamics agree with the base level -----------------------------------------------------
def test_pioneer_wheel_level_D_is_the_base_level_D_plus_the_wheels_spin(pioneer_pair):
    base, wheel = pioneer_pair
    Db_fn = base.MakeMultibodyDynamics().CalcMassMatrix
    Dw_fn = wheel.MakeMultibodyDynamics().CalcMassMatrix
    J = 0.5 * 0.5 * 0.0975**2  # the estimate: a uniform 0.5 kg cylinder of radius 0.0975 m
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(20):
        q = rng.uniform(-3, 3, 7)
        expected = np.zeros((7, 7))
        expected[:5, :5] = Db_fn(q[:5])
        expected[5, 5] = expected[6, 6] = J
        np.testing.assert_allclose(Dw_fn(q), expected, rtol=0, atol=1e-12 * 11.0)


@pytest.mark.parametrize("which, tol", [("pioneer", 1e-12), ("tiago", 1e-6)])
def test_inverse_dynamics_and_lambda_agree_with_the_base_level(which, tol, pioneer_pair,
                                                               tiago_pair):
    """τ_w = Tᵀ Sᵀ E τ_b + J a_w (virtual power, plus the wheels' spin) for the same motion,
    λ_lat the same, and each wheel's traction λ_i = s_i (τ_i − J a_i) / r."""
    base, wheel = pioneer_pair if which == "pioneer" else tiago_pair
    mw, mb = wheel.model, base.model
    dw, db = wheel.MakeDynamics(), base.MakeDynamics()
    T = _BlockT(mw)
    J = np.array(_Spin(wheel))
    signs, r = np.array(mw.base.wheel_signs), mw.base.wheel_radius
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(10):
        q_w = rng.uniform(-2, 2, mw.num_positions())
        eta_w = rng.uniform(-3, 3, mw.num_actuators())
        a_w = rng.uniform(-3, 3, mw.num_actuators())
        q_b, eta_b, a_b = _BaseQ(q_w), T @ eta_w, T @ a_w
        tau_w = dw.CalcInverseDynamicsTorque(q_w, eta_w, a_w)
        tau_b = db.CalcInverseDynamicsTorque(q_b, eta_b, a_b)
        S_b = mb.CalcS(q_b)
        E_b = db.CalcInputMatrix(q_b)
        expected = T.T @ (S_b.T @ E_b @ tau_b)
        expected[:2] += J * a_w[:2]
        scale = max(1.0, np.max(np.abs(tau_w)))
        np.testing.assert_allclose(tau_w, expected, rtol=0, atol=tol * scale)
        lam_w = dw.CalcConstraintForce(q_w, eta_w, tau_w)
        lam_b = db.CalcConstraintForce(q_b, eta_b, tau_b)
        np.testing.assert_allclose(lam_w[0], lam_b[0], rtol=0, atol=tol * scale)
        np.testing.assert_allclose(lam_w[1:], signs * (tau_w[:2] - J * a_w[:2]) / r, rtol=0,
                                   atol=tol * scale / r)


class _ConsistentWheelTorques(LeafSystem):
    """τ_w that makes the wheel-level robot move as the base-level one does under τ_b:
    τ_w = Tᵀ Sᵀ E τ_b + J a_w, a_w = T⁻¹ η̇_b(x_b, τ_b)."""

    def __init__(self, base, wheel, tau_b_of_t):
        super().__init__()
        self._db = base.MakeDynamics()
        self._mb = base.model
        self._T = _BlockT(wheel.model)
        self._J = np.array(_Spin(wheel))
        self._tau = tau_b_of_t
        nb, mb = self._mb.num_positions(), self._mb.num_actuators()
        self._nb = nb
        self._x = self.DeclareVectorInputPort("base_state", nb + mb)
        self.DeclareVectorOutputPort("tau_b", mb, self._CalcTauB)
        self.DeclareVectorOutputPort("tau_w", mb, self._CalcTauW)

    def _CalcTauB(self, context, output):
        output.SetFromVector(self._tau(context.get_time()))

    def _CalcTauW(self, context, output):
        x = self._x.Eval(context)
        q, eta = x[: self._nb], x[self._nb:]
        tau_b = self._tau(context.get_time())
        a_b = self._db.CalcEtaDot(q, eta, tau_b)
        a_w = np.linalg.solve(self._T, a_b)
        tau = self._T.T @ (self._mb.CalcS(q).T @ self._db.CalcInputMatrix(q) @ tau_b)
        tau[:2] += self._J * a_w[:2]
        output.SetFromVector(tau)


def test_consistent_inputs_give_the_same_base_motion(pioneer_pair):
    """Open loop, 3 s: the base-level plant under τ_b(t), the wheel-level one under the
    consistent wheel torques: the same base pose and arm angles (to the integrators' accuracy,
    1e-9 here), and the wheel angles roll the distance the base travels."""
    base, wheel = pioneer_pair

    def TauB(t):
        return np.array([3.0 + 2.0 * np.sin(2 * t), 0.4 * np.cos(1.3 * t), 0.05 * np.sin(3 * t),
                         -0.03])

    builder = DiagramBuilder()
    plant_b = builder.AddSystem(MobileManipulatorPlant(base))
    plant_w = builder.AddSystem(MobileManipulatorPlant(wheel))
    inputs = builder.AddSystem(_ConsistentWheelTorques(base, wheel, TauB))
    builder.Connect(plant_b.GetOutputPort("state"), inputs.GetInputPort("base_state"))
    builder.Connect(inputs.GetOutputPort("tau_b"), plant_b.GetInputPort("tau"))
    builder.Connect(inputs.GetOutputPort("tau_w"), plant_w.GetInputPort("tau"))
    log_b = LogVectorOutput(plant_b.GetOutputPort("state"), builder, 0.05)
    log_w = LogVectorOutput(plant_w.GetOutputPort("state"), builder, 0.05)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q_b0 = np.array([0.3, -0.2, 0.4, 0.2, -0.5])
    eta_b0 = np.array([0.2, 0.1, 0.0, 0.0])
    T = _BlockT(wheel.model)
    plant_b.SetStateInContext(plant_b.GetMyMutableContextFromRoot(context), q_b0, eta_b0)
    plant_w.SetStateInContext(plant_w.GetMyMutableContextFromRoot(context),
                              np.concatenate([q_b0, [0.0, 0.0]]), np.linalg.solve(T, eta_b0))
    integrator = ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.1)
    integrator.set_target_accuracy(1e-10)
    GuardAgainstStaleCaches(context, "runge_kutta5")
    simulator.AdvanceTo(3.0)
    xb = log_b.FindLog(context).data()
    xw = log_w.FindLog(context).data()
    assert np.max(np.abs(xw[:5] - xb[:5])) < 1e-8
    np.testing.assert_allclose(T @ xw[7:], xb[5:], atol=1e-8)
    # The wheels' mean angle times the radius is the arc length of the axle midpoint.
    path = np.cumsum(np.r_[0.0, np.hypot(np.diff(xb[0]), np.diff(xb[1]))])
    rolled = 0.0975 * 0.5 * (xw[5] + xw[6])
    assert abs(rolled[-1] - path[-1]) < 5e-3 * path[-1]  # the polyline's chord error
    assert path[-1] > 1.0


def test_wheel_level_energy_and_constraint_checks(pioneer_pair):
    from mm_drake.analysis.verification import RunDynamicsChecks

    _, wheel = pioneer_pair
    results = RunDynamicsChecks(wheel, quick=True)
    failed = [r.name for r in results if not r.passed]
    assert not failed, failed
    names = " ".join(r.name for r in results)
    assert "energy conserved" in names and "A^T qdot = 0" in names


def test_wheel_level_closed_loop_moves_as_the_base_level_one(pioneer_pair):
    """The same task-space controller (gains, null space, damping) on both models: the law
    resolves the wheel-level robot's redundancy in (v, φ̇) (its ControlVelocityBasis), and the
    inverse dynamics compensate the wheels' spin exactly, so the closed loops coincide: the
    same base path, arm motion and task error (to the integrators' accuracy)."""
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
    from mm_drake.systems.controller import ControlModel
    from mm_drake.trajectories import Circle

    base, wheel = pioneer_pair
    control = ControlModel(wheel.model)
    assert control.actuator_velocity_names() == ("v", "phidot", "theta4dot", "theta5dot")
    assert ControlModel(base.model) is base.model
    traj = Circle([0.0, 0.0], 1.0, 7.0, dim=3)
    q0 = np.array([1.0, -0.318, np.pi / 2, 0.3, -0.2])
    runs = [Simulate(BuildClosedLoop(robot, traj, 16.0, 8.0), 3.0, accuracy=1e-9,
                     integrator="runge_kutta5",
                     q0=q0 if robot is base else np.r_[q0, 0.0, 0.0])
            for robot in (base, wheel)]
    np.testing.assert_allclose(runs[1].q[:, :5], runs[0].q, atol=1e-8)
    np.testing.assert_allclose(runs[1].posture_error, runs[0].posture_error, atol=1e-8)
    np.testing.assert_allclose(runs[1].manipulability, runs[0].manipulability, atol=1e-9)
    np.testing.assert_allclose(runs[1].r, runs[0].r, atol=1e-8)
    np.testing.assert_allclose(runs[1].lambda_[:, 0], runs[0].lambda_[:, 0], atol=1e-6)
    # The wheel torques carry the base-level force and torque, plus the wheels' spin.
    assert np.max(np.abs(runs[1].tau[:, :2])) > 0.1


def test_velocity_basis_base_rejects_a_singular_basis():
    from mm_drake.kinematics.wheel_base import VelocityBasisBase

    base = DifferentialDriveWheelBase(0.1, 0.4)
    with pytest.raises(ValueError, match="invertible 2 x 2"):
        VelocityBasisBase(base, [[1.0, 2.0], [2.0, 4.0]], ("a", "b"))
    with pytest.raises(ValueError, match="2 names"):
        VelocityBasisBase(base, np.eye(2), ("a",))


def test_wheel_level_closed_loop_checks_and_tiago_energy_checks(pioneer_pair, tiago_pair):
    """verify's closed-loop checks (eq. 10 along a run, the linearization's eigenvalues) on
    the wheel-level Pioneer, and the energy and constraint checks on the wheel-level TIAGo."""
    from mm_drake.analysis.verification import RunClosedLoopChecks, RunDynamicsChecks

    results = RunClosedLoopChecks(pioneer_pair[1], quick=True)
    results += RunDynamicsChecks(tiago_pair[1], quick=True)
    failed = [r.name for r in results if not r.passed]
    assert not failed, failed
    assert len(results) == 2 + 7


def test_a_payload_at_the_end_effector():
    robot = PioneerCyton5Dof(wheel_level=True, payload=0.5)
    D = robot.MakeMultibodyDynamics().CalcMassMatrix(np.zeros(7))
    assert D[0, 0] == pytest.approx(11.5, abs=1e-12)  # the whole robot and the payload
    assert robot.payload == 0.5
    with pytest.raises(ValueError, match="payload is for the wheel-level model"):
        PioneerCyton5Dof(payload=0.5)
    with pytest.raises(ValueError, match="payload must be a mass >= 0 kg"):
        PioneerCyton5Dof(wheel_level=True, payload=-1.0)
