"""Benchmark: a campaign over continuous random gains against the same campaign on a grid, in
one process.

Two campaigns of ``--runs`` runs of the paper's Figure 2 scenario (``--duration`` s each) differ
only in how the gains are drawn: ``natural_frequency`` ω_n (K_p = ω_n² I, K_d = 2 ω_n I) and
``null_space_damping`` k_null from ``Uniform`` distributions (every run a new gain set), or from
``Grid``s of ``--grid`` values each (a few gain sets, each run several times with random initial
errors). The law's gains are run-time parameters of its generated code, so both campaigns run
the same generated (and compiled) code: the continuous one should run as many runs per minute
as the grid (the goal: continuous >= grid). Printed per campaign: runs per minute, and what it
traced and compiled (``mm_drake.codegen.GenerationCounts``; after a warm-up run that generates
the structure's code once).

The campaigns run alternately, ``--rounds`` times each, every round with new random draws
(another seed: no gain set was run, or compiled, before); the machine is shared, so the load
average is printed before and after; the ratio is of the runs per minute over all rounds.

Usage: ``.venv/bin/python benchmarks/bench_campaign_gains.py [--runs 24] [--duration 10]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from mm_drake.campaigns import Campaign, Grid, RunCampaign, RunOne, Uniform
from mm_drake.campaigns.runner import RESULTS_NAME, ReadRecords
from mm_drake.codegen import CompiledCodeStatus, GenerationCounts
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

#: The ranges the gains are drawn from (ω_n [rad/s], k_null [1/s]).
OMEGA_RANGE = (1.0, 4.0)
NULL_DAMPING_RANGE = (1.0, 3.0)


def _Campaigns(runs, duration, grid, seed):
    base = replace(PAPER_EXAMPLE, duration=duration, initial_task_error=(0, 0, 0))
    errors = Uniform((-0.1, -0.1, -0.2), (0.1, 0.1, 0.2))
    continuous = Campaign(name="continuous_gains", scenario=base, samples=runs, seed=seed, vary={
        "natural_frequency": Uniform(*OMEGA_RANGE),
        "null_space_damping": Uniform(*NULL_DAMPING_RANGE),
        "initial_task_error": errors})
    per_point = max(1, runs // (grid * grid))
    gridded = Campaign(name="grid_gains", scenario=base, samples=per_point, seed=seed, vary={
        "natural_frequency": Grid.Linspace(*OMEGA_RANGE, grid),
        "null_space_damping": Grid.Linspace(*NULL_DAMPING_RANGE, grid),
        "initial_task_error": errors})
    return continuous, gridded


def _Difference(after, before):
    return {k: after[k] - before[k] for k in after}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=24, help="runs per campaign")
    parser.add_argument("--duration", type=float, default=10.0, help="s per run")
    parser.add_argument("--grid", type=int, default=2, help="values per gain grid")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    continuous, gridded = _Campaigns(args.runs, args.duration, args.grid, seed=1)
    print(f"campaigns: {len(continuous)} runs with continuous random (omega_n, k_null) and "
          f"{len(gridded)} on a {args.grid} x {args.grid} grid of them, {args.duration:g} s "
          f"each; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(f"compiled code: {CompiledCodeStatus()}")
    before = GenerationCounts()
    start = time.perf_counter()
    warm = RunOne(continuous.Task(0))
    print(f"warm-up run (robot and generated code built): {time.perf_counter() - start:.2f} s, "
          f"status {warm['status']}, generated {_Difference(GenerationCounts(), before)}")
    totals = {c.name: {"runs": 0, "wall": 0.0, "counts": None} for c in (continuous, gridded)}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            # Every round draws new gains (another seed): none of them was run before.
            for campaign in _Campaigns(args.runs, args.duration, args.grid, seed=10 + round_):
                folder = Path(tmp) / f"{campaign.name}_{round_}"
                before = GenerationCounts()
                info = RunCampaign(campaign, folder)
                generated = _Difference(GenerationCounts(), before)
                records = ReadRecords(folder / RESULTS_NAME)
                failed = sum(r["status"] != "ok" for r in records)
                total = totals[campaign.name]
                total["runs"] += len(records)
                total["wall"] += info["wall_time"]
                total["counts"] = generated if total["counts"] is None else {
                    k: total["counts"][k] + v for k, v in generated.items()}
                gains = len({(r["parameters"]["natural_frequency"],
                              r["parameters"]["null_space_damping"]) for r in records})
                rows.append((campaign.name, round_, len(records), gains, info["wall_time"],
                             60.0 * len(records) / info["wall_time"], failed, generated))
    print(f"{'campaign':<18} {'round':>5} {'runs':>5} {'gain sets':>9} {'wall s':>7} "
          f"{'runs/min':>9} {'failed':>6}  generated (traces, sources, C builds, C loads, "
          "C shared)")
    for name, round_, runs, gains, wall, per_minute, failed, generated in rows:
        print(f"{name:<18} {round_:>5} {runs:>5} {gains:>9} {wall:7.2f} {per_minute:9.1f} "
              f"{failed:>6}  {generated['traces']}, {generated['sources']}, "
              f"{generated['c_builds']}, {generated['c_loads']}, {generated['c_shared']}")
    rate = {name: 60.0 * t["runs"] / t["wall"] for name, t in totals.items()}
    print(f"runs per minute over {args.rounds} rounds: continuous "
          f"{rate[continuous.name]:.1f}, grid {rate[gridded.name]:.1f}; continuous / grid = "
          f"{rate[continuous.name] / rate[gridded.name]:.2f} (goal >= 1)")
    print(f"generated during the campaigns: continuous {totals[continuous.name]['counts']}, "
          f"grid {totals[gridded.name]['counts']}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
