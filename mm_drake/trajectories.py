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
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial, Trajectory

from mm_drake.codegen import Cached, Trace
from mm_drake.kinematics.scalar import FLOAT, TRACE
from mm_drake.kinematics.so3 import ExpSO3, LogSO3
from mm_drake.validation import FiniteArray, FiniteVector, Positive, RealNumber

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar, ScalarKind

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

_HALF_PI = 0.5 * math.pi
# Relative tolerance on the span's ends (see the module docstring).
_TIME_TOLERANCE = 1e-12
# A rotation matrix's |M Mᵀ − I| may be at most this (rows typed with ~7 digits pass).
_ROTATION_TOLERANCE = 1e-6
# PosePointToPoint refuses rotations within this of a half turn [rad].
_HALF_TURN_MARGIN = 1e-6
# Minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, coefficients of τ^0..τ^5.
_MIN_JERK = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)


# --------------------------------------------------------------------------------------------
# Validation at the boundary: errors name the owner, the argument and what is expected.


def _Vector(owner, name, value, size=None):
    """A finite, read-only 1-D float array; a scalar is a 1-vector and a (p, 1) column is
    flattened."""
    v = FiniteVector(name, value, size, owner=owner, column=True)
    v.flags.writeable = False
    return v


def _EndTime(owner, t0, duration):
    if duration is None:
        return math.inf
    return t0 + Positive("duration", duration, "s", owner=owner)


