"""The reduced dynamics (eq. 8), the constrained dynamics (eq. 7 as one KKT system) and the
MobileManipulatorPlant system, on the paper's robot (mm_drake/robots/pioneer_cyton_5dof.urdf).

Independent checks:
- M = Sᵀ D S and m = Sᵀ (D Ṡη + C q̇ + g) against explicit numpy products of the separately
  computed S, Ṡ (model.py) and D, C q̇, g (multibody.py); the base block of M and m, and λ,
  against the Newton-Euler equations of the whole robot as one rigid body (hand-derived below);
- energy: with τ = 0 the kinetic energy ½ q̇ᵀ D q̇ (Drake's own CalcKineticEnergy) is constant;
  with τ ≠ 0 its rate is the input power q̇ᵀ E τ, pointwise (AutoDiffXd gradient of the energy
  along the float derivatives) and integrated along a trajectory;
- the reduced form (eq. 8) against the constrained form (eq. 7, KKT), pointwise and simulated;
- float against AutoDiffXd (and symbolic) plants; AutoDiffXd gradients against finite
  differences.

Tolerances. Pointwise comparisons are a few hundred floating-point operations on numbers of
order 1-100 (masses <= 11 kg, |η| <= 2, |η̇| up to ~1e3 because link 5's inertia about its joint
is only ~7e-3 kg m²), and the solves involve M, whose condition number here is <= ~1e4; so the
round-off is <= ~1e-16 * 1e4 * (a few) relative. 1e-10 relative leaves two orders of margin and
still exposes any modelling error (the smallest physical term, an inertia of 3e-4 kg m², is six
orders larger). Simulation tolerances are derived from the integrator's target accuracy in each
test.
"""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Sine

from mm_drake.dynamics.reduced import (
    INPUT_MATRIX_S,
    ReducedDynamics,
    SingularInputMatrixError,
)
from mm_drake.robots.pioneer_cyton import PioneerCyton5Dof
from mm_drake.systems.plant import MobileManipulatorPlant, MobileManipulatorPlant_

N, M_ACT, K = 5, 4, 1  # n positions, m actuators, k constraints
NUM_STATES = 100
RTOL = 1e-10

# The URDF's documented mass properties (pioneer_cyton_5dof.urdf's header), for the
# rigid-body closed form: masses [kg], centres of mass [m] in their link frames, box sizes [m].
MASS_BASE, MASS_4, MASS_5 = 9.0, 1.2, 0.8
COM_BASE_X = -0.045  # base CoM 45 mm behind the axle midpoint
A4, A5 = 0.150, 0.168  # link lengths (DH a4, a5)
BODY_LENGTH, BODY_WIDTH = 0.455, 0.381
LINK_SECTION = 0.05


def _RandomState(rng):
    """(q, η, τ) of the paper's robot within its published ranges: |v| <= 1.2 m/s (the P3-DX's
    top speed), turning and joint rates <= 2 rad/s, F <= 20 N, torques <= 2 N m."""
    q = np.concatenate([rng.uniform(-5.0, 5.0, 2), rng.uniform(-np.pi, np.pi, 3)])
    eta = np.concatenate([rng.uniform(-1.2, 1.2, 1), rng.uniform(-2.0, 2.0, 3)])
    tau = np.concatenate([rng.uniform(-20.0, 20.0, 1), rng.uniform(-2.0, 2.0, 1),
                          rng.uniform(-1.0, 1.0, 2)])
    return q, eta, tau


def _Close(actual, expected, rtol=RTOL):
    """|actual - expected| <= rtol * max(1, |expected|) in the infinity norm (absolute for
    quantities of order <= 1); returns the scaled error for reporting."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    err = float(np.max(np.abs(actual - expected), initial=0.0)) / scale
    assert err <= rtol, f"error {err:.3e} (scaled by {scale:.3g}) > {rtol:.1e}"
    return err


def _PlantContext(plant, q, eta, tau):
    context = plant.CreateDefaultContext()
    plant.SetStateInContext(context, q, eta)
    plant.get_input_port(0).FixValue(context, tau)
    return context


def _Derivatives(plant, context):
    derivatives = plant.AllocateTimeDerivatives()
    plant.CalcTimeDerivatives(context, derivatives)
    return derivatives.CopyToVector()


def _UseRungeKutta5(simulator, accuracy):
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.05)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(accuracy)
    return integrator


class _InputWork(LeafSystem):
    """W(t) = ∫ q̇ᵀ E τ dt, the work done by the inputs: integrated by the same integrator as
    the plant, so W(T) is as accurate as the plant's state."""

    def __init__(self, dynamics):
        super().__init__()
        self._dynamics = dynamics
        self._state = self.DeclareVectorInputPort("state", N + M_ACT)
        self._tau = self.DeclareVectorInputPort("tau", M_ACT)
        self.DeclareContinuousState(1)

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = self._state.Eval(context)
        power = self._dynamics.CalcInputPower(x[:N], x[N:], self._tau.Eval(context))
        derivatives.get_mutable_vector().SetAtIndex(0, power)


class _ConstrainedPlant(LeafSystem):
    """Eq. 7 with its constraints integrated directly: state [q; q̇], q̈ from the KKT system."""

    def __init__(self, dynamics):
        super().__init__()
        self._dynamics = dynamics
        state_index = self.DeclareContinuousState(2 * N)
        self._tau = self.DeclareVectorInputPort("tau", M_ACT)
        self.DeclareStateOutputPort("state", state_index)

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        qddot, _ = self._dynamics.CalcConstrainedDynamics(x[:N], x[N:], self._tau.Eval(context))
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[N:], qddot]))


# ---- D, M, m ------------------------------------------------------------------------------


