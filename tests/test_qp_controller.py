"""The whole-body QP controller (mm_drake.control.qp, mm_drake.systems.sampled): it is eqs. 9-11
when nothing binds, and every constraint it keeps holds at every control step, checked from the
logged signals against the robot's description (not against the controller's own report)."""

import warnings
from dataclasses import replace

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from mm_drake.control.qp import FrictionBudget, QpOptions, TaskSpaceQp
from mm_drake.robots import PioneerCyton5Dof
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.systems.controller import MakeTaskSpaceLaw, TaskSpaceController
from mm_drake.systems.sampled import QpTaskSpaceController
from mm_drake.trajectories import PosePointToPoint

# TIAGo's arm reaching forward and left, the torso 0.03 m above its lower limit (0).
TIAGO_Q0 = np.array((0.0, 0.0, 0.0, 0.03, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0))


def _Quiet(fn, *args, **kwargs):
    """Runs fn with the limit-crossing warnings of the analytic runs silenced (what they
    report is asserted separately)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def _RandomStates(robot, count, seed):
    """(q, η, r_d, ṙ_d, r̈_d) near the middle of the joints' ranges, at low speed, with a small
    task error, so that no limit binds."""
    model = robot.model
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
    rng = np.random.default_rng(seed)
    lower, upper = robot.position_limits()
    finite = np.isfinite(lower) & np.isfinite(upper)
    for _ in range(count):
        q = rng.uniform(-0.5, 0.5, n)
        q[finite] = 0.5 * (lower[finite] + upper[finite]) + 0.2 * rng.uniform(-1, 1) * (
            upper[finite] - lower[finite]) / 2
        eta = rng.uniform(-0.01, 0.01, m)
        r = model.CalcPosture(q)
        yield (q, eta, r + rng.uniform(-0.005, 0.005, p), rng.uniform(-0.01, 0.01, p),
               rng.uniform(-0.01, 0.01, p))


@pytest.mark.parametrize("which", ["pioneer", "tiago"])
def test_qp_is_the_analytic_law_when_nothing_binds(which, robot, tiago):
    """Must show 1: with no constraint active the QP's τ is the analytic law's at the same
    state and time, to 1e-6 relative (measured: ~1e-13)."""
    robot = robot if which == "pioneer" else tiago
    Kp, Kd = 4.0, 4.0
    qp_system = QpTaskSpaceController(robot, Kp, Kd, null_space="damping")
    analytic = TaskSpaceController(robot, Kp, Kd, null_space="damping")
    qp = qp_system.qp
    ws, qp_ws = robot.MakeDynamics().CreateWorkspace(), qp.CreateWorkspace()
    worst = 0.0
    for q, eta, r_d, rdot_d, rddot_d in _RandomStates(robot, 10, 7):
        step = qp.Solve(qp_ws, ws, q.tolist(), eta.tolist(), r_d.tolist(), rdot_d.tolist(),
                        rddot_d.tolist())
        assert step.status == "solved" and not step.active.any(), \
            [n for n, a in zip(qp.constraint_names, step.active) if a]
        law = np.array(analytic.CalcControl(q, eta, r_d, rdot_d, rddot_d)["tau"])
        worst = max(worst, float(np.max(np.abs(step.tau - law)) / np.max(np.abs(law))))
    assert worst <= 1e-6, worst


def test_qp_closed_loop_equals_the_sampled_law(robot):
    """The paper's Figure 2 scenario (no limit binds): the QP's run is the analytic law's at the
    same period, step for step; the sampled law differs from the continuous one as a hold of
    h = 1 ms does (a delay of about h/2: the gap is of order ω_n h = 2e-3 of the error; measured
    2.8e-3)."""
    C = PAPER_EXAMPLE
    trajectory = replace(C, duration=4.0).MakeTrajectory()
    runs = {}
    for key, kwargs in (("continuous", {}), ("sampled", {"control_period": 1e-3}),
                        ("qp", {"controller": "qp"})):
        loop = BuildClosedLoop(robot, trajectory, *C.Gains(), null_space=C.null_space,
                               desired_input="stacked", **kwargs)
        runs[key] = Simulate(loop, 4.0, q0=C.q0)
    records = runs["qp"].controller_records
    assert len(records["t"]) == 4000 and np.all(records["status"] == 0)
    assert np.allclose(np.diff(records["t"]), 1e-3, rtol=0, atol=1e-12)
    rel = np.max(np.abs(records["tau"] - records["tau_law"]), axis=1) / np.max(
        np.abs(records["tau_law"]), axis=1)
    assert np.max(rel) <= 1e-6, np.max(rel)
    assert np.max(np.abs(runs["qp"].q - runs["sampled"].q)) <= 1e-9
    gap = np.max(np.abs(runs["sampled"].posture_error - runs["continuous"].posture_error))
    omega_n = PAPER_EXAMPLE.natural_frequency
    assert gap <= 2.0 * omega_n * 1e-3 * np.max(np.abs(runs["continuous"].posture_error)), gap


def _PioneerRun(robot, controller, limits, duration=3.0, **kwargs):
    C = PAPER_EXAMPLE
    trajectory = replace(C, duration=duration).MakeTrajectory()
    loop = BuildClosedLoop(robot, trajectory, 16.0, 8.0, null_space=C.null_space,
                           desired_input="stacked", controller=controller,
                           control_period=None if controller == "qp" else 1e-3,
                           actuator_limits=limits, **kwargs)
    return loop, _Quiet(Simulate, loop, duration, q0=C.q0)


def test_efforts_hold_at_every_control_step(robot):
    """Must show 2 (efforts): with the efforts scaled to 10 % of the description's, τ stays
    within them at every step (checked against the description's numbers), the effort rows are
    reported active, and the analytic law (unlimited) asks for more."""
    limits = robot.ActuatorLimits().WithScale(effort=0.1)
    loop, run = _PioneerRun(robot, "qp", limits)
    tau = run.controller_records["tau"]
    effort = np.array(limits.effort)
    assert np.all(np.abs(tau) <= effort * (1 + 1e-9)), np.max(np.abs(tau) / effort, axis=0)
    names = loop.controller.constraint_names
    active = run.controller_records["active"].any(axis=0)
    assert "effort:theta4dot" in {n for n, a in zip(names, active) if a}
    law = run.controller_records["tau_law"]
    assert np.max(np.abs(law[:, 2]) / effort[2]) > 1.5  # what the limits took away
    # The logged τ (CalcSignals) at the state samples is the records' held τ.
    assert np.all(np.abs(run.tau) <= effort * (1 + 1e-9))


def test_constraint_margins_and_their_figure(robot):
    """analysis.qp_plots: the margins of a QP run are >= 0 where the QP keeps the limits and
    reach 0 where they bind (efforts at 10 %); the figure draws its three panels."""
    from mm_drake.analysis.qp_plots import ConstraintMargins, DrawQpRun

    limits = robot.ActuatorLimits().WithScale(effort=0.1)
    _, run = _PioneerRun(robot, "qp", limits, duration=1.0)
    margins = ConstraintMargins(run, robot, limits=limits)
    assert set(margins) >= {"t", "efforts", "speeds"}
    assert margins["efforts"].min() >= -1e-9 and margins["efforts"].min() < 1e-6
    assert margins["speeds"].min() > 0.0
    fig = DrawQpRun(run, robot, limits=limits)
    assert len(fig.axes) == 3
    with pytest.raises(ValueError, match="not a QP run"):
        trajectory = replace(PAPER_EXAMPLE, duration=0.1).MakeTrajectory()
        ConstraintMargins(Simulate(BuildClosedLoop(robot, trajectory, 4.0, 4.0), 0.1,
                                   q0=PAPER_EXAMPLE.q0), robot)


def test_speeds_hold_at_every_control_step(robot):
    """Must show 2 (speeds): the actuators' speeds from the logged state stay within the
    description's (scaled) speed limits at every control step."""
    base = robot.ActuatorLimits()
    limits = type(base)(base.names, base.effort, (0.25, 0.3, 0.6, 0.6))
    loop, run = _PioneerRun(robot, "qp", limits)
    eta = run.controller_records["x"][:, robot.model.num_positions():]
    over = np.max(np.abs(eta) / np.array(limits.velocity))
    assert over <= 1.0 + 1e-6, over
    assert np.max(np.abs(run.eta) / np.array(limits.velocity)) <= 1.0 + 1e-6
    # Without the speed rows the same run exceeds them.
    _, free = _PioneerRun(robot, "qp", limits, qp=QpOptions(speeds=False))
    assert np.max(np.abs(free.eta) / np.array(limits.velocity)) > 1.2


@pytest.fixture(scope="module")
def tiago_lowering(tiago):
    """TIAGo asked to lower its tool by 0.25 m from a start 0.03 m above the torso's lower
    limit: the minimum-norm law drives the torso down through its limit."""
    model = tiago.model
    X0 = model.CalcEndEffectorPose(TIAGO_Q0)
    X1 = RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.0, -0.25])
    return PosePointToPoint(X0, X1, 2.0, hold=True)


