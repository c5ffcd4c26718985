"""``mm-drake plan``: a trajectory found by optimization (``mm_drake.planning``) for a
planning problem (a name or a problem file) or a plan file already made: the solver's report,
the plan and problem files, figures, a Meshcat recording, and with ``--track`` the plan run
through a controller (``mm_drake.scenarios.planning_problem.PlanTrackingScenario``)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from mm_drake.cli import runs
from mm_drake.cli.arguments import CommandError, NonNegativeFloat, PositiveCount
from mm_drake.cli.outputs import CheckTargets, PrepareFile, PrepareFolder
from mm_drake.cli.report import Count, Line
from mm_drake.scenarios.cost import DEFAULT_MAX_EVALUATIONS


def _TrackNaturalFrequency():
    from mm_drake.scenarios.planning_problem import TRACK_NATURAL_FREQUENCY

    return TRACK_NATURAL_FREQUENCY


def _PlanningProblemNames():
    from mm_drake.scenarios.planning_problem import PLANNING_PROBLEMS

    return list(PLANNING_PROBLEMS)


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
    lines = [Line("solver (every attempt)", tried),
             Line("status", plan.status),
             Line("knots, variables", f"{plan.num_knots}, {variables}"),
             Line("duration T", f"{plan.duration:.4f} s"),
             Line("solve time (guess and every attempt)", f"{plan.solve_time:.2f} s")]
    for part, words in (("knots", "at the knots"), ("between", "between the knots")):
        groups = plan.violations.get(part, {})
        text = ", ".join(f"{g} {v:.2g}" for g, v in groups.items()) or "none checked"
        lines.append(Line(f"largest violation {words}", text))
    error = GoalRows(model, plan.goal).Error(plan.q[-1])
    lines.append(Line("goal error at T", "[" + ", ".join(f"{e:+.2e}" for e in error) + "]"))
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
            lines.append(Line(name, f"{float(np.max(ratio)):.3f} at most{source}"))
    return lines


def _TrackPlan(plan, plan_path: Path, out: Path, args) -> list[str]:
    """Runs the plan through a controller (``--track``): a scenario whose trajectory is the plan
    file (kind ``"plan"``), written to ``out/track/scenario.yaml`` and loaded back from there,
    so that ``mm-drake simulate --scenario`` replays this run. Returns the lines to print."""
    from mm_drake.planning.transcription import GoalRows
    from mm_drake.scenarios.planning_problem import PlanTrackingController, PlanTrackingScenario
    from mm_drake.scenarios.scenario import LoadScenario

    track = PrepareFolder(str(out / "track"), "--out's track folder")
    CheckTargets(track, ["scenario.yaml", *runs.SIMULATION_FILES], "--out's track folder")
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
    result = runs.SimulateWithProgress(closed_loop, scenario, False, DEFAULT_MAX_EVALUATIONS)
    summary = runs.WriteSimulation(closed_loop, result, track, figures=not args.no_figures,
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
    return [f"tracked by {runs.ControllerWords(scenario)} for {scenario.duration:g} s (the plan's "
            f"{plan.duration:.3g} s and {args.settle:g} s after):",
            Line("peak |r_d - r| over the run",
                 "[" + ", ".join(f"{e:.2e}" for e in error) + "]"),
            Line("goal error at the end of the run",
                "[" + ", ".join(f"{e:+.2e}" for e in goal) + "]"),
            Line("peak |q - q_plan| while the plan runs",
               f"{drift[worst]:.2e} ({names[worst]}; the self-motion the task leaves to "
               "the null-space term)"),
            f"wrote {Count(len(summary['files']), 'file')} to {track}/; replay: mm-drake "
            f"simulate --scenario {track / 'scenario.yaml'}"]


def PlanCommand(args: argparse.Namespace) -> int:
    """A plan: solved from a problem (a name or a problem file) or read from a plan file; the
    report printed; the plan, the problem, the figures and the animation written; tracked with
    ``--track``."""
    from dataclasses import replace as replaced

    out = PrepareFolder(args.out, "--out")
    if args.html:
        html = PrepareFile(args.html, "--html", (".html", ".htm"))
    else:
        html = None if args.no_animation else out / "plan_animation.html"
    if args.html and args.no_animation:
        raise CommandError("--html names the animation's file; --no-animation writes none: "
                           "give one of them")
    from mm_drake.analysis.plan_plots import PLAN_FIGURE_STEMS

    figures = [] if args.no_figures else [f"{stem}.{fmt}" for stem in PLAN_FIGURE_STEMS
                                          for fmt in ("png", "svg")]
    CheckTargets(out, [*_PLAN_FILES, *figures, *([html.name] if html is not None and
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
            raise CommandError(f"{given}: {origin} holds a plan already made; its options "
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
        from mm_drake.analysis.animation import SavePlanAnimationHtml

        files.append(SavePlanAnimationHtml(plan, html))
    print(f"wrote {Count(len(files), 'file')} to {out}/" + (
        f" (the animation: {html})" if html is not None and html.parent != out else ""))
    if args.track:
        for line in _TrackPlan(plan, plan_path, out, args):
            print(line)
    return 0


def AddPlanParser(sub: argparse._SubParsersAction) -> None:
    """The ``plan`` command's parser, added to ``sub``."""
    p = sub.add_parser("plan", help="find a trajectory by optimization (the wheels' constraint, "
                                    "limits, distances) and write the plan, figures and an "
                                    "animation")
    p.add_argument("problem", metavar="PROBLEM",
                   help="a planning problem: a name (" + ", ".join(_PlanningProblemNames())
                        + "), a planning problem file (.toml, .yaml: robot, q0, [goal], "
                          "[scene], [options]), or a plan file that plan wrote (drawn, "
                          "animated and tracked, not solved again)")
    p.add_argument("--knots", type=PositiveCount, default=None,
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
    p.add_argument("--settle", type=NonNegativeFloat, default=1.0,
                   help="simulated time after the plan's end, s (default: %(default)s)")
