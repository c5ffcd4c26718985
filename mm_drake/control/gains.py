"""The gains of eq. 10, r̃̈ + K_d r̃̇ + K_p r̃ = 0: validation and the eigenvalues they prescribe."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = ["FreeErrorResponse", "PredictedTaskEigenvalues", "ValidateGain"]


def ValidateGain(name: str, K: npt.ArrayLike, p: int) -> np.ndarray:
    """A p × p symmetric positive-definite gain from a scalar, a p-vector (the diagonal) or a
    p × p matrix.

    Raises:
        ValueError: a non-numeric, non-finite or wrongly shaped gain; a matrix that is not
            symmetric (to 1e-12 relative); or one whose eigenvalues are not all > 0 (the message
            lists them: eq. 10's error dynamics are stable only for K_p, K_d ≻ 0).
    """
    try:
        K = np.array(K, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a number, a vector of {p} numbers or a {p} x {p} matrix; got {K!r}"
        ) from None
    if K.ndim == 0:
        K = float(K) * np.eye(p)
    elif K.ndim == 1 and K.shape[0] == p:
        K = np.diag(K)
    elif K.shape != (p, p):
        raise ValueError(
            f"{name} must be a scalar, a vector of p = {p} entries (the diagonal) or a {p} x {p} "
            f"matrix (p task coordinates); got shape {K.shape}"
        )
    if not np.all(np.isfinite(K)):
        raise ValueError(f"{name} must be finite; got {K.tolist()}")
    scale = max(1.0, float(np.max(np.abs(K))))
    asymmetry = float(np.max(np.abs(K - K.T)))
    if asymmetry > 1e-12 * scale:
        raise ValueError(
            f"{name} must be symmetric (eq. 10 with a symmetric positive-definite gain); got "
            f"{K.tolist()}, whose largest |K - K^T| entry is {asymmetry:.3g}"
        )
    eigenvalues = np.linalg.eigvalsh(0.5 * (K + K.T))
    if not np.all(eigenvalues > 0.0):
        raise ValueError(
            f"{name} must be positive definite (all eigenvalues > 0, so that the error dynamics "
            f"r̃̈ + K_d r̃̇ + K_p r̃ = 0 are asymptotically stable); its eigenvalues are "
            f"{eigenvalues.tolist()}"
        )
    K = 0.5 * (K + K.T)
    K.flags.writeable = False
    return K


def PredictedTaskEigenvalues(Kp: npt.ArrayLike, Kd: npt.ArrayLike) -> np.ndarray:
    """The 2p eigenvalues of eq. 10's error dynamics, those of ``[[0, I], [−K_p, −K_d]]``
    (for diagonal gains the roots of ``s² + k_d s + k_p`` per coordinate), sorted."""
    Kp = np.atleast_2d(np.asarray(Kp, dtype=float))
    Kd = np.atleast_2d(np.asarray(Kd, dtype=float))
    p = Kp.shape[0]
    companion = np.block([[np.zeros((p, p)), np.eye(p)], [-Kp, -Kd]])
    return np.sort_complex(np.linalg.eigvals(companion))


def FreeErrorResponse(t: npt.ArrayLike, e0: float, ed0: float, kp: float,
                      kd: float) -> np.ndarray:
    """e(t) solving eq. 10 for one coordinate, ë + k_d ė + k_p e = 0, from e(0) = e0,
    ė(0) = ed0, in closed form for any damping ratio: with a = k_d/2 and the discriminant
    a² − k_p, e = exp(−a t) (e0 C(t) + (ed0 + a e0) S(t)), (C, S) = (cos ωt, sin(ωt)/ω)
    under-damped, (cosh ωt, sinh(ωt)/ω) over-damped and (1, t) where the discriminant is zero
    to round-off (|a² − k_p| <= 1e-12 max(k_p, a²): there the other two forms lose every
    digit). Also the impulse response of 1/(λ² + k_d λ + k_p), with (e0, ed0) = (0, 1)."""
    import math

    t = np.asarray(t, dtype=float)
    a = 0.5 * kd
    disc = a * a - kp
    if abs(disc) <= 1e-12 * max(kp, a * a):
        C, S = np.ones_like(t), t
    elif disc < 0.0:
        w = math.sqrt(-disc)
        C, S = np.cos(w * t), np.sin(w * t) / w
    else:
        w = math.sqrt(disc)
        # exp(−a t) cosh(w t) with w < a, written with exponentials that cannot overflow.
        slow, fast = np.exp((w - a) * t), np.exp(-(w + a) * t)
        return e0 * 0.5 * (slow + fast) + (ed0 + a * e0) * 0.5 * (slow - fast) / w
    return np.exp(-a * t) * (e0 * C + (ed0 + a * e0) * S)
