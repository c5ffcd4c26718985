"""The wheel-level differential drive: the wheel angles are coordinates, the wheel motors the
actuators, and the rolling of each wheel a constraint.

The base-level :class:`~mm_drake.kinematics.bases.DifferentialDriveBase` abstracts the wheels
away: q_b = (x, y, φ), η_b = (v, φ̇), one constraint (no lateral slip), and the base is driven by
a force along the heading and a torque about the vertical. Here the wheels come in:

- q_b = (x, y, φ, θ_L, θ_R): the reference point's floor coordinates, the heading and the two
  driven wheels' joint angles (the angles move no frame of the chain: the model appends them at
  the end of q, as it does a car's steering angle);
- η_b = (θ̇_L, θ̇_R): the wheel rates, what the wheel motors drive;
- k = 3 constraints ``A_bᵀ q̇_b = 0``: the axle does not slip sideways, and each wheel rolls
  (its contact point does not slip along the heading).

Geometry (frames: W world, B the base, x_B the heading, z_B up): the driven wheels of radius r
sit on one axle, at ±b = ±track/2 from its midpoint along y_B (left at +b); the reference point
(x, y) is ``reference_offset`` d ahead of the midpoint along x_B. Wheel i's joint angle grows
when the wheel rolls forward if its sign s_i is +1 (its joint axis along +y_B), backward if −1
(axis along −y_B): the description decides, so the model's θ_i is the plant's joint angle.

Rolling: the forward speed of wheel i's contact point is v ∓ b φ̇ (left −, right +), with v the
axle midpoint's forward speed, and it equals s_i r θ̇_i. So

    v = (r/2) (s_L θ̇_L + s_R θ̇_R),        φ̇ = (r / 2b) (s_R θ̇_R − s_L θ̇_L),

and (c = cos φ, s = sin φ)

    ẋ = c v − d s φ̇,    ẏ = s v + d c φ̇,    φ̇,    θ̇_L,    θ̇_R        (q̇_b = S_b η_b).

Constraints, each the slip velocity of one contact in m/s, so that its force λ is in newtons
(``A λ`` is the generalized force by which the floor enforces them):

- lateral: ``ẋ s − ẏ c + d φ̇ = 0``, column (s, −c, d, 0, 0): λ_lat is the floor's lateral force
  on the axle (both wheels together) in N, positive toward the base's RIGHT (as the base-level
  model's λ);
- rolling of the left wheel: ``ẋ c + ẏ s − b φ̇ − s_L r θ̇_L = 0``, column (c, s, −b, −s_L r, 0):
  λ_L is the floor's traction force on the left wheel, N, positive forward;
- rolling of the right wheel: column (c, s, b, 0, −s_R r): λ_R, the same for the right wheel.

With the wheels' spin inertia J about their axles, the kinetic energy is the base-level one plus
½ J (θ̇_L² + θ̇_R²) (a wheel's spin axis is horizontal, so its spin and the base's yaw do not
couple), and wheel i's joint balances the motor torque against the traction:
``J θ̈_i = τ_i − s_i r λ_i``.

Every method works on Python scalars of any kind (float, AutoDiffXd, Expression, the tracer).
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

from mm_drake.kinematics.bases import WheeledBase
from mm_drake.kinematics.chain import PRISMATIC, REVOLUTE

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.kinematics.scalar import Scalar

__all__ = ["ActuatedJointsInputMatrix", "DEFAULT_WHEEL_NAMES", "DifferentialDriveWheelBase",
           "VelocityBasisBase"]

#: The model's default names of the two wheel angles (left, right).
DEFAULT_WHEEL_NAMES = ("theta_L", "theta_R")


def _Length(name, value, positive=True):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
            not math.isfinite(float(value)) or (positive and float(value) <= 0.0):
        expected = "a finite length > 0 m" if positive else "a finite distance in m"
        raise ValueError(f"DifferentialDriveWheelBase: {name} must be {expected}; got {value!r}")
    return float(value)


def _Sign(name, value):
    if isinstance(value, bool) or value not in (1, -1, 1.0, -1.0):
        raise ValueError(f"DifferentialDriveWheelBase: {name} must be +1 (the wheel's joint angle "
                         f"grows when it rolls forward) or -1; got {value!r}")
    return float(value)


class DifferentialDriveWheelBase(WheeledBase):
    """A differential drive at the wheel level: q_b = (x, y, φ, θ_L, θ_R), η_b = (θ̇_L, θ̇_R),
    k = 3 (see the module docstring for the equations and the signs).

    Args:
        wheel_radius: r > 0 (m).
        track: the distance 2b between the two driven wheels' contact points (m).
        reference_offset: d, how far the reference point (x, y) is ahead of the axle midpoint
            along the heading (m; 0: the midpoint itself).
        wheel_signs: (s_L, s_R), each +1 if the wheel's joint angle grows when it rolls
            forward, −1 if it shrinks.
        wheel_names: the model's names of the two wheel angles (default ``theta_L``,
            ``theta_R``); their rates are named ``<name>dot``.
    """

    def __init__(self, wheel_radius: float, track: float, reference_offset: float = 0.0, *,
                 wheel_signs: Sequence[float] = (1.0, 1.0),
                 wheel_names: Sequence[str] = DEFAULT_WHEEL_NAMES) -> None:
        self._r = _Length("wheel_radius", wheel_radius)
        self._track = _Length("track", track)
        self._b = 0.5 * self._track
        self._d = _Length("reference_offset", reference_offset, positive=False)
        if isinstance(wheel_signs, str) or len(tuple(wheel_signs)) != 2:
            raise ValueError("DifferentialDriveWheelBase: wheel_signs must be two signs (left, "
                             f"right); got {wheel_signs!r}")
        self._sL, self._sR = (_Sign(f"wheel_signs[{i}]", s) for i, s in enumerate(wheel_signs))
        names = tuple(wheel_names) if not isinstance(wheel_names, str) else (wheel_names,)
        if len(names) != 2 or not all(isinstance(n, str) and n.isidentifier() for n in names) \
                or names[0] == names[1]:
            raise ValueError("DifferentialDriveWheelBase: wheel_names must be two different "
                             f"identifiers (left, right); got {wheel_names!r}")
        self._names = names
        r, b = self._r, self._b
        # v = aL θ̇_L + aR θ̇_R, φ̇ = bL θ̇_L + bR θ̇_R.
        self._aL, self._aR = 0.5 * r * self._sL, 0.5 * r * self._sR
        self._bL, self._bR = -0.5 * r * self._sL / b, 0.5 * r * self._sR / b

    # ---- description -------------------------------------------------------------------
    @property
    def wheel_radius(self) -> float:
        return self._r

    @property
    def track(self) -> float:
        return self._track

    @property
    def reference_offset(self) -> float:
        return self._d

    @property
    def wheel_signs(self) -> tuple[float, float]:
        return (self._sL, self._sR)

    @property
    def wheel_names(self) -> tuple[str, str]:
        return self._names

    def WheelRatesToBaseVelocity(self) -> list[list[float]]:
        """T (2 × 2 rows): (v, φ̇) = T (θ̇_L, θ̇_R), v the axle midpoint's forward speed."""
        return [[self._aL, self._aR], [self._bL, self._bR]]

    def BaseVelocityToWheelRates(self, v: Scalar, phidot: Scalar) -> list[Scalar]:
        """(θ̇_L, θ̇_R) that roll without slip at forward speed v and turning rate φ̇."""
        r, b = self._r, self._b
        return [(v - b * phidot) / (self._sL * r), (v + b * phidot) / (self._sR * r)]

    def num_positions(self) -> int:
        return 5

    def num_chain_positions(self) -> int:
        return 3

    def num_constraints(self) -> int:
        return 3

    def pose_indices(self) -> tuple[int, int, int]:
        return (0, 1, 2)

    def joint_kinds(self) -> tuple[str, ...]:
        return (PRISMATIC, PRISMATIC, REVOLUTE)

    def extra_position_names(self) -> tuple[str, ...]:
        return self._names

    def extra_position_ranges(self) -> tuple[float, ...]:
        return (math.pi, math.pi)

    def extra_position_units(self) -> tuple[str, ...]:
        return ("rad", "rad")

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return tuple(f"{name}dot" for name in self._names)

    def constraint_names(self) -> tuple[str, str, str]:
        """Names of the three constraint forces λ (lateral, left traction, right traction)."""
        return ("lateral", f"traction_{self._names[0]}", f"traction_{self._names[1]}")

    # ---- A_b, S_b, Ṡ_b -----------------------------------------------------------------
    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        s, c = sin(phi), cos(phi)
        b, d = self._b, self._d
        return [[s, c, c],
                [-c, s, s],
                [d, -b, b],
                [0.0, -self._sL * self._r, 0.0],
                [0.0, 0.0, -self._sR * self._r]]

    def _PoseRows(self, s, c):
        """The x and y rows of S_b (2 × 2)."""
        d = self._d
        aL, aR, bL, bR = self._aL, self._aR, self._bL, self._bR
        if d == 0.0:
            return [[c * aL, c * aR], [s * aL, s * aR]]
        return [[c * aL - d * s * bL, c * aR - d * s * bR],
                [s * aL + d * c * bL, s * aR + d * c * bR]]

    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        x_row, y_row = self._PoseRows(sin(phi), cos(phi))
        return [x_row, y_row, [self._bL, self._bR], [1.0, 0.0], [0.0, 1.0]]

    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        s, c = sin(phi), cos(phi)
        phidot = self._bL * eta_b[0] + self._bR * eta_b[1]
        # d/dt of the x and y rows: d/dφ (c, s) = (−s, c), times φ̇.
        x_row, y_row = self._PoseRows(c, -s)  # rows at (sin, cos) -> (cos, −sin): d/dφ
        return [[e * phidot for e in x_row], [e * phidot for e in y_row], [0.0, 0.0],
                [0.0, 0.0], [0.0, 0.0]]

    def ControlVelocityBasis(self) -> tuple[list[list[float]], tuple[str, ...]]:
        """(N_b, ("v", "phidot")): θ̇ = N_b (v, φ̇), N_b = T⁻¹. The task-space law resolves
        the redundancy in the base-level velocities (v, φ̇) rather than in the wheel rates, so
        a wheel-level robot under the same gains and options moves as its base-level model
        does (the wheel rates, ~r/2 metres per radian, would otherwise look cheap to the
        minimum-norm solution and its manipulability, ~0.05 of the base level's for the
        Pioneer, would sit below the base-level thresholds of the singularity damping)."""
        r, b = self._r, self._b
        return ([[1.0 / (self._sL * r), -b / (self._sL * r)],
                 [1.0 / (self._sR * r), b / (self._sR * r)]], ("v", "phidot"))

    def description(self) -> str:
        return (f"DifferentialDriveWheelBase(wheel_radius={self._r:g} m, track={self._track:g} m, "
                f"reference_offset={self._d:g} m, wheel_signs=({self._sL:+g}, {self._sR:+g}))")


