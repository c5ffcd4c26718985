"""The ``mm-drake`` command line.

Subcommands:

- ``demo``: the paper's example end to end (the README's main job): prints the model and the
  verification table, then simulates the Figure 2 scenario and writes its figures and logs.
- ``simulate``: one closed-loop run, always a :class:`~mm_drake.scenarios.scenario.Scenario`:
  a scenario file (``--scenario FILE``) or the robot's run (``--robot PRESET|FILE``,
  :func:`mm_drake.scenarios.default.RobotScenario`: the pioneer's Figure 2, tiago's 6-D
  circle, and for every other robot the default run placed at its start pose); the options
  given (duration, gains, integrator, controller, scene) replace the scenario's fields; a
  progress bar; figures, logs (``.npz``, CSV) and a JSON summary.
- ``verify``: every model check of a robot (``--robot``, or the robot of ``--scenario FILE``)
  as a table (``--json`` for machines); exit status 1 if any check fails.
- ``diagram``: the closed-loop system diagram of the same run, from the real ``Diagram``, as
  ``.dot`` (and ``.svg`` where Graphviz's ``dot`` is installed), and the robot's kinematic
  sketch.
- ``animate``: the same run recorded in Meshcat (the robot's meshes and, with a scene, its
  obstacles), saved as one self-contained HTML file.
- ``compare-physics``: the wheel-level ideal model against its contact twin (Drake's contact
  simulation, ``mm_drake.contact``) on a circle driven from rest, or on a scenario file's run:
  comparison figures and a JSON summary (prediction error, slip, λ against the contact forces,
  odometry drift, the friction budget, the cost).
- ``teleop``: the robot driven from the browser in real time (``mm_drake.teleop``): a live
  Meshcat page whose sliders move the end effector's target, the whole-body QP by default;
  the session saved as a run with the scenario file that replays it.
- ``campaign``: a Monte Carlo campaign file (``mm_drake.campaigns``) on one core, local worker
  processes or a Dask cluster, with a progress bar; resumable; a report with figures.
- ``plan``: a trajectory found by optimization (``mm_drake.planning``) for a planning problem (a
  name, a problem file: ``mm_drake.scenarios.planning_problem``) or a plan file already made:
  the solver's report, ``plan.toml``, figures of the plan against its limits, a Meshcat
  recording, and with ``--track`` the plan run through a controller (a scenario whose
  trajectory is the plan, ``track/scenario.yaml``).

Every error (a bad option, an output that cannot be written, a simulation over its budget) is
one line on stderr, ``mm-drake <command>: error: ...``, with exit status 2; every warning one
line, ``mm-drake <command>: warning: ...``; outputs are checked before any work starts. A closed
pipe (``mm-drake verify | head -1``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from mm_drake.files import JsonText
from mm_drake.scenarios.cost import DEFAULT_MAX_EVALUATIONS

__all__ = ["main", "BuildParser", "COMMANDS", "COMPARE_PHYSICS_FRICTION_SAFETY",
           "COMPARE_PHYSICS_MAX_WALL_TIME"]

#: ``animate``'s longest default duration [s]: the scenario's, at most this (half the Figure 2
#: lap: enough to watch; the HTML grows with it).
ANIMATE_DEFAULT_DURATION = 10.0
#: The loosest ``--accuracy``: Drake's integrators never use a looser one (they clamp a larger
#: target accuracy to 0.1), and at 10 % error the figures would show the integrator, not the
#: closed loop.
LOOSEST_ACCURACY = 0.1
#: compare-physics' default ``--max-wall-time`` [s], for each of its two runs: over ten times
#: what the slowest default comparison takes (TIAGo's 10 s at a 1 ms step, under the QP too),
#: so that a run the options make absurd (``--speed 100``) ends with one line instead of
#: running for hours.
COMPARE_PHYSICS_MAX_WALL_TIME = 300.0
#: The fraction of ``--mu`` the QP's friction budget uses in compare-physics
#: (``FrictionBudget.safety``): the budget rests on the static wheel loads (within 0.05 % of the
#: twin's at rest), and the loads shift while the base accelerates; 0.9 kept the twin's wheels
#: rolling past the budget in the friction tests (tests/test_qp_friction.py).
COMPARE_PHYSICS_FRICTION_SAFETY = 0.9
#: The kinematic sketch's file stem in ``diagram``'s output folder.
_SKETCH_STEM = "robot_sketch"


class _CommandError(Exception):
    """A user-facing error of a subcommand: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line with a hint to ``--help`` (no usage block, no
    traceback)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {_OneLine(message)} "
                     f"(run '{self.prog} --help' for the options)\n")


def _OneLine(message) -> str:
    return " ".join(str(message).split())


def _Presets():
    from mm_drake.robots import PRESETS

    return PRESETS


def _Version() -> str:
    from mm_drake import __version__

    return __version__


# ---- argument types ------------------------------------------------------------------------


