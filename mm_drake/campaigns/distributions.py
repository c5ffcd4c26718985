"""Distributions over a scenario's fields, and the paths that name the fields.

A campaign varies fields of its base scenario; each varied field has one distribution:

- :class:`Uniform` ``(low, high)``: numbers (or vectors, entry by entry) in [low, high);
- :class:`Normal` ``(mean, std)``: Gaussian numbers (or vectors);
- :class:`Choice` ``(values)``: one of the listed values (any kind: numbers, strings, arrays),
  each equally likely;
- :class:`Grid` ``(values)``: EVERY listed value: the campaign runs the Cartesian product of its
  grids, ``samples`` random draws of the other fields at each grid point.

Random values are drawn with Drake's ``RandomGenerator`` (the 32-bit Mersenne Twister) through
Drake's own distributions (``pydrake.common.schema.Uniform``, ``Gaussian``, ``UniformVectorX``,
``GaussianVectorX``, ``UniformDiscrete``), one generator per run seeded from the campaign's
seed and the run's index (:func:`RunSeed`): a run's values depend on nothing else, so they are
the same whichever process draws them, in whatever order, and a single run can be drawn again
alone.

Drake's ``MonteCarloSimulation`` follows the same idea (each sample reproducible from a
snapshot of the generator) but does not fit the rest: it runs in one process (pydrake's binding
has no parallelism argument, and Python systems hold the GIL), its output is one scalar per run
(a record here has dozens of metrics), and an exception in one sample ends the whole call
(here a failed run is recorded and the campaign goes on). So the campaign draws its scenarios
with Drake's generator and distributions, and runs them on its own executors.

In a file (the ``[vary]`` table of a campaign) a distribution is written::

    controller_mass_scale = {grid = [0.7, 0.85, 1.0, 1.15, 1.3]}
    natural_frequency = {grid = {low = 1.0, high = 6.0, num = 5}}     # evenly spaced, ends in
    "initial_task_error[0]" = {uniform = [-0.2, 0.2]}                 # or {low = .., high = ..}
    "trajectory.radius" = {normal = {mean = 1.0, std = 0.05}}         # or [mean, std]
    integrator = {choice = ["runge_kutta3", "runge_kutta5"]}
    duration = [5.0, 10.0]                                            # a bare list is a grid

Field paths: a field name (``duration``), a key of a table field (``trajectory.radius``,
``robot_options.task``), an entry of an array field (``q0[3]``), or a combination
(``trajectory.center[0]``).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mm_drake.files import AsNumber, IsNumber, TypeName

if TYPE_CHECKING:
    from pydrake.common import RandomGenerator

__all__ = ["Choice", "DISTRIBUTION_KINDS", "DistributionFromData", "Grid", "MAX_GRID_VALUES",
           "Normal", "ParseFieldPath", "RunSeed", "SetField", "GetField", "Uniform"]


#: The most values an evenly spaced grid (``{low, high, num}``) may have: a grid lists its
#: values (and a campaign runs each of them at least once).
MAX_GRID_VALUES = 10**6


def RunSeed(seed: int, index: int) -> int:
    """The seed (an unsigned 32-bit integer, what Drake's ``RandomGenerator`` takes) of run
    ``index`` of a campaign seeded ``seed``: the first four bytes of SHA-256 of
    ``"<seed>:<index>"`` (the same on every machine and in every process)."""
    digest = hashlib.sha256(f"{int(seed)}:{int(index)}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


def _Numbers(owner, name, value):
    """A number or a non-empty list of numbers, as a float or a 1-D float array."""
    if IsNumber(value):
        return float(AsNumber(value))
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) > 0 and all(
            IsNumber(v) for v in value):
        return np.array([float(AsNumber(v)) for v in value])
    raise ValueError(f"{owner}: {name} must be a number or a non-empty array of numbers; got "
                     f"{value!r} ({TypeName(value)})")


def _Finite(owner, name, x):
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{owner}: {name} must be finite; got {_Plain(x)!r}")


def _Plain(x):
    return x.tolist() if isinstance(x, np.ndarray) else x


def _SameShape(owner, a_name, a, b_name, b):
    if np.shape(a) != np.shape(b):
        raise ValueError(f"{owner}: {a_name} and {b_name} must have the same size; got "
                         f"{_Plain(a)!r} and {_Plain(b)!r}")


@dataclass(frozen=True)
class Uniform:
    """Uniform on [low, high) (numbers, or vectors entry by entry); high > low."""

    low: object
    high: object

    def __post_init__(self):
        low = _Numbers("uniform", "low", self.low)
        high = _Numbers("uniform", "high", self.high)
        _SameShape("uniform", "low", low, "high", high)
        _Finite("uniform", "low", low)
        _Finite("uniform", "high", high)
        if not np.all(np.asarray(high) > np.asarray(low)):
            raise ValueError(f"uniform: the range is empty: high must be > low (entry by "
                             f"entry); got low = {_Plain(low)!r}, high = {_Plain(high)!r}")
        object.__setattr__(self, "low", _Frozen(low))
        object.__setattr__(self, "high", _Frozen(high))

    random = True

    def Sample(self, generator: RandomGenerator) -> float | tuple[float, ...]:
        from pydrake.common.schema import Uniform as DrakeUniform
        from pydrake.common.schema import UniformVectorX

        if isinstance(self.low, tuple):
            return tuple(float(v) for v in UniformVectorX(
                min=list(self.low), max=list(self.high)).Sample(generator))
        return float(DrakeUniform(self.low, self.high).Sample(generator))

    def Example(self) -> float | tuple[float, ...]:
        return self.low

    def AsData(self) -> dict:
        return {"uniform": {"low": _List(self.low), "high": _List(self.high)}}


@dataclass(frozen=True)
class Normal:
    """Gaussian with ``mean`` and standard deviation ``std`` > 0 (numbers or vectors)."""

    mean: object
    std: object

    def __post_init__(self):
        mean = _Numbers("normal", "mean", self.mean)
        std = _Numbers("normal", "std", self.std)
        _SameShape("normal", "mean", mean, "std", std)
        _Finite("normal", "mean", mean)
        _Finite("normal", "std", std)
        if not np.all(np.asarray(std) > 0.0):
            raise ValueError(f"normal: std must be > 0 (for a fixed value set the field in the "
                             f"scenario instead); got {_Plain(std)!r}")
        object.__setattr__(self, "mean", _Frozen(mean))
        object.__setattr__(self, "std", _Frozen(std))

    random = True

    def Sample(self, generator: RandomGenerator) -> float | tuple[float, ...]:
        from pydrake.common.schema import Gaussian, GaussianVectorX

        if isinstance(self.mean, tuple):
            return tuple(float(v) for v in GaussianVectorX(
                mean=list(self.mean), stddev=list(self.std)).Sample(generator))
        return float(Gaussian(self.mean, self.std).Sample(generator))

    def Example(self) -> float | tuple[float, ...]:
        return self.mean

    def AsData(self) -> dict:
        return {"normal": {"mean": _List(self.mean), "std": _List(self.std)}}


def _Values(owner, values):
    if isinstance(values, np.ndarray):
        values = values.tolist()
    if not isinstance(values, (list, tuple)):
        raise ValueError(f"{owner}: expected an array of values; got {values!r} "
                         f"({TypeName(values)})")
    if len(values) == 0:
        raise ValueError(f"{owner}: the list of values is empty; give at least one value")
    return tuple(_Frozen(AsNumber(v) if IsNumber(v) else v) for v in values)


@dataclass(frozen=True)
class Choice:
    """One of ``values`` (a non-empty list), each equally likely."""

    values: tuple

    def __post_init__(self):
        object.__setattr__(self, "values", _Values("choice", self.values))

    random = True

    def Sample(self, generator: RandomGenerator) -> object:
        from pydrake.common.schema import UniformDiscrete

        index = int(UniformDiscrete([float(i) for i in range(len(self.values))]).Sample(
            generator))
        return self.values[index]

    def Example(self) -> object:
        return self.values[0]

    def AsData(self) -> dict:
        return {"choice": [_List(v) for v in self.values]}


@dataclass(frozen=True)
class Grid:
    """Every one of ``values`` (a non-empty list): crossed with the campaign's other grids."""

    values: tuple

    def __post_init__(self):
        object.__setattr__(self, "values", _Values("grid", self.values))

    random = False

    @classmethod
    def Linspace(cls, low: float, high: float, num: int) -> Grid:
        """``num`` evenly spaced values from ``low`` to ``high`` (both included)."""
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ValueError(f"grid: num must be a whole number >= 1; got {num!r}")
        if num > MAX_GRID_VALUES:
            raise ValueError(f"grid: num = {num} is more than MAX_GRID_VALUES = "
                             f"{MAX_GRID_VALUES:.0e} (a grid lists its values); for that many "
                             "draws over a range use uniform with samples")
        low = _Numbers("grid", "low", low)
        high = _Numbers("grid", "high", high)
        if not (isinstance(low, float) and isinstance(high, float)):
            raise ValueError("grid: low and high of an evenly spaced grid must be numbers; for "
                             "arrays list the values")
        _Finite("grid", "low", low)
        _Finite("grid", "high", high)
        if num > 1 and not high > low:
            raise ValueError(f"grid: high must be > low; got low = {low!r}, high = {high!r}")
        return cls(tuple(float(v) for v in np.linspace(low, high, num)))

    def Example(self) -> object:
        return self.values[0]

    def AsData(self) -> dict:
        return {"grid": [_List(v) for v in self.values]}


def _Frozen(value):
    if isinstance(value, np.ndarray):
        return tuple(float(v) for v in value)
    if isinstance(value, (list, tuple)):
        return tuple(_Frozen(v) for v in value)
    return value


def _List(value):
    if isinstance(value, tuple):
        return [_List(v) for v in value]
    return value


#: The kinds of distribution a file may name, and what each takes.
DISTRIBUTION_KINDS = {
    "uniform": "[low, high] or {low = .., high = ..} (numbers, or arrays of equal size)",
    "normal": "[mean, std] or {mean = .., std = ..} (std > 0)",
    "choice": "a non-empty array of values",
    "grid": "a non-empty array of values, or {low = .., high = .., num = ..}",
}


def _Pair(kind, data, names):
    if isinstance(data, dict):
        unknown = sorted(set(data) - set(names))
        missing = [n for n in names if n not in data]
        if unknown or missing:
            raise ValueError(f"{kind} takes {{{', '.join(f'{n} = ..' for n in names)}}}; got "
                             f"{data!r}")
        return data[names[0]], data[names[1]]
    if isinstance(data, (list, tuple)) and len(data) == 2:
        return data[0], data[1]
    raise ValueError(f"{kind} takes {DISTRIBUTION_KINDS[kind]}; got {data!r} "
                     f"({TypeName(data)})")


def DistributionFromData(data: object) -> Uniform | Normal | Choice | Grid:
    """The distribution a file's value describes (see the module docstring); a distribution
    object is returned as it is.

    Raises:
        ValueError: an unknown kind, a malformed or empty distribution (the message says what
            is expected; the caller adds the file and field).
    """
    if isinstance(data, (Uniform, Normal, Choice, Grid)):
        return data
    if isinstance(data, (list, tuple)):
        return Grid(tuple(data))
    if not isinstance(data, dict) or len(data) != 1:
        raise ValueError(f"expected a distribution, a table with one of the keys "
                         f"{list(DISTRIBUTION_KINDS)} (e.g. {{uniform = [0.7, 1.3]}}), or an "
                         f"array of values (a grid); got {data!r} ({TypeName(data)})")
    (kind, value), = data.items()
    if kind == "uniform":
        return Uniform(*_Pair(kind, value, ("low", "high")))
    if kind == "normal":
        return Normal(*_Pair(kind, value, ("mean", "std")))
    if kind == "choice":
        return Choice(_Values("choice", value))
    if kind == "grid":
        if isinstance(value, dict):
            if set(value) != {"low", "high", "num"}:
                raise ValueError(f"grid takes an array of values or {{low = .., high = .., num "
                                 f"= ..}}; got {value!r}")
            return Grid.Linspace(value["low"], value["high"], value["num"])
        return Grid(_Values("grid", value))
    raise ValueError(f"unknown distribution {kind!r}; expected one of "
                     f"{list(DISTRIBUTION_KINDS)}")


# ---- field paths -----------------------------------------------------------------------------

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def ParseFieldPath(path: str) -> list:
    """``"trajectory.center[0]"`` -> ``["trajectory", "center", 0]`` (keys and indices).

    Raises:
        ValueError: not a path of names, ``.`` and ``[index]``.
    """
    if not isinstance(path, str) or not path:
        raise ValueError(f"a field path must be a non-empty string; got {path!r}")
    parts = []
    for segment in path.split("."):
        match = _SEGMENT.match(segment)
        if not match:
            raise ValueError(f"{path!r} is not a field path (names joined by '.', entries as "
                             f"[index], e.g. 'q0[3]' or 'trajectory.radius')")
        parts.append(match.group(1))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return parts


def _Mutable(value):
    if isinstance(value, dict):
        return {k: _Mutable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_Mutable(v) for v in value]
    return value


def SetField(data: dict, path: str, value: object) -> dict:
    """A copy of the mapping ``data`` (a scenario's fields) with the field at ``path`` set to
    ``value`` (see :func:`ParseFieldPath`).

    Raises:
        ValueError: the path leads through a missing key, a None or a scalar, or past the end of
            an array (the message says where).
    """
    parts = ParseFieldPath(path)
    data = _Mutable(data)
    node = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = path if last else _PathText(parts[:depth + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"field {_PathText(parts[:depth])!r} is "
                                 f"{'not set (None)' if node is None else TypeName(node)}, not "
                                 f"an array: {path!r} cannot index it (give the whole array in "
                                 f"the base scenario)")
            if part >= len(node):
                raise ValueError(f"{path!r}: index {part} is past the end of "
                                 f"{_PathText(parts[:depth])!r}, which has {len(node)} entries")
        elif not isinstance(node, dict):
            raise ValueError(f"field {_PathText(parts[:depth])!r} is {TypeName(node)}, not a "
                             f"table: {path!r} cannot name a key in it")
        elif depth == 0 and part not in node:
            import difflib

            close = difflib.get_close_matches(part, list(node), n=3)
            hint = f"did you mean {close}? " if close else ""
            raise ValueError(f"unknown field {part!r} in {path!r}; {hint}the scenario's fields "
                             f"are {list(node)}")
        elif not last and part not in node:
            raise ValueError(f"{where!r} is not set in the base scenario, so {path!r} cannot "
                             "name an entry of it")
        if last:
            node[part] = _Mutable(value)
        else:
            node = node[part]
    return data


def GetField(data: dict, path: str) -> Any:
    """The value at ``path`` in the mapping ``data`` (KeyError/IndexError/TypeError if absent)."""
    node = data
    for part in ParseFieldPath(path):
        node = node[part]
    return node


def _PathText(parts) -> str:
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text
