"""What the ``mm-drake`` commands accept: the parser whose errors are one line
(:class:`Parser`), the error a command reports as one line (:class:`CommandError`), the
argument types that check each value as it is parsed (a positive number, a relative accuracy,
a count, gains, a port, a friction coefficient, a file stem), the options shared by several
commands (``--robot``/``--scenario``, the controller's, the simulation's) and the record of
the options given on the command line (:class:`StoreExplicit`, ``args.explicit``), and the
scenario file of ``--scenario`` with the options refused beside it."""

from __future__ import annotations

import argparse
import math
import os
from typing import TYPE_CHECKING, NoReturn

from mm_drake.scenarios.cost import DEFAULT_MAX_EVALUATIONS

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from mm_drake.scenarios.scenario import Scenario

#: The loosest ``--accuracy``: Drake's integrators never use a looser one (they clamp a larger
#: target accuracy to 0.1), and at 10 % error the figures would show the integrator, not the
#: closed loop.
LOOSEST_ACCURACY = 0.1

#: The kinematic sketch's file stem in ``diagram``'s output folder.
SKETCH_STEM = "robot_sketch"


class CommandError(Exception):
    """A user-facing error of a command: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line with a hint to ``--help`` (no usage block, no
    traceback)."""

    def error(self, message: str) -> NoReturn:
        """Exits with status 2 after one line: the error and a hint to ``--help``."""
        self.exit(2, f"{self.prog}: error: {OneLine(message)} "
                     f"(run '{self.prog} --help' for the options)\n")


def OneLine(message: object) -> str:
    """``message`` as one line, its whitespace runs made single spaces."""
    return " ".join(str(message).split())


def PositiveFloat(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0; got {text!r}")
    return value


def _Number(text: str, convert: type, accepted: Callable[[float], bool],
            expected: str) -> float:
    """``convert(text)`` if ``accepted`` says yes (NaN where it is no number), else the
    argparse error "expected <expected>; got <text>"."""
    try:
        value = convert(text)
    except ValueError:
        value = math.nan
    if not accepted(value):
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}")
    return value


def RelativeAccuracy(text: str) -> float:
    """The integrator's relative accuracy, in (0, :data:`LOOSEST_ACCURACY`]."""
    return _Number(text, float, lambda v: 0.0 < v <= LOOSEST_ACCURACY,
                   f"the integrator's relative accuracy, a number in (0, {LOOSEST_ACCURACY:g}] "
                   f"(e.g. 1e-6; looser than {LOOSEST_ACCURACY:g} is not used by Drake's "
                   "integrators)")


def PositiveCount(text: str) -> int:
    """A whole number >= 1, also written as a float (``5e5``)."""
    return int(_Number(text, float, lambda v: math.isfinite(v) and v >= 1 and v == int(v),
                       "a whole number >= 1 (e.g. 500000 or 5e5)"))


