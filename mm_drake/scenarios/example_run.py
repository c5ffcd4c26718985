"""A scenario run with its files: the logs, the paper's figures, the joint-limit figure and an
animation, written the same way for every scenario (the examples, ``mm-drake demo`` and
``mm-drake simulate``)::

    from mm_drake.scenarios import PAPER_EXAMPLE, RunExample

    run = RunExample(PAPER_EXAMPLE, "out", "paper_example", duration=5.0)
    run.summary["final_error"], run.files
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import os
    from collections.abc import Callable

    from mm_drake.robots.robot import Robot
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.systems.closed_loop import ClosedLoop, SimulationResult

__all__ = ["ExampleRun", "RunExample", "WriteRunFiles"]


@dataclass
class ExampleRun:
    """What :func:`RunExample` produced: the scenario as run, its closed loop and result, the
    files written and the run's numbers (``mm_drake.systems.run_metrics.Summarize``)."""

    scenario: Scenario
    closed_loop: ClosedLoop
    result: SimulationResult
    files: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def WriteRunFiles(closed_loop: ClosedLoop, result: SimulationResult, out: Path,
                  name: str = "simulation", *, figures: bool = True,
                  save_data: bool = True) -> list[Path]:
    """Writes a run's files into the folder ``out``: ``<name>.npz`` and ``<name>.csv`` (every
    logged signal; ``save_data``), the paper's figures (``WritePaperFigures``) and, for a robot
    whose description has joint limits, the joint-limit figure (``PlotJointLimits``, with the
    law's limit bands where it keeps them; ``figures``). Returns the files written."""
    from mm_drake.analysis.verification import HasJointLimits

    files = []
    if save_data:
        files += [result.SaveNpz(out / f"{name}.npz"), result.SaveCsv(out / f"{name}.csv")]
    if figures:
        from mm_drake.analysis.plots import PlotJointLimits, WritePaperFigures

        law = closed_loop.controller.law
        files += WritePaperFigures(result, out, damping_threshold=law.damping.threshold)
        if HasJointLimits(closed_loop.robot):
            margin = law.limit_margin if law.position_limits is not None else None
            files += PlotJointLimits(result, closed_loop.robot.position_limits(), out,
                                     margin=margin)
    return files


def RunExample(scenario: Scenario, out_dir: str | os.PathLike[str], name: str, *,
               duration: float | None = None, robot: Robot | None = None,
               integrator: str | None = None, accuracy: float | None = None,
               progress: Callable[[float, float], object] | None = None,
               figures: bool = True, save_data: bool = True,
               animation: bool = False) -> ExampleRun:
    """Simulates ``scenario`` and writes its files into ``out_dir`` (created):
    :func:`WriteRunFiles`'s, and with ``animation`` a Meshcat animation with the robot's
    meshes (``<name>.html``).

    Args:
        scenario: the run (e.g. ``PAPER_EXAMPLE``, ``TIAGO_EXAMPLE``).
        out_dir: the output folder.
        name: the stem of the data and animation files.
        duration: simulated time [s] (default the scenario's; shorter for quick runs).
        robot: the scenario's robot made already (default ``scenario.MakeRobot()``).
        integrator, accuracy: override the scenario's.
        progress: ``callback(t, duration)`` after every step.
        figures, save_data, animation: which files to write.

    Returns:
        An :class:`ExampleRun`.

    Raises:
        ValueError: ``duration`` not finite and > 0 s, or what the scenario raises.
    """
    from mm_drake.systems.run_metrics import Summarize

    changes = {}
    if duration is not None:
        duration = float(duration)
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration must be finite and > 0 s; got {duration!r}")
        changes["duration"] = duration
    if integrator is not None:
        changes["integrator"] = integrator
    if accuracy is not None:
        changes["accuracy"] = accuracy
    scenario = replace(scenario, **changes)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    closed_loop = scenario.Build(robot)
    result = scenario.RunClosedLoop(closed_loop, progress=progress)
    files = WriteRunFiles(closed_loop, result, out, name, figures=figures, save_data=save_data)
    if animation:
        from mm_drake.analysis.animation import SaveAnimationHtml

        files.append(SaveAnimationHtml(out / f"{name}.html", result.times, result.q,
                                       robot=closed_loop.robot,
                                       r_desired_path=result.r_d[:, :3],
                                       r_actual_path=result.r[:, :3]))
    summary = Summarize(result, closed_loop.model, closed_loop.robot)
    return ExampleRun(scenario=scenario, closed_loop=closed_loop, result=result, files=files,
                      summary=summary)
