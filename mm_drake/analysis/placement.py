"""Where to park the base: a map of base positions around a target, each with the arm
configuration that reaches the target and how well the arm can move there.

For each base position (x, y) of a grid, the base faces the target and the arm's joints solve
the inverse kinematics of the end effector's position by damped least squares, within the
joints' limits; the map reports which positions reach the target and the arm's position
manipulability √det(J_p J_pᵀ) there (J_p the end effector's translational Jacobian w.r.t. the
arm's joints, the base held still). Every iteration is one vectorized call of
``MobileManipulatorModel.CalcBatchKinematics`` over the whole grid.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mm_drake.kinematics.algebra import GramRootDeterminant
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.robots.robot import Robot

__all__ = ["BasePlacementMap"]


def BasePlacementMap(robot: Robot, target: npt.ArrayLike, xs: npt.ArrayLike, ys: npt.ArrayLike,
                     *, q_arm: npt.ArrayLike | None = None, iterations: int = 200,
                     tolerance: float = 1e-4, damping: float = 0.02) -> dict:
    """The base-placement map of ``robot`` for the end-effector position ``target``.

    Args:
        robot: a ``Robot`` whose base's planar pose is its first three coordinates.
        target: p_WT, the position (3,) the end effector must reach [m].
        xs, ys: the grid's base positions [m] (1-D arrays; the map is len(ys) × len(xs)).
        q_arm: the arm's starting configuration (default: the middle of each joint's limits,
            and 0.3 for a joint without limits: away from the stretched arm, where the
            translational Jacobian loses rank and least squares stalls).
        iterations: damped least-squares steps.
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
    model = robot.model
    target = FiniteVector("target", target, 3)
    xs = FiniteVector("xs", xs)
    ys = FiniteVector("ys", ys)
    Positive("tolerance", tolerance, "m")
    Positive("damping", damping, "m")
    if int(iterations) < 1:
        raise ValueError(f"iterations must be >= 1; got {iterations!r}")
    n = model.num_positions()
    base = model.base.num_chain_positions()
    arm = np.arange(base, model.chain.num_joints())
    if arm.size == 0:
        raise ValueError(f"{model.name} has no arm joint to reach the target with")
    lower, upper = robot.position_limits()
    lower_arm, upper_arm = lower[arm], upper[arm]
    if q_arm is None:
        bounded = np.isfinite(lower_arm) & np.isfinite(upper_arm)
        q_arm = np.full(arm.size, 0.3)
        q_arm[bounded] = 0.5 * (lower_arm[bounded] + upper_arm[bounded])
    q_arm = FiniteVector("q_arm", q_arm, arm.size)

    X, Y = np.meshgrid(xs, ys)
    count = X.size
    ix, iy, iphi = model.base.pose_indices()
    Q = np.zeros((count, n))
    Q[:, ix] = X.ravel()
    Q[:, iy] = Y.ravel()
    Q[:, iphi] = np.arctan2(target[1] - Y.ravel(), target[0] - X.ravel())
    Q[:, arm] = np.clip(q_arm, lower_arm, upper_arm)
    eye = np.eye(3) * damping**2
    for _ in range(int(iterations)):
        out = model.CalcBatchKinematics(Q)
        error = target - out["X_WE"][:, :3, 3]
        Jp = out["J"][:, 3:6, :][:, :, arm]
        step = np.linalg.solve(Jp @ np.swapaxes(Jp, 1, 2) + eye, error[:, :, None])
        Q[:, arm] = np.clip(Q[:, arm] + (np.swapaxes(Jp, 1, 2) @ step)[:, :, 0],
                            lower_arm, upper_arm)
    out = model.CalcBatchKinematics(Q)
    distance = np.linalg.norm(target - out["X_WE"][:, :3, 3], axis=1)
    Jp = out["J"][:, 3:6, :][:, :, arm]
    w = GramRootDeterminant(Jp)
    reached = distance <= tolerance
    shape = X.shape
    return {"xs": xs, "ys": ys, "Q": Q.reshape(*shape, n), "error": distance.reshape(shape),
            "reached": reached.reshape(shape),
            "manipulability": np.where(reached, w, np.nan).reshape(shape)}
