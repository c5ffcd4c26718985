"""6-D poses of the end effector for the task ``"pose_so3"``: :class:`PoseTrajectory` (rows
``(p_d, Log R_d)``, ``(ṗ_d, ω_d)``, ``(p̈_d, ω̇_d)``; the rows of orders 0-2 generated from
their one implementation, :meth:`PoseTrajectory.StackedRows`), :class:`PoseCircle`,
:class:`PosePointToPoint`, and :func:`RotationArgument`, how they take orientations."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.trajectories import Trajectory

from mm_drake.codegen import Cached, Generated
from mm_drake.kinematics.scalar import FLOAT, TRACE
from mm_drake.kinematics.so3 import ExpSO3, LogSO3
from mm_drake.trajectories.base import DesiredTrajectory, EndTime, FormatNumber, TrajectoryVector
from mm_drake.trajectories.moves import MinimumJerkDerivative, MinimumJerkProfile
from mm_drake.validation import Positive, RealNumber

if TYPE_CHECKING:
    from collections.abc import Callable, Hashable, Iterator, Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = ["PoseCircle", "PosePointToPoint", "PoseTrajectory", "RotationArgument"]

_HALF_PI = 0.5 * math.pi
# A rotation matrix's |M Mᵀ − I| may be at most this (rows typed with ~7 digits pass).
_ROTATION_TOLERANCE = 1e-6
# PosePointToPoint refuses rotations within this of a half turn [rad].
_HALF_TURN_MARGIN = 1e-6
# The memo of the generated rows of the pose trajectories that declare their numbers: one
# function per class and structure, shared by all of them (their numbers are its bound vector).
_GENERATED_ROWS = SimpleNamespace()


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
        return (np.array(TrajectoryVector(owner, f"{name}'s position (m)", position, size=3)),
                RotationArgument(owner, f"{name}'s rotation", rotation))
    try:
        position, rotation = value
    except (TypeError, ValueError):
        raise ValueError(
            f"{owner}: {name} must be a pose: a pydrake RigidTransform or a pair (position "
            f"(x, y, z) in m, rotation); got {value!r}") from None
    return (np.array(TrajectoryVector(owner, f"{name}'s position (m)", position, size=3)),
            RotationArgument(owner, f"{name}'s rotation", rotation))


def _Mat9(M):
    return [float(v) for v in np.asarray(M).reshape(9)]


def _TimesConstant(A, B):
    """A B for 3 × 3 matrices as row-major lists of 9: A of scalars of any kind, B of floats (a
    constant) or, traced, of floats and parameters; B's float entries 0.0 and 1.0 cost no
    product (the orientation R_0 of a tool is often a permutation)."""
    out = []
    for i in range(3):
        for j in range(3):
            total = None
            for k in range(3):
                b = B[3 * k + j]
                constant = isinstance(b, float)
                if constant and b == 0.0:
                    continue
                term = A[3 * i + k] if constant and b == 1.0 else A[3 * i + k] * b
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
    :meth:`StackedRows` (``mm_drake.codegen``: straight-line code), the desired-pose source's
    hot path; :meth:`StackedRowsFunction` returns it. A subclass that lists the attributes
    holding its numbers (``_NUMBERS``: floats or lists of floats) and those that shape its code
    (``_STRUCTURE``: flags) shares that function with every trajectory of its class and
    structure (``mm_drake.codegen.Generated``): the numbers are its bound vector
    (:attr:`parameters`), not constants of its code, except the entries 0, 1 and −1, which the
    code folds (exactly, as a gain's zero) and which are therefore part of its structure
    (:attr:`code_structure`). So trajectories that differ in their numbers (radius, period,
    tilt, ...) trace and compile nothing new. A subclass that does not list them has its rows
    traced per trajectory, its numbers folded into the code.
    """

    #: The attributes holding the numbers the rows are computed from, in :attr:`parameters`'
    #: order (None: not declared, see the class docstring).
    _NUMBERS: tuple[str, ...] | None = None
    #: The attributes (flags) that shape the generated code besides the numbers' 0, 1 and −1.
    _STRUCTURE: tuple[str, ...] = ()

    def StackedRows(self, t: Scalar, kind: ScalarKind) -> list:
        """[p_d, Log R_d, ṗ_d, ω_d, p̈_d, ω̇_d] (18 scalars) at a time t inside the span, on
        scalars of ``kind``: the one implementation of the rows of orders 0-2."""
        p, R, pd, w, pdd, wd = self._PoseInside(t, kind)
        return [*p, *LogSO3(R, kind), *pd, *w, *pdd, *wd]

    def StackedRowsFunction(self) -> Callable[[Sequence[float]], tuple]:
        """The float function ``f((t,)) -> 18 floats`` generated from :meth:`StackedRows`
        (looked up once per trajectory and shared by its clones; traced once per class and
        structure, its bound vector ``trajectory_params`` the trajectory's :attr:`parameters`,
        see the class docstring)."""
        return Cached(self, ("stacked_rows",), self._GenerateRows)

    _GENERATED_NAME = "pose_trajectory"

    def _GenerateRows(self):
        name = f"{self._GENERATED_NAME}_rows"
        if self._NUMBERS is None:
            return Generated(self, name, lambda tape, t: self.StackedRows(t[0], TRACE),
                             {"t": 1}, doc=f"the rows of {self!r} at time t, generated from "
                                           "PoseTrajectory.StackedRows")
        return Generated(_GENERATED_ROWS, name, _TracedRows, {"t": 1},
                         parametrized={"trajectory_params": self},
                         doc=f"the rows of a {type(self).__name__} at time t, generated from "
                             "PoseTrajectory.StackedRows (trajectory_params: its parameters)")

    def _Numbers(self) -> Iterator[tuple[str, list[float], bool]]:
        """(attribute, its numbers as floats, a list?) for each of ``_NUMBERS``."""
        for attribute in self._NUMBERS:
            value = getattr(self, attribute)
            if isinstance(value, (list, tuple, np.ndarray)):
                yield attribute, [float(x) for x in value], True
            else:
                yield attribute, [float(value)], False

    @property
    def code_structure(self) -> Hashable:
        """What the generated rows are keyed by: the class, its flags (``_STRUCTURE``) and
        which of its numbers are 0, 1 or −1 (constants of the code); not the other numbers
        (:attr:`parameters`).

        Raises:
            TypeError: a subclass that does not declare its numbers (``_NUMBERS``).
        """
        if self._NUMBERS is None:
            raise TypeError(f"{type(self).__name__} does not list its numbers (_NUMBERS): its "
                            "rows are generated per trajectory, not keyed by a structure")
        return (type(self).__module__, type(self).__qualname__,
                tuple(getattr(self, attribute) for attribute in self._STRUCTURE),
                tuple((attribute, tuple(_Folded(x) for x in numbers))
                      for attribute, numbers, _ in self._Numbers()))

    @property
    def parameters(self) -> tuple[float, ...]:
        """The numbers the generated rows take at run time (their bound vector): those of
        ``_NUMBERS`` in order, without the entries the code folds (0, 1, −1)."""
        if self._NUMBERS is None:
            return ()
        return tuple(x for _, numbers, _ in self._Numbers() for x in numbers
                     if _Folded(x) is None)

    def WithParameters(self, values: Sequence[Scalar]) -> PoseTrajectory:
        """A trajectory of this class and structure with the numbers ``values`` (in
        :attr:`parameters`' layout; floats or traced scalars) and the folded entries: what
        :meth:`StackedRows` is traced on. It holds nothing else (no span, no description), so
        no other number of it can be folded into code shared by every parameter set."""
        cls = type(self)
        traced = cls.__new__(cls)
        Trajectory.__init__(traced)
        for attribute in self._STRUCTURE:
            setattr(traced, attribute, getattr(self, attribute))
        values = iter(values)
        for attribute, numbers, is_list in self._Numbers():
            entries = [x if _Folded(x) is not None else next(values) for x in numbers]
            setattr(traced, attribute, entries if is_list else entries[0])
        return traced

    def _Eval3Inside(self, t):
        v = self.StackedRowsFunction()((t,))
        return v[:6], v[6:12], v[12:]

    def EvalStacked(self, t: float) -> list:
        try:
            inside = self._start <= t <= self._end and not self._order
        except TypeError:  # not a number: the checked path names it
            inside = False
        if inside:
            return list(self.StackedRowsFunction()((t,)))
        return super().EvalStacked(t)

    EvalStacked.__doc__ = DesiredTrajectory.EvalStacked.__doc__

    def CalcPose(self, t: float) -> RigidTransform:
        """X_d(t) (held at the ends like the rows, see :mod:`mm_drake.trajectories`)."""
        t, _ = self._Resolve(t)
        p, R = self._PoseInside(t, FLOAT)[:2]
        return RigidTransform(RotationMatrix(np.array(R, dtype=float).reshape(3, 3)),
                              np.asarray(p, dtype=float))


