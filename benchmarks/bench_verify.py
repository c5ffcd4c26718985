"""Benchmark of ``mm-drake verify`` (issue 16: its cost should scale with the robot, not with how
fast its dynamics are): the paper's Pioneer, TIAGo and example-robot-data's Panda on the PMB-2
base (a robot file with a ``[mount]``, as ``tests/test_real_robots.py`` composes it), each
verified by the command line itself (``mm_drake.cli.main``), ``--quick`` and full.

Prints:

1. seconds per check, as ``verify`` runs them (every ``Check*`` function of
   ``mm_drake.analysis.verification`` timed where the command calls it), the rest of the command
   (building the robot, its summary, the dynamics), the whole command, and each against TIAGo's
   in the same process;
2. the energy check's unforced run (``SimulateUnforced``, 2 s as in ``--quick``, accuracy
   ``ENERGY_ACCURACY``) with the scheme the checks ran before (``runge_kutta3``, Drake's
   default) against the one they run now (``CHECK_INTEGRATOR``): seconds and ratio.

The first robot's generated code may be compiled on the first run (a C compiler, cached on
disk: ``mm_drake.codegen.compiled``); run twice for warm numbers.

Usage: ``.venv/bin/python benchmarks/bench_verify.py [--robots pioneer,tiago,panda]
[--modes quick,full] [--no-previous]``
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import io
import json
import sys
import tempfile
import time
import warnings
from importlib.metadata import version
from pathlib import Path

from timing import Timed

from mm_drake.analysis import verification as V
from mm_drake.cli import main
from mm_drake.robots import MakeRobot

BASELINE = "tiago"
PANDA_FILE = """\
name = "Panda on PMB-2"
urdf = "package://mm_drake/robots/pmb2_base.urdf"
base = "differential_drive"
end_effector = "panda_hand_tcp"
wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
[mount]
arm = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
parent_link = "mount_link"
xyz = [0.03, -0.02, 0.01]
rpy = [0.1, -0.2, 0.3]
"""


def RobotSpecs(folder: Path) -> dict[str, str]:
    """``--robot`` of each benchmarked robot (the Panda's robot file written into ``folder``)."""
    panda = folder / "panda_on_pmb2.toml"
    panda.write_text(PANDA_FILE)
    return {"pioneer": "pioneer", "tiago": "tiago", "panda": str(panda)}


@contextlib.contextmanager
def TimedChecks(seconds: dict[str, float]):
    """Every public ``Check*`` function of the verification module, timed into ``seconds`` (by
    name, summed over calls) while the block runs; a check called by another is not counted
    twice."""
    originals = {name: getattr(V, name) for name in V.__all__ if name.startswith("Check")
                 and inspect.isfunction(getattr(V, name))}
    depth = [0]

    def Timer(name, fn):
        def Wrapped(*args, **kwargs):
            depth[0] += 1
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - start
        return Wrapped

    for name, fn in originals.items():
        setattr(V, name, Timer(name, fn))
    try:
        yield
    finally:
        for name, fn in originals.items():
            setattr(V, name, fn)


def Verify(spec: str, quick: bool) -> tuple[dict[str, float], float]:
    """(seconds per check, seconds of the whole command) of ``mm-drake verify --robot spec``;
    raises if a check failed."""
    seconds: dict[str, float] = {}
    out = io.StringIO()
    argv = ["verify", "--robot", spec, "--json"] + (["--quick"] if quick else [])
    with TimedChecks(seconds), contextlib.redirect_stdout(out), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        status, total = Timed(lambda: main(argv))
    report = json.loads(out.getvalue())
    if status != 0 or not report["passed"]:
        failed = [c["name"] for c in report["checks"] if not c["passed"]]
        raise RuntimeError(f"verify {spec}: checks failed: {failed}")
    return seconds, total


def Table(mode: str, runs: dict[str, tuple[dict[str, float], float]]) -> list[str]:
    robots = list(runs)
    base = runs.get(BASELINE)
    names = []
    for seconds, _ in runs.values():
        names += [n for n in seconds if n not in names]
    rows = [(n, {r: runs[r][0].get(n, 0.0) for r in robots}) for n in names]
    rows.append(("the rest (robot, summary, dynamics)",
                 {r: runs[r][1] - sum(runs[r][0].values()) for r in robots}))
    rows.append((f"whole command (verify{' --quick' if mode == 'quick' else ''})",
                 {r: runs[r][1] for r in robots}))
    width = max(len(n) for n, _ in rows)
    lines = [f"{mode:<{width}}" + "".join(f"  {r:>17}" for r in robots)]
    for name, values in rows:
        cells = []
        for r in robots:
            value = values[r]
            if base is None or r == BASELINE:
                cells.append(f"  {value:8.2f} s        ")
                continue
            reference = dict(rows)[name][BASELINE]
            ratio = f"{value / reference:6.1f}x" if reference > 1e-3 else "      -"
            cells.append(f"  {value:8.2f} s {ratio}")
        lines.append(f"{name:<{width}}" + "".join(cells))
    return lines


def PreviousScheme(specs: dict[str, str]) -> list[str]:
    """The energy check's 2 s unforced run with runge_kutta3 against CHECK_INTEGRATOR."""
    lines = [f"the energy check's unforced run, 2 s at accuracy {V.ENERGY_ACCURACY:g}: "
             f"runge_kutta3 (before) against {V.CHECK_INTEGRATOR} (now)"]
    for name, spec in specs.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot = MakeRobot(spec)
        dynamics = robot.MakeDynamics()
        q0 = V.RandomConfigurations(robot.model, 1, 33)[0]  # the check's start
        eta0 = V.RandomActuatorVelocities(robot.model, 1, 33)[0]
        V.SimulateUnforced(robot, q0, eta0, 0.05, dynamics=dynamics)  # generated code, once
        times = {}
        for scheme in ("runge_kutta3", V.CHECK_INTEGRATOR):
            start = time.perf_counter()
            V.SimulateUnforced(robot, q0, eta0, 2.0, dynamics=dynamics, integrator=scheme)
            times[scheme] = time.perf_counter() - start
        before, now = times["runge_kutta3"], times[V.CHECK_INTEGRATOR]
        lines.append(f"  {name:<8} {before:8.2f} s  {now:8.2f} s  {before / now:6.1f}x faster")
    return lines


def Main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="pioneer,tiago,panda",
                        help="comma-separated, of pioneer, tiago, panda (default: %(default)s)")
    parser.add_argument("--modes", default="quick,full", help="quick, full or both")
    parser.add_argument("--no-previous", action="store_true",
                        help="skip the unforced run with the previous scheme (slow on the Panda)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        specs = RobotSpecs(Path(folder))
        unknown = [r for r in args.robots.split(",") if r not in specs]
        if unknown:
            parser.error(f"unknown robots {unknown}; choose from {list(specs)}")
        specs = {r: specs[r] for r in args.robots.split(",")}
        print(f"mm-drake verify per check, seconds (x: against {BASELINE}'s, same process); "
              f"drake {version('drake')}, Python {sys.version.split()[0]}")
        for mode in args.modes.split(","):
            if mode not in ("quick", "full"):
                parser.error(f"unknown mode {mode!r}; choose quick, full")
            runs = {name: Verify(spec, mode == "quick") for name, spec in specs.items()}
            print("\n".join(Table(mode, runs)), end="\n\n", flush=True)
        if not args.no_previous:
            print("\n".join(PreviousScheme(specs)))
    return 0


if __name__ == "__main__":
    sys.exit(Main())
