"""Moves of any dimension p: :class:`PointToPoint` (rest to rest, the minimum-jerk profile),
:class:`Waypoints` (a C² cubic spline) and :class:`Constant` (regulation); see
:mod:`mm_drake.trajectories`."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from mm_drake.trajectories.base import DesiredTrajectory, EndTime, FormatNumber, TrajectoryVector
from mm_drake.validation import FiniteArray, Positive, RealNumber

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar

__all__ = ["Constant", "MinimumJerkDerivative", "MinimumJerkProfile", "PointToPoint", "Waypoints"]

# Minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, coefficients of τ^0..τ^5.
_MIN_JERK = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)


def MinimumJerkProfile(t: Scalar, t0: Scalar, duration: Scalar,
                       duration2: Scalar) -> tuple[Scalar, Scalar, Scalar]:
    """(s, ṡ, s̈) of the minimum-jerk profile ``s = 10τ³ − 15τ⁴ + 6τ⁵``,
    ``τ = (t − t0) / duration``, at time t, on scalars of any kind (``duration2`` is
    ``duration²``, computed once by the caller)."""
    tau = (t - t0) / duration
    u = 1.0 - tau
    s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * tau * tau * u * u / duration
    dds = 60.0 * tau * u * (1.0 - 2.0 * tau) / duration2
    return s, ds, dds


def MinimumJerkDerivative(t: float, t0: float, duration: float, n: int) -> float:
    """The n-th time derivative (n ≥ 3) of the minimum-jerk profile of
    :func:`MinimumJerkProfile` at time t (floats)."""
    tau = (t - t0) / duration
    # n-th derivative of Σ c_k τ^k, then d/dt = (1/duration) d/dτ.
    total = 0.0
    for k in range(n, len(_MIN_JERK)):
        total += _MIN_JERK[k] * math.perm(k, n) * tau ** (k - n)
    return total / duration**n


class PointToPoint(DesiredTrajectory):
    """A rest-to-rest move ``r_d(t)`` from r0 to r1: the quintic minimum-jerk profile.

    ``r_d = r0 + (r1 − r0) s(τ)``, ``τ = (t − t0) / duration``,
    ``s = 10τ³ − 15τ⁴ + 6τ⁵``, so ``ṙ_d = r̈_d = 0`` at both ends and the path is the straight
    segment. Peak ``|ṙ_d| = 1.875 |r1 − r0| / duration`` (at the midpoint), peak
    ``|r̈_d| = (10/√3) |r1 − r0| / duration²``.

    Args:
        r0, r1: start and end postures, any dimension p (the same for both), SI units.
        duration: > 0, s.
        t0: start time, s.
        hold: hold r0 before t0 and r1 after ``t0 + duration`` (smooth: the move starts and
            ends at rest with zero acceleration). Without it the span is
            ``[t0, t0 + duration]`` only.
    """

    def __init__(self, r0: npt.ArrayLike, r1: npt.ArrayLike, duration: float, *, t0: float = 0.0,
                 hold: bool = False) -> None:
        owner = "PointToPoint"
        r0 = TrajectoryVector(owner, "r0", r0)
        r1 = TrajectoryVector(owner, "r1", r1)
        if r0.shape != r1.shape:
            raise ValueError(
                f"{owner}: r0 and r1 must have the same dimension; got {r0.size} and {r1.size}"
            )
        duration = Positive("duration", duration, "s", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        description = (
            f"PointToPoint(r0={r0.tolist()}, r1={r1.tolist()}, duration={FormatNumber(duration)}, "
            f"t0={FormatNumber(t0)}, hold={bool(hold)})"
        )
        super().__init__(r0.size, t0, t0 + duration, hold, description)
        self._r0 = r0
        self._delta = r1 - r0
        self._t0 = t0
        self._duration = duration
        self._duration2 = duration * duration

    def _Eval3Inside(self, t):
        s, ds, dds = self._Profile(t)
        delta = self._delta
        return self._r0 + s * delta, ds * delta, dds * delta

    def _Profile(self, t):
        return MinimumJerkProfile(t, self._t0, self._duration, self._duration2)

    def _HigherInside(self, t, n):
        return MinimumJerkDerivative(t, self._t0, self._duration, n) * self._delta


class Waypoints(DesiredTrajectory):
    """A C² cubic spline ``r_d(t)`` through way-points, at rest at both ends.

    Drake's ``PiecewisePolynomial.CubicWithContinuousSecondDerivatives`` with zero velocity at
    the first and last way-point: ``r_d``, ``ṙ_d``, ``r̈_d`` are continuous, ``r⃛_d`` is
    piecewise constant. ``r̈_d`` is not zero at the ends (so ``hold=True`` steps it to zero).
    :meth:`piecewise_polynomial` gives the Drake polynomial itself, for a native
    ``TrajectorySource``.

    Args:
        times: N ≥ 2 strictly increasing times, s.
        points: the way-points, shape (N, p): ``points[i]`` is r_d at ``times[i]``
            (a length-N 1-D array means p = 1). SI units.
        hold: hold the first point before ``times[0]`` and the last after ``times[-1]``.
    """

    def __init__(self, times: npt.ArrayLike, points: npt.ArrayLike, *, hold: bool = False) -> None:
        owner = "Waypoints"
        times = TrajectoryVector(owner, "times", times)
        if times.size < 2:
            raise ValueError(f"{owner}: times must hold at least 2 times; got {times.tolist()}")
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise ValueError(
                f"{owner}: times must be strictly increasing; got times[{i}] = {times[i]!r} "
                f"then times[{i + 1}] = {times[i + 1]!r}"
            )
        points = FiniteArray("points", points, owner=owner, expected=(
            f"an (N, p) array, one row per time (N = {times.size}),"))
        if points.ndim == 1:
            points = points.reshape(-1, 1)
        if points.ndim != 2 or points.shape[0] != times.size or points.shape[1] == 0:
            hint = ""
            if points.ndim == 2 and points.shape[1] == times.size:
                hint = " (one column per time was given: pass points.T)"
            raise ValueError(
                f"{owner}: points must have shape (N, p) = ({times.size}, p), one row per "
                f"time; got shape {points.shape}{hint}"
            )
        p = points.shape[1]
        zero = np.zeros(p)
        pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(times, points.T, zero, zero)
        description = (
            f"Waypoints(times={times.tolist()}, points=<{times.size} x {p}>, hold={bool(hold)})"
        )
        super().__init__(p, times[0], times[-1], hold, description)
        self._pp = pp

    def piecewise_polynomial(self) -> PiecewisePolynomial:
        """A copy of the underlying Drake ``PiecewisePolynomial`` (it clamps, never raises,
        outside its span)."""
        return self._pp.Clone()

    def _Eval3Inside(self, t):
        pp = self._pp
        return pp.value(t)[:, 0], pp.EvalDerivative(t, 1)[:, 0], pp.EvalDerivative(t, 2)[:, 0]

    def _HigherInside(self, t, n):
        return self._pp.EvalDerivative(t, n)[:, 0]


class Constant(DesiredTrajectory):
    """A constant ``r_d(t) = r`` (regulation), ``ṙ_d = r̈_d = 0``.

    Args:
        r: the posture, any dimension p, SI units.
        t0: start time, s.
        duration: length of the span, s, or None for no end.
        hold: hold r before t0 (and after the end, if any).
    """

    def __init__(self, r: npt.ArrayLike, *, t0: float = 0.0, duration: float | None = None,
                 hold: bool = False) -> None:
        owner = "Constant"
        r = TrajectoryVector(owner, "r", r)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        end = EndTime(owner, t0, duration)
        description = (
            f"Constant(r={r.tolist()}, t0={FormatNumber(t0)}, duration={duration!r}, "
            f"hold={bool(hold)})"
        )
        super().__init__(r.size, t0, end, hold, description)
        self._r = r

    def _Eval3Inside(self, t):
        return self._r.copy(), np.zeros(self._rows), np.zeros(self._rows)

    def _HigherInside(self, t, n):
        return np.zeros(self._rows)
