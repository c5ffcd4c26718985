"""Benchmark of the closed loop against Drake's native plant of the same description: the paper
example (Figure 2 scenario, ``--robot pioneer``, the default) or the TIAGo scenario
(``--robot tiago``), simulated for 20 s.

Prints, all measured in this one process (section 3 in fresh child processes):

1. the setup: both sides run Drake's ``Simulator`` with the scenario's integrator
   (``runge_kutta3``), target accuracy (1e-6) and step limit (0.1 s) over the same 20 s;
2. for each closed-loop variant: wall time of ``AdvanceTo``, integrator steps, derivative
   evaluations, real-time factor, µs per derivative evaluation, and the ratio of that cost to
   Drake's native continuous ``MultibodyPlant`` of the same robot (``robot.MakeMultibodyPlant
   (time_step=0)``, zero input, from the scenario's q0 with a velocity of the scenario's size).
   The variants:

   - "no loggers": the diagram without logger systems (``log_period=None``): the pure cost of
     the closed loop's dynamics (plant, controller, desired posture, integrator). This is the
     number the target (at most 3x native) is about;
   - "idle loggers": the loggers (state and desired posture) with a period of the whole run
     (loggers that never sample still schedule events at every step);
   - "separate": no loggers, with the three desired-posture ports instead of the stacked one;
   - "100 Hz loggers": as the figures run it. Its time includes the publishing AND the
     computation of every other signal at the logged samples after the run
     (``ClosedLoop.CalcSignals``, reported by Simulate as ``signals_wall_time``); the loggers
     also end a step at every sample, so there are more evaluations;
   - "... (Python)": the same with the generated Python functions (mode "off" of
     ``mm_drake.codegen.compiled``); the others run them compiled to C where a C compiler is
     found (the default mode "auto"; the first line says which);

3. the build time, cold, in a fresh process each time (``--build-repeats`` of them): importing
   mm_drake and the scenario, making the robot, building its closed loop (the dynamics' plant,
   the three systems and the functions they generate) and generating the function of the logged
   signals (``ClosedLoop.CalcSignals``), as a user pays it before the first simulation; with
   the generated code compiled and an empty disk cache (every C compilation counted), compiled
   from a warm cache (the modules of the first process), and as Python;
4. a profile: each system's callback timed alone at representative states, and a cProfile of
   the "no loggers" run grouped by where the time goes.

The machine is shared and noisy (it has fast and slow phases, ~2x apart, lasting seconds to
minutes, and the closed loop's Python slows more than Drake's C++ in the slow ones): every run is
repeated ``--repeats`` times, interleaved, and reported as median and range; each ratio divides
a closed-loop run by the mean of the two blocks of native runs just before and after it, each
block lasting as long as that run.

Usage: ``.venv/bin/python benchmarks/bench_closed_loop.py [--robot pioneer|tiago]
[--duration 20] [--repeats 7] [--build-repeats 3] [--no-profile] [--no-build]``
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib.metadata import version

import numpy as np

# ---- the two scenarios ------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """A scenario to benchmark: its config (q0, eta0, integrator, accuracy, log_period,
    desired_input, null_space, Kp), how to make its robot and its closed loop, and the native
    plant's initial velocity (in the plant's velocity order)."""

    title: str
    config: object
    make_robot: Callable
    build: Callable  # (scenario, duration=, robot=, **scenario fields) -> ClosedLoop
    native_v0: tuple


def _Build(scenario, duration=None, robot=None, **fields):
    """The scenario's closed loop on ``robot``, over ``duration``, with ``fields`` replaced."""
    if duration is not None:
        fields["duration"] = duration
    return replace(scenario, **fields).Build(robot)


def _Pioneer():
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    return Case("Paper example (Figure 2 scenario)", PAPER_EXAMPLE, PioneerCyton5Dof,
                _Build, (0.3, 0.05, 0.3, 0.1, 0.1))


def _Tiago():
    from mm_drake.robots import Tiago
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    # Base (x, y, φ) rates, then the torso [m/s] and the seven arm joints [rad/s].
    return Case("TIAGo scenario (pose_so3)", TIAGO_EXAMPLE, Tiago, _Build,
                (0.3, 0.0, 0.3, 0.05) + (0.1,) * 7)


