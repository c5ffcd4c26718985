"""The ``mm-drake`` command line.

Subcommands:

- ``demo``: the paper's example end to end (the README's main job): prints the model and the
  verification table, then simulates and writes the figures.
- ``verify``: every model check as a table (``--json`` for machines); exit status 1 if any
  check fails.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

__all__ = ["main", "BuildParser"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors followed by a usage hint (no traceback)."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n"
                     f"Run '{self.prog} --help' for the options.\n")


def _Presets():
    from mm_drake.robots import PRESETS

    return PRESETS


def _AddModelArguments(p):
    p.add_argument("--preset", default="pioneer_cyton_5dof",
                   help="robot preset (default: %(default)s; known: pioneer_cyton_5dof)")
    p.add_argument("--task", default="planar_pose",
                   help="task posture: planar_pose (default) or position_xy")
    p.add_argument("--convention", default="standard", choices=["standard", "modified"],
                   help="DH convention of the preset's table (default: %(default)s)")


def _MakeModel(args):
    presets = _Presets()
    if args.preset not in presets:
        raise ValueError(f"unknown preset {args.preset!r}; known presets: {sorted(presets)}")
    return presets[args.preset](task=args.task, convention=args.convention)


def BuildParser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mm-drake", description=(
        "Wheeled mobile manipulators as stationary manipulators with nonholonomic joints."))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("verify", help="run every model check and print a table")
    _AddModelArguments(p)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--quick", action="store_true", help="fewer random samples per check")

    p = sub.add_parser("demo", help="the paper's example end to end (model, checks, figures)")
    p.add_argument("--out", default="out", help="output folder (default: %(default)s)")
    p.add_argument("--quick", action="store_true", help="fewer samples, shorter simulation")
    return parser


def _RunChecks(model, quick: bool):
    from mm_drake.verification import RunDynamicsChecks, RunKinematicChecks

    return RunKinematicChecks(model, quick=quick) + RunDynamicsChecks(model, quick=quick)


def _CmdVerify(args) -> int:
    model = _MakeModel(args)
    start = time.perf_counter()
    results = _RunChecks(model, args.quick)
    elapsed = time.perf_counter() - start
    if args.json:
        print(json.dumps({"model": repr(model), "seconds": elapsed,
                          "passed": all(r.passed for r in results),
                          "checks": [r.as_dict() for r in results]}, indent=2))
    else:
        from mm_drake.verification import FormatChecks

        print(FormatChecks(results))
        print(f"({elapsed:.1f} s)")
    return 0 if all(r.passed for r in results) else 1


def _CmdDemo(args) -> int:
    from mm_drake.printing import FormatModel, ModelLatex
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.verification import FormatChecks

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = PioneerCyton5Dof()
    print("=" * 100)
    print("The paper's robot as a stationary manipulator with a nonholonomic base")
    print("=" * 100)
    print(FormatModel(model))
    latex_path = out / "model.tex"
    latex_path.write_text(ModelLatex(model) + "\n")
    print(f"\n(LaTeX of the model written to {latex_path})\n")
    print("=" * 100)
    print("Verification")
    print("=" * 100)
    results = _RunChecks(model, args.quick)
    print(FormatChecks(results))
    (out / "verification.json").write_text(
        json.dumps([r.as_dict() for r in results], indent=2) + "\n")
    return 0 if all(r.passed for r in results) else 1


_COMMANDS = {"verify": _CmdVerify, "demo": _CmdDemo}


def main(argv=None) -> int:
    parser = BuildParser()
    args = parser.parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except (ValueError, FileNotFoundError) as err:
        sub = args.command
        print(f"mm-drake {sub}: error: {err}\nRun 'mm-drake {sub} --help' for the options.",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