def _Folded(x):
    """``repr(x)`` for a number the generated code folds (0, 1, −1: exact in IEEE arithmetic,
    so the code still computes the generic implementation's bits), None for a parameter."""
    return repr(x) if x in (0.0, 1.0, -1.0) else None


def _TracedRows(tape, t, trajectory):
    """The generated rows' implementation: ``trajectory`` holds traced parameters
    (:meth:`PoseTrajectory.WithParameters`)."""
    return trajectory.StackedRows(t[0], TRACE)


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
        t0, duration, hold: as for :class:`~mm_drake.trajectories.Circle`.
    """

    def __init__(self, center: npt.ArrayLike, radius: float, period: float, *,
                 orientation: RotationMatrix | RollPitchYaw | npt.ArrayLike | None = None,
                 heading: str = "tangent", tilt: float = 0.0, tilt_cycles: float = 1.0,
                 vertical_amplitude: float = 0.0, vertical_cycles: float = 1.0,
                 phase: float = 0.0, t0: float = 0.0, duration: float | None = None,
                 hold: bool = False) -> None:
        owner = "PoseCircle"
        center = TrajectoryVector(owner, "center (c_x, c_y, c_z), m", center, size=3)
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
        end = EndTime(owner, t0, duration)
        description = (
            f"PoseCircle(center={[FormatNumber(c) for c in center]}, "
            f"radius={FormatNumber(radius)}, period={FormatNumber(period)}, "
            f"orientation={np.round(R0, 6).tolist()}, heading={heading!r}, "
            f"tilt={FormatNumber(tilt)}, tilt_cycles={FormatNumber(tilt_cycles)}, "
            f"vertical_amplitude={FormatNumber(vertical)}, "
            f"vertical_cycles={FormatNumber(vertical_cycles)}, phase={FormatNumber(phase)}, "
            f"t0={FormatNumber(t0)}, duration={duration!r}, hold={bool(hold)})"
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
    _NUMBERS = ("_center", "_radius", "_omega", "_tilt", "_k", "_vertical", "_kz", "_phase",
                "_t0", "_R0_rows")
    _STRUCTURE = ("_turning",)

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
    p = 6): the minimum-jerk profile s(τ) of :class:`~mm_drake.trajectories.PointToPoint` along
    the straight segment and about the fixed axis of ``R_1 R_0ᵀ``::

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
            f"{FormatNumber(angle)}, duration={FormatNumber(duration)}, t0={FormatNumber(t0)}, "
            f"hold={bool(hold)})")
        super().__init__(6, t0, t0 + duration, hold, description)
        self._t0 = t0
        self._duration = duration
        self._duration2 = duration * duration
        self._phi = phi
        self._R0 = R0
        self._p0 = [float(v) for v in p0]
        self._delta = [float(v) for v in p1 - p0]
        self._phi_rows = [float(v) for v in phi]
        self._R0_rows = _Mat9(R0)

    _GENERATED_NAME = "pose_point_to_point"
    _NUMBERS = ("_t0", "_duration", "_duration2", "_p0", "_delta", "_phi_rows", "_R0_rows")

    def _PoseInside(self, t, kind):
        s, sd, sdd = MinimumJerkProfile(t, self._t0, self._duration, self._duration2)
        p0, delta, phi = self._p0, self._delta, self._phi_rows
        p = [p0[i] + s * delta[i] for i in range(3)]
        R = _TimesConstant(ExpSO3([s * phi[0], s * phi[1], s * phi[2]], kind), self._R0_rows)
        return (p, R, [sd * d for d in delta], [sd * f for f in phi],
                [sdd * d for d in delta], [sdd * f for f in phi])

    def _HigherInside(self, t, n):
        # ω^(n−1) = s^(n) φ.
        k = MinimumJerkDerivative(t, self._t0, self._duration, n)
        return np.concatenate([k * np.array(self._delta), k * self._phi])
