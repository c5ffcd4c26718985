"""The planner's verification (issue 15): every constraint of a plan checked independently of
the planner, at the knots and between them; the dynamics against Drake (its DirectCollocation on
the plant's AutoDiffXd conversion, and a Simulator run of the plan's τ(t)); minimum time against
the hand-made point-to-point profile scaled to the same limits; plans tracked by the closed
loops; files; failures and refusals.

Two robots: the Pioneer (no joint limits, no collision geometry: efforts, speeds, the goal, the
dynamics, minimum time) and "cartbot" (tests/cartbot.py: joint limits ±2.5 rad, collision boxes
and round ground contacts: joint limits, the friction budget on the static wheel loads, the
distances to a box). Each plan is solved once per module.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from cartbot import WHEELS, CartbotUrdf
from pydrake.planning import DirectCollocation
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from mm_drake.control.qp import FrictionBudget
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.planning import (
    EndEffectorGoal,
    LoadPlan,
    PlanningError,
    PlanOptions,
    PlanTrajectory,
    Transcription,
)
from mm_drake.robots import FromUrdf, PioneerCyton5Dof
from mm_drake.robots.loads import WheelLoads
from mm_drake.robots.pioneer_cyton import PIONEER_CYTON_5DOF_URDF
from mm_drake.scene import Box, DistanceQuery, RobotCollisionGeometry, Scene
from mm_drake.systems.plant import MobileManipulatorPlant

Q0 = np.array([0.90, -0.40, 1.45, 0.25, -0.25])
#: The plans' feasibility tolerance (PlanOptions' default): what the solver is asked for, in
#: each constraint's units; a constraint checked at the knots holds to a few times it.
FEASIBILITY = 1e-6
KNOT_TOL = 10 * FEASIBILITY


# ---- the plans ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pioneer():
    return PioneerCyton5Dof()


@pytest.fixture(scope="module")
def pioneer_goal(pioneer):
    r0 = np.asarray(pioneer.model.CalcPosture(Q0), dtype=float)
    return EndEffectorGoal(target=tuple(r0 + [0.3, 0.2, 0.0]), position_tolerance=1e-3)


def _PioneerLimits(robot):
    """The robot's actuator limits with the base's traction force and speed from its URDF's
    planar joints (60 N, 1.2 m/s; ``ActuatorLimits`` gives v none, v not being one joint's
    rate): without them a minimum-time plan pushes the base with kilonewtons."""
    limits = robot.ActuatorLimits()
    _, _, effort, velocity = _UrdfLimits(PIONEER_CYTON_5DOF_URDF, ("base_x",))
    return ActuatorLimits(limits.names, (float(effort[0]),) + tuple(limits.effort[1:]),
                          (float(velocity[0]),) + tuple(limits.velocity[1:]))


@pytest.fixture(scope="module")
def pioneer_limits(pioneer):
    return _PioneerLimits(pioneer)


@pytest.fixture(scope="module")
def pioneer_plan(pioneer, pioneer_goal, pioneer_limits):
    """Minimum time on the reduced dynamics, 12 knots, every actuator's effort and speed
    limited."""
    return PlanTrajectory(pioneer, Q0, pioneer_goal,
                          options=PlanOptions(knots=12, limits=pioneer_limits),
                          robot_spec="pioneer")


#: The elbow's range in the test's cartbot (±2.5 rad in tests/cartbot.py): the motion below
#: swings it to -0.96 rad when free, so the limit binds.
ELBOW_LIMIT = 0.7


@pytest.fixture(scope="module")
def cartbot_urdf(tmp_path_factory):
    root = ET.fromstring(CartbotUrdf())
    for joint in root.iter("joint"):
        if joint.get("name") == "elbow":
            joint.find("limit").set("lower", repr(-ELBOW_LIMIT))
            joint.find("limit").set("upper", repr(ELBOW_LIMIT))
    path = tmp_path_factory.mktemp("cartbot") / "cartbot.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


@pytest.fixture(scope="module")
def cartbot(cartbot_urdf):
    return FromUrdf(cartbot_urdf, base="differential_drive", end_effector="tool_link",
                    task="position", wheel_joints=WHEELS, name="cartbot")


CART_Q0 = np.array([0.0, 0.0, 0.0, 0.3, -0.5, 0.8])
#: A thin post beside the start: the arm swings past it (the distance is active).
POST = Scene((Box("post", size=(0.1, 0.1, 0.5), xyz=(0.35, -0.25, 0.25)),), name="post")
MU = 0.3


@pytest.fixture(scope="module")
def cartbot_goal(cartbot):
    r0 = np.asarray(cartbot.model.CalcPosture(CART_Q0), dtype=float)
    return EndEffectorGoal(target=tuple(r0 + [0.3, 0.1, -0.1]), position_tolerance=1e-3)


@pytest.fixture(scope="module")
def cartbot_plan(cartbot, cartbot_goal):
    """Minimum time with every group: efforts, speeds, joint limits, the friction budget on the
    static wheel loads (μ = 0.3), the distance to the post (d_min 5 cm), 8 knots."""
    return PlanTrajectory(cartbot, CART_Q0, cartbot_goal, scene=POST,
                          options=PlanOptions(knots=8, friction=FrictionBudget(mu=MU)))


def _UrdfLimits(path, joints):
    """(lower, upper, effort, velocity) of ``joints`` read from the URDF's text itself."""
    root = ET.parse(path).getroot()
    out = {}
    for joint in root.iter("joint"):
        if joint.get("name") in joints:
            limit = joint.find("limit")
            out[joint.get("name")] = tuple(float(limit.get(k)) for k in
                                           ("lower", "upper", "effort", "velocity"))
    return np.array([out[j] for j in joints]).T


