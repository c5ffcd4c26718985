"""The task-space controller (eqs. 9-11), the closed loop and the paper's Figure 2 scenario.

What is checked, and why the tolerances are what they are:

- eq. 10: with a perfect model and B of full rank, the logged r̃(t) is the analytic solution of
  r̃̈ + K_d r̃̇ + K_p r̃ = 0 (per coordinate: critically, under- and over-damped gains). The only
  difference left is the integration error, so the tolerance is the integrator's accuracy
  setting (Drake's error control keeps each step's local error below it, and the error dynamics
  contract: all their eigenvalues have Re <= -1), and a tighter accuracy must shrink the
  deviation (it does, by ~100×): a modelling error would not.
- Linearize: the closed loop converted to AutoDiffXd by Drake has the task eigenvalues K_p, K_d
  prescribe (to 1e-6: the eigenvalues of a 9 × 9 matrix of O(10) entries computed to ~1e-14,
  except for defective (repeated) ones, which are avoided by the choice of gains), and the others
  are asserted with their reasons (self-motion, nonholonomic direction).
- Hard cases: bounds derived in each test.
- Bad inputs: the error type and the words that tell the user what to fix.
"""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize
from pydrake.trajectories import PiecewisePolynomial

from mm_drake.analysis.verification import AnalyticErrorOfEq10
from mm_drake.control.gains import PredictedTaskEigenvalues, ValidateGain
from mm_drake.control.task_space import (
    DEFAULT_NULL_SPACE_DAMPING,
    SingularityDamping,
    SingularTaskJacobianError,
)
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.robots import PioneerCyton5Dof
from mm_drake.robots.pioneer_cyton import LINK4_LENGTH
from mm_drake.scenarios.example_run import RunExample
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE, PIONEER_3DX_TOP_SPEED
from mm_drake.systems.closed_loop import (
    STALE_CACHE_SCHEMES,
    BuildClosedLoop,
    Simulate,
)
from mm_drake.systems.controller import TaskSpaceControl, TaskSpaceController
from mm_drake.systems.desired import DesiredPostureSource
from mm_drake.trajectories import Circle, Constant

N, M, P = 5, 4, 3


_AnalyticError = AnalyticErrorOfEq10  # r̃(t) of r̃̈ + kd r̃̇ + kp r̃ = 0, any damping


def _QWithEndEffectorAt(model, phi, theta4, theta5, xy):
    """q with the given angles and the base placed so that the end effector is at xy."""
    q = np.array([0.0, 0.0, phi, theta4, theta5])
    r = model.CalcPosture(q)
    q[0] += xy[0] - r[0]
    q[1] += xy[1] - r[1]
    return q


# ---- eq. 10 ------------------------------------------------------------------------------


def test_closed_loop_error_is_the_analytic_solution_of_eq_10(robot, model):
    # One coordinate critically damped (s+2)², one under-damped, one over-damped.
    kp = np.array([4.0, 9.0, 6.0])
    kd = np.array([4.0, 3.0, 7.0])
    duration = 6.0
    trajectory = Circle([0.0, 0.0], 1.0, 20.0, duration=duration)
    q0 = np.array([0.90, -0.40, 1.45, 0.25, -0.25])
    eta0 = np.array([0.1, 0.5, -0.1, 0.2])
    # The initial error and rate, independently of the controller.
    r_d0 = trajectory.value(0.0)[:, 0]
    rdot_d0 = trajectory.EvalDerivative(0.0, 1)[:, 0]
    e0 = model.WrapPostureError(r_d0 - model.CalcPosture(q0))
    ed0 = rdot_d0 - model.CalcB(q0) @ eta0
    assert np.all(np.abs(e0) > 0.05) and np.all(np.abs(ed0) > 0.05)  # a real transient

    # The manipulability null space keeps B far from singular (checked below), so B⁺ is exact.
    closed_loop = BuildClosedLoop(robot, trajectory, kp, kd, null_space="manipulability")
    deviations = {}
    for accuracy in (1e-6, 1e-8):
        result = Simulate(closed_loop, duration, q0=q0, eta0=eta0, integrator="runge_kutta3",
                          accuracy=accuracy)
        assert result.manipulability.min() > 0.2 > SingularityDamping().threshold
        np.testing.assert_allclose(result.posture_error[0], e0, atol=1e-15)
        np.testing.assert_allclose(result.posture_error_rate[0], ed0, atol=1e-15)
        analytic = np.column_stack(
            [_AnalyticError(result.times, e0[i], ed0[i], kp[i], kd[i]) for i in range(P)])
        deviation = float(np.max(np.abs(result.posture_error - analytic)))
        # Seen: 3.8e-8 at 1e-6, 4.9e-10 at 1e-8.
        assert deviation < accuracy, (accuracy, deviation)
        deviations[accuracy] = deviation
    assert deviations[1e-8] < 0.1 * deviations[1e-6]


# ---- the float hot path against the literal eq. 9 and against AutoDiffXd ---------------------


def _LiteralEquations(model, dyn, law, q, eta, rd, rv, ra, a_null):
    """Eqs. 9-11 written out with numpy, independently of the package's algebra: the damped
    B⁺ = Bᵀ (B Bᵀ + λ² I)⁻¹ with λ² of the Nakamura-Hanafusa rule, a = B⁺ (v − B a₀) + a₀, and
    τ = (SᵀE)⁻¹ (m + M a) with M, m from CalcMandm."""
    r, B, Bdot_eta = model.CalcTaskKinematics(q, eta)
    e = model.WrapPostureError(rd - r)
    ed = rv - B @ eta
    v = ra - Bdot_eta + law.Kd @ ed + law.Kp @ e
    G = B @ B.T
    w = math.sqrt(max(np.linalg.det(G), 0.0))
    d = law.damping
    lam2 = d.max_damping**2 * (1 - w / d.threshold) ** 2 if w < d.threshold else 0.0
    a = B.T @ np.linalg.solve(G + lam2 * np.eye(len(r)), v - B @ a_null) + a_null
    M, m = dyn.CalcMandm(q, eta)
    S = model.CalcS(q)
    tau = np.linalg.solve(S.T @ dyn.CalcInputMatrix(q), m + M @ a)
    return tau, a, e, ed, w, lam2


