"""``mm-drake teleop``: the robot driven from the browser in real time
(``mm_drake.teleop``), the session saved as a run with the scenario file that replays it."""

from __future__ import annotations

import argparse
import sys

from mm_drake.cli import runs
from mm_drake.cli.arguments import (
    AddControllerArguments,
    AddRobotArgument,
    Gains,
    Port,
    PositiveFloat,
    StoreExplicit,
)
from mm_drake.cli.outputs import CheckTargets, PrepareFile, PrepareFolder
from mm_drake.cli.report import Count, QpLines


def TeleopCommand(args: argparse.Namespace) -> int:
    """A live session (``mm_drake.teleop``): the robot's (or the scenario file's) start and
    controller, the QP unless --controller says otherwise; the page's URL first, then the
    session until Stop, Ctrl-C or --duration; then the saved run and how to replay it."""
    from mm_drake.systems.run_metrics import QpSummary
    from mm_drake.teleop import SESSION_FILES, TeleopSession

    out = PrepareFolder(args.out, "--out")
    CheckTargets(out, SESSION_FILES, "--out")
    html = PrepareFile(args.html, "--html", (".html", ".htm")) if args.html else None
    if args.controller is None:
        args.controller = "qp"
    run = runs.PreparedRun("teleop", args)
    robot = run.Robot()
    session = TeleopSession(run.scenario, robot=robot, port=args.port,
                            filter_frequency=args.filter_frequency,
                            realtime_rate=args.realtime_rate,
                            frame_period=1.0 / args.frame_rate)
    for note in run.notes:
        print(f"mm-drake teleop: note: {note}", file=sys.stderr)
    print(f"{robot.name}: from the start of {run.origin}, under "
          f"{runs.ControllerWords(session.scenario)}; the target filtered at "
          f"{args.filter_frequency:g} rad/s")
    print(f"open {session.url} : the sliders move the target (offsets from the start pose); "
          "Stop (Escape) or Ctrl-C ends the session", flush=True)
    report = session.Run(duration=args.duration)
    print(f"stopped by {report.stopped_by} at t = {report.duration:.3f} s after "
          f"{report.wall_time:.2f} s: achieved real-time rate {report.realtime_rate:.3f} "
          f"(target {report.target_realtime_rate:g}); the target moved "
          f"{Count(report.target_changes, 'time')}", flush=True)
    files = session.Save(out, html=html)
    for line in QpLines(QpSummary(session.Result())):
        print(line)
    replay = out / "scenario.yaml"
    print(f"wrote {Count(len(files), 'file')} to {out}/; replay the session: mm-drake "
          f"simulate --scenario {replay}")
    session.Close([f"session ended at t = {report.duration:.2f} s ({report.stopped_by}); "
                   f"saved to {out}"])
    return 0


def AddTeleopParser(sub: argparse._SubParsersAction) -> None:
    """The ``teleop`` command's parser, added to ``sub``."""
    p = sub.add_parser("teleop", help="drive the robot from the browser, in real time (a live "
                                      "Meshcat page), and save the session as a replayable run")
    AddRobotArgument(p, "start from the scenario file FILE: its robot, start, gains, controller "
                        "and scene (its trajectory is not used; the options given replace its "
                        "fields) (default: <the robot's run's start and gains>)")
    p.add_argument("--kp", type=Gains, default=None,
                   help="K_p: a number (times I) or p comma-separated numbers (default: <the "
                        "scenario's>: 4 for the robots' runs)", action=StoreExplicit)
    p.add_argument("--kd", type=Gains, default=None,
                   help="K_d: a number or p comma-separated numbers (default: <the "
                        "scenario's>: 4 for the robots' runs)", action=StoreExplicit)
    AddControllerArguments(p, default="qp; the analytic law is sampled at the QP's period")
    p.add_argument("--port", type=Port, default=None,
                   help="the page's port, on localhost only (default: <the first free port "
                        "from 7000>; 0: any free port)")
    p.add_argument("--duration", type=PositiveFloat, default=None,
                   help="end the session after this much simulated time, s (default: <none: "
                        "the page's Stop button or Ctrl-C ends it>)")
    p.add_argument("--realtime-rate", type=PositiveFloat, default=1.0,
                   help="simulated seconds per wall-clock second (default: %(default)s)")
    p.add_argument("--filter-frequency", type=PositiveFloat, default=2.0,
                   help="omega [rad/s] of the critically damped filter that turns the target "
                        "into the desired motion (default: %(default)s: 99 %% of a step in "
                        "3.3 s)")
    p.add_argument("--frame-rate", type=PositiveFloat, default=1.0 / 0.032,
                   help="page updates per second of simulated time (rounded to whole control "
                        "periods); lower it for a browser that cannot keep up, e.g. software "
                        "rendering (default: 31.25, one every 32 ms)")
    p.add_argument("--out", default="out/teleop",
                   help="where the session is saved: scenario.yaml (replays it), "
                        "simulation.npz/.csv, summary.json (default: %(default)s)")
    p.add_argument("--html", default=None,
                   help="also write a Meshcat recording of the session to this .html file")