def _Everywhere(plan, per_interval=9):
    """(times, X, τ) at the knots and at ``per_interval`` points inside each interval."""
    times, X, U = plan.Sample(per_interval)
    knots = np.hstack([plan.q, plan.eta])
    return (np.concatenate([plan.times, times]), np.vstack([knots, X]),
            np.vstack([plan.tau, U]))


# ---- 1. the constraints hold -----------------------------------------------------------------
def test_pioneer_plan_efforts_speeds_goal(pioneer, pioneer_plan, pioneer_goal, pioneer_limits):
    plan = pioneer_plan
    assert plan.status == "kSolutionFound" and plan.attempts[-1].success
    n = pioneer.model.num_positions()
    effort = np.array(pioneer_limits.effort)
    velocity = np.array(pioneer_limits.velocity)
    assert np.isfinite(effort).all() and np.isfinite(velocity).all()
    _, X, U = _Everywhere(plan)
    # τ is linear between knots: the knots' bound holds everywhere (to the solver's tolerance
    # relative to the limit).
    assert np.all(np.abs(U) <= effort * (1 + KNOT_TOL))
    # Speeds: the Bézier control points are bounded, so the cubic is (speed_margin inside).
    assert np.all(np.abs(X[:, n:]) <= velocity)
    # The goal, by the kinematics: within the position tolerance, the heading exact, at rest.
    r_end = np.asarray(pioneer.model.CalcPosture(plan.q[-1]), dtype=float)
    target = np.array(pioneer_goal.target)
    assert np.all(np.abs(r_end[:2] - target[:2]) <= 1e-3 + KNOT_TOL)
    assert abs(r_end[2] - target[2]) <= KNOT_TOL
    assert np.all(np.abs(plan.eta[-1]) <= KNOT_TOL)
    np.testing.assert_array_equal(plan.q[0], Q0)
    # The reported violations are the program's and agree with these checks.
    assert plan.MaxViolation() <= KNOT_TOL
    assert set(plan.violations["knots"]) >= {"dynamics", "efforts", "speeds", "goal", "start"}


def test_cartbot_plan_joint_limits_efforts_speeds(cartbot, cartbot_urdf, cartbot_plan):
    plan = cartbot_plan
    arm = ("shoulder", "elbow", "wrist")
    lower, upper, effort, velocity = _UrdfLimits(cartbot_urdf, arm)
    n = cartbot.model.num_positions()
    names = cartbot.model.position_names()
    iq = [names.index(j) for j in arm]
    ia = [cartbot.model.actuator_velocity_names().index(j + "dot") for j in arm]
    _, X, U = _Everywhere(plan)
    assert np.all(X[:, iq] >= lower) and np.all(X[:, iq] <= upper)
    # The elbow's limit binds: the motion comes within 1e-4 of the bound the program keeps
    # (joint_limit_margin inside the limit; the row that binds may be an inner Bézier control
    # point, which the cubic approaches without touching: measured 1.6e-5 rad short).
    assert lower[1] == -ELBOW_LIMIT
    assert np.min(X[:, iq[1]]) <= lower[1] + plan.options.joint_limit_margin + 1e-4
    assert np.all(np.abs(X[:, n + np.array(ia)]) <= velocity)
    assert np.all(np.abs(U[:, ia]) <= effort * (1 + KNOT_TOL))
    # Minimum time drives the arm at its speed limit (less the margin): the rows are active.
    assert np.max(np.abs(plan.eta[:, ia])) >= velocity.max() * (1 - 2e-3)