def test_joint_limits_hold_and_the_analytic_law_crosses_them(tiago, tiago_lowering):
    """Must show 2-3 (joint limits): the torso stays inside [0, 0.35] m at every control step
    with the QP, while the sampled analytic law takes it 0.19 m below its lower limit."""
    lower, upper = tiago.position_limits()
    runs = {}
    for controller in ("analytic", "qp"):
        loop = BuildClosedLoop(tiago, tiago_lowering, 4.0, 4.0, null_space="damping",
                               desired_input="stacked", controller=controller,
                               control_period=1e-3)
        runs[controller] = _Quiet(Simulate, loop, 4.0, q0=TIAGO_Q0)
    assert runs["analytic"].q[:, 3].min() < -0.1
    q = runs["qp"].controller_records["x"][:, :tiago.model.num_positions()]
    joints = np.isfinite(lower) & np.isfinite(upper)
    assert np.all(q[:, joints] >= lower[joints] - 1e-9), np.min(q[:, joints] - lower[joints])
    assert np.all(q[:, joints] <= upper[joints] + 1e-9)
    assert np.all(runs["qp"].q[:, joints] >= lower[joints] - 1e-9)
    names = loop.controller.constraint_names
    active = runs["qp"].controller_records["active"].any(axis=0)
    assert "joint:torso_lift_joint" in {n for n, a in zip(names, active) if a}
    # The task is still met where it can be: the arm does the lowering.
    assert np.max(np.abs(runs["qp"].posture_error[-1])) < 5e-3


