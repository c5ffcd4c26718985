"""Where to park the base: a map of base positions around a target, each with the arm
configuration that reaches the target and how well the arm can move there.

The map is the one-target case of the planning package's inverse-reachability grid
(``mm_drake.planning.placement.PlacementGrid``, one implementation): for each base position
(x, y) of a grid, the base faces the target and the arm's joints solve the inverse kinematics
of the end effector's position by damped least squares, within the joints' limits, every base
position at once (vectorized calls of ``MobileManipulatorModel.CalcBatchKinematics``); the map
reports which positions reach the target and the arm's position manipulability
√det(J_p J_pᵀ) there (J_p the end effector's translational Jacobian w.r.t. the arm's joints,
the base held still). ``mm_drake.planning.placement.PlaceBase`` optimizes the base's pose
over several targets, starting from the grid's best cells.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mm_drake.planning.placement import PlacementGrid
from mm_drake.validation import FiniteVector

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.robots.robot import Robot

__all__ = ["BasePlacementMap"]


def BasePlacementMap(robot: Robot, target: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike,
                     *, q_arm: npt.ArrayLike | None = None, iterations: int = 200,
                     tolerance: float = 1e-4, damping: float = 0.02) -> dict:
    """The base-placement map of ``robot`` for the end-effector position ``target``:
    ``PlacementGrid`` with one target.

    Args:
        robot: a ``Robot`` whose base's planar pose is its first three coordinates.
        target: p_WT, the position (3,) the end effector must reach [m].
        xs, ys: the grid's base positions [m] (1-D arrays; the map is len(ys) × len(xs)).
        q_arm: the arm's starting configuration (default: the middle of each joint's limits,
            and 0.3 for a joint without limits: away from the stretched arm, where the
            translational Jacobian loses rank and least squares stalls).
        iterations: the most damped least-squares steps.
        tolerance: the largest position error [m] at which the target counts as reached.
        damping: λ of the damped pseudo-inverse J_pᵀ (J_p J_pᵀ + λ² I)⁻¹ [m].

    Returns:
        A dict: ``xs``, ``ys``, ``Q`` (len(ys), len(xs), n) the configurations found,
        ``error`` (len(ys), len(xs)) the end effector's distance to the target [m],
        ``reached`` (bool), ``manipulability`` (√det(J_p J_pᵀ) where reached, NaN elsewhere;
        in m per revolute joint's column, 1 per prismatic one's).

    Raises:
        ValueError: a target that is not 3 finite numbers, empty or non-finite grids, bad
            options, a robot whose model has no arm joint.
    """
    target = FiniteVector("target", target, 3)
    grid = PlacementGrid(robot, target[None], xs, ys, q_arm=q_arm, iterations=iterations,
                         tolerance=tolerance, damping=damping)
    return {"xs": grid["xs"], "ys": grid["ys"], "Q": grid["Q"][:, :, 0],
            "error": grid["error"][..., 0], "reached": grid["reached"][..., 0],
            "manipulability": grid["manipulability"][..., 0]}
