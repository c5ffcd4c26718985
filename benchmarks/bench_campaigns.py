"""Benchmark of campaigns: runs per minute on each executor, the speed-up from 1 to 2 workers,
and what the executors cost per run.

A campaign of ``--runs`` runs of the paper's Figure 2 scenario (``--duration`` s each, random
initial errors, a perfect model) runs on:

- ``sequential``: this process (after a warm-up run, so that the robot and its generated code
  are built);
- ``processes 1`` and ``processes 2``: local worker processes (spawned; each builds its robot
  on its first run, which the times include);
- ``dask 2``: a Dask LocalCluster of 2 single-threaded worker processes (started before the
  clock; its workers too build their robot on their first run).

Every executor's results are checked bit-identical to the sequential ones (timing aside).

Overheads:

- per run, from the campaign: wall time × workers − the runs' own time in the workers (each
  record's ``timing.wall_time``), divided by the runs: what the executor (pickling, queues,
  the scheduler, writing the results file) and the workers' start add to a run;
- the scheduler alone: ``--tasks`` tasks that return a record-sized dict at once, through each
  executor's ``Map``: wall time per task.

The machine is shared: ``os.getloadavg()`` is printed before and after, and, per executor,
how many workers were busy at once (the runs' wall time summed / the campaign's) and the runs'
CPU share (CPU time / wall time): with other work on the 2 cores the 2-worker speed-up is
bounded by what is free, which the CPU share shows.

Usage: ``.venv/bin/python benchmarks/bench_campaigns.py [--runs 48] [--duration 20]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from mm_drake.campaigns import (
    Campaign,
    DaskExecutor,
    ProcessExecutor,
    RunCampaign,
    RunOne,
    SequentialExecutor,
    Uniform,
)
from mm_drake.campaigns.runner import RESULTS_NAME, ReadRecords
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE


def _Campaign(runs, duration):
    base = replace(PAPER_EXAMPLE, duration=duration, initial_task_error=(0, 0, 0))
    return Campaign(name="bench", scenario=base, samples=runs, seed=1, vary={
        "initial_task_error": Uniform((-0.2, -0.2, -0.3), (0.2, 0.2, 0.3))})


class _Task:
    def __init__(self, index):
        self.index = index


def Echo(task):
    """A task that does nothing: what the executor alone costs."""
    return {"index": task.index, "payload": [0.0] * 64}


def _Deterministic(records):
    return sorted(({k: v for k, v in r.items() if k != "timing"} for r in records),
                  key=lambda r: r["index"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=48)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--tasks", type=int, default=400)
    args = parser.parse_args()
    campaign = _Campaign(args.runs, args.duration)
    print(f"campaign: {len(campaign)} runs of the Figure 2 scenario, {args.duration:g} s each; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    RunOne(campaign.Task(0))  # warm-up of this process (robot, generated code)
    rows = []
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in (("sequential", SequentialExecutor),
                           ("processes 1", lambda: ProcessExecutor(1)),
                           ("processes 2", lambda: ProcessExecutor(2)),
                           ("dask 2", lambda: DaskExecutor(workers=2))):
            start = time.perf_counter()
            executor = make()
            startup = time.perf_counter() - start
            with executor:
                info = RunCampaign(campaign, Path(tmp) / name.replace(" ", "_"), executor)
                # The scheduler alone: trivial tasks.
                tasks = [_Task(i) for i in range(args.tasks)]
                start = time.perf_counter()
                count = sum(1 for _ in executor.Map(Echo, tasks))
                per_task = (time.perf_counter() - start) / count
            records = ReadRecords(Path(tmp) / name.replace(" ", "_") / RESULTS_NAME)
            deterministic = _Deterministic(records)
            if reference is None:
                reference = deterministic
            workers = getattr(executor, "workers", 1) if name != "dask 2" else 2
            inside = sum(r["timing"]["wall_time"] for r in records)
            cpu = sum(r["timing"]["cpu_time"] for r in records)
            rows.append({"name": name, "workers": workers, "wall": info["wall_time"],
                         "busy": inside / info["wall_time"], "cpu_share": cpu / inside,
                         "cpu_per_minute": 60.0 * len(records) / cpu,
                         "startup": startup, "per_minute": 60.0 * len(records) /
                         info["wall_time"], "overhead": (info["wall_time"] * workers - inside)
                         / len(records), "run": inside / len(records), "per_task": per_task,
                         "identical": deterministic == reference})
    print(f"{'executor':<12} {'wall s':>7} {'runs/min':>9} {'run s':>7} {'overhead/run s':>15} "
          f"{'no-op task ms':>14} {'start s':>8} {'busy':>5} {'cpu share':>9} "
          f"{'runs/cpu-min':>12} identical")
    for r in rows:
        print(f"{r['name']:<12} {r['wall']:7.2f} {r['per_minute']:9.1f} {r['run']:7.3f} "
              f"{r['overhead']:15.3f} {1e3 * r['per_task']:14.2f} {r['startup']:8.2f} "
              f"{r['busy']:5.2f} {r['cpu_share']:9.2f} {r['cpu_per_minute']:12.1f} "
              f"{r['identical']}")
    print("busy: the runs' wall time summed over the workers / the campaign's wall time (how many "
          "workers were running at once); cpu share: the runs' CPU time / their wall time (below "
          "1: the worker waited for a core, e.g. taken by other programs)")
    by = {r["name"]: r for r in rows}
    print(f"speed-up 1 -> 2 local processes: "
          f"{by['processes 2']['per_minute'] / by['processes 1']['per_minute']:.2f}x; "
          f"2-worker LocalCluster vs 1 process: "
          f"{by['dask 2']['per_minute'] / by['processes 1']['per_minute']:.2f}x")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
