"""Generated code compiled to machine code: the same straight-line function as the generated
Python, written in C, built with the C compiler Python itself was built with, and loaded as an
extension module.

:func:`CFunction` takes a traced :class:`~mm_drake.codegen.tracer.Tape` and the Python function
generated from it (:func:`mm_drake.codegen.source.PythonFunction`) and returns a callable that
computes the same thing in C: one ``double`` per instruction, the same operations in the same
order on IEEE doubles (no ``-ffast-math``, no contraction into fused multiply-adds, the C
library's own ``sin``, ``cos``, ... as Python's :mod:`math` calls them), so it returns the
same bits as the Python function. The opaque calls (Drake's multibody functions) are made from
C through the Python objects they are bound to, in program order.

Wherever Python would raise or behave differently from C, the compiled function does not
decide: it hands the whole call to the generated Python function, which then raises (or
returns) exactly as it always does, with its own traceback through the generated lines:

- a guard that fails (``Require``), a division by zero, a math domain or range error (a NaN
  from a non-NaN argument, an infinity from a finite one), ``**`` outside positive finite
  numbers, a non-finite argument of ``atan2`` or ``wrap``;
- an argument that is not a list or tuple of Python floats of the right length (NumPy arrays,
  integers, keywords, ...);
- a call that raises an ``Exception`` or returns anything but lists or tuples of floats of the
  right lengths (the calls are repeatable: they write a workspace and read it back).

The compiled function carries the Python function's ``source``, ``filename`` and ``code_key``,
its ``__wrapped__`` (so ``inspect.getsource`` shows the generated Python) and ``c_source``; its
``python`` attribute is the Python function itself, and ``fallbacks`` counts the calls it handed
to it. Bound vectors (``Tape.BoundVector``: run-time numbers) are bindings of the function, not
constants of its C: :func:`RebindCompiled` makes the same module's function for other values.

Modes (:data:`COMPILED_VARIABLE`, the environment variable ``MM_DRAKE_COMPILED``, or
:func:`UseCompiledCode`): ``"auto"`` (the default: compile where a C compiler and Python's
headers are found, else use the Python functions), ``"off"`` (never compile: the Python
functions, e.g. to step through them with ``pdb``) and ``"on"`` (compile or raise
:class:`CompiledCodeUnavailableError`). The mode in force when a function is generated decides;
generated functions are cached per robot model, so set it before making the robot.

Compiled modules are cached on disk, keyed by a hash of their C source, the compiler command and
Python's ABI: in ``MM_DRAKE_CACHE_DIR`` if set, else the user's cache folder
(``$XDG_CACHE_HOME/mm_drake`` or ``~/.cache/mm_drake``; ``~/Library/Caches/mm_drake`` on macOS,
``%LOCALAPPDATA%/mm_drake`` on Windows), sub-folder ``compiled``. Deleting it is always safe.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import logging
import math
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from mm_drake.codegen.counts import CountGeneration
from mm_drake.codegen.source import LiveValues
from mm_drake.codegen.tracer import Param, Tape, Var

__all__ = [
    "CACHE_DIR_VARIABLE",
    "COMPILED_VARIABLE",
    "CompiledCodeUnavailableError",
    "CompiledCodeStatus",
    "CFunction",
    "EmitC",
    "RebindCompiled",
    "UseCompiledCode",
]

#: The environment variable choosing the mode: "auto" (default), "off" or "on".
COMPILED_VARIABLE = "MM_DRAKE_COMPILED"
#: The environment variable naming the folder of the on-disk cache.
CACHE_DIR_VARIABLE = "MM_DRAKE_CACHE_DIR"

_MODES = {"auto": "auto", "": "auto", "off": "off", "0": "off", "no": "off", "false": "off",
          "on": "on", "1": "on", "yes": "on", "true": "on"}
_LOG = logging.getLogger("mm_drake.codegen")


class CompiledCodeUnavailableError(RuntimeError):
    """Generated code cannot be compiled here (no C compiler, no Python headers), or compiling
    failed (``failed`` is then True: a defect to report), while the mode is ``"on"``."""

    def __init__(self, message: str, *, failed: bool = False) -> None:
        super().__init__(message)
        self.failed = failed


# ---- mode ------------------------------------------------------------------------------------
_override: str | None = None


def _Mode() -> str:
    if _override is not None:
        return _override
    raw = os.environ.get(COMPILED_VARIABLE, "auto").strip().lower()
    mode = _MODES.get(raw)
    if mode is None:
        raise ValueError(f"{COMPILED_VARIABLE} must be one of 'auto', 'off' or 'on'; got "
                         f"{os.environ.get(COMPILED_VARIABLE)!r}")
    return mode


@contextlib.contextmanager
def UseCompiledCode(mode: str) -> Iterator[None]:
    """Within the ``with`` block, functions generated in this process are compiled according
    to ``mode`` ("auto", "off" or "on"), whatever :data:`COMPILED_VARIABLE` says. (Process-wide,
    not per thread: use it around building robots and systems, not concurrently.)"""
    global _override
    if mode not in ("auto", "off", "on"):
        raise ValueError(f"mode must be 'auto', 'off' or 'on'; got {mode!r}")
    previous, _override = _override, mode
    try:
        yield
    finally:
        _override = previous


# ---- the compiler ------------------------------------------------------------------------------
# Flags that keep C's arithmetic Python's: IEEE doubles, operations in the written order, no
# fused multiply-add, no library call replaced by the compiler's own version.
_FLAGS = ("-O1", "-std=c11", "-ffp-contract=off", "-fno-fast-math", "-fno-builtin",
          "-fno-math-errno", "-w")


def _Compiler() -> tuple[list[str], str]:
    """(the command that compiles and links a C file into an extension module, the include
    folder of Python.h); raises CompiledCodeUnavailableError."""
    ldshared = sysconfig.get_config_var("LDSHARED")
    include = sysconfig.get_paths().get("include")
    if not ldshared or not include:
        raise CompiledCodeUnavailableError(
            "this Python does not say how it builds extension modules (no LDSHARED in sysconfig)")
    if not (Path(include) / "Python.h").is_file():
        raise CompiledCodeUnavailableError(
            f"Python's C headers are not installed (no Python.h in {include}; on Debian or "
            "Ubuntu: apt-get install python3-dev)")
    command = shlex.split(ldshared)
    if os.environ.get("CC"):  # as setuptools does: CC replaces the compiler, keeps the flags
        command = shlex.split(os.environ["CC"]) + command[1:]
    if shutil.which(command[0]) is None:
        raise CompiledCodeUnavailableError(f"no C compiler: {command[0]!r} is not on PATH")
    return command + shlex.split(sysconfig.get_config_var("CCSHARED") or ""), include


def CacheFolder(name: str) -> Path:
    """The sub-folder ``name`` of mm_drake's cache folder: in ``MM_DRAKE_CACHE_DIR`` if set,
    else in the user's cache folder (see the module docstring); e.g. ``compiled`` (this
    module's), ``mounted`` (``mm_drake.robots.MountArm``'s). Not created here."""
    folder = os.environ.get(CACHE_DIR_VARIABLE, "").strip()
    if folder:
        return Path(folder).expanduser() / name
    try:
        if sys.platform == "win32":
            base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
        elif sys.platform == "darwin":
            base = Path.home() / "Library" / "Caches"
        else:
            base = Path(os.environ.get("XDG_CACHE_HOME", "").strip() or Path.home() / ".cache")
    except (RuntimeError, KeyError):  # no home folder: the temporary folder
        base = Path(tempfile.gettempdir())
    return base / "mm_drake" / name


def _CacheDir() -> Path:
    return CacheFolder("compiled")


_lock = threading.Lock()
_modules: dict[str, object] = {}  # digest -> loaded module
_reported: set[str] = set()  # reasons already logged or warned about


def CompiledCodeStatus() -> str:
    """One line: the mode, and whether (and with what) generated code is compiled here."""
    mode = _Mode()
    if mode == "off":
        return f"off ({COMPILED_VARIABLE} or UseCompiledCode): the generated Python runs"
    try:
        command, _ = _Compiler()
    except CompiledCodeUnavailableError as err:
        return f"{mode}: not available ({err}); the generated Python runs"
    return (f"{mode}: compiled with {command[0]} {' '.join(_FLAGS)}, cached in {_CacheDir()} "
            f"({len(_modules)} modules loaded in this process)")


def _Build(name: str, c_source: str) -> object:
    """The extension module of ``c_source`` (module name ``name``): from this process, else from
    the disk cache, else compiled into it."""
    command, include = _Compiler()
    soabi = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    key = "\0".join([name, c_source, " ".join(command), " ".join(_FLAGS), include, soabi,
                     sys.version])
    digest = hashlib.sha256(key.encode()).hexdigest()[:20]
    with _lock:
        module = _modules.get(digest)
        if module is not None:
            CountGeneration("c_shared")
            return module
        module_name = f"_mm_drake_{name}_{digest}"
        folder = _CacheDir()
        path = folder / f"{module_name}{soabi}"
        if path.is_file():
            try:
                module = _Load(module_name, path)
                CountGeneration("c_loads")
                with contextlib.suppress(OSError):
                    os.utime(path)  # recently used (the cache prunes the oldest)
            except ImportError:  # a damaged file: build it again
                with contextlib.suppress(OSError):
                    path.unlink()
        if module is None:
            module = _Load(module_name, _Compile(command, include, module_name, c_source,
                                                 folder, path))
            CountGeneration("c_builds")
        _modules[digest] = module
        return module


def _Compile(command, include, module_name, c_source, folder, path):
    """Compiles ``c_source`` into ``path`` (in ``folder``, the cache); returns the path written
    (in a temporary folder of this process if the cache is not writable)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix="build-", dir=folder))
        keep = False
    except OSError:
        work = Path(tempfile.mkdtemp(prefix="mm_drake-compiled-"))
        keep = True
    try:
        source = work / f"{module_name}.c"
        source.write_text(c_source.replace("@MODULE@", module_name))
        target = work / path.name
        args = [*command, *_FLAGS, f"-I{include}", str(source), "-o", str(target), "-lm"]
        try:
            done = subprocess.run(args, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as err:
            raise CompiledCodeUnavailableError(f"the C compiler did not run: {err}") from None
        if done.returncode != 0:
            raise CompiledCodeUnavailableError(
                f"the C compiler failed on {module_name} ({' '.join(args)}):\n"
                f"{done.stderr[-2000:]}", failed=True)
        if keep:
            return target
        os.replace(target, path)  # atomic: a concurrent build of the same file is the same file
        _Prune(folder)
        return path
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)


