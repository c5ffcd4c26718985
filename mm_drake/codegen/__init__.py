"""Code generation: the float hot paths, generated from the one scalar-generic implementation of
each equation.

Each equation of mm_drake has ONE implementation, on Python scalars of any type. For floats,
:func:`Trace` runs that implementation once on tracing scalars (:mod:`.tracer`) and compiles
the recorded instructions into a straight-line Python function (:mod:`.source`): constants
folded, common subexpressions computed once, Drake's multibody calls inlined in order. The
generated function is what a simulation calls; the tests compare it with the generic
implementation run on floats.

Reading and debugging generated code: every generated function has ``.source`` (its text) and
``.filename``; tracebacks show its lines and ``pdb`` steps into it (the source is registered with
:mod:`linecache`); :func:`WriteGeneratedSources` writes all of them to a folder, and the
environment variable ``MM_DRAKE_GENERATED_DIR`` makes each one be written and compiled from a
real file as it is generated.

Compiled code (:mod:`.compiled`): where a C compiler and Python's headers are found, :func:`Trace`
returns the generated function compiled to C (the same bits; the cases where Python would raise
are handed to the generated Python, so errors and tracebacks are unchanged). The environment
variable ``MM_DRAKE_COMPILED`` (``auto``, ``off``, ``on``) or :func:`UseCompiledCode` chooses;
with ``off`` the Python functions run and ``pdb`` steps into them.

Identity (:mod:`.generate`): generated code is keyed by its source (``fn.code_key``, a hash);
run-time numbers such as a control law's gains are a bound vector of the function, not
constants of its code (:func:`Generated`, :func:`Rebind`), so one code serves every value;
:func:`GenerationCounts` counts what this process traced and compiled.
"""

from __future__ import annotations

from mm_drake.codegen.compiled import (
    CACHE_DIR_VARIABLE,
    COMPILED_VARIABLE,
    CFunction,
    CompiledCodeStatus,
    CompiledCodeUnavailableError,
    UseCompiledCode,
)
from mm_drake.codegen.counts import GenerationCounts
from mm_drake.codegen.generate import (
    Cached,
    CodeStructure,
    Generated,
    Parametrized,
    Rebind,
    Trace,
)
from mm_drake.codegen.source import (
    GENERATED_DIR_VARIABLE,
    Emit,
    GeneratedSources,
    PythonFunction,
    SourceKey,
    WriteGeneratedSources,
)
from mm_drake.codegen.tracer import TRACE_MATH, Cond, Param, Tape, TracingError, Var

__all__ = [
    "CACHE_DIR_VARIABLE",
    "COMPILED_VARIABLE",
    "GENERATED_DIR_VARIABLE",
    "TRACE_MATH",
    "Cached",
    "CodeStructure",
    "PythonFunction",
    "CFunction",
    "CompiledCodeStatus",
    "CompiledCodeUnavailableError",
    "Cond",
    "Emit",
    "Generated",
    "GeneratedSources",
    "GenerationCounts",
    "Param",
    "Parametrized",
    "Rebind",
    "SourceKey",
    "Tape",
    "Trace",
    "TracingError",
    "UseCompiledCode",
    "Var",
    "WriteGeneratedSources",
]
