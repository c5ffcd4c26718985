"""The ``mm-drake`` command line.

Subcommands:

- ``demo``: the paper's example end to end (the README's main job): prints the model and the
  verification table, then simulates the Figure 2 scenario and writes its figures and logs.
- ``simulate``: a robot's own scenario (the pioneer's: the paper's Figure 2; tiago's: a 6-D
  circle with a changing tool orientation, ``mm_drake.scenarios.tiago_example``) with a chosen
  trajectory, duration, gains and integrator accuracy; a progress bar; figures, logs
  (``.npz``, CSV) and a JSON summary.
- ``verify``: every model check as a table (``--json`` for machines); exit status 1 if any
  check fails.
- ``diagram``: the closed-loop system diagram from the real ``Diagram`` as ``.dot`` (and
  ``.svg`` where Graphviz's ``dot`` is installed).
- ``animate``: the same closed loop recorded in Meshcat (the robot's meshes), saved as one
  self-contained HTML file.
- ``compare-physics``: the wheel-level ideal model against its contact twin (Drake's contact
  simulation, ``mm_drake.contact``) on a circle driven from rest: comparison figures and a JSON
  summary (prediction error, slip, λ against the contact forces, odometry drift, the friction
  budget, the cost).
- ``campaign``: a Monte Carlo campaign file (``mm_drake.campaigns``) on one core, local worker
  processes or a Dask cluster, with a progress bar; resumable; a report with figures.

Every error (a bad option, an output that cannot be written, a simulation over its budget) is
one line on stderr, ``mm-drake <command>: error: ...``, with exit status 2; outputs are checked
before any work starts. A closed pipe (``mm-drake verify | head -1``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.kinematics.tasks import TaskPosture
    from mm_drake.robots.robot import Robot

__all__ = ["main", "BuildParser", "COMMANDS", "DEFAULT_ACCURACY", "DEFAULT_DURATION",
           "DEFAULT_INTEGRATOR", "DEFAULT_KD", "DEFAULT_KP", "DEFAULT_MAX_EVALUATIONS",
           "EstimateEvaluations", "MakeRobot"]

# The Figure 2 scenario's settings (``mm_drake.scenarios.paper_example.PAPER_EXAMPLE``; a test
# keeps them equal), stated here so that ``--help`` needs no import of Drake.
DEFAULT_DURATION = 20.0  # s
DEFAULT_KP = 4.0  # K_p = ω_n² I with ω_n = 2 rad/s
DEFAULT_KD = 4.0  # K_d = 2 ω_n I (critically damped)
DEFAULT_ACCURACY = 1e-6
DEFAULT_INTEGRATOR = "runge_kutta3"
#: ``animate``'s default duration [s]: half a lap, enough to watch (the HTML grows with it).
ANIMATE_DEFAULT_DURATION = 10.0
#: The loosest ``--accuracy``: Drake's integrators never use a looser one (they clamp a larger
#: target accuracy to 0.1), and at 10 % error the figures would show the integrator, not the
#: closed loop.
LOOSEST_ACCURACY = 0.1
#: Default ``--max-evaluations``: about 75 times what the whole 20 s Figure 2 run needs (6 639)
#: and some tens of seconds of work (benchmarks/bench_closed_loop.py gives the cost per
#: evaluation); a stiff closed loop (large gains) stops there with a one-line error instead of
#: running on for minutes.
DEFAULT_MAX_EVALUATIONS = 500_000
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
    if given their default value): ``simulate --scenario`` lets only those replace the file's
    fields. Each parser that has such an option starts ``explicit`` empty (``set_defaults``)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        given = frozenset(getattr(namespace, "explicit", ()))
        namespace.explicit = given | {self.dest}


def _AddRobotArgument(p):
    p.set_defaults(explicit=frozenset())
    p.add_argument("--robot", "--preset", dest="robot", default="pioneer",
                   help="a robot preset (pioneer = pioneer_cyton_5dof, tiago, ridgeback_ur5) or "
                        "a robot file (.toml, .yaml) naming a URDF (default: %(default)s)",
                   action=_StoreExplicit)


def _AddModelArguments(p):
    _AddRobotArgument(p)
    p.add_argument("--task", default=None,
                   help="task posture, e.g. planar_pose, position_xy, position, pose (default: "
                        "<the robot's own>: planar_pose for the pioneer, pose for tiago)")
    p.add_argument("--convention", default=None, choices=["standard", "modified"],
                   help="DH convention of the pioneer's table (default: <standard> for the "
                        "pioneer; other robots have none)")


def MakeRobot(spec: str, task: str | TaskPosture | None = None,
              convention: str | None = None) -> Robot:
    """The robot the command line's ``--robot`` names: a preset (``mm_drake.robots.PRESETS``) or
    a robot file (``mm_drake.robots.LoadRobotFile``); ``task`` (None: the robot's own) and, for
    the pioneer, ``convention`` (None: standard)."""
    from mm_drake.robots import MakeRobot as MakeAnyRobot
    from mm_drake.robots import PioneerCyton5Dof

    presets = _Presets()
    options = {} if task is None else {"task": task}
    if presets.get(spec) is PioneerCyton5Dof:
        options["convention"] = convention or "standard"
    elif convention is not None:
        raise ValueError(f"--convention is the DH convention of the pioneer's table; the "
                         f"robot {spec!r} has none")
    return MakeAnyRobot(spec, **options)


def _MakeRobot(args: argparse.Namespace) -> Robot:
    return MakeRobot(args.robot, args.task, args.convention)


_TRAJECTORIES = ("circle", "lemniscate")


def _AddSimulationArguments(p, default_duration):
    _AddRobotArgument(p)
    # The options simulate --scenario refuses or lets replace the file's fields record
    # whether they were given (_StoreExplicit).
    p.add_argument("--trajectory", default="circle", choices=_TRAJECTORIES,
                   help="desired end-effector path (default: %(default)s, the robot's "
                        "scenario: the Figure 2 circle for the pioneer, the 6-D circle for "
                        "tiago; lemniscate: the pioneer's figure-eight)", action=_StoreExplicit)
    p.add_argument("--duration", type=_PositiveFloat, default=default_duration,
                   help="simulated time in s (default: %(default)s)", action=_StoreExplicit)
    p.add_argument("--kp", type=_Gains, default=DEFAULT_KP,
                   help="K_p: a number (times I) or p comma-separated numbers (a diagonal) "
                        "(default: %(default)s = omega_n^2 with omega_n = 2 rad/s)",
                   action=_StoreExplicit)
    p.add_argument("--kd", type=_Gains, default=DEFAULT_KD,
                   help="K_d: a number or p comma-separated numbers "
                        "(default: %(default)s = 2 omega_n, critically damped)",
                   action=_StoreExplicit)
    p.add_argument("--accuracy", type=_RelativeAccuracy, default=DEFAULT_ACCURACY,
                   help="the integrator's relative target accuracy, in (0, "
                        f"{LOOSEST_ACCURACY:g}] (default: %(default)s)", action=_StoreExplicit)
    p.add_argument("--integrator", default=DEFAULT_INTEGRATOR,
                   help="Drake integration scheme (default: %(default)s)", action=_StoreExplicit)
    p.add_argument("--max-evaluations", type=_PositiveCount, default=DEFAULT_MAX_EVALUATIONS,
                   help="stop with an error after this many derivative evaluations, so that "
                        "a stiff closed loop (large gains) cannot run on for minutes "
                        "(default: %(default)s, 75 times the Figure 2 run)")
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
    _AddSimulationArguments(p, DEFAULT_DURATION)
    p.add_argument("--scenario", default=None, metavar="FILE",
                   help="run the scenario file FILE (.toml, .yaml; e.g. a campaign's worst run) "
                        "instead of the paper's; --duration, --kp, --kd, --accuracy and "
                        "--integrator, if given, replace its fields")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="write only the logs and summary")

    p = sub.add_parser("diagram", help="write the closed-loop system diagram (.dot, .svg) and "
                                       "the robot's kinematic sketch (Figure 1)")
    p.add_argument("--out", default="diagrams", help="output folder (default: %(default)s)")
    p.add_argument("--name", type=_FileStem, default="closed_loop",
                   help="file stem of the diagram, a plain name (default: %(default)s)")

    p = sub.add_parser("animate", help="record the closed loop in Meshcat as one HTML file")
    _AddSimulationArguments(p, ANIMATE_DEFAULT_DURATION)
    p.add_argument("--html", default=None,
                   help="the HTML file (default: <out>/animation.html)")

    p = sub.add_parser("compare-physics",
                       help="the ideal nonholonomic model against Drake's contact physics")
    p.add_argument("--robot", default="pioneer", choices=sorted(COMPARE_PHYSICS_ROBOTS),
                   help="a preset with wheel data, run at the wheel level (default: "
                        "%(default)s)")
    p.add_argument("--mu", type=_Friction, default=1.0,
                   help="Coulomb friction between the wheels and the floor (default: "
                        "%(default)s)")
    p.add_argument("--speed", type=_NonNegativeFloat, default=0.3,
                   help="the end effector's speed on the circle, m/s (default: %(default)s)")
    p.add_argument("--radius", type=_PositiveFloat, default=None,
                   help="the circle's radius, m (default: <1 for the pioneer, 1.5 for tiago>)")
    p.add_argument("--ramp-time", type=_PositiveFloat, default=3.0,
                   help="time to reach the speed from rest, s (default: %(default)s)")
    p.add_argument("--duration", type=_PositiveFloat, default=10.0,
                   help="simulated time, s (default: %(default)s)")
    p.add_argument("--time-step", type=_PositiveFloat, default=1e-3,
                   help="the contact plant's step, s (default: %(default)s)")
    p.add_argument("--approximation", default="sap", choices=["sap", "lagged", "similar"],
                   help="Drake's discrete contact approximation (default: %(default)s)")
    p.add_argument("--kp", type=_PositiveFloat, default=DEFAULT_KP,
                   help="K_p (times I) (default: %(default)s)")
    p.add_argument("--kd", type=_PositiveFloat, default=DEFAULT_KD,
                   help="K_d (times I) (default: %(default)s)")
    p.add_argument("--limits", action="store_true",
                   help="the controller respects the actuator limits of the description")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.add_argument("--animation", action="store_true",
                   help="also write physics_animation.html: both robots side by side in "
                        "Meshcat")
    p.add_argument("--out", default="out/compare_physics",
                   help="output folder (default: %(default)s)")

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
    return parser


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


def _RunChecks(robot, quick: bool):
    from mm_drake.analysis.verification import (
        RunClosedLoopChecks,
        RunDynamicsChecks,
        RunKinematicChecks,
    )

    results = RunKinematicChecks(robot, quick=quick) + RunDynamicsChecks(robot, quick=quick)
    if robot.model.task.name in ("planar_pose", "pose", "pose_so3"):
        results += RunClosedLoopChecks(robot, quick=quick)
    return results


def _CmdVerify(args: argparse.Namespace) -> int:
    """The robot's summary first (what was built: ``Robot.Summary``, its description warnings
    among its lines), then every check."""
    import warnings

    from mm_drake.robots import RobotDescriptionWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RobotDescriptionWarning)  # the summary lists them
        robot = _MakeRobot(args)
    summary = robot.Summary()
    if not args.json:
        print(summary.Format(), end="\n\n", flush=True)
    start = time.perf_counter()
    results = _RunChecks(robot, args.quick)
    elapsed = time.perf_counter() - start
    if args.json:
        print(json.dumps({"robot": summary.as_dict(), "model": repr(robot.model),
                          "seconds": elapsed, "passed": all(r.passed for r in results),
                          "checks": [r.as_dict() for r in results]}, indent=2))
    else:
        from mm_drake.analysis.verification import FormatChecks

        print(FormatChecks(results))
        print(f"({elapsed:.1f} s)")
    return 0 if all(r.passed for r in results) else 1


#: The robots with a scenario of their own (``simulate``, ``animate``): preset -> scenario.
ROBOT_SCENARIOS = {"pioneer": "paper", "pioneer_cyton_5dof": "paper", "tiago": "tiago"}


def _RobotScenario(args) -> str:
    """Which scenario ``simulate``/``animate`` run for ``--robot``: the paper's Figure 2 for the
    pioneer, mm_drake.scenarios.tiago_example for tiago; a clear error for any other robot."""
    name = ROBOT_SCENARIOS.get(args.robot)
    if name is None:
        what = ("a robot file" if args.robot not in _Presets() else f"the preset {args.robot!r}")
        raise ValueError(
            f"simulate and animate run a robot's own scenario: the pioneer's (the paper's "
            f"Figure 2, mm_drake/scenarios/paper_example.py) or tiago's (a 6-D circle with a "
            f"changing tool orientation, mm_drake/scenarios/tiago_example.py); {what} has none "
            f"(--robot {args.robot}): describe its run as an mm_drake.scenarios.scenario.Scenario "
            f"and call its Run(), or check the robot with 'mm-drake verify --robot "
            f"{args.robot}'")
    if name == "tiago" and args.trajectory != "circle":
        raise ValueError(f"--trajectory {args.trajectory} is the pioneer's; tiago's scenario "
                         "tracks its 6-D circle (--trajectory circle)")
    return name


def _Scenario(args, scenario="paper"):
    """The robot's scenario with the command line's settings: (config, trajectory, Kp, Kd)."""
    from dataclasses import replace

    if scenario == "tiago":
        from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

        config = replace(TIAGO_EXAMPLE, duration=args.duration, accuracy=args.accuracy,
                         integrator=args.integrator)
        return config, config.MakeTrajectory(), args.kp, args.kd

    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
    from mm_drake.trajectories import Lemniscate

    config = replace(PAPER_EXAMPLE, duration=args.duration, accuracy=args.accuracy,
                     integrator=args.integrator)
    if args.trajectory == "circle":
        trajectory = config.MakeTrajectory()
    else:
        # A figure-eight of half-width 1 m through the circle's start region, one lap per
        # period; the robot starts near its crossing point.
        trajectory = Lemniscate(config.center, config.radius, 2 * config.period,
                                heading="tangent", duration=config.duration)
    return config, trajectory, args.kp, args.kd


def EstimateEvaluations(eigenvalues: npt.ArrayLike, duration: float, accuracy: float,
                        log_period: float) -> float:
    """A rough count of the derivative evaluations runge_kutta3 needs (within a factor ~2 on
    the Figure 2 run and on gains up to K_p = 1e6): three per step, the steps the most of

    - one per log sample (the loggers end a step at every sample);
    - the explicit scheme's stability limit, |λ| h < 1.7 for the fastest error mode;
    - resolving each error mode λ while it is above the accuracy: c (1e-6/accuracy)^(1/3)
      steps per cycle (2π/|λ| s) for min(duration, ln(1/accuracy)/σ) s, σ = -Re λ its decay,
      c = 900 + 500 √(1 − ζ²) (1400 for an oscillating mode, 900 for a critically damped one;
      ζ = σ/|λ|), fitted to runge_kutta3 runs of the paper's robot.

    Measured against estimated: 6 639 / 6 000 (Figure 2, 20 s), 1.6e6 / 1.3e6 (K_p = 1e6,
    K_d = 4, 2 s), 28 000 / 33 000 (K_p = 1e4, K_d = 4, 0.5 s), 4 100 / 5 900 (K_p = 1e4,
    K_d = 200, 0.5 s).
    """
    rates = np.abs(eigenvalues)
    steps = [duration / log_period, duration * float(np.max(rates)) / 1.7]
    scale = (1e-6 / accuracy) ** (1.0 / 3.0)
    for lam in eigenvalues:
        sigma = max(-float(lam.real), 1e-12)
        zeta = min(1.0, sigma / abs(lam))
        per_cycle = (900.0 + 500.0 * math.sqrt(1.0 - zeta**2)) * scale
        persists = min(duration, math.log(1.0 / accuracy) / sigma)
        steps.append(abs(lam) * persists / (2 * math.pi) * per_cycle)
    return 3.0 * max(steps)


def _WarnIfStiff(command, model, config, Kp, Kd, max_evaluations):
    """One line on stderr when the gains, not the duration, would set the simulation's cost:
    error modes far faster than the logs resolve, many more evaluations than the 100 Hz logs
    alone need, or more than the budget."""
    from mm_drake.control.gains import PredictedTaskEigenvalues, ValidateGain

    p = model.num_task_coordinates()
    Kp, Kd = ValidateGain("Kp", Kp, p), ValidateGain("Kd", Kd, p)
    eigenvalues = PredictedTaskEigenvalues(Kp, Kd)
    fastest = eigenvalues[int(np.argmax(np.abs(eigenvalues)))]
    omega_n = math.sqrt(float(np.max(np.linalg.eigvalsh(Kp))))
    zeta = -float(fastest.real) / abs(fastest)
    estimate = EstimateEvaluations(eigenvalues, config.duration, config.accuracy,
                                    config.log_period)
    needed = 3.0 * config.duration / config.log_period
    if estimate > max_evaluations or (estimate >= 100_000 and estimate > 10 * needed):
        over = (f", over the budget --max-evaluations {max_evaluations}"
                if estimate > max_evaluations else "")
        print(f"mm-drake {command}: warning: stiff gains: error modes up to "
              f"{abs(fastest):.3g} rad/s (omega_n = {omega_n:.3g} rad/s, zeta = {zeta:.2g}) "
              f"need roughly {estimate:.1e} derivative evaluations for {config.duration:g} s"
              f"{over} ({config.duration:g} s logged at {1 / config.log_period:g} Hz alone "
              f"need ~{needed:.0e})", file=sys.stderr)
        return True
    return False


#: The options ``simulate --scenario`` may combine with the file (they replace its fields).
_SCENARIO_OVERRIDES = {"duration": "duration", "accuracy": "accuracy",
                       "integrator": "integrator", "kp": "Kp", "kd": "Kd"}


def _ScenarioFromFile(args):
    """The scenario of ``--scenario`` with the options given on the command line applied."""
    from dataclasses import replace

    from mm_drake.scenarios.scenario import LoadScenario

    explicit = getattr(args, "explicit", frozenset())
    for option in ("robot", "trajectory"):
        if option in explicit:
            raise ValueError(f"--{option} cannot be combined with --scenario: the scenario file "
                             f"names the {option} (edit the file instead)")
    scenario = LoadScenario(args.scenario)
    changes = {field: getattr(args, dest) for dest, field in _SCENARIO_OVERRIDES.items()
               if dest in explicit}
    if ("Kp" in changes) != ("Kd" in changes):
        Kp, Kd = scenario.Gains()
        changes.setdefault("Kp", Kp)
        changes.setdefault("Kd", Kd)
    if "Kp" in changes:
        changes["natural_frequency"] = None
    scenario = replace(scenario, **changes) if changes else scenario
    if scenario.log_period is None:
        raise ValueError(f"scenario file {args.scenario}: simulate writes logs and figures; "
                         "its log_period must be a number of seconds, not none")
    return scenario


def _SimulateScenarioFile(command, args, progress_bar: bool):
    scenario = _ScenarioFromFile(args)
    robot = scenario.MakeRobot()
    closed_loop = scenario.Build(robot)
    Kp, Kd = scenario.Gains()
    _WarnIfStiff(command, robot.model, scenario, Kp, Kd, args.max_evaluations)
    q0, eta0 = scenario.InitialState(robot.model, closed_loop.trajectory)
    result = _SimulateWithProgress(closed_loop, scenario, q0, eta0, progress_bar,
                                   args.max_evaluations)
    return closed_loop, result


def _SimulateScenario(command, args, progress_bar: bool):
    from mm_drake.systems.closed_loop import BuildClosedLoop

    if getattr(args, "scenario", None):
        return _SimulateScenarioFile(command, args, progress_bar)
    robot = MakeRobot(args.robot)
    scenario = _RobotScenario(args)
    config, trajectory, Kp, Kd = _Scenario(args, scenario)
    model = robot.model
    if scenario == "tiago":
        from mm_drake.scenarios.tiago_example import BuildTiagoExample

        closed_loop = BuildTiagoExample(config, robot=robot, Kp=Kp, Kd=Kd)
    else:
        closed_loop = BuildClosedLoop(
            robot, trajectory, Kp, Kd, null_space=config.null_space,
            null_space_damping=config.null_space_damping,
            manipulability_gain=config.manipulability_gain, log_period=config.log_period,
            desired_input=config.desired_input)
    _WarnIfStiff(command, model, config, Kp, Kd, args.max_evaluations)
    q0 = np.array(config.q0)
    if args.trajectory != "circle":
        # Start with the end effector 0.1 m off the path's start and at rest.
        r0 = trajectory.value(0.0)[:, 0]
        q0 = np.array([0.0, 0.0, r0[2], 0.25, -0.25])
        q0[:2] += r0[:2] - model.CalcPosture(q0)[:2] + [0.1, -0.05]
    result = _SimulateWithProgress(closed_loop, config, q0, config.eta0, progress_bar,
                                   args.max_evaluations)
    return closed_loop, result


def _SimulateWithProgress(closed_loop, config, q0, eta0, progress_bar, max_evaluations):
    """``Simulate`` with ``config``'s duration, integrator and accuracy, a progress bar and the
    evaluation budget (over it: one line saying how far the run got)."""
    from mm_drake.systems.closed_loop import Simulate, SimulationBudgetError

    bar = None
    callback = None
    if progress_bar:
        from tqdm import tqdm

        bar = tqdm(total=config.duration, unit="s sim", desc="simulating",
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]")

        def callback(t, duration):
            if t - bar.n >= 0.05 or t >= duration:
                bar.update(t - bar.n)
    try:
        return Simulate(closed_loop, config.duration, q0=q0, eta0=eta0,
                        integrator=config.integrator, accuracy=config.accuracy,
                        progress=callback, max_derivative_evaluations=max_evaluations)
    except SimulationBudgetError as err:
        raise _CommandError(
            f"the simulation stopped at t = {err.time:.4g} s of {err.duration:g} s after "
            f"{err.derivative_evaluations} derivative evaluations ({err.wall_time:.1f} s), "
            f"over the budget --max-evaluations {max_evaluations}; large gains make the "
            "closed loop stiff: lower --kp/--kd, loosen --accuracy, shorten --duration, or "
            "raise --max-evaluations") from None
    finally:
        if bar is not None:
            bar.close()


#: Files ``_WriteSimulation`` writes besides the figures.
_SIMULATION_FILES = ("simulation.npz", "simulation.csv", "summary.json")


def _WriteSimulation(closed_loop, result, out: Path, figures: bool, extra_files=()) -> dict:
    """Logs, figures and summary.json (whose "files" lists every file written, itself and
    ``extra_files`` included)."""
    from mm_drake.analysis.verification import HasJointLimits, JointLimitMargin
    from mm_drake.scenarios.paper_example import Summarize

    files = [result.SaveNpz(out / "simulation.npz"), result.SaveCsv(out / "simulation.csv")]
    limited = HasJointLimits(closed_loop.robot)
    if figures:
        from mm_drake.analysis.plots import PlotJointLimits, WritePaperFigures

        files += WritePaperFigures(result, out, damping_threshold=(
            closed_loop.controller.singularity_damping.threshold))
        if limited:
            law = closed_loop.controller.law
            files += PlotJointLimits(result, closed_loop.robot.position_limits(), out,
                                     margin=law.limit_margin if law.position_limits else None)
    summary = Summarize(result, closed_loop.model)
    if limited:
        summary["min_joint_limit_margin"] = JointLimitMargin(closed_loop.robot, result.q)
        summary["units"]["min_joint_limit_margin"] = "m or rad"
    summary_path = out / "summary.json"
    summary["files"] = [str(f) for f in [*extra_files, *files, summary_path]]
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _Vector(values, units) -> str:
    if len(set(units)) == 1:
        return "[" + ", ".join(f"{x:+.3e}" for x in values) + f"] {units[0]}"
    return "[" + ", ".join(f"{x:+.3e} {u}" for x, u in zip(values, units)) + "]"


def _PrintSummary(summary: dict):
    u = summary["units"]
    print(f"initial error r~(0)          {_Vector(summary['initial_error'], u['initial_error'])}")
    print(f"final error r~(T)            {_Vector(summary['final_error'], u['final_error'])}")
    print(f"peak |r~| over the last 5 s  "
          f"{_Vector(summary['max_abs_error_last_5_s'], u['max_abs_error_last_5_s'])}")
    print(f"peak |tau|                   {_Vector(summary['max_abs_tau'], u['max_abs_tau'])}")
    print(f"peak base speed              {summary['max_base_speed']:.3f} {u['max_base_speed']}")
    if summary["max_abs_lambda"]:
        print(f"peak |lambda|                "
              f"{_Vector(summary['max_abs_lambda'], u['max_abs_lambda'])}")
    print(f"min manipulability           {summary['min_manipulability']:.4f} "
          f"{u['min_manipulability']}")
    if "min_joint_limit_margin" in summary:
        print(f"min margin to joint limits   {summary['min_joint_limit_margin']:.4f} "
              f"{u['min_joint_limit_margin']}")
    print(f"steps, derivative evals      {summary['steps']}, "
          f"{summary['derivative_evaluations']}")
    print(f"wall time, real-time factor  {summary['wall_time']:.2f} s, "
          f"{summary['real_time_factor']:.1f}")


def _FigureNames():
    from mm_drake.analysis.plots import FIGURE_FORMATS, FIGURE_STEMS

    return [f"{stem}.{fmt}" for stem in (*FIGURE_STEMS, "joint_limits")
            for fmt in FIGURE_FORMATS]


def _CmdSimulate(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    _CheckTargets(out, [*_SIMULATION_FILES, *([] if args.no_figures else _FigureNames())],
                  "--out")
    closed_loop, result = _SimulateScenario("simulate", args,
                                            progress_bar=not args.no_progress)
    summary = _WriteSimulation(closed_loop, result, out, figures=not args.no_figures)
    _PrintSummary(summary)
    print(f"wrote {len(summary['files'])} files to {out}/ (listed in summary.json)")
    return 0


#: The configuration drawn in diagrams/robot_sketch.* (the paper's Figure 1 is a sketch of
#: the chain; any q shows its frames): base at (0.3, 0.2) turned 1.3 rad, so that from the
#: sketch's default view the axle runs across the line of sight and both wheels show; arm bent.
SKETCH_Q = (0.3, 0.2, 1.3, 0.6, -0.9)


def _CmdDiagram(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    names = [f"{args.name}.dot", f"{args.name}.svg", f"{_SKETCH_STEM}.svg",
             f"{_SKETCH_STEM}.png"]
    _CheckTargets(out, names, "--out")
    from mm_drake.analysis.visualization import DiagramToGraphviz, SaveKinematicSketch
    from mm_drake.scenarios.paper_example import BuildPaperExample

    closed_loop = BuildPaperExample()
    dot_path, svg_path = out / names[0], out / names[1]
    for path in (dot_path, svg_path):  # a plain stem cannot leave --out; say so if it did
        if path.resolve().parent != out.resolve():
            raise _CommandError(f"--name {args.name!r} would write outside --out")
    files = DiagramToGraphviz(closed_loop.diagram, dot_path, svg_path)
    print(f"wrote {files.dot_path}")
    if files.svg_path is not None:
        print(f"wrote {files.svg_path}")
    else:
        print(f"no SVG: {files.svg_skipped_reason}")
    for name in names[2:]:
        path = SaveKinematicSketch(closed_loop.model, SKETCH_Q, out / name)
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

    closed_loop, result = _SimulateScenario("animate", args, progress_bar=False)
    # The end effector's positions: (x, y) of a planar task (drawn at the end effector's
    # height), (x, y, z) of a task that has them.
    names = closed_loop.model.task_coordinate_names()
    columns = 3 if tuple(names[:3]) == ("x_E", "y_E", "z_E") else 2
    SaveAnimationHtml(html, result.times, result.q, robot=closed_loop.robot,
                      r_desired_path=result.r_d[:, :columns],
                      r_actual_path=result.r[:, :columns])
    print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB, {result.times[-1]:.1f} s of "
          "motion); open it in a browser")
    return 0


def _CmdDemo(args: argparse.Namespace) -> int:
    out = _PrepareFolder(args.out, "--out")
    _CheckTargets(out, ["model.tex", "verification.json", *_SIMULATION_FILES, *_FigureNames()],
                  "--out")
    from mm_drake.analysis.printing import FormatModel, ModelLatexDocument
    from mm_drake.analysis.verification import FormatChecks
    from mm_drake.robots import PioneerCyton5Dof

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
    results = _RunChecks(robot, args.quick)
    print(FormatChecks(results))
    verification_path = out / "verification.json"
    verification_path.write_text(json.dumps([r.as_dict() for r in results], indent=2) + "\n")
    print()
    print("=" * 100)
    print("The paper's Figure 2 scenario (mm_drake/scenarios/paper_example.py)")
    print("=" * 100)
    sim_args = argparse.Namespace(
        robot="pioneer_cyton_5dof", trajectory="circle",
        duration=5.0 if args.quick else DEFAULT_DURATION, kp=DEFAULT_KP, kd=DEFAULT_KD,
        accuracy=DEFAULT_ACCURACY, integrator=DEFAULT_INTEGRATOR,
        max_evaluations=DEFAULT_MAX_EVALUATIONS)
    closed_loop, result = _SimulateScenario("demo", sim_args,
                                            progress_bar=sys.stderr.isatty())
    summary = _WriteSimulation(closed_loop, result, out, figures=True,
                               extra_files=[latex_path, verification_path])
    _PrintSummary(summary)
    print(f"\nwrote to {out}/:")
    for f in summary["files"]:
        print(f"  {f}")
    return 0 if all(r.passed for r in results) else 1


#: compare-physics's robots and their scenario settings: the arm's posture at the start, the
#: controller's null-space term, the circle's radius (the pioneer's arm straight ahead; TIAGo's
#: arm folded in front of it, away from its joint limits and singularities).
COMPARE_PHYSICS_ROBOTS = {
    "pioneer": {"arm_posture": None, "null_space": "manipulability", "radius": 1.0},
    "tiago": {"arm_posture": (0.15, 0.2, -0.3, -1.2, 1.8, -1.5, 0.8, 0.0),
              "null_space": "damping", "radius": 1.5},
}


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
    from mm_drake.contact.scenarios import CircleScenario
    from mm_drake.contact.twin import ContactParameters
    from mm_drake.robots import MakeRobot as MakeAnyRobot

    settings = COMPARE_PHYSICS_ROBOTS[args.robot]
    robot = MakeAnyRobot(args.robot, wheel_level=True)
    scenario = CircleScenario(robot, radius=args.radius or settings["radius"], speed=args.speed,
                              ramp_time=args.ramp_time, duration=args.duration,
                              arm_posture=settings["arm_posture"], Kp=args.kp, Kd=args.kd)
    parameters = ContactParameters(mu=args.mu, time_step=args.time_step,
                                   approximation=args.approximation)
    comparison = ComparePhysics(robot, scenario, parameters,
                                actuator_limits=True if args.limits else None,
                                null_space=settings["null_space"])
    summary = comparison.Summary()
    files = [] if args.no_figures else WriteComparisonFigures(comparison, out)
    if args.animation:
        from mm_drake.contact.visualization import SaveComparisonAnimationHtml

        files.append(SaveComparisonAnimationHtml(out / animation[0], comparison))
    summary_path = out / "summary.json"
    summary["files"] = [str(f) for f in [*files, summary_path]]
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    e, b = summary["prediction_error"], summary["friction_budget"]
    print(f"{summary['robot']}, mu = {args.mu:g}, {summary['duration']:.1f} s, the base travels "
          f"{summary['distance_travelled']:.2f} m")
    print(f"prediction error (end effector)  {e['end_effector_max']:.3e} m = "
          f"{e['end_effector_max_percent_of_distance']:.3f} % of its distance; base "
          f"{e['base_max']:.3e} m = {e['base_max_percent_of_distance']:.3f} %")
    print(f"ideal model holds                {'yes' if summary['ideal_model_holds'] else 'NO'}")
    print(f"friction budget                  {b['budget']:.3f} m/s^2 (mu g x "
          f"{b['wheel_weight_share']:.3f} on the driven wheels); peak base acceleration "
          f"{b['peak_base_acceleration']:.3f} m/s^2 = {b['peak_over_budget']:.2f} of it")
    print(f"lateral slip (max, left/right)   {summary['slip']['lateral_max'][0]:.2e}, "
          f"{summary['slip']['lateral_max'][1]:.2e} m/s (v w dt artefact "
          f"{summary['slip']['discrete_artefact_max']:.2e})")
    print(f"odometry drift (final)           "
          f"{summary['odometry_drift']['position_final']:.3e} m = "
          f"{summary['odometry_drift']['position_final_percent_of_distance']:.3f} %")
    c = summary["cost"]
    print(f"cost                             contact {c['contact_wall_time']:.2f} s (real-time "
          f"factor {c['contact_real_time_factor']:.1f}), {c['contact_over_ideal']:.1f} x the "
          "ideal closed loop")
    print(f"wrote {len(summary['files'])} files to {out}/ (listed in summary.json)")
    return 0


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
    print(f"ran {info['ran']} runs in {info['wall_time']:.1f} s ({rate:.1f} runs/min); "
          f"{len(results)} of {len(campaign)} done")
    print(f"success rate {report['success_rate']:.3f} ({report['ok']} ok, {report['failed']} "
          f"failed{': ' if report['failures'] else ''}"
          f"{', '.join(f'{k} {v}' for k, v in sorted(report['failures'].items()))})")
    for entry in report["worst"][:3]:
        if entry.get("scenario_file"):
            print(f"  worst: run {entry['index']} ({entry['status']}): mm-drake simulate "
                  f"--scenario {entry['scenario_file']}")
    print(f"wrote {out}/runs.jsonl, {out}/report.json and {len(report['files']) - 1} more files")
    return 0


COMMANDS = {"verify": _CmdVerify, "demo": _CmdDemo, "simulate": _CmdSimulate,
            "diagram": _CmdDiagram, "animate": _CmdAnimate,
            "compare-physics": _CmdComparePhysics, "campaign": _CmdCampaign}


def _Run(argv: Sequence[str] | None) -> int:
    args = BuildParser().parse_args(argv)
    command = args.command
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


if __name__ == "__main__":
    sys.exit(main())
