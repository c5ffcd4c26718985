"""Benchmark of the closed loop: the paper example (Figure 2 scenario) simulated for 20 s.

Prints, all measured in this one process:

1. the paper example as the figures run it (loggers at 100 Hz): wall time, integrator steps,
   derivative evaluations, real-time factor;
2. the cost per derivative evaluation of the closed loop without the loggers' publishing (the
   loggers force a step every 10 ms and evaluate the expensive λ output), against Drake's
   native continuous MultibodyPlant of the same URDF (time_step = 0, zero input, same
   integrator, accuracy and step limit), and their ratio;
3. the cost of each subsystem alone (plant derivatives, controller τ output, desired-posture
   source) per evaluation;
4. a cProfile summary of the closed loop: where the time goes, by function and by file.

Each timing is the median of ``--repeats`` interleaved runs (the machine is shared; differences
under ~10 % are noise).

Usage: ``.venv/bin/python benchmarks/bench_closed_loop.py [--duration 20] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from mm_drake.diagram import Simulate
from mm_drake.multibody import LoadMobileManipulatorPlant
from mm_drake.paper_example import PAPER_EXAMPLE, BuildPaperExample


def SimulateClosedLoop(duration, log_period, desired_input="separate"):
    closed_loop = BuildPaperExample(PAPER_EXAMPLE, duration=duration, log_period=log_period,
                                    desired_input=desired_input)
    result = Simulate(closed_loop, duration, q0=PAPER_EXAMPLE.q0, eta0=PAPER_EXAMPLE.eta0,
                      integrator=PAPER_EXAMPLE.integrator, accuracy=PAPER_EXAMPLE.accuracy)
    return result.stats


def SimulateNative(duration):
    """Drake's continuous MultibodyPlant of the same URDF, no input, from the example's q0 with
    a velocity of the example's size, same integrator settings."""
    plant = LoadMobileManipulatorPlant(time_step=0.0)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(context, np.concatenate(
        [PAPER_EXAMPLE.q0, [0.3, 0.05, 0.3, 0.1, 0.1]]))
    integrator = ResetIntegratorFromFlags(simulator, PAPER_EXAMPLE.integrator, 0.1)
    integrator.set_target_accuracy(PAPER_EXAMPLE.accuracy)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    return {"steps": integrator.get_num_steps_taken(),
            "derivative_evaluations": integrator.get_num_derivative_evaluations(),
            "wall_time": wall}


def PerEvaluation(stats):
    return stats["wall_time"] / stats["derivative_evaluations"] * 1e6


def ComponentCosts(samples=5000):
    """µs per evaluation of each subsystem alone, at distinct states/times (no caching)."""
    closed_loop = BuildPaperExample(PAPER_EXAMPLE, log_period=PAPER_EXAMPLE.duration)
    rng = np.random.default_rng(0)
    states = [np.concatenate([np.array(PAPER_EXAMPLE.q0) + 0.1 * rng.standard_normal(5),
                              0.2 * rng.standard_normal(4)]) for _ in range(samples)]

    def Time(fn):
        start = time.perf_counter()
        for k in range(samples):
            fn(k)
        return (time.perf_counter() - start) / samples * 1e6

    plant = closed_loop.plant
    plant_context = plant.CreateDefaultContext()
    plant.get_input_port(0).FixValue(plant_context, np.array([1.0, 0.1, 0.05, 0.01]))
    derivatives = plant.AllocateTimeDerivatives()
    plant_state = plant_context.get_mutable_continuous_state_vector()

    def Plant(k):
        plant_state.SetFromVector(states[k])
        plant.CalcTimeDerivatives(plant_context, derivatives)

    def PlantSetOnly(k):
        plant_state.SetFromVector(states[k])

    controller = closed_loop.controller
    controller_context = controller.CreateDefaultContext()
    state_port = controller.GetInputPort("plant_state")
    for name in ("r_d", "rdot_d", "rddot_d"):
        controller.GetInputPort(name).FixValue(controller_context, np.array([1.0, 0.1, 1.6]))
    tau_port = controller.GetOutputPort("tau")

    def Controller(k):
        state_port.FixValue(controller_context, states[k])
        tau_port.Eval(controller_context)

    def ControllerFixOnly(k):
        state_port.FixValue(controller_context, states[k])

    source = closed_loop.source
    source_context = source.CreateDefaultContext()
    source_ports = [source.GetOutputPort(n) for n in ("r_d", "rdot_d", "rddot_d")]

    def Source(k):
        source_context.SetTime(k * 1e-3)
        for port in source_ports:
            port.Eval(source_context)

    return {
        "plant DoCalcTimeDerivatives (fixed tau)": Time(Plant) - Time(PlantSetOnly),
        "controller tau output (fixed r_d, rdot_d, rddot_d)": Time(Controller)
        - Time(ControllerFixOnly),
        "desired-posture source (3 outputs at a new time)": Time(Source),
    }


