"""The command line: verify's table and exit status, bad arguments without tracebacks."""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mm_drake.cli import main


def test_verify_json_all_pass(capsys):
    assert main(["verify", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True
    names = [c["name"] for c in out["checks"]]
    assert any("AutoDiffXd" in n for n in names)
    assert any("MultibodyPlant" in n for n in names)
    assert any("energy conserved" in n for n in names)
    assert any("KKT" in n for n in names)
    assert all(c["passed"] for c in out["checks"])


def test_verify_table(capsys):
    assert main(["verify", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "largest error" in out and "checks passed" in out
    rows = [line for line in out.splitlines() if "e-" in line or "e+" in line]
    assert len(rows) >= 10 and all(line.rstrip().endswith("yes") for line in rows)


def test_verify_exit_status_is_nonzero_when_a_check_fails(capsys, monkeypatch):
    from mm_drake.analysis.verification import CheckResult

    monkeypatch.setattr("mm_drake.analysis.verification.RunChecks", lambda model, quick: [
        CheckResult("ok", 0.0, 1.0, 1, "x"), CheckResult("broken", 2.0, 1.0, 1, "x")])
    assert main(["verify"]) == 1
    assert "FAILED: broken" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["verify", "--preset", "nope"], "unknown robot 'nope'"),
    (["verify", "--task", "position"], "cannot move the task coordinate"),
    (["verify", "--convention", "craig"], "invalid choice: 'craig'"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_arguments_give_one_line_error_and_usage_hint(argv, message):
    proc = _Cli(argv)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "--help" in proc.stderr
    assert "Traceback" not in proc.stderr
    _AssertOneErrorLine(proc.stderr, argv[0] if argv[0] != "frobnicate" else None)


REPO = Path(__file__).resolve().parents[1]


def _Cli(argv, env_extra=None, **kwargs):
    """``python -m mm_drake.cli argv`` importing this checkout's mm_drake from any folder."""
    env = {**os.environ, "PYTHONPATH": str(REPO), **(env_extra or {})}
    return subprocess.run([sys.executable, "-m", "mm_drake.cli", *argv], capture_output=True,
                          text=True, timeout=120, env=env, **kwargs)


def _AssertOneErrorLine(stderr, command):
    """stderr is exactly one line, ``mm-drake <command>: error: ...``."""
    lines = stderr.splitlines()
    prefix = f"mm-drake {command}: error: " if command else "mm-drake: error: "
    assert len(lines) == 1 and lines[0].startswith(prefix), stderr


def test_simulate_writes_figures_logs_and_summary(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "1.5", "--no-progress", "--out", str(out),
                 "--kp", "4", "--kd", "4,4,4", "--accuracy", "1e-6"]) == 0
    for name in ["simulation.npz", "simulation.csv", "summary.json", "posture_error.png",
                 "posture_error.svg", "path.png", "actuators.svg",
                 "constraint_and_manipulability.png"]:
        assert (out / name).stat().st_size > 1000, name
    summary = json.loads((out / "summary.json").read_text())
    for key in ["initial_error", "final_error", "peak_tau", "derivative_evaluations",
                "wall_time", "steps"]:
        assert key in summary
    assert summary["derivative_evaluations"] > summary["steps"] > 0
    _AssertSummaryHasUnitsAndFiles(summary, out)
    # 1.5 s of critically damped convergence at ω_n = 2: the error shrinks (e^{-3}·(1+3) ≈ 0.2).
    assert max(map(abs, summary["final_error"])) < 0.5 * max(map(abs, summary["initial_error"]))
    import numpy as np

    data = np.load(out / "simulation.npz")
    assert data["q"].shape[1] == 5 and data["times"][-1] == pytest.approx(1.5)
    assert "wrote" in capsys.readouterr().out


def test_simulate_tiago_runs_its_own_scenario(tmp_path, capsys):
    """--robot tiago runs mm_drake.scenarios.tiago_example (the 6-D circle): six-coordinate
    errors that converge, the joint-limit figure, the smallest margin to the URDF's limits."""
    out = tmp_path / "tiago"
    assert main(["simulate", "--robot", "tiago", "--duration", "1.5", "--no-progress",
                 "--out", str(out)]) == 0
    for name in ["posture_error.png", "path.svg", "joint_limits.png", "joint_limits.svg"]:
        assert (out / name).stat().st_size > 1000, name
    summary = json.loads((out / "summary.json").read_text())
    _AssertSummaryHasUnitsAndFiles(summary, out, pioneer=False)
    assert summary["units"]["final_error"] == ["m"] * 3 + ["rad"] * 3
    assert summary["coordinates"]["final_error"] == ["x_E", "y_E", "z_E", "theta_x_E",
                                                     "theta_y_E", "theta_z_E"]
    joint = summary["joint_limit_joint"]  # the coordinate nearest its limits, in its own unit
    assert summary["units"]["joint_limit_margin"] == ("m" if joint == "torso_lift_joint" else "rad")
    assert max(map(abs, summary["final_error"])) < 0.5 * max(map(abs, summary["initial_error"]))
    assert summary["joint_limit_margin"] > 0.0
    assert np.load(out / "simulation.npz")["q"].shape[1] == 11
    assert "min margin to joint limits" in capsys.readouterr().out


def test_animate_tiago_draws_its_meshes(tmp_path):
    html = tmp_path / "tiago.html"
    assert main(["animate", "--robot", "tiago", "--duration", "0.3", "--html", str(html),
                 "--out", str(tmp_path)]) == 0
    text = html.read_text()
    # TIAGo's meshes (its STL visuals as OBJ) make the page several MB.
    assert "<html" in text.lower() and len(text) > 3_000_000


def test_simulate_lemniscate_runs(tmp_path):
    assert main(["simulate", "--trajectory", "lemniscate", "--duration", "1", "--no-progress",
                 "--no-figures", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "summary.json").exists()


def test_diagram_writes_dot_and_svg(tmp_path):
    import shutil

    assert main(["diagram", "--out", str(tmp_path)]) == 0
    dot = (tmp_path / "closed_loop.dot").read_text()
    assert "MobileManipulatorPlant" in dot and "TaskSpaceController" in dot
    if shutil.which("dot"):
        assert (tmp_path / "closed_loop.svg").read_text().lstrip().startswith("<?xml")


def test_animate_writes_a_self_contained_html(tmp_path):
    html = tmp_path / "a.html"
    assert main(["animate", "--duration", "1", "--html", str(html), "--out", str(tmp_path)]) == 0
    text = html.read_text()
    assert len(text) > 100_000 and "<html" in text.lower()


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--duration", "-2"], "expected a finite number > 0"),
    (["simulate", "--duration", "nan"], "expected a finite number > 0"),
    (["simulate", "--kp", "a,b"], "expected a number or comma-separated numbers"),
    (["simulate", "--kp", "1,2"], "Kp must be a scalar, a vector of p = 3 entries"),
    (["simulate", "--kd", "1,-2,3", "--duration", "1"], "Kd must be positive definite"),
    (["simulate", "--trajectory", "spiral"], "invalid choice: 'spiral'"),
    (["simulate", "--preset", "ur5"], "unknown robot 'ur5'"),
    (["simulate", "--integrator", "euler_forward", "--duration", "1"], "integrator"),
])
def test_bad_simulate_arguments(argv, message, tmp_path):
    proc = _Cli([*argv, "--no-progress", "--out", str(tmp_path)])
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and "--help" in proc.stderr
    _AssertOneErrorLine(proc.stderr, "simulate")


# ---- summary.json: units and files -----------------------------------------------------------


_NOT_QUANTITIES = {"coordinates", "units", "files"}


def _AssertSummaryHasUnitsAndFiles(summary, out, pioneer=True):
    """Every number has its unit in summary["units"] (one per coordinate for lists, whose
    coordinates are named in summary["coordinates"]), and "files" is every file in ``out``;
    with ``pioneer``, the paper robot's units and coordinates."""
    units, coordinates = summary["units"], summary["coordinates"]
    assert set(units) == set(summary) - _NOT_QUANTITIES
    for key, value in summary.items():
        if key in _NOT_QUANTITIES:
            continue
        if isinstance(value, list):
            assert isinstance(units[key], list) and len(units[key]) == len(value), key
            assert len(coordinates[key]) == len(value), key
        else:
            assert isinstance(units[key], str) and units[key], key
    listed = [Path(f) for f in summary["files"]]
    assert len(listed) == len(set(listed))
    assert {p.resolve() for p in listed} == {p.resolve() for p in Path(out).iterdir()}
    if not pioneer:
        return
    assert units["final_error"] == ["m", "m", "rad"]
    assert coordinates["final_error"] == ["x_E", "y_E", "phi_E"]
    assert units["peak_tau"] == ["N", "N m", "N m", "N m"]
    assert coordinates["peak_tau"] == ["tau_v", "tau_phidot", "tau_theta4dot",
                                          "tau_theta5dot"]
    assert units["peak_base_speed"] == "m/s" and units["peak_lambda"] == ["N"]
    assert units["min_manipulability"] == "m" and units["wall_time"] == "s"


def test_demo_writes_every_file_it_lists_and_a_latex_document(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    _AssertSummaryHasUnitsAndFiles(summary, out)
    names = {Path(f).name for f in summary["files"]}
    assert {"summary.json", "verification.json", "model.tex", "simulation.csv"} <= names
    printed = capsys.readouterr().out
    for f in summary["files"]:
        assert f"  {f}\n" in printed
    _AssertCompilingLatexDocument(out / "model.tex", tmp_path / "latex")


def _AssertCompilingLatexDocument(path, work):
    text = path.read_text()
    assert text.startswith("\\documentclass")
    assert "\\usepackage{amsmath}" in text
    assert text.count("\\begin{document}") == 1 and text.rstrip().endswith("\\end{document}")
    assert text.count("\\begin{equation*}") == text.count("\\end{equation*}") == 4
    pdflatex = shutil.which("pdflatex")
    if pdflatex is None:
        pytest.skip("pdflatex not installed (Debian: texlive-latex-base): structure checked only")
    work.mkdir()
    proc = subprocess.run([pdflatex, "-interaction=nonstopmode", "-halt-on-error",
                           "-output-directory", str(work), str(path)],
                          capture_output=True, text=True, timeout=120, cwd=work)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert (work / "model.pdf").stat().st_size > 10_000


# ---- outputs are checked before any work ---------------------------------------------------


@pytest.fixture
def no_work(monkeypatch):
    """Every command's expensive part fails the test if it is reached."""
    from mm_drake.cli import runs

    def Forbidden(*args, **kwargs):
        raise AssertionError("the command started working before checking its outputs")

    monkeypatch.setattr(runs, "SimulateScenario", Forbidden)
    monkeypatch.setattr(runs, "PreparedRun", Forbidden)
    monkeypatch.setattr("mm_drake.analysis.verification.RunChecks", Forbidden)


def _BadFolders(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return {
        "an existing file": (str(a_file), "is an existing file, not a folder"),
        "a folder below a file": ("/dev/null/x", "cannot create the folder (Not a directory)"),
        # sysfs refuses new entries even to root.
        "an unwritable place": ("/sys/mm_drake_out", "cannot create the folder"),
    }


@pytest.mark.parametrize("command", ["simulate", "demo", "diagram", "animate"])
@pytest.mark.parametrize("case", ["an existing file", "a folder below a file",
                                  "an unwritable place"])
def test_a_bad_out_folder_ends_at_once(command, case, tmp_path, capsys, no_work):
    path, message = _BadFolders(tmp_path)[case]
    if case == "an unwritable place" and not Path("/sys").is_dir():
        pytest.skip("no /sys here")
    assert main([command, "--out", path]) == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, command)
    assert f"--out {path!r}" in err and message in err


def test_an_unwritable_out_folder_ends_at_once(tmp_path, capsys, no_work):
    import os

    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders (the /sys case covers this)")
    folder = tmp_path / "read_only"
    folder.mkdir(mode=0o500)
    assert main(["simulate", "--out", str(folder)]) == 2
    assert "cannot write into the folder" in capsys.readouterr().err


def test_a_file_in_the_way_as_a_folder_ends_at_once(tmp_path, capsys, no_work):
    (tmp_path / "summary.json").mkdir()
    assert main(["simulate", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, "simulate")
    assert "summary.json' is a folder" in err


@pytest.mark.parametrize("html, message", [
    ("movie.mp4", "must end in .html or .htm"),
    ("/dev/null/a.html", "--html's folder '/dev/null' is an existing file"),
    ("a_folder.html", "is a folder; name a file"),
])
def test_a_bad_html_file_ends_at_once(html, message, tmp_path, capsys, no_work, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_folder.html").mkdir()
    assert main(["animate", "--html", html]) == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, "animate")
    assert message in err
    assert not (tmp_path / "out").exists()  # --out is not used (nor made) with --html


@pytest.mark.parametrize("name", ["../escape", "a/b", "", "  ", ".", "..", "/abs",
                                  "robot_sketch"])
def test_diagram_name_must_be_a_plain_stem(name, tmp_path, capsys, no_work):
    with pytest.raises(SystemExit) as info:
        main(["diagram", "--out", str(tmp_path / "d"), "--name", name])
    assert info.value.code == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, "diagram")
    assert "argument --name" in err
    assert not (tmp_path / "d").exists() and list(tmp_path.iterdir()) == []


def test_diagram_writes_only_inside_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["diagram", "--out", "d", "--name", "my.loop"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["d"]
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == sorted(
        ["my.loop.dot"] + (["my.loop.svg"] if shutil.which("dot") else [])
        + ["robot_sketch.svg", "robot_sketch.png"])


# ---- accuracy, budget, stiffness -------------------------------------------------------------


@pytest.mark.parametrize("accuracy", ["0", "-1e-6", "0.5", "1", "nan", "inf", "tight"])
def test_accuracy_must_be_a_relative_accuracy(accuracy, capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", f"--accuracy={accuracy}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, "simulate")
    assert "relative accuracy, a number in (0, 0.1]" in err and repr(accuracy) in err


def test_accuracy_and_budget_accept_their_range():
    from mm_drake.cli import BuildParser

    args = BuildParser().parse_args(["simulate", "--accuracy", "0.1", "--max-evaluations",
                                     "5e5"])
    assert args.accuracy == 0.1 and args.max_evaluations == 500_000
    for bad in ["0", "1.5", "-3", "many"]:
        with pytest.raises(SystemExit):
            BuildParser().parse_args(["simulate", "--max-evaluations", bad])


def test_stiff_gains_warn_then_stop_at_the_budget(tmp_path):
    """K_p = 1e6 over 2 s needs ~1.6 M derivative evaluations (83 s): one warning before the
    run, and the budget ends it with one error line."""
    start = time.perf_counter()
    proc = _Cli(["simulate", "--kp", "1e6", "--duration", "2", "--no-progress",
                 "--max-evaluations", "3000", "--out", str(tmp_path)])
    assert time.perf_counter() - start < 30
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    warning, error = proc.stderr.splitlines()
    assert warning.startswith("mm-drake simulate: warning: stiff gains: error modes up to "
                              "1e+03 rad/s (omega_n = 1e+03 rad/s, zeta = 0.002)")
    assert "over the budget --max-evaluations 3000" in warning
    assert error.startswith("mm-drake simulate: error: the simulation stopped at t = ")
    assert "over the budget --max-evaluations 3000" in error
    assert "raise --max-evaluations" in error
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_paper_gains_do_not_warn(tmp_path, capsys):
    assert main(["simulate", "--duration", "1", "--no-progress", "--no-figures", "--out",
                 str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""


def test_the_cost_model_says_which_runs_are_stiff():
    """``ScenarioEvaluationCost``, what the stiffness warning reads: the paper's run is not
    stiff, K_p = 1e6 over 2 s is (and over a small budget), a discrete controller has none."""
    from dataclasses import replace

    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.scenarios.cost import DEFAULT_MAX_EVALUATIONS, ScenarioEvaluationCost
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    model = PioneerCyton5Dof().model
    paper = PAPER_EXAMPLE
    cost = ScenarioEvaluationCost(model, paper)
    assert not cost.Stiff(DEFAULT_MAX_EVALUATIONS)
    assert cost.logged == 3.0 * paper.duration / paper.log_period
    stiff = ScenarioEvaluationCost(model, replace(paper, Kp=1e6, Kd=4.0, natural_frequency=None,
                                                  duration=2.0))
    assert stiff.Stiff(DEFAULT_MAX_EVALUATIONS) and stiff.estimate > 1e6
    assert f"{stiff.fastest_rate:.3g}" == "1e+03" and f"{stiff.damping_ratio:.2g}" == "0.002"
    assert ScenarioEvaluationCost(model, replace(paper, control_period=1e-3)) is None


def test_cost_estimate_is_within_a_factor_two_of_the_measured_cost():
    from mm_drake.control.gains import PredictedTaskEigenvalues
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.scenarios.cost import EstimateEvaluations
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE as C
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate

    model = PioneerCyton5Dof()
    for kp, kd, duration in [(4.0, 4.0, 20.0), (1e4, 4.0, 0.5), (1e4, 200.0, 0.5)]:
        closed_loop = BuildClosedLoop(model, C.MakeTrajectory(), kp, kd,
                                      null_space=C.null_space, log_period=C.log_period,
                                      null_space_damping=C.null_space_damping,
                                      manipulability_gain=C.manipulability_gain)
        used = Simulate(closed_loop, duration, q0=C.q0).stats["derivative_evaluations"]
        estimate = EstimateEvaluations(
            PredictedTaskEigenvalues(kp * np.eye(3), kd * np.eye(3)), duration, C.accuracy,
            C.log_period)
        assert 0.5 < estimate / used < 2.0, (kp, kd, duration, estimate, used)


# ---- help, version, pipes, interrupts ----------------------------------------------------------


def _HelpDefaults(command):
    """{option: the default its help text states}, from ``mm-drake <command> --help``."""
    proc = _Cli([command, "--help"], env_extra={"COLUMNS": "100"})
    assert proc.returncode == 0
    found = {}
    # One block per option: its line and the help lines below it.
    for block in re.split(r"\n(?=  -)", proc.stdout):
        option = re.match(r"\s*(?:-\w, )?(--[a-z-]+)", block)
        default = re.search(r"\(default:\s+([^\s,;)]+)", " ".join(block.split()))
        if option and default:
            found[option.group(1)] = default.group(1)
    return found


@pytest.mark.parametrize("command", ["simulate", "animate"])
def test_help_states_the_defaults_the_command_uses(command, monkeypatch, tmp_path):
    """The options stated "<the scenario's>" take the run's own values (the pioneer's: the
    paper's Figure 2, animate at most 10 s of it); the others their stated defaults."""
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    stated = _HelpDefaults(command)
    assert {"--duration", "--kp", "--kd", "--accuracy", "--integrator", "--max-evaluations",
            "--out", "--robot", "--trajectory", "--scenario", "--controller",
            "--control-period", "--scene"} <= set(stated)
    for option in ("--duration", "--kp", "--kd", "--accuracy", "--integrator", "--trajectory",
                   "--scenario", "--controller", "--control-period", "--scene"):
        assert stated[option].startswith("<"), (option, stated[option])
    used = {}

    def Capture(closed_loop, duration, **kwargs):
        used.update(kwargs, duration=duration, Kp=closed_loop.controller.Kp,
                    Kd=closed_loop.controller.Kd, trajectory=closed_loop.trajectory,
                    controller=closed_loop.controller_kind)
        raise ValueError("captured")

    monkeypatch.setattr("mm_drake.systems.closed_loop.Simulate", Capture)
    monkeypatch.chdir(tmp_path)
    assert main([command]) == 2
    paper = PAPER_EXAMPLE
    assert used["duration"] == (paper.duration if command == "simulate" else 10.0)
    assert used["accuracy"] == paper.accuracy and used["integrator"] == paper.integrator
    assert used["max_derivative_evaluations"] == int(stated["--max-evaluations"])
    kp, kd = paper.Gains()
    np.testing.assert_array_equal(used["Kp"], kp * np.eye(3))
    np.testing.assert_array_equal(used["Kd"], kd * np.eye(3))
    assert type(used["trajectory"]).__name__ == "Circle" and used["controller"] == "analytic"
    assert stated["--robot"] == "pioneer"
    assert (tmp_path / stated["--out"]).is_dir()


def test_every_stated_default_is_the_parsers_default():
    from mm_drake.cli import BuildParser

    parser = BuildParser()
    for command in ["verify", "demo", "simulate", "diagram", "animate"]:
        args = vars(parser.parse_args([command]))
        for option, text in _HelpDefaults(command).items():
            value = args[option[2:].replace("-", "_")]
            if value is None:  # a default made from other options, e.g. <out>/animation.html
                assert text.startswith("<"), (command, option, text)
                continue
            assert str(value) == text, (command, option)


def test_the_parser_records_the_options_given():
    """``explicit``: the options given on the command line, even at their default value; none
    by default, and only the given ones."""
    from mm_drake.cli import BuildParser

    parser = BuildParser()
    assert parser.parse_args(["simulate"]).explicit == frozenset()
    args = parser.parse_args(["simulate", "--scenario", "s.toml", "--duration", "20", "--kp",
                              "4", "--preset", "pioneer", "--kp", "5", "--out", "o"])
    assert args.explicit == {"scenario", "duration", "kp", "robot"}
    assert (args.duration, args.kp, args.kd, args.robot) == (20.0, 5.0, None, "pioneer")
    assert parser.parse_args(["animate", "--integrator", "x"]).explicit == {"integrator"}
    assert parser.parse_args(["simulate"]).explicit == frozenset()  # nothing left over


@pytest.mark.parametrize("options, expected", [
    ([], {"duration": 2.0, "accuracy": 1e-5, "integrator": "runge_kutta2", "Kp": 9.0,
          "Kd": 6.0}),
    # Given at the parser's default value: still given, so it replaces the file's.
    (["--duration", "20", "--accuracy", "1e-6", "--integrator", "runge_kutta3"],
     {"duration": 20.0, "accuracy": 1e-6, "integrator": "runge_kutta3", "Kp": 9.0, "Kd": 6.0}),
    # One gain: the other stays the file's.
    (["--kp", "4"], {"duration": 2.0, "Kp": 4.0, "Kd": 6.0, "natural_frequency": None}),
    (["--kd", "1,2,3"], {"Kp": 9.0, "Kd": (1.0, 2.0, 3.0)}),
])
def test_simulate_scenario_takes_only_the_options_given(tmp_path, monkeypatch, capsys, options,
                                                        expected):
    """simulate --scenario: the options given replace the file's fields, the others (at their
    defaults) do not. The run stops at MakeRobot, where the scenario is complete."""
    from mm_drake.scenarios.scenario import Scenario

    path = Scenario(duration=2.0, accuracy=1e-5, integrator="runge_kutta2", Kp=9.0,
                    Kd=6.0).Save(tmp_path / "s.toml")
    seen = []

    def Stop(scenario):
        seen.append(scenario)
        raise ValueError("stopped before the run")

    monkeypatch.setattr(Scenario, "MakeRobot", Stop)
    assert main(["simulate", "--scenario", str(path), "--no-progress", "--out",
                 str(tmp_path / "o"), *options]) == 2
    assert "stopped before the run" in capsys.readouterr().err
    (scenario,) = seen
    assert {name: getattr(scenario, name) for name in expected} == expected


def test_simulate_scenario_refuses_robot_and_trajectory_even_at_their_defaults(tmp_path,
                                                                               capsys):
    from mm_drake.scenarios.scenario import Scenario

    path = Scenario(duration=2.0).Save(tmp_path / "s.toml")
    for option, value in (("--robot", "pioneer"), ("--preset", "pioneer"),
                          ("--trajectory", "circle")):
        assert main(["simulate", "--scenario", str(path), option, value]) == 2
        err = capsys.readouterr().err
        _AssertOneErrorLine(err, "simulate")
        assert f"--{option.lstrip('-').replace('preset', 'robot')} cannot be combined with " \
               "--scenario" in err, err


@pytest.mark.parametrize("robot, module, name", [
    ("pioneer", "mm_drake.scenarios.paper_example", "PAPER_EXAMPLE"),
    ("pioneer_cyton_5dof", "mm_drake.scenarios.paper_example", "PAPER_EXAMPLE"),
    ("tiago", "mm_drake.scenarios.tiago_example", "TIAGO_EXAMPLE"),
])
def test_the_robots_own_runs_are_the_example_scenarios(robot, module, name):
    """simulate --robot pioneer|tiago runs the example's own Scenario value."""
    import importlib

    from mm_drake.scenarios.default import RobotScenario

    example = getattr(importlib.import_module(module), name)
    assert RobotScenario(robot) == example
    assert RobotScenario(robot, duration=3.0) == replace(example, duration=3.0)


def test_version():
    from importlib import metadata

    import tomllib

    import mm_drake

    proc = _Cli(["--version"])
    assert proc.returncode == 0 and proc.stdout == f"mm-drake {mm_drake.__version__}\n"
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    assert tomllib.loads(pyproject.read_text())["project"]["version"] == mm_drake.__version__
    try:
        assert metadata.version("mm_drake") == mm_drake.__version__
    except metadata.PackageNotFoundError:
        pass


@pytest.mark.parametrize("argv", [
    ["verify", "--quick"],
    ["simulate", "--no-progress", "--no-figures", "--duration", "0.5"],
    ["--help"],
])
def test_a_closed_pipe_ends_quietly(argv, tmp_path):
    """`mm-drake verify | head -1`: the reader is gone before the command prints."""
    out = ["--out", str(tmp_path)] if argv[0] == "simulate" else []
    proc = subprocess.Popen([sys.executable, "-m", "mm_drake.cli", *argv, *out],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    proc.stdout.close()  # before anything is written: every write meets a closed pipe
    stderr = proc.stderr.read().decode()
    # Status 1 as Python's documentation of SIGPIPE does it (argparse's --help ignores write
    # errors itself and exits 0).
    assert proc.wait(timeout=120) == (0 if argv == ["--help"] else 1)
    assert stderr == "", stderr


def test_a_real_head_sees_the_first_line(tmp_path):
    proc = subprocess.run(f"{shlex.quote(sys.executable)} -m mm_drake.cli verify --quick "
                          "| head -1", shell=True, capture_output=True, text=True, timeout=120,
                          cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.stdout.count("\n") == 1 and proc.stderr == ""


def test_an_interrupt_is_one_line(monkeypatch, capsys):
    from mm_drake import cli

    def Interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "verify", Interrupted)
    assert main(["verify"]) == 130
    assert capsys.readouterr().err == "mm-drake verify: interrupted\n"


def test_an_os_error_while_writing_is_one_line(monkeypatch, capsys, tmp_path):
    from mm_drake import cli

    def DiskFull(args):
        raise OSError(28, "No space left on device", str(tmp_path / "summary.json"))

    monkeypatch.setitem(cli.COMMANDS, "simulate", DiskFull)
    assert main(["simulate"]) == 2
    err = capsys.readouterr().err
    _AssertOneErrorLine(err, "simulate")
    assert f"No space left on device: {tmp_path / 'summary.json'}" in err


def test_latex_document_escapes_the_model_name_and_compiles(tmp_path):
    from mm_drake.analysis.printing import ModelLatexDocument
    from mm_drake.robots import PioneerCyton5Dof

    model = PioneerCyton5Dof(task="position_xy").model
    model.name = "R&D_robot #1 (50% {test})"
    path = tmp_path / "model.tex"
    path.write_text(ModelLatexDocument(model))
    assert r"\title{R\&D\_robot \#1 (50\% \{test\})}" in path.read_text()
    _AssertCompilingLatexDocument(path, tmp_path / "latex")


# ---- --robot: presets and robot files ------------------------------------------------------------
def test_robot_argument_maps_presets_and_robot_files(tmp_path):
    from cartbot import CartbotUrdf

    from mm_drake.cli import BuildParser
    from mm_drake.robots import MakeRobot, PioneerCyton5Dof, UrdfRobot

    assert BuildParser().parse_args(["verify", "--preset", "tiago"]).robot == "tiago"
    assert BuildParser().parse_args(["simulate", "--robot", "x.toml"]).robot == "x.toml"
    assert BuildParser().parse_args(["verify"]).robot == "pioneer"
    pioneer = MakeRobot("pioneer", convention="modified")
    assert isinstance(pioneer, PioneerCyton5Dof) and pioneer.convention == "modified"
    assert MakeRobot("pioneer_cyton_5dof").model.task.name == "planar_pose"
    tiago = MakeRobot("tiago")
    assert isinstance(tiago, UrdfRobot) and tiago.name == "TIAGo"
    assert tiago.model.task.name == "pose_so3"
    assert MakeRobot("tiago", task="position").model.task.name == "position"
    (tmp_path / "cartbot.urdf").write_text(CartbotUrdf())
    robot_file = tmp_path / "cartbot.toml"
    robot_file.write_text('urdf = "cartbot.urdf"\nbase = "differential_drive"\n'
                          'end_effector = "tool_link"\ntask = "position"\n')
    assert MakeRobot(str(robot_file)).model.position_names()[3:] == ("shoulder", "elbow",
                                                                      "wrist")


def test_verify_a_robot_file(tmp_path, capsys):
    from cartbot import CartbotUrdf

    (tmp_path / "cartbot.urdf").write_text(CartbotUrdf())
    robot_file = tmp_path / "cartbot.toml"
    robot_file.write_text('urdf = "cartbot.urdf"\nbase = "differential_drive"\n'
                          'end_effector = "tool_link"\ntask = "position"\n'
                          'wheel_joints = ["wheel_left_joint", "wheel_right_joint"]\n')
    assert main(["verify", "--robot", str(robot_file), "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True and "cartbot" in out["model"]
    assert any("MultibodyPlant" in c["name"] for c in out["checks"])


def test_simulate_runs_a_robot_file_without_a_scenario_by_default(tmp_path, capsys):
    """A robot file has no scenario of its own: it gets the default run (its task "position":
    a move of 0.1 m along x and y from where it starts), which starts on its trajectory."""
    from cartbot import CartbotUrdf

    (tmp_path / "cartbot.urdf").write_text(CartbotUrdf())
    robot_file = tmp_path / "cartbot.toml"
    robot_file.write_text('urdf = "cartbot.urdf"\nbase = "differential_drive"\n'
                          'end_effector = "tool_link"\ntask = "position"\n')
    out = tmp_path / "o"
    assert main(["simulate", "--robot", str(robot_file), "--duration", "2", "--no-progress",
                 "--no-figures", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "the default run for a robot without a scenario of its own" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coordinates"]["final_error"] == ["x_E", "y_E", "z_E"]
    assert max(map(abs, summary["initial_error"])) < 1e-15
    assert summary["duration"] == pytest.approx(2.0)


def test_verify_tiago_with_its_closed_loop(capsys):
    assert main(["verify", "--robot", "tiago", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True and "TIAGo" in out["model"]
    names = [c["name"] for c in out["checks"]]
    assert any("closed loop = analytic eq. 10" in n for n in names)
    assert any("joints inside their limits" in n for n in names)
    assert any("energy conserved (KE + V)" in n for n in names)


@pytest.mark.parametrize("argv, message", [
    (["verify", "--robot", "nope"], "unknown robot 'nope': not a preset"),
    (["verify", "--robot", "missing.toml"], "robot file 'missing.toml' does not exist"),
    (["verify", "--robot", "tiago", "--convention", "modified"],
     "--convention is the DH convention of the pioneer's table"),
    (["animate", "--robot", "tiago", "--trajectory", "lemniscate"],
     "--trajectory lemniscate is the pioneer's figure-eight"),
])
def test_bad_robot_arguments(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "--help" in err