#: The disk cache keeps at most this many modules (~30 kB each): the least recently used go.
_CACHE_SIZE = 2000


def _Prune(folder):
    try:
        files = sorted(folder.glob("_mm_drake_*"), key=lambda f: f.stat().st_mtime)
        for f in files[:max(0, len(files) - _CACHE_SIZE)]:
            f.unlink(missing_ok=True)
    except OSError:
        pass  # another process pruned them first


def _Load(module_name, path):
    loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
    spec = importlib.util.spec_from_file_location(module_name, str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


# ---- the front door ----------------------------------------------------------------------------
def CFunction(tape: Tape, outputs: Any,
              python: Callable[..., Any]) -> Callable[..., Any] | None:
    """The compiled counterpart of ``python`` (the function generated from ``tape`` returning
    ``outputs``), or None in mode "off" and, in mode "auto", where no C compiler or headers are
    found (or compiling failed: then with a warning). See the module docstring."""
    mode = _Mode()
    if mode == "off":
        return None
    try:
        try:
            c_source, bindings = EmitC(tape, outputs)
        except ValueError as err:
            raise CompiledCodeUnavailableError(str(err), failed=True) from None
        module = _Build(tape.name, c_source)
    except CompiledCodeUnavailableError as err:
        if mode == "on":
            raise
        if str(err) not in _reported:
            _reported.add(str(err))
            if err.failed:
                warnings.warn(f"mm_drake: {tape.name} runs as generated Python: {err}",
                              stacklevel=3)
            else:
                _LOG.info("generated code runs as Python: %s", err)
        return None
    fn = _Make(module, python, bindings, tape.bindings)
    fn.c_source = c_source.replace("@MODULE@", module.__name__)
    return fn


def _Make(module, python, names, bindings):
    """The compiled function of ``module`` falling back to ``python``, its calls and bound
    vectors those of ``bindings`` (name -> object) in the order of ``names``."""
    fn = module.make(python, tuple(bindings[b] for b in names))
    fn.__name__ = fn.__qualname__ = python.__name__
    fn.__doc__ = python.__doc__
    fn.__wrapped__ = python
    fn.python = python
    fn.source = python.source
    fn.filename = python.filename
    fn.code_key = python.code_key
    fn.bound_vectors = python.bound_vectors
    fn.rebind = (module, tuple(names), dict(bindings))
    return fn


def RebindCompiled(fn: Callable[..., Any], python: Callable[..., Any],
                   vectors: dict[str, tuple]) -> Callable[..., Any]:
    """The compiled function ``fn`` with the bound vectors ``vectors`` (name -> tuple of
    floats) instead, falling back to ``python`` (the generated Python function rebound to the
    same vectors): the same module, other bindings."""
    module, names, bindings = fn.rebind
    new = _Make(module, python, names, {**bindings, **vectors})
    new.c_source = fn.c_source
    return new


# ---- the C emitter -----------------------------------------------------------------------------
_C_INFIX = {"add": "+", "sub": "-", "mul": "*", "lt": "<", "le": "<=", "gt": ">", "ge": ">="}
_C_UNARY = {"sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sinh", "cosh", "tanh"}
_COMPARISONS = {"lt", "le", "gt", "ge"}


def _CConst(value: float) -> str:
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    return f"({float(value).hex()})"  # exact


def EmitC(tape: Tape, outputs: Any) -> tuple[str, list[str]]:
    """The C source of an extension module (its name left as ``@MODULE@``) whose ``make(python,
    bindings)`` returns the compiled function of ``tape`` and ``outputs``, and the names of the
    bindings (the called functions) in the order ``make`` takes them."""
    ops = tape.ops
    live, _ = LiveValues(tape, outputs)
    names: dict[int, str] = {}
    params = {name: k for k, (name, _) in enumerate(tape.params)}
    vectors = {name: j for j, (name, _) in enumerate(tape.vectors)}
    for index, op in enumerate(ops):
        if op.code == "in" and op.args[0] in vectors:
            names[index] = f"bv_{vectors[op.args[0]]}_{op.args[1]}"
        elif op.code == "in":
            names[index] = f"in_{params[op.args[0]]}_{op.args[1]}"
        else:
            names[index] = f"t{index}"
    used_inputs = {(params[op.args[0]], op.args[1]): names[index]
                   for index, op in enumerate(ops)
                   if op.code == "in" and live[index] and op.args[0] in params}
    used_vectors = {(vectors[op.args[0]], op.args[1]): names[index]
                    for index, op in enumerate(ops)
                    if op.code == "in" and live[index] and op.args[0] in vectors}

    def Operand(a) -> str:
        return _CConst(a[1]) if isinstance(a, tuple) else names[a]

    bindings: list[str] = [name for name, _ in tape.vectors]  # the bound vectors first
    body: list[str] = []
    emit = body.append
    emit(f"    if (kwnames != NULL || nargs != {len(tape.params)}) goto fallback;")
    for k, (name, size) in enumerate(tape.params):
        if size is None:
            emit(f"    PyObject *const p_{k} = args[{k}];  /* {name} */")
        elif size:
            emit(f"    PyObject **const it_{k} = mm_items(args[{k}], {size});  /* {name} */")
            emit(f"    if (it_{k} == NULL) goto fallback;")
            for i in range(size):
                if (k, i) in used_inputs:
                    _EmitFloat(emit, used_inputs[k, i], f"it_{k}[{i}]", "goto fallback;")
    for j, (name, size) in enumerate(tape.vectors):
        if size:
            emit(f"    PyObject **const bv_{j} = mm_items(PyTuple_GET_ITEM(bindings, {j}), "
                 f"{size});  /* {name} */")
            emit(f"    if (bv_{j} == NULL) goto fallback;")
            for i in range(size):
                if (j, i) in used_vectors:
                    _EmitFloat(emit, used_vectors[j, i], f"bv_{j}[{i}]", "goto fallback;")
    for index, op in enumerate(ops):
        if not live[index] or op.code in ("in", "item"):
            continue
        code, args = op.code, op.args
        target = names[index]
        if code in _COMPARISONS:
            emit(f"    const int {target} = {Operand(args[0])} {_C_INFIX[code]} "
                 f"{Operand(args[1])};")
        elif code in _C_INFIX:
            emit(f"    const double {target} = {Operand(args[0])} {_C_INFIX[code]} "
                 f"{Operand(args[1])};")
        elif code == "div":
            a, b = Operand(args[0]), Operand(args[1])
            if not (isinstance(args[1], tuple) and args[1][1] != 0.0):
                emit(f"    if ({b} == 0.0) goto fallback;")
            emit(f"    const double {target} = {a} / {b};")
        elif code == "pow":
            emit(f"    double {target};")
            emit(f"    if (mm_pow({Operand(args[0])}, {Operand(args[1])}, &{target})) "
                 "goto fallback;")
        elif code == "neg":
            emit(f"    const double {target} = -{Operand(args[0])};")
        elif code == "abs":
            emit(f"    const double {target} = __builtin_fabs({Operand(args[0])});")
        elif code == "sqrt":
            x = Operand(args[0])
            emit(f"    const double {target} = __builtin_sqrt({x});")
            emit(f"    if (mm_domain({target}, {x})) goto fallback;")
        elif code in _C_UNARY:
            x = Operand(args[0])
            emit(f"    const double {target} = {code}({x});")
            emit(f"    if (mm_domain({target}, {x})) goto fallback;")
        elif code == "atan2":
            emit(f"    double {target};")
            emit(f"    if (mm_atan2({Operand(args[0])}, {Operand(args[1])}, &{target})) "
                 "goto fallback;")
        elif code == "wrap":
            emit(f"    double {target};")
            emit(f"    if (mm_wrap({Operand(args[0])}, &{target})) goto fallback;")
        elif code == "select":
            emit(f"    const double {target} = {Operand(args[0])} ? {Operand(args[1])} : "
                 f"{Operand(args[2])};")
        elif code == "guard":
            emit(f"    if (!{Operand(args[0])}) goto fallback;")
        elif code == "call":
            binding = op.extra[0]
            if binding not in bindings:
                bindings.append(binding)
            _EmitCall(emit, index, op, bindings.index(binding), live, names, params, Operand)
        else:
            raise ValueError(f"{tape.name}: no C for the instruction {code!r}")
    emit("    {")
    emit(f"        PyObject *result = {_COutput(outputs, Operand, ops)};")
    emit("        return result;")
    emit("    }")
    emit("fallback:")
    emit("    ((MMFunction *)callable)->fallbacks++;")
    emit("    return PyObject_Vectorcall(((MMFunction *)callable)->fallback, args, nargsf, "
         "kwnames);")
    source = (_C_PREAMBLE + "\nstatic PyObject *\nmm_body(PyObject *callable, PyObject *const "
              "*args, size_t nargsf, PyObject *kwnames)\n{\n"
              "    PyObject *const bindings = ((MMFunction *)callable)->bindings;\n"
              "    const Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);\n"
              "    (void)bindings;\n" + "\n".join(body) + "\n}\n" + _C_MODULE)
    return source, bindings


def _EmitCall(emit, index, op, binding_index, live, names, params, Operand):
    """A call: its tuples of operands, the call through the bound object, the unpacking of its
    live outputs as the Python function unpacks them (the rows it reads, checked for length)."""
    _, count, rows = op.extra
    items = list(range(index + 1, index + 1 + count))
    for j in items:
        if live[j]:
            emit(f"    double {names[j]};")
    emit("    {")
    parts, tuples = [], []
    for k, a in enumerate(op.args):
        if isinstance(a, Param):
            parts.append(f"p_{params[a.name]}")
            continue
        values = ", ".join(Operand(x) for x in a) or "0.0"
        emit(f"        const double a{k}[] = {{{values}}};")
        emit(f"        PyObject *x{k} = mm_tuple(a{k}, {len(a)});")
        emit(f"        if (x{k} == NULL) {{ {' '.join(f'Py_XDECREF({x});' for x in tuples)} "
             "return NULL; }")
        parts.append(f"x{k}")
        tuples.append(f"x{k}")
    emit(f"        PyObject *argv[] = {{{', '.join(parts) or 'NULL'}}};")
    emit(f"        PyObject *res = PyObject_Vectorcall(PyTuple_GET_ITEM(bindings, "
         f"{binding_index}), argv, {len(parts)}, NULL);")
    for x in tuples:
        emit(f"        Py_DECREF({x});")
    emit("        if (res == NULL) { if (mm_recover()) goto fallback; return NULL; }")
    if any(live[j] for j in items):
        failed = "{ Py_DECREF(res); goto fallback; }"
        if rows is None:
            emit(f"        PyObject **const o = mm_items(res, {count});")
            emit(f"        if (o == NULL) {failed}")
            for k, j in enumerate(items):
                if live[j]:
                    _EmitFloat(emit, names[j], f"o[{k}]", failed, declare=False)
        else:
            emit(f"        PyObject **const o = mm_items(res, {len(rows)});")
            emit(f"        if (o == NULL) {failed}")
            start = 0
            for k, length in enumerate(rows):
                row = items[start:start + length]
                start += length
                if not (length and any(live[j] for j in row)):
                    continue
                emit(f"        PyObject **const o{k} = mm_items(o[{k}], {length});")
                emit(f"        if (o{k} == NULL) {failed}")
                for i, j in enumerate(row):
                    if live[j]:
                        _EmitFloat(emit, names[j], f"o{k}[{i}]", failed, declare=False)
    emit("        Py_DECREF(res);")
    emit("    }")


def _EmitFloat(emit, name, item, failed, declare=True):
    """``name`` = the Python float ``item`` (a float or a subclass, as the Python function's
    arithmetic takes it); anything else: ``failed``."""
    indent = "    " if declare else "        "
    emit(f"{indent}if (!PyFloat_Check({item})) {failed}")
    emit(f"{indent}{'const double ' if declare else ''}{name} = PyFloat_AS_DOUBLE({item});")


def _COutput(value, Operand, ops) -> str:
    if isinstance(value, Var):
        if ops[value.index].code in _COMPARISONS:
            return f"PyBool_FromLong({Operand(value.index)})"
        return f"PyFloat_FromDouble({Operand(value.index)})"
    if isinstance(value, (list, tuple)):
        items = ", ".join(_COutput(v, Operand, ops) for v in value)
        return f"mm_pack({len(value)}, (PyObject *[]){{{items or 'NULL'}}})"
    return f"PyFloat_FromDouble({_CConst(float(value))})"


_C_PREAMBLE = r"""/* Generated by mm_drake.codegen.compiled from a traced implementation: the same
   operations as the generated Python function, on IEEE doubles. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <float.h>
#include <stddef.h>

#ifndef Py_TPFLAGS_HAVE_VECTORCALL
#define Py_TPFLAGS_HAVE_VECTORCALL _Py_TPFLAGS_HAVE_VECTORCALL
#endif

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    PyObject *dict;
    PyObject *fallback;  /* the generated Python function */
    PyObject *bindings;  /* the objects the calls call, in order */
    Py_ssize_t fallbacks;  /* calls handed to the Python function (under the GIL) */
} MMFunction;

/* The items of a list or tuple of n items (borrowed); NULL (fall back) for anything else. */
static PyObject *mm_no_items[1];

static PyObject **mm_items(PyObject *seq, Py_ssize_t n)
{
    if (!(PyList_CheckExact(seq) || PyTuple_CheckExact(seq))) return NULL;
    if (PySequence_Fast_GET_SIZE(seq) != n) return NULL;
    return n ? PySequence_Fast_ITEMS(seq) : mm_no_items;
}

static PyObject *mm_tuple(const double *v, Py_ssize_t n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *x = PyFloat_FromDouble(v[i]);
        if (x == NULL) { Py_DECREF(t); return NULL; }
        PyTuple_SET_ITEM(t, i, x);
    }
    return t;
}

/* A tuple of n new references (stolen); NULL if any is NULL. */
static PyObject *mm_pack(Py_ssize_t n, PyObject **items)
{
    PyObject *t = NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (items[i] == NULL) goto failed;
    }
    t = PyTuple_New(n);
    if (t == NULL) goto failed;
    for (Py_ssize_t i = 0; i < n; i++) PyTuple_SET_ITEM(t, i, items[i]);
    return t;
failed:
    for (Py_ssize_t i = 0; i < n; i++) Py_XDECREF(items[i]);
    return NULL;
}

/* After a call raised: an Exception is left to the Python function to raise again (with its
   traceback); anything else (KeyboardInterrupt, SystemExit) propagates now. */
static int mm_recover(void)
{
    if (PyErr_ExceptionMatches(PyExc_Exception)) { PyErr_Clear(); return 1; }
    return 0;
}

/* What Python's math module refuses: a NaN from a non-NaN argument, an infinity from a finite
   one (math domain and range errors). */
static inline int mm_domain(double r, double x)
{
    return (isnan(r) && !isnan(x)) || (isinf(r) && isfinite(x));
}

/* Python's float ** float where it is C's pow: finite operands, a positive base (or a negative
   one with an integer exponent), a finite non-subnormal result; else fall back. */
static int mm_pow(double v, double w, double *out)
{
    int negate = 0;
    if (!isfinite(v) || !isfinite(w) || v == 0.0) return 1;
    if (w == 0.0) { *out = 1.0; return 0; }
    if (v < 0.0) {
        if (w != floor(w)) return 1;
        v = -v;
        negate = fmod(fabs(w), 2.0) == 1.0;
    }
    if (v == 1.0) { *out = negate ? -1.0 : 1.0; return 0; }
    double r = pow(v, w);
    if (!isfinite(r) || (r != 0.0 && fabs(r) < DBL_MIN)) return 1;
    *out = negate ? -r : r;
    return 0;
}

/* math.atan2 for finite operands (Python's own rule at y = 0, C's atan2 elsewhere). */
static int mm_atan2(double y, double x, double *out)
{
    if (!isfinite(x) || !isfinite(y)) return 1;
    if (y == 0.0) {
        *out = copysign(1.0, x) == 1.0 ? copysign(0.0, y) : copysign(3.14159265358979323846, y);
        return 0;
    }
    *out = atan2(y, x);
    return 0;
}

/* math.remainder(x, 2 pi) for finite x: the exact IEEE remainder (x minus the nearest multiple
   of 2 pi, the even one on a tie), with the sign of x at zero. */
static int mm_wrap(double x, double *out)
{
    const double y = 6.283185307179586;
    if (!isfinite(x)) return 1;
    double ax = fabs(x), m = fmod(ax, y), c = y - m, r;
    if (m < c) r = m;
    else if (m > c) r = -c;
    else r = m - 2.0 * fmod(0.5 * (ax - m), y);
    *out = copysign(1.0, x) * r;
    return 0;
}
"""

_C_MODULE = r"""
static void mm_dealloc(MMFunction *self)
{
    PyObject_GC_UnTrack(self);
    Py_CLEAR(self->dict);
    Py_CLEAR(self->fallback);
    Py_CLEAR(self->bindings);
    PyObject_GC_Del(self);
}

static int mm_traverse(MMFunction *self, visitproc visit, void *arg)
{
    Py_VISIT(self->dict);
    Py_VISIT(self->fallback);
    Py_VISIT(self->bindings);
    return 0;
}

static int mm_clear(MMFunction *self)
{
    Py_CLEAR(self->dict);
    Py_CLEAR(self->fallback);
    Py_CLEAR(self->bindings);
    return 0;
}

static PyObject *mm_repr(MMFunction *self)
{
    return PyUnicode_FromFormat("<compiled mm_drake-generated function %R>", self->fallback);
}

static PyObject *mm_get_fallbacks(MMFunction *self, void *closure)
{
    return PyLong_FromSsize_t(self->fallbacks);
}

static PyGetSetDef mm_getset[] = {
    {"__dict__", PyObject_GenericGetDict, PyObject_GenericSetDict, NULL, NULL},
    {"fallbacks", (getter)mm_get_fallbacks, NULL,
     "how many calls were handed to the generated Python function", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject MMFunction_Type = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "mm_drake.codegen.CompiledFunction",
    .tp_basicsize = sizeof(MMFunction),
    .tp_dealloc = (destructor)mm_dealloc,
    .tp_vectorcall_offset = offsetof(MMFunction, vectorcall),
    .tp_repr = (reprfunc)mm_repr,
    .tp_call = PyVectorcall_Call,
    .tp_getattro = PyObject_GenericGetAttr,
    .tp_setattro = PyObject_GenericSetAttr,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_traverse = (traverseproc)mm_traverse,
    .tp_clear = (inquiry)mm_clear,
    .tp_getset = mm_getset,
    .tp_dictoffset = offsetof(MMFunction, dict),
};

static PyObject *mm_make(PyObject *module, PyObject *args)
{
    PyObject *fallback, *bindings;
    if (!PyArg_ParseTuple(args, "OO!", &fallback, &PyTuple_Type, &bindings)) return NULL;
    MMFunction *self = PyObject_GC_New(MMFunction, &MMFunction_Type);
    if (self == NULL) return NULL;
    self->vectorcall = mm_body;
    self->dict = NULL;
    Py_INCREF(fallback);
    self->fallback = fallback;
    Py_INCREF(bindings);
    self->bindings = bindings;
    self->fallbacks = 0;
    PyObject_GC_Track(self);
    return (PyObject *)self;
}

static PyMethodDef mm_methods[] = {
    {"make", mm_make, METH_VARARGS, "make(python_function, bindings) -> compiled function"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef mm_module = {
    PyModuleDef_HEAD_INIT, "@MODULE@", NULL, -1, mm_methods,
};

PyMODINIT_FUNC PyInit_@MODULE@(void)
{
    if (PyType_Ready(&MMFunction_Type) < 0) return NULL;
    return PyModule_Create(&mm_module);
}
"""
