"""Small dense linear algebra on lists of scalars of any kind (float, AutoDiffXd, Expression,
the tracing scalar, Dual): the one implementation that the equations, their generated float code
and their AutoDiffXd versions share.

Matrices are lists of rows. Exact constant zeros (Python floats equal to 0.0) are skipped, so
that structural zeros of a model cost nothing in generated code. Decisions on values go through
:func:`~mm_drake.kinematics.scalar.Require`: a failed check raises the error class given, with
the message given and the offending value.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.kinematics.scalar import Require

if TYPE_CHECKING:
    from mm_drake.kinematics.scalar import Scalar

__all__ = [
    "NotPositiveDefiniteError",
    "PIVOT_RTOL",
    "Adjugate",
    "Det",
    "Dot",
    "FactorLDLT",
    "GramRootDeterminant",
    "MatMul",
    "MatVec",
    "SolveLDLT",
    "SolveSPD",
    "Transpose",
    "TransposeTimes",
]

#: An LDLᵀ pivot at most this fraction of the matrix's trace means the matrix is not
#: (numerically) positive definite: about 1/cond at which double precision gives nothing.
PIVOT_RTOL = 1e-13


class NotPositiveDefiniteError(ValueError):
    """A matrix that must be symmetric positive definite has a non-positive LDLᵀ pivot."""


def _IsZero(x) -> bool:
    return isinstance(x, float) and x == 0.0


def Dot(a: Sequence[Scalar], b: Sequence[Scalar]) -> Scalar:
    """Σ a_i b_i, skipping exact constant zeros."""
    total = 0.0
    for x, y in zip(a, b):
        if _IsZero(x) or _IsZero(y):
            continue
        term = x if (isinstance(y, float) and y == 1.0) else (
            y if (isinstance(x, float) and x == 1.0) else x * y)
        total = term if _IsZero(total) else total + term
    return total


def MatVec(A: Sequence[Sequence[Scalar]], v: Sequence[Scalar]) -> list[Scalar]:
    """A v (A a list of rows)."""
    return [Dot(row, v) for row in A]


def Transpose(A: Sequence[Sequence[Scalar]]) -> list[list[Scalar]]:
    return [list(col) for col in zip(*A)]


def MatMul(A: Sequence[Sequence[Scalar]], B: Sequence[Sequence[Scalar]]) -> list[list[Scalar]]:
    """A B (lists of rows)."""
    Bt = Transpose(B)
    return [[Dot(row, col) for col in Bt] for row in A]


def TransposeTimes(A: Sequence[Sequence[Scalar]],
                   B: Sequence[Sequence[Scalar]]) -> list[list[Scalar]]:
    """Aᵀ B without forming Aᵀ."""
    return MatMul(Transpose(A), B)


def FactorLDLT(M: Sequence[Sequence[Scalar]], error: type[Exception] = NotPositiveDefiniteError,
               what: str = "the matrix") -> tuple[list[list[Scalar]], list[Scalar]]:
    """LDLᵀ factors (L strictly lower, by rows; the reciprocals 1/d) of a symmetric positive
    definite M (only its upper triangle is read). A pivot d_j <= PIVOT_RTOL · tr(M) raises
    ``error`` naming ``what`` (relative to the trace, not to M_jj: a column negligible against
    the others, e.g. an input that acts with a factor 1e-17, is as singular as a dependent
    one)."""
    size = len(M)
    trace = 0.0
    for j in range(size):
        trace = trace + M[j][j]
    threshold = PIVOT_RTOL * trace
    L = [[0.0] * size for _ in range(size)]
    d = [0.0] * size
    inv = [0.0] * size
    for j in range(size):
        dj = M[j][j]
        for k in range(j):
            if not _IsZero(L[j][k]):
                dj = dj - L[j][k] * L[j][k] * d[k]
        Require(dj > threshold, error,
                f"{what} is not positive definite: LDLᵀ pivot {j} is not above "
                f"{PIVOT_RTOL:g} x its trace (pivot, threshold)", dj, threshold)
        d[j] = dj
        inv[j] = 1.0 / dj
        for i in range(j + 1, size):
            lij = M[j][i]
            for k in range(j):
                if not (_IsZero(L[i][k]) or _IsZero(L[j][k])):
                    lij = lij - L[i][k] * L[j][k] * d[k]
            L[i][j] = 0.0 if _IsZero(lij) else lij * inv[j]
    return L, inv


def SolveLDLT(factors: tuple[Sequence[Sequence[Scalar]], Sequence[Scalar]],
              r: Sequence[Scalar]) -> list[Scalar]:
    """x with (L D Lᵀ) x = r."""
    L, inv = factors
    size = len(r)
    y = [0.0] * size
    for i in range(size):
        yi = r[i]
        for k in range(i):
            if not _IsZero(L[i][k]):
                yi = yi - L[i][k] * y[k]
        y[i] = yi
    x = [0.0] * size
    for i in reversed(range(size)):
        xi = y[i] * inv[i]
        for k in range(i + 1, size):
            if not _IsZero(L[k][i]):
                xi = xi - L[k][i] * x[k]
        x[i] = xi
    return x


def SolveSPD(M: Sequence[Sequence[Scalar]], r: Sequence[Scalar],
             error: type[Exception] = NotPositiveDefiniteError,
             what: str = "the matrix") -> list[Scalar]:
    """x with M x = r for a symmetric positive definite M (unrolled LDLᵀ, no square roots)."""
    return SolveLDLT(FactorLDLT(M, error, what), r)


def Det(M: Sequence[Sequence[Scalar]]) -> Scalar:
    """det M of a small square matrix (closed forms up to 3 × 3, Laplace expansion with
    memoized minors above; no decision on values, so it is finite where M is singular)."""
    size = len(M)
    if size == 0:
        return 1.0
    if size == 1:
        return M[0][0]
    if size == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    if size == 3:
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
                - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
    memo = {}

    def Minor(row, cols):
        # det of rows row.. and the columns in the tuple cols.
        if len(cols) == 1:
            return M[row][cols[0]]
        key = (row, cols)
        if key in memo:
            return memo[key]
        total = 0.0
        for k, c in enumerate(cols):
            entry = M[row][c]
            if _IsZero(entry):
                continue
            term = entry * Minor(row + 1, cols[:k] + cols[k + 1:])
            total = term if (_IsZero(total) and k % 2 == 0) else (
                total + term if k % 2 == 0 else total - term)
        memo[key] = total
        return total

    return Minor(0, tuple(range(size)))


def GramRootDeterminant(B: np.ndarray) -> np.ndarray:
    """√det(B Bᵀ) of a float (…, p, m) array, for each matrix of the stack (0 where p > m):
    |∏ diag R| of the QR factorization Bᵀ = Q R.

    Equal to the square root of the Gram determinant, but accurate near a singularity: a
    determinant formed from B Bᵀ carries rounding of order ε‖B‖⁴, whose square root (~1e-8 ‖B‖²)
    would hide how close B is to losing rank, whereas R's diagonal, like B's singular values, is
    exact to about ε‖B‖ (Householder QR is backward stable). QR costs about a fifth of an SVD.
    """
    B = np.asarray(B, dtype=float)
    p, m = B.shape[-2], B.shape[-1]
    if p > m:
        return np.zeros(B.shape[:-2])
    R = np.linalg.qr(np.swapaxes(B, -1, -2), mode="r")
    return np.abs(np.prod(np.diagonal(R, axis1=-2, axis2=-1), axis=-1))


def Adjugate(M: Sequence[Sequence[Scalar]]) -> list[list[Scalar]]:
    """adj(M) (lists of rows) by cofactors, finite where M is singular: adj(M) M = det(M) I."""
    size = len(M)
    if size == 1:
        return [[1.0]]
    if size == 2:
        return [[M[1][1], -M[0][1]], [-M[1][0], M[0][0]]]
    out = [[0.0] * size for _ in range(size)]
    for i in range(size):
        for j in range(size):
            minor = [row[:j] + row[j + 1:] for k, row in enumerate(M) if k != i]
            c = Det(minor)
            out[j][i] = c if (i + j) % 2 == 0 else -c
    return out