def test_a_start_outside_the_limits_is_brought_back(tiago):
    """A joint that starts past its limit (the torso 0.02 m below 0) is brought back at the
    barrier's rate and never goes further out."""
    q0 = TIAGO_Q0.copy()
    q0[3] = -0.02
    X0 = tiago.model.CalcEndEffectorPose(q0)
    hold = PosePointToPoint(X0, X0, 1.0, hold=True)
    loop = BuildClosedLoop(tiago, hold, 4.0, 4.0, controller="qp", null_space="damping",
                           desired_input="stacked")
    run = _Quiet(Simulate, loop, 1.5, q0=q0, limits="ignore")
    below = -run.controller_records["x"][:, 3]
    assert below[0] == pytest.approx(0.02)
    assert np.all(np.diff(np.maximum(below, 0.0)) <= 1e-12)  # never further out
    assert below[-1] <= 0.0


def test_infeasible_limits_relax_in_order_and_efforts_never(tiago, tiago_lowering):
    """A torso too weak to hold itself (80 N against ~150 N of gravity) must fall: the QP keeps
    its effort limit exactly, relaxes the joint-limit barrier (reported, with its slack) rather
    than the effort, and never returns NaN."""
    base = tiago.ActuatorLimits()
    effort = list(base.effort)
    effort[2] = 80.0
    limits = type(base)(base.names, effort, base.velocity)
    model = tiago.model
    X0 = model.CalcEndEffectorPose(TIAGO_Q0)
    hold = PosePointToPoint(X0, X0, 1.0, hold=True)
    loop = BuildClosedLoop(tiago, hold, 4.0, 4.0, controller="qp", null_space="damping",
                           desired_input="stacked", actuator_limits=limits)
    run = _Quiet(Simulate, loop, 1.0, q0=TIAGO_Q0, limits="ignore")
    records = run.controller_records
    assert np.all(np.isfinite(records["tau"]))
    assert np.all(np.abs(records["tau"][:, 2]) <= 80.0 * (1 + 1e-9))
    names = loop.controller.constraint_names
    status = records["status"][:, 0]
    assert np.any(status == 1)  # relaxed
    torso = names.index("joint:torso_lift_joint")
    assert records["slack"][:, torso].max() > 0.0
    assert records["x"][:, 3].min() < 0.0  # it fell through: reported, not hidden


