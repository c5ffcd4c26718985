"""``mm-drake compare-physics``: the wheel-level ideal model against its contact twin
(``mm_drake.contact``) on a circle driven from rest or on a scenario file's run; the
comparison's figures, summary and printed report."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from mm_drake.cli.arguments import (
    AddControllerArguments,
    AddRobotArgument,
    CommandError,
    Friction,
    LoadScenarioFile,
    NonNegativeFloat,
    PositiveFloat,
    StoreExplicit,
)
from mm_drake.cli.outputs import CheckTargets, PrepareFolder
from mm_drake.cli.report import Count, Line, QpLines
from mm_drake.files import JsonText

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

#: What compare-physics needs the wheel level for, first in the refusal of a robot without one
#: (``mm_drake.robots.MakeWheelLevelRobot``).
_WHEEL_LEVEL_PURPOSE = ("compare-physics runs the robot at the wheel level (its wheels' angles in "
                        "q, a contact twin rolling them on a floor)")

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


def ComparePhysicsCommand(args: argparse.Namespace) -> int:
    out = PrepareFolder(args.out, "--out")
    from mm_drake.contact.plots import COMPARISON_STEMS

    stems = [*COMPARISON_STEMS, *(["physics_limits"] if args.limits else [])]
    figures = [] if args.no_figures else [f"{stem}.{fmt}" for stem in stems
                                          for fmt in ("png", "svg")]
    animation = ["physics_animation.html"] if args.animation else []
    CheckTargets(out, ["summary.json", *figures, *animation], "--out")
    from mm_drake.contact.compare import ComparePhysics
    from mm_drake.contact.plots import WriteComparisonFigures
    from mm_drake.contact.scenarios import (
        CircleScenario,
        CircleSettings,
        ComparisonFromScenario,
    )
    from mm_drake.contact.twin import ContactParameters
    from mm_drake.robots import MakeWheelLevelRobot

    scenario = LoadScenarioFile(args, refused=("robot", *_CIRCLE_OPTIONS))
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
        raise CommandError(
            f"the ideal model's run stopped at t = {err.time:.4g} s of {err.duration:g} s "
            f"after {err.wall_time:.1f} s, over the budget --max-wall-time "
            f"{args.max_wall_time:g} s; a faster path (--speed) or larger gains make it stiff: "
            "slow it down or raise --max-wall-time") from None
    except RuntimeError as err:
        if "max_wall_time" not in str(err):
            raise
        raise CommandError(f"{err} (--max-wall-time {args.max_wall_time:g} s): slow the path "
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
    print(f"wrote {Count(len(summary['files']), 'file')} to {out}/ (listed in "
          "summary.json)")
    return 0


def _PrintComparison(summary: dict, mu: float):
    from mm_drake.contact.compare import BREAK_THRESHOLD_PERCENT, SLIP_THRESHOLD

    e, b, slip = summary["prediction_error"], summary["friction_budget"], summary["slip"]
    print(f"{summary['robot']}, mu = {mu:g}, {summary['duration']:.1f} s: the ideal base "
          f"travels {summary['distance_travelled']:.2f} m, its end effector "
          f"{summary['end_effector_distance_travelled']:.2f} m")
    print(Line("prediction error, end effector (max)",
               f"{e['end_effector_max']:.3e} m = {e['end_effector_max_percent_of_distance']:.3f}"
               " % of the distance it travels"))
    print(Line("prediction error, base (max)",
               f"{e['base_max']:.3e} m = {e['base_max_percent_of_distance']:.3f} % of the "
               "distance it travels"))
    print(Line(f"ideal model holds (<= {BREAK_THRESHOLD_PERCENT:g} % of the path)",
               "yes" if summary["ideal_model_holds"] else "NO"))
    print(Line("on its wheels", summary["stance"]["statement"]))
    print(Line("friction budget", f"{b['budget']:.3f} m/s^2 (mu g x "
               f"{b['wheel_weight_share']:.3f} of the weight on the driven wheels); peak base "
               f"acceleration {b['peak_base_acceleration']:.3f} m/s^2 = "
               f"{b['peak_over_budget']:.2f} of it"))
    print(Line("lateral slip speed (max, left/right)",
               f"{slip['lateral_max'][0]:.2e}, {slip['lateral_max'][1]:.2e} m/s (v w dt "
               f"artefact {slip['discrete_artefact_max']:.2e} m/s)"))
    print(Line(f"wheels roll (slip <= {SLIP_THRESHOLD * 1e3:g} mm/s + artefact)",
               "yes" if slip["wheels_roll"] else "NO"))
    print(Line("odometry drift (final)",
               f"{summary['odometry_drift']['position_final']:.3e} m = "
               f"{summary['odometry_drift']['position_final_percent_of_distance']:.3f} % of the "
               "base's distance"))
    print(Line("controller", summary["controller"]))
    for line in QpLines(summary.get("qp")):
        print(line)
    c = summary["cost"]
    print(Line("wall time, contact twin (real-time factor)",
               f"{c['contact_wall_time']:.2f} s ({c['contact_real_time_factor']:.1f}), "
               f"{c['contact_over_ideal']:.1f} x the ideal closed loop's "
               f"{c['ideal_wall_time']:.2f} s"))


def AddComparePhysicsParser(sub: argparse._SubParsersAction) -> None:
    """The ``compare-physics`` command's parser, added to ``sub``."""
    p = sub.add_parser("compare-physics",
                       help="the ideal nonholonomic model against Drake's contact physics")
    AddRobotArgument(p, "compare on the run of the scenario file FILE (its robot at the wheel "
                        "level, its trajectory, start, gains and controller; --duration, "
                        "--kp, --kd and the controller options given replace its fields) "
                        "instead of the circle driven from rest (default: <the circle>)",
                     robot_help="a robot with a wheel-level model, run at the wheel level: the "
                                "presets pioneer (= pioneer_cyton_5dof) and tiago, or a robot "
                                "file (.toml, .yaml) of a differential drive with its "
                                "wheel_joints")
    p.add_argument("--mu", type=Friction, default=1.0,
                   help="Coulomb friction between the wheels and the floor; with --controller "
                        f"qp, also the QP's friction budget, {COMPARE_PHYSICS_FRICTION_SAFETY:g}"
                        " of it (default: %(default)s)")
    p.add_argument("--speed", type=NonNegativeFloat, default=0.3,
                   help="the end effector's speed on the circle, m/s (default: %(default)s)",
                   action=StoreExplicit)
    p.add_argument("--radius", type=PositiveFloat, default=None,
                   help="the circle's radius, m (default: <1 for the pioneer and the other "
                        "robots, 1.5 for tiago>)", action=StoreExplicit)
    p.add_argument("--ramp-time", type=PositiveFloat, default=3.0,
                   help="time to reach the speed from rest, s (default: %(default)s)",
                   action=StoreExplicit)
    p.add_argument("--duration", type=PositiveFloat, default=10.0,
                   help="simulated time, s (default: %(default)s; with --scenario the file's)",
                   action=StoreExplicit)
    p.add_argument("--time-step", type=PositiveFloat, default=1e-3,
                   help="the contact plant's step, s (default: %(default)s)")
    p.add_argument("--approximation", default="sap", choices=["sap", "lagged", "similar"],
                   help="Drake's discrete contact approximation (default: %(default)s)")
    p.add_argument("--kp", type=PositiveFloat, default=4.0,
                   help="K_p (times I) (default: %(default)s; with --scenario the file's)",
                   action=StoreExplicit)
    p.add_argument("--kd", type=PositiveFloat, default=4.0,
                   help="K_d (times I) (default: %(default)s; with --scenario the file's)",
                   action=StoreExplicit)
    p.add_argument("--limits", action="store_true",
                   help="the controller respects the actuator limits of the description")
    AddControllerArguments(p, compare=True)
    p.add_argument("--max-wall-time", type=PositiveFloat, default=COMPARE_PHYSICS_MAX_WALL_TIME,
                   help="stop with an error when either run (the ideal model's, the twin's) "
                        "takes longer than this, s of wall-clock time (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.add_argument("--animation", action="store_true",
                   help="also write physics_animation.html: both robots side by side in "
                        "Meshcat")
    p.add_argument("--out", default="out/compare_physics",
                   help="output folder (default: %(default)s)")
