"""Generated functions, from an implementation to the function a system calls, and what they are
keyed by.

:func:`Trace` turns one scalar-generic implementation into a float function (the generated
Python, compiled to C where a compiler is found). :func:`Generated` is the one way the package's
systems get such functions, and the one place generated code is keyed:

- the identity of generated code is its source (:func:`~mm_drake.codegen.source.SourceKey`, a
  hash of the text written from the traced instructions; ``fn.code_key``): the Python code
  object and the compiled C module are shared by every function with the same source, so
  nothing that shapes the code can be left out of its key;
- run-time numbers (a control law's gains and the like) are not constants of the code: an
  object that holds them is *parametrized* (its ``parameters``, a tuple of floats, are a bound
  vector of the generated function, a global of its Python code and a binding of its C
  function, and the implementation reads them, traced, from ``WithParameters(values)``), so
  one generated (and compiled) code serves every value of them: :func:`Rebind` makes the
  function for other values from the same code object and C module, without tracing or
  compiling;
- tracing again is skipped when an owner (a model) already has a function of the same name,
  implementation and *structure*: :func:`CodeStructure` of every object it is generated from,
  which for a parametrized object is everything but its parameters. A parametrized object
  traced through ``WithParameters`` exposes only its structure and its traced parameters, so a
  number it holds elsewhere cannot be folded into code shared by every parameter value.

:func:`~mm_drake.codegen.counts.GenerationCounts` counts what was traced and compiled.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Hashable, Mapping, Sequence
from types import SimpleNamespace
from typing import Any, Protocol, TypeVar

from mm_drake.codegen.compiled import CFunction, RebindCompiled
from mm_drake.codegen.counts import CountGeneration
from mm_drake.codegen.source import PythonFunction, RebindPython
from mm_drake.codegen.tracer import Tape

__all__ = ["Cached", "CodeStructure", "Generated", "Parametrized", "Rebind", "Trace"]

_T = TypeVar("_T")


def Trace(name: str, implementation: Callable, inputs: dict, *, bindings: dict | None = None,
          doc: str = "", vectorized: bool = False) -> Callable:
    """Generates the float function ``name`` from a scalar-generic implementation.

    Args:
        name: the generated function's name (an identifier).
        implementation: called once as ``implementation(tape, *args)`` with, for each entry of
            ``inputs`` in order, a list of traced scalars (size given) or an opaque
            :class:`~mm_drake.codegen.tracer.Param` (size None); returns the outputs (scalars
            or nested lists of them).
        inputs: argument name -> vector size, or None for an opaque argument.
        bindings: globals of the generated code (functions it calls, error classes).
        doc: the generated function's docstring.
        vectorized: generate numpy code over N samples at once: each vector argument is a
            (size, N) array and every output an array of N values (or a constant).

    Returns:
        The generated function; it takes the arguments of ``inputs`` (sequences of floats of the
        given sizes, opaque objects) and returns the outputs as (nested) tuples of floats. It is
        the generated Python function (:func:`~mm_drake.codegen.source.PythonFunction`) or, unless
        ``vectorized`` and where a C compiler is found (:mod:`mm_drake.codegen.compiled`, mode
        ``MM_DRAKE_COMPILED``), its compiled counterpart, which returns the same bits and hands
        the cases where Python would raise to the Python function. Either has ``code_key``,
        the hash of its source.
    """
    CountGeneration("traces")
    tape = Tape(name)
    for key, value in (bindings or {}).items():
        tape.Bind(key, value)
    args = [tape.Opaque(arg) if size is None else tape.Input(arg, size)
            for arg, size in inputs.items()]
    outputs = implementation(tape, *args)
    python = PythonFunction(tape, outputs, doc, vectorized)
    if vectorized:
        return python
    return CFunction(tape, outputs, python) or python


def Cached(owner: object, key: Hashable, build: Callable[[], _T]) -> _T:
    """``build()`` once per ``owner`` and ``key``: the one memo of generated functions (they are
    immutable, so sharing them between contexts and threads is safe)."""
    store = owner.__dict__.setdefault("_generated_functions", {})
    try:
        return store[key]
    except KeyError:
        value = store[key] = build()
        return value


class Parametrized(Protocol):
    """What :func:`Generated` asks of an object whose run-time numbers are parameters."""

    @property
    def code_structure(self) -> Hashable:
        """Everything of the object that shapes generated code, its parameters excepted."""

    @property
    def parameters(self) -> tuple[float, ...]:
        """The run-time numbers, in the order ``WithParameters`` reads them."""

    def WithParameters(self, values: Sequence[Any]) -> Any:
        """The object with ``values`` (floats or traced scalars) as its parameters."""


def CodeStructure(value: object) -> Hashable:
    """What generated code from ``value`` is keyed by: ``value.code_structure`` for an object
    that has one (a control law, dynamics, limits, a QP's layout), the value itself for None,
    numbers and strings, and tuples of these.

    Raises:
        TypeError: anything else (say what shapes the code: a ``code_structure`` property).
    """
    if value is None or isinstance(value, (bool, int, float, str, bytes)):
        return value
    if isinstance(value, tuple):
        return tuple(CodeStructure(v) for v in value)
    structure = getattr(value, "code_structure", None)
    if structure is None:
        raise TypeError(f"generated code cannot be keyed by a {type(value).__name__}: give it a "
                        "code_structure property (what of it shapes the code)")
    return structure


def Rebind(fn: Callable[..., Any], vectors: Mapping[str, Sequence[float]]) -> Callable[..., Any]:
    """The generated function ``fn`` (Python or compiled) with other values of its bound
    vectors (:meth:`~mm_drake.codegen.tracer.Tape.BoundVector`): the same code (Python code
    object, C module), other numbers. Cheap (no tracing, no compiling).

    Raises:
        ValueError: a name that is not one of ``fn``'s bound vectors, or values of another size.
    """
    python = getattr(fn, "python", fn)
    sizes = getattr(python, "bound_vectors", {})
    values = {}
    for name, vector in vectors.items():
        vector = tuple(float(v) for v in vector)
        if name not in sizes or len(vector) != sizes[name]:
            raise ValueError(f"{getattr(fn, '__name__', fn)!r} is bound to the vectors {sizes}; "
                             f"got {name!r} of {len(vector)} values")
        values[name] = vector
    rebound = RebindPython(python, values)
    return rebound if fn is python else RebindCompiled(fn, rebound, values)


def _IsCode(value):
    """Functions, classes, modules, and namespaces of functions (a scalar kind): code, which
    the source records, not numbers it folds."""
    if isinstance(value, (types.FunctionType, types.BuiltinFunctionType, type, types.ModuleType)):
        return True
    return isinstance(value, SimpleNamespace) and all(
        callable(v) or isinstance(v, str) for v in vars(value).values())


def _CheckClosure(name, implementation, owner, given):
    """Refuses an implementation that closes over an object the key does not account for (it
    could fold numbers of it into code shared by other values of them)."""
    known = [owner, *given]
    cells = implementation.__closure__ or ()
    for variable, cell in zip(implementation.__code__.co_freevars, cells):
        value = cell.cell_contents
        if _IsCode(value) or any(value is k for k in known):
            continue
        raise ValueError(
            f"{name}: the implementation reads {variable!r} (a {type(value).__name__}), which "
            "generated code is not keyed by: pass it in given (with a code_structure) or as a "
            "parametrized object")


def Generated(owner: object, name: str, implementation: Callable, inputs: dict, *,
              given: Sequence[object] = (), parametrized: Mapping[str, Parametrized] | None = None,
              bindings: dict | None = None, doc: str = "", vectorized: bool = False) -> Callable:
    """The float function ``name`` generated from ``implementation`` (:func:`Trace`), traced
    once per ``owner`` and structure (see the module docstring).

    Args:
        owner: whose memo holds the function (a model: its constants are in the code).
        name, inputs, bindings, doc, vectorized: as :func:`Trace`.
        implementation: called as ``implementation(tape, *args, *objects)``: ``args`` those of
            ``inputs``, then, for each entry of ``parametrized``, the object with traced
            parameters (``WithParameters``).
        given: the other objects the implementation reads (dynamics, limits, ...; see
            :func:`CodeStructure`); their structure is part of the key. Whatever the
            implementation closes over must be the owner, one of these, or code (functions,
            classes, modules): anything else is refused.
        parametrized: vector name -> a :class:`Parametrized` object; its ``parameters`` are a
            bound vector of that name (``Tape.BoundVector``): numbers of the function, not of
            its code.

    Returns:
        The generated function, taking ``inputs``' arguments, bound to the objects' parameters:
        for other parameters of the same structure, the same code (the traced function
        :func:`Rebind`-ed: no tracing, no compiling).

    Raises:
        ValueError: an implementation that closes over an object the key does not account for.
    """
    parametrized = dict(parametrized or {})
    _CheckClosure(name, implementation, owner, given)
    key = (name, vectorized, implementation.__module__, implementation.__qualname__,
           tuple(CodeStructure(g) for g in given),
           tuple((arg, CodeStructure(obj), len(obj.parameters))
                 for arg, obj in parametrized.items()))

    def Build():
        def Implementation(tape, *args):
            objects = [obj.WithParameters(tape.BoundVector(arg, obj.parameters))
                       for arg, obj in parametrized.items()]
            return implementation(tape, *args, *objects)

        return Trace(name, Implementation, inputs, bindings=bindings, doc=doc,
                     vectorized=vectorized)

    fn = Cached(owner, key, Build)
    values = {arg: tuple(float(x) for x in obj.parameters) for arg, obj in parametrized.items()}
    traced = getattr(fn, "python", fn).__globals__
    if all(repr(traced[arg]) == repr(vector) for arg, vector in values.items()):  # -0.0 too
        return fn
    return Rebind(fn, values)
