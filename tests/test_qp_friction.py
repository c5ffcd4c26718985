"""The friction budget as a constraint of the whole-body QP: the static wheel loads against the
contact twin's, the constraint force's map against eq. 7's, and (must show 4) a run past the
friction budget that makes the analytic law slip on the twin stays inside the friction cone
with the QP, the twin and the ideal model then agreeing."""

import warnings

import numpy as np
import pytest

from mm_drake.contact.closed_loop import BuildContactClosedLoop, SimulateContact
from mm_drake.contact.compare import BREAK_THRESHOLD_PERCENT, SLIP_THRESHOLD, ComparePhysics
from mm_drake.contact.scenarios import CircleScenario
from mm_drake.contact.twin import ContactParameters
from mm_drake.control.qp import FrictionBudget, QpOptions, TaskSpaceQp
from mm_drake.control.qp_terms import QpStepTerms
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.robots import Tiago
from mm_drake.robots.loads import StaticNormalLoads, WheelLoads
from mm_drake.systems.controller import MakeTaskSpaceLaw
from mm_drake.trajectories import PosePointToPoint

#: compare-physics' TIAGo arm posture (torso, arm 1-7).
ARM = (0.15, 0.2, -0.3, -1.2, 1.8, -1.5, 0.8, 0.0)
#: A floor slippery enough that the circle's ramp asks for twice the friction budget.
MU = 0.06


@pytest.fixture(scope="module")
def tiago_wheels():
    return Tiago(wheel_level=True)


def test_static_normal_loads_closed_forms():
    # Three contacts: statically determinate (the lever rule).
    P = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    loads = StaticNormalLoads(P, (0.25, 0.25), 100.0)
    assert np.allclose(loads, [50.0, 25.0, 25.0], rtol=0, atol=1e-12)
    # Four contacts of a square, C in the middle: equal shares (the minimum-norm solution).
    square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    assert np.allclose(StaticNormalLoads(square, (0, 0), 80.0), 20.0, rtol=0, atol=1e-12)
    # C over an edge's midpoint: the far contacts would pull, so they are dropped.
    loads = StaticNormalLoads(square, (1.0, 0.0), 80.0)
    assert np.all(loads >= 0.0) and loads.sum() == pytest.approx(80.0)
    assert np.allclose(loads[[0, 3]], 0.0) and np.allclose(loads[[1, 2]], 40.0)
    with pytest.raises(ValueError, match="outside the support"):
        StaticNormalLoads(square, (1.5, 0.0), 80.0)
    with pytest.raises(ValueError, match="at least 3"):
        StaticNormalLoads(square[:2], (0, 0), 80.0)


def test_static_wheel_loads_match_the_contact_twin_at_rest(tiago_wheels):
    """The static share of the weight on each driven wheel (equal-stiffness contacts) against
    the twin's measured normal forces after 1 s at rest: within 0.5 % (measured 0.05 %)."""
    robot = tiago_wheels
    n = robot.model.num_positions()
    q0 = np.zeros(n)
    q0[3:11] = (0.2, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0)
    X0 = robot.model.CalcEndEffectorPose(q0)
    loop = BuildContactClosedLoop(robot, PosePointToPoint(X0, X0, 1.0, hold=True), 4.0, 4.0,
                                  null_space="damping")
    run = SimulateContact(loop, 1.0, q0=q0)
    measured = np.array([run.Wheel(side, "force_normal")[-1] for side in (0, 1)])
    dynamics = robot.MakeDynamics()
    ws = dynamics.CreateWorkspace()
    dynamics.CalcMandm(q0, np.zeros(robot.model.num_actuators()), workspace=ws)  # sets q
    static = WheelLoads(robot)(ws, q0)
    assert np.allclose(static, measured, rtol=5e-3, atol=0), (static, measured)
    assert static[0] > static[1] * 1.1  # the arm reaches left: more on the left wheel


