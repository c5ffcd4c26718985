"""Checks of user input at the boundary, in one place: numbers and vectors, with errors that say
what was wrong and what was expected.

Every check raises ``ValueError`` whose message names the argument (and, where given, who asks:
``owner``), the value received and what is expected, with the unit. An unknown keyword argument
(a misspelt option) is an :class:`UnknownArgumentError`, a ``ValueError`` (and a ``TypeError``,
what Python raises for one) that lists the valid names and the close ones
(:func:`CheckKeywords`, :func:`CheckedKeywords` for a dataclass).
"""

from __future__ import annotations

import difflib
import functools
import math
import numbers
from collections.abc import Iterable

import numpy as np

__all__ = ["Boolean", "CheckKeywords", "CheckedKeywords", "FiniteArray", "FiniteVector",
           "NonNegative", "Positive", "RealNumber", "UnknownArgumentError"]


def _Prefix(owner: str) -> str:
    return f"{owner}: " if owner else ""


def Boolean(name: str, value: object, *, owner: str = "") -> bool:
    """``value`` as a bool: True or False (numpy's included), nothing else (not 0, 1 or
    ``"yes"``)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{_Prefix(owner)}{name} must be True or False; got {value!r}")
    return bool(value)


def RealNumber(name: str, value: object, unit: str = "", *, owner: str = "",
               minimum: float | None = None, maximum: float | None = None,
               strict: bool = False) -> float:
    """``value`` as a finite float (numpy scalars accepted; bool, strings, NaN, inf refused),
    optionally within [minimum, maximum] (open ends with ``strict``)."""
    what = f" ({unit})" if unit else ""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.generic)):
        raise ValueError(f"{_Prefix(owner)}{name} must be a real number{what}; got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{_Prefix(owner)}{name} must be a real number{what}; got {value!r}") from None
    except OverflowError:  # an int beyond the doubles
        raise ValueError(f"{_Prefix(owner)}{name} must be finite{what}; got {value!r}, beyond "
                         "the largest double") from None
    if not math.isfinite(x):
        raise ValueError(f"{_Prefix(owner)}{name} must be finite{what}; got {value!r}")
    low_bad = minimum is not None and (x <= minimum if strict else x < minimum)
    high_bad = maximum is not None and (x >= maximum if strict else x > maximum)
    if low_bad or high_bad:
        lo = "" if minimum is None else f"{'>' if strict else '>='} {minimum:g}"
        hi = "" if maximum is None else f"{'<' if strict else '<='} {maximum:g}"
        bounds = " and ".join(b for b in (lo, hi) if b)
        raise ValueError(f"{_Prefix(owner)}{name} must be {bounds}{what}; got {value!r}")
    return x


def Positive(name: str, value: object, unit: str = "", *, owner: str = "") -> float:
    """A finite number > 0."""
    return RealNumber(name, value, unit, owner=owner, minimum=0.0, strict=True)


def NonNegative(name: str, value: object, unit: str = "", *, owner: str = "") -> float:
    """A finite number >= 0."""
    return RealNumber(name, value, unit, owner=owner, minimum=0.0)


def FiniteVector(name: str, value: object, size: int | None = None,
                 names: Iterable[str] | None = None, *, owner: str = "",
                 column: bool = False) -> np.ndarray:
    """``value`` as a 1-D float array of finite numbers: of ``size`` entries if given, else of at
    least one (``names`` of the entries for the message). With ``column``, a scalar is a
    1-vector and a (k, 1) column is flattened."""
    what = f" {list(names)}" if names is not None else ""
    count = f"{size} " if size is not None else ""
    if _NotNumbers(value):
        raise ValueError(f"{_Prefix(owner)}{name} must be a vector of {count}real numbers{what} "
                         f"(not booleans or strings); got {value!r}")
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{_Prefix(owner)}{name} must be a vector of {count}real numbers{what}; "
                         f"got {value!r}") from None
    if column and x.ndim == 0:
        x = x.reshape(1)
    elif column and x.ndim == 2 and x.shape[1] == 1:
        x = x[:, 0].copy()
    if x.ndim != 1 or (size is not None and x.shape != (size,)):
        expected = f"({size},)" if size is not None else "(k,)"
        raise ValueError(f"{_Prefix(owner)}{name} must have shape {expected}{what}; got shape "
                         f"{x.shape}")
    if x.size == 0 and size is None:
        raise ValueError(f"{_Prefix(owner)}{name} must be a non-empty vector; got {value!r}")
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.isfinite(x)).tolist()
        raise ValueError(f"{_Prefix(owner)}{name} must be finite; entries {bad} of {x.tolist()} "
                         "are not")
    return x


def FiniteArray(name: str, value: object, *, owner: str = "", expected: str = "an array") -> (
        np.ndarray):
    """``value`` as a float array of any shape, every entry a finite real number (booleans,
    strings, NaN, inf refused); ``expected`` says what it should be in the message (e.g.
    ``"an (N, p) array"``). The caller checks the shape."""
    if _NotNumbers(value):
        raise ValueError(f"{_Prefix(owner)}{name} must be {expected} of real numbers (not "
                         f"booleans or strings); got {value!r}")
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{_Prefix(owner)}{name} must be {expected} of real numbers; got "
                         f"{value!r}") from None
    if not np.all(np.isfinite(x)):
        bad = [[int(k) for k in i] for i in np.argwhere(~np.isfinite(x))[:5]]
        raise ValueError(f"{_Prefix(owner)}{name} must be finite; the entries {bad} of "
                         f"{x.tolist()} are not")
    return x


def _NotNumbers(value: object) -> bool:
    """True if ``value`` (a number, a nested sequence or an array) holds a boolean, a string
    or bytes, which ``np.array(..., dtype=float)`` would quietly turn into numbers."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "bUS":
            return True
        return value.dtype.kind == "O" and any(_NotNumbers(v) for v in value.ravel())
    if isinstance(value, (bool, np.bool_, str, bytes)):
        return True
    if isinstance(value, (list, tuple)):
        return any(_NotNumbers(v) for v in value)
    return False