@pytest.mark.parametrize("null_space", ["damping", "manipulability", "none"])
def test_generated_control_equals_the_generic_law_and_the_literal_equations(
        robot, model, dynamics, null_space):
    """The "tau" output runs ONE function generated from the control law (eq. 11) and eq. 9;
    it equals the generic implementation run on floats exactly (it is traced from it), and the
    equations written out with numpy (_LiteralEquations) to round-off, at random states, for
    diagonal and full gains, with and without the singularity damping, and with a scaled-mass
    model. The null-space term a₀ of the literal equations is the generic law's (with B⁺ B it
    drops out where B has full rank... except through B⁺(−B a₀) + a₀, which is what is
    checked). Tolerance: both are O(100) floating-point operations on O(1-10) numbers, but
    random states include nearly singular B (the damped inverse amplifies round-off by up to
    ~60); 1e-11 relative to |τ| (seen: 2e-13)."""
    rng = np.random.default_rng(7)
    gains = [(4.0, 4.0), (np.array([[4.0, 1.0, 0.0], [1.0, 5.0, 0.5], [0.0, 0.5, 3.0]]),
                          [1.0, 2.0, 3.0])]
    scaled = robot.MakeDynamics(mass_scale=1.2)
    worst = 0.0
    for dyn in (dynamics, scaled):
        for Kp, Kd in gains:
            for damping in (SingularityDamping(), SingularityDamping(0.2, 0.05)):
                c = TaskSpaceController(robot, Kp, Kd, null_space=null_space, damping=damping,
                                        dynamics=dyn)
                ctx = c.CreateDefaultContext()
                ws = dyn.CreateWorkspace()
                for _ in range(15):
                    q = rng.uniform(-3.0, 3.0, N)
                    eta = rng.uniform(-1.0, 1.0, M)
                    rd, rv, ra = rng.uniform(-1.0, 1.0, (3, P))
                    for name, value in (("plant_state", np.concatenate([q, eta])),
                                        ("r_d", rd), ("rdot_d", rv), ("rddot_d", ra)):
                        c.GetInputPort(name).FixValue(ctx, value)
                    tau = c.GetOutputPort("tau").Eval(ctx)
                    lists = [x.tolist() for x in (q, eta, rd, rv, ra)]
                    generic = TaskSpaceControl(c.law, dyn, ws, *lists, FLOAT)
                    np.testing.assert_array_equal(tau, generic[0])
                    ref = c.CalcControl(*lists)
                    np.testing.assert_array_equal(ref["tau"], generic[0])
                    a = np.array(ref["a"])
                    a_null = a - np.linalg.pinv(model.CalcB(q)) @ (model.CalcB(q) @ a) if (
                        null_space != "none") else np.zeros(M)
                    # a₀'s component in B's row space is removed by the law: only its
                    # null-space part matters, which a itself determines (a − B⁺ B a).
                    tau_lit, a_lit, e, ed, w, lam2 = _LiteralEquations(
                        model, dyn, c.law, q, eta, rd, rv, ra, a_null)
                    scale = 1.0 + np.max(np.abs(tau_lit))
                    if lam2 == 0.0:
                        worst = max(worst, np.max(np.abs(tau - tau_lit)) / scale)
                        np.testing.assert_allclose(a, a_lit, rtol=1e-9, atol=1e-9)
                    # The same τ through ReducedDynamics' own eq. 9.
                    tau_idt = dyn.CalcInverseDynamicsTorque(q, eta, a)
                    worst = max(worst, np.max(np.abs(tau_idt - tau)) / scale)
                    np.testing.assert_allclose(ref["posture_error"], e, atol=1e-15)
                    np.testing.assert_allclose(ref["posture_error_rate"], ed, atol=1e-12)
                    assert ref["manipulability"] == pytest.approx(w, abs=1e-12)
                    assert ref["manipulability"] == pytest.approx(model.CalcManipulability(q),
                                                                  abs=1e-12)
                    assert ref["damping"] == pytest.approx(lam2, abs=1e-14)
    assert worst < 1e-11


def test_generated_control_is_readable_source(robot, dynamics):
    # The generated function's source is registered: inspect finds it, and it names where it
    # comes from.

    c = TaskSpaceController(robot, 4.0, 4.0, dynamics=dynamics)
    ctx = c.CreateDefaultContext()
    c.GetInputPort("plant_state").FixValue(ctx, np.r_[PAPER_EXAMPLE.q0, np.zeros(M)])
    for name in ("r_d", "rdot_d", "rddot_d"):
        c.GetInputPort(name).FixValue(ctx, np.zeros(P))
    c.GetOutputPort("tau").Eval(ctx)
    from mm_drake.codegen import GeneratedSources

    sources = [src for name, src in GeneratedSources().items() if "task_space_control" in name]
    assert sources and "TaskSpaceControl" in sources[-1]
    assert any("def task_space_control(ws, q, eta, r_d, rdot_d, rddot_d):" in src
               for src in sources)


