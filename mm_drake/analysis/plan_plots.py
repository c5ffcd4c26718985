"""Figures of a plan (``mm_drake.planning.Plan``): what it moves, against the limits it keeps.

:func:`WritePlanFigures` writes, as PNG and SVG each (:data:`PLAN_FIGURE_STEMS`):

- ``plan_joints``: each joint of the chain after the base's (x, y, φ), q(t) between the knots
  (the plan's cubic, :meth:`~mm_drake.planning.plan.Plan.StateTrajectory`) and at them, with the
  range outside its joint limits shaded;
- ``plan_efforts``: τ_j(t) as a fraction of each finite effort limit, ±1 marked (a kinematic
  plan's τ is eq. 9's at its state: drawn, though the plan did not bound it);
- ``plan_speeds``: η_j(t) as a fraction of each finite speed limit;
- ``plan_plane``: the base's path and the end effector's in the floor's plane, the base's
  heading at the knots, the goal, and the footprint of every obstacle of the plan's scene (the
  convex hull of its shape projected on the floor);
- ``plan_distances`` (with a scene): the smallest distance between the robot and the scene
  over time against d_min, from the distances the planner kept
  (``mm_drake.planning.transcription.DistanceRows``, the same shapes and pairs).

Each ``DrawPlanX`` returns a Figure (the Agg canvas of :mod:`mm_drake.analysis.plots`: no
pyplot, the backend untouched); :func:`PlanSamples` gives the dense samples they draw.

Units: SI (s, m, rad); fractions of a limit are dimensionless.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.analysis.plots import (
    FIGURE_FORMATS,
    CoordinateLabel,
    LegendOutside,
    NewFigure,
    SaveFigures,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from mm_drake.planning.plan import Plan
    from mm_drake.scene import Scene

__all__ = ["DrawPlanDistances", "DrawPlanEfforts", "DrawPlanJoints", "DrawPlanPlane",
           "DrawPlanSpeeds", "ObstacleFootprint", "PLAN_FIGURE_STEMS", "PlanDistances",
           "PlanFigureStems", "PlanSamples", "WritePlanFigures"]

#: Every figure :func:`WritePlanFigures` can write (``plan_distances`` only with a scene).
PLAN_FIGURE_STEMS = ("plan_joints", "plan_efforts", "plan_speeds", "plan_plane",
                     "plan_distances")
#: Samples per knot interval the figures draw the plan's cubic at.
SAMPLES_PER_INTERVAL = 12


def PlanSamples(plan: Plan, per_interval: int = SAMPLES_PER_INTERVAL
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, q, η, τ) at ``per_interval`` points per knot interval, the knots included: the
    plan's state trajectory (the collocation's cubic) and its τ (linear between the knots)."""
    if int(per_interval) < 1:
        raise ValueError(f"per_interval must be an integer >= 1; got {per_interval!r}")
    n = plan.robot.model.num_positions()
    x, u = plan.StateTrajectory(), plan.TorqueTrajectory()
    t = np.concatenate([np.linspace(a, b, int(per_interval), endpoint=False)
                        for a, b in zip(plan.times[:-1], plan.times[1:])] + [plan.times[-1:]])
    X = np.array([x.value(s)[:, 0] for s in t])
    U = np.array([u.value(s)[:, 0] for s in t])
    return t, X[:, :n], X[:, n:], U


def _JointIndices(plan):
    model = plan.robot.model
    return list(range(model.base.num_chain_positions(), model.chain.num_joints()))


def DrawPlanJoints(plan: Plan) -> Figure:
    """Each joint of the chain after the base's pose: q(t) (the plan's cubic; dots at the
    knots) with the ranges outside its joint limits shaded."""
    model = plan.robot.model
    joints = _JointIndices(plan)
    names = model.position_names()
    lower, upper = plan.robot.position_limits()
    cols = 2 if len(joints) > 1 else 1
    rows = max(1, math.ceil(len(joints) / cols))
    fig, axes = NewFigure(rows, cols, (4.2 * cols, 2.2 * rows + 0.6), squeeze=False,
                          sharex=True)
    t, q, _, _ = PlanSamples(plan)
    from mm_drake.kinematics.units import PositionUnits

    units = PositionUnits(model)
    for k, ax in enumerate(axes.ravel()):
        if k >= len(joints):
            ax.set_visible(False)
            continue
        i = joints[k]
        ax.plot(t, q[:, i], color="C0")
        ax.plot(plan.times, plan.q[:, i], "o", color="C0", markersize=3)
        span = [float(np.min(q[:, i])), float(np.max(q[:, i]))]
        for bound in (lower[i], upper[i]):
            if np.isfinite(bound):
                span += [float(bound)]
        pad = 0.15 * max(span[-1] - span[0], max(span) - min(span), 1e-3)
        low, high = min(span) - pad, max(span) + pad
        if np.isfinite(lower[i]):
            ax.axhspan(low, lower[i], color="C3", alpha=0.15)
            ax.axhline(lower[i], color="C3", linewidth=0.8)
        if np.isfinite(upper[i]):
            ax.axhspan(upper[i], high, color="C3", alpha=0.15)
            ax.axhline(upper[i], color="C3", linewidth=0.8)
        ax.set_ylim(low, high)
        ax.set_ylabel(f"{CoordinateLabel(names[i])} [{units[i]}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(f"Joint paths of the plan (shaded: beyond the joint limits), "
                 f"T = {plan.duration:.3g} s")
    return fig


