"""The base class of the desired trajectories, :class:`DesiredTrajectory` (Drake's
``Trajectory`` interface, the span, holding the end values, derivative orders: see
:mod:`mm_drake.trajectories`), and the checks of the arguments every trajectory takes: errors
name the owner, the argument and what is expected."""

from __future__ import annotations

import math

import numpy as np
from pydrake.trajectories import Trajectory

from mm_drake.validation import FiniteVector, Positive

__all__ = ["TIME_TOLERANCE", "CheckedTime", "DesiredTrajectory", "EndTime", "FormatNumber",
           "TrajectoryVector"]

#: Relative tolerance on a span's ends: a time within it of an end counts as the end (see
#: :mod:`mm_drake.trajectories`).
TIME_TOLERANCE = 1e-12


# --------------------------------------------------------------------------------------------
# Validation at the boundary: errors name the owner, the argument and what is expected.


def TrajectoryVector(owner: str, name: str, value: object, size: int | None = None) -> np.ndarray:
    """A finite, read-only 1-D float array; a scalar is a 1-vector and a (p, 1) column is
    flattened.

    Raises:
        ValueError: ``value`` is not finite, or not of ``size`` entries, naming ``owner`` and
            ``name``.
    """
    v = FiniteVector(name, value, size, owner=owner, column=True)
    v.flags.writeable = False
    return v


def EndTime(owner: str, t0: float, duration: float | None) -> float:
    """The end of a span that starts at ``t0``: ``t0 + duration``, or ``inf`` for
    ``duration=None`` (no end).

    Raises:
        ValueError: ``duration`` is not a positive number, naming ``owner``.
    """
    if duration is None:
        return math.inf
    return t0 + Positive("duration", duration, "s", owner=owner)


def _Flag(owner, name, value):
    """A boolean option: True or False (numpy's too), not a string or a number that would read
    as one (``hold="false"`` is True to Python)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{owner}: {name} must be True or False; got {value!r}")
    return bool(value)


def FormatNumber(x: float) -> str:
    """A number as a trajectory's description shows it (12 significant digits)."""
    return f"{x:.12g}"


# --------------------------------------------------------------------------------------------
# Base class.


def CheckedTime(owner: str, t: object) -> float:
    """``t`` as a float; a ValueError naming ``owner`` for what is not a real number or is NaN
    (a trajectory's time argument)."""
    try:
        t = float(t)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: time must be a real number (s); got {t!r}") from None
    if math.isnan(t):
        raise ValueError(f"{owner}: time t = nan is not a number")
    return t


class DesiredTrajectory(Trajectory):
    """A desired task posture ``r_d(t)`` (p × 1), a Python subclass of Drake's ``Trajectory``.

    Besides Drake's interface (``value``, ``EvalDerivative``, ``MakeDerivative``, ``rows``,
    ``cols``, ``start_time``, ``end_time``, ``Clone``; implemented through pydrake's overridable
    ``do_*``/``Do*`` methods) it has ``_eval3(t)``, the closed-form ``(r_d, ṙ_d, r̈_d)`` that
    :func:`~mm_drake.trajectories.EvalDesired` uses without a round trip through C++.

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
        """``(r_d, ṙ_d, r̈_d)`` at time t as three 1-D float arrays; see
        :func:`~mm_drake.trajectories.EvalDesired`."""
        try:
            inside = self._start <= t <= self._end and not self._order
        except TypeError:  # not a number: _Resolve names it
            inside = False
        if inside:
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
        fast path: no arrays); the same values and checks as
        :func:`~mm_drake.trajectories.EvalDesired`."""
        try:
            inside = self._start <= t <= self._end and not self._order
        except TypeError:  # not a number: the checked path names it
            inside = False
        a, b, c = self._Eval3Inside(t) if inside else self._eval3(t)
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
        t = CheckedTime(repr(self), t)
        start, end = self._start, self._end
        if start <= t <= end:
            return t, False
        tolerance = TIME_TOLERANCE * max(1.0, abs(t))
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
