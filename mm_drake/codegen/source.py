"""From a traced :class:`~mm_drake.codegen.tracer.Tape` to a Python function you can read and
debug.

:func:`PythonFunction` writes the tape's live instructions as one straight-line Python function
(``t<k> = <expression>`` per instruction, calls and guards in program order), compiles it under a
file name of its own and registers the source with :mod:`linecache`, so that a traceback shows
the generated lines, ``inspect.getsource`` returns them and ``pdb`` steps into them. Every
generated source is kept in a registry: :func:`GeneratedSources` returns them and
:func:`WriteGeneratedSources` writes them to a folder. With the environment variable
``MM_DRAKE_GENERATED_DIR`` set, each source is also written to that folder when it is generated
and compiled from that file, so editors and debuggers open a real file.
"""

from __future__ import annotations

import builtins
import hashlib
import linecache
import math
import os
import types
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from mm_drake.codegen.counts import CountGeneration
from mm_drake.codegen.tracer import Param, Tape, Var

__all__ = [
    "GENERATED_DIR_VARIABLE",
    "PythonFunction",
    "Emit",
    "GeneratedSources",
    "LiveValues",
    "RebindPython",
    "SourceKey",
    "WriteGeneratedSources",
]

#: The environment variable naming a folder to write every generated source to.
GENERATED_DIR_VARIABLE = "MM_DRAKE_GENERATED_DIR"

# file name -> (source, code object): generated code is immutable and shared by every user of
# the same source (two robots with the same equations share one code object).
_REGISTRY: dict[str, tuple[str, object]] = {}

# Nesting of single-use values written into their uses, at most (readable lines).
_MAX_INLINE_DEPTH = 4

#: What ``_m`` is in vectorized code: numpy's functions under math's names.
VECTOR_MATH = SimpleNamespace(
    sin=np.sin, cos=np.cos, tan=np.tan, asin=np.arcsin, acos=np.arccos, atan=np.arctan,
    atan2=np.arctan2, sqrt=np.sqrt, exp=np.exp, log=np.log, sinh=np.sinh, cosh=np.cosh,
    tanh=np.tanh, remainder=lambda x, y: x - y * np.round(x / y), nan=math.nan, inf=math.inf)

_INFIX = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "**",
          "lt": "<", "le": "<=", "gt": ">", "ge": ">="}


def _Const(value: float) -> str:
    if math.isfinite(value):
        return repr(float(value))
    return "_m.nan" if math.isnan(value) else ("_m.inf" if value > 0 else "-_m.inf")


def LiveValues(tape: Tape, outputs: Any) -> tuple[list[bool], list[int]]:
    """Which instructions of ``tape`` the function returning ``outputs`` needs (calls and
    guards always: they act on a workspace or raise), and how many times each value is used
    (by live instructions and the outputs)."""
    ops = tape.ops
    live = [False] * len(ops)
    stack = []

    def Mark(value):
        if isinstance(value, Var):
            stack.append(value.index)
        elif isinstance(value, (list, tuple)):
            for v in value:
                Mark(v)

    Mark(outputs)
    for index, op in enumerate(ops):
        if op.effect and op.code != "item":
            stack.append(index)
    while stack:
        index = stack.pop()
        if live[index]:
            continue
        live[index] = True
        op = ops[index]
        if op.code == "item":
            stack.append(op.args[0])
        elif op.code == "call":
            for a in op.args:
                if isinstance(a, tuple):
                    stack.extend(x for x in a if isinstance(x, int))
        elif op.code != "in":
            stack.extend(a for a in op.args if isinstance(a, int))

    # Uses of each value: a pure value used once is written into its use (fewer stores and
    # loads: the same operations in the same order, so the same bits).
    uses = [0] * len(ops)

    def Count(value):
        if isinstance(value, Var):
            uses[value.index] += 1
        elif isinstance(value, (list, tuple)):
            for v in value:
                Count(v)

    Count(outputs)
    for index, op in enumerate(ops):
        if not live[index] or op.code in ("in", "item"):
            continue
        if op.code == "call":
            for a in op.args:
                if isinstance(a, tuple):
                    for x in a:
                        if isinstance(x, int):
                            uses[x] += 1
        else:
            for a in op.args:
                if isinstance(a, int):
                    uses[a] += 1
    return live, uses


