"""Via-poses (issue 15: "to a goal ... or via-poses"): PlanTrajectory(via=[(s, goal), ...])
meets each goal at the knot nearest the fraction s of the duration. Checked with the robot's own
kinematics at the plan's knots, independently of the planner's rows; a plan without the via-pose
does not pass there; files keep them; bad via-poses are refused by name."""

import numpy as np
import pytest

from mm_drake.planning import EndEffectorGoal, LoadPlan, PlanOptions, PlanTrajectory
from mm_drake.planning.planner import ViaKnots
from mm_drake.robots import PioneerCyton5Dof

Q0 = np.array([0.90, -0.40, 1.45, 0.25, -0.25])
#: 1 m/s² and 2 rad/s² for the base's (v, φ̇), 5 rad/s² for the arm: the kinematic minimum time
#: needs acceleration limits.
OPTIONS = PlanOptions(knots=13, dynamics="kinematic", acceleration_limits=(1.0, 2.0, 5.0, 5.0))
TOL = 1e-3  # m and rad: each planar posture row's tolerance at the goal and the via-pose


@pytest.fixture(scope="module")
def pioneer():
    return PioneerCyton5Dof()


@pytest.fixture(scope="module")
def goals(pioneer):
    r0 = pioneer.model.CalcPosture(Q0)
    goal = EndEffectorGoal(target=tuple(r0 + (0.4, 0.0, 0.0)), position_tolerance=TOL)
    # 0.25 m beside the straight line from r(q0) to the goal.
    via = EndEffectorGoal(target=tuple(r0 + (0.2, 0.25, 0.0)), position_tolerance=TOL,
                          rest=False)
    return goal, via


@pytest.fixture(scope="module")
def plans(pioneer, goals):
    goal, via = goals
    return (PlanTrajectory(pioneer, Q0, goal, options=OPTIONS, robot_spec="pioneer"),
            PlanTrajectory(pioneer, Q0, goal, options=OPTIONS, via=[(0.5, via)],
                           robot_spec="pioneer"))


def test_the_plan_meets_the_via_pose_at_its_knot(pioneer, goals, plans):
    goal, via = goals
    free, through = plans
    k = 6  # round(0.5 (13 − 1))
    assert ViaKnots([(0.5, via)], OPTIONS.knots, pioneer.model) == [(k, via)]
    error = pioneer.model.CalcPosture(through.q[k]) - np.array(via.target)
    # Within the tolerance, plus the solver's feasibility tolerance (1e-6).
    assert np.max(np.abs(error)) <= TOL + 1e-6, error
    assert np.max(np.abs(pioneer.model.CalcPosture(through.q[-1]) - goal.target)) <= TOL + 1e-6
    assert through.violations["knots"]["via"] <= 1e-6
    assert np.linalg.norm(through.eta[k]) > 0.05  # it passes through, it does not stop there
    # Without it the plan goes nowhere near the via-pose: the via-pose bent the motion.
    n = pioneer.model.num_positions()
    samples = np.vstack([free.q, free.Sample(8)[1][:, :n]])  # the knots and 8 points between
    path = np.array([pioneer.model.CalcPosture(q)[:2] for q in samples])
    assert np.min(np.linalg.norm(path - np.array(via.target[:2]), axis=1)) > 0.1
    assert through.duration > free.duration


def test_a_via_pose_at_rest_stops_the_robot_there(pioneer, goals):
    goal, via = goals
    stop = EndEffectorGoal(target=via.target, position_tolerance=TOL, rest=True)
    plan = PlanTrajectory(pioneer, Q0, goal, options=OPTIONS, via=[(0.5, stop)])
    assert np.max(np.abs(plan.eta[6])) <= 1e-9
    assert np.max(np.abs(pioneer.model.CalcPosture(plan.q[6]) - stop.target)) <= TOL + 1e-6


@pytest.mark.parametrize("suffix", [".toml", ".yaml"])
def test_plan_files_keep_the_via_poses(plans, goals, tmp_path, suffix):
    _, via = goals
    plan = plans[1]
    path = plan.Save(tmp_path / f"plan{suffix}")
    loaded = LoadPlan(path)
    assert loaded.via == ((0.5, via),)
    assert loaded.Save(tmp_path / f"again{suffix}").read_text() == path.read_text()


def test_plan_files_with_a_bad_via_are_refused(plans, tmp_path):
    text = plans[1].Save(tmp_path / "plan.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("at = 0.5", "at = 1.5"))
    with pytest.raises(ValueError, match=r"via\[0\]\.at.*\(0, 1\)"):
        LoadPlan(bad)


@pytest.mark.parametrize("via, message", [
    ("not pairs", "sequence of"),
    ([(0.5,)], "pair"),
    ([(0.0, None)], "EndEffectorGoal or a BaseGoal"),
    ([(0.0, "goal")], "EndEffectorGoal or a BaseGoal"),
    ([("half", "via")], "number in"),
    ([(1.0, "via")], "inside"),
    ([(-0.2, "via")], "inside"),
    ([(0.01, "via")], "inner knot"),
    ([(0.5, "via"), (0.51, "via")], "same knot"),
    ([(0.5, "wrong task")], "task"),
])
def test_bad_via_poses_are_refused(pioneer, goals, via, message):
    goal, good = goals
    wrong = EndEffectorGoal(target=(1.0, 2.0))
    if not isinstance(via, str):
        via = [tuple({"via": good, "wrong task": wrong}.get(v, v) if isinstance(v, str) and
                     v in ("via", "wrong task") else v for v in entry) for entry in via]
    with pytest.raises(ValueError, match=message):
        PlanTrajectory(pioneer, Q0, goal, options=OPTIONS, via=via)
