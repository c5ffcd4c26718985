"""Wheeled bases as the first joints of a serial chain, carrying nonholonomic constraints.

A base model owns the chain's first ``num_positions()`` coordinates q_b, of which three are the
base's planar pose (x, y, φ) in the world. It gives (paper, Section 2):

- ``A_b(q_b)`` (n_b x k): the k kinematic constraints ``A_b(q_b)^T q̇_b = 0``;
- ``S_b(q_b)`` (n_b x m_b, m_b = n_b - k): the configuration kinematic model
  ``q̇_b = S_b(q_b) η_b`` (eq. 2), whose columns span the null space of the constraints (eq. 3);
- ``Ṡ_b(q_b, η_b)``, the time derivative of S_b along q̇_b = S_b η_b;
- the names of the actuator velocities η_b.

The chain code never looks inside a base: a new kind of base is a new subclass.
Every method works on Python scalars of any type (float, AutoDiffXd, Expression); ``sin`` and
``cos`` are passed in by the caller for the scalar type at hand.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from mm_drake.kinematics.chain import PRISMATIC, REVOLUTE

if TYPE_CHECKING:
    from mm_drake.kinematics.scalar import Scalar

__all__ = ["WheeledBase", "DifferentialDriveBase", "OmnidirectionalBase", "CarLikeBase"]


def _RealParameter(name: str, value: object, expected: str) -> float:
    """``value`` as a float if it is a finite real number: a Python or numpy int or float
    (``numbers.Real``), not a bool, a string, NaN or inf; else a ValueError saying ``expected``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be {expected}; got {value!r} ({type(value).__name__})")
    result = float(value)
    if not math.isfinite(result):
        raise ValueError(f"{name} must be {expected}; got {value!r}")
    return result


class WheeledBase(ABC):
    """Abstract wheeled base: k nonholonomic constraints on the first n_b chain coordinates."""

    @abstractmethod
    def num_positions(self) -> int:
        """n_b: how many chain coordinates belong to the base."""

    @abstractmethod
    def num_constraints(self) -> int:
        """k: how many kinematic constraints the wheels impose."""

    def constraint_names(self) -> tuple[str, ...]:
        """Names of the k constraint forces λ (the columns of A(q)), in order."""
        return tuple(f"constraint_{i}" for i in range(self.num_constraints()))

    def num_actuators(self) -> int:
        """m_b = n_b - k: how many actuator velocities drive the base."""
        return self.num_positions() - self.num_constraints()

    def num_chain_positions(self) -> int:
        """How many of the base's coordinates are joints of the chain (the first ones of q_b;
        3 for the planar pose). The others (e.g. a car's steering angle) move no frame of the
        chain; the model appends them at the end of q."""
        return self.num_positions()

    def extra_position_names(self) -> tuple[str, ...]:
        """Names of the base's coordinates that are not chain joints."""
        return ()

    def extra_position_ranges(self) -> tuple[float, ...]:
        """Half-widths of the ranges to sample those coordinates in (for the model's checks)."""
        return ()

    def extra_position_limits(self) -> tuple[tuple[float, float], ...]:
        """(lower, upper) limits of those coordinates (e.g. a car's steering stops); default
        unbounded. The kinematic model q̇ = S(q) η does not stop a coordinate at its limit: a
        simulation or controller reports or avoids a violation (see
        ``MobileManipulatorModel.position_limits`` and ``CheckPositionLimits``)."""
        return tuple((-math.inf, math.inf) for _ in self.extra_position_names())

    def extra_position_units(self) -> tuple[str, ...]:
        """SI units of those coordinates (``"rad"`` or ``"m"``); by default angles, as a
        steering angle is: override for a coordinate that is a length."""
        return ("rad",) * len(self.extra_position_names())

    @abstractmethod
    def pose_indices(self) -> tuple[int, int, int]:
        """Indices in q_b of the base's planar pose (x, y, φ) in the world."""

    @abstractmethod
    def joint_kinds(self) -> tuple[str, ...]:
        """The joint kind each base coordinate must have in the chain (checked by the model)."""

    @abstractmethod
    def actuator_velocity_names(self) -> tuple[str, ...]:
        """Names of η_b, in order."""

    @abstractmethod
    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        """A_b(q_b) as n_b rows of k entries (eq. 12 for the unicycle)."""

    @abstractmethod
    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        """S_b(q_b) as n_b rows of m_b entries (eq. 2)."""

    @abstractmethod
    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        """Ṡ_b = d/dt S_b(q_b) along q̇_b = S_b η_b, as n_b rows of m_b entries."""

    def ControlVelocityBasis(self) -> tuple[list[list[float]], tuple[str, ...]] | None:
        """None, or (N_b, names): the actuator velocities a controller's redundancy resolution
        measures the base's motion in, η_b = N_b η̃_b (N_b constant and invertible, m_b × m_b
        rows; ``names`` of η̃_b). None: η_b itself. A wheel-level base says (v, φ̇), so that
        the control law's minimum-norm solutions, manipulability and thresholds are the
        base-level model's (see ``mm_drake.kinematics.wheel_base``)."""
        return None

    def description(self) -> str:
        return type(self).__name__