def Emit(tape: Tape, outputs: Any, doc: str = "", vectorized: bool = False) -> str:
    """The Python source of the function ``tape.name(<params>)`` returning ``outputs`` (a
    scalar, or nested lists/tuples of scalars: returned as nested tuples).

    With ``vectorized``, every value is a numpy array of N samples (the vector arguments are
    (size, N) arrays: one row per entry): selections become ``numpy.where``, guards hold for
    every sample, and ``_m`` is :data:`VECTOR_MATH` (numpy's functions). Calls cannot be
    vectorized."""
    ops = tape.ops
    names: dict[int, str] = {}
    for index, op in enumerate(ops):
        if op.code == "in":
            names[index] = f"{op.args[0]}_{op.args[1]}"
        else:
            names[index] = f"t{index}"

    inlined: dict[int, str] = {}  # single-use values, written into their one use
    depth: dict[int, int] = {}

    def Operand(a) -> str:
        if isinstance(a, tuple):
            return _Const(a[1])
        return inlined.get(a, names[a])

    live, uses = LiveValues(tape, outputs)

    lines = [f"def {tape.name}({', '.join(name for name, _ in tape.params)}):"]
    if doc:
        lines.append(f"    {doc.strip()!r}")
    for name, size in [*tape.params, *tape.vectors]:  # arguments, then bound vectors
        if size:
            unpack = ", ".join(f"{name}_{i}" for i in range(size))
            lines.append(f"    {unpack}, = {name}")
    for index, op in enumerate(ops):
        if not live[index] or op.code in ("in", "item"):
            continue
        code, args = op.code, op.args
        target = names[index]
        if code in _INFIX:
            expr = f"{Operand(args[0])} {_INFIX[code]} {Operand(args[1])}"
        elif code == "neg":
            expr = f"-{Operand(args[0])}"
        elif code == "abs":
            expr = f"abs({Operand(args[0])})"
        elif code == "wrap":
            expr = f"_m.remainder({Operand(args[0])}, {2.0 * math.pi!r})"
        elif code == "atan2":
            expr = f"_m.atan2({Operand(args[0])}, {Operand(args[1])})"
        elif code == "select":
            if vectorized:
                expr = f"_where({Operand(args[0])}, {Operand(args[1])}, {Operand(args[2])})"
            else:
                expr = f"{Operand(args[1])} if {Operand(args[0])} else {Operand(args[2])}"
        elif code == "call":
            if vectorized:
                raise ValueError(f"{tape.name}: a function with calls cannot be vectorized")
            binding, count, rows = op.extra
            parts = []
            for a in args:
                if isinstance(a, Param):
                    parts.append(a.name)
                else:
                    parts.append("(" + "".join(f"{Operand(x)}, " for x in a).rstrip() + ")")
            call = f"{binding}({', '.join(parts)})"
            items = [names[j] if live[j] else "_" for j in range(index + 1, index + 1 + count)]
            if not count or all(item == "_" for item in items):
                lines.append(f"    {call}")
            elif rows is None:
                lines.append(f"    {', '.join(items)}, = {call}")
            else:
                row_names = [f"_c{index}_{k}" for k in range(len(rows))]
                lines.append(f"    {', '.join(row_names)}, = {call}")
                start = 0
                for row_name, length in zip(row_names, rows):
                    row = items[start:start + length]
                    start += length
                    if length and any(item != "_" for item in row):
                        lines.append(f"    {', '.join(row)}, = {row_name}")
            continue
        elif code == "guard":
            error, message = op.extra
            values = args[1:]
            text = repr(message)
            if values:  # as Require words it: "message (v1, v2)"
                text += (" + ' (' + ', '.join(map(repr, (" +
                         "".join(f"{Operand(v)}, " for v in values).rstrip() + "))) + ')'")
            condition = f"_all({Operand(args[0])})" if vectorized else Operand(args[0])
            lines.append(f"    if not {condition}:")
            lines.append(f"        raise {error}({text})")
            continue
        else:  # a unary function of math
            expr = f"_m.{code}({Operand(args[0])})"
        own_depth = 1 + max((depth.get(a, 0) for a in args if isinstance(a, int)), default=0)
        if uses[index] == 1 and own_depth <= _MAX_INLINE_DEPTH:
            inlined[index] = f"({expr})"
            depth[index] = own_depth
            continue
        lines.append(f"    {target} = {expr}")

    def Returned(value) -> str:
        if isinstance(value, Var):
            return Operand(value.index)
        if isinstance(value, (list, tuple)):
            return "(" + "".join(f"{Returned(v)}, " for v in value).rstrip() + ")"
        return _Const(float(value))

    lines.append(f"    return {Returned(outputs)}")
    return "\n".join(lines) + "\n"


