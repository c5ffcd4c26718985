"""The controller's entry point: :func:`EvalDesired`, ``(r_d, ṙ_d, r̈_d)`` of any desired
trajectory at a time, a :class:`~mm_drake.trajectories.base.DesiredTrajectory`'s closed form or
a plain Drake ``Trajectory``'s value and derivatives, with the span checked alike."""

from __future__ import annotations

import numpy as np
from pydrake.trajectories import Trajectory

from mm_drake.trajectories.base import TIME_TOLERANCE, CheckedTime, DesiredTrajectory

__all__ = ["EvalDesired"]


def EvalDesired(traj: Trajectory, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(r_d, ṙ_d, r̈_d)`` at time t (s), the desired posture and its rates of eqs. 10-11.

    Args:
        traj: a :class:`DesiredTrajectory` (closed-form fast path, no C++ round trip) or any
            Drake ``Trajectory`` with one column and derivatives (e.g. a
            ``PiecewisePolynomial``: value and two ``EvalDerivative`` calls).
        t: the time, s.

    Returns:
        Three new 1-D float arrays of length p = ``traj.rows()``, in the task's SI units.

    Raises:
        ValueError: t is NaN, or outside ``[traj.start_time(), traj.end_time()]`` (beyond a
            relative 1e-12) and the trajectory does not hold (a plain Drake trajectory never
            does), or traj has several columns or no derivatives.
    """
    if isinstance(traj, DesiredTrajectory):
        return traj._eval3(t)
    return _EvalDrakeTrajectory(traj, t)


def _EvalDrakeTrajectory(traj, t):
    if not isinstance(traj, Trajectory):
        raise TypeError(
            f"EvalDesired: traj must be a pydrake.trajectories.Trajectory; got {type(traj)!r}"
        )
    start, end = traj.start_time(), traj.end_time()
    try:
        inside = start <= t <= end
    except TypeError:  # not a number: the checks below name it
        inside = False
    if not inside:
        t = CheckedTime(f"EvalDesired ({traj!r})", t)
        tolerance = TIME_TOLERANCE * max(1.0, abs(t))
        if start - tolerance <= t < start:
            t = start
        elif end < t <= end + tolerance:
            t = end
        else:
            raise ValueError(
                f"EvalDesired: time t = {t!r} s is outside the span [{start!r}, {end!r}] s "
                f"of {traj!r}; Drake would silently clamp it. Make the trajectory cover the "
                "simulated time, or use an mm_drake.trajectories trajectory with hold=True."
            )
    r_d = traj.value(t)
    if r_d.shape[1] != 1:
        raise ValueError(
            f"EvalDesired: the trajectory must be a column (p x 1); {traj!r} has shape {r_d.shape}"
        )
    try:
        return r_d[:, 0], traj.EvalDerivative(t, 1)[:, 0], traj.EvalDerivative(t, 2)[:, 0]
    except RuntimeError as e:
        if not traj.has_derivative():
            raise ValueError(
                f"EvalDesired: {traj!r} has no derivatives (has_derivative() is False); "
                "ṙ_d and r̈_d are needed"
            ) from e
        raise
