"""Benchmark of the inverse-reachability grid (``mm_drake.planning.placement.PlacementGrid``):
cells per second of one batched call against the same function run one configuration per
batched call (``chunk=1``), in the same process, on TIAGo; and PlaceBase on the three targets
on a table of ``tests/test_planning_placement.py`` (the grid, then Reach from its best cell).

Prints, for grids of increasing size: the cells, the wall time of the batched call, cells/s,
the batched kinematics calls, and cells/s one configuration at a time on a sub-grid of the
same cells, with the ratio batched / one at a time; then
PlaceBase's times and its score against the grid's best cell, per measure.

Usage: ``.venv/bin/python benchmarks/bench_placement.py [--sizes 10 30 45 70]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mm_drake.planning.placement import PlaceBase, PlacementGrid
from mm_drake.robots import Tiago
from mm_drake.scene import Box, Scene

TARGET = np.array([1.25, 0.0, 0.92])
TABLE = Scene((Box("table", size=(0.8, 1.2, 0.72), xyz=(1.45, 0.0, 0.36)),), name="table")
TARGETS = np.array([[1.15, -0.3, 0.95], [1.25, 0.0, 0.92], [1.15, 0.3, 0.95]])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 45, 70])
    args = parser.parse_args()
    robot = Tiago()
    PlacementGrid(robot, TARGET, [0.0], [0.0])  # the batched kinematics generated once
    print("PlacementGrid on TIAGo, one target, the base facing it:")
    for size in args.sizes:
        xs, ys = np.linspace(-0.2, 1.2, size), np.linspace(-0.9, 0.9, size)
        grid = PlacementGrid(robot, TARGET, xs, ys)
        rate = grid["cells"] / grid["seconds"]
        # The same function one configuration per batched call (chunk=1), on every
        # ``stride``-th row and column of the grid.
        stride = max(1, size // 7)
        start = time.perf_counter()
        loop = PlacementGrid(robot, TARGET, xs[::stride], ys[::stride], chunk=1)
        loop_rate = loop["cells"] / (time.perf_counter() - start)
        print(f"  {grid['cells']:6d} cells: {grid['seconds']:7.2f} s, {rate:8.0f} cells/s, "
              f"{grid['batch_calls']} batched calls; one at a time {loop_rate:6.1f} cells/s; "
              f"batched / one at a time = {rate / loop_rate:6.1f}")
    print("PlaceBase, three targets on a table, a 10 x 9 grid, one start:")
    for score in ("manipulability", "margin"):
        start = time.perf_counter()
        p = PlaceBase(robot, TARGETS, np.linspace(0.0, 0.9, 10), np.linspace(-0.6, 0.6, 9),
                      scene=TABLE, starts=1, score=score)
        print(f"  {score:14s}: {time.perf_counter() - start:5.1f} s (grid {p.grid_seconds:.2f} s,"
              f" optimization {p.seconds:.2f} s); score {p.score:.4f} against the grid's best "
              f"{p.grid_best:.4f}")


if __name__ == "__main__":
    main()