def SourceKey(source: str) -> str:
    """The identity of generated code: the SHA-256 of its Python source (hex). The source is
    written from the traced instructions alone, so two functions with the same key compute the
    same thing (their bindings, the objects their calls call, are attached per function)."""
    return hashlib.sha256(source.encode()).hexdigest()


def PythonFunction(tape: Tape, outputs: Any, doc: str = "",
            vectorized: bool = False) -> Callable[..., Any]:
    """The function of :func:`Emit`'s source, compiled and registered (see the module
    docstring). The function's ``source`` and ``filename`` attributes hold its text and the
    name it is registered under, ``code_key`` its :func:`SourceKey`. A source already compiled
    in this process is not compiled again (its code object is shared)."""
    source = Emit(tape, outputs, doc, vectorized)
    digest = hashlib.sha1(source.encode()).hexdigest()[:12]
    filename = f"<mm_drake-generated {tape.name} {digest}>"
    entry = _REGISTRY.get(filename)
    if entry is None:
        CountGeneration("sources")
        compile_name = filename
        folder = os.environ.get(GENERATED_DIR_VARIABLE, "").strip()
        if folder:
            path = Path(folder).expanduser().resolve() / f"{tape.name}_{digest}.py"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(source)
            compile_name = str(path)
        code = compile(source, compile_name, "exec")
        entry = (source, code)
        _REGISTRY[filename] = entry
        if compile_name == filename:
            # mtime None: linecache.checkcache keeps the entry (it has no file to check).
            linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    scope = {"__builtins__": builtins, "_m": VECTOR_MATH if vectorized else math,
             "_where": np.where, "_all": np.all, "__name__": "mm_drake.codegen.generated",
             **tape.bindings}
    exec(entry[1], scope)  # noqa: S102 - the code was generated above from the tape
    fn = scope[tape.name]
    fn.source = source
    fn.filename = entry[1].co_filename
    fn.code_key = SourceKey(source)
    fn.bound_vectors = dict(tape.vectors)
    return fn


def RebindPython(fn: Callable[..., Any], vectors: dict[str, tuple]) -> Callable[..., Any]:
    """The generated Python function ``fn`` with its bound vectors ``vectors`` (name -> tuple
    of floats) instead: the same code object, other globals."""
    new = types.FunctionType(fn.__code__, {**fn.__globals__, **vectors}, fn.__name__)
    new.__doc__ = fn.__doc__
    for name in ("source", "filename", "code_key", "bound_vectors"):
        setattr(new, name, getattr(fn, name))
    return new


def GeneratedSources() -> dict[str, str]:
    """Every source generated in this process: registered file name -> source text."""
    return {name: source for name, (source, _) in _REGISTRY.items()}


def WriteGeneratedSources(folder: str | os.PathLike[str]) -> list[Path]:
    """Writes every source generated so far to ``folder`` (created), one ``<name>_<hash>.py``
    file each; returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (source, _) in _REGISTRY.items():
        _, function, digest = name.strip("<>").split(" ")
        path = folder / f"{function}_{digest}.py"
        path.write_text(source)
        paths.append(path)
    return paths
