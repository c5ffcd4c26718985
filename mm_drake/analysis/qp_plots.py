"""What a QP run kept, drawn: the margin of every constraint group to its bound over time
(computed from the logged signals and the robot's description, not from the controller's own
report), which constraints the QP found active or relaxed at each control step, and what each
step's solve cost.

:func:`ConstraintMargins` gives the margins (arrays); :func:`DrawQpRun` draws them
(:mod:`matplotlib`, Agg canvas, as :mod:`mm_drake.analysis.plots`), :func:`PlotQpRun` writes the
figure as PNG and SVG.

Margins, per control step (each group's smallest over its members; > 0 inside, 0 at the bound):

- efforts: ``effort_j − |τ_j − τ_passive,j|`` as a fraction of ``effort_j``;
- speeds: ``v_j − |η_j|`` as a fraction of ``v_j``;
- joint limits: the distance of each joint to its nearer limit as a fraction of its range;
- distances: the closest recorded pair's distance minus d_min [m] (with a scene).

Units: SI; fractions are dimensionless.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.analysis.plots import LegendOutside, NewFigure, SaveFigures

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.robots.robot import Robot
    from mm_drake.systems.closed_loop import SimulationResult

__all__ = ["ConstraintMargins", "DrawQpRun", "PlotQpRun"]


def _Records(result):
    records = result.controller_records
    if records is None or "active" not in records:
        raise ValueError("the result is not a QP run's (no controller records with the "
                         "constraints' activity): simulate a closed loop built with "
                         "controller='qp'")
    return records


def ConstraintMargins(result: SimulationResult, robot: Robot,
                      minimum_distance: float | None = None,
                      limits: ActuatorLimits | None = None) -> dict:
    """The margins of the module docstring at every control step of a QP run: a dict
    ``{"t": (N,), group: (N,)}`` with the groups the robot has limits for (``"efforts"``,
    ``"speeds"``, ``"joint_limits"``, and ``"distances"`` with ``minimum_distance``);
    ``limits``: the actuator limits the run kept (default the description's,
    ``robot.ActuatorLimits()``)."""
    from mm_drake.robots.limits import CompensatedActuators, HoldingEfforts

    records = _Records(result)
    model = robot.model
    n = model.num_positions()
    q, eta, tau = records["x"][:, :n], records["x"][:, n:], records["tau"]
    limits = robot.ActuatorLimits() if limits is None else limits
    out = {"t": records["t"]}
    effort = np.array(limits.effort)
    finite = np.isfinite(effort)
    if finite.any():
        motor = tau.copy()
        compensated = CompensatedActuators(robot)
        if compensated:
            dynamics = robot.MakeDynamics()
            for k, qk in enumerate(q):
                motor[k, compensated] -= HoldingEfforts(dynamics, qk)[compensated]
        out["efforts"] = np.min((effort[finite] - np.abs(motor[:, finite])) / effort[finite],
                                axis=1)
    speed = np.array(limits.velocity)
    finite = np.isfinite(speed)
    if finite.any():
        out["speeds"] = np.min((speed[finite] - np.abs(eta[:, finite])) / speed[finite], axis=1)
    lower, upper = robot.position_limits()
    joints = np.isfinite(lower) & np.isfinite(upper)
    joints[list(model.base.pose_indices())] = False
    if joints.any():
        span = upper[joints] - lower[joints]
        out["joint_limits"] = np.min(np.minimum(q[:, joints] - lower[joints],
                                                upper[joints] - q[:, joints]) / span, axis=1)
    if minimum_distance is not None and records["distance"].shape[1]:
        closest = records["distance"][:, 0]
        out["distances"] = closest - minimum_distance
    return out


def DrawQpRun(result: SimulationResult, robot: Robot,
              minimum_distance: float | None = None,
              limits: ActuatorLimits | None = None) -> Figure:
    """Three panels: the margins (top; :func:`ConstraintMargins`), which constraint groups
    were active or relaxed at each step (middle), the solve time per step (bottom)."""
    records = _Records(result)
    margins = ConstraintMargins(result, robot, minimum_distance, limits)
    t = margins["t"]
    fig, axes = NewFigure(3, 1, (8.0, 7.5), sharex=True)
    ax = axes[0]
    for group in ("efforts", "speeds", "joint_limits"):
        if group in margins:
            ax.plot(t, margins[group], label=f"{group} (fraction of the limit)")
    if "distances" in margins:
        ax.plot(t, margins["distances"], label="closest distance − d_min [m]")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("margin to the bound")
    ax.set_title("constraints and their bounds (from the logged signals)")
    LegendOutside(ax)
    names = result.names.get("constraints") or []
    groups = list(dict.fromkeys(name.split(":")[0] for name in names))
    ax = axes[1]
    active, slack = records["active"], records["slack"]
    for row, group in enumerate(groups):
        columns = [i for i, name in enumerate(names) if name.startswith(group + ":")]
        on = active[:, columns].any(axis=1)
        relaxed = (slack[:, columns] > 1e-9).any(axis=1)
        ax.fill_between(t, row - 0.4, row + 0.4, where=on, step="post", color="tab:blue",
                        alpha=0.6, label="active" if row == 0 else None)
        ax.fill_between(t, row - 0.4, row + 0.4, where=relaxed, step="post", color="tab:red",
                        alpha=0.8, label="relaxed" if row == 0 else None)
    ax.set_yticks(range(len(groups)), groups)
    ax.set_ylim(-0.6, len(groups) - 0.4)
    ax.set_title("which constraints the QP found active")
    LegendOutside(ax)
    ax = axes[2]
    ax.plot(t, records["solve_time"][:, 0] * 1e6, lw=0.6)
    ax.set_ylabel("solve time [µs]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"the solver's time per control step (median "
                 f"{np.median(records['solve_time']) * 1e6:.0f} µs)")
    return fig


def PlotQpRun(result: SimulationResult, robot: Robot, out_dir: str | os.PathLike[str],
              stem: str = "qp_constraints", minimum_distance: float | None = None
              ) -> list[Path]:
    """Writes :func:`DrawQpRun`'s figure as ``<stem>.png`` and ``.svg``; returns the paths."""
    return SaveFigures(DrawQpRun(result, robot, minimum_distance), out_dir, stem)
