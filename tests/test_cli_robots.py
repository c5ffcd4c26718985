"""Every command takes every robot: ``--robot PRESET|FILE`` and ``--scenario FILE`` on
simulate, animate, verify, diagram and compare-physics, on PR2, TIAGo Pro and a composed
arm-on-base robot file (example-robot-data's UR5 on mm_drake's PMB-2); both controllers
(``--controller analytic|qp``, ``--control-period``, ``--scene``); compare-physics' QP friction
budget and wall-time budget; the summaries' labels; every error one line.

References: eq. 10 in closed form for the default run's error at the end (it starts on its path
at rest: e(T) = ė(0) T e^(−ω_n T), tests/test_cli_scenarios.py); the analytic law sampled at
the QP's period (nothing binds, so the QP gives the law's command: the two runs agree to
solver round-off); the recorded Meshcat tree for the scene; the parsed arguments handed to
ComparePhysics for the friction budget.
"""

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_robots import WALL_SCENE, WriteComposedRobotFile

from mm_drake.cli import COMPARE_PHYSICS_FRICTION_SAFETY, main
from mm_drake.scenarios import default as D

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("cli_robots")


@pytest.fixture(scope="module")
def composed_file(folder):
    return WriteComposedRobotFile(folder)


@pytest.fixture(scope="module")
def wall_scene(folder):
    path = folder / "wall.toml"
    path.write_text(WALL_SCENE)
    return path


def _Spec(robot, composed_file):
    return str(composed_file) if robot == "composed" else robot


def _OneErrorLine(err, command):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mm-drake {command}: error: "), err
    assert "Traceback" not in err
    return lines[0]