def test_cartbot_plan_friction(cartbot, cartbot_plan):
    """|τ_v| + |λ_lat| <= μ N: λ from the reduced dynamics' constraint force, N the static
    loads (mm_drake.robots.loads) on both driven wheels; written out here, not the planner's
    rows."""
    plan = cartbot_plan
    n = cartbot.model.num_positions()
    dynamics = cartbot.MakeDynamics()
    ws = dynamics.CreateWorkspace()
    loads = WheelLoads(cartbot)

    def Use(x, tau):
        lam = np.asarray(dynamics.CalcConstraintForce(x[:n], x[n:], tau), dtype=float)
        dynamics.multibody_dynamics.CalcFramePose(x[:n], workspace=ws)
        N = float(np.sum(loads(ws, x[:n])))
        return (abs(tau[0]) + abs(lam[0])) / (MU * N)

    at_knots = [Use(np.concatenate([q, e]), t) for q, e, t in
                zip(plan.q, plan.eta, plan.tau)]
    # The rows are in units of the weight (~110 N): 1e-6 of it relative to μ N ~ 33 N.
    assert max(at_knots) <= 1 + 1e-5
    # Minimum time uses the floor's friction: the budget binds.
    assert max(at_knots) >= 1 - 1e-3
    _, X, U = plan.Sample(9)
    between = [Use(x, t) for x, t in zip(X, U)]
    # Between knots λ follows the interpolated state; the budget is kept at the knots and the
    # collocation points: measured 0.35 % over μ N at 8 knots (1.1 % with the knots alone);
    # 1 % allowed. The plan reports that excess [N].
    assert max(between) <= 1.01
    assert max(between) > 1.0 + 1e-4  # the excess exists, and the plan says it
    assert plan.violations["between"]["friction"] > 0.0


def test_cartbot_plan_distances(cartbot, cartbot_plan):
    """The post's distance by fresh queries (their own plant and SceneGraph): with the
    planner's spheres covering each shape, and with the convex hulls of the URDF's boxes (the
    true shapes, which the spheres contain)."""
    plan = cartbot_plan
    n = cartbot.model.num_positions()
    spheres = DistanceQuery(cartbot, POST, influence_distance=10.0,
                            collision=RobotCollisionGeometry(cartbot, "spheres"))
    hulls = DistanceQuery(cartbot, POST, influence_distance=10.0,
                          collision=RobotCollisionGeometry(cartbot, "convex_hull"))
    d_min = plan.options.minimum_distance
    zero = np.zeros(n)

    def Closest(query, q):
        return float(np.min(query.Calc(q, zero).distance))

    knots = [Closest(spheres, q) for q in plan.q]
    assert min(knots) >= d_min - KNOT_TOL
    assert min(knots) <= d_min + 1e-3  # the post is in the way: the distance is active
    _, X, _ = plan.Sample(plan.options.check_samples)  # where the plan looked too
    between = [Closest(spheres, x[:n]) for x in X]
    # Kept at the knots and at each interval's quarter points and collocation point: between
    # them the cubic bends; measured 0.11 mm inside d_min at 8 knots (0.53 mm with the knots
    # and collocation points alone); 0.5 mm allowed.
    assert min(between) >= d_min - 5e-4
    assert plan.violations["between"]["distances"] == pytest.approx(
        max(0.0, d_min - min(between)), abs=1e-9)
    # The true (hull) shapes are inside the spheres: never closer.
    assert all(Closest(hulls, x[:n]) >= d - 1e-9 for x, d in zip(X, between))


# ---- 1. the dynamics hold ------------------------------------------------------------------
def test_qdot_is_S_eta_at_the_knots(pioneer, pioneer_plan):
    plan = pioneer_plan
    model = pioneer.model
    for q, eta, qdot in zip(plan.q, plan.eta, plan.qdot):
        S = np.asarray(model.CalcS(q), dtype=float)
        np.testing.assert_allclose(qdot, S @ eta, rtol=0, atol=1e-12)
    # The state trajectory's derivative at the knots is the plan's (q̇, η̇): the cubic Hermite.
    spline = plan.StateTrajectory()
    for k, t in enumerate(plan.times):
        np.testing.assert_allclose(spline.EvalDerivative(t, 1)[:, 0],
                                   np.concatenate([plan.qdot[k], plan.etadot[k]]),
                                   rtol=0, atol=1e-9)


def test_defects_are_drakes_direct_collocation(pioneer, pioneer_plan, pioneer_goal):
    """The transcription's defects at perturbed knots (nonzero) equal those of Drake's own
    DirectCollocation on the plant system (which it converts to AutoDiffXd itself)."""
    plan = pioneer_plan
    model = pioneer.model
    n, m, N = model.num_positions(), model.num_actuators(), plan.num_knots
    rng = np.random.default_rng(15)
    X = np.hstack([plan.q, plan.eta]) + 0.05 * rng.standard_normal((N, n + m))
    U = plan.tau + 0.5 * rng.standard_normal(plan.tau.shape)
    h = plan.times[1]
    ours = Transcription(pioneer, X[0], pioneer_goal, plan.options, None,
                         pioneer.ActuatorLimits(), np.ones(m)).Defects(h, X, U)
    plant = MobileManipulatorPlant(pioneer)
    dc = DirectCollocation(plant, plant.CreateDefaultContext(), N, float(h / 2),
                           float(2 * h), plant.get_input_port(0).get_index())
    prog = dc.prog()
    z = np.zeros(prog.num_vars())
    for k in range(N):
        z[prog.FindDecisionVariableIndices(dc.state(k))] = X[k]
        z[prog.FindDecisionVariableIndices(dc.input(k))] = U[k]
        if k < N - 1:
            z[prog.FindDecisionVariableIndices(dc.time_step(k))] = h
    first = {dc.time_step(k)[0].get_id(): k for k in range(N - 1)}
    theirs = np.zeros_like(ours)
    found = 0
    for binding in prog.GetAllConstraints():
        if type(binding.evaluator()).__name__ != "DirectCollocationConstraint":
            continue
        k = first[binding.variables()[0].get_id()]
        theirs[k] = prog.EvalBinding(binding, z)
        found += 1
    assert found == N - 1
    assert np.max(np.abs(theirs)) > 1.0  # a real comparison, not of zeros
    # The same equations evaluated in two codes: round-off of the η̇ solve (~1e-12 relative).
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9 * np.max(np.abs(theirs)))