CASES = {"pioneer": _Pioneer, "tiago": _Tiago}

# name -> closed-loop options ("log_period": None = no loggers; "duration" = idle; None for
# "desired_input": the scenario's own).
VARIANTS = {
    "no loggers": {"log_period": None},
    "idle loggers": {"log_period": "duration"},
    "separate": {"log_period": None, "desired_input": "separate"},
    "100 Hz loggers": {"log_period": "config"},
    "no loggers (Python)": {"log_period": None, "python": True},
    "100 Hz (Python)": {"log_period": "config", "python": True},
}


class Bench:
    """One case's robot (made once: its generated functions are made once too) and runs."""

    def __init__(self, case: Case):
        from mm_drake.codegen import UseCompiledCode
        from mm_drake.systems.closed_loop import DEFAULT_MAX_STEP

        self.case = case
        self.config = case.config
        self.robot = case.make_robot()
        with UseCompiledCode("off"):  # a robot of its own: generated functions are per model
            self.python_robot = case.make_robot()
        self.max_step = DEFAULT_MAX_STEP
        self.native_plant = self.robot.MakeMultibodyPlant(time_step=0.0)
        order = self.robot.PlantPositionOrder(self.native_plant)
        q0 = np.zeros(self.native_plant.num_positions())
        q0[order] = self.config.q0
        if len(case.native_v0) != self.native_plant.num_velocities():
            raise ValueError(f"native_v0 has {len(case.native_v0)} entries; the plant has "
                             f"{self.native_plant.num_velocities()} velocities")
        self.native_x0 = np.concatenate([q0, case.native_v0])

    def BuildLoop(self, duration=None, log_period=None, desired_input=None, python=False):
        """The scenario's closed loop; ``python``: its generated functions as Python."""
        from mm_drake.codegen import UseCompiledCode

        config = self.config
        if log_period == "duration":
            log_period = duration
        elif log_period == "config":
            log_period = config.log_period
        with UseCompiledCode("off" if python else "auto"):
            loop = self.case.build(config, duration=duration,
                                   robot=self.python_robot if python else self.robot,
                                   log_period=log_period,
                                   desired_input=desired_input or config.desired_input)
            if log_period is not None:  # the logged signals' function, made with the loop's
                loop.CalcSignals(np.zeros((0, len(config.q0) + len(config.eta0))),
                                 np.zeros((0, 3 * loop.model.num_task_coordinates())))
        return loop

    def SimulateClosedLoop(self, duration, **options):
        """The scenario for ``duration`` s; returns Simulate's stats."""
        from mm_drake.systems.closed_loop import Simulate

        config = self.config
        closed_loop = self.BuildLoop(duration, **options)
        result = Simulate(closed_loop, duration, q0=config.q0, eta0=config.eta0,
                          integrator=config.integrator, accuracy=config.accuracy,
                          max_step=self.max_step)
        return result.stats

    def SimulateNative(self, duration):
        """Drake's continuous MultibodyPlant of the same robot, no input, from the scenario's q0
        with a velocity of the scenario's size, same integrator settings."""
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

        config = self.config
        plant = self.native_plant
        simulator = Simulator(plant)
        context = simulator.get_mutable_context()
        _ZeroJointDamping(plant, context)
        plant.SetPositionsAndVelocities(context, self.native_x0)
        integrator = ResetIntegratorFromFlags(simulator, config.integrator, self.max_step)
        integrator.set_target_accuracy(config.accuracy)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        wall = time.perf_counter() - start
        return {"steps": integrator.get_num_steps_taken(),
                "derivative_evaluations": integrator.get_num_derivative_evaluations(),
                "wall_time": wall}

    def NativeBlock(self, duration, wall_time, min_runs=3):
        """µs per evaluation of consecutive native runs that together last at least
        ``wall_time`` s: as long as the closed-loop run they are compared with, so that both
        are equally exposed to the machine's slow phases (one short native run would mostly
        miss them)."""
        wall, evaluations, runs = 0.0, 0, 0
        while runs < min_runs or wall < wall_time:
            s = self.SimulateNative(duration)
            wall += s["wall_time"]
            evaluations += s["derivative_evaluations"]
            runs += 1
        return wall / evaluations * 1e6

    def Measure(self, duration, repeats, variants):
        """Interleaved runs: native block, variant, native block, variant, ... Returns
        (per-variant stats lists, per-variant ratios to the mean of the blocks around each run,
        native µs list)."""
        stats, ratios, natives = defaultdict(list), defaultdict(list), []
        before = self.NativeBlock(duration, 0.25)
        natives.append(before)
        for _ in range(repeats):
            for name, options in variants.items():
                s = self.SimulateClosedLoop(duration, **options)
                after = self.NativeBlock(duration, s["wall_time"])
                natives.append(after)
                stats[name].append(s)
                ratios[name].append(PerEvaluation(s) / (0.5 * (before + after)))
                before = after
        return stats, ratios, natives


