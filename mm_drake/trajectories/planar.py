"""Planar curves: :class:`Circle` and :class:`Lemniscate`, closed planar paths of the end
effector swept at a constant rate, ``r_d = (x_d, y_d, φ_d)`` or ``(x_d, y_d)`` with their
derivatives in closed form (see :mod:`mm_drake.trajectories`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.trajectories.base import DesiredTrajectory, EndTime, FormatNumber, TrajectoryVector
from mm_drake.validation import Positive, RealNumber

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = ["Circle", "Lemniscate"]

_HALF_PI = 0.5 * math.pi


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


class _PlanarCurve(DesiredTrajectory):
    """A closed planar curve about a centre, swept at ``θ = phase + ω (t − t0)``,
    ``ω = 2π / period``: the arguments :class:`Circle` and :class:`Lemniscate` share, checked
    (errors name ``owner`` and the argument) and kept as ``_cx``, ``_cy``, ``_size`` (the
    curve's length parameter, named ``size_name``), ``_omega``, ``_phase``, ``_t0``,
    ``_tangent``, ``_yaw`` and ``_dim``. A subclass gives ``_TangentYaw(θ)``, the direction of
    travel at θ (the constant heading's yaw)."""

    def __init__(self, owner, size_name, center, size, period, heading, phase, t0, duration,
                 dim, hold):
        center = TrajectoryVector(owner, "center (c_x, c_y), m", center, size=2)
        size = Positive(size_name, size, "m", owner=owner)
        period = Positive("period", period, "s", owner=owner)
        phase = RealNumber("phase", phase, "rad", owner=owner)
        t0 = RealNumber("t0", t0, "s", owner=owner)
        end = EndTime(owner, t0, duration)
        dim = _PlanarDim(owner, dim)
        tangent, yaw = _Heading(owner, heading, dim, initial_tangent=self._TangentYaw(phase))
        description = (
            f"{owner}(center=[{FormatNumber(center[0])}, {FormatNumber(center[1])}], "
            f"{size_name}={FormatNumber(size)}, period={FormatNumber(period)}, "
            f"heading={heading!r}, phase={FormatNumber(phase)}, "
            f"t0={FormatNumber(t0)}, duration={duration!r}, dim={dim}, hold={bool(hold)})"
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
        hold: hold the end values outside the span (see :mod:`mm_drake.trajectories`).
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