class DifferentialDriveBase(WheeledBase):
    """A differential-drive (unicycle) base: q_b = (x, y, φ), η_b = (v, φ̇).

    (x, y) is the chain's reference point on the base, ``reference_offset`` metres ahead of the
    midpoint of the driven wheels' axle along the heading (0 for the paper's robot, where the
    reference point is the axle midpoint). The wheels do not slip sideways:
    ``ẋ sin φ - ẏ cos φ + offset·φ̇ = 0``, i.e. A_b = [sin φ, -cos φ, offset]^T (eq. 12 with
    offset 0), and

        S_b = [[cos φ, -offset·sin φ],
               [sin φ,  offset·cos φ],
               [0,      1           ]].

    v is the forward speed of the axle midpoint, φ̇ the turning rate.
    """

    def __init__(self, reference_offset: float = 0.0) -> None:
        self._offset = _RealParameter("reference_offset", reference_offset,
                                      "a finite distance in m (a real number)")

    @property
    def reference_offset(self) -> float:
        return self._offset

    def num_positions(self) -> int:
        return 3

    def num_constraints(self) -> int:
        return 1

    def constraint_names(self) -> tuple[str, ...]:
        return ("lateral",)

    def pose_indices(self) -> tuple[int, int, int]:
        return (0, 1, 2)

    def joint_kinds(self) -> tuple[str, ...]:
        return (PRISMATIC, PRISMATIC, REVOLUTE)

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return ("v", "phidot")

    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        return [[sin(phi)], [-cos(phi)], [self._offset]]

    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        s, c = sin(phi), cos(phi)
        d = self._offset
        if d == 0.0:
            return [[c, 0.0], [s, 0.0], [0.0, 1.0]]
        return [[c, -d * s], [s, d * c], [0.0, 1.0]]

    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi = q_b[2]
        s, c = sin(phi), cos(phi)
        phidot = eta_b[1]
        d = self._offset
        if d == 0.0:
            return [[-s * phidot, 0.0], [c * phidot, 0.0], [0.0, 0.0]]
        return [[-s * phidot, -d * c * phidot], [c * phidot, -d * s * phidot], [0.0, 0.0]]

    def description(self) -> str:
        return f"DifferentialDriveBase(reference_offset={self._offset:g} m)"


class OmnidirectionalBase(WheeledBase):
    """An omnidirectional (e.g. mecanum) base: no constraint, η_b = body-frame (v_x, v_y, φ̇).

    k = 0, so A_b is n_b x 0 and S_b is the rotation from the base's frame to the world:
    ``S_b = [[cos φ, -sin φ, 0], [sin φ, cos φ, 0], [0, 0, 1]]``.
    """

    def num_positions(self) -> int:
        return 3

    def num_constraints(self) -> int:
        return 0

    def constraint_names(self) -> tuple[str, ...]:
        return ()

    def pose_indices(self) -> tuple[int, int, int]:
        return (0, 1, 2)

    def joint_kinds(self) -> tuple[str, ...]:
        return (PRISMATIC, PRISMATIC, REVOLUTE)

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return ("vx_B", "vy_B", "phidot")

    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        return [[], [], []]

    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        s, c = sin(q_b[2]), cos(q_b[2])
        return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]

    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        s, c = sin(q_b[2]), cos(q_b[2])
        w = eta_b[2]
        return [[-s * w, -c * w, 0.0], [c * w, -s * w, 0.0], [0.0, 0.0, 0.0]]