def test_qp_options_and_controller_choice_are_checked(robot):
    with pytest.raises(ValueError, match="period must be > 0"):
        QpOptions(period=0.0)
    with pytest.raises(ValueError, match="relax_order must order"):
        QpOptions(relax_order=("speeds",))
    with pytest.raises(ValueError, match="solver must be one of"):
        QpOptions(solver="gurobi")
    with pytest.raises(ValueError, match="influence_distance"):
        QpOptions(minimum_distance=0.5, influence_distance=0.2)
    with pytest.raises(ValueError, match="unknown QP option"):
        QpOptions.FromDict({"perod": 1e-3})
    with pytest.raises(ValueError, match="safety must be in"):
        FrictionBudget(mu=0.5, safety=1.5)
    assert QpOptions.FromDict(QpOptions(period=2e-3).AsDict()) == QpOptions(period=2e-3)
    trajectory = replace(PAPER_EXAMPLE, duration=1.0).MakeTrajectory()
    with pytest.raises(ValueError, match="controller must be one of"):
        BuildClosedLoop(robot, trajectory, 4.0, 4.0, controller="mpc")
    with pytest.raises(ValueError, match="for controller='qp'"):
        BuildClosedLoop(robot, trajectory, 4.0, 4.0, qp=QpOptions())
    with pytest.raises(ValueError, match="differs from the QP options' period"):
        BuildClosedLoop(robot, trajectory, 4.0, 4.0, controller="qp", control_period=2e-3,
                        qp=QpOptions())
    with pytest.raises(ValueError, match=r"LawOptions: unknown argument 'null_spcae' \(did you "
                                         r"mean 'null_space'\?\)"):
        QpTaskSpaceController(robot, 4.0, 4.0, null_spcae="damping")
    for controller in ("analytic", "qp"):  # a misspelt keyword, before anything is built
        with pytest.raises(ValueError, match=r"'null_spcae' \(did you mean 'null_space'\?\)"):
            BuildClosedLoop(robot, trajectory, 4.0, 4.0, controller=controller,
                            null_spcae="damping")
    with pytest.raises(ValueError, match=r"'log_perod' \(did you mean 'log_period'\?\)"):
        BuildClosedLoop(robot, trajectory, 4.0, 4.0, log_perod=0.1)
    from mm_drake.contact.closed_loop import BuildContactClosedLoop
    from mm_drake.scenarios.scenario import Scenario

    with pytest.raises(ValueError, match="did you mean 'null_space'"):
        BuildContactClosedLoop(PioneerCyton5Dof(wheel_level=True), trajectory, 4.0, 4.0,
                               null_spcae="damping")
    with pytest.raises(ValueError, match="did you mean 'duration'"):
        Scenario(duraton=2.0)