def test_controller_ports_and_autodiff_conversion(robot, model, dynamics):
    c = TaskSpaceController(robot, [4.0, 5.0, 6.0], 4.0, null_space="manipulability",
                            dynamics=dynamics)
    assert [c.get_input_port(i).get_name() for i in range(c.num_input_ports())] == [
        "plant_state", "r_d", "rdot_d", "rddot_d"]
    assert [c.get_output_port(i).get_name() for i in range(c.num_output_ports())] == [
        "tau", "posture_error", "posture_error_rate", "manipulability"]
    x = np.array([0.3, -0.2, 0.4, 0.5, -0.3, 0.2, 0.1, -0.3, 0.4])
    rd, rv, ra = np.array([0.4, 0.1, 1.0]), np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.1, 0.2])
    ctx = c.CreateDefaultContext()
    for name, value in (("plant_state", x), ("r_d", rd), ("rdot_d", rv), ("rddot_d", ra)):
        c.GetInputPort(name).FixValue(ctx, value)
    tau = c.GetOutputPort("tau").Eval(ctx)
    e = c.GetOutputPort("posture_error").Eval(ctx)
    np.testing.assert_allclose(e, model.WrapPostureError(rd - model.CalcPosture(x[:N])),
                               atol=1e-15)
    np.testing.assert_allclose(c.GetOutputPort("posture_error_rate").Eval(ctx),
                               rv - model.CalcB(x[:N]) @ x[N:], atol=1e-15)
    assert c.GetOutputPort("manipulability").Eval(ctx)[0] == pytest.approx(
        model.CalcManipulability(x[:N]), abs=1e-14)
    # The AutoDiffXd controller (generic algebra, AutoDiffXd dynamics) gives the same τ and the
    # derivative of τ w.r.t. the state that central differences of the float one give.
    c_ad = c.ToAutoDiffXd()
    ctx_ad = c_ad.CreateDefaultContext()
    x_ad = np.array([AutoDiffXd(v, np.eye(9)[i]) for i, v in enumerate(x)], dtype=object)
    c_ad.GetInputPort("plant_state").FixValue(ctx_ad, x_ad)
    for name, value in (("r_d", rd), ("rdot_d", rv), ("rddot_d", ra)):
        c_ad.GetInputPort(name).FixValue(ctx_ad, np.array([AutoDiffXd(v) for v in value]))
    tau_ad = c_ad.GetOutputPort("tau").Eval(ctx_ad)
    np.testing.assert_allclose([v.value() for v in tau_ad], tau, rtol=1e-12, atol=1e-12)
    J_ad = np.array([v.derivatives() for v in tau_ad])
    J_fd = np.zeros((M, 9))
    h = 1e-6
    for i in range(9):
        for sign in (1.0, -1.0):
            xi = x.copy()
            xi[i] += sign * h
            c.GetInputPort("plant_state").FixValue(ctx, xi)
            J_fd[:, i] += sign * c.GetOutputPort("tau").Eval(ctx) / (2 * h)
    # Central differences err by h² |τ‴| + 1e-16 |τ| / h, ~1e-8-1e-7 here (seen 7e-8).
    np.testing.assert_allclose(J_ad, J_fd, atol=1e-7 * (1.0 + np.max(np.abs(J_fd))))


# ---- Linearize ---------------------------------------------------------------------------------


def _LinearizeAtRest(robot, q0, null_space, **options):
    model = robot.model
    Kp, Kd = [4.0, 9.0, 16.0], [5.0, 5.0, 6.0]  # distinct roots: -1, -4, -2.5±1.66j, -3±2.65j
    closed_loop = BuildClosedLoop(robot, Constant(model.CalcPosture(q0)), Kp, Kd,
                                  null_space=null_space, log_period=1.0, **options)
    diagram = closed_loop.diagram
    context = diagram.CreateDefaultContext()
    closed_loop.plant.GetMyMutableContextFromRoot(context).get_mutable_continuous_state_vector(
    ).SetFromVector(np.concatenate([q0, np.zeros(M)]))
    # Linearize converts the whole diagram to AutoDiffXd (ToAutoDiffXd) itself.
    linear = Linearize(diagram, context, InputPortSelection.kNoInput,
                       OutputPortSelection.kNoOutput)
    return linear.A(), closed_loop, PredictedTaskEigenvalues(np.diag(Kp), np.diag(Kd))


def _MatchEigenvalues(found, expected, tol):
    """Removes each expected eigenvalue from ``found`` (nearest match); returns the rest."""
    rest = list(found)
    for ev in expected:
        i = int(np.argmin([abs(f - ev) for f in rest]))
        assert abs(rest[i] - ev) < tol, (ev, rest)
        rest.pop(i)
    return np.array(rest)


def test_closed_loop_converts_to_autodiff(robot, model):
    """diagram.ToAutoDiffXd() (what Linearize does inside): the same derivatives, and their
    gradient w.r.t. the state equals central differences of the float diagram's."""
    closed_loop = BuildClosedLoop(robot, Circle([0.0, 0.0], 1.0, 20.0), [4.0, 9.0, 16.0],
                                  [5.0, 5.0, 6.0], null_space="manipulability", log_period=1.0)
    diagram, plant = closed_loop.diagram, closed_loop.plant
    x = np.array([0.9, -0.4, 1.45, 0.25, -0.25, 0.2, 0.1, -0.2, 0.3])
    context = diagram.CreateDefaultContext()
    context.SetTime(1.3)
    plant_context = plant.GetMyMutableContextFromRoot(context)

    def F(x):
        # (Fetching the mutable state each time is what invalidates the cached derivatives.)
        plant_context.get_mutable_continuous_state_vector().SetFromVector(x)
        return diagram.EvalTimeDerivatives(context).CopyToVector()

    diagram_ad = diagram.ToAutoDiffXd()
    context_ad = diagram_ad.CreateDefaultContext()
    context_ad.SetTime(AutoDiffXd(1.3))
    plant_ad = diagram_ad.GetSubsystemByName("plant")
    plant_ad.GetMyMutableContextFromRoot(context_ad).get_mutable_continuous_state_vector(
    ).SetFromVector(np.array([AutoDiffXd(v, np.eye(9)[i]) for i, v in enumerate(x)]))
    xdot_ad = diagram_ad.EvalTimeDerivatives(context_ad).CopyToVector()
    np.testing.assert_allclose([v.value() for v in xdot_ad], F(x), rtol=1e-12, atol=1e-12)
    J = np.array([v.derivatives() for v in xdot_ad])
    h = 1e-6
    J_fd = np.column_stack([(F(x + h * e) - F(x - h * e)) / (2 * h) for e in np.eye(9)])
    # Central differences err by h² |f‴| + 1e-16 |f| / h, ~1e-8 here (seen 1.2e-8).
    np.testing.assert_allclose(J, J_fd, atol=1e-7 * (1.0 + np.max(np.abs(J_fd))))