def _OpenLoop(robot, plan, accuracy):
    """The plant driven by the plan's τ(t) from its start: the states at the knots."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot))
    source = builder.AddSystem(TrajectorySource(plan.TorqueTrajectory()))
    builder.Connect(source.get_output_port(0), plant.get_input_port(0))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    plant_context.SetContinuousState(np.concatenate([plan.q[0], plan.eta[0]]))
    states = []
    for t in plan.times:
        simulator.AdvanceTo(float(t))
        states.append(plant_context.get_continuous_state_vector().CopyToVector())
    return np.array(states)


def test_open_loop_torque_reproduces_the_states(pioneer, pioneer_plan, pioneer_goal):
    """τ(t) (first-order hold) through the plant (a Drake Simulator, RK3 at accuracy 1e-10)
    from the plan's start reproduces its knots; Hermite-Simpson's error is O(h⁴), so the same
    plan on twice the knots (planned from this one) reproduces its own knots closer."""
    plan = pioneer_plan
    n = pioneer.model.num_positions()
    X = np.hstack([plan.q, plan.eta])
    states = _OpenLoop(pioneer, plan, 1e-10)
    error = np.abs(states - X)
    # Measured at 12 knots (h = 42 ms, bang-bang efforts, no feedback): the base 7e-5 m, the
    # arm 4.5e-3 rad, η 0.12 rad/s (θ5's, whose torque switches inside an interval, which the
    # first-order hold smooths); twice the bounds allowed. The same goal on 23 knots measured
    # 1.4e-3 rad and 0.034 rad/s (not run here: 17 s).
    base = [pioneer.model.position_names().index(c) for c in ("x", "y")]
    assert float(np.max(error[:, base])) <= 2e-4
    assert float(np.max(error[:, :n])) <= 1e-2
    assert float(np.max(error[:, n:])) <= 0.25


# ---- 2. minimum time under limits ------------------------------------------------------------
def test_minimum_time_beats_the_scaled_point_to_point(pioneer, pioneer_plan, pioneer_goal,
                                                      pioneer_limits):
    """The hand-made profile (PointToPoint, PosePointToPoint's minimum-jerk s(t), on the
    Pioneer's planar task) from the start posture to the same target, tracked by the analytic
    law without a null-space term from an exact start: then η(t) = η̂(t/D)/D for a duration D
    (q̈ = S η̇ + Ṡη and B η̇ + Ḃη = r̈_d are homogeneous in 1/D; the Pioneer's planar arm
    feels no gravity, checked), so its efforts scale as 1/D² and its speeds as 1/D: one run
    at D1 = 1 s gives the shortest duration inside the same limits, D* = D1 max(√ρ_τ, ρ_η)
    (ρ: the run's peak |τ_j|/effort_j and |η_j|/velocity_j), verified by a run at D*."""
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
    from mm_drake.trajectories import PointToPoint

    model = pioneer.model
    effort, velocity = np.array(pioneer_limits.effort), np.array(pioneer_limits.velocity)
    dynamics = pioneer.MakeDynamics()
    m = model.num_actuators()
    gravity = np.asarray(dynamics.CalcInverseDynamicsTorque(Q0, np.zeros(m), np.zeros(m)))
    assert np.max(np.abs(gravity)) < 1e-12
    r0 = np.asarray(model.CalcPosture(Q0), dtype=float)
    target = np.array(pioneer_goal.target)

    def Peaks(D):
        loop = BuildClosedLoop(pioneer, PointToPoint(r0, target, D, hold=True), 25.0, 10.0,
                               null_space="none", log_period=D / 400)
        run = Simulate(loop, D, q0=Q0, accuracy=1e-9, limits="ignore")
        return (np.max(np.abs(run.tau) / effort), np.max(np.abs(run.eta) / velocity),
                float(np.max(np.abs(run.posture_error))))

    rho_tau, rho_eta, _ = Peaks(1.0)
    D_star = max(math.sqrt(rho_tau), rho_eta)
    rho_tau_star, rho_eta_star, tracking = Peaks(D_star)
    assert tracking < 1e-5  # the law tracks the profile: its efforts are the profile's
    # At D*, the binding limit is reached (to the logging's sampling, 1/400 of the run).
    assert max(rho_tau_star, rho_eta_star) == pytest.approx(1.0, abs=1e-2)
    assert rho_tau_star <= 1 + 1e-2 and rho_eta_star <= 1 + 1e-2
    T = pioneer_plan.duration
    print(f"minimum time: plan {T:.4f} s against the scaled PointToPoint {D_star:.4f} s")
    assert T < D_star
    # The optimum sits on a constraint: some effort or speed within 1e-3 of its limit.
    tau_ratio = np.max(np.abs(pioneer_plan.tau) / effort)
    eta_ratio = np.max(np.abs(pioneer_plan.eta) / velocity)
    assert max(tau_ratio, eta_ratio / (1 - pioneer_plan.options.speed_margin)) >= 1 - 1e-3


# ---- 3. files and the systems that take a plan -----------------------------------------------
@pytest.mark.parametrize("suffix", [".toml", ".yaml"])
def test_plan_files_round_trip(pioneer, pioneer_plan, tmp_path, suffix):
    plan = pioneer_plan
    path = plan.Save(tmp_path / f"plan{suffix}")
    loaded = LoadPlan(path)
    for name in ("times", "q", "eta", "qdot", "etadot", "tau"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(plan, name))
    assert loaded.goal == plan.goal and loaded.options == plan.options
    assert loaded.attempts == plan.attempts and loaded.violations == plan.violations
    assert loaded.tau_source == plan.tau_source and loaded.robot.name == pioneer.name
    # Saved again, the same text.
    again = loaded.Save(tmp_path / f"again{suffix}")
    assert again.read_text() == path.read_text()


def test_a_plan_without_its_robots_name_is_not_saved(cartbot_plan, tmp_path):
    with pytest.raises(ValueError, match="does not know its robot's name"):
        cartbot_plan.Save(tmp_path / "plan.toml")
    assert not (tmp_path / "plan.toml").exists()


def test_bad_plan_files(pioneer_plan, tmp_path):
    import yaml

    path = pioneer_plan.Save(tmp_path / "plan.yaml")
    data = yaml.safe_load(path.read_text())

    def Refused(changes, match, drop=()):
        bad = {**data, **changes}
        for key in drop:
            bad.pop(key)
        file = tmp_path / "bad.yaml"
        file.write_text(yaml.safe_dump(bad))
        with pytest.raises(ValueError, match=match):
            LoadPlan(file)

    Refused({"kind": "scenario"}, "kind")
    Refused({}, "'tau' is missing", drop=("tau",))
    Refused({"q": data["q"][:-1]}, "'q' must be finite numbers of shape")
    Refused({"times": data["times"][::-1]}, "increasing")
    Refused({"tau": [["x"] * 4] * len(data["times"])}, "tau")
    Refused({"tau": [[float("nan")] * 4] * len(data["times"])}, "'tau' must be finite")
    Refused({"position_names": ["a", "b", "c", "d", "e"]}, "position_names")
    Refused({"goal": {"kind": "elsewhere"}}, "goal: kind must be one of")
    Refused({"options": {**data["options"], "knots": 2}}, "knots must be an integer >= 3")
    Refused({"robot": "pioneer_xl"}, r"bad.yaml.*robot: unknown robot 'pioneer_xl'")
    Refused({"robot_options": {"wheels": 3}}, r"bad.yaml.*robot: ")
    (tmp_path / "broken.toml").write_text("kind = [")
    with pytest.raises(ValueError, match="broken.toml"):
        LoadPlan(tmp_path / "broken.toml")


@pytest.mark.parametrize("controller", ["analytic", "qp"])
def test_closed_loop_tracks_the_plan(pioneer, pioneer_plan, controller):
    """The plan's posture as the desired trajectory of either controller, from the plan's
    start: the closed loop follows the plan's own end-effector path (its rates are the
    kinematics' at the plan's state) and ends on the goal."""
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate

    plan = pioneer_plan
    trajectory = plan.PostureTrajectory()
    loop = BuildClosedLoop(pioneer, trajectory, 100.0, 20.0, controller=controller,
                           null_space="damping", log_period=plan.duration / 50)
    T = plan.duration + 1.0
    run = Simulate(loop, T, q0=plan.q[0], eta0=plan.eta[0], limits="ignore")
    model = pioneer.model
    desired = np.array([trajectory.value(t)[:, 0] for t in run.times])
    actual = np.array([np.asarray(model.CalcPosture(q), dtype=float) for q in run.q])
    error = np.abs(actual - desired)[:, :2]
    goal = np.array(plan.goal.target)
    if controller == "analytic":
        # The law alone (no limits): the plan's r_d(t), rates between knots the cubic's;
        # measured 8e-5 m along the way.
        assert np.max(error) < 1e-3
    else:
        # The QP keeps the robot's effort limits, which the minimum-time plan uses to the
        # full: no room is left for feedback, and it lags (measured 8.6 cm), then settles.
        assert np.max(error) < 0.15
    assert np.max(np.abs(actual[-1][:2] - goal[:2])) < 2e-3


# ---- 4. failures say what was tried ----------------------------------------------------------
def test_an_unreachable_goal_raises_planning_error(cartbot):
    """A target 2 m up (the arm reaches ~0.6 m): no configuration meets it, and with one
    given the program cannot close the goal's rows: every solver's attempt is listed."""
    r0 = np.asarray(cartbot.model.CalcPosture(CART_Q0), dtype=float)
    goal = EndEffectorGoal(target=tuple(r0 + [0.0, 0.0, 2.0]), position_tolerance=1e-3)
    options = PlanOptions(knots=5, dynamics="kinematic", duration=1.0, objective="effort",
                          max_iterations=20)
    with pytest.raises(PlanningError, match="no configuration meets the goal"):
        PlanTrajectory(cartbot, CART_Q0, goal, options=options)
    with pytest.raises(PlanningError) as raised:
        PlanTrajectory(cartbot, CART_Q0, goal, options=options, goal_configuration=CART_Q0)
    words = str(raised.value)
    for part in ("IPOPT", "SNOPT", "20 iterations", "largest violation", "(goal)",
                 "kinematic dynamics, 5 knots"):
        assert part in words, words


# ---- 6. bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("changes, match", [
    ({"knots": 2}, "knots must be an integer >= 3"),
    ({"knots": 3.5}, "knots must be an integer >= 3"),
    ({"dynamics": "exact"}, "dynamics must be one of"),
    ({"objective": "speed"}, "objective must be one of"),
    ({"duration": 0.05}, r"duration \(0.05 s\) must be within \[min_duration, max_duration\]"),
    ({"duration": 100.0}, r"must be within \[min_duration, max_duration\] = \[0.1, 60.0\]"),
    ({"duration": float("nan")}, "duration"),
    ({"min_duration": 2.0, "max_duration": 1.0}, "min_duration .* must be below"),
    ({"objective": "effort"}, "objective 'effort' needs a fixed duration"),
    ({"dynamics": "kinematic"}, "kinematic variant's minimum time .* needs acceleration_limits"),
    ({"acceleration_limits": [1.0, float("nan")]}, "acceleration_limits"),
    ({"speed_margin": 1.0}, r"speed_margin must be in \[0, 1\)"),
    ({"solver": "gurobi"}, "solver must be one of"),
    ({"friction": 0.5}, "friction must be None or a FrictionBudget"),
    ({"limits": (1.0, 2.0)}, "limits must be None or an ActuatorLimits"),
    ({"max_iterations": 0}, "max_iterations must be an integer >= 1"),
    ({"efforts": "yes"}, "efforts must be True or False"),
    ({"knot": 8}, "knot"),
])
def test_bad_options(changes, match):
    with pytest.raises(ValueError, match=match):
        PlanOptions(**changes)


