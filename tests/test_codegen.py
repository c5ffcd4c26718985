"""mm_drake.codegen: tracing one scalar-generic implementation into straight-line float code.

What must hold: the generated function computes what the implementation computes on floats (the
same operations in the same order: bit for bit), constants are folded and values numbered so
that structural zeros and repeated subexpressions cost nothing, calls and guards keep their
program order, decisions on values are refused unless made through Select/Require, and the
generated source can be read: inspect finds it, a traceback shows its lines, it can be written
to a folder.
"""

import inspect
import math
import os
import re
import subprocess
import sys
import traceback

import numpy as np
import pytest

from mm_drake.codegen import (
    GENERATED_DIR_VARIABLE,
    GeneratedSources,
    Tape,
    Trace,
    TracingError,
    WriteGeneratedSources,
)
from mm_drake.kinematics import algebra
from mm_drake.kinematics.scalar import FLOAT, TRACE, Require, Select


def _Operations(fn):
    """The operations in the generated function's body (after the argument unpacking): its
    arithmetic operators and math calls, however they are grouped into lines."""
    body = "\n".join(fn.source.splitlines()[1:])
    return re.findall(r" [-+*/] |_m\.\w+\(|\*\*", body)


def test_constants_fold_and_structural_zeros_vanish():
    def Implementation(tape, x):
        a, b = x
        zero = 0.0 * a  # a structural zero
        minus_a = -a
        return [a * 1.0 + zero, (b + 0.0) * 2.0 * 3.0, -minus_a, 2.0 ** 3.0, a - a]

    fn = Trace("folds", Implementation, {"x": 2})
    assert fn([1.5, -2.0]) == (1.5, -12.0, 1.5, 8.0, 0.0)
    # Only b * 2.0 and (b * 2.0) * 3.0 are computed; everything else was folded away.
    assert len(_Operations(fn)) == 2, fn.source


def test_values_are_numbered_and_dead_code_is_dropped():
    def Implementation(tape, x):
        a, b = x
        s1 = TRACE.sin(a + b)
        s2 = TRACE.sin(b + a)  # the same value: commutative add, then the same sin
        unused = TRACE.cos(a) * TRACE.exp(b)  # never returned
        del unused
        return [s1 * s2, a * b, b * a]

    fn = Trace("numbered", Implementation, {"x": 2})
    ops = _Operations(fn)
    assert ops.count("_m.sin(") == 1 and "_m.cos(" not in ops and "_m.exp(" not in ops
    assert ops.count(" * ") == 2, fn.source  # s1*s2 and a*b (b*a reuses it)
    out = fn([0.3, 0.4])
    assert out == (math.sin(0.7) ** 2, 0.3 * 0.4, 0.3 * 0.4)


def test_generated_code_equals_the_generic_implementation_bit_for_bit():
    # The one implementation of an SPD solve and a determinant, traced, against the same code
    # run on floats.
    rng = np.random.default_rng(0)
    size = 4

    def Generic(values, kind):
        M = [[values[i * size + j] for j in range(size)] for i in range(size)]
        r = values[size * size:]
        return algebra.SolveSPD(M, r) + [algebra.Det(M)]

    fn = Trace("spd", lambda tape, v: Generic(v, TRACE), {"v": size * size + size})
    for _ in range(20):
        A = rng.standard_normal((size, size))
        M = A @ A.T + size * np.eye(size)
        values = M.ravel().tolist() + rng.standard_normal(size).tolist()
        assert list(fn(values)) == Generic(values, FLOAT)
        np.testing.assert_allclose(fn(values)[:size], np.linalg.solve(M, values[size * size:]),
                                   rtol=1e-12)


def test_guards_raise_the_bound_error_with_the_values():
    class NegativeError(ValueError):
        pass

    def Implementation(tape, x):
        Require(x[0] > 0.0, NegativeError, "x must be positive: got", x[0])
        return [TRACE.sqrt(x[0])]

    fn = Trace("guarded", Implementation, {"x": 1}, bindings={"NegativeError": NegativeError})
    assert fn([4.0]) == (2.0,)
    with pytest.raises(NegativeError, match=r"x must be positive: got \(-1.0\)$"):
        fn([-1.0])
    # The same words as the generic implementation on floats.
    with pytest.raises(NegativeError) as generic:
        Require(-1.0 > 0.0, NegativeError, "x must be positive: got", -1.0)
    with pytest.raises(NegativeError) as generated:
        fn([-1.0])
    assert str(generated.value) == str(generic.value)
    # The traceback shows the generated line that raised.
    try:
        fn([-1.0])
    except NegativeError:
        text = traceback.format_exc()
    assert "raise NegativeError(" in text and fn.filename in text