def test_mass_matrices_symmetric_positive_definite(model, multibody, dynamics):
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(NUM_STATES):
        q, eta, _ = _RandomState(rng)
        D = multibody.CalcMassMatrix(q)
        S = model.CalcS(q)
        M = dynamics.CalcMassMatrixReduced(q)
        M2, _ = dynamics.CalcMandm(q, eta)
        # Drake's D and the compiled M are symmetric to round-off of their O(10) entries.
        assert np.max(np.abs(D - D.T)) <= 1e-14 * np.max(np.abs(D))
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))
        assert np.linalg.eigvalsh(D).min() > 0.0
        # M is positive definite with room to spare (observed smallest eigenvalue 1.7e-3 kg m²;
        # link 5's inertia about its own joint is 7.7e-3 kg m²).
        assert np.linalg.eigvalsh(M).min() > 1e-3
        worst = max(worst, _Close(M, S.T @ D @ S), _Close(M2, M))
    assert worst <= RTOL


def test_reduced_bias_is_the_explicit_product(model, multibody, dynamics):
    rng = np.random.default_rng(2)
    for _ in range(NUM_STATES):
        q, eta, _ = _RandomState(rng)
        S, Sdot = model.CalcS(q), model.CalcSdot(q, eta)
        D, C_qdot, g = multibody.CalcDynamicsTerms(q, S @ eta)
        expected = S.T @ ((D @ Sdot + 0.0) @ eta + C_qdot + g)
        _Close(dynamics.CalcReducedBias(q, eta), expected)
        _Close(dynamics.CalcMandm(q, eta)[1], expected)


def _RigidBodyTerms(theta4, theta5):
    """Total mass m_t, composite centre of mass (c_x, c_y) in the base frame B, and composite
    inertia I_P about the vertical through the axle midpoint P, of the whole robot with its arm
    locked (from the URDF's documented numbers; uniform boxes, Izz = m/12 (L² + w²))."""
    c4 = 0.5 * A4 * np.array([math.cos(theta4), math.sin(theta4)])
    c5 = (A4 * np.array([math.cos(theta4), math.sin(theta4)])
          + 0.5 * A5 * np.array([math.cos(theta4 + theta5), math.sin(theta4 + theta5)]))
    cb = np.array([COM_BASE_X, 0.0])
    m_t = MASS_BASE + MASS_4 + MASS_5
    c = (MASS_BASE * cb + MASS_4 * c4 + MASS_5 * c5) / m_t
    I_P = (MASS_BASE / 12 * (BODY_LENGTH**2 + BODY_WIDTH**2) + MASS_BASE * cb @ cb
           + MASS_4 / 12 * (A4**2 + LINK_SECTION**2) + MASS_4 * c4 @ c4
           + MASS_5 / 12 * (A5**2 + LINK_SECTION**2) + MASS_5 * c5 @ c5)
    return m_t, c[0], c[1], I_P