def test_kinematic_variants_that_are_defined():
    # Minimum time with an acceleration bound, or a fixed duration: accepted.
    PlanOptions(dynamics="kinematic", acceleration_limits=2.0)
    PlanOptions(dynamics="kinematic", duration=1.0)
    PlanOptions(dynamics="kinematic", objective="sum")


@pytest.mark.parametrize("target, match", [
    ((1.0, float("nan"), 0.0), "target"),
    ((1.0, 2.0), r"target has 2 numbers; the robot's task 'planar_pose' has p = 3"),
    ((1.0, 2.0, 0.0, 0.0, 0.0, 0.0), "target has 6 numbers"),
    ("here", "target"),
])
def test_bad_goals(pioneer, target, match):
    with pytest.raises(ValueError, match=match):
        PlanTrajectory(pioneer, Q0, EndEffectorGoal(target=target))


def test_bad_goal_fields():
    with pytest.raises(ValueError, match="position_tolerance"):
        EndEffectorGoal(target=(0.0, 0.0, 0.0), position_tolerance=-1.0)
    with pytest.raises(ValueError, match="rest must be True or False"):
        EndEffectorGoal(target=(0.0, 0.0, 0.0), rest="no")
    from mm_drake.planning import BaseGoal

    with pytest.raises(ValueError, match=r"\(x, y\)"):
        BaseGoal(x=float("nan"), y=0.0)