def test_the_constraint_force_map_is_eq7s(tiago_wheels, tiago):
    """λ = L η̇ + l0 at the η̇ of eq. 8 is ReducedDynamics.CalcConstraintForce, and
    τ = T η̇ + t0 is eq. 9, at random states (both robots' levels)."""
    for robot in (tiago_wheels, tiago):
        dynamics = robot.MakeDynamics()
        law = MakeTaskSpaceLaw(robot, 4.0, 4.0)
        ws = dynamics.CreateWorkspace()
        model = robot.model
        n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
        rng = np.random.default_rng(3)
        for _ in range(5):
            q, eta = rng.uniform(-1, 1, n), rng.uniform(-1, 1, m)
            r_d = model.CalcPosture(q) + 0.01
            terms = QpStepTerms(law, dynamics, ws, q.tolist(), eta.tolist(), r_d.tolist(),
                                [0.0] * p, [0.0] * p, FLOAT)
            tau_law, a_law, T, t0, L, l0 = (np.array(terms[i]) for i in (0, 1, 5, 6, 9, 10))
            assert np.allclose(T @ a_law + t0, tau_law, rtol=1e-12, atol=1e-9)
            tau = rng.uniform(-5, 5, m)
            etadot = dynamics.CalcEtaDot(q, eta, tau, workspace=ws)
            lam = dynamics.CalcConstraintForce(q, eta, tau, workspace=ws)
            # τ = T η̇ + t0 is eq. 8 solved for τ, so it gives back the τ applied.
            assert np.allclose(T @ etadot + t0, tau, rtol=1e-10, atol=1e-9)
            assert np.allclose(L @ etadot + l0, lam, rtol=1e-10, atol=1e-8), (L @ etadot + l0,
                                                                              lam)


def test_base_level_friction_rows(tiago):
    """At the base level the pyramid |τ_v| ± |λ_lat| ≤ μ N holds for the QP's command at a
    state where the law asks for more (checked with the plant's own λ)."""
    dynamics = tiago.MakeDynamics()
    law = MakeTaskSpaceLaw(tiago, 16.0, 8.0)
    budget = FrictionBudget(mu=0.05)
    qp = TaskSpaceQp(tiago, law, dynamics, QpOptions(friction=budget),
                     actuator_limits=tiago.ActuatorLimits(),
                     position_limits=tiago.position_limits())
    ws, qp_ws = dynamics.CreateWorkspace(), qp.CreateWorkspace()
    model = tiago.model
    q = np.array((0.0, 0.0, 0.0, 0.2, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0))
    eta = np.zeros(10)
    eta[:2] = (0.5, 0.6)  # driving and turning
    r_d = model.CalcPosture(q) + np.array([0.2, 0.1, 0, 0, 0, 0])
    step = qp.Solve(qp_ws, ws, q.tolist(), eta.tolist(), r_d.tolist(), [0.0] * 6, [0.0] * 6)
    assert step.status == "solved"
    names = qp.constraint_names
    assert any(a for n, a in zip(names, step.active) if n.startswith("friction:"))
    loads = WheelLoads(tiago)(ws, q)
    lam = dynamics.CalcConstraintForce(q, eta, step.tau)[0]
    assert abs(step.tau[0]) + abs(lam) <= budget.mu * loads.sum() * (1 + 1e-6)
    law_tau = step.tau_law
    law_lam = dynamics.CalcConstraintForce(q, eta, law_tau)[0]
    assert abs(law_tau[0]) + abs(law_lam) > 2 * budget.mu * loads.sum()


@pytest.fixture(scope="module")
def slippery(tiago_wheels):
    """compare-physics on TIAGo past its friction budget, with the analytic law and with the
    QP that knows the floor's μ (safety 0.9 for the static load estimate)."""
    scenario = CircleScenario(tiago_wheels, radius=1.0, speed=0.5, ramp_time=2.0, duration=5.0,
                              arm_posture=ARM)
    parameters = ContactParameters(mu=MU)
    runs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the analytic run's limit crossings
        for controller in ("analytic", "qp"):
            options = {} if controller == "analytic" else {
                "controller": "qp", "qp": QpOptions(friction=FrictionBudget(mu=MU, safety=0.9))}
            runs[controller] = ComparePhysics(tiago_wheels, scenario, parameters,
                                              null_space="damping", max_wall_time=120,
                                              **options)
    return runs