def test_linearized_closed_loop_has_the_prescribed_eigenvalues(robot, model):
    q0 = np.array([0.3, -0.2, 0.4, 0.5, -0.3])
    A, closed_loop, task = _LinearizeAtRest(robot, q0, "damping")
    assert A.shape == (N + M, N + M)
    eigenvalues = np.linalg.eigvals(A)
    # Six task eigenvalues: the roots of s² + k_d s + k_p per coordinate.
    rest = _MatchEigenvalues(eigenvalues, task, 1e-6)
    # Self-motion velocity (B's null space u = (0, 1, -1, 0)/√2): damped at -k_null; the right
    # eigenvector is [-S u / k_null; u] exactly (J_r S u = B u = 0 decouples it from the task).
    k_null = DEFAULT_NULL_SPACE_DAMPING
    rest = _MatchEigenvalues(rest, [-k_null], 1e-9)
    # The last two are 0: the self-motion POSITION (q along S u: r does not change, so nothing
    # restores it) and the base's nonholonomic lateral direction A(q) (A^T q̇ = A^T S η = 0 at
    # first order: the linearization cannot move it; left eigenvector [A; 0]).
    np.testing.assert_allclose(rest, [0.0, 0.0], atol=1e-9)
    S = model.CalcS(q0)
    u = np.array([0.0, 1.0, -1.0, 0.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(model.CalcB(q0) @ u, 0.0, atol=1e-15)
    v = np.concatenate([-S @ u / k_null, u])
    np.testing.assert_allclose(A @ v, -k_null * v, atol=1e-12)
    np.testing.assert_allclose(A @ np.concatenate([S @ u, np.zeros(M)]), 0.0, atol=1e-12)
    lateral = np.concatenate([model.CalcA(q0)[:, 0], np.zeros(M)])
    np.testing.assert_allclose(lateral @ A, 0.0, atol=1e-12)


def test_linearization_with_the_manipulability_and_no_null_space_terms(robot, model):
    # Manipulability gradient at its maximum θ4 = 0 (an equilibrium): the self-motion gets a
    # restoring term. There w = √2 a4 cos θ4 and, along u, θ4 = -σ/√2, so
    # σ̈ = -k_null σ̇ - k_w a4 c_ε σ / √2, with c_ε = w / √(w² + ε²) of the regularized gradient.
    q0 = np.array([0.3, -0.2, 0.4, 0.0, -0.3])
    A, closed_loop, task = _LinearizeAtRest(robot, q0, "manipulability")
    k_w, k_null = 20.0, DEFAULT_NULL_SPACE_DAMPING
    w = math.sqrt(2.0) * LINK4_LENGTH
    c_eps = w / math.sqrt(w * w + 1e-6)
    self_motion = np.roots([1.0, k_null, k_w * LINK4_LENGTH * c_eps / math.sqrt(2.0)])
    rest = _MatchEigenvalues(np.linalg.eigvals(A), list(task) + list(self_motion), 1e-6)
    np.testing.assert_allclose(rest, [0.0], atol=1e-9)  # only the nonholonomic direction
    # No null-space term: the self-motion is a free double integrator (a defective zero, whose
    # numerical eigenvalues are only ~sqrt(1e-16) accurate) and the lateral direction is 0.
    A, _, task = _LinearizeAtRest(robot, np.array([0.3, -0.2, 0.4, 0.5, -0.3]), "none")
    rest = _MatchEigenvalues(np.linalg.eigvals(A), task, 1e-6)
    np.testing.assert_allclose(rest, [0.0, 0.0, 0.0], atol=1e-6)


# ---- hard cases --------------------------------------------------------------------------------


def test_near_singularity_forces_stay_bounded_and_the_error_recovers(robot, model, dynamics):
    """Start 0.01 rad from θ4 = π/2 (w = 0.0021, deep in the damped zone w < w_0 = 0.03) while
    the desired pose moves along the circle. The damped inverse keeps τ bounded; the
    manipulability gradient turns the redundancy away from the singularity, after which the
    error decays with the designed dynamics."""
    q0 = _QWithEndEffectorAt(model, 0.0, math.pi / 2 - 0.01, 0.01, (1.0, 0.0))
    assert model.CalcManipulability(q0) < 0.1 * SingularityDamping().threshold
    closed_loop = BuildClosedLoop(robot, Circle([0.0, 0.0], 1.0, 20.0, duration=10.0), 4.0, 4.0,
                                  null_space="manipulability")
    result = Simulate(closed_loop, 10.0, q0=q0)
    w0 = closed_loop.controller.singularity_damping.threshold
    damped = result.manipulability < w0
    assert damped[0] and not damped[result.times > 2.0].any()  # it did pass the damped zone
    # |F| <= 20 N accelerates the 11 kg robot at 1.8 m/s²: about 2.7x the 7.5 N the same task
    # needs from the arm-straight configuration (seen: 10.4 N, 1.6 N m, 0.13 N m, 0.04 N m).
    peak = np.max(np.abs(result.tau), axis=0)
    assert peak[0] < 20.0 and peak[1] < 3.0 and np.all(peak[2:] < 0.5), peak
    # After the damped zone (left at t ≈ 1.4 s, error ≈ 0.25 m) the error decays like
    # (1 + ω t) e^(-ω t), ω = 2: below 0.25 · 13 · e^-12 ≈ 2e-5 by t = 8 s.
    assert np.max(np.abs(result.posture_error[result.times >= 8.0])) < 1e-4
    # Without the damping the exact pseudo-inverse at that state asks for forces ~1/σ_min:
    inputs = ([1.0, 0.0, math.pi / 2], [0.0, 0.31, 0.31], [0.0, 0.0, 0.0])
    undamped = TaskSpaceController(robot, 4.0, 4.0, null_space="manipulability",
                                   damping=SingularityDamping(0.0, 0.0), dynamics=dynamics)
    damped_c = closed_loop.controller
    q_off = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.02])  # a small pose error to correct
    tau_undamped = undamped.CalcControl(list(q_off), [0.0] * M, *inputs)["tau"]
    tau_damped = damped_c.CalcControl(list(q_off), [0.0] * M, *inputs)["tau"]
    assert np.max(np.abs(tau_undamped)) > 10.0 * np.max(np.abs(tau_damped))