def test_bad_planner_arguments(pioneer, pioneer_goal):
    with pytest.raises(ValueError, match=r"q0 must have shape \(5,\)"):
        PlanTrajectory(pioneer, Q0[:4], pioneer_goal)
    with pytest.raises(ValueError, match="q0"):
        PlanTrajectory(pioneer, [np.nan, 0, 0, 0, 0], pioneer_goal)
    with pytest.raises(ValueError, match="eta0"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, eta0=[0.0, 0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="goal must be an EndEffectorGoal or a BaseGoal"):
        PlanTrajectory(pioneer, Q0, (1.0, 2.0, 0.0))
    with pytest.raises(ValueError, match="options must be a PlanOptions"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, options={"knots": 8})
    with pytest.raises(ValueError, match="robot must be an mm_drake Robot"):
        PlanTrajectory("pioneer", Q0, pioneer_goal)
    with pytest.raises(ValueError, match="scene must be an mm_drake.scene.Scene"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, scene="box")
    with pytest.raises(ValueError, match="initial_guess must be one of"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, initial_guess="straight")
    with pytest.raises(ValueError, match="friction budget needs the reduced dynamics"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, options=PlanOptions(
            dynamics="kinematic", duration=1.0, friction=FrictionBudget(mu=0.5)))
    with pytest.raises(ValueError, match="PlanOptions.limits are for the actuators"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, options=PlanOptions(
            limits=ActuatorLimits(("a",), (1.0,), (1.0,))))
    with pytest.raises(ValueError, match="has no collision geometry"):
        PlanTrajectory(pioneer, Q0, pioneer_goal, scene=POST)
    # A pose goal (pose_so3's RigidTransform) for the Pioneer's planar task.
    from pydrake.math import RigidTransform

    with pytest.raises(ValueError, match="target has 6 numbers; the robot's task 'planar_pose'"):
        PlanTrajectory(pioneer, Q0, EndEffectorGoal(target=RigidTransform([1.0, 0.0, 0.5])))
    from mm_drake.planning.problem import GoalFromDict

    with pytest.raises(ValueError, match="kind must be one of"):
        GoalFromDict({"kind": "joint_space", "target": [0.0]})


# ---- 5. one friction pyramid -----------------------------------------------------------------
def test_the_pyramid_is_the_budgets_and_generic():
    """FrictionBudget.Pyramid (used by the QP and the planner) against the class docstring's
    inequalities written out, at both levels, and on AutoDiffXd loads the same values with the
    loads' derivatives carried (the planner's ∂/∂q)."""
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    budget = FrictionBudget(mu=0.4, safety=0.9)
    mu = 0.4 * 0.9
    rng = np.random.default_rng(5)
    for _ in range(20):
        loads = rng.uniform(10.0, 200.0, 2)
        lam = rng.uniform(-50.0, 50.0, 3)
        tau = rng.uniform(-50.0, 50.0, 4)
        # Base level: |τ_v| + |λ_lat| <= μ ΣN, the largest face is the sum of magnitudes.
        G_l, G_t, b = budget.Pyramid("base", loads, 4)
        rows = G_l @ lam[:1] + G_t @ tau - b
        assert np.max(rows) == pytest.approx(abs(tau[0]) + abs(lam[0]) - mu * loads.sum(),
                                             abs=1e-12)
        # Wheel level: |traction_i| + |λ_lat| N_i / ΣN <= μ N_i per wheel.
        G_l, G_t, b = budget.Pyramid("wheels", loads, 4)
        rows = (G_l @ lam + G_t @ tau - b).reshape(2, 4)
        for wheel in range(2):
            share = loads[wheel] / loads.sum()
            assert np.max(rows[wheel]) == pytest.approx(
                abs(lam[1 + wheel]) + abs(lam[0]) * share - mu * loads[wheel], abs=1e-12)
        assert not np.any(G_t)
        # AutoDiffXd loads: the same numbers, and d(rows)/d(loads) by central differences.
        ad = InitializeAutoDiff(loads).ravel()
        A_l, _, A_b = budget.Pyramid("wheels", ad, 4)
        ad_rows = A_l @ lam - A_b
        np.testing.assert_allclose(ExtractValue(ad_rows).ravel(), G_l @ lam - b, atol=1e-12)
        step = 1e-6
        for i in range(2):
            dN = np.zeros(2)
            dN[i] = step
            up = budget.Pyramid("wheels", loads + dN, 4)
            down = budget.Pyramid("wheels", loads - dN, 4)
            fd = ((up[0] @ lam - up[2]) - (down[0] @ lam - down[2])) / (2 * step)
            np.testing.assert_allclose(ExtractGradient(ad_rows)[:, i], fd, atol=1e-7)
    with pytest.raises(ValueError, match="one normal load per driven wheel"):
        budget.Pyramid("wheels", [1.0, 2.0, 3.0], 4)
    with pytest.raises(ValueError, match="mode must be 'base' or 'wheels'"):
        budget.Pyramid("caster", [1.0, 2.0], 4)


def test_constraint_gradients_are_their_values_derivatives(cartbot, cartbot_plan, cartbot_goal):
    """Every row the planner writes itself (the collocation defects, the distances between
    knots, the friction pyramid at the knots and the collocation points, the control points,
    the goal) has the Jacobian of its values: AutoDiffXd through each binding against central
    differences, at the plan's knots moved off the solution."""
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    plan = cartbot_plan
    m = cartbot.model.num_actuators()
    transcription = Transcription(cartbot, np.concatenate([plan.q[0], plan.eta[0]]),
                                  cartbot_goal, plan.options, POST, cartbot.ActuatorLimits(),
                                  np.ones(m))
    prog = transcription.prog
    rng = np.random.default_rng(16)
    z = np.zeros(prog.num_vars())
    z[prog.FindDecisionVariableIndex(transcription.h)] = plan.times[1]
    for k in range(plan.num_knots):
        z[prog.FindDecisionVariableIndices(transcription.X[k])] = np.concatenate(
            [plan.q[k], plan.eta[k]]) + 1e-3 * rng.standard_normal(transcription.nx)
        z[prog.FindDecisionVariableIndices(transcription.U[k])] = plan.tau[k]
    # The cubic's midpoint is the collocation point.
    knot = transcription.nx + transcription.nu  # (x_k, u_k)
    first = np.concatenate([[plan.times[1]], z[prog.FindDecisionVariableIndices(
        np.concatenate([transcription.X[0], transcription.U[0], transcription.X[1],
                        transcription.U[1]]))]])
    np.testing.assert_allclose(transcription.InnerPoint(0.5, first)[0], transcription.Midpoint(
        first[0], *np.split(first[1:], [transcription.nx, knot, knot + transcription.nx]))[0],
        rtol=0, atol=1e-14)
    seen = set()
    for binding in prog.generic_constraints():
        # One binding of each kind (a group's rows at a knot and over an interval differ).
        group = binding.evaluator().get_description().partition("[")[0]
        kind = (group, binding.variables().size)
        if kind in seen or group not in (
                "dynamics", "distances", "friction", "control_points", "goal"):
            continue
        seen.add(kind)
        values = prog.GetBindingVariableValues(binding, z)
        J = ExtractGradient(binding.evaluator().Eval(InitializeAutoDiff(values)))
        step = 1e-6
        fd = np.zeros_like(J)
        for i in range(values.size):
            dz = np.zeros(values.size)
            dz[i] = step
            fd[:, i] = (binding.evaluator().Eval(values + dz)
                        - binding.evaluator().Eval(values - dz)) / (2 * step)
        # Central differences of smooth rows: O(step²) truncation, O(1e-16/step) round-off
        # on rows of order one (the loads' own differences inside the friction rows: 1e-8).
        np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()),
                                   err_msg=binding.evaluator().get_description())
    interval = 1 + 2 * knot  # (h, x_k, u_k, x_{k+1}, u_{k+1})
    assert seen >= {("dynamics", interval), ("distances", interval), ("friction", interval),
                    ("friction", knot), ("control_points", 1 + knot),
                    ("goal", cartbot.model.num_positions())}