def _FractionFigure(plan, values, limits, what, note):
    names = plan.robot.model.actuator_velocity_names()
    limits = np.asarray(limits, dtype=float)
    finite = [j for j in range(len(names)) if np.isfinite(limits[j])]
    fig, ax = NewFigure(1, 1, (7.6, 4.2))
    t = values[0]
    for j in finite:
        ax.plot(t, values[1][:, j] / limits[j], label=CoordinateLabel(names[j]))
    ax.axhline(1.0, color="C3", linewidth=1.0)
    ax.axhline(-1.0, color="C3", linewidth=1.0)
    ax.axhspan(1.0, 1.2, color="C3", alpha=0.15)
    ax.axhspan(-1.2, -1.0, color="C3", alpha=0.15)
    ax.set_ylim(-1.2, 1.2)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"{what} / its limit [-]")
    ax.grid(True, alpha=0.3)
    if finite:
        LegendOutside(ax)
    free = [names[j] for j in range(len(names)) if j not in finite]
    title = f"{what.capitalize()} of the plan against the limits"
    if free:
        title += f" (no limit: {', '.join(CoordinateLabel(n) for n in free)})"
    ax.set_title(title + note, fontsize="medium")
    return fig


def _Limits(plan):
    return plan.options.limits if plan.options.limits is not None else \
        plan.robot.ActuatorLimits()


def DrawPlanEfforts(plan: Plan) -> Figure:
    """τ_j(t) / effort_j for every actuator with a finite effort limit (τ linear between the
    knots); a kinematic plan's τ is eq. 9's at its state (not bounded by the plan)."""
    t, _, _, tau = PlanSamples(plan)
    note = ("" if plan.tau_source == "decision" else
            "\nτ from eq. 9 at the kinematic plan's state (not bounded by it)")
    return _FractionFigure(plan, (t, tau), _Limits(plan).effort, "effort τ", note)


def DrawPlanSpeeds(plan: Plan) -> Figure:
    """η_j(t) / velocity_j for every actuator with a finite speed limit."""
    t, _, eta, _ = PlanSamples(plan)
    return _FractionFigure(plan, (t, eta), _Limits(plan).velocity, "speed η", "")


# ---- the plane -------------------------------------------------------------------------------


def _Hull(points):
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def Cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and Cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and Cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _Circle(centre, radius, count=48):
    a = np.linspace(0.0, 2 * math.pi, count, endpoint=False)
    return np.asarray(centre)[None, :2] + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def ObstacleFootprint(obstacle: object) -> np.ndarray:
    """The obstacle's footprint on the floor: the convex hull (K × 2, counter-clockwise, m) of
    its shape projected along z: a box's corners, a cylinder's rims (48 points each), a
    capsule's and a sphere's circles, a mesh's convex hull's vertices."""
    from mm_drake.scene.scene import Box, Capsule, Cylinder, MeshObstacle, Sphere

    X = obstacle.pose()
    R, p = X.rotation().matrix(), np.asarray(X.translation())
    a = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    if isinstance(obstacle, Box):
        half = np.array(obstacle.size) / 2.0
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        points = (local * half) @ R.T + p
    elif isinstance(obstacle, Cylinder):
        local = np.vstack([obstacle.radius * ring + [0, 0, h * obstacle.length / 2]
                           for h in (-1, 1)])
        points = local @ R.T + p
    elif isinstance(obstacle, Capsule):
        ends = np.array([[0, 0, -obstacle.length / 2], [0, 0, obstacle.length / 2]]) @ R.T + p
        points = np.vstack([_Circle(e, obstacle.radius) for e in ends])
    elif isinstance(obstacle, Sphere):
        points = _Circle(p, obstacle.radius)
    elif isinstance(obstacle, MeshObstacle):
        hull = obstacle.Shape().GetConvexHull()
        local = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
        points = local @ R.T + p
    else:
        raise ValueError(f"no footprint for the obstacle {obstacle!r}")
    return _Hull(np.asarray(points)[:, :2])


def _GoalPoint(plan):
    from mm_drake.planning.problem import BaseGoal

    goal = plan.goal
    if isinstance(goal, BaseGoal):
        return (goal.x, goal.y), "goal (base)"
    names = plan.robot.model.task_coordinate_names()
    if len(names) >= 2 and names[0].startswith("x") and names[1].startswith("y"):
        return tuple(goal.target[:2]), "goal (end effector)"
    return None, None