def test_past_the_friction_budget_the_qp_keeps_the_wheels_rolling(slippery):
    """Must show 4: the analytic law slips (lateral slip above compare-physics' threshold, the
    ideal model's prediction off by more than 1 % of the distance: measured 0.006 m/s, 3.3 %);
    with the QP the twin's wheels roll (slip 0.0004 m/s), twin and ideal agree within 1 %
    (0.16 %), and the ideal base's acceleration stays inside the budget (0.84 of it)."""
    analytic = slippery["analytic"].Summary()
    qp = slippery["qp"].Summary()
    assert analytic["controller"] == "analytic" and qp["controller"] == "qp"
    assert not analytic["slip"]["wheels_roll"]
    assert max(analytic["slip"]["lateral_max"]) > SLIP_THRESHOLD
    assert not analytic["ideal_model_holds"]
    assert analytic["friction_budget"]["peak_over_budget"] > 1.5
    assert qp["slip"]["wheels_roll"], qp["slip"]
    assert qp["ideal_model_holds"]
    assert qp["prediction_error"]["end_effector_max_percent_of_distance"] <= \
        BREAK_THRESHOLD_PERCENT
    assert qp["friction_budget"]["peak_over_budget"] <= 1.0
    assert qp["qp"]["active_fraction"]["friction"] > 0.2
    assert qp["qp"]["relaxed_fraction"] == 0.0 and qp["qp"]["failed_steps"] == 0
    # The task lags where it asks more than friction gives, in both the twin and the model.
    ideal, contact = qp["tracking_error"]["ideal_max"], qp["tracking_error"]["contact_max"]
    assert ideal > 0.05 and abs(ideal - contact) <= 0.01 * qp["distance_travelled"]


def test_the_friction_pyramid_holds_at_every_control_step(slippery, tiago_wheels):
    """Must show 2 (friction), checked from the ideal run's logged state and τ with the plant's
    own λ (ConstraintForce) and the static loads, independently of the QP's rows."""
    run = slippery["qp"].ideal
    records = run.controller_records
    robot = tiago_wheels
    n = robot.model.num_positions()
    dynamics = robot.MakeDynamics()
    ws = dynamics.CreateWorkspace()
    loads_fn = WheelLoads(robot)
    worst = -np.inf
    for x, tau in zip(records["x"][::5], records["tau"][::5]):
        q, eta = x[:n], x[n:]
        lam = dynamics.CalcConstraintForce(q, eta, tau, workspace=ws)
        loads = loads_fn(ws, q)
        share = loads / loads.sum()
        for wheel in range(2):
            use = abs(lam[1 + wheel]) + abs(lam[0]) * share[wheel]
            worst = max(worst, use / (0.9 * MU * loads[wheel]))
    assert worst <= 1.0 + 1e-6, worst
    assert worst > 0.99  # the budget is used to its edge


def test_within_the_budget_the_qp_changes_nothing(tiago_wheels):
    """On a floor with enough friction (μ = 1) the friction rows never bind: the QP's command is
    the analytic law's at every step of a slow circle."""
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate

    scenario = CircleScenario(tiago_wheels, radius=1.0, speed=0.2, ramp_time=2.0, duration=2.0,
                              arm_posture=ARM)
    loop = BuildClosedLoop(tiago_wheels, scenario.trajectory, scenario.Kp, scenario.Kd,
                           controller="qp", null_space="damping", desired_input="stacked",
                           qp=QpOptions(efforts=False, speeds=False, joint_limits=False,
                                        friction=FrictionBudget(mu=1.0)))
    run = Simulate(loop, 2.0, q0=scenario.q0, limits="ignore")
    records = run.controller_records
    assert not records["active"].any()
    rel = np.max(np.abs(records["tau"] - records["tau_law"])) / np.max(np.abs(records["tau_law"]))
    assert rel <= 1e-6, rel


def test_wheel_loads_of_a_robot_without_ground_geometry_say_what_to_give():
    """The paper's Pioneer preset has no collision geometry to stand on: WheelLoads refuses it
    by name and points to FrictionBudget(normal_load=...) (it used to fail on an attribute only
    robots read by FromUrdf have)."""
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.robots.stance import BaseSupport

    pioneer = PioneerCyton5Dof(wheel_level=True)
    assert BaseSupport(pioneer) is None
    with pytest.raises(ValueError, match=r"no round collision geometry.*normal_load"):
        WheelLoads(pioneer)