# ---- the kinematic variant -------------------------------------------------------------------
def test_kinematic_minimum_time_under_acceleration_limits(pioneer, pioneer_goal,
                                                          pioneer_limits):
    """With |η̇_j| <= a_j the kinematic minimum time is defined: the plan ends well above
    min_duration, on its acceleration bound; its η̇(t) is linear between knots (the cubic's
    η is quadratic there and meets the input at both knots and the midpoint), so the bound
    holds everywhere; its τ are eq. 9's at the knots."""
    from mm_drake.planning import PlanKinematicTrajectory

    a = np.array([1.0, 4.0, 10.0, 10.0])
    plan = PlanKinematicTrajectory(pioneer, Q0, pioneer_goal, options=PlanOptions(
        knots=10, acceleration_limits=tuple(a), limits=pioneer_limits))
    assert plan.duration > 5 * plan.options.min_duration
    n = pioneer.model.num_positions()
    spline, hold = plan.StateTrajectory(), plan.TorqueTrajectory()
    times, _, _ = plan.Sample(7)
    etadot = np.array([spline.EvalDerivative(t, 1)[n:, 0] for t in times])
    linear = np.array([np.interp(t, plan.times, plan.etadot[:, j]) for t in times
                       for j in range(len(a))]).reshape(len(times), -1)
    # Linear to the collocation's tolerance: the rows are h (ẋ_c − f_c), kept to 1e-6.
    h = plan.times[1]
    np.testing.assert_allclose(etadot, linear, rtol=0, atol=KNOT_TOL / h)
    assert np.all(np.abs(etadot) <= a * (1 + KNOT_TOL))
    assert np.max(np.abs(plan.etadot) / a) >= 1 - 1e-3
    assert np.all(np.abs(plan.eta[:, 1:]) <= np.array(pioneer_limits.velocity)[1:])
    # τ: eq. 9 at the knots (a check of the efforts the motion would take, not a kept limit).
    dynamics = pioneer.MakeDynamics()
    assert plan.tau_source == "inverse_dynamics"
    for k in range(plan.num_knots):
        np.testing.assert_allclose(plan.tau[k], dynamics.CalcInverseDynamicsTorque(
            plan.q[k], plan.eta[k], plan.etadot[k]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(hold.value(plan.times[3])[:, 0], plan.tau[3], atol=1e-12)
