"""The run of ``simulate``, ``animate``, ``diagram`` and ``teleop``: always a
:class:`~mm_drake.scenarios.scenario.Scenario` (a scenario file's or the robot's,
``mm_drake.scenarios.default.RobotScenario``) with the options given replacing its fields
(:func:`PreparedRun`); simulated with a progress bar and the evaluation budget, a warning
first if the gains make it stiff (:func:`SimulateScenario`, ``mm_drake.scenarios.cost``);
its logs, figures and summary written (:func:`WriteSimulation`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from mm_drake.cli.arguments import CommandError, LoadScenarioFile
from mm_drake.files import JsonText

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mm_drake.robots.robot import Robot
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.systems.closed_loop import ClosedLoop, SimulationResult

#: ``animate``'s longest default duration [s]: the scenario's, at most this (half the Figure 2
#: lap: enough to watch; the HTML grows with it).
ANIMATE_DEFAULT_DURATION = 10.0


class CommandRun:
    """What ``simulate``, ``animate`` and ``diagram`` run: the scenario with the options given
    applied, what it is in words (``origin``), the robot if made already, the scene file the
    animation draws (the scenario's, also when ``--controller analytic`` leaves it unused) and
    notes printed before the run."""

    def __init__(self, scenario: Scenario, origin: str, robot: Robot | None = None,
                 drawn_scene: str | None = None, notes: Sequence[str] = ()) -> None:
        self.scenario = scenario
        self.origin = origin
        self.robot = robot
        self.drawn_scene = drawn_scene
        self.notes = list(notes)

    def Robot(self) -> Robot:
        """The scenario's robot, made once."""
        if self.robot is None:
            self.robot = self.scenario.MakeRobot()
        return self.robot


_PIONEER_NAMES = ("pioneer", "pioneer_cyton_5dof")


def _BaseRun(args) -> CommandRun:
    """The run of ``--scenario`` or of ``--robot`` (``mm_drake.scenarios.default.RobotScenario``;
    with ``--trajectory lemniscate`` the pioneer's figure-eight)."""
    scenario = LoadScenarioFile(args)
    if scenario is not None:
        return CommandRun(scenario, f"the scenario file {args.scenario}")
    trajectory = getattr(args, "trajectory", None)
    if trajectory == "lemniscate":
        if args.robot not in _PIONEER_NAMES:
            raise ValueError(f"--trajectory lemniscate is the pioneer's figure-eight (a planar "
                             f"pose path); the run of --robot {args.robot} is its own (leave "
                             "--trajectory out, or describe another path in a --scenario file)")
        from mm_drake.scenarios.paper_example import PaperLemniscateScenario

        return CommandRun(PaperLemniscateScenario(),
                          "the paper's robot, gains and options on a figure-eight "
                          "(mm_drake.scenarios.paper_example.PaperLemniscateScenario)")
    from mm_drake.robots import MakeRobot
    from mm_drake.scenarios.default import RobotScenario, ScenarioOrigin

    robot = MakeRobot(args.robot)
    return CommandRun(RobotScenario(args.robot, robot), ScenarioOrigin(args.robot), robot)


#: The options that replace a scenario's fields when given: option -> field.
_SCENARIO_OVERRIDES = {"duration": "duration", "accuracy": "accuracy",
                       "integrator": "integrator", "kp": "Kp", "kd": "Kd",
                       "control_period": "control_period"}


def _ApplyOptions(run: CommandRun, args, command: str) -> CommandRun:
    """``run`` with the options given on the command line replacing its scenario's fields (the
    others stay the scenario's); ``--controller analytic`` on a QP scenario drops its QP
    options and scene from the controller (noted); ``--scene`` needs the QP."""
    scenario = run.scenario
    explicit = getattr(args, "explicit", frozenset())
    changes = {field: getattr(args, dest) for dest, field in _SCENARIO_OVERRIDES.items()
               if dest in explicit and hasattr(args, dest)}
    if ("Kp" in changes) != ("Kd" in changes):
        Kp, Kd = scenario.Gains()
        changes.setdefault("Kp", Kp)
        changes.setdefault("Kd", Kd)
    if "Kp" in changes:
        changes["natural_frequency"] = None
    if command == "animate" and "duration" not in changes:
        changes["duration"] = min(scenario.duration, ANIMATE_DEFAULT_DURATION)
    drawn_scene = scenario.scene
    controller = getattr(args, "controller", None)
    if controller is not None:
        changes["controller"] = controller
        if controller == "analytic" and scenario.controller == "qp":
            if scenario.qp or scenario.scene is not None:
                run.notes.append("--controller analytic: the scenario's QP options and scene "
                                 "are not used by the analytic law (animate still draws the "
                                 "scene)")
            changes.update(qp={}, scene=None)
    scene = getattr(args, "scene", None)
    if scene is not None:
        if changes.get("controller", scenario.controller) != "qp":
            raise ValueError(f"--scene {scene}: the obstacles are kept by the QP controller; "
                             "add --controller qp (the analytic law of eqs. 9-11 keeps no "
                             "distance)")
        path = Path(scene).expanduser()
        if not path.is_file():
            raise ValueError(f"--scene {scene!r}: no such scene file")
        changes["scene"] = drawn_scene = str(path.resolve())
    if changes:
        scenario = replace(scenario, **changes)
    if scenario.log_period is None:
        raise ValueError(f"{run.origin}: {command} writes logs and figures; its log_period must "
                         "be a number of seconds, not none")
    run.scenario, run.drawn_scene = scenario, drawn_scene
    return run


def ControllerWords(scenario: Scenario) -> str:
    """The scenario's controller in words (the QP, the sampled or the continuous law)."""
    if scenario.controller == "qp":
        period = scenario.QpOptions().period
        return f"the whole-body QP at {period * 1e3:g} ms"
    if scenario.control_period is not None:
        return f"the analytic law (eqs. 9-11) sampled at {scenario.control_period * 1e3:g} ms"
    return "the analytic law (eqs. 9-11, continuous)"


def _PrintRunHeader(run: CommandRun, robot, command: str):
    s = run.scenario
    print(f"{robot.name}: {run.origin}; {s.duration:g} s under {ControllerWords(s)}")
    for note in run.notes:
        print(f"mm-drake {command}: note: {note}", file=sys.stderr)


def _WarnIfStiff(command, model, scenario, max_evaluations):
    """One line on stderr when the gains, not the duration, would set the simulation's cost of
    a continuous law (``mm_drake.scenarios.cost``): error modes far faster than the logs
    resolve, many more evaluations than the 100 Hz logs alone need, or more than the budget."""
    from mm_drake.scenarios.cost import ScenarioEvaluationCost

    cost = ScenarioEvaluationCost(model, scenario)
    if cost is None or not cost.Stiff(max_evaluations):
        return False  # a discrete controller: the integrator stops at every update anyway
    over = (f", over the budget --max-evaluations {max_evaluations}"
            if cost.estimate > max_evaluations else "")
    print(f"mm-drake {command}: warning: stiff gains: error modes up to "
          f"{cost.fastest_rate:.3g} rad/s (omega_n = {cost.natural_frequency:.3g} rad/s, zeta = "
          f"{cost.damping_ratio:.2g}) need roughly {cost.estimate:.1e} derivative evaluations for "
          f"{cost.duration:g} s{over} ({cost.duration:g} s logged at {1 / cost.log_period:g} Hz "
          f"alone need ~{cost.logged:.0e})", file=sys.stderr)
    return True


def PreparedRun(command: str, args: argparse.Namespace) -> CommandRun:
    """The run ``command`` makes of its options (checked, before any simulation)."""
    return _ApplyOptions(_BaseRun(args), args, command)


def SimulateScenario(command: str, args: argparse.Namespace,
                     progress_bar: bool) -> tuple[CommandRun, ClosedLoop, SimulationResult]:
    """Builds and simulates the run of ``args``: (the run, its closed loop, the result)."""
    run = PreparedRun(command, args)
    scenario = run.scenario
    robot = run.Robot()
    closed_loop = scenario.Build(robot)
    _PrintRunHeader(run, robot, command)
    _WarnIfStiff(command, robot.model, scenario, args.max_evaluations)
    result = SimulateWithProgress(closed_loop, scenario, progress_bar, args.max_evaluations)
    return run, closed_loop, result


def SimulateWithProgress(closed_loop: ClosedLoop, scenario: Scenario, progress_bar: bool,
                         max_evaluations: int) -> SimulationResult:
    """``scenario.RunClosedLoop`` (its duration, start, integrator, accuracy and limits) with a
    progress bar and the evaluation budget (over it: one line saying how far the run got)."""
    from mm_drake.systems.closed_loop import SimulationBudgetError

    bar = None
    callback = None
    if progress_bar:
        from tqdm import tqdm

        bar = tqdm(total=scenario.duration, unit="s sim", desc="simulating",
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]")

        def callback(t, duration):
            if t - bar.n >= 0.05 or t >= duration:
                bar.update(t - bar.n)
    try:
        return scenario.RunClosedLoop(closed_loop, progress=callback,
                                      max_derivative_evaluations=max_evaluations)
    except SimulationBudgetError as err:
        discrete = closed_loop.control_period is not None
        why = (f"the controller updates every {closed_loop.control_period:g} s, and the "
               "integrator stops at each update: shorten --duration or raise --max-evaluations"
               if discrete else
               "large gains make the closed loop stiff: lower --kp/--kd, loosen --accuracy, "
               "shorten --duration, or raise --max-evaluations")
        raise CommandError(
            f"the simulation stopped at t = {err.time:.4g} s of {err.duration:g} s after "
            f"{err.derivative_evaluations} derivative evaluations ({err.wall_time:.1f} s), "
            f"over the budget --max-evaluations {max_evaluations}; {why}") from None
    finally:
        if bar is not None:
            bar.close()


#: Files ``_WriteSimulation`` writes besides the figures.
SIMULATION_FILES = ("simulation.npz", "simulation.csv", "summary.json")


def WriteSimulation(closed_loop: ClosedLoop, result: SimulationResult, out: Path, figures: bool,
                    extra_files: Sequence[Path] = ()) -> dict:
    """Logs, figures and summary.json (whose "files" lists every file written, itself and
    ``extra_files`` included)."""
    from mm_drake.scenarios.example_run import WriteRunFiles
    from mm_drake.systems.run_metrics import Summarize

    files = WriteRunFiles(closed_loop, result, out, "simulation", figures=figures)
    summary = Summarize(result, closed_loop.model, closed_loop.robot)
    summary_path = out / "summary.json"
    summary["files"] = [str(f) for f in [*extra_files, *files, summary_path]]
    summary_path.write_text(JsonText(summary, indent=2) + "\n")
    return summary


def FigureNames() -> list[str]:
    """The file names of the figures a run writes (``simulate``, ``demo``)."""
    from mm_drake.analysis.plots import FIGURE_FORMATS, FIGURE_STEMS

    return [f"{stem}.{fmt}" for stem in (*FIGURE_STEMS, "joint_limits")
            for fmt in FIGURE_FORMATS]