def test_select_is_a_conditional_expression():
    def Implementation(tape, x):
        return [Select(x[0] < 1.0, 2.0 * x[0], x[0] * x[0])]

    fn = Trace("selected", Implementation, {"x": 1})
    assert fn([0.5]) == (1.0,) and fn([3.0]) == (9.0,)
    assert " if " in fn.source


def test_calls_keep_their_order_and_take_opaque_arguments():
    log = []

    def Record(ws, values):
        log.append((ws, values))
        return [sum(values), len(log)]

    def Implementation(tape, ws, x):
        tape.Bind("_record", Record)
        first = tape.Call("_record", [ws, x], 2)
        second = tape.Call("_record", [ws, [first[0], 1.0]], 2)
        return [second[0]]  # the first call's count output is unused, the call still happens

    fn = Trace("calls", Implementation, {"ws": None, "x": 2})
    assert fn("workspace", [1.0, 2.0]) == (4.0,)
    assert log == [("workspace", (1.0, 2.0)), ("workspace", (3.0, 1.0))]


def test_decisions_on_traced_values_are_refused():
    def Branching(tape, x):
        return [x[0] if x[0] > 0 else -x[0]]

    with pytest.raises(TracingError, match="no truth value"):
        Trace("branching", Branching, {"x": 1})
    with pytest.raises(TracingError, match="no float value"):
        Trace("floating", lambda tape, x: [math.sin(x[0])], {"x": 1})
    tape = Tape("t")
    (v,) = tape.Input("v", 1)
    with pytest.raises(TracingError, match="cannot trace an operand of type str"):
        v + "1"


def test_non_finite_constants_are_valid_python():
    fn = Trace("limits", lambda tape, x: [x[0] + math.inf, x[0] * 0.0 + math.nan],
               {"x": 1})
    out = fn([1.0])
    assert out[0] == math.inf and math.isnan(out[1])


def test_generated_source_is_registered_readable_and_written_out(tmp_path):
    fn = Trace("readable", lambda tape, x: [x[0] * x[1] + 1.0], {"x": 2},
               doc="a small function for the test")
    assert inspect.getsource(fn) == fn.source
    assert fn.__doc__ == "a small function for the test"
    assert GeneratedSources()[fn.filename] == fn.source
    paths = WriteGeneratedSources(tmp_path / "generated")
    written = [p for p in paths if p.name.startswith("readable_")]
    assert len(written) == 1 and written[0].read_text() == fn.source
    # Compiling twice the same source reuses one registered file name.
    again = Trace("readable", lambda tape, x: [x[0] * x[1] + 1.0], {"x": 2},
                  doc="a small function for the test")
    assert again.filename == fn.filename and again([2.0, 3.0]) == (7.0,)


def test_environment_variable_writes_real_files_that_tracebacks_name(tmp_path):
    folder = tmp_path / "gen"
    program = (
        "from mm_drake.codegen import Trace\n"
        "fn = Trace('from_file', lambda tape, x: [1.0 / x[0]], {'x': 1})\n"
        "print(fn.filename)\n"
        "fn([0.0])\n"
    )
    env = {**os.environ, GENERATED_DIR_VARIABLE: str(folder)}
    proc = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                          env=env, timeout=120)
    filename = proc.stdout.strip().splitlines()[0]
    assert filename.startswith(str(folder)) and filename.endswith(".py")
    assert "ZeroDivisionError" in proc.stderr
    assert f'File "{filename}"' in proc.stderr and "return ((1.0 / x_0),)" in proc.stderr


def test_generated_dynamics_name_their_origin(dynamics):
    # The plant's state derivative is traced from reduced.StateDerivative (eq. 8's EtaDot): its
    # source says so; with the rigid-body tree (the default) it holds the tree's algorithms and
    # reads only the mass scale from the workspace, with Drake's calls it calls Drake once
    # through the workspace.
    fn = dynamics.StateDerivativeFunction()
    assert dynamics.multibody_dynamics.rigid_body_terms == "tree"
    assert "generated from reduced.StateDerivative" in fn.source
    assert fn.source.count("_mass_scale(ws") == 1
    assert "_mass_matrix_and_inverse_dynamics(" not in fn.source
    assert "raise NotPositiveDefiniteError(" in fn.source
    from mm_drake.dynamics.multibody import MultibodyDynamics
    from mm_drake.dynamics.reduced import ReducedDynamics

    mb = dynamics.multibody_dynamics
    with_drake = ReducedDynamics(dynamics.model, MultibodyDynamics(
        mb.plant, end_effector=mb.end_effector, position_order=mb.position_order,
        rigid_body_terms="drake"))
    fn = with_drake.StateDerivativeFunction()
    assert fn.source.count("_mass_matrix_and_inverse_dynamics(ws,") == 1
    assert "_mass_scale(" not in fn.source
