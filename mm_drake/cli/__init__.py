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

The command line is thin: what a command runs is the library's (scenarios, robots, checks,
plans, comparisons, campaigns, sessions); this package turns options into those objects and
their results into lines and files, one module per idea: :mod:`~mm_drake.cli.arguments`
(the parser, argument types, shared options), :mod:`~mm_drake.cli.outputs` (outputs checked
before any work), :mod:`~mm_drake.cli.report` (the printed summaries), :mod:`~mm_drake.cli.runs`
(the run of a scenario with the options given), and one module per command family
(:mod:`~mm_drake.cli.verify`, :mod:`~mm_drake.cli.simulate` for demo, simulate, diagram and
animate, :mod:`~mm_drake.cli.compare_physics`, :mod:`~mm_drake.cli.teleop`,
:mod:`~mm_drake.cli.campaign`, :mod:`~mm_drake.cli.plan`).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from mm_drake.cli.arguments import CommandError, OneLine, Parser
from mm_drake.cli.campaign import AddCampaignParser, CampaignCommand
from mm_drake.cli.compare_physics import (
    COMPARE_PHYSICS_FRICTION_SAFETY,
    COMPARE_PHYSICS_MAX_WALL_TIME,
    AddComparePhysicsParser,
    ComparePhysicsCommand,
)
from mm_drake.cli.plan import AddPlanParser, PlanCommand
from mm_drake.cli.simulate import (
    AddAnimateParser,
    AddDemoParser,
    AddDiagramParser,
    AddSimulateParser,
    AnimateCommand,
    DemoCommand,
    DiagramCommand,
    SimulateCommand,
)
from mm_drake.cli.teleop import AddTeleopParser, TeleopCommand
from mm_drake.cli.verify import AddVerifyParser, VerifyCommand

__all__ = ["main", "BuildParser", "COMMANDS", "COMPARE_PHYSICS_FRICTION_SAFETY",
           "COMPARE_PHYSICS_MAX_WALL_TIME"]


def BuildParser() -> argparse.ArgumentParser:
    """The ``mm-drake`` parser: ``--version`` and one sub-parser per command, each added by
    its command's module."""
    parser = Parser(prog="mm-drake", description=(
        "Wheeled mobile manipulators as stationary manipulators with nonholonomic joints."))
    parser.add_argument("--version", action="version", version=f"mm-drake {_Version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for Add in (AddVerifyParser, AddDemoParser, AddSimulateParser, AddDiagramParser,
                AddAnimateParser, AddComparePhysicsParser, AddTeleopParser, AddCampaignParser,
                AddPlanParser):
        Add(sub)
    return parser


def _Version() -> str:
    from mm_drake import __version__

    return __version__


COMMANDS = {"verify": VerifyCommand, "demo": DemoCommand, "simulate": SimulateCommand,
            "diagram": DiagramCommand, "animate": AnimateCommand,
            "compare-physics": ComparePhysicsCommand, "teleop": TeleopCommand,
            "campaign": CampaignCommand, "plan": PlanCommand}


def _OneLineWarnings(command):
    """A ``warnings.showwarning`` that prints each warning as one line,
    ``mm-drake <command>: warning: ...`` (Python's own shows the file, line and source)."""
    def Show(message, category, filename, lineno, file=None, line=None):
        stream = file if file is not None else sys.stderr
        try:
            stream.write(f"mm-drake {command}: warning: {OneLine(message)}\n")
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
    except (CommandError, ValueError, OSError, RuntimeError) as err:
        if isinstance(err, BrokenPipeError):
            raise
        message = err.strerror if isinstance(err, OSError) and err.strerror else err
        if isinstance(err, OSError) and err.filename:
            message = f"{message}: {err.filename}"
        print(f"mm-drake {command}: error: {OneLine(message)} "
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