def _L1NormOfImpulseResponse(kp, kd):
    """∫ |h(t)| dt for h the impulse response of 1/(s² + kd s + kp) (trapezoid on 40 s)."""
    t = np.linspace(0.0, 40.0, 400001)
    h = _AnalyticError(t, 0.0, 1.0, kp, kd)
    return float(np.trapezoid(np.abs(h), t))


@pytest.mark.parametrize("mass_factor", [0.8, 1.2])
def test_mass_error_of_20_percent_gives_a_bounded_error(robot, model, mass_factor):
    """The controller's model has every mass and inertia scaled by s (D, C q̇ scale by s; g = 0).
    Then τ = s (m + M a), the plant gives η̇ = s a + (s - 1) M⁻¹ m, and with B a = v (B⁺ exact):

        r̃̈ + s K_d r̃̇ + s K_p r̃ = (1 - s) d(t),   d = r̈_d - Ḃη + B M⁻¹ m  (plant's M, m).

    From r̃(0) = r̃̇(0) = 0, |r̃_i(t)| <= |1 - s| ‖h_s‖₁ sup|d_i|, h_s the impulse response of
    1/(s² + s k_d s + s k_p) (an exact bound; ‖h_s‖₁ = 1/(s k_p) when h_s >= 0, s >= 1). d is
    evaluated on the logged states with the plant's own dynamics; 2 % margin for the sampling."""
    kp, kd = 4.0, 4.0
    trajectory = Circle([0.0, 0.0], 1.0, 20.0, duration=10.0)
    q0 = _QWithEndEffectorAt(model, math.pi / 2, 0.0, 0.0, (1.0, 0.0))
    eta0 = np.linalg.pinv(model.CalcB(q0)) @ trajectory.EvalDerivative(0.0, 1)[:, 0]
    plant_dynamics = robot.MakeDynamics()
    controller_dynamics = robot.MakeDynamics(mass_scale=mass_factor)
    closed_loop = BuildClosedLoop(robot, trajectory, kp, kd, plant_dynamics=plant_dynamics,
                                  controller_dynamics=controller_dynamics,
                                  null_space="manipulability")
    result = Simulate(closed_loop, 10.0, q0=q0, eta0=eta0)
    assert np.max(np.abs(result.posture_error[0])) < 1e-14
    assert result.manipulability.min() > closed_loop.controller.singularity_damping.threshold
    d = []
    for q, eta, rddot_d in zip(result.q, result.eta, result.rddot_d):
        _, B, Bdot_eta = model.CalcTaskKinematics(q, eta)
        M_p, m_p = plant_dynamics.CalcMandm(q, eta)
        d.append(rddot_d - Bdot_eta + B @ np.linalg.solve(M_p, m_p))
    sup_d = np.max(np.abs(np.array(d)), axis=0)
    bound = abs(1.0 - mass_factor) * _L1NormOfImpulseResponse(mass_factor * kp,
                                                               mass_factor * kd) * sup_d
    error = np.max(np.abs(result.posture_error), axis=0)
    # Seen (s = 0.8): error (5.9, 5.8, 15.6) mm|mrad against bounds (6.7, 6.0, 18.2).
    assert np.all(error <= 1.02 * bound + 1e-7), (error, bound)
    assert np.all(error > 0.5 * bound)  # the model error does show, and the bound is tight
    # And the same loop with a perfect model tracks to integration accuracy.
    perfect = Simulate(BuildClosedLoop(robot, trajectory, kp, kd, null_space="manipulability"),
                       10.0, q0=q0, eta0=eta0)
    assert np.max(np.abs(perfect.posture_error)) < 1e-6


# ---- the paper example ---------------------------------------------------------------------------


