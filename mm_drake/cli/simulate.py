"""The commands that run a scenario and write what it did: ``demo`` (the paper's example
end to end: the model, the checks, the Figure 2 run), ``simulate`` (logs, figures, summary),
``diagram`` (the closed loop's system diagram and the robot's kinematic sketch) and
``animate`` (a Meshcat recording as one HTML file)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from mm_drake.cli import runs
from mm_drake.cli.arguments import (
    SKETCH_STEM,
    AddControllerArguments,
    AddRobotArgument,
    AddSimulationArguments,
    CommandError,
    FileStem,
)
from mm_drake.cli.outputs import CheckTargets, PrepareFile, PrepareFolder
from mm_drake.cli.report import Count, PrintSummary
from mm_drake.files import JsonText
from mm_drake.scenarios.cost import DEFAULT_MAX_EVALUATIONS


def SimulateCommand(args: argparse.Namespace) -> int:
    out = PrepareFolder(args.out, "--out")
    CheckTargets(out, [*runs.SIMULATION_FILES, *([] if args.no_figures else runs.FigureNames())],
                 "--out")
    _, closed_loop, result = runs.SimulateScenario("simulate", args,
                                                   progress_bar=not args.no_progress)
    summary = runs.WriteSimulation(closed_loop, result, out, figures=not args.no_figures)
    PrintSummary(summary)
    print(f"wrote {Count(len(summary['files']), 'file')} to {out}/ (listed in "
          "summary.json)")
    return 0


#: The configuration drawn in diagrams/robot_sketch.* for the paper's robot (the paper's
#: Figure 1 is a sketch of the chain; any q shows its frames): base at (0.3, 0.2) turned
#: 1.3 rad, so that from the sketch's default view the axle runs across the line of sight and
#: both wheels show; arm bent. Other robots are drawn at their run's start.
SKETCH_Q = (0.3, 0.2, 1.3, 0.6, -0.9)


def DiagramCommand(args: argparse.Namespace) -> int:
    out = PrepareFolder(args.out, "--out")
    names = [f"{args.name}.dot", f"{args.name}.svg", f"{SKETCH_STEM}.svg",
             f"{SKETCH_STEM}.png"]
    CheckTargets(out, names, "--out")
    for path in (out / names[0], out / names[1]):  # a plain stem cannot leave --out
        if path.resolve().parent != out.resolve():
            raise CommandError(f"--name {args.name!r} would write outside --out")
    from mm_drake.analysis.graphviz import DiagramToGraphviz
    from mm_drake.analysis.sketch import SaveKinematicSketch
    from mm_drake.kinematics.chain import SerialChain
    from mm_drake.robots import PioneerCyton5Dof

    run = runs.PreparedRun("diagram", args)
    robot = run.Robot()
    closed_loop = run.scenario.Build(robot)
    dot_path, svg_path = out / names[0], out / names[1]
    files = DiagramToGraphviz(closed_loop.diagram, dot_path, svg_path)
    print(f"{robot.name}: the closed loop of {run.origin} under "
          f"{runs.ControllerWords(run.scenario)}")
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


def AnimateCommand(args: argparse.Namespace) -> int:
    if args.html:
        html = PrepareFile(args.html, "--html", (".html", ".htm"))
    else:
        out = PrepareFolder(args.out, "--out")
        CheckTargets(out, ["animation.html"], "--out")
        html = out / "animation.html"
    from mm_drake.analysis.animation import SaveAnimationHtml

    run, closed_loop, result = runs.SimulateScenario("animate", args, progress_bar=False)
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
    drawn = (f", the scene's {Count(len(scene.obstacles), 'obstacle')} drawn"
             if scene is not None else "")
    print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB, {result.times[-1]:.1f} s of "
          f"motion{drawn}); open it in a browser")
    return 0


def DemoCommand(args: argparse.Namespace) -> int:
    out = PrepareFolder(args.out, "--out")
    CheckTargets(out, ["model.tex", "verification.json", *runs.SIMULATION_FILES,
                       *runs.FigureNames()], "--out")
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
    scenario = replace(PAPER_EXAMPLE, duration=5.0) if args.quick else PAPER_EXAMPLE
    closed_loop = scenario.Build(robot)
    result = runs.SimulateWithProgress(closed_loop, scenario, sys.stderr.isatty(),
                                       DEFAULT_MAX_EVALUATIONS)
    summary = runs.WriteSimulation(closed_loop, result, out, figures=True,
                                   extra_files=[latex_path, verification_path])
    PrintSummary(summary)
    print(f"\nwrote to {out}/:")
    for f in summary["files"]:
        print(f"  {f}")
    return 0 if all(r.passed for r in results) else 1


def AddDemoParser(sub: argparse._SubParsersAction) -> None:
    """The ``demo`` command's parser, added to ``sub``."""
    p = sub.add_parser("demo", help="the paper's example end to end (model, checks, figures)")
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="fewer samples, and 5 s of simulation instead of the scenario's 20 s")


def AddSimulateParser(sub: argparse._SubParsersAction) -> None:
    """The ``simulate`` command's parser, added to ``sub``."""
    p = sub.add_parser("simulate", help="simulate the closed loop and write figures and logs")
    AddSimulationArguments(p, animate=False)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="write only the logs and summary")


def AddDiagramParser(sub: argparse._SubParsersAction) -> None:
    """The ``diagram`` command's parser, added to ``sub``."""
    p = sub.add_parser("diagram", help="write the closed-loop system diagram (.dot, .svg) and "
                                       "the robot's kinematic sketch (Figure 1)")
    AddRobotArgument(p, "draw the closed loop of the scenario file FILE (default: <the robot's "
                        "run>)")
    AddControllerArguments(p)
    p.add_argument("--out", default="diagrams", help="output folder (default: %(default)s)")
    p.add_argument("--name", type=FileStem, default="closed_loop",
                   help="file stem of the diagram, a plain name (default: %(default)s)")


def AddAnimateParser(sub: argparse._SubParsersAction) -> None:
    """The ``animate`` command's parser, added to ``sub``."""
    p = sub.add_parser("animate", help="record the closed loop in Meshcat as one HTML file")
    AddSimulationArguments(p, animate=True)
    p.add_argument("--html", default=None,
                   help="the HTML file (default: <out>/animation.html)")