class VelocityBasisBase(WheeledBase):
    """A base with its actuator velocities in another basis: η_b = N η̃_b, N constant and
    invertible. Same coordinates and constraints; S̃_b = S_b N, Ṡ̃_b(q, η̃) = Ṡ_b(q, N η̃) N.
    (The model a task-space law runs on when the robot's base declares a
    ``ControlVelocityBasis``.)"""

    def __init__(self, base: WheeledBase, N: npt.ArrayLike, names: Sequence[str]) -> None:
        import numpy as np

        N = np.array(N, dtype=float)
        m = base.num_actuators()
        if N.shape != (m, m) or not np.all(np.isfinite(N)) or \
                abs(np.linalg.det(N)) < 1e-12 * max(1.0, np.max(np.abs(N))) ** m:
            raise ValueError(f"VelocityBasisBase: N must be an invertible {m} x {m} matrix; "
                             f"got {N.tolist()}")
        if len(tuple(names)) != m:
            raise ValueError(f"VelocityBasisBase: {m} names needed; got {names!r}")
        self._base = base
        self._N = N.tolist()
        self._Ninv = np.linalg.inv(N).tolist()
        self._names = tuple(names)

    @property
    def base(self) -> WheeledBase:
        return self._base

    def ToBasis(self, eta_b: Sequence[Scalar]) -> list[Scalar]:
        """η̃_b = N⁻¹ η_b (any scalar kind)."""
        return [sum((c * e for c, e in zip(row, eta_b)), 0.0) for row in self._Ninv]

    def FromBasis(self, eta_tilde: Sequence[Scalar]) -> list[Scalar]:
        """η_b = N η̃_b (any scalar kind)."""
        return [sum((c * e for c, e in zip(row, eta_tilde)), 0.0) for row in self._N]

    def num_positions(self) -> int:
        return self._base.num_positions()

    def num_chain_positions(self) -> int:
        return self._base.num_chain_positions()

    def num_constraints(self) -> int:
        return self._base.num_constraints()

    def constraint_names(self) -> tuple[str, ...]:
        return self._base.constraint_names()

    def extra_position_names(self) -> tuple[str, ...]:
        return self._base.extra_position_names()

    def extra_position_ranges(self) -> tuple[float, ...]:
        return self._base.extra_position_ranges()

    def extra_position_limits(self) -> tuple[tuple[float, float], ...]:
        return self._base.extra_position_limits()

    def extra_position_units(self) -> tuple[str, ...]:
        return self._base.extra_position_units()

    def pose_indices(self) -> tuple[int, int, int]:
        return self._base.pose_indices()

    def joint_kinds(self) -> tuple[str, ...]:
        return self._base.joint_kinds()

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return self._names

    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        return self._base.CalcA(q_b, sin, cos)

    def _Times(self, rows):
        N = self._N
        return [[sum((row[k] * N[k][j] for k in range(len(N))
                      if not (isinstance(row[k], float) and row[k] == 0.0)), 0.0)
                 for j in range(len(N))] for row in rows]

    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        return self._Times(self._base.CalcS(q_b, sin, cos))

    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        return self._Times(self._base.CalcSdot(q_b, self.FromBasis(eta_b), sin, cos))

    def description(self) -> str:
        return f"VelocityBasisBase({self._base.description()}, {list(self._names)})"