# ---- simulate, animate, diagram, verify on every robot -----------------------------------------
@pytest.mark.parametrize("robot", ["pr2", "tiago_pro", "composed"])
def test_simulate_runs_the_default_run_of_every_robot(robot, composed_file, tmp_path, capsys):
    """No scenario of their own: the default run, starting on its path (e(0) = 0), its error at
    T = 1 s eq. 10's closed form ė(0) T e^(−2T), nothing crossed; the summary says so."""
    out = tmp_path / "o"
    assert main(["simulate", "--robot", _Spec(robot, composed_file), "--duration", "1",
                 "--no-progress", "--no-figures", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "the default run for a robot without a scenario of its own" in printed
    assert "1 s under the analytic law (eqs. 9-11, continuous)" in printed
    assert "peak |r~| over the whole run" in printed and "last 5 s" not in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coordinates"]["final_error"] == ["x_E", "y_E", "z_E", "theta_x_E",
                                                     "theta_y_E", "theta_z_E"]
    assert max(map(abs, summary["initial_error"])) < 1e-15
    Omega = 2 * math.pi / D.PERIOD
    expected = np.array([0.0, D.RADIUS * Omega, 0.0, -D.TILT * Omega, 0.0, 0.0]) * math.exp(-2)
    np.testing.assert_allclose(summary["final_error"], expected, rtol=0, atol=2e-8)
    assert summary["tail_window"] == pytest.approx(1.0) and summary["duration"] == 1.0
    assert summary["limits"]["crossings"] == []
    assert summary["controller"] == {"kind": "analytic", "control_period": None, "qp": None}
    assert re.search(r"\nlimits of the description crossed +none\n", printed)


def test_the_qp_and_the_sampled_law_agree_where_nothing_binds(composed_file, tmp_path, capsys):
    """--controller qp --control-period 0.002 against --controller analytic at the same period:
    the default run asks for nothing beyond a limit, so the QP gives the law's command and the
    two runs end within solver round-off; the QP's record is in the summary and the printout
    (which groups were active, relaxed, the median solve time)."""
    runs = {}
    for controller in ("qp", "analytic"):
        out = tmp_path / controller
        assert main(["simulate", "--robot", str(composed_file), "--duration", "0.5",
                     "--controller", controller, "--control-period", "0.002", "--no-progress",
                     "--no-figures", "--out", str(out)]) == 0
        runs[controller] = (json.loads((out / "summary.json").read_text()),
                            capsys.readouterr().out)
    qp, printed = runs["qp"]
    analytic, printed_analytic = runs["analytic"]
    np.testing.assert_allclose(qp["final_error"], analytic["final_error"], rtol=0, atol=1e-10)
    assert qp["controller"]["kind"] == "qp" and qp["controller"]["control_period"] == 0.002
    record = qp["controller"]["qp"]
    assert record["steps"] in (250, 251) and record["failed_steps"] == 0
    assert {"effort", "speed", "joint"} <= set(record["active_fraction"])
    assert all(f == 0.0 for f in record["active_fraction"].values())
    assert record["relaxed_fraction"] == 0.0 and 0.0 < record["solve_time_median"] < 0.05
    assert "under the whole-body QP at 2 ms" in printed
    assert "QP: steps with a constraint active" in printed and "QP: median solve time" in printed
    assert "0.0 % relaxed (none), 0 failed" in printed
    assert analytic["controller"] == {"kind": "analytic", "control_period": 0.002, "qp": None}
    assert "sampled at 2 ms" in printed_analytic and "QP:" not in printed_analytic


def test_animate_draws_the_scene(composed_file, wall_scene, tmp_path, capsys, monkeypatch):
    """animate --controller qp --scene: the obstacles are in the recorded Meshcat tree."""
    from mm_drake.analysis import animation

    record = animation.RecordMeshcatAnimation
    seen = []

    def Checked(*args, **kwargs):
        meshcat, html = record(*args, **kwargs)
        seen.append(meshcat.HasPath("/drake/visualizer/wall/wall_box"))
        return meshcat, html

    monkeypatch.setattr(animation, "RecordMeshcatAnimation", Checked)
    html = tmp_path / "a.html"
    assert main(["animate", "--robot", str(composed_file), "--controller", "qp", "--scene",
                 str(wall_scene), "--duration", "0.2", "--html", str(html)]) == 0
    assert seen == [True] and html.stat().st_size > 1_000_000
    assert "the scene's 1 obstacle drawn" in capsys.readouterr().out


def test_diagram_takes_a_robot_and_the_qp(tmp_path, capsys):
    """diagram --robot pr2 --controller qp: the QP's closed loop; a URDF chain gets no DH
    sketch, and says so."""
    assert main(["diagram", "--robot", "pr2", "--controller", "qp", "--out", str(tmp_path)]) == 0
    dot = (tmp_path / "closed_loop.dot").read_text()
    assert "QpTaskSpaceController" in dot and "MobileManipulatorPlant" in dot
    printed = capsys.readouterr().out
    assert printed.startswith("PR2: the closed loop of the default run")
    assert "no kinematic sketch: it draws Denavit-Hartenberg chains" in printed
    assert not (tmp_path / "robot_sketch.svg").exists()


def test_verify_checks_the_robot_of_a_scenario_file(composed_file, tmp_path, capsys,
                                                    monkeypatch):
    """verify --scenario FILE builds the scenario's robot (a robot file, by its path); --robot
    beside it is refused."""
    from mm_drake.analysis.verification import CheckResult

    monkeypatch.setattr("mm_drake.analysis.verification.RunChecks", lambda robot, quick: [
        CheckResult(f"built {robot.name}", 0.0, 1.0, 1, "none")])
    path = D.DefaultScenario(str(composed_file), duration=1.0).Save(tmp_path / "s.toml")
    assert main(["verify", "--scenario", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["checks"][0]["name"] == "built UR5 on PMB-2"
    assert out["robot"]["wheel_radius"] == 0.0985
    assert main(["verify", "--scenario", str(path), "--robot", "pr2"]) == 2
    assert "--robot cannot be combined with --scenario" in _OneErrorLine(
        capsys.readouterr().err, "verify")


def test_simulate_runs_a_scenario_file_of_another_robot_with_the_options_given(
        tmp_path, capsys):
    """A saved default run of TIAGo Pro reruns from its file; --duration, --controller and
    --control-period replace its fields."""
    path = D.RobotScenario("tiago_pro").Save(tmp_path / "tiago_pro.yaml")
    out = tmp_path / "o"
    assert main(["simulate", "--scenario", str(path), "--duration", "0.3", "--controller", "qp",
                 "--no-progress", "--no-figures", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"TIAGo Pro: the scenario file {path}; 0.3 s under the "
                              "whole-body QP at 1 ms")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration"] == pytest.approx(0.3) and summary["controller"]["kind"] == "qp"


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--robot", "pr2", "--scene", "{wall}"],
     "the obstacles are kept by the QP controller; add --controller qp"),
    (["simulate", "--robot", "pr2", "--controller", "qp", "--scene", "no_such_scene.toml"],
     "--scene 'no_such_scene.toml': no such scene file"),
    (["animate", "--robot", "pr2", "--trajectory", "lemniscate"],
     "--trajectory lemniscate is the pioneer's figure-eight"),
    (["simulate", "--robot", "pr2", "--control-period", "0"], "expected a finite number > 0"),
    (["simulate", "--controller", "pid"], "invalid choice: 'pid'"),
])
def test_bad_controller_and_scene_options_are_one_line(argv, message, wall_scene, tmp_path,
                                                       capsys):
    argv = [a.replace("{wall}", str(wall_scene)) for a in argv]
    try:
        status = main([*argv, "--no-progress", "--out", str(tmp_path)] if argv[0] == "simulate"
                      else [*argv, "--out", str(tmp_path)])
    except SystemExit as exit_:  # argparse's own errors
        status = exit_.code
    assert status == 2
    assert message in _OneErrorLine(capsys.readouterr().err, argv[0])
    assert list(tmp_path.iterdir()) == []  # refused before any work


# ---- compare-physics ---------------------------------------------------------------------------
@pytest.mark.parametrize("controller", ["analytic", "qp"])
def test_compare_physics_takes_a_composed_robot_file(controller, composed_file, tmp_path,
                                                     capsys):
    """The UR5 on the PMB-2 at the wheel level (its file at the base level, wheel_level from
    the command): the twin follows the ideal model within 1 % of the path, with either
    controller, the wheels rolling."""
    out = tmp_path / controller
    assert main(["compare-physics", "--robot", str(composed_file), "--duration", "3",
                 "--time-step", "0.01", "--controller", controller, "--no-figures",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"] == "UR5 on PMB-2" and summary["controller"] == controller
    # The ideal model holds: the end effectors within 1 % of the path (measured at this 10 ms
    # step: 0.3 % under the analytic law, 0.5 % under the QP, itself at 10 ms).
    assert summary["ideal_model_holds"] and summary["slip"]["wheels_roll"]
    assert summary["prediction_error"]["end_effector_max_percent_of_distance"] <= 1.0
    assert summary["scenario"]["radius"] == 1.0 and summary["scenario"]["speed"] == 0.3
    printed = capsys.readouterr().out
    if controller == "qp":
        assert summary["qp"]["failed_steps"] == 0 and summary["qp"]["relaxed_fraction"] == 0.0
        assert "friction budget 0.9 x mu = 0.9" in printed and "QP: median solve time" in printed
    else:
        assert summary["qp"] is None and "QP:" not in printed


def test_compare_physics_gives_the_qp_the_friction_budget_of_mu(monkeypatch, tmp_path):
    """--controller qp --mu 0.5: the twin's floor has μ = 0.5, the QP's budget 0.9 × 0.5 on the
    same floor (FrictionBudget(mu=0.5, safety=0.9)), at the twin's step; the wall-time budget
    goes to both runs."""
    from mm_drake.contact import compare
    from mm_drake.control.qp import FrictionBudget

    seen = {}

    def Capture(robot, scenario, parameters, **options):
        seen.update(options, parameters=parameters, robot=robot)
        raise ValueError("captured")

    monkeypatch.setattr(compare, "ComparePhysics", Capture)
    assert main(["compare-physics", "--controller", "qp", "--mu", "0.5", "--time-step", "0.005",
                 "--max-wall-time", "42", "--out", str(tmp_path)]) == 2
    assert COMPARE_PHYSICS_FRICTION_SAFETY == 0.9
    qp = seen["qp"]
    assert qp.friction == FrictionBudget(mu=0.5, safety=0.9) and qp.period == 0.005
    assert seen["parameters"].mu == 0.5 and seen["controller"] == "qp"
    assert seen["max_wall_time"] == 42.0 and seen["robot"].wheel_level


def test_compare_physics_runs_a_scenario_file(composed_file, tmp_path, capsys):
    """--scenario: the file's run (the composed robot's default pose circle, its base-level q0
    given the wheel angles 0) on the wheel-level robot and its twin."""
    path = D.DefaultScenario(str(composed_file), duration=2.0).Save(tmp_path / "run.toml")
    out = tmp_path / "o"
    assert main(["compare-physics", "--scenario", str(path), "--time-step", "0.01",
                 "--no-figures", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration"] == pytest.approx(2.0)
    assert summary["scenario"]["trajectory"].startswith("PoseCircle(")
    assert summary["scenario"]["radius"] is None and summary["scenario"]["Kp"] == 4.0
    # The base stands still under a 0.1 m tool circle: the twin agrees to a millimetre.
    assert summary["prediction_error"]["end_effector_max"] < 1e-3
    assert summary["tracking_error"]["ideal_max"] == pytest.approx(
        D.RADIUS * 2 * math.pi / D.PERIOD / (2 * math.e), rel=1e-3)
    assert f"the scenario file {path}" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--scenario", "{run}", "--speed", "0.5"], "--speed cannot be combined with --scenario"),
    (["--scenario", "{run}", "--robot", "tiago"], "--robot cannot be combined with --scenario"),
    (["--scenario", "{moving}"], "compare-physics starts both runs at rest"),
    (["--scene", "{wall}"], "the obstacles are kept by the QP controller"),
    (["--control-period", "0.002"], "the contact twin runs the analytic law at its own step"
                                     " (--time-step), so a sampled analytic law is not compared"),
    (["--robot", "{omni}"], "wheel_level=True needs a differential drive"),
])
def test_compare_physics_refusals_are_one_line(argv, message, composed_file, wall_scene,
                                               tmp_path, capsys):
    run = D.DefaultScenario(str(composed_file), duration=1.0)
    from dataclasses import replace

    files = {"{run}": str(run.Save(tmp_path / "run.toml")),
             "{moving}": str(replace(run, eta0=(0.1,) + (0.0,) * 7).Save(tmp_path / "m.toml")),
             "{wall}": str(wall_scene),
             "{omni}": str(WriteComposedRobotFile(
                 tmp_path, Path(composed_file).read_text().replace(
                     '"differential_drive"', '"omnidirectional"'), "omni.toml"))}
    argv = [files.get(a, a) for a in argv]
    assert main(["compare-physics", *argv, "--out", str(tmp_path / "o")]) == 2
    line = _OneErrorLine(capsys.readouterr().err, "compare-physics")
    assert message in line, line


def test_compare_physics_stops_at_its_wall_time_budget(tmp_path, capsys):
    """An absurd speed (100 m/s on a 1 m circle) makes the ideal loop stiff: the budget ends it
    with one line saying how far it got, instead of running for hours."""
    import time

    start = time.perf_counter()
    assert main(["compare-physics", "--speed", "100", "--max-wall-time", "1", "--no-figures",
                 "--out", str(tmp_path)]) == 2
    assert time.perf_counter() - start < 30
    line = _OneErrorLine(capsys.readouterr().err, "compare-physics")
    assert "over the budget --max-wall-time 1 s" in line and "stopped at t = " in line
    assert not (tmp_path / "summary.json").exists()


# ---- robot files at the wheel level ------------------------------------------------------------
def test_robot_files_have_a_wheel_level(composed_file, tmp_path):
    """LoadRobotFile(wheel_level=True) or the file's wheel_level = true: q gains the two wheel
    angles, η the wheel rates, A(q) the rolling constraints (k = 3); a non-boolean is refused
    naming the field."""
    from mm_drake.robots import LoadRobotFile

    base = LoadRobotFile(composed_file)
    wheels = LoadRobotFile(composed_file, wheel_level=True)
    assert wheels.model.num_positions() == base.model.num_positions() + 2
    assert wheels.model.position_names()[-2:] == ("wheel_left_joint", "wheel_right_joint")
    assert (wheels.model.num_constraints(), base.model.num_constraints()) == (3, 1)
    text = Path(composed_file).read_text()
    field = WriteComposedRobotFile(tmp_path, text.replace("angle_snap", "wheel_level = true\n"
                                                          "angle_snap"), "w.toml")
    assert LoadRobotFile(field).model.position_names() == wheels.model.position_names()
    assert LoadRobotFile(field, wheel_level=False).model.num_positions() == \
        base.model.num_positions()
    bad = WriteComposedRobotFile(tmp_path, text.replace("angle_snap", "wheel_level = 1\n"
                                                        "angle_snap"), "bad.toml")
    with pytest.raises(ValueError, match="field 'wheel_level' must be true or false; got 1"):
        LoadRobotFile(bad)


# ---- labels --------------------------------------------------------------------------------------
def test_the_tail_label_says_its_window(tmp_path, capsys):
    """A 6 s run's tail is its last 5 s; a 2 s run's is the whole run (the summary's
    tail_window says how long it was)."""
    for duration, label, window in (("6", "peak |r~| over the last 5 s", 5.0),
                                    ("2", "peak |r~| over the whole run", 2.0)):
        out = tmp_path / duration
        assert main(["simulate", "--duration", duration, "--no-progress", "--no-figures",
                     "--out", str(out)]) == 0
        assert label in capsys.readouterr().out
        summary = json.loads((out / "summary.json").read_text())
        assert summary["tail_window"] == pytest.approx(window)
        assert summary["units"]["tail_window"] == "s"


def test_the_campaign_line_tells_success_from_having_run(tmp_path, capsys):
    """Runs that ran to the end but missed the criteria are not "ok": 0 of 4 met them, 4 ran."""
    config = tmp_path / "tiny.toml"
    config.write_text('name = "tiny"\nseed = 1\nsamples = 2\n[scenario]\nduration = 0.2\n'
                      'q0 = [0.9, -0.4, 1.45, 0.25, -0.25]\n[vary]\n'
                      'controller_mass_scale = {grid = [0.9, 1.1]}\n'
                      '[criteria]\nposition_tolerance = 1e-9\nsettle_by = 0.1\n')
    assert main(["campaign", str(config), "--out", str(tmp_path / "res"), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert ("success rate 0.000: 0 of 4 runs met the criteria; 4 ran to the end, 0 did not"
            in printed), printed


def test_warnings_are_one_line_each(tmp_path):
    """On the command line a warning (here a limit the stiff gains cross) is one line,
    ``mm-drake <command>: warning: ...``, not Python's file, line and source."""
    proc = subprocess.run([sys.executable, "-m", "mm_drake.cli", "simulate", "--kp", "400",
                           "--kd", "40", "--duration", "0.3", "--no-progress", "--no-figures",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines and all(line.startswith("mm-drake simulate: warning: ") for line in lines), \
        proc.stderr
    assert any("limits of the robot's description crossed" in line for line in lines)
