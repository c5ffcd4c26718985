"""``mm-drake plan``: a planning problem (a file, a name) solved, its report printed, the plan,
the problem, figures and a Meshcat recording written, the plan tracked by a controller through a
scenario file that ``simulate`` replays; a plan file drawn again without solving; errors in one
line. Also the planning problem files (``mm_drake.scenarios.planning_problem``), the scenario
kind ``"plan"`` and the plan's figures (``mm_drake.analysis.plan_plots``).

One kinematic plan of the paper's robot is solved for the whole module (8 knots: a solve of a
few seconds); everything else reads its files.
"""

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

from mm_drake.cli import main
from mm_drake.planning import LoadPlan
from mm_drake.scenarios.planning_problem import (
    PLANNING_PROBLEMS,
    LoadPlanningProblem,
    PlanningProblem,
    PlanningProblemNamed,
)

#: The module's problem: the paper's robot from rest, its end effector to a planar pose 1.08 m
#: away and turned by 0.5 rad, kinematic model, minimum time under acceleration limits.
PROBLEM = """\
robot = "pioneer"
q0 = [0.0, 0.0, 0.0, 0.6, -0.9]

[goal]
kind = "end_effector"
target = [1.0, 0.4, 0.5]

[options]
knots = 8
dynamics = "kinematic"
acceleration_limits = [1.0, 2.0, 5.0, 5.0]
"""
TARGET = np.array([1.0, 0.4, 0.5])
ACCELERATION = np.array([1.0, 2.0, 5.0, 5.0])
#: The solver's feasibility tolerance (PlanOptions' default), in the constraints' units.
FEASIBILITY = 1e-6