def test_each_context_has_its_own_qp_workspace(robot):
    """Two Simulators on one diagram (two Contexts) give the same bits, interleaved or not:
    the QP's arrays and warm start live in each Context."""
    C = PAPER_EXAMPLE
    trajectory = replace(C, duration=1.0).MakeTrajectory()
    loop = BuildClosedLoop(robot, trajectory, 16.0, 8.0, controller="qp",
                           null_space=C.null_space, desired_input="stacked",
                           actuator_limits=robot.ActuatorLimits().WithScale(effort=0.3),
                           log_period=None)
    sims = [Simulator(loop.diagram) for _ in range(2)]
    for sim in sims:
        ctx = loop.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        ctx.get_mutable_continuous_state_vector().SetFromVector(
            np.concatenate([C.q0, np.zeros(4)]))
        sim.Initialize()
    for t in np.arange(0.05, 1.0001, 0.05):
        for sim in sims:
            sim.AdvanceTo(t)
    states = [loop.plant.GetMyContextFromRoot(sim.get_context()).get_continuous_state_vector()
              .CopyToVector() for sim in sims]
    alone = Simulate(loop, 1.0, q0=C.q0)
    assert np.array_equal(states[0], states[1])
    # (one run with AdvanceTo in pieces: the integrator restarts there; 2e-11 measured)
    assert np.max(np.abs(states[0] - np.concatenate([alone.q[-1], alone.eta[-1]]))) <= 1e-9


@pytest.mark.parametrize("solver", ["osqp", "clarabel"])
def test_drake_solvers_agree_with_daqp(robot, solver):
    """The same step by Drake's OSQP and Clarabel (through MathematicalProgram) agrees with
    DAQP's within their tolerances, with and without active constraints."""
    dynamics = robot.MakeDynamics()
    law = MakeTaskSpaceLaw(robot, 16.0, 8.0)
    limits = robot.ActuatorLimits().WithScale(effort=0.3)
    qps = {name: TaskSpaceQp(robot, law, dynamics, QpOptions(solver=name),
                             actuator_limits=limits, position_limits=robot.position_limits())
           for name in ("daqp", solver)}
    ws = dynamics.CreateWorkspace()
    C = PAPER_EXAMPLE
    trajectory = replace(C, duration=1.0).MakeTrajectory()
    desired = trajectory.value(0.0)[:, 0], trajectory.EvalDerivative(0.0, 1)[:, 0], \
        trajectory.EvalDerivative(0.0, 2)[:, 0]
    for eta in (np.zeros(4), np.array([0.3, 0.5, -0.4, 0.2])):
        steps = {name: qp.Solve(qp.CreateWorkspace(), ws, list(C.q0), eta.tolist(),
                                *[d.tolist() for d in desired]) for name, qp in qps.items()}
        a, b = steps["daqp"], steps[solver]
        assert a.status == b.status == "solved"
        scale = np.max(np.abs(a.tau))
        assert np.max(np.abs(a.tau - b.tau)) <= 1e-3 * scale, (a.tau, b.tau)


@pytest.mark.parametrize("which", ["pioneer", "tiago"])
def test_the_generated_problem_is_the_generic_one(which, robot, tiago):
    """The QP's step data, generated (and compiled where a compiler is found), against
    control.qp_terms.QpProblem run on floats: the same bits."""
    from mm_drake.control.qp_terms import QpNumbers, QpProblem
    from mm_drake.kinematics.scalar import FLOAT

    robot = robot if which == "pioneer" else tiago
    system = QpTaskSpaceController(robot, 4.0, 4.0, null_space="damping")
    qp = system.qp
    dynamics = robot.MakeDynamics()
    ws = dynamics.CreateWorkspace()
    for q, eta, r_d, rdot_d, rddot_d in _RandomStates(robot, 3, 11):
        args = [v.tolist() for v in (q, eta, r_d, rdot_d, rddot_d)]
        generated = qp.ProblemFunction()(ws, *args)
        generic = QpProblem(qp.law, dynamics, qp.layout, ws, *args,
                            QpNumbers(qp.layout, qp.parameters), FLOAT)
        assert np.array_equal(np.array(generated), np.array(generic, dtype=float))
