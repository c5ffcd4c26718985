"""Dense convex QP solvers for the whole-body controller, behind one small interface.

The problem, with x the decision variables (n_x), bounds on x and rows of A:

    minimize ½ xᵀ H x + fᵀ x   subject to   lb ≤ x ≤ ub,   bl ≤ A x ≤ bu

(a row with bl = bu is an equality). Every solver here is built once for the problem's shape
and solves a new instance per call, warm-started from the previous one. The bounds live in the
solver (``lb``, ``ub``, ``bl``, ``bu``: arrays the caller writes in place, as DAQP reads them,
so that nothing is copied per solve); ``Solve(H, f, A)`` solves with them:

- ``"daqp"`` (the default): DAQP, a dual active-set solver for small dense QPs (PyPI ``daqp``),
  through its reusable workspace (``daqp.Model``: no allocation per solve; the working set of
  the last solve is the next one's start). An active-set solver returns the exact solution of
  the optimality conditions of its final active set, to round-off: with no inequality active the
  controller's QP gives the analytic law's command to ~1e-12 (relative), where an operator
  splitting method stops at its tolerance (OSQP ~1e-3 to 1e-6).
- ``"osqp"`` and ``"clarabel"``: the solvers that ship with Drake, through
  ``MathematicalProgram`` (the program built once, its costs and constraints updated in place by
  ``UpdateCoefficients``, the last solution as the initial guess). Kept for comparison:
  ``benchmarks/bench_qp.py`` measures all three on the same problems.

Each ``Solve`` returns a :class:`QpSolution`: x, the multipliers' pattern (which bounds and rows
are active), the status and the solver's time. A solver that fails is reported in ``status``;
the controller decides what to do (never a NaN: x is then None).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

__all__ = ["QP_SOLVERS", "QpSolution", "MakeQpSolver"]

#: The solvers by name.
QP_SOLVERS = ("daqp", "osqp", "clarabel")


@dataclass
class QpSolution:
    """One solve: ``x`` (None if the solver failed), ``active_bounds`` (n_x bools: a bound of x
    holds with a non-zero multiplier), ``active_rows`` (rows of A likewise), ``status``
    ("solved" or the solver's failure), ``iterations`` and ``solve_time`` [s] (the wall time of
    the solver call, set-up of the instance included)."""

    x: np.ndarray | None
    active_bounds: np.ndarray
    active_rows: np.ndarray
    status: str
    iterations: int
    solve_time: float


class _Bounds:
    """The bounds of x (``lb``, ``ub``: the first n_x entries) and of A's rows (``bl``, ``bu``)
    as views into one lower and one upper array, DAQP's layout."""

    def __init__(self, num_variables: int, num_rows: int) -> None:
        n = num_variables
        self._n = n
        self.lower = np.full(n + num_rows, -np.inf)
        self.upper = np.full(n + num_rows, np.inf)
        self.lb, self.bl = self.lower[:n], self.lower[n:]
        self.ub, self.bu = self.upper[:n], self.upper[n:]


class _Daqp(_Bounds):
    """DAQP through its reusable workspace."""

    name = "daqp"

    def __init__(self, num_variables: int, num_rows: int, equality_rows: np.ndarray) -> None:
        import daqp

        super().__init__(num_variables, num_rows)
        self._daqp = daqp
        self._model = None
        self._sense = np.zeros(num_variables + num_rows, dtype=np.int32)
        self._sense[num_variables + np.flatnonzero(equality_rows)] = 5  # equalities

    def Solve(self, H: np.ndarray, f: np.ndarray, A: np.ndarray) -> QpSolution:
        n = self._n
        start = time.perf_counter()
        if self._model is None:
            self._model = self._daqp.Model()
            self._model.setup(H, f, A, self.upper, self.lower, self._sense)
        else:
            self._model.update(H=H, f=f, A=A, bupper=self.upper, blower=self.lower)
        x, _, exitflag, info = self._model.solve()
        elapsed = time.perf_counter() - start
        if exitflag != 1 or not np.isfinite(x).all():
            self._model = None  # start afresh next time
            return QpSolution(None, np.zeros(n, bool), np.zeros(len(self.bl), bool),
                              f"daqp exit flag {exitflag}", int(info["iterations"]), elapsed)
        active = info["lam"] != 0.0
        return QpSolution(x, active[:n], active[n:], "solved", int(info["iterations"]),
                          elapsed)


class _MathematicalProgram(_Bounds):
    """OSQP or Clarabel through Drake's MathematicalProgram, built once and updated."""

    def __init__(self, name: str, num_variables: int, num_rows: int,
                 equality_rows: np.ndarray) -> None:
        from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver

        super().__init__(num_variables, num_rows)
        self.name = name
        self._solver = OsqpSolver() if name == "osqp" else ClarabelSolver()
        if not self._solver.available():
            raise ValueError(f"the QP solver {name!r} is not available in this drake")
        prog = MathematicalProgram()
        self._x = prog.NewContinuousVariables(num_variables, "x")
        n = num_variables
        self._cost = prog.AddQuadraticCost(np.eye(n), np.zeros(n), self._x, is_convex=True)
        self._bounds = prog.AddBoundingBoxConstraint(-np.inf, np.inf, self._x)
        self._rows = prog.AddLinearConstraint(np.zeros((num_rows, n)), np.full(num_rows, -np.inf),
                                              np.full(num_rows, np.inf), self._x)
        self._prog = prog
        self._guess = np.zeros(n)
        self._n = n

    def Solve(self, H: np.ndarray, f: np.ndarray, A: np.ndarray) -> QpSolution:
        lb, ub, bl, bu = self.lb, self.ub, self.bl, self.bu
        start = time.perf_counter()
        self._cost.evaluator().UpdateCoefficients(H, f, 0.0, is_convex=True)
        self._bounds.evaluator().UpdateLowerBound(lb)
        self._bounds.evaluator().UpdateUpperBound(ub)
        self._rows.evaluator().UpdateCoefficients(A, bl, bu)
        result = self._solver.Solve(self._prog, self._guess, None)
        elapsed = time.perf_counter() - start
        rows = len(bl)
        if not result.is_success():
            return QpSolution(None, np.zeros(self._n, bool), np.zeros(rows, bool),
                              f"{self.name}: {result.get_solution_result()}", 0, elapsed)
        x = result.GetSolution(self._x)
        self._guess = x
        # Active where the constraint holds within a small tolerance of its bound (this
        # interface gives no multipliers uniformly).
        tol = 1e-7
        Ax = A @ x
        scale_x = 1.0 + np.abs(x)
        scale_r = 1.0 + np.abs(Ax)
        active_bounds = (np.abs(x - lb) <= tol * scale_x) | (np.abs(x - ub) <= tol * scale_x)
        active_rows = (np.abs(Ax - bl) <= tol * scale_r) | (np.abs(Ax - bu) <= tol * scale_r)
        return QpSolution(x, active_bounds, active_rows, "solved", 0, elapsed)


def MakeQpSolver(name: str, num_variables: int, num_rows: int,
                 equality_rows: np.ndarray) -> _Daqp | _MathematicalProgram:
    """A solver of :data:`QP_SOLVERS` for problems of this shape (``equality_rows``: a bool per
    row of A, True where bl = bu always)."""
    if name not in QP_SOLVERS:
        raise ValueError(f"unknown QP solver {name!r}; expected one of {list(QP_SOLVERS)}")
    equality_rows = np.asarray(equality_rows, dtype=bool)
    if name == "daqp":
        return _Daqp(num_variables, num_rows, equality_rows)
    return _MathematicalProgram(name, num_variables, num_rows, equality_rows)