def _Cli(argv):
    return subprocess.run([sys.executable, "-m", "mm_drake.cli", *argv], capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """The CLI run once: plan, figures, the animation to its own file, the tracked run."""
    folder = tmp_path_factory.mktemp("plan")
    (folder / "problem.toml").write_text(PROBLEM)
    out = folder / "out"
    html = folder / "recording" / "plan.html"
    import contextlib
    import io

    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(["plan", str(folder / "problem.toml"), "--out", str(out), "--track",
                       "--controller", "analytic", "--settle", "0.5", "--html", str(html)])
    return {"status": status, "out": out, "html": html, "printed": stdout.getvalue(),
            "folder": folder}


def test_plan_prints_the_solvers_report(planned):
    assert planned["status"] == 0
    printed = planned["printed"]
    plan = LoadPlan(planned["out"] / "plan.toml")
    model = plan.robot.model
    n, m = model.num_positions(), model.num_actuators()
    assert re.search(r"status\s+kSolutionFound", printed)
    # The transcription's variables: h, and per knot (q, η) and the input η̇.
    assert re.search(rf"knots, variables\s+8, {1 + 8 * (n + 2 * m)}\b", printed)
    assert re.search(rf"duration T\s+{plan.duration:.4f} s", printed)
    assert "IPOPT: kSolutionFound" in printed
    for group in plan.violations["knots"]:
        assert re.search(rf"largest violation at the knots .*\b{group} ", printed), group
    assert "largest violation between the knots" in printed and "speeds" in printed
    assert re.search(r"wrote 11 files to ", printed)  # plan, problem, 4 figures x 2, html


def test_the_plan_file_meets_its_problem_checked_independently(planned):
    """The plan's knots, read from plan.toml, against the robot's own kinematics: the start,
    the goal, q̇ = S(q) η, the acceleration and speed limits, the time."""
    plan = LoadPlan(planned["out"] / "plan.toml")
    model = plan.robot.model
    np.testing.assert_array_equal(plan.q[0], [0.0, 0.0, 0.0, 0.6, -0.9])
    np.testing.assert_array_equal(plan.eta[0], 0.0)
    # The goal: r(q_T) (the model's forward kinematics) at the target, at rest; the solver's
    # tolerance is 1e-6 on each row.
    r_T = model.CalcPosture(plan.q[-1])
    np.testing.assert_allclose(r_T, TARGET, atol=10 * FEASIBILITY)
    np.testing.assert_allclose(plan.eta[-1], 0.0, atol=10 * FEASIBILITY)
    for k in range(plan.num_knots):
        S = np.asarray(model.CalcS(plan.q[k]), dtype=float)
        np.testing.assert_allclose(plan.qdot[k], S @ plan.eta[k], atol=1e-12)
    assert np.all(np.abs(plan.etadot) <= ACCELERATION * (1 + 1e-6) + FEASIBILITY)
    velocity = np.array(plan.robot.ActuatorLimits().velocity)
    assert np.all(np.abs(plan.eta) <= velocity)
    # Minimum time under the acceleration limits: some acceleration sits on its bound.
    assert np.max(np.abs(plan.etadot) / ACCELERATION) > 1 - 1e-4
    # Equal knot intervals h = T / (N - 1).
    np.testing.assert_allclose(np.diff(plan.times), plan.duration / 7, rtol=1e-12)
    assert plan.robot_spec == "pioneer"


def test_the_problem_file_written_reads_back_as_the_problem_solved(planned):
    written = LoadPlanningProblem(planned["out"] / "problem.toml")
    given = LoadPlanningProblem(planned["folder"] / "problem.toml")
    assert written.AsDict() == given.AsDict()
    assert given.name == "problem"  # the file's stem when the file names none


def test_figures_are_written_as_png_and_svg(planned):
    out = planned["out"]
    for stem in ("plan_joints", "plan_efforts", "plan_speeds", "plan_plane"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
        ElementTree.parse(out / f"{stem}.svg")  # well-formed SVG
    assert not (out / "plan_distances.png").exists()  # no scene: no distance figure


def test_the_animation_is_a_self_contained_meshcat_page(planned):
    html = planned["html"]
    text = html.read_text(encoding="utf-8")
    assert html.stat().st_size > 100_000 and "meshcat" in text.lower()
    assert not (planned["out"] / "plan_animation.html").exists()  # --html put it elsewhere


def test_the_tracked_run_follows_the_plan_and_replays_from_its_scenario(planned, capsys):
    """--track: the scenario file's trajectory is the plan file (kind "plan", relative path);
    the analytic law with the plant's own model starts on the plan (zero error) and follows it
    to the accuracy with which the plan's r_d, ṙ_d, r̈_d are derivatives of one another between
    the knots (q and η are separate cubics; measured ~7e-5 m on this plan); simulate replays
    the same run to the bit."""
    from mm_drake.scenarios.scenario import LoadScenario

    track = planned["out"] / "track"
    scenario = LoadScenario(track / "scenario.yaml")
    assert scenario.trajectory["kind"] == "plan"
    assert Path(scenario.trajectory["file"]) == (planned["out"] / "plan.toml").resolve()
    assert "file: ../plan.toml" in (track / "scenario.yaml").read_text()
    plan = LoadPlan(planned["out"] / "plan.toml")
    assert scenario.duration == pytest.approx(plan.duration + 0.5, rel=1e-12)
    logged = np.load(track / "simulation.npz")
    error = logged["r_d"] - logged["r"]
    assert np.max(np.abs(error[:, :2])) < 1e-3  # m
    assert np.max(np.abs(error[:, 2])) < 1e-3  # rad
    # The end: the robot's own forward kinematics at the last logged q is at the target.
    r_end = plan.robot.model.CalcPosture(logged["q"][-1])
    np.testing.assert_allclose(r_end, TARGET, atol=1e-4)
    printed = planned["printed"]
    assert re.search(r"peak \|r_d - r\| over the run", printed)
    assert "replay: mm-drake simulate --scenario" in printed
    # The replay: the same scenario file, the same numbers.
    replay = planned["folder"] / "replay"
    assert main(["simulate", "--scenario", str(track / "scenario.yaml"), "--out", str(replay),
                 "--no-figures", "--no-progress"]) == 0
    capsys.readouterr()
    again = np.load(replay / "simulation.npz")
    np.testing.assert_array_equal(again["q"], logged["q"])


def test_a_plan_file_is_drawn_again_without_solving(planned, tmp_path, capsys):
    out = tmp_path / "again"
    assert main(["plan", str(planned["out"] / "plan.toml"), "--out", str(out),
                 "--no-animation"]) == 0
    printed = capsys.readouterr().out
    assert "the plan file" in printed and "solving" not in printed
    assert re.search(r"status\s+kSolutionFound", printed)
    assert (out / "plan_joints.png").is_file() and not (out / "plan.toml").exists()
    assert re.search(r"wrote 8 files to ", printed)


def test_a_plan_file_tracked_by_the_qp(planned, tmp_path, capsys):
    """A plan file and --track --controller qp: the whole-body QP (1 ms) tracks the kinematic
    plan, whose speeds and (eq. 9) efforts are inside the limits the QP keeps, as closely as the
    analytic law does; the scenario says so."""
    from mm_drake.scenarios.scenario import LoadScenario

    out = tmp_path / "qp"
    assert main(["plan", str(planned["out"] / "plan.toml"), "--out", str(out), "--no-figures",
                 "--no-animation", "--track", "--controller", "qp", "--settle", "0.2"]) == 0
    printed = capsys.readouterr().out
    assert "tracked by the whole-body QP at 1 ms" in printed
    scenario = LoadScenario(out / "track" / "scenario.yaml")
    assert scenario.controller == "qp" and scenario.scene is None
    logged = np.load(out / "track" / "simulation.npz")
    assert np.max(np.abs(logged["r_d"] - logged["r"])) < 1e-3


def _Write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("case, message", [
    ("unknown name", "is not a planning problem's name"),
    ("missing file", "does not exist"),
    ("unknown field", "'gaol'"),
    ("unknown robot", "unknown robot 'nobot'"),
    ("bad option", "knots must be an integer >= 3"),
    ("bad goal", "kind must be one of ['end_effector', 'base']"),
    ("wrong target size", "has p = 3 coordinates"),
    ("knots on a plan file", "holds a plan already made"),
    ("html and no animation", "--no-animation writes none"),
    ("html suffix", "must end in .html"),
])
def test_bad_problems_end_in_one_line(case, message, tmp_path, capsys, planned):
    problem = PROBLEM
    argv = None
    if case == "unknown name":
        target = "nosuch"
    elif case == "missing file":
        target = str(tmp_path / "nowhere.toml")
    elif case == "unknown field":
        target = _Write(tmp_path, problem.replace("[goal]", "[gaol]"))
    elif case == "unknown robot":
        target = _Write(tmp_path, problem.replace('robot = "pioneer"', 'robot = "nobot"'))
    elif case == "bad option":
        target = _Write(tmp_path, problem.replace("knots = 8", "knots = 2"))
    elif case == "bad goal":
        target = _Write(tmp_path, problem.replace('kind = "end_effector"', 'kind = "elbow"'))
    elif case == "wrong target size":
        target = _Write(tmp_path, problem.replace("[1.0, 0.4, 0.5]", "[1.0, 0.4]"))
    elif case == "knots on a plan file":
        argv = ["plan", str(planned["out"] / "plan.toml"), "--knots", "5"]
    elif case == "html and no animation":
        target = "pioneer"
        argv = ["plan", target, "--html", str(tmp_path / "a.html"), "--no-animation"]
    else:
        argv = ["plan", "pioneer", "--html", str(tmp_path / "a.txt")]
    argv = argv or ["plan", target]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mm-drake plan: error: "), err
    assert message in lines[0], lines[0]


def test_an_unreachable_goal_is_one_line_with_what_was_tried(tmp_path):
    """1.08 m in at most 0.5 s under 1 m/s²: no plan exists (the base alone needs 2 √(d/a) ≈
    2 s); IPOPT stops at its iteration limit and the command says so in one line, exit status
    2, no traceback (a subprocess: what a user sees)."""
    text = PROBLEM.replace("knots = 8", "knots = 6") + (
        'max_duration = 0.5\nsolver = "ipopt"\nmax_iterations = 30\n')
    proc = _Cli(["plan", _Write(tmp_path, text), "--out", str(tmp_path / "out"),
                 "--no-animation"])
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.startswith("mm-drake plan:")]
    assert len(errors) == 1 and "did not converge" in errors[0] and "IPOPT" in errors[0]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out" / "plan.toml").exists()


# ---- planning problem files -------------------------------------------------------------------


def test_named_problems_are_valid_and_round_trip(tmp_path):
    for name in PLANNING_PROBLEMS:
        problem = PlanningProblemNamed(name)
        assert problem.name == name
        robot_options = problem.Options()  # checked, as the solve would
        assert robot_options.knots >= 3
        path = problem.Save(tmp_path / f"{name}.yaml")
        assert LoadPlanningProblem(path) == problem
    tiago = PlanningProblemNamed("tiago_box")
    scene = tiago.MakeScene()
    assert [o.name for o in scene.obstacles] == ["box"]
    with pytest.raises(ValueError, match="no planning problem is called 'tiago'"):
        PlanningProblemNamed("tiago")


def test_problem_files_resolve_scene_files_and_refuse_bad_fields(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "crate.toml").write_text(
        'name = "crates"\n[[obstacles]]\nkind = "sphere"\nname = "ball"\nradius = 0.2\n'
        'xyz = [1.0, 0.0, 0.2]\n')
    text = PROBLEM.replace('q0 =', 'scene = "scenes/crate.toml"\nq0 =')
    problem = LoadPlanningProblem(_Write(tmp_path, text))
    assert Path(problem.scene) == (tmp_path / "scenes" / "crate.toml").resolve()
    assert problem.MakeScene().name == "crates"
    with pytest.raises(ValueError, match="no such scene file"):
        LoadPlanningProblem(_Write(tmp_path, PROBLEM.replace('q0 =', 'scene = "no.toml"\nq0 ='),
                                   "q.toml"))
    with pytest.raises(ValueError, match="the field 'goal' is missing"):
        LoadPlanningProblem(_Write(tmp_path, 'robot = "pioneer"\n', "r.toml"))
    with pytest.raises(ValueError, match=r"scene: obstacles\[0\]: Sphere 'b': radius must be > 0"):
        LoadPlanningProblem(_Write(tmp_path, PROBLEM + (
            '[scene]\n[[scene.obstacles]]\nkind = "sphere"\nname = "b"\nradius = -1.0\n'),
            "s.toml"))
    with pytest.raises(ValueError, match="PlanningProblem: q0"):
        PlanningProblem(goal={"kind": "base", "x": 1.0, "y": 0.0}, q0=(0.0, math.nan))
    robot = PlanningProblem(goal={"kind": "base", "x": 1.0, "y": 0.0})
    with pytest.raises(ValueError, match="q0 must have 5 entries|q0"):
        PlanningProblem(goal={"kind": "base", "x": 1.0, "y": 0.0},
                        q0=(0.0, 0.0)).StartState(robot.MakeRobot())


# ---- the figures' geometry --------------------------------------------------------------------


def _Area(hull):
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_obstacle_footprints_against_closed_forms():
    """A yawed box's footprint is its rotated rectangle (corners exact to round-off); a lying
    cylinder's the rectangle 2r × (length + the rims' extent); a sphere's the 48-gon of its
    radius (area (48/2) r² sin(2π/48))."""
    from mm_drake.analysis.plan_plots import ObstacleFootprint
    from mm_drake.scene import Box, Cylinder, Sphere

    yaw = 0.3
    box = Box("b", size=(0.4, 1.0, 0.8), xyz=(1.5, -0.2, 0.4), rpy=(0.0, 0.0, yaw))
    hull = ObstacleFootprint(box)
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[1.5 + c * x - s * y, -0.2 + s * x + c * y]
                        for x in (-0.2, 0.2) for y in (-0.5, 0.5)])
    assert len(hull) == 4
    for corner in corners:
        assert np.min(np.linalg.norm(hull - corner, axis=1)) < 1e-12
    assert _Area(hull) == pytest.approx(0.4, rel=1e-12)  # counter-clockwise: positive
    lying = Cylinder("c", radius=0.1, length=0.6, xyz=(0.0, 0.0, 0.1), rpy=(math.pi / 2, 0, 0))
    hull = ObstacleFootprint(lying)
    np.testing.assert_allclose(hull.min(axis=0), [-0.1, -0.3], atol=1e-12)
    np.testing.assert_allclose(hull.max(axis=0), [0.1, 0.3], atol=1e-12)
    ball = ObstacleFootprint(Sphere("s", radius=0.2, xyz=(1.0, 2.0, 0.5)))
    assert _Area(ball) == pytest.approx(24 * 0.04 * math.sin(2 * math.pi / 48), rel=1e-12)
    np.testing.assert_allclose(ball.mean(axis=0), [1.0, 2.0], atol=1e-12)