def _Flag(owner, name, value):
    """A boolean option: True or False (numpy's too), not a string or a number that would read
    as one (``hold="false"`` is True to Python)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{owner}: {name} must be True or False; got {value!r}")
    return bool(value)


def _PlanarDim(owner, dim):
    if isinstance(dim, (bool, np.bool_)) or not isinstance(dim, (int, np.integer)) or (
            dim not in (2, 3)):
        raise ValueError(f"{owner}: dim must be 2 (x, y) or 3 (x, y, yaw); got {dim!r}")
    return int(dim)


def _Heading(owner, heading, dim, initial_tangent):
    """Returns (tangent?, constant yaw) for the heading option of a planar curve."""
    if isinstance(heading, str):
        if heading == "tangent":
            return True, 0.0
        if dim == 2:
            raise ValueError(
                f"{owner}: heading={heading!r} needs dim=3 (a yaw row); with dim=2 the "
                "trajectory has no yaw, leave heading at its default"
            )
        if heading == "constant":
            return False, initial_tangent
        raise ValueError(
            f"{owner}: heading must be 'tangent', 'constant' or a yaw in rad; got {heading!r}"
        )
    if dim == 2:
        raise ValueError(
            f"{owner}: heading={heading!r} needs dim=3 (a yaw row); with dim=2 the "
            "trajectory has no yaw, leave heading at its default"
        )
    return False, RealNumber("heading", heading, "rad", owner=owner)


def _Fmt(x):
    return f"{x:.12g}"


# --------------------------------------------------------------------------------------------
# Base class.


class DesiredTrajectory(Trajectory):
    """A desired task posture ``r_d(t)`` (p × 1), a Python subclass of Drake's ``Trajectory``.

    Besides Drake's interface (``value``, ``EvalDerivative``, ``MakeDerivative``, ``rows``,
    ``cols``, ``start_time``, ``end_time``, ``Clone``; implemented through pydrake's overridable
    ``do_*``/``Do*`` methods) it has ``_eval3(t)``, the closed-form ``(r_d, ṙ_d, r̈_d)`` that
    :func:`EvalDesired` uses without a round trip through C++.

    Subclasses implement ``_Eval3Inside(t)`` (the triple, for t in the span) and
    ``_HigherInside(t, n)`` (the n-th derivative, n ≥ 3), both returning 1-D float arrays.
    ``MakeDerivative(k)`` returns a shallow copy whose orders are offset by k. The objects are
    immutable after construction.
    """

    def __init__(self, rows: int, start_time: float, end_time: float, hold: bool,
                 description: str) -> None:
        Trajectory.__init__(self)
        self._rows = int(rows)
        self._start = float(start_time)
        self._end = float(end_time)
        self._hold = _Flag(type(self).__name__, "hold", hold)
        self._order = 0  # Derivative-order offset, for MakeDerivative.
        self._description = description
        self._held_values = {}  # Boundary time -> r_d there (a cache; see _eval3).

    # ---- Drake's Trajectory interface (pydrake's trampoline calls these names).

    def do_rows(self) -> int:
        return self._rows

    def do_cols(self) -> int:
        return 1

    def do_start_time(self) -> float:
        return self._start

    def do_end_time(self) -> float:
        return self._end

    def do_has_derivative(self) -> bool:
        return True

    def do_value(self, t: float) -> np.ndarray:
        return self._EvalOrder(t, self._order).reshape(-1, 1)

    def DoEvalDerivative(self, t: float, derivative_order: int) -> np.ndarray:
        return self._EvalOrder(t, self._order + derivative_order).reshape(-1, 1)

    def DoMakeDerivative(self, derivative_order: int) -> DesiredTrajectory:
        derivative = self.Clone()
        derivative._order = self._order + derivative_order
        return derivative

    def Clone(self) -> DesiredTrajectory:
        clone = type(self).__new__(type(self))
        Trajectory.__init__(clone)
        clone.__dict__.update(self.__dict__)
        return clone

    # Without these, copy.copy / copy.deepcopy (which pydrake's TrajectorySource uses to take
    # ownership) recurse without end on a Python subclass.
    def __copy__(self):
        return self.Clone()

    def __deepcopy__(self, memo):
        return self.Clone()

    def __repr__(self):
        if self._order:
            return f"{self._description} (derivative of order {self._order})"
        return self._description

    @property
    def hold(self) -> bool:
        """True if the trajectory holds its end values outside its span."""
        return self._hold

    # ---- Evaluation.

    def _eval3(self, t):
        """``(r_d, ṙ_d, r̈_d)`` at time t as three 1-D float arrays; see :func:`EvalDesired`."""
        if self._start <= t <= self._end and not self._order:
            a, b, c = self._Eval3Inside(t)
            return np.array(a, dtype=float), np.array(b, dtype=float), np.array(c, dtype=float)
        t, held = self._Resolve(t)
        k = self._order
        if held:
            zero = np.zeros(self._rows)
            if k:
                return zero, zero.copy(), zero.copy()
            # A held trajectory may spend most of a simulation past its end: keep the end values.
            value = self._held_values.get(t)
            if value is None:
                value = self._held_values[t] = self._DerivativeInside(t, 0)
            return value.copy(), zero.copy(), zero
        if k == 0:
            return tuple(np.array(v, dtype=float) for v in self._Eval3Inside(t))
        return tuple(self._DerivativeInside(t, k + i) for i in range(3))

    def EvalStacked(self, t: float) -> list:
        """[r_d; ṙ_d; r̈_d] at time t as one list of 3p floats (the desired-posture source's
        fast path: no arrays); the same values and checks as :func:`EvalDesired`."""
        if self._start <= t <= self._end and not self._order:
            a, b, c = self._Eval3Inside(t)
        else:
            a, b, c = self._eval3(t)
        return [*a, *b, *c]

    def _EvalOrder(self, t, n):
        t, held = self._Resolve(t)
        if held and n > 0:
            return np.zeros(self._rows)
        return self._DerivativeInside(t, n)

    def _DerivativeInside(self, t, n):
        if n <= 2:
            return np.array(self._Eval3Inside(t)[n], dtype=float)
        return self._HigherInside(t, n)

    def _Resolve(self, t):
        """Checks t against the span: returns (time to evaluate at, held?) or raises."""
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ValueError(f"{self!r}: time must be a real number (s); got {t!r}") from None
        if math.isnan(t):
            raise ValueError(f"{self!r}: time t = nan is not a number")
        start, end = self._start, self._end
        if start <= t <= end:
            return t, False
        tolerance = _TIME_TOLERANCE * max(1.0, abs(t))
        if start - tolerance <= t < start:
            return start, False
        if end < t <= end + tolerance:
            return end, False
        if self._hold:
            return (start if t < start else end), True
        raise ValueError(
            f"{self!r}: time t = {t!r} s is outside the trajectory's span "
            f"[{start!r}, {end!r}] s. Make the trajectory cover the simulated time "
            "(t0, duration), or construct it with hold=True to hold its end values."
        )

    # Abstract: every concrete trajectory (Circle, Lemniscate, PointToPoint, Waypoints,
    # Constant) defines both. (pybind's metaclass does not combine with abc.ABCMeta, so they
    # are not declared with @abstractmethod.)
    def _Eval3Inside(self, t):
        """(r, ṙ, r̈) at a time inside the span (three sequences of floats: lists or
        arrays)."""
        raise TypeError(f"{type(self).__name__} does not define _Eval3Inside(t)")

    def _HigherInside(self, t, n):
        """The n-th derivative (n >= 3) at a time inside the span."""
        raise TypeError(f"{type(self).__name__} does not define _HigherInside(t, n)")


# --------------------------------------------------------------------------------------------
# Planar curves.


class _PlanarCurve(DesiredTrajectory):
    """A closed planar curve about a centre, swept at ``θ = phase + ω (t − t0)``,
    ``ω = 2π / period``: the arguments :class:`Circle` and :class:`Lemniscate` share, checked
    (errors name ``owner`` and the argument) and kept as ``_cx``, ``_cy``, ``_size`` (the
    curve's length parameter, named ``size_name``), ``_omega``, ``_phase``, ``_t0``,
    ``_tangent``, ``_yaw`` and ``_dim``. A subclass gives ``_TangentYaw(θ)``, the direction of
    travel at θ (the constant heading's yaw)."""

    def __init__(self, owner, size_name, center, size, period, heading, phase, t0, duration,
                 dim, hold):
        center = _Vector(owner, "center (c_x, c_y), m", center, size=2)
        size = Positive(size_name, size, "m", owner=owner)
        period = Positive("period", period, "s", owner=owner)
        phase = RealNumber("phase", phase, "rad", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        end = _EndTime(owner, t0, duration)
        dim = _PlanarDim(owner, dim)
        tangent, yaw = _Heading(owner, heading, dim, initial_tangent=self._TangentYaw(phase))
        description = (
            f"{owner}(center=[{_Fmt(center[0])}, {_Fmt(center[1])}], {size_name}={_Fmt(size)}, "
            f"period={_Fmt(period)}, heading={heading!r}, phase={_Fmt(phase)}, "
            f"t0={_Fmt(t0)}, duration={duration!r}, dim={dim}, hold={bool(hold)})"
        )
        super().__init__(dim, t0, end, hold, description)
        self._cx, self._cy = float(center[0]), float(center[1])
        self._size = size
        self._omega = 2.0 * math.pi / period
        self._phase = phase
        self._t0 = t0
        self._tangent = tangent
        self._yaw = yaw
        self._dim = dim

    @staticmethod
    def _TangentYaw(theta):
        raise NotImplementedError("a _PlanarCurve subclass gives the yaw of its tangent at θ "
                                  "(_TangentYaw(theta), rad)")


class Circle(_PlanarCurve):
    """A planar circle ``r_d(t)`` with its closed-form ``ṙ_d``, ``r̈_d`` (eqs. 10-11).

    ``x_d = c_x + R cos θ``, ``y_d = c_y + R sin θ``, ``θ = phase + ω (t − t0)``,
    ``ω = 2π / period``: counter-clockwise seen from above, starting (t = t0) at angle
    ``phase`` about the centre. Speed ``R ω``; keep it well under the base's 1.2 m/s.

    Args:
        center: (c_x, c_y) in W, m.
        radius: R > 0, m.
        period: time per revolution > 0, s.
        heading: the yaw row φ_d (``dim=3``): ``"tangent"`` (the direction of travel,
            ``θ + π/2``, unwrapped, ``φ̇_d = ω``); ``"constant"`` (held at the initial tangent
            ``phase + π/2``); or a number, a constant yaw in rad.
        phase: θ at t0, rad.
        t0: start time, s.
        duration: length of the span, s, or None for no end.
        dim: 3 for ``(x_d, y_d, φ_d)``, 2 for ``(x_d, y_d)``.
        hold: hold the end values outside the span (module docstring).
    """

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        period: float,
        *,
        heading: str | float = "tangent",
        phase: float = 0.0,
        t0: float = 0.0,
        duration: float | None = None,
        dim: int = 3,
        hold: bool = False,
    ) -> None:
        super().__init__("Circle", "radius", center, radius, period, heading, phase, t0,
                         duration, dim, hold)
        self._r_omega = self._size * self._omega
        self._r_omega2 = self._size * self._omega**2

    @staticmethod
    def _TangentYaw(theta):
        return theta + _HALF_PI

    def _Eval3Inside(self, t):
        theta = self._phase + self._omega * (t - self._t0)
        c = math.cos(theta)
        s = math.sin(theta)
        r = self._size
        rw = self._r_omega
        rw2 = self._r_omega2
        if self._dim == 2:
            return ([self._cx + r * c, self._cy + r * s], [-rw * s, rw * c],
                    [-rw2 * c, -rw2 * s])
        if self._tangent:
            yaw, yaw_rate = theta + _HALF_PI, self._omega
        else:
            yaw, yaw_rate = self._yaw, 0.0
        return ([self._cx + r * c, self._cy + r * s, yaw], [-rw * s, rw * c, yaw_rate],
                [-rw2 * c, -rw2 * s, 0.0])

    def _HigherInside(self, t, n):
        # d^n/dt^n (cos θ, sin θ) = ω^n (cos(θ + nπ/2), sin(θ + nπ/2)); the yaw is affine in t.
        angle = self._phase + self._omega * (t - self._t0) + n * _HALF_PI
        k = self._size * self._omega**n
        row = [k * math.cos(angle), k * math.sin(angle)]
        if self._dim == 3:
            row.append(0.0)
        return np.array(row)


class Lemniscate(_PlanarCurve):
    """A figure-eight ``r_d(t)``: the lemniscate of *Gerono*, closed-form ``ṙ_d``, ``r̈_d``.

    ``x_d = c_x + a sin θ``, ``y_d = c_y + a sin θ cos θ = c_y + (a/2) sin 2θ``,
    ``θ = phase + ω (t − t0)``, ``ω = 2π / period``. The curve is 2a wide and a tall; it
    crosses its centre at θ = 0 (heading up-right, velocity ``aω (1, 1)``) and θ = π (up-left,
    ``aω (−1, 1)``), reaches ``x = c_x ± a`` at θ = π/2, 3π/2, runs the right lobe clockwise
    and the left lobe counter-clockwise. Its speed never vanishes (it stays between
    (√7/4) aω and √2 aω), so the tangent heading is defined everywhere.

    Args:
        center: (c_x, c_y) in W, m.
        a: half-width a > 0, m.
        period: time per figure-eight > 0, s.
        heading: the yaw row φ_d (``dim=3``): ``"tangent"`` (direction of travel, unwrapped:
            it swings between −5π/4 and π/4 and returns each period, so it stays bounded);
            ``"constant"`` (held at the initial tangent); or a constant yaw in rad.
        phase: θ at t0, rad.
        t0, duration, dim, hold: as for :class:`Circle`.
    """

    def __init__(
        self,
        center: npt.ArrayLike,
        a: float,
        period: float,
        *,
        heading: str | float = "tangent",
        phase: float = 0.0,
        t0: float = 0.0,
        duration: float | None = None,
        dim: int = 3,
        hold: bool = False,
    ) -> None:
        super().__init__("Lemniscate", "a", center, a, period, heading, phase, t0, duration,
                         dim, hold)

    @staticmethod
    def _TangentYaw(theta):
        # The velocity is aω (u, v), u = cos θ, v = cos 2θ. Its angle stays in [−5π/4, π/4], so
        # measure it from −π/2 (the angle of (−v, u) minus π/2) to keep it off atan2's cut at ±π.
        return math.atan2(math.cos(theta), -math.cos(2.0 * theta)) - _HALF_PI

    def _Eval3Inside(self, t):
        w = self._omega
        theta = self._phase + w * (t - self._t0)
        s1 = math.sin(theta)
        c1 = math.cos(theta)
        s2 = 2.0 * s1 * c1
        c2 = c1 * c1 - s1 * s1
        a = self._size
        aw = a * w
        aw2 = aw * w
        x = (self._cx + a * s1, aw * c1, -aw2 * s1)
        y = (self._cy + 0.5 * a * s2, aw * c2, -2.0 * aw2 * s2)
        if self._dim == 2:
            return np.array([x[0], y[0]]), np.array([x[1], y[1]]), np.array([x[2], y[2]])
        if self._tangent:
            # φ = angle of (u, v); with ' = d/dθ: φ' = N / D, N = u v' − v u', D = u² + v²,
            # φ'' = (N' D − N D') / D², N' = u v'' − v u'', D' = 2 (u u' + v v'). D ≥ 7/16.
            u, v = c1, c2
            du, dv = -s1, -2.0 * s2
            ddu, ddv = -c1, -4.0 * c2
            n_ = u * dv - v * du
            d_ = u * u + v * v
            dn = u * ddv - v * ddu
            dd = 2.0 * (u * du + v * dv)
            yaw = math.atan2(u, -v) - _HALF_PI
            yaw_rate = w * n_ / d_
            yaw_acc = w * w * (dn * d_ - n_ * dd) / (d_ * d_)
        else:
            yaw, yaw_rate, yaw_acc = self._yaw, 0.0, 0.0
        return (
            np.array([x[0], y[0], yaw]),
            np.array([x[1], y[1], yaw_rate]),
            np.array([x[2], y[2], yaw_acc]),
        )

    def _HigherInside(self, t, n):
        w = self._omega
        theta = self._phase + w * (t - self._t0)
        row = [
            self._size * w**n * math.sin(theta + n * _HALF_PI),
            0.5 * self._size * (2.0 * w) ** n * math.sin(2.0 * theta + n * _HALF_PI),
        ]
        if self._dim == 3:
            row.append(w**n * self._TangentYawDerivative(theta, n) if self._tangent else 0.0)
        return np.array(row)

    @staticmethod
    def _TangentYawDerivative(theta, n):
        """d^n φ / dθ^n, n ≥ 1, of the tangent yaw: the Leibniz rule on φ' D = N.

        In sums of sinusoids, N = u v' − v u' = −(3 sin θ + sin 3θ) / 2 and
        D = u² + v² = 1 + (cos 2θ + cos 4θ) / 2, whose derivatives of every order are closed
        form; then q = φ' = N / D has q^(k) = (N^(k) − Σ_{j<k} C(k, j) q^(j) D^(k−j)) / D.
        """

        def Nk(k):
            phase = k * _HALF_PI
            return -0.5 * (3.0 * math.sin(theta + phase) + 3.0**k * math.sin(3.0 * theta + phase))

        def Dk(k):
            phase = k * _HALF_PI
            value = 2.0**k * math.cos(2.0 * theta + phase) + 4.0**k * math.cos(4.0 * theta + phase)
            return 0.5 * value + (1.0 if k == 0 else 0.0)

        d0 = Dk(0)
        q = []
        for k in range(n):
            total = Nk(k)
            for j in range(k):
                total -= math.comb(k, j) * q[j] * Dk(k - j)
            q.append(total / d0)
        return q[n - 1]


# --------------------------------------------------------------------------------------------
# Any dimension.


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
        r0 = _Vector(owner, "r0", r0)
        r1 = _Vector(owner, "r1", r1)
        if r0.shape != r1.shape:
            raise ValueError(
                f"{owner}: r0 and r1 must have the same dimension; got {r0.size} and {r1.size}"
            )
        duration = Positive("duration", duration, "s", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        description = (
            f"PointToPoint(r0={r0.tolist()}, r1={r1.tolist()}, duration={_Fmt(duration)}, "
            f"t0={_Fmt(t0)}, hold={bool(hold)})"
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
        """(s, ṡ, s̈) of the minimum-jerk profile at time t (any scalar kind)."""
        tau = (t - self._t0) / self._duration
        u = 1.0 - tau
        s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * tau * tau * u * u / self._duration
        dds = 60.0 * tau * u * (1.0 - 2.0 * tau) / self._duration2
        return s, ds, dds

    def _HigherInside(self, t, n):
        tau = (t - self._t0) / self._duration
        # n-th derivative of Σ c_k τ^k, then d/dt = (1/duration) d/dτ.
        total = 0.0
        for k in range(n, len(_MIN_JERK)):
            total += _MIN_JERK[k] * math.perm(k, n) * tau ** (k - n)
        return total / self._duration**n * self._delta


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
        times = _Vector(owner, "times", times)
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
        r = _Vector(owner, "r", r)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        end = _EndTime(owner, t0, duration)
        description = (
            f"Constant(r={r.tolist()}, t0={_Fmt(t0)}, duration={duration!r}, hold={bool(hold)})"
        )
        super().__init__(r.size, t0, end, hold, description)
        self._r = r

    def _Eval3Inside(self, t):
        return self._r.copy(), np.zeros(self._rows), np.zeros(self._rows)

    def _HigherInside(self, t, n):
        return np.zeros(self._rows)


# --------------------------------------------------------------------------------------------
# 6-D poses (the task "pose_so3").


def RotationArgument(owner: str, name: str, value: object) -> np.ndarray:
    """A 3 × 3 rotation matrix (float array) from a RotationMatrix, a RollPitchYaw or a 3 × 3
    array (orthonormal with determinant 1 to 1e-6; an array is projected to the nearest
    rotation, a Drake rotation taken as it is): how the pose trajectories take their
    orientations. Drake's own objects are checked too (finite, orthonormal): its release builds
    do not check them on construction.

    Raises:
        ValueError: ``value`` is none of these, or not finite, naming ``owner`` and ``name``.
    """
    # Drake's release builds check neither a RotationMatrix nor a RollPitchYaw on
    # construction: a NaN or a non-orthonormal matrix in one is refused here, as in an array.
    drake_rotation = isinstance(value, (RotationMatrix, RollPitchYaw))
    if isinstance(value, RollPitchYaw):
        angles = value.vector()
        if not np.all(np.isfinite(angles)):
            raise ValueError(f"{owner}: {name} must be finite; got the roll-pitch-yaw angles "
                             f"{angles.tolist()} rad")
        value = value.ToRotationMatrix()
    try:
        M = np.array(value.matrix() if isinstance(value, RotationMatrix) else value,
                     dtype=float)
    except (TypeError, ValueError, OverflowError):
        M = None
    if M is not None and M.shape == (3, 3) and not np.all(np.isfinite(M)):
        raise ValueError(f"{owner}: {name} must be a finite rotation; got {M.tolist()}")
    if M is None or M.shape != (3, 3):
        raise ValueError(
            f"{owner}: {name} must be a rotation: a pydrake RotationMatrix, a RollPitchYaw or a "
            f"3 x 3 rotation matrix (rows); got {value!r}")
    off = float(np.max(np.abs(M @ M.T - np.eye(3))))
    if off > _ROTATION_TOLERANCE or np.linalg.det(M) < 0.0:
        raise ValueError(
            f"{owner}: {name} must be a rotation matrix (orthonormal, determinant +1, to "
            f"{_ROTATION_TOLERANCE:g}); got {M.tolist()} (|M Mᵀ − I| = {off:.3g}, det = "
            f"{np.linalg.det(M):.6g})")
    if drake_rotation:  # a valid Drake rotation is taken as it is, bit for bit
        return M
    return RotationMatrix.ProjectToRotationMatrix(M).matrix().copy()


def _Pose(owner, name, value):
    """(p, R) from a RigidTransform or a pair (position (3), rotation)."""
    if isinstance(value, RigidTransform):
        # Drake's release builds do not check a RigidTransform's numbers: checked here.
        position, rotation = value.translation(), value.rotation()
        return (np.array(_Vector(owner, f"{name}'s position (m)", position, size=3)),
                RotationArgument(owner, f"{name}'s rotation", rotation))
    try:
        position, rotation = value
    except (TypeError, ValueError):
        raise ValueError(
            f"{owner}: {name} must be a pose: a pydrake RigidTransform or a pair (position "
            f"(x, y, z) in m, rotation); got {value!r}") from None
    return (np.array(_Vector(owner, f"{name}'s position (m)", position, size=3)),
            RotationArgument(owner, f"{name}'s rotation", rotation))


def _Mat9(M):
    return [float(v) for v in np.asarray(M).reshape(9)]


def _TimesConstant(A, B):
    """A B for 3 × 3 matrices as row-major lists of 9: A of scalars of any kind, B of floats (a
    constant); B's entries 0.0 and 1.0 cost no product (the orientation R_0 of a tool is often a
    permutation)."""
    out = []
    for i in range(3):
        for j in range(3):
            total = None
            for k in range(3):
                b = B[3 * k + j]
                if b == 0.0:
                    continue
                term = A[3 * i + k] if b == 1.0 else A[3 * i + k] * b
                total = term if total is None else total + term
            out.append(0.0 if total is None else total)
    return out


class PoseTrajectory(DesiredTrajectory):
    """A desired pose of the end effector, ``X_d(t) = (p_d(t), R_d(t))``, for the task
    ``"pose_so3"`` (``mm_drake.kinematics.tasks.PoseSO3``). Its rows (p = 6):

    - ``r_d = (p_d, Log(R_d))`` [m, rad]: the position and the rotation vector of R_d
      (``mm_drake.kinematics.so3.LogSO3``, |Log| <= π);
    - ``ṙ_d = (ṗ_d, ω_d)`` [m/s, rad/s]: ω_d the desired frame's angular velocity in W,
      ``Ṙ_d = [ω_d]× R_d``;
    - ``r̈_d = (p̈_d, ω̇_d)`` [m/s², rad/s²].

    So the rotation rows of ``EvalDerivative(t, k)`` (k >= 1) are ``ω_d^(k−1)``, not derivatives
    of the rotation rows of ``value(t)``: the rotation vector only carries R_d through a vector
    port, and the controller rebuilds ``R_d = Exp(r_d[3:6])`` (smooth everywhere, so the jump of
    Log(R_d) between ±π u at a half turn does no harm). :meth:`CalcPose` gives X_d(t) itself.

    Subclasses implement ``_PoseInside(t, kind)``: ``(p, R, ṗ, ω, p̈, ω̇)`` on scalars of
    ``kind`` (R row-major, 9 entries; see :mod:`mm_drake.kinematics.scalar`), and
    ``_HigherInside(t, n)``: ``(p^(n), ω^(n−1))`` stacked, n >= 3, floats.

    The rows of orders 0-2 at a float time come from ONE function generated from
    :meth:`StackedRows` (``mm_drake.codegen``: the trajectory's constants folded, straight-line
    code), the desired-pose source's hot path; :meth:`StackedRowsFunction` returns it.
    """

    def StackedRows(self, t: Scalar, kind: ScalarKind) -> list:
        """[p_d, Log R_d, ṗ_d, ω_d, p̈_d, ω̇_d] (18 scalars) at a time t inside the span, on
        scalars of ``kind``: the one implementation of the rows of orders 0-2."""
        p, R, pd, w, pdd, wd = self._PoseInside(t, kind)
        return [*p, *LogSO3(R, kind), *pd, *w, *pdd, *wd]

    def StackedRowsFunction(self) -> Callable[[Sequence[float]], tuple]:
        """The float function ``f((t,)) -> 18 floats`` generated from :meth:`StackedRows`
        (made once per trajectory and shared by its clones)."""
        name = f"{self._GENERATED_NAME}_rows"

        def Build():
            return Trace(name, lambda tape, t: self.StackedRows(t[0], TRACE), {"t": 1},
                         doc=f"the rows of {self!r} at time t, generated from "
                             "PoseTrajectory.StackedRows")

        return Cached(self, ("stacked_rows",), Build)

    _GENERATED_NAME = "pose_trajectory"

    def _Eval3Inside(self, t):
        v = self.StackedRowsFunction()((t,))
        return v[:6], v[6:12], v[12:]

    def EvalStacked(self, t: float) -> list:
        if self._start <= t <= self._end and not self._order:
            return list(self.StackedRowsFunction()((t,)))
        return super().EvalStacked(t)

    EvalStacked.__doc__ = DesiredTrajectory.EvalStacked.__doc__

    def CalcPose(self, t: float) -> RigidTransform:
        """X_d(t) (held at the ends like the rows, see the module docstring)."""
        t, _ = self._Resolve(t)
        p, R = self._PoseInside(t, FLOAT)[:2]
        return RigidTransform(RotationMatrix(np.array(R, dtype=float).reshape(3, 3)),
                              np.asarray(p, dtype=float))


class PoseCircle(PoseTrajectory):
    """A horizontal circle of the end effector with a changing tool orientation
    (a :class:`PoseTrajectory`, p = 6).

    Position: ``p_d = (c_x + ρ cos θ, c_y + ρ sin θ, c_z + a_z sin(k_z (θ − phase)))``,
    ``θ = phase + Ω (t − t0)``, ``Ω = 2π / period`` (counter-clockwise seen from above).

    Orientation: ``R_d = Rz(ψ) Ry(β) R_0``, in words: the tool's orientation ``R_0`` in a
    heading frame H = Rz(ψ), nodded by β about H's y axis:

    - ``ψ = θ + π/2`` (``heading="tangent"``: H's x along the direction of travel, its y toward
      the centre, its z up) or ``ψ = phase + π/2`` (``"constant"``, H fixed at its start);
    - ``β = tilt · sin(k (θ − phase))``: ``tilt_cycles`` = k nods per lap, starting level;

    so ``ω_d = ψ̇ z_W + β̇ y_H`` and ``ω̇_d = β̈ y_H + ψ̇ β̇ (z_W × y_H)`` (ψ̈ = 0), with
    ``y_H = (−sin ψ, cos ψ, 0)``; every higher derivative is a sum of sinusoids, closed form.

    Args:
        center: (c_x, c_y, c_z) in W, m.
        radius: ρ > 0, m.
        period: time per lap > 0, s.
        orientation: R_0 (a RotationMatrix, RollPitchYaw or 3 × 3 rotation matrix; default
            the identity: the tool's axes along H's).
        heading: ``"tangent"`` or ``"constant"``.
        tilt: the nod's amplitude, rad (0: none).
        tilt_cycles: nods per lap, k > 0.
        vertical_amplitude: a_z, m (0: a horizontal circle).
        vertical_cycles: k_z > 0, vertical oscillations per lap.
        phase: θ at t0, rad.
        t0, duration, hold: as for :class:`Circle`.
    """

    def __init__(self, center: npt.ArrayLike, radius: float, period: float, *,
                 orientation: RotationMatrix | RollPitchYaw | npt.ArrayLike | None = None,
                 heading: str = "tangent", tilt: float = 0.0, tilt_cycles: float = 1.0,
                 vertical_amplitude: float = 0.0, vertical_cycles: float = 1.0,
                 phase: float = 0.0, t0: float = 0.0, duration: float | None = None,
                 hold: bool = False) -> None:
        owner = "PoseCircle"
        center = _Vector(owner, "center (c_x, c_y, c_z), m", center, size=3)
        radius = Positive("radius", radius, "m", owner=owner)
        period = Positive("period", period, "s", owner=owner)
        R0 = (np.eye(3) if orientation is None else
              RotationArgument(owner, "orientation", orientation))
        if not isinstance(heading, str) or heading not in ("tangent", "constant"):
            raise ValueError(f"{owner}: heading must be 'tangent' or 'constant'; got {heading!r}")
        tilt = RealNumber("tilt", tilt, "rad", owner=owner)
        tilt_cycles = Positive("tilt_cycles", tilt_cycles, "nods per lap", owner=owner)
        vertical = RealNumber("vertical_amplitude", vertical_amplitude, "m", owner=owner)
        vertical_cycles = Positive("vertical_cycles", vertical_cycles,
                                   "oscillations per lap", owner=owner)
        phase = RealNumber("phase", phase, "rad", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        end = _EndTime(owner, t0, duration)
        description = (
            f"PoseCircle(center={[_Fmt(c) for c in center]}, radius={_Fmt(radius)}, "
            f"period={_Fmt(period)}, orientation={np.round(R0, 6).tolist()}, "
            f"heading={heading!r}, tilt={_Fmt(tilt)}, tilt_cycles={_Fmt(tilt_cycles)}, "
            f"vertical_amplitude={_Fmt(vertical)}, vertical_cycles={_Fmt(vertical_cycles)}, "
            f"phase={_Fmt(phase)}, t0={_Fmt(t0)}, duration={duration!r}, hold={bool(hold)})"
        ).replace("'", "")
        super().__init__(6, t0, end, hold, description)
        self._center = center
        self._radius = radius
        self._omega = 2.0 * math.pi / period
        self._R0 = R0
        self._R0_rows = _Mat9(R0)
        self._turning = heading == "tangent"
        self._tilt = tilt
        self._k = tilt_cycles
        self._vertical = vertical
        self._kz = vertical_cycles
        self._phase = phase
        self._t0 = t0

    def _Angles(self, t):
        """(θ, ψ, ψ̇, ζ = θ − phase)."""
        zeta = self._omega * (t - self._t0)
        theta = self._phase + zeta
        if self._turning:
            return theta, theta + _HALF_PI, self._omega, zeta
        return theta, self._phase + _HALF_PI, 0.0, zeta

    _GENERATED_NAME = "pose_circle"

    def _PoseInside(self, t, kind):
        theta, psi, psi_dot, zeta = self._Angles(t)
        W, r = self._omega, self._radius
        c, s = kind.cos(theta), kind.sin(theta)
        kW, kzW = self._k * W, self._kz * W
        a_z = self._vertical
        sz, cz = kind.sin(self._kz * zeta), kind.cos(self._kz * zeta)
        p = [self._center[0] + r * c, self._center[1] + r * s, self._center[2] + a_z * sz]
        pd = [-r * W * s, r * W * c, a_z * kzW * cz]
        pdd = [-r * W * W * c, -r * W * W * s, -a_z * kzW * kzW * sz]
        sb, cb = kind.sin(self._k * zeta), kind.cos(self._k * zeta)
        beta = self._tilt * sb
        beta_dot = self._tilt * kW * cb
        beta_ddot = -self._tilt * kW * kW * sb
        sp, cp = kind.sin(psi), kind.cos(psi)
        y_H = (-sp, cp, 0.0)
        z_cross_y = (-cp, -sp, 0.0)
        w = [beta_dot * y_H[0], beta_dot * y_H[1], psi_dot]
        wd = [beta_ddot * y_H[i] + psi_dot * beta_dot * z_cross_y[i] for i in range(2)] + [0.0]
        # R_d = Rz(ψ) Ry(β) R_0.
        sn, cn = kind.sin(beta), kind.cos(beta)
        Rz_Ry = [cp * cn, -sp, cp * sn,
                 sp * cn, cp, sp * sn,
                 -sn, 0.0, cn]
        return p, _TimesConstant(Rz_Ry, self._R0_rows), pd, w, pdd, wd

    def _HigherInside(self, t, n):
        theta, psi, psi_dot, zeta = self._Angles(t)
        W, r = self._omega, self._radius
        angle = theta + n * _HALF_PI
        kzW = self._kz * W
        position = [r * W**n * math.cos(angle), r * W**n * math.sin(angle),
                    self._vertical * kzW**n * math.sin(self._kz * zeta + n * _HALF_PI)]
        # β̇ y_H = (T/2) (−sin(ψ + a) − sin(ψ − a), cos(ψ + a) + cos(ψ − a)), a = k ζ,
        # T = tilt k Ω: sinusoids of rates ν± = ψ̇ ± k Ω; ω's z row is constant.
        m = n - 1
        a = self._k * zeta
        T = self._tilt * self._k * W
        shift = m * _HALF_PI
        wx = wy = 0.0
        for sign in (1.0, -1.0):
            nu = psi_dot + sign * self._k * W
            phase = psi + sign * a + shift
            wx -= 0.5 * T * nu**m * math.sin(phase)
            wy += 0.5 * T * nu**m * math.cos(phase)
        return np.array(position + [wx, wy, 0.0])


class PosePointToPoint(PoseTrajectory):
    """A rest-to-rest move of the end effector's pose from X0 to X1 (a :class:`PoseTrajectory`,
    p = 6): the minimum-jerk profile s(τ) of :class:`PointToPoint` along the straight segment and
    about the fixed axis of ``R_1 R_0ᵀ``::

        p_d = p_0 + s (p_1 − p_0),   R_d = Exp(s φ) R_0,   φ = Log(R_1 R_0ᵀ) (|φ| < π),
        ω_d = ṡ φ,   ω̇_d = s̈ φ.

    Args:
        X0, X1: the start and end poses: pydrake RigidTransforms or pairs (position (3) in m,
            rotation: a RotationMatrix, RollPitchYaw or 3 × 3 rotation matrix).
        duration: > 0, s.
        t0: start time, s.
        hold: hold X0 before t0 and X1 after the end (smooth: the move starts and ends at rest
            with zero acceleration).

    Raises:
        ValueError: bad poses, or R_1 R_0ᵀ a half turn (its axis would be ambiguous).
    """

    def __init__(self, X0: RigidTransform | tuple, X1: RigidTransform | tuple, duration: float,
                 *, t0: float = 0.0, hold: bool = False) -> None:
        owner = "PosePointToPoint"
        p0, R0 = _Pose(owner, "X0", X0)
        p1, R1 = _Pose(owner, "X1", X1)
        duration = Positive("duration", duration, "s", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        phi = np.array(LogSO3(_Mat9(R1 @ R0.T), FLOAT))
        angle = float(np.linalg.norm(phi))
        if angle > math.pi - _HALF_TURN_MARGIN:
            raise ValueError(
                f"{owner}: the rotation from X0 to X1 is a half turn ({angle!r} rad): its axis is "
                "ambiguous; insert an intermediate pose")
        description = (
            f"PosePointToPoint(p0={p0.tolist()}, p1={p1.tolist()}, rotation angle="
            f"{_Fmt(angle)}, duration={_Fmt(duration)}, t0={_Fmt(t0)}, hold={bool(hold)})")
        super().__init__(6, t0, t0 + duration, hold, description)
        self._profile = PointToPoint(np.concatenate([p0, [0.0]]),
                                     np.concatenate([p1, [1.0]]), duration, t0=t0)
        self._phi = phi
        self._R0 = R0
        self._p0 = [float(v) for v in p0]
        self._delta = [float(v) for v in p1 - p0]
        self._phi_rows = [float(v) for v in phi]
        self._R0_rows = _Mat9(R0)

    _GENERATED_NAME = "pose_point_to_point"

    def _PoseInside(self, t, kind):
        s, sd, sdd = self._profile._Profile(t)
        p0, delta, phi = self._p0, self._delta, self._phi_rows
        p = [p0[i] + s * delta[i] for i in range(3)]
        R = _TimesConstant(ExpSO3([s * phi[0], s * phi[1], s * phi[2]], kind), self._R0_rows)
        return (p, R, [sd * d for d in delta], [sd * f for f in phi],
                [sdd * d for d in delta], [sdd * f for f in phi])

    def _HigherInside(self, t, n):
        # ω^(n−1) = s^(n) φ.
        row = self._profile._HigherInside(t, n)
        return np.concatenate([row[:3], row[3] * self._phi])


# --------------------------------------------------------------------------------------------
# The controller's entry point.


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
    if not start <= t <= end:
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ValueError(f"EvalDesired: time must be a real number (s); got {t!r}") from None
        if math.isnan(t):
            raise ValueError(f"EvalDesired: time t = nan is not a number ({traj!r})")
        tolerance = _TIME_TOLERANCE * max(1.0, abs(t))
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
