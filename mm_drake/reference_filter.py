"""The desired posture of a moving target: a second-order reference filter, as a Drake
``Trajectory``.

A person teleoperating the robot moves a target pose by hand (sliders, a gamepad): the target
jumps, stops and jumps again. The controller of eqs. 10-11 needs a reference it can follow,
``(r_d, ṙ_d, r̈_d)`` with ``ṙ_d`` and ``r̈_d`` the derivatives of ``r_d``. The target ``u(t)``
is therefore filtered by a critically damped second-order filter of natural frequency ω
[rad/s], whose state is ``(r_d, ṙ_d)`` and whose output adds ``r̈_d``:

    ë + 2 ω ė + ω² e = 0,    e = r_d − u   (per coordinate, u held between changes).

The target is piecewise constant: it holds ``targets[j]`` on the segment
``(times[j], times[j + 1]]``. On each segment the filter's response is in closed form (ζ = 1):
with e0 = e(T_j), ė0 = ṙ_d(T_j), B = ė0 + ω e0 and τ = t − T_j,

    e(τ) = (e0 + B τ) exp(−ωτ),   ė(τ) = (ė0 − ω B τ) exp(−ωτ),   ë = −2ω ė − ω² e,

and the state at the end of a segment starts the next one: ``r_d`` and ``ṙ_d`` are continuous
everywhere (C¹), smooth inside each segment, and ``r̈_d`` steps where the target does, by ω²
times the target's step. From rest, a step of the target is followed without overshoot:
``|e(t)| = |e0| (1 + ωt) exp(−ωt)`` (1 % of the step after 6.64/ω s).

Orientation, for the 6-D task ``"pose_so3"`` (``rotation_rows``, the rows (Log R_d) of r and
(ω_d) of ṙ, (ω̇_d) of r̈, as for :class:`~mm_drake.trajectories.PoseTrajectory`). The rotation is
filtered on SO(3), not in its rotation-vector coordinates (whose Log jumps at a half turn):
on a segment whose target orientation is R_u, ``R_d = Exp(ξ) R_u`` with ξ the rotation vector,
in W, that takes R_u to R_d, and ξ follows the same linear filter towards 0 (ξ0 =
Log(R_d R_uᵀ) at the segment's start, ξ̇0 = J_l(ξ0)⁻¹ ω_d, J_l the left Jacobian of SO(3),
:mod:`mm_drake.kinematics.so3`). Then

    ω_d = J_l(ξ) ξ̇,   ω̇_d = J_l(ξ) ξ̈ + (d/dt J_l(ξ)) ξ̇   (the last by dual numbers),

so R_d and ω_d are continuous at every change of the target, and from rest the orientation
turns about one fixed axis, the shortest way (ξ(t) stays parallel to ξ0: a geodesic), to R_u.

Changes of the target are appended while a simulation runs (:meth:`FilteredTargets.SetTarget`):
a target set at time T changes the reference only after T (the segment is ``(T, ...]``), so the
values at every time up to T, which a simulation may have read already (and Drake cached),
stay what they were. The same targets loaded from a scenario file give the same reference
at every time, to the bit: a teleoperated session replays exactly (``mm_drake.teleop``).

The float hot path is one function generated from the scalar-generic implementation below
(:mod:`mm_drake.codegen`), as for the other trajectories. Units are SI (m, rad, s).
"""

from __future__ import annotations

import bisect
import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.codegen import Generated
from mm_drake.kinematics.scalar import FLOAT, TRACE, Dual, DualOf, Tangent
from mm_drake.kinematics.so3 import ExpSO3, LeftJacobianInverseSO3, LeftJacobianSO3, LogSO3
from mm_drake.trajectories import DesiredTrajectory
from mm_drake.validation import FiniteVector, Positive, RealNumber

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = ["FilteredTargets", "FilterChart", "FilterRows", "SettlingTime"]

#: The generated functions, one per (p, rotation rows), shared by every FilteredTargets.
_GENERATED = SimpleNamespace()


def SettlingTime(frequency: float, fraction: float = 0.01) -> float:
    """The time [s] after which the filter's response to a step from rest stays within
    ``fraction`` of the step: the root of (1 + ωt) exp(−ωt) = fraction (bisection)."""
    frequency = Positive("frequency", frequency, "rad/s", owner="SettlingTime")
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"SettlingTime: fraction must be in (0, 1); got {fraction!r}")
    low, high = 0.0, 1.0
    while (1.0 + high) * math.exp(-high) > fraction:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if (1.0 + mid) * math.exp(-mid) > fraction:
            low = mid
        else:
            high = mid
    return high / frequency


# ---- the one implementation, on scalars of any kind ------------------------------------------