def test_plan_distances_are_the_distance_querys(tiago, tmp_path):
    """A plan of TIAGo driving past a box, made by hand (Plan's fields: the guess's path, no
    solve): PlanDistances at each sample is the smallest distance DistanceQuery reports there
    with the same shapes (spheres), capped at the influence distance; the distance figure is
    written with the others."""
    from mm_drake.analysis.plan_plots import PlanDistances, PlanSamples, WritePlanFigures
    from mm_drake.planning import EndEffectorGoal, InterpolatedGuess, Plan, PlanOptions
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
    from mm_drake.scene import Box, DistanceQuery, RobotCollisionGeometry, Scene

    model = tiago.model
    q0 = np.array(TIAGO_EXAMPLE.q0)
    q1 = q0.copy()
    q1[0] = 1.0
    times = np.linspace(0.0, 4.0, 5)
    Q, H, A = InterpolatedGuess(tiago, q0, q1, times)
    qdot = np.array([np.asarray(model.CalcS(q), dtype=float) @ h for q, h in zip(Q, H)])
    scene = Scene((Box("box", size=(0.4, 0.4, 0.9), xyz=(1.2, 0.75, 0.45)),), name="aside")
    options = PlanOptions(knots=5, dynamics="kinematic", duration=4.0, objective="effort")
    goal = EndEffectorGoal(tuple(model.CalcPosture(q1)))
    plan = Plan(tiago, times, Q, H, qdot, A, np.zeros_like(H), "inverse_dynamics", goal,
                options, scene)
    t, d = PlanDistances(plan, per_interval=2)
    _, q, _, _ = PlanSamples(plan, 2)
    query = DistanceQuery(tiago, scene, influence_distance=options.influence_distance,
                          collision=RobotCollisionGeometry(tiago, "spheres"))
    for qk, dk in zip(q, d):
        found = query.Calc(qk, np.zeros(model.num_positions())).distance
        expected = min(float(np.min(found)), options.influence_distance) if len(found) else \
            options.influence_distance
        assert dk == pytest.approx(expected, abs=1e-12)
    assert np.min(d) < options.influence_distance  # the arm passes within it
    # The joints' figure: each of TIAGo's torso and arm joints has two finite limits, so two
    # shaded spans beyond them, and its axis shows both limits.
    from mm_drake.analysis.plan_plots import DrawPlanJoints

    lower, upper = tiago.position_limits()
    axes = [ax for ax in DrawPlanJoints(plan).axes if ax.get_visible()]
    assert len(axes) == 8
    for ax, i in zip(axes, range(3, 11)):
        assert len(ax.patches) == 2
        low, high = ax.get_ylim()
        assert low < lower[i] and upper[i] < high
    paths = WritePlanFigures(plan, tmp_path, formats=("png",))
    assert [p.name for p in paths] == ["plan_joints.png", "plan_efforts.png", "plan_speeds.png",
                                       "plan_plane.png", "plan_distances.png"]
