"""``mm-drake verify``: every model check of a robot (``--robot``, or the robot of
``--scenario FILE``), after the robot's summary, as a table or JSON; exit status 1 if any
check fails."""

from __future__ import annotations

import argparse
import time
import warnings

from mm_drake.cli.arguments import AddRobotArgument, LoadScenarioFile
from mm_drake.files import JsonText


def _Presets():
    from mm_drake.robots import PRESETS

    return PRESETS


def _AddModelArguments(p):
    AddRobotArgument(p, "check the robot of the scenario file FILE (its robot and "
                        "robot_options) (default: <--robot>)")
    p.add_argument("--task", default=None,
                   help="task posture, e.g. planar_pose, position_xy, position, pose (default: "
                        "<the robot's own>: planar_pose for the pioneer, pose_so3 for the "
                        "others)")
    p.add_argument("--convention", default=None, choices=["standard", "modified"],
                   help="DH convention of the pioneer's table (default: <standard> for the "
                        "pioneer; other robots have none)")


def _CheckConvention(spec, convention):
    """``--convention`` is the pioneer's alone."""
    from mm_drake.robots import PioneerCyton5Dof

    if convention is not None and _Presets().get(spec) is not PioneerCyton5Dof:
        raise ValueError(f"--convention is the DH convention of the pioneer's table; the "
                         f"robot {spec!r} has none")


def VerifyCommand(args: argparse.Namespace) -> int:
    """The robot's summary first (what was built: ``Robot.Summary``, its description warnings
    among its lines), then every check."""
    from mm_drake.analysis.verification import RunChecks
    from mm_drake.robots import MakeRobot, RobotDescriptionWarning

    scenario = LoadScenarioFile(args, refused=("robot",))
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


def AddVerifyParser(sub: argparse._SubParsersAction) -> None:
    """The ``verify`` command's parser, added to ``sub``."""
    p = sub.add_parser("verify", help="run every model check and print a table")
    _AddModelArguments(p)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--quick", action="store_true", help="fewer random samples per check")