def test_base_block_and_constraint_force_closed_form(dynamics):
    """The arm locked (θ̇4 = θ̇5 = 0, θ̈4 = θ̈5 = 0): the robot is one rigid body whose reference
    point P (the axle midpoint) moves at v along the heading x_B and turns at ω = φ̇. With the
    composite CoM c = (c_x, c_y) in B, its acceleration in B is
        a_c = (v̇ − ω̇ c_y − ω² c_x, ω̇ c_x + ω v − ω² c_y),
    so Newton along x_B and Euler about P give F = m_t a_cx and τ_φ = I_P ω̇ − m_t c_y v̇ +
    m_t c_x ω v, i.e. M's base block [[m_t, −m_t c_y], [−m_t c_y, I_P]] and the base rows of m,
    (−m_t c_x ω², m_t c_x ω v). The floor's lateral force along y_B is m_t a_cy, so
    λ (positive toward −y_B) = −m_t a_cy."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, _, _ = _RandomState(rng)
        v, w = rng.uniform(-1.2, 1.2), rng.uniform(-2.0, 2.0)
        vdot, wdot = rng.uniform(-2.0, 2.0), rng.uniform(-3.0, 3.0)
        eta = np.array([v, w, 0.0, 0.0])
        m_t, cx, cy, I_P = _RigidBodyTerms(q[3], q[4])
        M, m = dynamics.CalcMandm(q, eta)
        _Close(M[:2, :2], [[m_t, -m_t * cy], [-m_t * cy, I_P]])
        _Close(m[:2], [-m_t * cx * w**2, m_t * cx * w * v])
        tau = dynamics.CalcInverseDynamicsTorque(q, eta, np.array([vdot, wdot, 0.0, 0.0]))
        _Close(tau[:2], [m_t * (vdot - wdot * cy - w**2 * cx),
                         I_P * wdot - m_t * cy * vdot + m_t * cx * w * v])
        lam = dynamics.CalcConstraintForce(q, eta, tau)
        _Close(lam, [-m_t * (wdot * cx + w * v - w**2 * cy)])


def test_left_turn_has_negative_lateral_force(dynamics):
    # Driving forward and turning left at constant rates with the arm straight ahead: the floor
    # must push the wheels to the left (centripetal), so λ (positive to the right) < 0.
    q = np.array([0.0, 0.0, 0.3, 0.0, 0.0])
    eta = np.array([1.0, 1.0, 0.0, 0.0])
    tau = dynamics.CalcInverseDynamicsTorque(q, eta, np.zeros(4))
    assert dynamics.CalcConstraintForce(q, eta, tau)[0] < -1.0


def test_inverse_dynamics_torque_gives_the_acceleration(dynamics, dynamics_ad):
    rng = np.random.default_rng(4)
    for _ in range(NUM_STATES):
        q, eta, _ = _RandomState(rng)
        a = rng.uniform(-3.0, 3.0, M_ACT)
        tau = dynamics.CalcInverseDynamicsTorque(q, eta, a)
        _Close(dynamics.CalcEtaDot(q, eta, tau), a)
        M, m = dynamics.CalcMandm(q, eta)
        S = dynamics.model.CalcS(q)
        _Close(tau, np.linalg.solve(S.T @ S, m + M @ a))  # eq. 9 as printed
    tau_ad = dynamics_ad.CalcInverseDynamicsTorque(q, eta, a)
    _Close(ExtractValue(tau_ad).ravel(), tau)


def test_kinetic_energy_is_drakes(multibody, dynamics, model):
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, eta, _ = _RandomState(rng)
        _Close(dynamics.CalcKineticEnergy(q, eta),
               multibody.CalcKineticEnergy(q, model.CalcQdot(q, eta)))


# ---- energy ----------------------------------------------------------------------------------


def _SimulateEnergy(robot, dynamics, q0, eta0, accuracy, duration):
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot, dynamics))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(M_ACT)))
    builder.Connect(zero.get_output_port(), plant.get_input_port(0))
    logger = LogVectorOutput(plant.GetOutputPort("state"), builder, 0.05)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetStateInContext(plant.GetMyContextFromRoot(context), q0, eta0)
    integrator = _UseRungeKutta5(simulator, accuracy)
    simulator.AdvanceTo(duration)
    return logger.FindLog(context).data(), integrator.get_num_steps_taken()


def test_energy_is_conserved_without_input(robot, model, multibody, dynamics):
    """τ = 0 and g = 0: ½ q̇ᵀ D q̇ (Drake's CalcKineticEnergy at q̇ = Sη) is constant for 10 s.

    Bound from the integrator: each accepted RK5 step keeps its error estimate of every state
    entry below ε max(1, |x_i|) (Drake's relative error control), so to first order the energy
    error after N steps is at most N ε Σ_i |∂KE/∂x_i| max(1, |x_i|). The drift must also
    converge with ε (100 times smaller ε: at least 10 times smaller drift), which a modelling
    error that adds or removes power could not do.
    """
    rng = np.random.default_rng(6)
    q0, eta0, _ = _RandomState(rng)
    drifts = {}
    for accuracy in (1e-8, 1e-10):
        X, steps = _SimulateEnergy(robot, dynamics, q0, eta0, accuracy, 10.0)
        ke = np.array([multibody.CalcKineticEnergy(x[:N], model.CalcQdot(x[:N], x[N:]))
                       for x in X.T])
        drift = np.max(np.abs(ke - ke[0]))
        # |∂KE/∂η| = |M η|; KE does not depend on x, y, φ; |∂KE/∂θ| <= |η|² max|∂M/∂θ| <~
        # |η|² (1 kg m² is an upper bound of ∂M/∂θ's entries here).
        M0 = dynamics.CalcMassMatrixReduced(q0)
        grad_sum = np.sum(np.abs(M0 @ eta0)) + 2 * eta0 @ eta0
        bound = steps * accuracy * grad_sum * max(1.0, np.max(np.abs(X)))
        assert drift <= bound, (accuracy, drift, bound)
        drifts[accuracy] = drift / ke[0]
    assert drifts[1e-10] <= 0.1 * drifts[1e-8], drifts
    assert drifts[1e-10] <= 1e-9, drifts  # observed ~4e-12


def test_energy_rate_is_input_power_pointwise(model, plant, dynamics_ad, dynamics):
    """d/dt ½ηᵀM(q)η = ∇_x KE · ẋ with ẋ the plant's derivatives: equals q̇ᵀ E τ (the constraint
    force does no work). ∇_x KE by AutoDiffXd of the reduced kinetic energy."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(NUM_STATES):
        q, eta, tau = _RandomState(rng)
        xdot = _Derivatives(plant, _PlantContext(plant, q, eta, tau))
        x_ad = InitializeAutoDiff(np.concatenate([q, eta])).ravel()
        ke = dynamics_ad.CalcKineticEnergy(x_ad[:N], x_ad[N:])
        rate = ke.derivatives() @ xdot
        power = dynamics.CalcInputPower(q, eta, tau)
        assert power == pytest.approx(model.CalcQdot(q, eta) @ (model.CalcS(q) @ tau), rel=1e-14)
        # Scale: the sum of the terms' magnitudes (the rate is a difference of O(100) terms).
        scale = np.sum(np.abs(ke.derivatives() * xdot)) + abs(power)
        err = abs(rate - power) / scale
        assert err <= RTOL, err
        worst = max(worst, err)
    assert worst <= RTOL


def _SimulateWork(robot, dynamics, q0, eta0, accuracy, duration):
    """Sinusoidal τ; returns (KE(0), KE(T), W(T), steps, final (q, η))."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot, dynamics))
    source = builder.AddSystem(Sine(np.array([5.0, 0.5, 0.2, 0.1]), np.array([1.0, 2.0, 3.0, 1.5]),
                                    np.array([0.0, 0.3, 0.6, 0.9])))
    work = builder.AddSystem(_InputWork(dynamics))
    builder.Connect(source.get_output_port(0), plant.get_input_port(0))
    builder.Connect(source.get_output_port(0), work.get_input_port(1))
    builder.Connect(plant.GetOutputPort("state"), work.get_input_port(0))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetStateInContext(plant_context, q0, eta0)
    integrator = _UseRungeKutta5(simulator, accuracy)
    simulator.AdvanceTo(duration)
    q, eta = plant.GetStateFromContext(plant_context)
    W = work.GetMyContextFromRoot(context).get_continuous_state_vector().GetAtIndex(0)
    return (dynamics.CalcKineticEnergy(q0, eta0), dynamics.CalcKineticEnergy(q, eta), W,
            integrator.get_num_steps_taken(), q, eta)


def test_energy_change_is_input_work_along_a_trajectory(robot, dynamics):
    """Sinusoidal τ for 5 s: KE(T) − KE(0) = W(T) = ∫ q̇ᵀ E τ dt, W integrated alongside.

    Bound as in the conservation test, for KE and for W (a pure quadrature, whose local errors
    accumulate without cancelling: with RK5 the discrepancy is close to N ε), and convergence
    with ε.
    """
    rng = np.random.default_rng(8)
    q0, eta0, _ = _RandomState(rng)
    errors = {}
    for accuracy in (1e-8, 1e-10):
        ke0, ke1, W, steps, q, eta = _SimulateWork(robot, dynamics, q0, eta0, accuracy, 5.0)
        assert abs(ke1 - ke0) > 1.0  # the inputs did change the energy
        grad_sum = np.sum(np.abs(dynamics.CalcMassMatrixReduced(q) @ eta)) + 2 * eta @ eta + 1.0
        bound = steps * accuracy * grad_sum * max(1.0, np.max(np.abs(np.r_[q, eta])), abs(W))
        error = abs(ke1 - ke0 - W)
        assert error <= bound, (accuracy, ke1 - ke0, W, bound)
        errors[accuracy] = error
    # Observed: 1.7e-5 at 1e-8, 2.7e-7 at 1e-10 (relative to W = 1.7 J).
    assert errors[1e-10] <= 0.1 * errors[1e-8], errors


# ---- reduced (eq. 8) against constrained (eq. 7) ---------------------------------------------


def test_reduced_equals_constrained_pointwise(model, dynamics, plant):
    rng = np.random.default_rng(9)
    worst = {"qddot": 0.0, "lambda": 0.0, "constraint": 0.0}
    for _ in range(NUM_STATES):
        q, eta, tau = _RandomState(rng)
        S, Sdot = model.CalcS(q), model.CalcSdot(q, eta)
        qdot = S @ eta
        etadot = dynamics.CalcEtaDot(q, eta, tau)
        qddot, lam = dynamics.CalcConstrainedDynamics(q, qdot, tau)
        worst["qddot"] = max(worst["qddot"], _Close(S @ etadot + Sdot @ eta, qddot))
        context = _PlantContext(plant, q, eta, tau)
        lam_out = plant.GetOutputPort("lambda").Eval(context)
        worst["lambda"] = max(worst["lambda"], _Close(lam_out, lam))
        # The KKT solution satisfies d/dt (Aᵀ q̇) = Aᵀ q̈ + Ȧᵀ q̇ = 0.
        A = model.CalcA(q)
        rate = A.T @ qddot + dynamics.CalcConstraintVelocityRate(q, qdot)
        worst["constraint"] = max(worst["constraint"], _Close(rate, 0.0))
    assert max(worst.values()) <= RTOL


def test_constraint_rate_term_matches_autodiff(model, dynamics):
    """Ȧᵀ q̇ (dual numbers along q̇) against AutoDiffXd of model.CalcA along q̇, also for a q̇
    off the constraint."""
    rng = np.random.default_rng(10)
    for _ in range(20):
        q = rng.uniform(-3.0, 3.0, N)
        qdot = rng.uniform(-2.0, 2.0, N)
        q_ad = np.array([AutoDiffXd(qi, np.array([vi])) for qi, vi in zip(q, qdot)])
        Adot = np.array([[entry.derivatives()[0] if isinstance(entry, AutoDiffXd)
                          and entry.derivatives().size else 0.0 for entry in row]
                         for row in model.CalcA(q_ad)])
        _Close(dynamics.CalcConstraintVelocityRate(q, qdot), Adot.T @ qdot, rtol=1e-14)


def test_reduced_and_constrained_trajectories_agree(robot, model, dynamics):
    """Both forms in one diagram (one integrator, ε = 1e-10, RK5), driven by the same
    sinusoidal τ for 3 s from q̇(0) = S η(0). q and q̇ = Sη agree to the integration error.
    Aᵀq̇ = ASη is zero to round-off along the reduced trajectory (by construction); along the
    constrained one it is held only by the acceleration-level constraint, so it drifts at the
    integrator's error level."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot, dynamics))
    constrained = builder.AddSystem(_ConstrainedPlant(dynamics))
    source = builder.AddSystem(Sine(np.array([8.0, 0.6, 0.3, 0.1]), np.array([1.3, 2.0, 2.5, 3.0]),
                                    np.array([0.2, 0.0, 0.5, 1.0])))
    builder.Connect(source.get_output_port(0), plant.get_input_port(0))
    builder.Connect(source.get_output_port(0), constrained.get_input_port(0))
    log_r = LogVectorOutput(plant.GetOutputPort("state"), builder, 0.02)
    log_c = LogVectorOutput(constrained.get_output_port(0), builder, 0.02)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    rng = np.random.default_rng(11)
    q0, eta0, _ = _RandomState(rng)
    plant.SetStateInContext(plant.GetMyContextFromRoot(context), q0, eta0)
    constrained.GetMyContextFromRoot(context).SetContinuousState(
        np.concatenate([q0, model.CalcQdot(q0, eta0)]))
    accuracy = 1e-10
    integrator = _UseRungeKutta5(simulator, accuracy)
    simulator.AdvanceTo(3.0)
    Xr, Xc = log_r.FindLog(context).data(), log_c.FindLog(context).data()
    steps = integrator.get_num_steps_taken()
    # Global error of either solution: at most the sum of the local errors, N ε max(1, |x|), times
    # the growth of errors over 3 s (taken < 10 here). That bound is ~1e-4; the observed
    # difference is ~2e-10, so a tighter empirical bound of 1e-8 is asserted as well.
    scale = max(1.0, np.max(np.abs(Xc)))
    bound = 10 * steps * accuracy * scale
    diff_q = np.max(np.abs(Xr[:N] - Xc[:N]))
    qdot_r = np.array([model.CalcQdot(x[:N], x[N:]) for x in Xr.T]).T
    diff_qdot = np.max(np.abs(qdot_r - Xc[N:]))
    assert diff_q <= bound and diff_qdot <= bound, (diff_q, diff_qdot, bound)
    assert max(diff_q, diff_qdot) <= 1e-8, (diff_q, diff_qdot)
    assert np.max(np.abs(Xr[:N, -1] - Xr[:N, 0])) > 0.1  # the robot did move
    # Aᵀ q̇ along both trajectories.
    drift_r = max(abs((model.CalcA(x[:N]).T @ model.CalcQdot(x[:N], x[N:]))[0])
                  for x in Xr.T)
    assert drift_r <= 1e-15 * max(1.0, np.max(np.abs(Xr[N:])))  # round-off of a·b − b·a
    drift_c = max(abs((model.CalcA(x[:N]).T @ x[N:])[0]) for x in Xc.T)
    assert drift_c <= bound, (drift_c, bound)
    assert drift_c <= 1e-8  # observed ~2e-13


# ---- scalar types --------------------------------------------------------------------------


def test_autodiff_plant_matches_float_plant_and_finite_differences(plant):
    plant_ad = plant.ToAutoDiffXd()
    assert isinstance(plant_ad, MobileManipulatorPlant_[AutoDiffXd])
    rng = np.random.default_rng(12)
    worst_value, worst_gradient = 0.0, 0.0
    for trial in range(10):
        q, eta, tau = _RandomState(rng)
        z = np.concatenate([q, eta, tau])
        xdot = _Derivatives(plant, _PlantContext(plant, q, eta, tau))
        z_ad = InitializeAutoDiff(z).ravel()
        context_ad = _PlantContext(plant_ad, z_ad[:N], z_ad[N:N + M_ACT], z_ad[N + M_ACT:])
        xdot_ad = _Derivatives(plant_ad, context_ad)
        worst_value = max(worst_value, _Close(ExtractValue(xdot_ad).ravel(), xdot, rtol=1e-12))
        if trial < 3:
            # Central differences, h = 1e-6: truncation ~h² |f'''| / 6 and round-off
            # ~ε |f| / h ~ 2e-16 * 1e3 / 1e-6 = 2e-7 absolute for |f| ~ 1e3, where |∂f/∂z|
            # is ~1e3 too: 1e-7 relative to max(1, |∂f/∂z|) (observed 2.5e-10).
            G = ExtractGradient(xdot_ad)
            h = 1e-6
            G_fd = np.empty_like(G)
            for j in range(z.size):
                zp, zm = z.copy(), z.copy()
                zp[j] += h
                zm[j] -= h
                fp = _Derivatives(plant, _PlantContext(plant, zp[:N], zp[N:N + M_ACT],
                                                      zp[N + M_ACT:]))
                fm = _Derivatives(plant, _PlantContext(plant, zm[:N], zm[N:N + M_ACT],
                                                      zm[N + M_ACT:]))
                G_fd[:, j] = (fp - fm) / (2 * h)
            worst_gradient = max(worst_gradient, _Close(G, G_fd, rtol=1e-7))
        for name in ("qdot", "r", "rdot", "lambda", "state"):
            value = plant.GetOutputPort(name).Eval(_PlantContext(plant, q, eta, tau))
            value_ad = plant_ad.GetOutputPort(name).Eval(context_ad)
            _Close(ExtractValue(value_ad).ravel(), value, rtol=1e-12)
    assert worst_value <= 1e-12 and worst_gradient <= 1e-7


def test_symbolic_plant_matches_float_plant(plant):
    from test_urdf_and_multibody import SymbolicDynamicsRefused

    plant_sym = SymbolicDynamicsRefused(plant.ToSymbolic)
    if plant_sym is True:
        return
    rng = np.random.default_rng(13)
    q, eta, tau = _RandomState(rng)
    context = plant_sym.CreateDefaultContext()
    plant_sym.SetStateInContext(context, q, eta)
    plant_sym.get_input_port(0).FixValue(context, tau)
    xdot = _Derivatives(plant_sym, context)
    values = np.array([e.Evaluate() for e in xdot])
    _Close(values, _Derivatives(plant, _PlantContext(plant, q, eta, tau)))
    r = plant_sym.GetOutputPort("r").Eval(context)
    _Close([e.Evaluate() for e in r],
           plant.GetOutputPort("r").Eval(_PlantContext(plant, q, eta, tau)))


def test_autodiff_dynamics_methods_match_float(dynamics, dynamics_ad):
    rng = np.random.default_rng(14)
    q, eta, tau = _RandomState(rng)
    M, m = dynamics.CalcMandm(q, eta)
    M_ad, m_ad = dynamics_ad.CalcMandm(q, eta)
    _Close(ExtractValue(M_ad), M)
    _Close(ExtractValue(m_ad).ravel(), m)
    qdd, lam = dynamics.CalcConstrainedDynamics(q, dynamics.model.CalcQdot(q, eta), tau)
    qdd_ad, lam_ad = dynamics_ad.CalcConstrainedDynamics(q, dynamics.model.CalcQdot(q, eta), tau)
    _Close(ExtractValue(qdd_ad).ravel(), qdd)
    _Close(ExtractValue(lam_ad).ravel(), lam)
    _Close(ExtractValue(dynamics_ad.CalcConstraintForce(q, eta, tau)).ravel(), lam)


# ---- input matrices and mass errors ----------------------------------------------------------


def test_other_input_matrices(model, multibody, dynamics):
    """A constant E, a callable E that compiles symbolically, and one that only takes floats,
    against η̇ = M⁻¹ (Sᵀ E τ − m) from explicit products."""
    rng = np.random.default_rng(15)
    E_const = rng.uniform(-1.0, 1.0, (N, M_ACT))

    def E_generic(q):  # differential-drive wheel torques to (x, y, φ) and two joints
        return model.CalcS(q) @ np.diag([1.0 / 0.0975, 0.5, 1.0, 1.0])

    def E_float_only(q):
        c = math.cos(float(q[2]))
        return np.array([[c, 0, 0, 0], [math.sin(float(q[2])), 0, 0, 0], [0, 2.0, 0, 0],
                         [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)

    for E_spec in (E_const, E_generic, E_float_only):
        rd = ReducedDynamics(model, multibody, E_spec)
        for _ in range(10):
            q, eta, tau = _RandomState(rng)
            E = E_spec if isinstance(E_spec, np.ndarray) else E_spec(q)
            _Close(rd.CalcInputMatrix(q), E, rtol=0.0)
            M, m = dynamics.CalcMandm(q, eta)
            S = model.CalcS(q)
            _Close(rd.CalcEtaDot(q, eta, tau), np.linalg.solve(M, S.T @ E @ tau - m))
            a = rng.uniform(-1.0, 1.0, M_ACT)
            _Close(rd.CalcEtaDot(q, eta, rd.CalcInverseDynamicsTorque(q, eta, a)), a, rtol=1e-9)
    assert ReducedDynamics(model, multibody, "S").input_matrix == INPUT_MATRIX_S


def test_generated_hot_paths_equal_the_explicit_equations(model, multibody):
    """The generated float functions the simulation calls every evaluation (traced from the one
    implementation of each equation) against eq. 8 (M⁻¹ (Sᵀ E τ − m) from CalcMandm), eq. 9
    ((Sᵀ E)⁻¹ (m + M a)) and the KKT λ of eq. 7, for E = S, a constant E and a float-only
    callable E (called from the generated code)."""
    rng = np.random.default_rng(18)
    E_const = np.vstack([np.eye(M_ACT), np.zeros((1, M_ACT))]) + 0.3 * rng.uniform(
        -1.0, 1.0, (N, M_ACT))

    def E_float_only(q):
        E = np.array(model.CalcS(np.asarray(q, dtype=float)))
        E[:, 0] *= 2.0 + math.cos(float(q[3]))
        return E

    for E_spec in ("S", E_const, E_float_only):
        rd = ReducedDynamics(model, multibody, E_spec)
        ws = rd.CreateWorkspace()
        f_x = rd.StateDerivativeFunction()
        f_tau = rd.InverseDynamicsTorqueFunction()
        f_lam = rd.ConstraintForceFunction()
        assert ("_input_matrix(" in f_x.source) == (E_spec is E_float_only)
        for _ in range(20):
            q, eta, tau = _RandomState(rng)
            a = rng.uniform(-3.0, 3.0, M_ACT)
            args = (q.tolist(), eta.tolist())
            xdot = f_x(ws, *args, tau.tolist())
            assert isinstance(xdot, tuple) and len(xdot) == N + M_ACT
            S = model.CalcS(q)
            E = E_spec(q) if callable(E_spec) else (S if isinstance(E_spec, str) else E_spec)
            M, m = rd.CalcMandm(q, eta)
            _Close(xdot[:N], S @ eta, rtol=1e-15)
            _Close(xdot[N:], np.linalg.solve(M, S.T @ E @ tau - m))
            tau_a = f_tau(ws, *args, a.tolist())
            _Close(tau_a, np.linalg.solve(S.T @ E, m + M @ a))
            _Close(rd.CalcInverseDynamicsTorque(q, eta, a), tau_a, rtol=0.0)
            lam = f_lam(ws, *args, tau.tolist())
            _Close(lam, rd.CalcConstrainedDynamics(q, S @ eta, tau)[1])
            _Close(rd.CalcConstraintForce(q, eta, tau), lam, rtol=0.0)


def test_scaled_masses(robot, model):
    """D is linear in the masses and inertias: scaling them all by f scales D, M, m and the
    inverse-dynamics τ by f, and leaves η̇ under f τ unchanged."""
    rng = np.random.default_rng(16)
    nominal = robot.MakeDynamics()
    scaled = robot.MakeDynamics(mass_scale=1.3)
    scaled_mb = scaled.multibody_dynamics
    assert scaled_mb.mass_scale == 1.3 and nominal.multibody_dynamics.mass_scale == 1.0
    for _ in range(10):
        q, eta, tau = _RandomState(rng)
        M0, m0 = nominal.CalcMandm(q, eta)
        M1, m1 = scaled.CalcMandm(q, eta)
        _Close(M1, 1.3 * M0)
        _Close(m1, 1.3 * m0)
        _Close(scaled.CalcEtaDot(q, eta, 1.3 * tau), nominal.CalcEtaDot(q, eta, tau))
    scaled_ad = scaled.ToAutoDiffXd()
    assert scaled_ad.multibody_dynamics.mass_scale == 1.3
    _Close(ExtractValue(scaled_ad.CalcMandm(q, eta)[0]), M1)
    # The factor is relative to the URDF's masses, not cumulative, and a new object: the
    # scaled dynamics are unchanged by it.
    restored = ReducedDynamics(model, scaled_mb.ScaleMassesAndInertias(1.0))
    _Close(restored.CalcMandm(q, eta)[0], M0)
    _Close(scaled.CalcMandm(q, eta)[0], M1)
    for bad in (0.0, -1.0, math.nan, math.inf, "heavy", None, True):
        with pytest.raises(ValueError, match="factor must be a finite number > 0"):
            scaled_mb.ScaleMassesAndInertias(bad)


# ---- the plant system ------------------------------------------------------------------------


def test_plant_ports_and_default_state(model, plant):
    assert plant.num_input_ports() == 1 and plant.get_input_port(0).get_name() == "tau"
    assert plant.get_input_port(0).size() == M_ACT
    sizes = {"state": N + M_ACT, "q": N, "eta": M_ACT, "qdot": N, "r": 3, "rdot": 3, "lambda": K}
    assert [plant.get_output_port(i).get_name() for i in range(plant.num_output_ports())] == list(
        sizes)
    for name, size in sizes.items():
        port = plant.GetOutputPort(name)
        assert port.size() == size
        # Only lambda depends on tau: the others may close a loop through a controller.
        assert plant.HasDirectFeedthrough(0, port.get_index()) == (name == "lambda"), name
    context = plant.CreateDefaultContext()
    q, eta = plant.GetStateFromContext(context)
    assert np.array_equal(q, np.zeros(N)) and np.array_equal(eta, np.zeros(M_ACT))
    assert plant.get_tau_input_port().get_index() == 0
    assert plant.model is model


def test_plant_outputs(model, plant):
    rng = np.random.default_rng(17)
    q, eta, tau = _RandomState(rng)
    context = _PlantContext(plant, q, eta, tau)
    out = {name: plant.GetOutputPort(name).Eval(context)
           for name in ("state", "q", "eta", "qdot", "r", "rdot")}
    assert np.array_equal(out["state"], np.r_[q, eta])
    assert np.array_equal(out["q"], q) and np.array_equal(out["eta"], eta)
    _Close(out["qdot"], model.CalcQdot(q, eta), rtol=1e-15)
    _Close(out["r"], model.CalcPosture(q), rtol=1e-15)
    _Close(out["rdot"], model.CalcB(q) @ eta, rtol=1e-14)
    xdot = _Derivatives(plant, context)
    _Close(xdot[:N], model.CalcQdot(q, eta), rtol=1e-15)


def test_logged_outputs_equal_the_model_and_the_kkt_force(model, plant):
    """r and ṙ (logged at 100 Hz by the figures) run functions generated from the model;
    they equal its generic methods, and λ's output equals the KKT λ of eq. 7."""
    assert "def plant_outputs" in model.PlantOutputsFunction().source
    rng = np.random.default_rng(19)
    for _ in range(10):
        q, eta, tau = _RandomState(rng)
        context = _PlantContext(plant, q, eta, tau)
        _Close(plant.GetOutputPort("r").Eval(context), model.CalcPosture(q), rtol=1e-15)
        _Close(plant.GetOutputPort("rdot").Eval(context), model.CalcB(q) @ eta, rtol=1e-14)
        _Close(plant.GetOutputPort("lambda").Eval(context),
               plant.dynamics.CalcConstrainedDynamics(q, model.CalcQdot(q, eta), tau)[1])


def test_closed_loop_through_state_outputs_builds(robot, plant):
    """A controller with direct feedthrough from every state-only output to tau: no algebraic
    loop."""

    class _Feedthrough(LeafSystem):
        def __init__(self):
            super().__init__()
            for name, size in (("state", N + M_ACT), ("q", N), ("eta", M_ACT), ("qdot", N),
                               ("r", 3), ("rdot", 3)):
                self.DeclareVectorInputPort(name, size)
            self.DeclareVectorOutputPort("tau", M_ACT, self._Calc)

        def _Calc(self, context, output):
            eta = self.get_input_port(2).Eval(context)
            output.SetFromVector(-0.5 * eta)

    builder = DiagramBuilder()
    p = builder.AddSystem(MobileManipulatorPlant(robot))
    c = builder.AddSystem(_Feedthrough())
    for i, name in enumerate(("state", "q", "eta", "qdot", "r", "rdot")):
        builder.Connect(p.GetOutputPort(name), c.get_input_port(i))
    builder.Connect(c.get_output_port(0), p.get_input_port(0))
    simulator = Simulator(builder.Build())
    p.SetStateInContext(p.GetMyContextFromRoot(simulator.get_mutable_context()),
                        np.zeros(N), np.array([1.0, 0.5, 0.0, 0.0]))
    simulator.AdvanceTo(1.0)
    _, eta = p.GetStateFromContext(p.GetMyContextFromRoot(simulator.get_context()))
    assert np.all(np.abs(eta) < 1.0)  # the damping feedback slowed it down


# ---- bad input -------------------------------------------------------------------------------


def test_bad_vectors_rejected(dynamics):
    q, eta, tau = np.zeros(N), np.zeros(M_ACT), np.zeros(M_ACT)
    with pytest.raises(ValueError, match=r"tau must have shape \(4,\); got shape \(3,\)"):
        dynamics.CalcEtaDot(q, eta, np.zeros(3))
    with pytest.raises(ValueError, match=r"q must have shape \(5,\)"):
        dynamics.CalcMandm(np.zeros(4), eta)
    with pytest.raises(ValueError, match=r"eta must be finite; entries \[1\]"):
        dynamics.CalcMandm(q, np.array([0.0, math.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"tau must be finite"):
        dynamics.CalcEtaDot(q, eta, np.array([0.0, 0.0, math.inf, 0.0]))
    with pytest.raises(ValueError, match=r"a must be finite"):
        dynamics.CalcInverseDynamicsTorque(q, eta, np.array([math.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"qdot must have shape \(5,\)"):
        dynamics.CalcConstrainedDynamics(q, eta, tau)
    with pytest.raises(ValueError, match="AutoDiffXd scalars but this ReducedDynamics"):
        dynamics.CalcMandm(InitializeAutoDiff(q).ravel(), eta)


def test_bad_input_matrices_rejected(model, multibody):
    with pytest.raises(ValueError, match="unknown input_matrix 'Q'"):
        ReducedDynamics(model, multibody, "Q")
    with pytest.raises(ValueError, match=r"input_matrix has shape \(4, 4\).*\(5, 4\)"):
        ReducedDynamics(model, multibody, np.eye(4))
    with pytest.raises(ValueError, match=r"input_matrix\(q = 0\) has shape \(5, 3\)"):
        ReducedDynamics(model, multibody, lambda q: np.zeros((5, 3)))
    with pytest.raises(ValueError, match="input_matrix must be finite"):
        ReducedDynamics(model, multibody, np.full((5, 4), math.nan))
    with pytest.raises(ValueError, match="input_matrix must be 'S', a callable"):
        ReducedDynamics(model, multibody, [["a"] * 4] * 5)
    # An E whose last column is zero cannot drive joint 5: eq. 9 has no solution.
    E = np.array(model.CalcS(np.zeros(N)))
    E[:, 3] = 0.0
    with pytest.raises(ValueError, match="SᵀE must be invertible"):
        ReducedDynamics(model, multibody, E)
    with pytest.raises(ValueError, match="built on another model"):
        MobileManipulatorPlant(PioneerCyton5Dof(), ReducedDynamics(model, multibody))
    with pytest.raises(ValueError, match="dynamics must be a ReducedDynamics"):
        MobileManipulatorPlant(PioneerCyton5Dof(), "dynamics")
    with pytest.raises(ValueError, match="robot must be an mm_drake Robot"):
        MobileManipulatorPlant(model)
    with pytest.raises(ValueError, match="model must be a MobileManipulatorModel"):
        ReducedDynamics("model", multibody)


def test_singular_input_matrix_at_run_time_is_named(model, multibody):
    # An E that loses rank only where cos θ4 = 0 passes the construction check (random q) and
    # is refused, naming Sᵀ E and q, where eq. 9 has no solution.
    def E(q):
        E = np.array(model.CalcS(np.asarray(q, dtype=float)))
        E[:, 3] *= math.cos(float(q[3]))
        return E

    rd = ReducedDynamics(model, multibody, E)
    q = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0])
    with pytest.raises(SingularInputMatrixError, match=r"Sᵀ E.*eq. 9 has no solution.*at q = "):
        rd.CalcInverseDynamicsTorque(q, np.zeros(M_ACT), np.ones(M_ACT))


def test_plant_rejects_bad_state_and_tau(plant):
    context = plant.CreateDefaultContext()
    with pytest.raises(ValueError, match=r"q must have shape \(5,\); got shape \(4,\)"):
        plant.SetStateInContext(context, np.zeros(4), np.zeros(M_ACT))
    with pytest.raises(ValueError, match=r"eta must be finite"):
        plant.SetStateInContext(context, np.zeros(N), np.array([0.0, math.nan, 0.0, 0.0]))
    with pytest.raises(RuntimeError, match="size"):
        plant.get_input_port(0).FixValue(context, np.zeros(3))
    # A NaN written into the state behind the helper's back: caught at evaluation.
    context.SetTime(1.5)
    context.SetContinuousState(np.r_[np.zeros(N), 0.0, np.nan, 0.0, 0.0])
    plant.get_input_port(0).FixValue(context, np.zeros(M_ACT))
    with pytest.raises(RuntimeError, match=r"state x = \[q; eta\] is not finite at t = 1.5 s: "
                                           r"entries \[6\] are \[nan\]"):
        plant.CalcTimeDerivatives(context, plant.AllocateTimeDerivatives())
    for name in ("q", "eta", "qdot", "r", "rdot", "lambda"):
        with pytest.raises(RuntimeError, match="is not finite"):
            plant.GetOutputPort(name).Eval(context)
    plant.SetStateInContext(context, np.zeros(N), np.zeros(M_ACT))
    plant.get_input_port(0).FixValue(context, np.array([0.0, 0.0, math.inf, 0.0]))
    with pytest.raises(ValueError, match=r"input tau is not finite at t = 1.5 s: entries \[2\]"):
        plant.CalcTimeDerivatives(context, plant.AllocateTimeDerivatives())
    with pytest.raises(ValueError, match="input tau is not finite"):
        plant.GetOutputPort("lambda").Eval(context)


def test_simulation_with_nan_input_raises(robot):
    builder = DiagramBuilder()
    p = builder.AddSystem(MobileManipulatorPlant(robot))
    source = builder.AddSystem(ConstantVectorSource(np.array([1.0, math.nan, 0.0, 0.0])))
    builder.Connect(source.get_output_port(), p.get_input_port(0))
    simulator = Simulator(builder.Build())
    with pytest.raises(ValueError, match=r"input tau is not finite at t = 0.0 s: entries \[1\]"):
        simulator.AdvanceTo(0.1)


def test_plant_autodiff_state_helpers(plant):
    plant_ad = plant.ToAutoDiffXd()
    context = plant_ad.CreateDefaultContext()
    plant_ad.SetStateInContext(context, np.ones(N), InitializeAutoDiff(np.ones(M_ACT)).ravel())
    q, eta = plant_ad.GetStateFromContext(context)
    assert all(isinstance(v, AutoDiffXd) for v in np.r_[q, eta])
    np.testing.assert_array_equal(ExtractValue(np.r_[q, eta]).ravel(), np.ones(N + M_ACT))
    with pytest.raises(ValueError, match=r"q\b.*must be finite"):
        plant_ad.SetStateInContext(context, InitializeAutoDiff(np.full(N, math.nan)).ravel(),
                                   np.zeros(M_ACT))