class CarLikeBase(WheeledBase):
    """A car-like (kinematic bicycle) base: q_b = (x, y, φ, δ), η_b = (v, δ̇).

    (x, y) is the midpoint of the rear axle, φ the heading, δ the steering angle of the
    (virtual, central) front wheel at ``wheelbase`` L ahead. δ moves no frame of the chain, so
    it is not a chain joint: the model appends it at the end of q. Two constraints: neither
    axle slips sideways,

        ẋ sin φ - ẏ cos φ = 0,    ẋ sin(φ+δ) - ẏ cos(φ+δ) - L cos δ · φ̇ = 0,

    and S_b = [[cos φ, 0], [sin φ, 0], [tan δ / L, 0], [0, 1]] (v the rear axle's speed).

    Steering limit. The steering stops at |δ| <= ``max_steering`` (rad, 0 < max_steering < π/2;
    default 0.6 rad ≈ 34°, a typical car's). S_b is singular at δ = ±π/2 (the front wheel across
    the car), which the limit keeps out. The limit is

    - the range the model's checks sample δ in (:meth:`extra_position_ranges`), and
    - the steering coordinate's (lower, upper) limit (:meth:`extra_position_limits`), which
      ``MobileManipulatorModel.position_limits`` reports for q and
      ``MobileManipulatorModel.CheckPositionLimits`` enforces on a given q (an initial
      condition, a logged trajectory).

    The kinematics q̇ = S_b η do not stop δ at the limit (δ̇ is an input): a controller must keep
    δ inside, and a plant or a log can report where it left.
    """

    def __init__(self, wheelbase: float, max_steering: float = 0.6) -> None:
        self._L = _RealParameter("wheelbase", wheelbase, "a positive finite number (m)")
        if self._L <= 0.0:
            raise ValueError(f"wheelbase must be a positive finite number (m); got {wheelbase!r}")
        self._max_steering = _RealParameter("max_steering", max_steering,
                                            "a steering limit in rad, 0 < max_steering < π/2")
        if not 0.0 < self._max_steering < math.pi / 2:
            raise ValueError(
                f"max_steering must be a steering limit in rad, 0 < max_steering < π/2 (S_b is "
                f"singular at ±π/2); got {max_steering!r}"
            )

    @property
    def wheelbase(self) -> float:
        return self._L

    @property
    def max_steering(self) -> float:
        """The steering limit: |δ| <= max_steering (rad)."""
        return self._max_steering

    def num_positions(self) -> int:
        return 4

    def num_chain_positions(self) -> int:
        return 3

    def num_constraints(self) -> int:
        return 2

    def constraint_names(self) -> tuple[str, ...]:
        return ("rear_lateral", "front_lateral")

    def pose_indices(self) -> tuple[int, int, int]:
        return (0, 1, 2)

    def joint_kinds(self) -> tuple[str, ...]:
        return (PRISMATIC, PRISMATIC, REVOLUTE)

    def extra_position_names(self) -> tuple[str, ...]:
        return ("delta",)

    def extra_position_ranges(self) -> tuple[float, ...]:
        return (self._max_steering,)

    def extra_position_limits(self) -> tuple[tuple[float, float], ...]:
        return ((-self._max_steering, self._max_steering),)

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return ("v", "deltadot")

    def CalcA(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi, delta = q_b[2], q_b[3]
        return [[sin(phi), sin(phi + delta)], [-cos(phi), -cos(phi + delta)],
                [0.0, -self._L * cos(delta)], [0.0, 0.0]]

    def CalcS(self, q_b: Sequence[Scalar], sin: Callable[[Scalar], Scalar],
              cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi, delta = q_b[2], q_b[3]
        return [[cos(phi), 0.0], [sin(phi), 0.0], [sin(delta) / (cos(delta) * self._L), 0.0],
                [0.0, 1.0]]

    def CalcSdot(self, q_b: Sequence[Scalar], eta_b: Sequence[Scalar],
                 sin: Callable[[Scalar], Scalar],
                 cos: Callable[[Scalar], Scalar]) -> list[list[Scalar]]:
        phi, delta = q_b[2], q_b[3]
        v, delta_dot = eta_b[0], eta_b[1]
        cd = cos(delta)
        phi_dot = v * sin(delta) / (cd * self._L)
        return [[-sin(phi) * phi_dot, 0.0], [cos(phi) * phi_dot, 0.0],
                [delta_dot / (cd * cd * self._L), 0.0], [0.0, 0.0]]

    def description(self) -> str:
        return f"CarLikeBase(wheelbase={self._L:g} m, max_steering={self._max_steering:g} rad)"