def _PositiveFloat(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0; got {text!r}")
    return value


def _RelativeAccuracy(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (0.0 < value <= LOOSEST_ACCURACY):
        raise argparse.ArgumentTypeError(
            f"expected the integrator's relative accuracy, a number in (0, {LOOSEST_ACCURACY:g}]"
            f" (e.g. 1e-6; looser than {LOOSEST_ACCURACY:g} is not used by Drake's "
            f"integrators); got {text!r}")
    return value


def _PositiveCount(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1 and value == int(value)):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 (e.g. 500000 or 5e5); "
                                         f"got {text!r}")
    return int(value)


def _Gains(text):
    """A gain: one number (times I) or p comma-separated numbers (a diagonal)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or comma-separated numbers, e.g. 4 or 4,4,9; got {text!r}"
        ) from None
    return values[0] if len(values) == 1 else values


def _Port(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number in [0, 65535] (0: any free "
                                         f"port); got {text!r}")
    return value


def _NonNegativeFloat(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (0.0 <= value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0; got {text!r}")
    return value


def _Friction(text):
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (0.0 <= value <= 1.9):
        raise argparse.ArgumentTypeError(f"expected a friction coefficient in [0, 1.9]; got "
                                         f"{text!r}")
    return value


def _FileStem(text):
    """A plain file name without folders (``diagram --name``)."""
    separators = {"/", "\\", os.sep} | ({os.altsep} if os.altsep else set())
    if (not text.strip() or text in (".", "..") or any(s in text for s in separators)
            or "\0" in text):
        raise argparse.ArgumentTypeError(
            f"expected a plain file name without folders or '..', e.g. closed_loop (the files "
            f"go into --out); got {text!r}")
    if text == _SKETCH_STEM:
        raise argparse.ArgumentTypeError(
            f"{text!r} is the kinematic sketch's name ({_SKETCH_STEM}.svg is written too); "
            "choose another")
    return text


# ---- the parser ----------------------------------------------------------------------------


class _StoreExplicit(argparse.Action):
    """argparse's ``store`` that also adds the option's destination to the namespace's
    ``explicit``, the frozenset of the options given on the command line (not defaulted, even
    if given their default value): only those replace a scenario's fields, and those a
    scenario file names itself (the robot, the trajectory) are refused beside it. Each parser
    that has such an option starts ``explicit`` empty (``set_defaults``)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        given = frozenset(getattr(namespace, "explicit", ()))
        namespace.explicit = given | {self.dest}


_ROBOT_HELP = ("a robot preset (pioneer = pioneer_cyton_5dof, tiago, ridgeback_ur5, pr2, "
               "tiago_pro) or a robot file (.toml, .yaml) naming a URDF")


def _AddRobotArgument(p, scenario_help, robot_help=_ROBOT_HELP):
    p.set_defaults(explicit=frozenset())
    p.add_argument("--robot", "--preset", dest="robot", default="pioneer",
                   help=f"{robot_help} (default: %(default)s)", action=_StoreExplicit)
    p.add_argument("--scenario", default=None, metavar="FILE", help=scenario_help,
                   action=_StoreExplicit)


_SCENARIO_HELP = (
    "run the scenario file FILE (.toml, .yaml; e.g. a campaign's worst run) instead of the "
    "robot's run; the options given (--duration, --kp, --kd, --accuracy, --integrator, "
    "--controller, --control-period, --scene) replace its fields (default: <the robot's run: "
    "the pioneer's Figure 2, tiago's 6-D circle, for any other robot the default run of "
    "mm_drake/scenarios/default.py>)")


def _AddModelArguments(p):
    _AddRobotArgument(p, "check the robot of the scenario file FILE (its robot and "
                         "robot_options) (default: <--robot>)")
    p.add_argument("--task", default=None,
                   help="task posture, e.g. planar_pose, position_xy, position, pose (default: "
                        "<the robot's own>: planar_pose for the pioneer, pose_so3 for the "
                        "others)")
    p.add_argument("--convention", default=None, choices=["standard", "modified"],
                   help="DH convention of the pioneer's table (default: <standard> for the "
                        "pioneer; other robots have none)")


#: What compare-physics needs the wheel level for, first in the refusal of a robot without one
#: (``mm_drake.robots.MakeWheelLevelRobot``).
_WHEEL_LEVEL_PURPOSE = ("compare-physics runs the robot at the wheel level (its wheels' angles in "
                        "q, a contact twin rolling them on a floor)")


def _CheckConvention(spec, convention):
    """``--convention`` is the pioneer's alone."""
    from mm_drake.robots import PioneerCyton5Dof

    if convention is not None and _Presets().get(spec) is not PioneerCyton5Dof:
        raise ValueError(f"--convention is the DH convention of the pioneer's table; the "
                         f"robot {spec!r} has none")


_TRAJECTORIES = ("circle", "lemniscate")


def _AddControllerArguments(p, compare=False, animate=False, default=None):
    keeps = ("the robot's effort, speed and joint limits and the friction budget of --mu" if
             compare else "the robot's effort, speed and joint limits and a scene's distances")
    sampled = default is not None  # teleop: always a sampled controller
    if default is None:
        default = ("analytic, or the scenario file's" if compare else
                   "the scenario's, analytic for the robots' own and default runs")
    p.add_argument("--controller", default=None, choices=["analytic", "qp"],
                   help=f"the controller: analytic (eqs. 9-11) or qp (the whole-body QP that "
                        f"keeps {keeps}) (default: <{default}>)", action=_StoreExplicit)
    p.add_argument("--control-period", type=_PositiveFloat, default=None,
                   help="the controller's period in s: the QP's (1 ms by default"
                        + (", compare-physics: the twin's --time-step" if compare else "")
                        + "), or the analytic law sampled at it (default: <the scenario's>, "
                        + ("1 ms)" if sampled else "the continuous law)"), action=_StoreExplicit)
    p.add_argument("--scene", default=None, metavar="FILE",
                   help="a scene file (.toml, .yaml: mm_drake.scene) whose obstacles the QP "
                        "keeps its distance from (needs --controller qp or a QP scenario)"
                        + ("; real collision geometry in the twin" if compare else
                           "; drawn in the animation" if animate else "")
                        + " (default: <the scenario's>, none)",
                   action=_StoreExplicit)


def _AddSimulationArguments(p, animate: bool):
    _AddRobotArgument(p, _SCENARIO_HELP)
    duration = ("the scenario's, at most 10: half the Figure 2 lap" if animate else
                "the scenario's: 20 for the pioneer, tiago and the default run")
    p.add_argument("--trajectory", default=None, choices=_TRAJECTORIES,
                   help="desired end-effector path (default: <the robot's run>; lemniscate: "
                        "the pioneer's figure-eight, PaperExampleConfig.AsLemniscateScenario)",
                   action=_StoreExplicit)
    p.add_argument("--duration", type=_PositiveFloat, default=None,
                   help=f"simulated time in s (default: <{duration}>)", action=_StoreExplicit)
    p.add_argument("--kp", type=_Gains, default=None,
                   help="K_p: a number (times I) or p comma-separated numbers (a diagonal) "
                        "(default: <the scenario's>: 4 = omega_n^2 with omega_n = 2 rad/s for "
                        "the robots' runs)", action=_StoreExplicit)
    p.add_argument("--kd", type=_Gains, default=None,
                   help="K_d: a number or p comma-separated numbers (default: <the "
                        "scenario's>: 4 = 2 omega_n, critically damped, for the robots' runs)",
                   action=_StoreExplicit)
    p.add_argument("--accuracy", type=_RelativeAccuracy, default=None,
                   help="the integrator's relative target accuracy, in (0, "
                        f"{LOOSEST_ACCURACY:g}] (default: <the scenario's>: 1e-6)",
                   action=_StoreExplicit)
    p.add_argument("--integrator", default=None,
                   help="Drake integration scheme (default: <the scenario's>: runge_kutta3)",
                   action=_StoreExplicit)
    p.add_argument("--max-evaluations", type=_PositiveCount, default=DEFAULT_MAX_EVALUATIONS,
                   help="stop with an error after this many derivative evaluations, so that "
                        "a stiff closed loop (large gains) cannot run on for minutes "
                        "(default: %(default)s, 75 times the Figure 2 run)")
    _AddControllerArguments(p, animate=animate)
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")


def BuildParser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mm-drake", description=(
        "Wheeled mobile manipulators as stationary manipulators with nonholonomic joints."))
    parser.add_argument("--version", action="version", version=f"mm-drake {_Version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("verify", help="run every model check and print a table")
    _AddModelArguments(p)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--quick", action="store_true", help="fewer random samples per check")

    p = sub.add_parser("demo", help="the paper's example end to end (model, checks, figures)")
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="fewer samples, and 5 s of simulation instead of the scenario's 20 s")

    p = sub.add_parser("simulate", help="simulate the closed loop and write figures and logs")
    _AddSimulationArguments(p, animate=False)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="write only the logs and summary")

    p = sub.add_parser("diagram", help="write the closed-loop system diagram (.dot, .svg) and "
                                       "the robot's kinematic sketch (Figure 1)")
    _AddRobotArgument(p, "draw the closed loop of the scenario file FILE (default: <the robot's "
                         "run>)")
    _AddControllerArguments(p)
    p.add_argument("--out", default="diagrams", help="output folder (default: %(default)s)")
    p.add_argument("--name", type=_FileStem, default="closed_loop",
                   help="file stem of the diagram, a plain name (default: %(default)s)")

    p = sub.add_parser("animate", help="record the closed loop in Meshcat as one HTML file")
    _AddSimulationArguments(p, animate=True)
    p.add_argument("--html", default=None,
                   help="the HTML file (default: <out>/animation.html)")

    p = sub.add_parser("compare-physics",
                       help="the ideal nonholonomic model against Drake's contact physics")
    _AddRobotArgument(p, "compare on the run of the scenario file FILE (its robot at the wheel "
                         "level, its trajectory, start, gains and controller; --duration, "
                         "--kp, --kd and the controller options given replace its fields) "
                         "instead of the circle driven from rest (default: <the circle>)",
                      robot_help="a robot with a wheel-level model, run at the wheel level: the "
                                 "presets pioneer (= pioneer_cyton_5dof) and tiago, or a robot "
                                 "file (.toml, .yaml) of a differential drive with its "
                                 "wheel_joints")
    p.add_argument("--mu", type=_Friction, default=1.0,
                   help="Coulomb friction between the wheels and the floor; with --controller "
                        f"qp, also the QP's friction budget, {COMPARE_PHYSICS_FRICTION_SAFETY:g}"
                        " of it (default: %(default)s)")
    p.add_argument("--speed", type=_NonNegativeFloat, default=0.3,
                   help="the end effector's speed on the circle, m/s (default: %(default)s)",
                   action=_StoreExplicit)
    p.add_argument("--radius", type=_PositiveFloat, default=None,
                   help="the circle's radius, m (default: <1 for the pioneer and the other "
                        "robots, 1.5 for tiago>)", action=_StoreExplicit)
    p.add_argument("--ramp-time", type=_PositiveFloat, default=3.0,
                   help="time to reach the speed from rest, s (default: %(default)s)",
                   action=_StoreExplicit)
    p.add_argument("--duration", type=_PositiveFloat, default=10.0,
                   help="simulated time, s (default: %(default)s; with --scenario the file's)",
                   action=_StoreExplicit)
    p.add_argument("--time-step", type=_PositiveFloat, default=1e-3,
                   help="the contact plant's step, s (default: %(default)s)")
    p.add_argument("--approximation", default="sap", choices=["sap", "lagged", "similar"],
                   help="Drake's discrete contact approximation (default: %(default)s)")
    p.add_argument("--kp", type=_PositiveFloat, default=4.0,
                   help="K_p (times I) (default: %(default)s; with --scenario the file's)",
                   action=_StoreExplicit)
    p.add_argument("--kd", type=_PositiveFloat, default=4.0,
                   help="K_d (times I) (default: %(default)s; with --scenario the file's)",
                   action=_StoreExplicit)
    p.add_argument("--limits", action="store_true",
                   help="the controller respects the actuator limits of the description")
    _AddControllerArguments(p, compare=True)
    p.add_argument("--max-wall-time", type=_PositiveFloat, default=COMPARE_PHYSICS_MAX_WALL_TIME,
                   help="stop with an error when either run (the ideal model's, the twin's) "
                        "takes longer than this, s of wall-clock time (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.add_argument("--animation", action="store_true",
                   help="also write physics_animation.html: both robots side by side in "
                        "Meshcat")
    p.add_argument("--out", default="out/compare_physics",
                   help="output folder (default: %(default)s)")

    p = sub.add_parser("teleop", help="drive the robot from the browser, in real time (a live "
                                      "Meshcat page), and save the session as a replayable run")
    _AddRobotArgument(p, "start from the scenario file FILE: its robot, start, gains, controller "
                         "and scene (its trajectory is not used; the options given replace its "
                         "fields) (default: <the robot's run's start and gains>)")
    p.add_argument("--kp", type=_Gains, default=None,
                   help="K_p: a number (times I) or p comma-separated numbers (default: <the "
                        "scenario's>: 4 for the robots' runs)", action=_StoreExplicit)
    p.add_argument("--kd", type=_Gains, default=None,
                   help="K_d: a number or p comma-separated numbers (default: <the "
                        "scenario's>: 4 for the robots' runs)", action=_StoreExplicit)
    _AddControllerArguments(p, default="qp; the analytic law is sampled at the QP's period")
    p.add_argument("--port", type=_Port, default=None,
                   help="the page's port, on localhost only (default: <the first free port "
                        "from 7000>; 0: any free port)")
    p.add_argument("--duration", type=_PositiveFloat, default=None,
                   help="end the session after this much simulated time, s (default: <none: "
                        "the page's Stop button or Ctrl-C ends it>)")
    p.add_argument("--realtime-rate", type=_PositiveFloat, default=1.0,
                   help="simulated seconds per wall-clock second (default: %(default)s)")
    p.add_argument("--filter-frequency", type=_PositiveFloat, default=2.0,
                   help="omega [rad/s] of the critically damped filter that turns the target "
                        "into the desired motion (default: %(default)s: 99 %% of a step in "
                        "3.3 s)")
    p.add_argument("--frame-rate", type=_PositiveFloat, default=1.0 / 0.032,
                   help="page updates per second of simulated time (rounded to whole control "
                        "periods); lower it for a browser that cannot keep up, e.g. software "
                        "rendering (default: 31.25, one every 32 ms)")
    p.add_argument("--out", default="out/teleop",
                   help="where the session is saved: scenario.yaml (replays it), "
                        "simulation.npz/.csv, summary.json (default: %(default)s)")
    p.add_argument("--html", default=None,
                   help="also write a Meshcat recording of the session to this .html file")

    p = sub.add_parser("campaign", help="run a Monte Carlo campaign file (resumable) and "
                                        "write its results, report and figures")
    p.add_argument("config", metavar="CONFIG", help="the campaign file (.toml, .yaml)")
    p.add_argument("--workers", type=_PositiveCount, default=None,
                   help="run on N local worker processes (default: <sequential>, in this "
                        "process); with --scheduler local, the LocalCluster's size")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: 'local' for a LocalCluster on this machine, or "
                        "a scheduler's address, e.g. tcp://host:8786 (start it with 'dask "
                        "scheduler', workers with 'dask worker ADDRESS')")
    p.add_argument("--out", default=None,
                   help="the results folder (default: <out/NAME>, NAME the campaign's); "
                        "running again on it resumes the campaign")
    p.add_argument("--restart", action="store_true",
                   help="delete the folder's results and start the campaign again")
    p.add_argument("--runs", type=_PositiveCount, default=None,
                   help="run only the first N runs (default: <all>); the rest stay to be run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("plan", help="find a trajectory by optimization (the wheels' constraint, "
                                    "limits, distances) and write the plan, figures and an "
                                    "animation")
    p.add_argument("problem", metavar="PROBLEM",
                   help="a planning problem: a name (" + ", ".join(_PlanningProblemNames())
                        + "), a planning problem file (.toml, .yaml: robot, q0, [goal], "
                          "[scene], [options]), or a plan file that plan wrote (drawn, "
                          "animated and tracked, not solved again)")
    p.add_argument("--knots", type=_PositiveCount, default=None,
                   help="the number of knots N >= 3 (default: <the problem's>)")
    p.add_argument("--dynamics", default=None, choices=["reduced", "kinematic"],
                   help="plan on the reduced dynamics (eq. 8: efforts, friction) or the "
                        "kinematic model (q' = S(q) eta only, fast) (default: <the problem's>)")
    p.add_argument("--solver", default=None, choices=["auto", "ipopt", "snopt"],
                   help="the nonlinear solver (default: <the problem's>, auto: IPOPT, then "
                        "SNOPT)")
    p.add_argument("--out", default="out/plan",
                   help="output folder: plan.toml, problem.toml, the figures, the animation "
                        "(default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="no figures")
    p.add_argument("--html", default=None,
                   help="the animation's file (default: <out>/plan_animation.html)")
    p.add_argument("--no-animation", action="store_true", help="no Meshcat recording")
    p.add_argument("--track", action="store_true",
                   help="also simulate the plan's start under a controller tracking the plan "
                        "(its task posture as r_d(t)); writes <out>/track/: scenario.yaml "
                        "(replay: mm-drake simulate --scenario), logs, figures, summary.json")
    p.add_argument("--controller", default=None, choices=["analytic", "qp"],
                   help="the tracking controller, critically damped at omega_n = "
                        f"{_TrackNaturalFrequency():g} rad/s (default: <qp with the plan's scene "
                        "if it has one, else analytic>)")
    p.add_argument("--settle", type=_NonNegativeFloat, default=1.0,
                   help="simulated time after the plan's end, s (default: %(default)s)")
    return parser


def _TrackNaturalFrequency():
    from mm_drake.scenarios.planning_problem import TRACK_NATURAL_FREQUENCY

    return TRACK_NATURAL_FREQUENCY


def _PlanningProblemNames():
    from mm_drake.scenarios.planning_problem import PLANNING_PROBLEMS

    return list(PLANNING_PROBLEMS)


# ---- outputs, checked before any work ------------------------------------------------------


def _PrepareFolder(text, option) -> Path:
    """The output folder ``text`` of ``option``, created, and proven writable by creating and
    removing a file in it."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise _CommandError(f"{option} {text!r} is an existing file, not a folder; name a "
                            "folder (it is created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _CommandError(f"{option} {text!r}: cannot create the folder "
                            f"({err.strerror or err})") from None
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as err:
        raise _CommandError(f"{option} {text!r}: cannot write into the folder "
                            f"({err.strerror or err})") from None
    return path


def _CheckTargets(folder: Path, names, option):
    """No file to be written in ``folder`` is in the way as a folder."""
    for name in names:
        if (folder / name).is_dir():
            raise _CommandError(f"{option}: {str(folder / name)!r} is a folder; cannot write "
                                "the file of that name")


def _PrepareFile(text, option, suffixes) -> Path:
    """The output file ``text`` of ``option``: the right suffix, its folder created and
    writable, and the file writable if it exists (opened for appending: not truncated)."""
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise _CommandError(f"{option} {text!r} must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise _CommandError(f"{option} {text!r} is a folder; name a file")
    _PrepareFolder(str(path.parent), f"{option}'s folder")
    if path.exists():
        try:
            with path.open("a"):
                pass
        except OSError as err:
            raise _CommandError(f"{option} {text!r}: cannot write the file "
                                f"({err.strerror or err})") from None
    return path


# ---- the commands --------------------------------------------------------------------------


def _LoadScenarioFile(args, refused=("robot", "trajectory")):
    """The scenario of ``--scenario`` (None without one); the options that name what the file
    names itself are refused beside it."""
    if not getattr(args, "scenario", None):
        return None
    from mm_drake.scenarios.scenario import LoadScenario

    explicit = getattr(args, "explicit", frozenset())
    for option in refused:
        if option in explicit:
            flag = "--" + option.replace("_", "-")
            raise ValueError(f"{flag} cannot be combined with --scenario: the scenario file "
                             f"names the {option.replace('_', ' ')} (edit the file instead)")
    return LoadScenario(args.scenario)


def _CmdVerify(args: argparse.Namespace) -> int:
    """The robot's summary first (what was built: ``Robot.Summary``, its description warnings
    among its lines), then every check."""
    from mm_drake.analysis.verification import RunChecks
    from mm_drake.robots import MakeRobot, RobotDescriptionWarning

    scenario = _LoadScenarioFile(args, refused=("robot",))
    spec, options = (args.robot, {}) if scenario is None else (scenario.robot,
                                                              dict(scenario.robot_options))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RobotDescriptionWarning)  # the summary lists them
        _CheckConvention(spec, args.convention)
        robot = MakeRobot(spec, args.task, args.convention, **options)
    summary = robot.Summary()
    if not args.json:
        print(summary.Format(), end="\n\n", flush=True)
    start = time.perf_counter()
    results = RunChecks(robot, args.quick)
    elapsed = time.perf_counter() - start
    if args.json:
        print(JsonText({"robot": summary.as_dict(), "model": repr(robot.model),
                          "seconds": elapsed, "passed": all(r.passed for r in results),
                          "checks": [r.as_dict() for r in results]}, indent=2))
    else:
        from mm_drake.analysis.verification import FormatChecks

        print(FormatChecks(results))
        print(f"(the checks took {elapsed:.1f} s)")
    return 0 if all(r.passed for r in results) else 1


# ---- the run: always a Scenario ---------------------------------------------------------------


class _CommandRun:
    """What ``simulate``, ``animate`` and ``diagram`` run: the scenario with the options given
    applied, what it is in words (``origin``), the robot if made already, the scene file the
    animation draws (the scenario's, also when ``--controller analytic`` leaves it unused) and
    notes printed before the run."""

    def __init__(self, scenario, origin, robot=None, drawn_scene=None, notes=()):
        self.scenario = scenario
        self.origin = origin
        self.robot = robot
        self.drawn_scene = drawn_scene
        self.notes = list(notes)

    def Robot(self):
        if self.robot is None:
            self.robot = self.scenario.MakeRobot()
        return self.robot


_PIONEER_NAMES = ("pioneer", "pioneer_cyton_5dof")


def _BaseRun(args) -> _CommandRun:
    """The run of ``--scenario`` or of ``--robot`` (``mm_drake.scenarios.default.RobotScenario``;
    with ``--trajectory lemniscate`` the pioneer's figure-eight)."""
    scenario = _LoadScenarioFile(args)
    if scenario is not None:
        return _CommandRun(scenario, f"the scenario file {args.scenario}")
    trajectory = getattr(args, "trajectory", None)
    if trajectory == "lemniscate":
        if args.robot not in _PIONEER_NAMES:
            raise ValueError(f"--trajectory lemniscate is the pioneer's figure-eight (a planar "
                             f"pose path); the run of --robot {args.robot} is its own (leave "
                             "--trajectory out, or describe another path in a --scenario file)")
        from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

        return _CommandRun(PAPER_EXAMPLE.AsLemniscateScenario(),
                           "the paper's robot, gains and options on a figure-eight "
                           "(PaperExampleConfig.AsLemniscateScenario)")
    from mm_drake.robots import MakeRobot
    from mm_drake.scenarios.default import RobotScenario, ScenarioOrigin

    robot = MakeRobot(args.robot)
    return _CommandRun(RobotScenario(args.robot, robot), ScenarioOrigin(args.robot), robot)


#: The options that replace a scenario's fields when given: option -> field.
_SCENARIO_OVERRIDES = {"duration": "duration", "accuracy": "accuracy",
                       "integrator": "integrator", "kp": "Kp", "kd": "Kd",
                       "control_period": "control_period"}


def _ApplyOptions(run: _CommandRun, args, command: str) -> _CommandRun:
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


def _ControllerWords(scenario) -> str:
    if scenario.controller == "qp":
        period = scenario.QpOptions().period
        return f"the whole-body QP at {period * 1e3:g} ms"
    if scenario.control_period is not None:
        return f"the analytic law (eqs. 9-11) sampled at {scenario.control_period * 1e3:g} ms"
    return "the analytic law (eqs. 9-11, continuous)"


def _PrintRunHeader(run: _CommandRun, robot, command: str):
    s = run.scenario
    print(f"{robot.name}: {run.origin}; {s.duration:g} s under {_ControllerWords(s)}")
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


def _PreparedRun(command, args) -> _CommandRun:
    """The run ``command`` makes of its options (checked, before any simulation)."""
    return _ApplyOptions(_BaseRun(args), args, command)


def _SimulateScenario(command, args, progress_bar: bool):
    """Builds and simulates the run of ``args``: (the run, its closed loop, the result)."""
    run = _PreparedRun(command, args)
    scenario = run.scenario
    robot = run.Robot()
    closed_loop = scenario.Build(robot)
    _PrintRunHeader(run, robot, command)
    _WarnIfStiff(command, robot.model, scenario, args.max_evaluations)
    result = _SimulateWithProgress(closed_loop, scenario, progress_bar, args.max_evaluations)
    return run, closed_loop, result


def _SimulateWithProgress(closed_loop, scenario, progress_bar, max_evaluations):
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
        raise _CommandError(
            f"the simulation stopped at t = {err.time:.4g} s of {err.duration:g} s after "
            f"{err.derivative_evaluations} derivative evaluations ({err.wall_time:.1f} s), "
            f"over the budget --max-evaluations {max_evaluations}; {why}") from None
    finally:
        if bar is not None:
            bar.close()


#: Files ``_WriteSimulation`` writes besides the figures.
_SIMULATION_FILES = ("simulation.npz", "simulation.csv", "summary.json")


def _WriteSimulation(closed_loop, result, out: Path, figures: bool, extra_files=()) -> dict:
    """Logs, figures and summary.json (whose "files" lists every file written, itself and
    ``extra_files`` included)."""
    from mm_drake.analysis.verification import HasJointLimits
    from mm_drake.systems.run_metrics import Summarize

    files = [result.SaveNpz(out / "simulation.npz"), result.SaveCsv(out / "simulation.csv")]
    limited = HasJointLimits(closed_loop.robot)
    if figures:
        from mm_drake.analysis.plots import PlotJointLimits, WritePaperFigures

        files += WritePaperFigures(result, out, damping_threshold=(
            closed_loop.controller.law.damping.threshold))
        if limited:
            law = closed_loop.controller.law
            files += PlotJointLimits(result, closed_loop.robot.position_limits(), out,
                                     margin=law.limit_margin if law.position_limits else None)
    summary = Summarize(result, closed_loop.model, closed_loop.robot)
    summary_path = out / "summary.json"
    summary["files"] = [str(f) for f in [*extra_files, *files, summary_path]]
    summary_path.write_text(JsonText(summary, indent=2) + "\n")
    return summary


def _Vector(values, units) -> str:
    if len(set(units)) == 1:
        return "[" + ", ".join(f"{x:+.3e}" for x in values) + f"] {units[0]}"
    return "[" + ", ".join(f"{x:+.3e} {u}" for x, u in zip(values, units)) + "]"


#: The width of the summaries' labels.
_LABEL = 44


def _Count(count: int, noun: str) -> str:
    """"1 file", "3 files"."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def _Line(label: str, text: str) -> str:
    return f"{label:<{_LABEL}} {text}"


def _QpLines(qp: dict | None) -> list[str]:
    """The QP's record of a run in words: which constraint groups were active in which share
    of the control steps, whether any step relaxed or failed, the median solve time."""
    if qp is None:
        return []
    groups = {g: f for g, f in qp["active_fraction"].items() if g != "dynamics"}
    active = ", ".join(f"{g} {100 * f:.1f} %" for g, f in groups.items()) or "none"
    relaxed = qp["relaxed_fraction"]
    return [
        _Line(f"QP: steps with a constraint active ({qp['steps']} steps)", active),
        _Line("QP: steps relaxed, failed solves",
              f"{100 * relaxed:.1f} % relaxed ({'some constraint gave way' if relaxed else 'none'}"
              f"), {qp['failed_steps']} failed"),
        _Line("QP: median solve time", f"{qp['solve_time_median'] * 1e6:.0f} us"),
    ]


def _PrintSummary(summary: dict):
    u = summary["units"]
    duration, tail = summary["duration"], summary["tail_window"]
    print(_Line("initial error r~(0)", _Vector(summary["initial_error"], u["initial_error"])))
    print(_Line(f"final error r~(T), T = {duration:g} s",
                _Vector(summary["final_error"], u["final_error"])))
    window = ("over the whole run" if tail >= duration - 1e-9 else f"over the last {tail:g} s")
    print(_Line(f"peak |r~| {window}", _Vector(summary["peak_error_tail"],
                                               u["peak_error_tail"])))
    print(_Line("peak |tau|", _Vector(summary["peak_tau"], u["peak_tau"])))
    print(_Line("peak base speed", f"{summary['peak_base_speed']:.3f} {u['peak_base_speed']}"))
    if summary["peak_lambda"]:
        print(_Line("peak |lambda|", _Vector(summary["peak_lambda"], u["peak_lambda"])))
    print(_Line("min manipulability sqrt(det(B B^T))",
                f"{summary['min_manipulability']:.4f} {u['min_manipulability']}"))
    if summary.get("joint_limit_joint") is not None:
        print(_Line("min margin to joint limits",
                    f"{summary['joint_limit_margin']:.4f} {u['joint_limit_margin']} "
                    f"({summary['joint_limit_joint']})"))
    limits = summary.get("limits")
    if limits is not None:
        crossed = sorted({c["name"] for c in limits.get("crossings", [])})
        print(_Line("limits of the description crossed",
                    ", ".join(crossed) + " (see summary.json 'limits')" if crossed else "none"))
    controller = summary["controller"]
    period = controller["control_period"]
    print(_Line("controller", controller["kind"] + (f", every {period * 1e3:g} ms" if period
                                                     else ", continuous")))
    for line in _QpLines(controller["qp"]):
        print(line)
    print(_Line("integrator steps, derivative evaluations",
                f"{summary['steps']}, {summary['derivative_evaluations']}"))
    print(_Line("simulation wall time, real-time factor",
                f"{summary['wall_time']:.2f} s, {summary['real_time_factor']:.1f}"))


def _FigureNames():
    from mm_drake.analysis.plots import FIGURE_FORMATS, FIGURE_STEMS

    return [f"{stem}.{fmt}" for stem in (*FIGURE_STEMS, "joint_limits")
            for fmt in FIGURE_FORMATS]


def _CmdSimulate(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    _CheckTargets(out, [*_SIMULATION_FILES, *([] if args.no_figures else _FigureNames())],
                  "--out")
    _, closed_loop, result = _SimulateScenario("simulate", args,
                                               progress_bar=not args.no_progress)
    summary = _WriteSimulation(closed_loop, result, out, figures=not args.no_figures)
    _PrintSummary(summary)
    print(f"wrote {_Count(len(summary['files']), 'file')} to {out}/ (listed in "
          "summary.json)")
    return 0


#: The configuration drawn in diagrams/robot_sketch.* for the paper's robot (the paper's
#: Figure 1 is a sketch of the chain; any q shows its frames): base at (0.3, 0.2) turned
#: 1.3 rad, so that from the sketch's default view the axle runs across the line of sight and
#: both wheels show; arm bent. Other robots are drawn at their run's start.
SKETCH_Q = (0.3, 0.2, 1.3, 0.6, -0.9)


def _CmdDiagram(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    names = [f"{args.name}.dot", f"{args.name}.svg", f"{_SKETCH_STEM}.svg",
             f"{_SKETCH_STEM}.png"]
    _CheckTargets(out, names, "--out")
    for path in (out / names[0], out / names[1]):  # a plain stem cannot leave --out
        if path.resolve().parent != out.resolve():
            raise _CommandError(f"--name {args.name!r} would write outside --out")
    from mm_drake.analysis.visualization import DiagramToGraphviz, SaveKinematicSketch
    from mm_drake.kinematics.chain import SerialChain
    from mm_drake.robots import PioneerCyton5Dof

    run = _PreparedRun("diagram", args)
    robot = run.Robot()
    closed_loop = run.scenario.Build(robot)
    dot_path, svg_path = out / names[0], out / names[1]
    files = DiagramToGraphviz(closed_loop.diagram, dot_path, svg_path)
    print(f"{robot.name}: the closed loop of {run.origin} under "
          f"{_ControllerWords(run.scenario)}")
    print(f"wrote {files.dot_path}")
    if files.svg_path is not None:
        print(f"wrote {files.svg_path}")  # else DiagramToGraphviz warned, saying why
    if not isinstance(closed_loop.model.chain, SerialChain):
        print(f"no kinematic sketch: it draws Denavit-Hartenberg chains (the paper's Figure 1); "
              f"{robot.name}'s chain comes from its URDF")
        return 0
    paper = isinstance(robot, PioneerCyton5Dof) and not robot.wheel_level
    q = (SKETCH_Q if paper else
         run.scenario.InitialState(closed_loop.model, closed_loop.trajectory)[0])
    # The base outline is the Pioneer 3-DX's (BaseFootprint's default); others show the chain.
    sketch = {} if paper else {"base_footprint": None}
    for name in names[2:]:
        path = SaveKinematicSketch(closed_loop.model, q, out / name, **sketch)
        print(f"wrote {path}")
    return 0


def _CmdAnimate(args: argparse.Namespace) -> int:
    if args.html:
        html = _PrepareFile(args.html, "--html", (".html", ".htm"))
    else:
        out = _PrepareFolder(args.out, "--out")
        _CheckTargets(out, ["animation.html"], "--out")
        html = out / "animation.html"
    from mm_drake.analysis.visualization import SaveAnimationHtml

    run, closed_loop, result = _SimulateScenario("animate", args, progress_bar=False)
    scene = None
    if run.drawn_scene is not None:
        from mm_drake.scene import LoadScene

        scene = LoadScene(run.drawn_scene)
    # The end effector's positions: (x, y) of a planar task (drawn at the end effector's
    # height), (x, y, z) of a task that has them.
    names = closed_loop.model.task_coordinate_names()
    columns = 3 if tuple(names[:3]) == ("x_E", "y_E", "z_E") else 2
    SaveAnimationHtml(html, result.times, result.q, robot=closed_loop.robot,
                      r_desired_path=result.r_d[:, :columns],
                      r_actual_path=result.r[:, :columns], scene=scene)
    drawn = (f", the scene's {_Count(len(scene.obstacles), 'obstacle')} drawn"
             if scene is not None else "")
    print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB, {result.times[-1]:.1f} s of "
          f"motion{drawn}); open it in a browser")
    return 0


def _CmdDemo(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    _CheckTargets(out, ["model.tex", "verification.json", *_SIMULATION_FILES, *_FigureNames()],
                  "--out")
    from mm_drake.analysis.printing import FormatModel, ModelLatexDocument
    from mm_drake.analysis.verification import FormatChecks, RunChecks
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    robot = PioneerCyton5Dof()
    model = robot.model
    print("=" * 100)
    print("The paper's robot as a stationary manipulator with a nonholonomic base")
    print("=" * 100)
    print(FormatModel(model))
    latex_path = out / "model.tex"
    latex_path.write_text(ModelLatexDocument(model))
    print(f"\n(the model as a LaTeX document: {latex_path})\n")
    print("=" * 100)
    print("Verification")
    print("=" * 100)
    results = RunChecks(robot, args.quick)
    print(FormatChecks(results))
    verification_path = out / "verification.json"
    verification_path.write_text(JsonText([r.as_dict() for r in results], indent=2) + "\n")
    print()
    print("=" * 100)
    print("The paper's Figure 2 scenario (mm_drake/scenarios/paper_example.py)")
    print("=" * 100)
    scenario = PAPER_EXAMPLE.AsScenario(5.0 if args.quick else None)
    closed_loop = scenario.Build(robot)
    result = _SimulateWithProgress(closed_loop, scenario, sys.stderr.isatty(),
                                   DEFAULT_MAX_EVALUATIONS)
    summary = _WriteSimulation(closed_loop, result, out, figures=True,
                               extra_files=[latex_path, verification_path])
    _PrintSummary(summary)
    print(f"\nwrote to {out}/:")
    for f in summary["files"]:
        print(f"  {f}")
    return 0 if all(r.passed for r in results) else 1


#: The circle-only options compare-physics refuses beside --scenario.
_CIRCLE_OPTIONS = ("speed", "radius", "ramp_time")


def _ComparisonControllerOptions(args, scenario):
    """The controller of compare-physics: the scenario's (or the analytic law) with the options
    given; the QP's friction budget from --mu (times COMPARE_PHYSICS_FRICTION_SAFETY) unless the
    scenario's QP options give one, at the twin's step unless a period is given."""
    from mm_drake.control.qp import DEFAULT_CONTROL_PERIOD, FrictionBudget, QpOptions

    controller = args.controller or (scenario.controller if scenario is not None else "analytic")
    period = args.control_period if args.control_period is not None else (
        scenario.control_period if scenario is not None else None)
    scene = args.scene or (scenario.scene if scenario is not None and controller == "qp"
                           else None)
    if args.scene is not None and controller != "qp":
        raise ValueError(f"--scene {args.scene}: the obstacles are kept by the QP controller; "
                         "add --controller qp")
    if controller == "analytic":
        if period is not None:
            raise ValueError(f"a control period ({period:g} s, from --control-period or the "
                             "scenario's control_period) is for the QP here: the contact twin "
                             "runs the analytic law at its own step (--time-step), so a sampled "
                             "analytic law is not compared; add --controller qp or leave the "
                             "period out")
        return {}, None
    qp = (scenario.QpOptions() if scenario is not None and scenario.controller == "qp"
          else QpOptions())
    if qp.friction is None:
        qp = replace(qp, friction=FrictionBudget(mu=args.mu,
                                                 safety=COMPARE_PHYSICS_FRICTION_SAFETY))
    if period is not None:
        qp = replace(qp, period=period)
    elif qp.period == DEFAULT_CONTROL_PERIOD:
        qp = replace(qp, period=args.time_step)  # like for like with the twin's QP
    options = {"controller": "qp", "qp": qp}
    if scene is not None:
        from mm_drake.scene import LoadScene

        path = Path(scene).expanduser()
        if not path.is_file():
            raise ValueError(f"--scene {scene!r}: no such scene file")
        options["scene"] = LoadScene(path)
    return options, qp


def _CmdComparePhysics(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    from mm_drake.contact.plots import COMPARISON_STEMS

    stems = [*COMPARISON_STEMS, *(["physics_limits"] if args.limits else [])]
    figures = [] if args.no_figures else [f"{stem}.{fmt}" for stem in stems
                                          for fmt in ("png", "svg")]
    animation = ["physics_animation.html"] if args.animation else []
    _CheckTargets(out, ["summary.json", *figures, *animation], "--out")
    from mm_drake.contact.compare import ComparePhysics
    from mm_drake.contact.plots import WriteComparisonFigures
    from mm_drake.contact.scenarios import (
        CircleScenario,
        CircleSettings,
        ComparisonFromScenario,
    )
    from mm_drake.contact.twin import ContactParameters
    from mm_drake.robots import MakeWheelLevelRobot

    scenario = _LoadScenarioFile(args, refused=("robot", *_CIRCLE_OPTIONS))
    parameters = ContactParameters(mu=args.mu, time_step=args.time_step,
                                   approximation=args.approximation)
    controller, qp = _ComparisonControllerOptions(args, scenario)
    integration = {}
    if scenario is not None:
        robot = MakeWheelLevelRobot(scenario.robot, purpose=_WHEEL_LEVEL_PURPOSE,
                                    **scenario.robot_options)
        explicit = args.explicit
        scenario, comparison, options = ComparisonFromScenario(
            scenario, robot, duration=args.duration if "duration" in explicit else None,
            Kp=args.kp if "kp" in explicit else None, Kd=args.kd if "kd" in explicit else None,
            where=f"--scenario {args.scenario}")
        integration = {"integrator": scenario.integrator, "accuracy": scenario.accuracy}
        origin = f"the scenario file {args.scenario}"
    else:
        robot = MakeWheelLevelRobot(args.robot, purpose=_WHEEL_LEVEL_PURPOSE)
        settings = CircleSettings(args.robot, robot)
        comparison = CircleScenario(robot, radius=args.radius or settings["radius"],
                                    speed=args.speed, ramp_time=args.ramp_time,
                                    duration=args.duration,
                                    arm_posture=settings["arm_posture"], Kp=args.kp, Kd=args.kd)
        options = {"null_space": settings["null_space"]}
        origin = (f"a circle of radius {comparison.trajectory.radius:g} m at "
                  f"{comparison.trajectory.speed:g} m/s, reached in {args.ramp_time:g} s "
                  "from rest")
    words = ("the analytic law (eqs. 9-11)" if qp is None else
             f"the whole-body QP at {qp.period * 1e3:g} ms, friction budget "
             f"{qp.friction.safety:g} x mu = {qp.friction.safety * qp.friction.mu:g}")
    print(f"{robot.name}: {origin}; {comparison.duration:g} s under {words}; the contact twin "
          f"at a {args.time_step:g} s step")
    from mm_drake.systems.closed_loop import SimulationBudgetError

    try:
        result = ComparePhysics(robot, comparison, parameters,
                                actuator_limits=True if args.limits else None,
                                max_wall_time=args.max_wall_time,
                                **integration, **options, **controller)
    except SimulationBudgetError as err:
        raise _CommandError(
            f"the ideal model's run stopped at t = {err.time:.4g} s of {err.duration:g} s "
            f"after {err.wall_time:.1f} s, over the budget --max-wall-time "
            f"{args.max_wall_time:g} s; a faster path (--speed) or larger gains make it stiff: "
            "slow it down or raise --max-wall-time") from None
    except RuntimeError as err:
        if "max_wall_time" not in str(err):
            raise
        raise _CommandError(f"{err} (--max-wall-time {args.max_wall_time:g} s): slow the path "
                            "down (--speed), lengthen --time-step, or raise "
                            "--max-wall-time") from None
    summary = result.Summary()
    files = [] if args.no_figures else WriteComparisonFigures(result, out)
    if args.animation:
        from mm_drake.contact.visualization import SaveComparisonAnimationHtml

        files.append(SaveComparisonAnimationHtml(out / animation[0], result))
    summary_path = out / "summary.json"
    summary["files"] = [str(f) for f in [*files, summary_path]]
    summary_path.write_text(JsonText(summary, indent=2) + "\n")
    _PrintComparison(summary, args.mu)
    print(f"wrote {_Count(len(summary['files']), 'file')} to {out}/ (listed in "
          "summary.json)")
    return 0


def _PrintComparison(summary: dict, mu: float):
    from mm_drake.contact.compare import BREAK_THRESHOLD_PERCENT, SLIP_THRESHOLD

    e, b, slip = summary["prediction_error"], summary["friction_budget"], summary["slip"]
    print(f"{summary['robot']}, mu = {mu:g}, {summary['duration']:.1f} s: the ideal base "
          f"travels {summary['distance_travelled']:.2f} m, its end effector "
          f"{summary['end_effector_distance_travelled']:.2f} m")
    print(_Line("prediction error, end effector (max)",
                f"{e['end_effector_max']:.3e} m = {e['end_effector_max_percent_of_distance']:.3f}"
                " % of the distance it travels"))
    print(_Line("prediction error, base (max)",
                f"{e['base_max']:.3e} m = {e['base_max_percent_of_distance']:.3f} % of the "
                "distance it travels"))
    print(_Line(f"ideal model holds (<= {BREAK_THRESHOLD_PERCENT:g} % of the path)",
                "yes" if summary["ideal_model_holds"] else "NO"))
    print(_Line("on its wheels", summary["stance"]["statement"]))
    print(_Line("friction budget", f"{b['budget']:.3f} m/s^2 (mu g x "
                f"{b['wheel_weight_share']:.3f} of the weight on the driven wheels); peak base "
                f"acceleration {b['peak_base_acceleration']:.3f} m/s^2 = "
                f"{b['peak_over_budget']:.2f} of it"))
    print(_Line("lateral slip speed (max, left/right)",
                f"{slip['lateral_max'][0]:.2e}, {slip['lateral_max'][1]:.2e} m/s (v w dt "
                f"artefact {slip['discrete_artefact_max']:.2e} m/s)"))
    print(_Line(f"wheels roll (slip <= {SLIP_THRESHOLD * 1e3:g} mm/s + artefact)",
                "yes" if slip["wheels_roll"] else "NO"))
    print(_Line("odometry drift (final)",
                f"{summary['odometry_drift']['position_final']:.3e} m = "
                f"{summary['odometry_drift']['position_final_percent_of_distance']:.3f} % of the "
                "base's distance"))
    print(_Line("controller", summary["controller"]))
    for line in _QpLines(summary.get("qp")):
        print(line)
    c = summary["cost"]
    print(_Line("wall time, contact twin (real-time factor)",
                f"{c['contact_wall_time']:.2f} s ({c['contact_real_time_factor']:.1f}), "
                f"{c['contact_over_ideal']:.1f} x the ideal closed loop's "
                f"{c['ideal_wall_time']:.2f} s"))


def _CmdCampaign(args: argparse.Namespace) -> int:
    from mm_drake.campaigns import LoadCampaign, LoadResults, MakeExecutor, RunCampaign
    from mm_drake.campaigns.results import WriteReport

    campaign = LoadCampaign(args.config)
    out = _PrepareFolder(args.out or str(Path("out") / campaign.name), "--out")
    if args.scheduler is not None and args.scheduler != "local" and args.workers is not None:
        raise _CommandError("--workers sizes a local cluster; the workers of the cluster at "
                            f"{args.scheduler!r} are started on its machines ('dask worker "
                            "ADDRESS')")
    indices = None if args.runs is None else range(min(args.runs, len(campaign)))
    executor = MakeExecutor(workers=args.workers, scheduler=args.scheduler)
    print(f"campaign {campaign.name!r}: {len(campaign)} runs, seed {campaign.seed}, on "
          f"{executor.description}; results in {out}/")
    bar = None
    failures = [0]

    def Progress(done, total, record):
        nonlocal bar
        if record is None:
            if done:
                print(f"resuming: {done} of {total} runs already done")
            if not args.no_progress:
                from tqdm import tqdm

                bar = tqdm(total=total, initial=done, unit="run", desc="runs",
                           dynamic_ncols=True)
            return
        if record.get("status") != "ok":
            failures[0] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(failed=failures[0], refresh=False)

    try:
        with executor:
            info = RunCampaign(campaign, out, executor, progress=Progress,
                               restart=args.restart, indices=indices)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        done = len(LoadResults(out))
        print(f"mm-drake campaign: interrupted: {done} of {len(campaign)} runs are in "
              f"{out}/runs.jsonl; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    results = LoadResults(out)
    report = WriteReport(results, out)
    rate = 60.0 * info["ran"] / info["wall_time"] if info["wall_time"] > 0 else float("nan")
    print(f"ran {_Count(info['ran'], 'run')} in {info['wall_time']:.1f} s ({rate:.1f} "
          f"runs/min); {len(results)} of {len(campaign)} runs done")
    succeeded = sum(bool(r.get("success")) for r in results.records)
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(report["failures"].items()))
    print(f"success rate {report['success_rate']:.3f}: {succeeded} of {len(results)} runs met "
          f"the criteria; {report['ok']} ran to the end, {report['failed']} did not"
          f"{' (' + kinds + ')' if kinds else ''}")
    for entry in report["worst"][:3]:
        if entry.get("scenario_file"):
            print(f"  worst: run {entry['index']} ({entry['status']}): mm-drake simulate "
                  f"--scenario {entry['scenario_file']}")
    print(f"wrote {out}/runs.jsonl, {out}/report.json and "
          f"{_Count(len(report['files']) - 1, 'more file')}")
    return 0


def _CmdTeleop(args: argparse.Namespace) -> int:
    """A live session (``mm_drake.teleop``): the robot's (or the scenario file's) start and
    controller, the QP unless --controller says otherwise; the page's URL first, then the
    session until Stop, Ctrl-C or --duration; then the saved run and how to replay it."""
    from mm_drake.systems.run_metrics import QpSummary
    from mm_drake.teleop import SESSION_FILES, TeleopSession

    out = _PrepareFolder(args.out, "--out")
    _CheckTargets(out, SESSION_FILES, "--out")
    html = _PrepareFile(args.html, "--html", (".html", ".htm")) if args.html else None
    if args.controller is None:
        args.controller = "qp"
    run = _PreparedRun("teleop", args)
    robot = run.Robot()
    session = TeleopSession(run.scenario, robot=robot, port=args.port,
                            filter_frequency=args.filter_frequency,
                            realtime_rate=args.realtime_rate,
                            frame_period=1.0 / args.frame_rate)
    for note in run.notes:
        print(f"mm-drake teleop: note: {note}", file=sys.stderr)
    print(f"{robot.name}: from the start of {run.origin}, under "
          f"{_ControllerWords(session.scenario)}; the target filtered at "
          f"{args.filter_frequency:g} rad/s")
    print(f"open {session.url} : the sliders move the target (offsets from the start pose); "
          "Stop (Escape) or Ctrl-C ends the session", flush=True)
    report = session.Run(duration=args.duration)
    print(f"stopped by {report.stopped_by} at t = {report.duration:.3f} s after "
          f"{report.wall_time:.2f} s: achieved real-time rate {report.realtime_rate:.3f} "
          f"(target {report.target_realtime_rate:g}); the target moved "
          f"{_Count(report.target_changes, 'time')}", flush=True)
    files = session.Save(out, html=html)
    for line in _QpLines(QpSummary(session.Result())):
        print(line)
    replay = out / "scenario.yaml"
    print(f"wrote {_Count(len(files), 'file')} to {out}/; replay the session: mm-drake "
          f"simulate --scenario {replay}")
    session.Close([f"session ended at t = {report.duration:.2f} s ({report.stopped_by}); "
                   f"saved to {out}"])
    return 0


#: Files ``plan`` writes into --out besides the figures and the animation.
_PLAN_FILES = ("plan.toml", "problem.toml")


def _PlanInput(text):
    """(problem, plan, origin) of ``plan``'s PROBLEM: a name or a problem file gives the
    problem (plan None); a plan file gives the plan (problem None)."""
    from mm_drake.scenarios.planning_problem import (
        PLANNING_PROBLEMS,
        LoadPlanningProblem,
        PlanningProblemNamed,
    )

    if text in PLANNING_PROBLEMS:
        return PlanningProblemNamed(text), None, f"the planning problem {text!r}"
    path = Path(text).expanduser()
    if path.suffix.lower() not in (".toml", ".yaml", ".yml"):
        raise ValueError(f"PROBLEM {text!r} is not a planning problem's name "
                         f"({', '.join(PLANNING_PROBLEMS)}) nor a .toml/.yaml file")
    from mm_drake.files import DataFile
    from mm_drake.planning.plan import PLAN_FILE_KIND, LoadPlan

    if DataFile.Read(path, "planning problem file").data.get("kind") == PLAN_FILE_KIND:
        return None, LoadPlan(path), f"the plan file {text}"
    return LoadPlanningProblem(path), None, f"the planning problem file {text}"


def _PlanModelWords(options) -> str:
    return "the kinematic model" if options.kinematic else "the reduced dynamics (eq. 8)"


def _PlanReport(plan) -> list[str]:
    """The solver's report of ``plan`` in lines: status, knots, variables, time, the largest
    violation by constraint group at the knots and between them, the goal's error."""
    from mm_drake.planning.transcription import GoalRows

    model = plan.robot.model
    variables = plan.num_variables
    tried = "; ".join(a.Words() for a in plan.attempts) or "no attempt recorded"
    lines = [_Line("solver (every attempt)", tried),
             _Line("status", plan.status),
             _Line("knots, variables", f"{plan.num_knots}, {variables}"),
             _Line("duration T", f"{plan.duration:.4f} s"),
             _Line("solve time (guess and every attempt)", f"{plan.solve_time:.2f} s")]
    for part, words in (("knots", "at the knots"), ("between", "between the knots")):
        groups = plan.violations.get(part, {})
        text = ", ".join(f"{g} {v:.2g}" for g, v in groups.items()) or "none checked"
        lines.append(_Line(f"largest violation {words}", text))
    error = GoalRows(model, plan.goal).Error(plan.q[-1])
    lines.append(_Line("goal error at T", "[" + ", ".join(f"{e:+.2e}" for e in error) + "]"))
    limits = (plan.options.limits if plan.options.limits is not None
              else plan.robot.ActuatorLimits())
    for name, values, bound in (("peak |tau| / effort limit", plan.tau, limits.effort),
                                ("peak |eta| / speed limit", plan.eta, limits.velocity)):
        bound = np.asarray(bound, dtype=float)
        finite = np.isfinite(bound)
        if finite.any():
            ratio = np.max(np.abs(values[:, finite]), axis=0) / bound[finite]
            source = (" (eq. 9 at the kinematic plan's knots)" if name.startswith("peak |tau|")
                      and plan.tau_source != "decision" else "")
            lines.append(_Line(name, f"{float(np.max(ratio)):.3f} at most{source}"))
    return lines


def _TrackPlan(plan, plan_path: Path, out: Path, args) -> list[str]:
    """Runs the plan through a controller (``--track``): a scenario whose trajectory is the plan
    file (kind ``"plan"``), written to ``out/track/scenario.yaml`` and loaded back from there,
    so that ``mm-drake simulate --scenario`` replays this run. Returns the lines to print."""
    from mm_drake.planning.transcription import GoalRows
    from mm_drake.scenarios.planning_problem import PlanTrackingController, PlanTrackingScenario
    from mm_drake.scenarios.scenario import LoadScenario

    track = _PrepareFolder(str(out / "track"), "--out's track folder")
    _CheckTargets(track, ["scenario.yaml", *_SIMULATION_FILES], "--out's track folder")
    controller = args.controller or PlanTrackingController(plan)
    scene = None
    if controller == "qp" and plan.scene is not None and len(plan.scene):
        scene = plan.scene.Save(track / "scene.toml")
    relative = os.path.relpath(plan_path.resolve(), track.resolve())
    PlanTrackingScenario(plan, relative, controller=controller, settle=args.settle,
                         scene_file=None if scene is None else scene.name).Save(
        track / "scenario.yaml", header=(
        f"the plan {relative} tracked by the {controller} controller; replay: mm-drake "
        "simulate --scenario scenario.yaml"))
    scenario = LoadScenario(track / "scenario.yaml")
    robot = plan.robot
    closed_loop = scenario.Build(robot)
    result = _SimulateWithProgress(closed_loop, scenario, False, DEFAULT_MAX_EVALUATIONS)
    summary = _WriteSimulation(closed_loop, result, track, figures=not args.no_figures,
                               extra_files=[track / "scenario.yaml",
                                            *([scene] if scene is not None else [])])
    error = np.max(np.abs(result.posture_error), axis=0)
    goal = GoalRows(robot.model, plan.goal).Error(result.q[-1])
    x = plan.StateTrajectory()
    chain = robot.model.chain.num_joints()  # the base's pose and the joints (no wheel angles)
    inside = result.times <= plan.duration
    q_plan = np.array([x.value(t)[:chain, 0] for t in result.times[inside]])
    drift = np.max(np.abs(result.q[inside, :chain] - q_plan), axis=0)
    names = robot.model.position_names()
    worst = int(np.argmax(drift))
    return [f"tracked by {_ControllerWords(scenario)} for {scenario.duration:g} s (the plan's "
            f"{plan.duration:.3g} s and {args.settle:g} s after):",
            _Line("peak |r_d - r| over the run",
                  "[" + ", ".join(f"{e:.2e}" for e in error) + "]"),
            _Line("goal error at the end of the run",
                  "[" + ", ".join(f"{e:+.2e}" for e in goal) + "]"),
            _Line("peak |q - q_plan| while the plan runs",
                  f"{drift[worst]:.2e} ({names[worst]}; the self-motion the task leaves to "
                  "the null-space term)"),
            f"wrote {_Count(len(summary['files']), 'file')} to {track}/; replay: mm-drake "
            f"simulate --scenario {track / 'scenario.yaml'}"]


def _CmdPlan(args: argparse.Namespace) -> int:
    """A plan: solved from a problem (a name or a problem file) or read from a plan file; the
    report printed; the plan, the problem, the figures and the animation written; tracked with
    ``--track``."""
    from dataclasses import replace as replaced

    out = _PrepareFolder(args.out, "--out")
    if args.html:
        html = _PrepareFile(args.html, "--html", (".html", ".htm"))
    else:
        html = None if args.no_animation else out / "plan_animation.html"
    if args.html and args.no_animation:
        raise _CommandError("--html names the animation's file; --no-animation writes none: "
                            "give one of them")
    from mm_drake.analysis.plan_plots import PLAN_FIGURE_STEMS

    figures = [] if args.no_figures else [f"{stem}.{fmt}" for stem in PLAN_FIGURE_STEMS
                                          for fmt in ("png", "svg")]
    _CheckTargets(out, [*_PLAN_FILES, *figures, *([html.name] if html is not None and
                                                   html.parent == out else [])], "--out")
    problem, plan, origin = _PlanInput(args.problem)
    changes = {k: v for k, v in (("knots", args.knots), ("dynamics", args.dynamics),
                                 ("solver", args.solver)) if v is not None}
    files = []
    if problem is not None:
        if changes:
            problem = replaced(problem, options={**problem.options, **changes})
        robot = problem.MakeRobot()
        options = problem.Options()
        print(f"{robot.name}: {origin}; {_PlanModelWords(options)}, {options.knots} knots, "
              f"objective {options.objective!r}; solving ...", flush=True)
        plan = problem.Solve(robot)
        files.append(problem.Save(out / "problem.toml"))
        plan_path = plan.Save(out / "plan.toml")
    else:
        if changes:
            given = ", ".join("--" + k for k in changes)
            raise _CommandError(f"{given}: {origin} holds a plan already made; its options "
                                "are the plan's (plan its problem again to change them)")
        print(f"{plan.robot.name}: {origin} ({_PlanModelWords(plan.options)}, "
              f"{plan.num_knots} knots)")
        plan_path = Path(args.problem).expanduser()
    for line in _PlanReport(plan):
        print(line)
    if problem is not None:
        files.append(plan_path)
    if not args.no_figures:
        from mm_drake.analysis.plan_plots import WritePlanFigures

        files += WritePlanFigures(plan, out)
    if html is not None:
        files.append(_SavePlanAnimation(plan, html))
    print(f"wrote {_Count(len(files), 'file')} to {out}/" + (
        f" (the animation: {html})" if html is not None and html.parent != out else ""))
    if args.track:
        for line in _TrackPlan(plan, plan_path, out, args):
            print(line)
    return 0


#: Frames per second of the plan's recording.
PLAN_ANIMATION_FPS = 64.0


def _SavePlanAnimation(plan, html: Path) -> Path:
    """The plan recorded in Meshcat (``SaveAnimationHtml``): the state trajectory sampled at
    the recording's rate, the end effector's path, the plan's scene."""
    from mm_drake.analysis.visualization import SaveAnimationHtml

    model = plan.robot.model
    n = model.num_positions()
    x = plan.StateTrajectory()
    times = np.linspace(0.0, plan.duration, max(2, int(math.ceil(plan.duration
                                                               * PLAN_ANIMATION_FPS)) + 1))
    q = np.array([x.value(t)[:n, 0] for t in times])
    p_WE = np.array([np.asarray(model.CalcEndEffectorPose(qk).translation()) for qk in q])
    return SaveAnimationHtml(html, times, q, robot=plan.robot, r_desired_path=p_WE,
                             scene=plan.scene, frames_per_second=PLAN_ANIMATION_FPS)


COMMANDS = {"verify": _CmdVerify, "demo": _CmdDemo, "simulate": _CmdSimulate,
            "diagram": _CmdDiagram, "animate": _CmdAnimate,
            "compare-physics": _CmdComparePhysics, "teleop": _CmdTeleop,
            "campaign": _CmdCampaign, "plan": _CmdPlan}


def _OneLineWarnings(command):
    """A ``warnings.showwarning`` that prints each warning as one line,
    ``mm-drake <command>: warning: ...`` (Python's own shows the file, line and source)."""
    def Show(message, category, filename, lineno, file=None, line=None):
        stream = file if file is not None else sys.stderr
        try:
            stream.write(f"mm-drake {command}: warning: {_OneLine(message)}\n")
        except OSError:
            pass
    return Show


def _Run(argv: Sequence[str] | None) -> int:
    args = BuildParser().parse_args(argv)
    command = args.command
    shown = warnings.showwarning
    warnings.showwarning = _OneLineWarnings(command)
    try:
        return COMMANDS[command](args)
    except (_CommandError, ValueError, OSError, RuntimeError) as err:
        if isinstance(err, BrokenPipeError):
            raise
        message = err.strerror if isinstance(err, OSError) and err.strerror else err
        if isinstance(err, OSError) and err.filename:
            message = f"{message}: {err.filename}"
        print(f"mm-drake {command}: error: {_OneLine(message)} "
              f"(run 'mm-drake {command} --help' for the options)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mm-drake {command}: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = shown


def main(argv: Sequence[str] | None = None) -> int:
    """The ``mm-drake`` entry point: the exit status (argparse's own exits, ``--help`` and
    ``--version``, raise SystemExit as usual)."""
    try:
        try:
            return _Run(argv)
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        # The reader went away (`mm-drake verify | head -1`): as Python's documentation of
        # SIGPIPE advises, point stdout at devnull so that the flush at exit cannot fail again,
        # and end quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1