def _ZeroJointDamping(plant, context):
    """Sets every joint's damping to zero in ``context``: the closed loop's reduced dynamics
    have none (D, C q̇, g only), and with its URDF's joint damping the native TIAGo is stiff
    (RK3 takes steps of ~1e-5 s: 2 million over 20 s). The cost of one derivative evaluation is
    the same with and without it."""
    from pydrake.multibody.tree import JointIndex

    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities():
            joint.SetDampingVector(context, np.zeros(joint.num_velocities()))


def PerEvaluation(stats):
    """µs of wall time per derivative evaluation (the run, and the logged signals computed
    after it)."""
    wall = stats["wall_time"] + stats.get("signals_wall_time", 0.0)
    return wall / stats["derivative_evaluations"] * 1e6


def _Range(values, fmt):
    return (f"{format(statistics.median(values), fmt)} "
            f"[{format(min(values), fmt)}-{format(max(values), fmt)}]")


# ---- build time (in a fresh process) ----------------------------------------------------------


def _BuildTimeChild(robot_name):
    """Runs in the child process: times the cold build and prints it as JSON."""
    from mm_drake.codegen import CompiledCodeStatus

    start = time.perf_counter()
    case = CASES[robot_name]()  # imports mm_drake, the robot's module and its scenario
    t_import = time.perf_counter()
    robot = case.make_robot()
    t_robot = time.perf_counter()
    config = case.config
    loop = case.build(config, robot=robot, log_period=None)
    t_loop = time.perf_counter()
    x = np.concatenate([config.q0, config.eta0])[None, :]
    desired = np.asarray(config.MakeTrajectory().EvalStacked(0.0))[None, :]
    loop.CalcSignals(x, desired)  # generates the signals' function
    t_signals = time.perf_counter()
    print(json.dumps({"import": t_import - start, "robot": t_robot - t_import,
                      "closed loop": t_loop - t_robot, "signals": t_signals - t_loop,
                      "total": t_signals - start, "status": CompiledCodeStatus()}))


def BuildTimes(robot_name, repeats, env=None, empty_cache=False):
    """The child's timings, ``repeats`` fresh processes (each cold: nothing built yet in it;
    with ``empty_cache``, each with an empty disk cache of compiled modules)."""
    from mm_drake.codegen import CACHE_DIR_VARIABLE

    runs = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            child_env = {**os.environ, **(env or {})}
            if empty_cache:
                child_env[CACHE_DIR_VARIABLE] = cache
            out = subprocess.run([sys.executable, __file__, "--robot", robot_name,
                                  "--build-child"], capture_output=True, text=True, check=True,
                                 env=child_env)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return runs


# ---- profile ----------------------------------------------------------------------------------


def _Timed(fn, calls):
    start = time.perf_counter()
    for k in range(calls):
        fn(k)
    return (time.perf_counter() - start) / calls * 1e6