def test_paper_example_runs_converges_and_respects_the_speed_limit(tmp_path):
    run = RunExample(PAPER_EXAMPLE, tmp_path, "paper_example")
    result = run.result
    assert result.times[-1] == pytest.approx(PAPER_EXAMPLE.duration)
    e = result.posture_error
    assert np.all(np.abs(e[0]) > 0.05)  # a non-zero initial error...
    assert np.max(np.abs(e[result.times >= 10.0])) < 1e-6  # ...that converges (Figure 2)
    assert np.max(np.abs(result.eta[:, 0])) < PIONEER_3DX_TOP_SPEED
    assert result.manipulability.min() > 0.2
    names = {p.name for p in run.files}
    for stem in ("posture_error", "path", "actuators", "constraint_and_manipulability"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    for path in run.files:
        assert path.stat().st_size > 1000
    data = np.load(tmp_path / "paper_example.npz")
    np.testing.assert_array_equal(data["times"], result.times)
    np.testing.assert_array_equal(data["lambda"], result.lambda_)
    assert int(data["stats_derivative_evaluations"]) == result.stats["derivative_evaluations"]
    with open(tmp_path / "paper_example.csv") as f:
        header = f.readline().strip().split(",")
        first = [float(v) for v in f.readline().strip().split(",")]
    assert header[0] == "t [s]" and "q_theta4 [rad]" in header and "tau_v [N]" in header
    assert len(first) == len(header)
    assert first[header.index("posture_error_x_E [m]")] == pytest.approx(e[0, 0], abs=1e-15)


def test_stacked_desired_input_is_the_same_closed_loop(robot, model, dynamics):
    """desired_input="stacked" (one 'desired' port) only changes how r_d, ṙ_d, r̈_d travel:
    the same arithmetic on the same numbers, so the same trajectory to the last bit."""
    trajectory = Circle([0.0, 0.0], 1.0, 20.0, duration=3.0)
    q0 = PAPER_EXAMPLE.q0
    runs = [Simulate(BuildClosedLoop(robot, trajectory, 4.0, 4.0, null_space="manipulability",
                                     desired_input=layout), 3.0, q0=q0)
            for layout in ("separate", "stacked")]
    np.testing.assert_array_equal(runs[0].times, runs[1].times)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    c = TaskSpaceController(robot, 4.0, 4.0, desired_input="stacked", dynamics=dynamics)
    assert [c.get_input_port(i).get_name() for i in range(c.num_input_ports())] == [
        "plant_state", "desired"]
    ctx = c.CreateDefaultContext()
    c.GetInputPort("plant_state").FixValue(ctx, np.zeros(N + M))
    c.GetInputPort("desired").FixValue(ctx, np.array([0.0] * 4 + [math.nan] + [0.0] * 4))
    with pytest.raises(ValueError, match=r"'desired' holds non-finite values.*entries \[4\].*"
                                         r"in rdot_d"):
        c.GetOutputPort("tau").Eval(ctx)
    with pytest.raises(ValueError, match="desired_input must be one of"):
        TaskSpaceController(robot, 4.0, 4.0, desired_input="mux", dynamics=dynamics)


def test_closed_loop_without_loggers_is_the_same_simulation(robot, model):
    """log_period=None builds no loggers (the dynamics alone, as benchmarked); Simulate then
    reports one sample, the final one, evaluated from the final context. Loggers that sample
    only at the start and the end do not change the integrator's steps, so it is the logged
    run's last sample to the last bit."""
    trajectory = Circle([0.0, 0.0], 1.0, 20.0, duration=2.0)
    q0 = PAPER_EXAMPLE.q0
    runs = {lp: Simulate(BuildClosedLoop(robot, trajectory, 4.0, 4.0, log_period=lp,
                                         null_space="manipulability"), 2.0, q0=q0)
            for lp in (None, 2.0)}
    bare, logged = runs[None], runs[2.0]
    assert BuildClosedLoop(robot, trajectory, 4.0, 4.0, log_period=None).loggers == {}
    assert bare.times.tolist() == [2.0] and logged.times.tolist() == [0.0, 2.0]
    assert bare.stats["steps"] == logged.stats["steps"]
    assert bare.stats["log_period"] is None
    for key, array in bare.Arrays().items():
        assert array.shape[0] == 1, key
        np.testing.assert_array_equal(array[-1], logged.Arrays()[key][-1], err_msg=key)


def test_simulate_reports_progress_and_statistics(robot, model):
    closed_loop = BuildClosedLoop(robot, Constant([1.0, 0.0, 1.5]), 4.0, 4.0, log_period=0.1)
    seen = []
    result = Simulate(closed_loop, 1.0, q0=[0.9, -0.3, 1.5, 0.0, 0.0],
                      progress=lambda t, T: seen.append((t, T)))
    assert seen and seen[-1] == (pytest.approx(1.0), 1.0)
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:]))
    assert len(result.times) == 11
    stats = result.stats
    assert stats["steps"] > 0 and stats["derivative_evaluations"] >= stats["steps"]
    assert stats["wall_time"] > 0.0 and stats["real_time_factor"] > 0.0
    fixed = Simulate(closed_loop, 1.0, q0=[0.9, -0.3, 1.5, 0.0, 0.0], integrator="runge_kutta2",
                     max_step=1e-3)
    assert not fixed.stats["error_controlled"] and fixed.stats["steps"] >= 1000


# ---- bad input ---------------------------------------------------------------------------------


def test_gains_must_be_symmetric_positive_definite(robot, model, dynamics):
    with pytest.raises(ValueError, match=r"Kp must be symmetric.*largest \|K - K\^T\|"):
        TaskSpaceController(robot, [[4, 1, 0], [0, 4, 0], [0, 0, 4]], 4.0, dynamics=dynamics)
    with pytest.raises(ValueError, match=r"Kd must be positive definite.*eigenvalues are "
                                         r"\[-2.0, 1.0, 3.0\]"):
        TaskSpaceController(robot, 4.0, [1.0, -2.0, 3.0], dynamics=dynamics)
    with pytest.raises(ValueError, match=r"eigenvalues are \[-1.0, 3.0, 3.0\]"):
        TaskSpaceController(robot, [[1, 2, 0], [2, 1, 0], [0, 0, 3]], 4.0, dynamics=dynamics)
    with pytest.raises(ValueError, match="positive definite"):
        ValidateGain("Kp", 0.0, 3)
    with pytest.raises(ValueError, match="finite"):
        ValidateGain("Kp", math.nan, 3)
    with pytest.raises(ValueError, match=r"p = 3 entries.*got shape \(2,\)"):
        ValidateGain("Kd", [1.0, 2.0], 3)
    with pytest.raises(ValueError, match="must be a number"):
        ValidateGain("Kd", "stiff", 3)
    with pytest.raises(ValueError, match="null_space must be one of"):
        TaskSpaceController(robot, 4.0, 4.0, null_space="posture", dynamics=dynamics)
    # The paper robot's joints have no limits (its URDF bounds only the floor's x, y).
    with pytest.raises(ValueError, match="needs a coordinate of q with two finite limits"):
        TaskSpaceController(robot, 4.0, 4.0, null_space="joint_limits", dynamics=dynamics)
    with pytest.raises(ValueError, match="null_space_damping"):
        TaskSpaceController(robot, 4.0, 4.0, null_space_damping=-1.0, dynamics=dynamics)
    np.testing.assert_array_equal(ValidateGain("Kp", [1.0, 2.0, 3.0], 3), np.diag([1.0, 2, 3]))


