"""Desired task-space trajectories r_d(t) for the resolved-acceleration outer loop.

The controller of equations 10-11 tracks a desired task posture ``r_d(t)`` and needs, at every
evaluation, the triple ``(r_d, ṙ_d, r̈_d)``: the error is ``r̃ = r_d − r``, its rate
``r̃̇ = ṙ_d − ṙ``, and ``r̈_d`` is fed forward in
``a = B(q)^+ ( r̈_d − Ḃ η + K_d r̃̇ + K_p r̃ )``. The three must be derivatives of one another,
so every trajectory here is differentiated in closed form (or is a Drake polynomial), never by
finite differences.

Each trajectory is a Drake :class:`pydrake.trajectories.Trajectory` (a p × 1 column), so it
can feed a ``TrajectorySource`` or anything else that takes one; :func:`EvalDesired` is the
fast path a controller's output callback should call instead.

Task posture. For the paper's robot ``r`` is either the planar
end-effector pose ``(x_E, y_E, φ_E)`` in the world frame W (p = 3, the default of the planar
curves, ``dim=3``) or the planar position ``(x_E, y_E)`` (p = 2, ``dim=2``).
:class:`PointToPoint`, :class:`Waypoints` and :class:`Constant` take any dimension p from their
data. Units are SI: positions in m, the yaw ``φ_E`` in rad about W's vertical axis, time in s;
so ``ṙ_d`` is in m/s and rad/s, ``r̈_d`` in m/s² and rad/s².

6-D poses. For the task ``"pose_so3"`` a :class:`PoseTrajectory` (:class:`PoseCircle`,
:class:`PosePointToPoint`) gives ``r_d = (p_d, Log(R_d))``, ``ṙ_d = (ṗ_d, ω_d)`` and
``r̈_d = (p̈_d, ω̇_d)``, ω_d the desired angular velocity in W: its rate rows are not the
derivatives of its rotation rows (see that class). A :class:`Constant` of ``(p, Log(R))`` (zero
rates) suits that task too; the closed loop refuses the other trajectories for it.

The yaw row is *unwrapped*: a tangent heading keeps growing (a circle adds 2π per period) and
never jumps by 2π, matching the robot's own ``φ_E = q3 + θ4 + θ5``, which is integrated and so
also unwrapped. Start the robot on the same 2π branch as ``φ_d(t0)`` or the controller will turn
it by a whole revolution.

Time span. A trajectory is defined on ``[start_time(), end_time()]``; ``duration=None`` makes a
periodic or constant one last for ever (``end_time() = inf``). Evaluating outside the span is a
``ValueError`` naming the time and the span (Drake's own ``PiecewisePolynomial`` would silently
clamp), unless the trajectory was built with ``hold=True``: then it holds its start value before
``start_time()`` and its final value after ``end_time()``, with ``ṙ_d = r̈_d = 0``. Holding
is smooth only for a trajectory that ends at rest with zero acceleration (:class:`PointToPoint`);
a held :class:`Waypoints` spline ends at rest but its ``r̈_d`` steps to zero, and a held periodic
curve steps in ``ṙ_d`` as well. Times within a relative 1e-12 of either end count as the end, so
that rounding in a simulator's time never trips the check.

Derivative orders: ``EvalDerivative``/``MakeDerivative`` work to any order (so a
``MakeDerivative(k)`` trajectory has its own ``ṙ``, ``r̈``). Orders 0-2 have hand-written closed
forms (the fast path); higher orders a separate, general closed form.

The modules, one idea each: :mod:`.base` (:class:`DesiredTrajectory`: Drake's interface, the
span and holding; the argument checks the trajectories share), :mod:`.planar` (:class:`Circle`,
:class:`Lemniscate`), :mod:`.moves` (:class:`PointToPoint`, :class:`Waypoints`,
:class:`Constant`), :mod:`.poses` (:class:`PoseTrajectory`, :class:`PoseCircle`,
:class:`PosePointToPoint`, :func:`RotationArgument`) and :mod:`.eval` (:func:`EvalDesired`).
Import them from here.
"""

from __future__ import annotations

from mm_drake.trajectories.base import DesiredTrajectory
from mm_drake.trajectories.eval import EvalDesired
from mm_drake.trajectories.moves import Constant, PointToPoint, Waypoints
from mm_drake.trajectories.planar import Circle, Lemniscate
from mm_drake.trajectories.poses import (
    PoseCircle,
    PosePointToPoint,
    PoseTrajectory,
    RotationArgument,
)

__all__ = [
    "Circle",
    "Constant",
    "DesiredTrajectory",
    "EvalDesired",
    "Lemniscate",
    "PointToPoint",
    "PoseCircle",
    "PosePointToPoint",
    "PoseTrajectory",
    "RotationArgument",
    "Waypoints",
]