def Gains(text: str) -> float | list[float]:
    """A gain: one number (times I) or p comma-separated numbers (a diagonal)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or comma-separated numbers, e.g. 4 or 4,4,9; got {text!r}"
        ) from None
    return values[0] if len(values) == 1 else values


def Port(text: str) -> int:
    """A port number in [0, 65535] (0: any free port)."""
    return _Number(text, int, lambda v: 0 <= v <= 65535,
                   "a port number in [0, 65535] (0: any free port)")


def NonNegativeFloat(text: str) -> float:
    """A finite number >= 0."""
    return _Number(text, float, lambda v: 0.0 <= v < math.inf, "a finite number >= 0")


def Friction(text: str) -> float:
    """A friction coefficient in [0, 1.9]."""
    return _Number(text, float, lambda v: 0.0 <= v <= 1.9, "a friction coefficient in [0, 1.9]")


def FileStem(text: str) -> str:
    """A plain file name without folders (``diagram --name``)."""
    separators = {"/", "\\", os.sep} | ({os.altsep} if os.altsep else set())
    if (not text.strip() or text in (".", "..") or any(s in text for s in separators)
            or "\0" in text):
        raise argparse.ArgumentTypeError(
            f"expected a plain file name without folders or '..', e.g. closed_loop (the files "
            f"go into --out); got {text!r}")
    if text == SKETCH_STEM:
        raise argparse.ArgumentTypeError(
            f"{text!r} is the kinematic sketch's name ({SKETCH_STEM}.svg is written too); "
            "choose another")
    return text


class StoreExplicit(argparse.Action):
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


#: ``--robot``'s help, where a command takes any robot.
ROBOT_HELP = ("a robot preset (pioneer = pioneer_cyton_5dof, tiago, ridgeback_ur5, pr2, "
              "tiago_pro) or a robot file (.toml, .yaml) naming a URDF")


def AddRobotArgument(p: argparse.ArgumentParser, scenario_help: str,
                     robot_help: str = ROBOT_HELP) -> None:
    """``--robot`` (``--preset``) and ``--scenario FILE``, recorded in ``explicit``."""
    p.set_defaults(explicit=frozenset())
    p.add_argument("--robot", "--preset", dest="robot", default="pioneer",
                   help=f"{robot_help} (default: %(default)s)", action=StoreExplicit)
    p.add_argument("--scenario", default=None, metavar="FILE", help=scenario_help,
                   action=StoreExplicit)


#: ``--scenario``'s help in ``simulate`` and ``animate``.
SCENARIO_HELP = (
   "run the scenario file FILE (.toml, .yaml; e.g. a campaign's worst run) instead of the "
   "robot's run; the options given (--duration, --kp, --kd, --accuracy, --integrator, "
   "--controller, --control-period, --scene) replace its fields (default: <the robot's run: "
   "the pioneer's Figure 2, tiago's 6-D circle, for any other robot the default run of "
   "mm_drake/scenarios/default.py>)")

_TRAJECTORIES = ("circle", "lemniscate")


def AddControllerArguments(p: argparse.ArgumentParser, compare: bool = False,
                           animate: bool = False, default: str | None = None) -> None:
    """``--controller``, ``--control-period`` and ``--scene``, their help worded for
    compare-physics (``compare``), animate (``animate``) or teleop (``default``, the controller
    it defaults to: always a sampled one)."""
    keeps = ("the robot's effort, speed and joint limits and the friction budget of --mu" if
             compare else "the robot's effort, speed and joint limits and a scene's distances")
    sampled = default is not None  # teleop: always a sampled controller
    if default is None:
        default = ("analytic, or the scenario file's" if compare else
                   "the scenario's, analytic for the robots' own and default runs")
    p.add_argument("--controller", default=None, choices=["analytic", "qp"],
                   help=f"the controller: analytic (eqs. 9-11) or qp (the whole-body QP that "
                        f"keeps {keeps}) (default: <{default}>)", action=StoreExplicit)
    p.add_argument("--control-period", type=PositiveFloat, default=None,
                   help="the controller's period in s: the QP's (1 ms by default"
                        + (", compare-physics: the twin's --time-step" if compare else "")
                        + "), or the analytic law sampled at it (default: <the scenario's>, "
                        + ("1 ms)" if sampled else "the continuous law)"), action=StoreExplicit)
    p.add_argument("--scene", default=None, metavar="FILE",
                   help="a scene file (.toml, .yaml: mm_drake.scene) whose obstacles the QP "
                        "keeps its distance from (needs --controller qp or a QP scenario)"
                        + ("; real collision geometry in the twin" if compare else
                           "; drawn in the animation" if animate else "")
                        + " (default: <the scenario's>, none)",
                   action=StoreExplicit)


def AddSimulationArguments(p: argparse.ArgumentParser, animate: bool) -> None:
    """The options of ``simulate`` and ``animate``: the robot or scenario, the trajectory,
    duration, gains, integrator, budget, controller and output folder."""
    AddRobotArgument(p, SCENARIO_HELP)
    duration = ("the scenario's, at most 10: half the Figure 2 lap" if animate else
                "the scenario's: 20 for the pioneer, tiago and the default run")
    p.add_argument("--trajectory", default=None, choices=_TRAJECTORIES,
                   help="desired end-effector path (default: <the robot's run>; lemniscate: "
                        "the pioneer's figure-eight, paper_example.PaperLemniscateScenario)",
                   action=StoreExplicit)
    p.add_argument("--duration", type=PositiveFloat, default=None,
                   help=f"simulated time in s (default: <{duration}>)", action=StoreExplicit)
    p.add_argument("--kp", type=Gains, default=None,
                   help="K_p: a number (times I) or p comma-separated numbers (a diagonal) "
                        "(default: <the scenario's>: 4 = omega_n^2 with omega_n = 2 rad/s for "
                        "the robots' runs)", action=StoreExplicit)
    p.add_argument("--kd", type=Gains, default=None,
                   help="K_d: a number or p comma-separated numbers (default: <the "
                        "scenario's>: 4 = 2 omega_n, critically damped, for the robots' runs)",
                   action=StoreExplicit)
    p.add_argument("--accuracy", type=RelativeAccuracy, default=None,
                   help="the integrator's relative target accuracy, in (0, "
                        f"{LOOSEST_ACCURACY:g}] (default: <the scenario's>: 1e-6)",
                   action=StoreExplicit)
    p.add_argument("--integrator", default=None,
                   help="Drake integration scheme (default: <the scenario's>: runge_kutta3)",
                   action=StoreExplicit)
    p.add_argument("--max-evaluations", type=PositiveCount, default=DEFAULT_MAX_EVALUATIONS,
                   help="stop with an error after this many derivative evaluations, so that "
                        "a stiff closed loop (large gains) cannot run on for minutes "
                        "(default: %(default)s, 75 times the Figure 2 run)")
    AddControllerArguments(p, animate=animate)
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")


def LoadScenarioFile(args: argparse.Namespace,
                     refused: Sequence[str] = ("robot", "trajectory")) -> Scenario | None:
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