def DrawPlanPlane(plan: Plan) -> Figure:
    """The floor's plane: the base's path (its heading at the knots as arrows), the end
    effector's path, the goal, and the footprints of the plan's obstacles."""
    model = plan.robot.model
    ix, iy, iphi = model.base.pose_indices()
    t, q, _, _ = PlanSamples(plan)
    p_E = np.array([np.asarray(model.CalcEndEffectorPose(qk).translation())[:2] for qk in q])
    fig, ax = NewFigure(1, 1, (7.2, 5.6))
    if plan.scene is not None:
        for k, obstacle in enumerate(plan.scene.obstacles):
            hull = ObstacleFootprint(obstacle)
            ax.fill(hull[:, 0], hull[:, 1], color=(0.55, 0.45, 0.35), alpha=0.5,
                    label="obstacles (footprint)" if k == 0 else None)
    ax.plot(q[:, ix], q[:, iy], color="C0", label="base (x, y)")
    length = 0.05 + 0.05 * float(np.ptp(q[:, [ix, iy]]))
    ax.quiver(plan.q[:, ix], plan.q[:, iy], np.cos(plan.q[:, iphi]), np.sin(plan.q[:, iphi]),
              color="C0", angles="xy", scale_units="xy", scale=1.0 / length, width=0.004,
              label="base heading at the knots")
    ax.plot(p_E[:, 0], p_E[:, 1], color="C1", label="end effector (x, y)")
    ax.plot(p_E[0, 0], p_E[0, 1], "o", color="C1", markersize=5)
    point, words = _GoalPoint(plan)
    if point is not None:
        ax.plot(*point, "*", color="C2", markersize=12, label=words)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    LegendOutside(ax)
    ax.set_title("The plan in the floor's plane")
    return fig


# ---- distances -------------------------------------------------------------------------------


def PlanDistances(plan: Plan, scene: Scene | None = None,
                  per_interval: int = SAMPLES_PER_INTERVAL) -> tuple[np.ndarray, np.ndarray]:
    """(t, d): the smallest distance [m] between the robot and ``scene`` (default the plan's)
    at :func:`PlanSamples`' times, over the pairs the planner kept (``DistanceRows`` with the
    plan's influence distance, self-collision pairs and collision geometry; a pair beyond the
    influence distance reads as that distance).

    Raises:
        ValueError: no scene.
    """
    from mm_drake.planning.transcription import DistanceRows

    scene = plan.scene if scene is None else scene
    if scene is None:
        raise ValueError("PlanDistances: the plan has no scene; give scene=")
    options = plan.options
    rows = DistanceRows(plan.robot, scene, options.influence_distance,
                        options.self_collision_pairs, options.collision_geometry)
    t, q, _, _ = PlanSamples(plan, per_interval)
    return t, np.array([float(np.min(rows(np.ascontiguousarray(qk))[0])) for qk in q])


def DrawPlanDistances(plan: Plan) -> Figure:
    """The smallest robot-scene distance over time (:func:`PlanDistances`) against d_min, the
    knots marked."""
    t, d = PlanDistances(plan)
    d_min = plan.options.minimum_distance
    knots = np.isin(np.round(t, 12), np.round(plan.times, 12))
    fig, ax = NewFigure(1, 1, (7.6, 4.2))
    ax.plot(t, d, color="C0", label="smallest distance")
    ax.plot(t[knots], d[knots], "o", color="C0", markersize=3, label="at the knots")
    ax.axhline(d_min, color="C3", linewidth=1.0, label=f"d_min = {d_min:g} m")
    ax.axhspan(min(0.0, float(np.min(d))), d_min, color="C3", alpha=0.15)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("distance to the scene [m]")
    ax.grid(True, alpha=0.3)
    LegendOutside(ax)
    ax.set_title(f"Distance between the robot and the scene (influence distance "
                 f"{plan.options.influence_distance:g} m)", fontsize="medium")
    return fig


# ---- writing ---------------------------------------------------------------------------------


def PlanFigureStems(plan: Plan) -> tuple[str, ...]:
    """The stems :func:`WritePlanFigures` writes for ``plan``: ``plan_distances`` only with a
    scene that has obstacles."""
    scene = plan.scene
    with_distances = scene is not None and len(scene) > 0
    return tuple(s for s in PLAN_FIGURE_STEMS if s != "plan_distances" or with_distances)


def WritePlanFigures(plan: Plan, out_dir: str | os.PathLike[str],
                     formats: Iterable[str] = FIGURE_FORMATS) -> list[Path]:
    """Every figure of the module docstring into ``out_dir`` (created); returns the paths."""
    draw = {"plan_joints": DrawPlanJoints, "plan_efforts": DrawPlanEfforts,
            "plan_speeds": DrawPlanSpeeds, "plan_plane": DrawPlanPlane,
            "plan_distances": DrawPlanDistances}
    formats = tuple(formats)
    paths = []
    for stem in PlanFigureStems(plan):
        paths += SaveFigures(draw[stem](plan), out_dir, stem, formats)
    return paths