def Profile(duration):
    closed_loop = BuildPaperExample(PAPER_EXAMPLE, duration=duration, log_period=duration)
    profiler = cProfile.Profile()
    profiler.enable()
    stats = Simulate(closed_loop, duration, q0=PAPER_EXAMPLE.q0, eta0=PAPER_EXAMPLE.eta0,
                     integrator=PAPER_EXAMPLE.integrator, accuracy=PAPER_EXAMPLE.accuracy).stats
    profiler.disable()
    buffer = io.StringIO()
    ps = pstats.Stats(profiler, stream=buffer)
    ps.sort_stats("tottime").print_stats(18)
    by_file = defaultdict(float)
    total = 0.0
    for (filename, _, function), (_, _, tottime, _, _) in ps.stats.items():
        if "mm_drake" in filename or filename.startswith("<mm_drake"):
            key = Path(filename.strip("<>").split()[0]).name if not filename.startswith(
                "<") else filename.split()[0].strip("<") + " (compiled: " + function + ")"
        elif filename == "~":
            key = "pydrake / builtins: " + function.split(" of ")[0].strip("<>")
        else:
            key = Path(filename).name
        by_file[key] += tottime
        total += tottime
    return buffer.getvalue(), sorted(by_file.items(), key=lambda kv: -kv[1]), total, stats


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repetitions")
    args = parser.parse_args(argv)
    duration = args.duration

    runs = defaultdict(list)
    for _ in range(args.repeats):
        runs["example"].append(SimulateClosedLoop(duration, PAPER_EXAMPLE.log_period))
        runs["no_log"].append(SimulateClosedLoop(duration, duration))
        runs["stacked"].append(SimulateClosedLoop(duration, duration, "stacked"))
        runs["native"].append(SimulateNative(duration))

    def Median(key, field):
        return statistics.median(r[field] for r in runs[key])

    def MedianPerEvaluation(key):
        return statistics.median(PerEvaluation(r) for r in runs[key])

    print(f"Paper example (Figure 2 scenario), {duration:g} s, {PAPER_EXAMPLE.integrator} at "
          f"accuracy {PAPER_EXAMPLE.accuracy:g}; medians of {args.repeats} runs\n")
    ex = runs["example"][0]
    wall = Median("example", "wall_time")
    print("1. As the figures run it (loggers at 100 Hz):")
    print(f"   wall time              {wall:8.3f} s")
    print(f"   steps                  {ex['steps']:8d}")
    print(f"   derivative evaluations {ex['derivative_evaluations']:8d}")
    print(f"   real-time factor       {duration / wall:8.1f} x")
    print(f"   cost per evaluation    {MedianPerEvaluation('example'):8.1f} µs "
          "(includes the loggers' publishing)\n")
    nl, nat = runs["no_log"][0], runs["native"][0]
    closed = MedianPerEvaluation("no_log")
    native = MedianPerEvaluation("native")
    print("2. Cost per derivative evaluation, same integrator settings, no loggers:")
    print(f"   closed loop            {closed:8.1f} µs   ({nl['steps']} steps, "
          f"{nl['derivative_evaluations']} evaluations, wall "
          f"{Median('no_log', 'wall_time'):.3f} s, RTF "
          f"{duration / Median('no_log', 'wall_time'):.1f})")
    print(f"   native MultibodyPlant  {native:8.1f} µs   ({nat['steps']} steps, "
          f"{nat['derivative_evaluations']} evaluations)")
    print(f"   ratio                  {closed / native:8.2f} x   (target: 6x or better)")
    stacked = MedianPerEvaluation("stacked")
    print(f"   closed loop, stacked   {stacked:8.1f} µs   (desired_input='stacked': one desired "
          "port instead of three)")
    print(f"   ratio, stacked         {stacked / native:8.2f} x")
    print(f"   ratio with loggers     {MedianPerEvaluation('example') / native:8.2f} x\n")

    print("3. Each subsystem alone, µs per evaluation:")
    components = [ComponentCosts() for _ in range(3)]
    for key in components[0]:
        print(f"   {statistics.median(c[key] for c in components):7.1f}  {key}")
    print()

    text, by_file, total, _ = Profile(duration)
    print("4. cProfile of the closed loop without loggers (profiling inflates Python calls;")
    print("   read the shares, not the absolute times). Self time by file / callee:")
    for key, seconds in by_file[:14]:
        print(f"   {100 * seconds / total:5.1f} %  {key}")
    print("\n   Top functions by self time:")
    print("\n".join("   " + line for line in text.splitlines()[6:30] if line.strip()))


if __name__ == "__main__":
    main()
