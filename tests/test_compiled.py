"""mm_drake.codegen.compiled: generated functions compiled to C.

What must hold: the compiled function returns what the generated Python function returns, bit
for bit (the same IEEE operations in the same order; the C library's math functions, as Python's
math module calls them); wherever Python raises or would behave differently (a failed guard, a
division by zero, a math domain or range error, a power outside the positive numbers, inputs
that are not lists or tuples of floats, a call that raises or returns something else), the call
is handed to the Python function, so errors and their tracebacks are the Python path's; the
modes "auto", "off" and "on" and the on-disk cache behave as documented; the closed loops of the
paper's robot and of TIAGo run compiled without ever falling back.

The tests that need a C compiler and Python's headers are skipped where there are none (then
generated code runs as Python, which the rest of the suite tests).
"""

import inspect
import math
import os
import subprocess
import sys
import threading
import traceback
from dataclasses import replace

import numpy as np
import pytest

from mm_drake import codegen
from mm_drake.codegen import (
    COMPILED_VARIABLE,
    CompiledCodeStatus,
    CompiledCodeUnavailableError,
    Trace,
    UseCompiledCode,
)
from mm_drake.codegen import compiled as compiled_module
from mm_drake.kinematics.scalar import FLOAT, TRACE, Require, Select

try:
    compiled_module._Compiler()
    HAVE_COMPILER = True
except CompiledCodeUnavailableError:
    HAVE_COMPILER = False

needs_compiler = pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler or Python headers")

UNARY = ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt", "exp", "log", "sinh", "cosh",
         "tanh", "wrap")