def _MatMul3(A, B):
    """A B for row-major 3 × 3 (9 entries each)."""
    return [A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j]
            for i in range(3) for j in range(3)]


def _MatMulTransposed3(A, B):
    """A Bᵀ for row-major 3 × 3."""
    return [A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2]
            for i in range(3) for j in range(3)]


def _Rows3(M, v):
    """M v for M as 3 rows of 3."""
    return [M[i][0] * v[0] + M[i][1] * v[1] + M[i][2] * v[2] for i in range(3)]


def FilterChart(r: Sequence[Scalar], R: Sequence[Scalar], rdot: Sequence[Scalar],
                u: Sequence[Scalar], rotation_rows: Sequence[int], kind: ScalarKind) -> list:
    """The start of a segment: the filter's state (r_d, R_d, ṙ_d) when the target becomes u,
    in the coordinates the segment's filter is linear in: [e0 (p), ė0 (p), R_u (9)], e0 = r_d − u
    and ė0 = ṙ_d on the linear rows, ξ0 = Log(R_d R_uᵀ) and ξ̇0 = J_l(ξ0)⁻¹ ω_d on the
    rotation rows, R_u = Exp(u's rotation rows) (the identity without rotation rows). R is R_d
    (row-major; ignored without rotation rows)."""
    p = len(r)
    rows = list(rotation_rows)
    e0 = [r[i] - u[i] for i in range(p)]
    v0 = list(rdot)
    if not rows:
        return [*e0, *v0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    R_u = ExpSO3([u[i] for i in rows], kind)
    xi = LogSO3(_MatMulTransposed3(R, R_u), kind)
    xi_dot = _Rows3(LeftJacobianInverseSO3(xi, kind), [rdot[i] for i in rows])
    for k, i in enumerate(rows):
        e0[i], v0[i] = xi[k], xi_dot[k]
    return [*e0, *v0, *R_u]


def FilterRows(chart: Sequence[Scalar], u: Sequence[Scalar], frequency: Scalar, tau: Scalar,
               rotation_rows: Sequence[int], kind: ScalarKind) -> list:
    """The filter's output a time τ >= 0 into a segment that started at ``chart``
    (:func:`FilterChart`) with the target u: [r_d (p), ṙ_d (p), r̈_d (p), R_d (9)] (the
    module docstring's closed form; rotation rows as in a PoseTrajectory: Log R_d, ω_d, ω̇_d;
    R_d the identity without rotation rows)."""
    p = len(u)
    w = frequency
    decay = kind.exp(-w * tau)
    e, ed, edd = [], [], []
    for i in range(p):
        a, b = chart[i], chart[p + i]
        B = b + w * a
        ei = (a + B * tau) * decay
        edi = (b - w * B * tau) * decay
        e.append(ei)
        ed.append(edi)
        edd.append(-2.0 * w * edi - w * w * ei)
    r = [u[i] + e[i] for i in range(p)]
    rdot, rddot = list(ed), list(edd)
    rows = list(rotation_rows)
    if not rows:
        return [*r, *rdot, *rddot, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    xi = [e[i] for i in rows]
    xi_dot = [ed[i] for i in rows]
    xi_ddot = [edd[i] for i in rows]
    R_d = _MatMul3(ExpSO3(xi, kind), list(chart[2 * p:2 * p + 9]))
    log = LogSO3(R_d, kind)
    dual = DualOf(kind)
    J = LeftJacobianSO3([Dual(x, xd) for x, xd in zip(xi, xi_dot)], dual)
    omega = _Rows3(J, [Dual(x, xd) for x, xd in zip(xi_dot, xi_ddot)])
    for k, i in enumerate(rows):
        r[i] = log[k]
        rdot[i] = omega[k].v
        rddot[i] = Tangent(omega[k])
    return [*r, *rdot, *rddot, *R_d]


def _Functions(p: int, rotation_rows: tuple) -> tuple:
    """(chart, rows): the float functions generated from :func:`FilterChart` and
    :func:`FilterRows` for p coordinates with these rotation rows."""
    chart = Generated(_GENERATED, f"reference_filter_chart_{p}",
                      lambda tape, r, R, rdot, u: FilterChart(r, R, rdot, u, rotation_rows, TRACE),
                      {"r": p, "R": 9, "rdot": p, "u": p}, given=(rotation_rows,),
                      doc="the start of a reference-filter segment, generated from FilterChart")
    rows = Generated(_GENERATED, f"reference_filter_rows_{p}",
                     lambda tape, chart, u, w, tau: FilterRows(chart, u, w[0], tau[0],
                                                               rotation_rows, TRACE),
                     {"chart": 2 * p + 9, "u": p, "w": 1, "tau": 1}, given=(rotation_rows,),
                     doc="the reference filter's output in a segment, generated from FilterRows")
    return chart, rows


# ---- the trajectory ---------------------------------------------------------------------------


def _RotationRows(owner, rows, p):
    try:
        rows = tuple(int(i) for i in rows)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: rotation_rows must be () or three consecutive row indices, "
                         f"e.g. [3, 4, 5]; got {rows!r}") from None
    if rows and (len(rows) != 3 or rows != tuple(range(rows[0], rows[0] + 3)) or rows[0] < 0
                 or rows[-1] >= p):
        raise ValueError(f"{owner}: rotation_rows must be () or three consecutive rows of the "
                         f"{p} coordinates, e.g. [3, 4, 5] for the task pose_so3; got "
                         f"{list(rows)}")
    return rows


class FilteredTargets(DesiredTrajectory):
    """r_d(t) of the reference filter (see the module docstring) following a piecewise-constant
    target, from rest at ``start``.

    Args:
        start: r_d at the start time (p values, the task's coordinates: for ``rotation_rows``
            the rotation vector Log R_d), at rest.
        frequency: ω [rad/s] of the critically damped filter, > 0.
        times: the times [s] the target changed, strictly increasing; ``times[0]`` is the
            trajectory's start time. Default: ``[t0]``.
        targets: the target from each of ``times`` on (one row of p values each; default: a
            single target at ``start``). Segment j is ``(times[j], times[j + 1]]``.
        rotation_rows: () or the three rows (e.g. (3, 4, 5)) that are a rotation filtered on
            SO(3).
        t0: the start time when ``times`` is not given [s].
        duration: the span's length [s] from the start time, or None (no end: a live
            session's, to which :meth:`SetTarget` appends).
        hold: hold the first and last values outside the span.

    Raises:
        ValueError: a bad frequency, start, times, targets or rotation rows (naming them).
    """

    def __init__(self, start: npt.ArrayLike, frequency: float, *,
                 times: npt.ArrayLike | None = None, targets: npt.ArrayLike | None = None,
                 rotation_rows: Sequence[int] = (), t0: float = 0.0,
                 duration: float | None = None, hold: bool = False) -> None:
        owner = "FilteredTargets"
        start = FiniteVector("start", start, owner=owner)
        p = start.size
        self._frequency = Positive("frequency", frequency, "rad/s", owner=owner)
        self._rotation_rows = _RotationRows(owner, rotation_rows, p)
        if times is None:
            if targets is not None:
                raise ValueError(f"{owner}: targets need their times (one time each)")
            times = [RealNumber("t0", t0, "s", owner=owner)]
            targets = [start]
        elif targets is None:
            raise ValueError(f"{owner}: times need their targets (one row of {p} each)")
        times = FiniteVector("times", times, owner=owner, column=True)
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise ValueError(f"{owner}: times must be strictly increasing; got times[{i}] = "
                             f"{times[i]!r} then times[{i + 1}] = {times[i + 1]!r}")
        rows = np.asarray(targets, dtype=object)
        if rows.ndim != 2 or rows.shape != (times.size, p):
            shape = getattr(np.asarray(targets, dtype=object), "shape", None)
            raise ValueError(f"{owner}: targets must be {times.size} rows of {p} values (one per "
                             f"time, as start); got shape {shape}")
        targets = [FiniteVector(f"targets[{j}]", row, p, owner=owner) for j, row in
                   enumerate(targets)]
        first = float(times[0])
        end = math.inf if duration is None else first + Positive("duration", duration, "s",
                                                                    owner=owner)
        if times[-1] > end:
            raise ValueError(f"{owner}: a target changes at t = {times[-1]!r} s, after the end "
                             f"of the span [{first!r}, {end!r}] s")
        super().__init__(p, first, end, hold, owner)
        self._start_posture = [float(v) for v in start]
        self._chart_fn, self._rows_fn = _Functions(p, self._rotation_rows)
        rot = self._rotation_rows
        R0 = (ExpSO3([float(start[i]) for i in rot], FLOAT) if rot else
              [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        self._times, self._targets, self._charts = [], [], []
        self._Begin(first, self._start_posture, R0, [0.0] * p, targets[0])
        for t, u in zip(times[1:], targets[1:]):
            self._Append(float(t), u)

    # ---- segments ---------------------------------------------------------------------------
    def _Begin(self, t, r, R, rdot, u):
        u = [float(v) for v in u]
        self._times.append(t)
        self._targets.append(u)
        self._charts.append(list(self._chart_fn(r, R, rdot, u)))

    def _Append(self, t, u):
        """Starts the segment (t, ...] with the target u from the last segment's end at t."""
        p = self._rows
        values = self._rows_fn(self._charts[-1], self._targets[-1], (self._frequency,),
                               (t - self._times[-1],))
        self._Begin(t, values[:p], values[3 * p:], values[p:2 * p], u)

    def SetTarget(self, t: float, target: npt.ArrayLike) -> bool:
        """From time ``t`` on, the filter follows ``target`` (p values, the task's
        coordinates): r_d changes only after t, so values already read at times <= t stay
        valid. ``t`` may not precede the last change; a target set again at the last change's
        time replaces it (the first, at the start time, too). Returns whether anything
        changed (the same target again changes nothing).

        Raises:
            ValueError: a time before the last change or outside the span, or a target that
                is not p finite numbers.
        """
        owner = "FilteredTargets.SetTarget"
        t = RealNumber("t", t, "s", owner=owner)
        target = [float(v) for v in FiniteVector("target", target, self._rows, owner=owner)]
        last = self._times[-1]
        if t < last:
            raise ValueError(f"{owner}: t = {t!r} s precedes the last change of the target, at "
                             f"{last!r} s: targets are set in time order")
        if t > self._end:
            raise ValueError(f"{owner}: t = {t!r} s is after the end of the span "
                             f"[{self._start!r}, {self._end!r}] s")
        if target == self._targets[-1]:
            return False
        if t == last:
            self._times.pop()
            self._targets.pop()
            self._charts.pop()
            if not self._times:  # the first segment: from the start, at rest
                p = self._rows
                rot = self._rotation_rows
                R0 = (ExpSO3([self._start_posture[i] for i in rot], FLOAT) if rot else
                      [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
                self._Begin(t, self._start_posture, R0, [0.0] * p, target)
                return True
        self._Append(t, target)
        return True

    @property
    def frequency(self) -> float:
        """ω [rad/s]."""
        return self._frequency

    @property
    def rotation_rows(self) -> tuple:
        return self._rotation_rows

    @property
    def times(self) -> list:
        """The times [s] the target changed (the first is the start time)."""
        return list(self._times)

    @property
    def targets(self) -> list:
        """The target from each of :attr:`times` on (lists of p floats)."""
        return [list(u) for u in self._targets]

    @property
    def start_posture(self) -> list:
        return list(self._start_posture)

    def Target(self, t: float) -> list:
        """The target in force at time t (the segment t belongs to)."""
        return list(self._targets[self._Segment(t)])

    def AsDict(self, duration: float | None = None) -> dict:
        """The trajectory as a scenario's ``trajectory`` table (kind ``"filtered_targets"``),
        over ``duration`` [s] from the start (None: the scenario's duration)."""
        out = {"kind": "filtered_targets", "start": list(self._start_posture),
               "frequency": self._frequency, "times": list(self._times),
               "targets": self.targets, "rotation_rows": list(self._rotation_rows)}
        if duration is not None:
            out["duration"] = float(duration)
        return out

    # ---- evaluation ---------------------------------------------------------------------------
    def _Segment(self, t):
        return max(bisect.bisect_left(self._times, t) - 1, 0)

    def _Eval3Inside(self, t):
        j = self._Segment(t)
        p = self._rows
        v = self._rows_fn(self._charts[j], self._targets[j], (self._frequency,),
                          (t - self._times[j],))
        return v[:p], v[p:2 * p], v[2 * p:3 * p]

    def _HigherInside(self, t, n):
        if self._rotation_rows:
            raise ValueError(f"{self!r}: derivatives of order {n} >= 3 are not available for "
                             "the rotation rows (the filter gives ω_d and ω̇_d)")
        j = self._Segment(t)
        p, w = self._rows, self._frequency
        chart = self._charts[j]
        tau = t - self._times[j]
        decay = math.exp(-w * tau)
        out = np.empty(p)
        for i in range(p):
            a, b = chart[i], chart[p + i]
            B = b + w * a
            out[i] = decay * ((-w) ** n * (a + B * tau) + n * (-w) ** (n - 1) * B)
        return out

    def Clone(self) -> FilteredTargets:
        clone = super().Clone()
        clone._times, clone._targets = list(self._times), [list(u) for u in self._targets]
        clone._charts = [list(c) for c in self._charts]
        return clone

    def __repr__(self):
        end = "no end" if math.isinf(self._end) else f"until {self._end:g} s"
        return (f"FilteredTargets(p={self._rows}, frequency={self._frequency:g} rad/s, "
                f"rotation_rows={list(self._rotation_rows)}, {len(self._times)} target(s) from "
                f"t = {self._start:g} s, {end}, hold={self._hold})")