def ComponentCosts(bench, samples=3000):
    """µs per call of each system's work alone, in the closed-loop diagram's own context (the
    real wiring), at ``samples`` distinct states near the scenario's and distinct times, so
    that no cache helps: the controller's "tau" output (its port reads included), then the
    plant's derivatives with that tau already cached, then the source at a new time; and the
    pure-Python parts inside them (called directly)."""
    from mm_drake.kinematics.scalar import FLOAT

    config = bench.config
    closed_loop = bench.BuildLoop(log_period=None)
    diagram, plant = closed_loop.diagram, closed_loop.plant
    controller, source = closed_loop.controller, closed_loop.source
    model = closed_loop.model
    n, m = model.num_positions(), model.num_actuators()
    rng = np.random.default_rng(0)
    states = [np.concatenate([np.array(config.q0) + 0.1 * rng.standard_normal(n),
                              0.2 * rng.standard_normal(m)]) for _ in range(samples)]
    lists = [(x[:n].tolist(), x[n:].tolist()) for x in states]
    context = diagram.CreateDefaultContext()
    context.SetTime(1.0)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    controller_context = controller.GetMyContextFromRoot(context)
    source_context = source.GetMyContextFromRoot(context)
    derivatives = plant.AllocateTimeDerivatives()
    tau_port = controller.GetOutputPort("tau")
    desired_port = source.GetOutputPort("desired")

    # (SetContinuousState notifies the caches of the change every time; writing through a
    # vector reference fetched once would not.)
    def Set(k):
        plant_context.SetContinuousState(states[k])

    def SetAndTau(k):
        plant_context.SetContinuousState(states[k])
        tau_port.Eval(controller_context)

    def SetTauAndDerivatives(k):
        plant_context.SetContinuousState(states[k])
        tau_port.Eval(controller_context)
        plant.CalcTimeDerivatives(plant_context, derivatives)

    def NewTime(k):
        context.SetTime(1.0 + k * 1e-4)

    def NewTimeAndDesired(k):
        context.SetTime(1.0 + k * 1e-4)
        desired_port.Eval(source_context)

    t_set, t_tau, t_all = (_Timed(f, samples) for f in (Set, SetAndTau, SetTauAndDerivatives))
    costs = {}
    costs["plant: derivatives callback (tau cached)"] = t_all - t_tau
    dynamics = closed_loop.plant_dynamics
    ws = dynamics.CreateWorkspace()
    tau = [1.0] + [0.1] * (m - 1)
    eq8 = dynamics.StateDerivativeFunction()
    costs["plant:   of which eq. 8 (generated StateDerivativeFunction)"] = _Timed(
        lambda k: eq8(ws, *lists[k], tau), samples)
    if hasattr(eq8, "python"):
        costs["plant:     the same, its generated Python"] = _Timed(
            lambda k: eq8.python(ws, *lists[k], tau), samples)
    costs["controller: tau output callback (state and desired ports read)"] = t_tau - t_set
    p = model.num_task_coordinates()
    desired = desired_port.Eval(source_context).tolist()
    rd, rv, ra = desired[:p], desired[p:2 * p], desired[2 * p:]
    law = controller.law
    control = controller.ControlFunction()
    ws_c = closed_loop.controller_dynamics.CreateWorkspace()
    costs["controller:   of which eqs. 9-11 (generated TaskSpaceControl)"] = _Timed(
        lambda k: control(ws_c, *lists[k], rd, rv, ra), samples)
    python = getattr(control, "python", None)
    if python is not None:
        costs["controller:     the same, its generated Python"] = _Timed(
            lambda k: python(ws_c, *lists[k], rd, rv, ra), samples)
    costs["controller:   of which eq. 11 alone (generic law on floats, for scale)"] = _Timed(
        lambda k: law.Acceleration(*lists[k], rd, rv, ra, FLOAT), samples // 10)
    a = law.Acceleration(*lists[0], rd, rv, ra, FLOAT)[0]
    idt = closed_loop.controller_dynamics.InverseDynamicsTorqueFunction()
    costs["controller:   of which eq. 9 (generated InverseDynamicsTorqueFunction)"] = _Timed(
        lambda k: idt(ws, *lists[k], a), samples)
    costs["source: desired output callback at a new time"] = (
        _Timed(NewTimeAndDesired, samples) - _Timed(NewTime, samples))

    native = bench.native_plant
    native_context = native.CreateDefaultContext()
    _ZeroJointDamping(native, native_context)
    native_derivatives = native.AllocateTimeDerivatives()
    native_states = [bench.native_x0 + 0.1 * rng.standard_normal(bench.native_x0.size)
                     for _ in range(samples)]

    def NativeSet(k):
        native_context.SetContinuousState(native_states[k])

    def Native(k):
        native_context.SetContinuousState(native_states[k])
        native.CalcTimeDerivatives(native_context, native_derivatives)

    costs["native MultibodyPlant: CalcTimeDerivatives (for scale)"] = (
        _Timed(Native, samples) - _Timed(NativeSet, samples))
    return costs


# cProfile categories: (label, predicate on (filename, function name)).
_CATEGORIES = (
    ("Drake multibody calls (SetPositionsAndVelocities, CalcMassMatrix, CalcInverseDynamics)",
     lambda f, fn: f == "~" and "pydrake.multibody" in fn),
    ("generated Python (eq. 8 derivative, eqs. 9-11 control, plant outputs; compiled code is "
     "counted in its callers' own time)", lambda f, fn: f.startswith("<mm_drake")),
    ("port reads and writes, numpy conversions (Eval, SetFromVector, tolist, np.array, ...)",
     lambda f, fn: f == "~" and ("pydrake.systems.framework" in fn or "numpy" in fn
                                 or "tolist" in fn or "get_mutable_value" in fn)),
    ("Drake's integrator and framework (AdvanceTo's own time: C++ and callback dispatch)",
     lambda f, fn: f == "~" and "AdvanceTo" in fn),
    ("Python callbacks' own code (plant.py, controller.py, desired.py, multibody.py)",
     lambda f, fn: any(name in f for name in ("plant.py", "controller.py", "desired.py",
                                              "multibody.py"))),
    ("desired trajectory (trajectories/, so3.py)",
     lambda f, fn: os.path.basename(os.path.dirname(f)) == "trajectories" or "so3.py" in f),
)


def Profile(bench, duration):
    """cProfile of the "no loggers" run: self time by category and the top functions."""
    from mm_drake.systems.closed_loop import Simulate

    config = bench.config
    closed_loop = bench.BuildLoop(duration, log_period=None)
    profiler = cProfile.Profile()
    profiler.enable()
    Simulate(closed_loop, duration, q0=config.q0, eta0=config.eta0,
             integrator=config.integrator, accuracy=config.accuracy)
    profiler.disable()
    ps = pstats.Stats(profiler)
    by_category = defaultdict(float)
    rows = []
    total = 0.0
    for (filename, _, function), (_, ncalls, tottime, _, _) in ps.stats.items():
        total += tottime
        label = next((label for label, test in _CATEGORIES if test(filename, function)),
                     "other (builtins: sum, math, ...)")
        by_category[label] += tottime
        short = function if filename == "~" else f"{filename.split('/')[-1]}:{function}"
        rows.append((tottime, ncalls, short))
    rows.sort(reverse=True)
    return sorted(by_category.items(), key=lambda kv: -kv[1]), rows[:12], total


# ---- report -----------------------------------------------------------------------------------


def PrintResults(bench, duration, repeats, variants):
    stats, ratios, natives = bench.Measure(duration, repeats, variants)
    native_stats = bench.SimulateNative(duration)
    print(f"   native MultibodyPlant: {_Range(natives, '.2f')} µs per evaluation "
          f"({native_stats['steps']} steps, {native_stats['derivative_evaluations']} "
          "evaluations)")
    header = (f"   {'variant':20s} {'wall [s]':>22s} {'steps':>6s} {'evals':>6s} "
              f"{'RTF':>18s} {'µs / evaluation':>22s} {'ratio to native':>20s}")
    print(header)
    for name in variants:
        runs = stats[name]
        walls = [s["wall_time"] + s.get("signals_wall_time", 0.0) for s in runs]
        per_evaluation = [PerEvaluation(s) for s in runs]
        print(f"   {name:20s} {_Range(walls, '.3f'):>22s} {runs[0]['steps']:6d} "
              f"{runs[0]['derivative_evaluations']:6d} "
              f"{_Range([duration / w for w in walls], '.1f'):>18s} "
              f"{_Range(per_evaluation, '.1f'):>22s} "
              f"{_Range(ratios[name], '.2f'):>20s}")
    return stats, ratios


def PrintBuildTimes(robot_name, repeats):
    from mm_drake.codegen import COMPILED_VARIABLE

    cases = (("compiled, empty cache", {}, True), ("compiled, warm cache", {}, False),
             ("Python", {COMPILED_VARIABLE: "off"}, False))
    for label, env, empty in cases:
        runs = BuildTimes(robot_name, repeats, env, empty_cache=empty)
        keys = [key for key in runs[0] if key != "status"]
        parts = ", ".join(f"{key} {_Range([r[key] for r in runs], '.2f')}" for key in keys)
        print(f"   {label + ':':23s} {parts} s")
        print(f"   {'':23s} ({runs[0]['status'].split(', cached in')[0]})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(CASES), default="pioneer",
                        help="the scenario: the paper example or TIAGo's")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=7, help="interleaved repetitions")
    parser.add_argument("--build-repeats", type=int, default=3,
                        help="fresh processes timing the build (section 3)")
    parser.add_argument("--no-profile", action="store_true", help="skip section 4")
    parser.add_argument("--no-build", action="store_true", help="skip section 3")
    parser.add_argument("--build-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.build_child:
        _BuildTimeChild(args.robot)
        return
    duration = args.duration
    bench = Bench(CASES[args.robot]())
    config = bench.config

    from mm_drake.codegen import CompiledCodeStatus

    print(f"{bench.case.title}, {duration:g} s simulated; drake {version('drake')}")
    print(f"   generated code: {CompiledCodeStatus()}")
    print(f"1. Setup: Drake's Simulator, {config.integrator} at target accuracy "
          f"{config.accuracy:g}, max step {bench.max_step:g} s, on both sides.")
    print(f"   Closed loop: MobileManipulatorPlant + TaskSpaceController "
          f"(null_space={config.null_space!r}) + DesiredPostureSource "
          f"(desired_input={config.desired_input!r}), q0 = {list(config.q0)}, eta0 = 0.")
    print(f"   Native: robot.MakeMultibodyPlant(time_step=0) ({bench.robot.model.name}), zero "
          f"input, q0 as above, v0 = {list(bench.case.native_v0)}, joint damping 0 (the "
          "closed loop's dynamics have none).")
    print(f"   {args.repeats} interleaved repetitions; median [range]; each ratio = a "
          "closed-loop run / the native runs around it (as long as it).\n")

    print("2. Results")
    PrintResults(bench, duration, args.repeats, VARIANTS)
    print("   (target: 'no loggers' ratio <= 3; at most 4.5 with drake 1.51)\n")

    if not args.no_build:
        print(f"3. Build time, cold, {args.build_repeats} fresh processes (median [range]): "
              "imports, robot, closed loop (dynamics, systems, generated functions), the "
              "signals' function")
        PrintBuildTimes(args.robot, args.build_repeats)
        print("   (target for TIAGo: total <= 20 s)\n")

    if args.no_profile:
        return
    print("4. Profile")
    print("   Each system's work alone, µs per call (median of 3; distinct states and times):")
    components = [ComponentCosts(bench) for _ in range(3)]
    for key in components[0]:
        print(f"   {statistics.median(c[key] for c in components):7.1f}  {key}")
    by_category, top, total = Profile(bench, duration)
    print("\n   cProfile of the 'no loggers' run, self time by category (profiling inflates "
          "each Python call; read the shares):")
    for label, seconds in by_category:
        print(f"   {100 * seconds / total:5.1f} %  {label}")
    print("\n   Top functions by self time:")
    for tottime, ncalls, name in top:
        print(f"   {100 * tottime / total:5.1f} %  {ncalls:6d} calls  {name}")


if __name__ == "__main__":
    main()