def _Same(a, b):
    """a and b are the same nested tuples of the same floats, to the bit (signed zeros and NaNs
    included)."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_Same, a, b))
    if isinstance(a, float) and isinstance(b, float):
        return math.copysign(1.0, a) == math.copysign(1.0, b) and (
            a == b or (math.isnan(a) and math.isnan(b)))
    return type(a) is type(b) and a == b


def _Outcome(fn, *args):
    try:
        return ("value", fn(*args))
    except Exception as err:  # noqa: BLE001 - the outcome is compared
        return ("raised", type(err), str(err))


def _AssertSameOutcome(fn, *args):
    got, want = _Outcome(fn, *args), _Outcome(fn.python, *args)
    if got[0] == "value" and want[0] == "value":
        assert _Same(got[1], want[1]), (args, got, want)
    else:
        assert got == want, (args, got, want)


@pytest.fixture(autouse=True)
def compiled_on():
    """Every function generated in these tests is compiled (or the test is skipped)."""
    if not HAVE_COMPILER:
        yield
        return
    with UseCompiledCode("on"):
        yield


# ---- the same bits -----------------------------------------------------------------------------
_SPECIALS = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.0, 3.0, -3.0, 1e-310, -1e-310, 1e-300,
             1e300, -1e300, 710.0, -745.5, 1e22, math.pi, -math.pi, 2 * math.pi, -4 * math.pi,
             3 * math.pi, math.pi / 2, math.inf, -math.inf, math.nan, 0.1, 7.5, -12.25]
_RANDOMS = [float(v) for v in np.random.default_rng(3).standard_normal(40)
            * 10.0 ** np.random.default_rng(4).integers(-3, 4, 40)]

_BINARY = {
    "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b, "pow": lambda a, b: a ** b, "atan2": TRACE.atan2,
    "select_lt": lambda a, b: Select(a < b, a, b), "select_le": lambda a, b: Select(a <= b, b, a),
    "select_gt": lambda a, b: Select(a > b, a * 2.0, b),
    "select_ge": lambda a, b: Select(a >= b, 1.0, b),
}
_UNARY_OPS = {name: getattr(TRACE, name) for name in UNARY}
_UNARY_OPS.update({"neg": lambda a: -a, "abs": abs})


@needs_compiler
@pytest.mark.parametrize("name", sorted(_BINARY) + sorted(_UNARY_OPS))
def test_every_instruction_gives_pythons_bits(name):
    """Each arithmetic operation, math function, comparison and selection (one function each,
    so that one operation's refusal does not hide another) against Python, on values that reach
    their special cases: signed zeros, NaN, ±inf, subnormals, huge arguments, domain edges
    (asin(±1), log(0), sqrt(-0.0)), multiples of π for wrap, negative bases with integer and
    non-integer exponents for **; and on random values of every size."""
    if name in _BINARY:
        op = _BINARY[name]
        fn = Trace(f"op_{name}", lambda tape, x: [op(x[0], x[1])], {"x": 2})
        pairs = [(a, b) for a in _SPECIALS + _RANDOMS for b in _SPECIALS + _RANDOMS[:10]]
    else:
        op = _UNARY_OPS[name]
        fn = Trace(f"op_{name}", lambda tape, x: [op(x[0])], {"x": 1})
        pairs = [(a,) for a in _SPECIALS + _RANDOMS]
    assert fn is not fn.python
    with np.errstate(all="ignore"):
        for args in pairs:
            _AssertSameOutcome(fn, list(args))
    # Many of the values are C's to compute; the special cases go to Python.
    assert len(pairs) - fn.fallbacks > len(pairs) / 4


@needs_compiler
def test_outputs_nest_as_in_python_with_constants_and_comparisons():
    def Implementation(tape, x):
        a, b = x
        return [[a, [b, 2.5]], 3.0, [], a < b, [[a * b]]]

    fn = Trace("nested", Implementation, {"x": 2})
    for args in ([1.0, 2.0], [2.0, 1.0], [math.nan, 0.0]):
        _AssertSameOutcome(fn, args)
    assert fn([1.0, 2.0]) == ((1.0, (2.0, 2.5)), 3.0, (), True, ((2.0,),))
    assert fn.fallbacks == 0


@needs_compiler
def test_generated_dynamics_and_control_give_pythons_bits():
    """TIAGo's closed loop (calls into Drake, guards, thousands of instructions): the compiled
    control law, state derivative, constraint force, outputs and desired pose against their
    Python functions at random states."""
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    loop = replace(TIAGO_EXAMPLE, log_period=None).Build()
    control = loop.controller.ControlFunction()
    dynamics = loop.plant_dynamics
    derivative = dynamics.StateDerivativeFunction()
    force = dynamics.ConstraintForceFunction()
    outputs = loop.model.PlantOutputsFunction()
    rows = loop.trajectory.StackedRowsFunction()
    for fn in (control, derivative, force, outputs, rows):
        assert fn is not fn.python, fn
    ws_c, ws_p = loop.controller_dynamics.CreateWorkspace(), dynamics.CreateWorkspace()
    rng = np.random.default_rng(5)
    q0 = np.array(TIAGO_EXAMPLE.q0)
    for k in range(40):
        q = (q0 + 0.2 * rng.standard_normal(11)).tolist()
        eta = (0.3 * rng.standard_normal(10)).tolist()
        tau = (5.0 * rng.standard_normal(10)).tolist()
        t = 0.5 * k
        d = loop.trajectory.EvalStacked(t)
        assert _Same(control(ws_c, q, eta, d[:6], d[6:12], d[12:]),
                     control.python(ws_c, q, eta, d[:6], d[6:12], d[12:]))
        assert _Same(derivative(ws_p, q, eta, tau), derivative.python(ws_p, q, eta, tau))
        assert _Same(force(ws_p, q, eta, tau), force.python(ws_p, q, eta, tau))
        assert _Same(outputs(q, eta), outputs.python(q, eta))
        assert _Same(rows((t,)), rows.python((t,)))
    assert control.fallbacks == derivative.fallbacks == force.fallbacks == 0


@needs_compiler
def test_closed_loops_run_compiled_and_never_fall_back():
    """The paper example and the TIAGo scenario, simulated with loggers: the generated functions
    of the hot path (control, state derivative, desired pose) and of the logged signals are
    compiled, and none handed a call to Python."""
    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
    from mm_drake.systems.closed_loop import Simulate, _GenerateSignals

    for config in (PAPER_EXAMPLE, TIAGO_EXAMPLE):
        loop = replace(config, duration=1.0).Build()
        Simulate(loop, 1.0, q0=config.q0, eta0=config.eta0, accuracy=config.accuracy)
        fns = [loop.controller.ControlFunction(), loop.plant_dynamics.StateDerivativeFunction(),
               _GenerateSignals(loop.controller.law, loop.controller_dynamics,
                                loop.plant_dynamics)]
        if hasattr(loop.trajectory, "StackedRowsFunction"):
            fns.append(loop.trajectory.StackedRowsFunction())
        for fn in fns:
            assert fn is not fn.python and fn.fallbacks == 0, fn


@needs_compiler
def test_one_compiled_function_in_two_threads_gives_the_sequential_results():
    """The compiled control law of TIAGo called from two threads at once, each with its own
    workspace, the threads forced to switch as often as possible: the same bits as one after
    the other (the compiled function keeps its values on its own stack; a switch can only come
    at its calls into Drake)."""
    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    loop = replace(TIAGO_EXAMPLE, log_period=None).Build()
    control = loop.controller.ControlFunction()
    assert control is not control.python
    rng = np.random.default_rng(11)
    q0 = np.array(TIAGO_EXAMPLE.q0)
    inputs = [[((q0 + 0.2 * rng.standard_normal(11)).tolist(),
                (0.3 * rng.standard_normal(10)).tolist(),
                loop.trajectory.EvalStacked(0.05 * k)) for k in range(300)] for _ in range(2)]

    def Run(i, out):
        ws = loop.controller_dynamics.CreateWorkspace()
        out[i] = [control(ws, q, eta, d[:6], d[6:12], d[12:]) for q, eta, d in inputs[i]]

    sequential = [None, None]
    for i in range(2):
        Run(i, sequential)
    threaded = [None, None]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=Run, args=(i, threaded)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert threaded == sequential and control.fallbacks == 0


# ---- where Python decides ----------------------------------------------------------------------
class _RefusedError(ValueError):
    pass


@needs_compiler
def test_guards_and_errors_raise_from_the_generated_python_with_its_traceback():
    def Implementation(tape, x):
        Require(x[0] > 0.0, _RefusedError, "x must be positive; got", x[0])
        return [TRACE.log(x[0]) / x[1]]

    fn = Trace("guarded", Implementation, {"x": 2})
    assert fn([math.e, 2.0]) == (0.5,)
    with pytest.raises(_RefusedError, match=r"x must be positive; got \(-1.0\)"):
        fn([-1.0, 2.0])
    with pytest.raises(ZeroDivisionError) as info:
        fn([1.0, 0.0])
    # The traceback goes through the generated Python line, as without compiling.
    frames = traceback.extract_tb(info.tb)
    assert frames[-1].filename == fn.filename and "/ x_1" in frames[-1].line
    assert fn.fallbacks == 2


@needs_compiler
def test_inputs_python_would_treat_differently_are_handed_to_python():
    """NumPy arrays and scalars, integers, keywords and wrong lengths: the Python function's
    results and errors."""
    fn = Trace("inputs", lambda tape, x, y: [x[0] * y[0] + x[1], x[1] / y[0]], {"x": 2, "y": 1})
    assert fn.fallbacks == 0
    cases = [([1.5, 2.0], [4.0]), (np.array([1.5, 2.0]), [4.0]), ([3, 2], [4]),
             ([np.float64(1.5), 2.0], (4.0,)), ([1.0, 2.0, 3.0], [4.0]), ([1.0], [4.0]),
             ([1.0, 2.0], [0.0]), ([1.0, 2.0], [np.float64(0.0)]), (None, [1.0])]
    with np.errstate(all="ignore"):
        for args in cases:
            _AssertSameOutcome(fn, *args)
    assert fn(y=[4.0], x=[1.5, 2.0]) == fn.python([1.5, 2.0], [4.0])
    # Integers keep Python's integer arithmetic (the exact product), by the Python function.
    big = 2**60 + 1
    assert fn([big, 0], [3]) == fn.python([big, 0], [3]) and fn([big, 0], [3])[0] == 3 * big


@needs_compiler
def test_calls_that_raise_or_return_something_else_are_handed_to_python():
    log = []

    def Call(ws, values):
        log.append(values)
        if values[0] < 0.0:
            raise RuntimeError("the call refused a negative value")
        if values[0] > 100.0:
            return ["not a float", 1.0]
        return [2.0 * values[0], 1]  # the unused second output may be anything

    def Implementation(tape, ws, x):
        tape.Bind("_call", Call)
        out = tape.Call("_call", [ws, x], 2)
        return [out[0] + 1.0]

    fn = Trace("calling", Implementation, {"ws": None, "x": 1})
    assert fn("ws", [3.0]) == (7.0,) and log == [(3.0,)] and fn.fallbacks == 0
    with pytest.raises(RuntimeError, match="refused a negative value") as info:
        fn("ws", [-1.0])
    assert traceback.extract_tb(info.tb)[-2].filename == fn.filename
    assert log[1:] == [(-1.0,), (-1.0,)]  # tried, then again by the Python function
    with pytest.raises(TypeError, match="can only concatenate str"):
        fn("ws", [200.0])  # 'not a float' + 1.0, in the Python function
    assert fn.fallbacks == 2


# ---- modes and the cache -----------------------------------------------------------------------
def test_mode_off_gives_the_python_function():
    with UseCompiledCode("off"):
        fn = Trace("plain", lambda tape, x: [x[0] + 1.0], {"x": 1})
    assert inspect.isfunction(fn) and not hasattr(fn, "python")


def test_modes_are_checked(monkeypatch):
    with pytest.raises(ValueError, match="mode must be 'auto', 'off' or 'on'"):
        with UseCompiledCode("fast"):
            pass
    with UseCompiledCode("off"):
        assert CompiledCodeStatus().startswith("off")
    monkeypatch.setattr(compiled_module, "_override", None)
    monkeypatch.setenv(COMPILED_VARIABLE, "sometimes")
    with pytest.raises(ValueError, match="MM_DRAKE_COMPILED must be one of"):
        Trace("checked", lambda tape, x: [x[0] + 1.0], {"x": 1})
    monkeypatch.setenv(COMPILED_VARIABLE, "off")
    assert inspect.isfunction(Trace("checked", lambda tape, x: [x[0] + 1.0], {"x": 1}))


def test_without_a_compiler_auto_falls_back_and_on_refuses(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(compiled_module, "_modules", {})
    with UseCompiledCode("auto"):
        fn = Trace("no_compiler", lambda tape, x: [x[0] * 3.0], {"x": 1})
        assert inspect.isfunction(fn) and fn([2.0]) == (6.0,)
        assert "not available" in CompiledCodeStatus()
    with UseCompiledCode("on"), pytest.raises(CompiledCodeUnavailableError,
                                              match="no C compiler"):
        Trace("no_compiler", lambda tape, x: [x[0] * 3.0], {"x": 1})


@needs_compiler
def test_a_failed_compilation_warns_and_runs_python_or_raises_in_mode_on(monkeypatch, tmp_path):
    monkeypatch.setenv(codegen.CACHE_DIR_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.setattr(compiled_module, "_FLAGS",
                        compiled_module._FLAGS + ("-fno-such-option-for-the-test",))
    with UseCompiledCode("auto"), pytest.warns(UserWarning, match="the C compiler failed"):
        fn = Trace("failing", lambda tape, x: [x[0] - 1.0], {"x": 1})
    assert inspect.isfunction(fn) and fn([3.0]) == (2.0,)
    with UseCompiledCode("on"), pytest.raises(CompiledCodeUnavailableError) as info:
        Trace("failing", lambda tape, x: [x[0] - 1.0], {"x": 1})
    assert info.value.failed and "-fno-such-option-for-the-test" in str(info.value)


@needs_compiler
def test_cache_folder_is_used_and_reloaded_without_compiling(monkeypatch, tmp_path):
    monkeypatch.setenv(codegen.CACHE_DIR_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.setattr(compiled_module, "_modules", {})

    def Make():
        return Trace("cached", lambda tape, x: [x[0] * x[0] + 0.5], {"x": 1})

    fn = Make()
    files = list((tmp_path / "cache" / "compiled").glob("_mm_drake_cached_*"))
    assert len(files) == 1 and fn([3.0]) == (9.5,)
    # Another process (here: an empty in-memory table) loads the file, compiling nothing.
    monkeypatch.setattr(compiled_module, "_modules", {})
    monkeypatch.setattr(compiled_module.subprocess, "run", _NoCompiler)
    again = Make()
    assert again is not fn and again([2.0]) == (4.5,)


def _NoCompiler(*args, **kwargs):
    raise AssertionError("the cached module should have been loaded, not compiled")


@needs_compiler
def test_compiled_functions_read_like_the_generated_python():
    fn = Trace("c_readable", lambda tape, x: [x[0] * x[1] + 1.0], {"x": 2},
               doc="a small function for the test")
    assert inspect.getsource(fn) == fn.source == fn.python.source
    assert fn.__doc__ == "a small function for the test" and fn.__name__ == "c_readable"
    assert fn.filename == fn.python.filename
    assert "PyInit__mm_drake_c_readable_" in fn.c_source
    assert "compiled mm_drake-generated function" in repr(fn)


@needs_compiler
def test_fresh_processes_compile_into_the_given_cache_and_rebuild_a_damaged_file(tmp_path):
    program = ("from mm_drake.codegen import Trace, CompiledCodeStatus\n"
               "fn = Trace('child', lambda tape, x: [x[0] + 2.0], {'x': 1})\n"
               "print(fn([1.0])[0], type(fn).__name__)\n")
    env = {**os.environ, COMPILED_VARIABLE: "on",
           codegen.CACHE_DIR_VARIABLE: str(tmp_path / "cache")}

    def Child():
        proc = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                              env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.split() == ["3.0", "CompiledFunction"]
        files = list((tmp_path / "cache" / "compiled").glob("_mm_drake_child_*"))
        assert len(files) == 1
        return files[0]

    built = Child()
    good = built.read_bytes()
    built.write_bytes(b"not a shared object")  # no process has it loaded now
    assert Child() == built and built.read_bytes() == good


def test_generic_equals_generated_for_floats_in_both_modes():
    """The one implementation on floats, the generated Python and (where available) the compiled
    function agree bit for bit."""
    def Implementation(kind, x):
        a, b = x
        r = kind.sqrt(a * a + b * b)
        return [kind.atan2(b, a), r, Select(r > 1.0, kind.log(r), 0.0), kind.wrap(7.0 * a)]

    for mode in ("off", "auto"):
        with UseCompiledCode(mode):
            fn = Trace(f"generic_{mode}", lambda tape, x: Implementation(TRACE, x), {"x": 2})
        for a, b in (np.random.default_rng(9).standard_normal((50, 2)) * 3.0).tolist():
            assert _Same(fn([a, b]), tuple(Implementation(FLOAT, [a, b])))