def ActuatedJointsInputMatrix(model: MobileManipulatorModel) -> list[list[float]]:
    """E (n × m) of eq. 7 for a model whose every actuator drives one coordinate of q: τ_j is
    the generalized force on the coordinate that η_j is the rate of (a wheel-level base's wheel
    joints, the arm's joints), so ``E τ`` puts the wheel motor torques on the wheel angles and the
    arm torques on the arm joints, and nothing on the base's pose (x, y, φ): the floor moves the
    base, through the constraint forces A λ.

    The coordinate of η_j is the row of S(q) that is the unit row e_j at every q (checked at a
    sample q); a model where some η_j has no such row (a base-level differential drive's v)
    raises ValueError."""
    import numpy as np

    n, m = model.num_positions(), model.num_actuators()
    samples = [np.full(n, 0.3), np.linspace(-2.0, 2.0, n)]
    S = [np.asarray(model.CalcS(q), dtype=float) for q in samples]
    E = [[0.0] * m for _ in range(n)]
    for j in range(m):
        unit = np.zeros(m)
        unit[j] = 1.0
        rows = [i for i in range(n) if all(np.array_equal(Si[i], unit) for Si in S)]
        if len(rows) != 1:
            raise ValueError(
                f"actuator velocity {model.actuator_velocity_names()[j]!r} of {model.name!r} is "
                "not the rate of one coordinate of q, so no joint carries its torque; the "
                "actuated-joints input matrix needs a wheel-level base (E = S is the base-level "
                "choice)")
        E[rows[0]][j] = 1.0
    return E