class UnknownArgumentError(ValueError, TypeError):
    """A keyword argument that is not one of the valid ones (a ``ValueError`` as every bad input
    here, and a ``TypeError`` as Python's own error for an unexpected keyword)."""


def CheckKeywords(owner: str, given: Iterable[str], known: Iterable[str]) -> None:
    """Raises :class:`UnknownArgumentError` if a name of ``given`` is not one of ``known``: the
    message names ``owner``, each unknown name with the close valid ones, and every valid
    name."""
    known = list(known)
    unknown = [name for name in given if name not in known]
    if not unknown:
        return
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(str(name), known, n=3, cutoff=0.7)
        hints.append(f"{name!r}" + (f" (did you mean {' or '.join(map(repr, close))}?)"
                                    if close else ""))
    raise UnknownArgumentError(f"{owner}: unknown argument{'s' if len(unknown) > 1 else ''} "
                               f"{', '.join(hints)}; the arguments are {known}")


def CheckedKeywords(cls: type) -> type:
    """A dataclass whose constructor refuses an unknown keyword with
    :class:`UnknownArgumentError` (:func:`CheckKeywords`, the dataclass's fields as the valid
    names) instead of Python's bare ``TypeError``; ``dataclasses.replace`` goes through it
    too. Apply it above ``@dataclass``."""
    import dataclasses

    init = cls.__init__
    names = [f.name for f in dataclasses.fields(cls) if f.init]

    @functools.wraps(init)
    def CheckedInit(self, *args, **kwargs):
        CheckKeywords(cls.__name__, kwargs, names)
        init(self, *args, **kwargs)

    cls.__init__ = CheckedInit
    return cls