def test_wrong_port_sizes_are_refused(robot, model, dynamics):
    c = TaskSpaceController(robot, 4.0, 4.0, dynamics=dynamics)
    ctx = c.CreateDefaultContext()
    with pytest.raises(RuntimeError, match=r"size=9 for input port 'plant_state'.*size=8"):
        c.GetInputPort("plant_state").FixValue(ctx, np.zeros(8))
    with pytest.raises(RuntimeError, match=r"size=3 for input port 'rddot_d'.*size=2"):
        c.GetInputPort("rddot_d").FixValue(ctx, np.zeros(2))
    with pytest.raises(ValueError, match=r"2 rows but the model's task posture has p = 3"):
        BuildClosedLoop(robot, Circle([0, 0], 1.0, 20.0, dim=2), 4.0, 4.0)


def test_nan_inputs_raise_naming_the_port_and_time(robot, model, dynamics):
    c = TaskSpaceController(robot, 4.0, 4.0, dynamics=dynamics)
    ctx = c.CreateDefaultContext()
    ctx.SetTime(1.5)
    x = np.zeros(N + M)
    x[3] = math.nan
    c.GetInputPort("plant_state").FixValue(ctx, x)
    for name in ("r_d", "rdot_d", "rddot_d"):
        c.GetInputPort(name).FixValue(ctx, np.zeros(P))
    for port in ("tau", "posture_error"):
        with pytest.raises(ValueError, match=r"'plant_state' holds non-finite values at "
                                             r"t = 1.5 s: entries \[3\]"):
            c.GetOutputPort(port).Eval(ctx)
    c.GetInputPort("plant_state").FixValue(ctx, np.zeros(N + M))
    c.GetInputPort("rdot_d").FixValue(ctx, np.array([0.0, math.inf, 0.0]))
    with pytest.raises(ValueError, match=r"'rdot_d' holds non-finite values.*entries \[1\]"):
        c.GetOutputPort("tau").Eval(ctx)
    # A trajectory with a NaN, through the whole closed loop: the controller names r_d.
    bad = PiecewisePolynomial.FirstOrderHold([0.0, 10.0], np.array([[1.0, math.nan],
                                                                    [0.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"input port 'r_d' holds non-finite values at t = "):
        Simulate(BuildClosedLoop(robot, bad, 4.0, 4.0), 1.0, q0=[1.0, -0.3, 1.5, 0.0, 0.0])
    closed_loop = BuildClosedLoop(robot, Constant([1.0, 0.0, 1.5]), 4.0, 4.0)
    with pytest.raises(ValueError, match=r"q0 must be finite"):
        Simulate(closed_loop, 1.0, q0=[1.0, math.nan, 1.5, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"eta0 must have shape \(4,\)"):
        Simulate(closed_loop, 1.0, q0=np.zeros(N), eta0=np.zeros(5))
    # A singular B with the damping switched off: an error, not forces of 1e17 N.
    undamped = TaskSpaceController(robot, 4.0, 4.0, damping=SingularityDamping(0, 0),
                                   dynamics=dynamics)
    ctx = undamped.CreateDefaultContext()
    x = np.zeros(N + M)
    x[3] = math.pi / 2
    undamped.GetInputPort("plant_state").FixValue(ctx, x)
    for name in ("r_d", "rdot_d", "rddot_d"):
        undamped.GetInputPort(name).FixValue(ctx, np.zeros(P))
    with pytest.raises(SingularTaskJacobianError,
                       match=r"at q = \[0.0, 0.0, 0.0, 1.57.*B\(q\) B\(q\)ᵀ is singular and the "
                             r"singularity damping is off"):
        undamped.GetOutputPort("tau").Eval(ctx)


def test_trajectory_ending_before_the_simulation_is_an_error(robot, model):
    short = Circle([0.0, 0.0], 1.0, 20.0, duration=3.0)
    with pytest.raises(ValueError, match=r"covers \[0.0, 3.0\] s but the simulation runs over "
                                         r"\[0, 5.0\] s.*hold=True"):
        Simulate(BuildClosedLoop(robot, short, 4.0, 4.0), 5.0, q0=[1.0, -0.3, 1.5, 0.0, 0.0])
    # The source itself never extrapolates silently either.
    source = DesiredPostureSource(short)
    ctx = source.CreateDefaultContext()
    ctx.SetTime(4.0)
    with pytest.raises(ValueError, match=r"output port .rdot_d. at t = 4.0 s.*outside the "
                                         r"trajectory's span \[0.0, 3.0\]"):
        source.GetOutputPort("rdot_d").Eval(ctx)
    # hold=True is the documented way to run past the end.
    held = Circle([0.0, 0.0], 1.0, 20.0, duration=3.0, hold=True)
    result = Simulate(BuildClosedLoop(robot, held, 4.0, 4.0, log_period=0.5), 4.0,
                      q0=[1.0, -0.318, 1.5708, 0.0, 0.0])
    np.testing.assert_allclose(result.rdot_d[-1], 0.0)


def test_simulate_refuses_bad_settings(robot, model):
    closed_loop = BuildClosedLoop(robot, Constant([1.0, 0.0, 1.5]), 4.0, 4.0)
    q0 = [1.0, -0.3, 1.5, 0.0, 0.0]
    for duration in (0.0, -1.0, math.inf, math.nan, "long"):
        with pytest.raises(ValueError, match="duration must be"):
            Simulate(closed_loop, duration, q0=q0)
    with pytest.raises(ValueError, match=r"unknown integrator 'rk45'.*runge_kutta3"):
        Simulate(closed_loop, 1.0, q0=q0, integrator="rk45")
    with pytest.raises(ValueError, match="accuracy must be"):
        Simulate(closed_loop, 1.0, q0=q0, accuracy=0.0)
    with pytest.raises(ValueError, match=r"q0 must have shape \(5,\)"):
        Simulate(closed_loop, 1.0, q0=[1.0, 2.0])
    with pytest.raises(ValueError, match="log_period must be"):
        BuildClosedLoop(robot, Constant([1.0, 0.0, 1.5]), 4.0, 4.0, log_period=0.0)
    with pytest.raises(ValueError, match="robot must be an mm_drake Robot"):
        BuildClosedLoop(model, Constant([1.0, 0.0, 1.5]), 4.0, 4.0)
    with pytest.raises(ValueError, match="dynamics must be a ReducedDynamics of the robot"):
        BuildClosedLoop(robot, Constant([1.0, 0.0, 1.5]), 4.0, 4.0,
                        controller_dynamics=PioneerCyton5Dof().MakeDynamics())


# ---- Drake's FSAL schemes and stale caches -----------------------------------------------------


def _FeedbackLoopStaleCount(scheme, guard):
    """A two-state plant fed back through a controller LeafSystem; counts the derivative
    evaluations whose input is not the controller's law at the context's own (t, x)."""
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    from mm_drake.systems.closed_loop import GuardAgainstStaleCaches

    def Law(t, x):
        return -50.0 * x[0] - 3.0 * x[1] + math.sin(40.0 * t)

    class Plant(LeafSystem):
        def __init__(self):
            super().__init__()
            index = self.DeclareContinuousState(2)
            self.u = self.DeclareVectorInputPort("u", 1)
            self.DeclareStateOutputPort("x", index)
            self.stale = 0

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            u = self.u.Eval(context)[0]
            self.stale += abs(u - Law(context.get_time(), x)) > 1e-12
            derivatives.get_mutable_vector().SetFromVector([x[1], u])

    class Controller(LeafSystem):
        def __init__(self):
            super().__init__()
            self.x = self.DeclareVectorInputPort("x", 2)
            self.DeclareVectorOutputPort("u", 1, self.Calc)

        def Calc(self, context, out):
            out.SetAtIndex(0, Law(context.get_time(), self.x.Eval(context)))

    builder = DiagramBuilder()
    plant, ctrl = builder.AddSystem(Plant()), builder.AddSystem(Controller())
    builder.Connect(plant.get_output_port(0), ctrl.get_input_port(0))
    builder.Connect(ctrl.get_output_port(0), plant.get_input_port(0))
    simulator = Simulator(builder.Build())
    ResetIntegratorFromFlags(simulator, scheme, 0.1)
    simulator.get_mutable_integrator().set_target_accuracy(1e-4)
    context = simulator.get_mutable_context()
    if guard:
        assert GuardAgainstStaleCaches(context, scheme) == (scheme in STALE_CACHE_SCHEMES)
    plant.GetMyMutableContextFromRoot(context).get_mutable_continuous_state_vector(
    ).SetFromVector([1.0, 0.0])
    simulator.AdvanceTo(2.0)
    return plant.stale, simulator.get_integrator().get_num_step_shrinkages_from_error_control()


@pytest.mark.parametrize("scheme", ["runge_kutta3", "runge_kutta5", "bogacki_shampine3",
                                    "radau3"])
def test_stale_cache_guard_for_drakes_fsal_schemes(scheme):
    stale, rejections = _FeedbackLoopStaleCount(scheme, guard=False)
    if scheme in STALE_CACHE_SCHEMES:
        # The Drake behaviour the guard exists for (if this starts failing, Drake fixed it
        # and the guard can go): one stale evaluation per rejected step.
        assert rejections > 0 and stale == rejections
    else:
        assert stale == 0
    stale, _ = _FeedbackLoopStaleCount(scheme, guard=True)
    assert stale == 0


def test_logged_signals_are_the_ports_values_at_the_logged_samples(robot):
    """Simulate logs the state and the desired posture; every other signal comes from
    ClosedLoop.CalcSignals. At each logged sample it equals, to the last bit, what the
    controller's and the plant's ports output in a context at that time and state."""
    closed_loop = BuildClosedLoop(robot, Circle([0.0, 0.0], 1.0, 20.0, duration=2.0), 4.0, 4.0,
                                  log_period=0.25)
    assert sorted(closed_loop.loggers) == ["desired", "state"]
    result = Simulate(closed_loop, 2.0, q0=PAPER_EXAMPLE.q0, eta0=[0.1, 0.2, 0.0, -0.1])
    diagram, plant, controller = closed_loop.diagram, closed_loop.plant, closed_loop.controller
    context = diagram.CreateDefaultContext()
    ports = {"tau": controller, "posture_error": controller, "posture_error_rate": controller,
             "manipulability": controller, "lambda": plant, "r": plant, "rdot": plant}
    assert result.stats["signals_wall_time"] > 0.0
    for i, t in enumerate(result.times):
        context.SetTime(t)
        plant.SetStateInContext(plant.GetMyMutableContextFromRoot(context), result.q[i],
                                result.eta[i])
        for name, system in ports.items():
            value = system.GetOutputPort(name).Eval(system.GetMyContextFromRoot(context))
            logged = result.Arrays()[name][i]
            np.testing.assert_array_equal(np.atleast_1d(logged), value, err_msg=f"{name} {t}")
        desired = closed_loop.source.GetOutputPort("desired").Eval(
            closed_loop.source.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(np.r_[result.r_d[i], result.rdot_d[i], result.rddot_d[i]],
                                      desired)
