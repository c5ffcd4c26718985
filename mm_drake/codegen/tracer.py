"""Tracing scalars: run a scalar-generic implementation once on :class:`Var` inputs and record
the arithmetic it does as straight-line code.

mm_drake writes each equation once, on Python scalars of any type (float, AutoDiffXd, symbolic
Expression). The float hot path is not written a second time: :func:`Trace` calls that same
implementation with ``Var`` inputs, each operation on a ``Var`` appends one instruction to a
:class:`Tape`, and :mod:`mm_drake.codegen.source` turns the tape into a Python function of
floats. On the way the tape

- folds constants (``x * 0.0 -> 0.0``, ``x + 0.0 -> x``, ``2.0 * 3.0 -> 6.0``): structural zeros
  of the model (a DH table's right angles, a base's constant rows) cost nothing at run time;
- numbers values (an operation already on the tape with the same operands is reused): common
  subexpressions, such as the trigonometry shared by r, B and Ḃη, are computed once;
- keeps calls out of the model that must run at run time (Drake's ``MultibodyPlant``
  functions) as opaque :meth:`Tape.Call` instructions, in program order;
- records guards (:meth:`Tape.Guard`: ``if not cond: raise Error(message)``) and selections
  (:meth:`Tape.Select`: ``a if cond else b``) where the implementation must decide on a value.

A ``Var`` refuses to be used as a truth value (``if x > 0`` on a traced value cannot be turned
into straight-line code): implementations decide on values only through
:func:`mm_drake.kinematics.scalar.Select` and :func:`mm_drake.kinematics.scalar.Require`,
which do the right thing for every scalar type.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from numbers import Real
from types import SimpleNamespace
from typing import NoReturn

__all__ = ["Cond", "Param", "Tape", "TracingError", "Var", "TRACE_MATH"]


class TracingError(TypeError):
    """An implementation did something a traced value cannot do (branch on it, convert it to a
    float): it is not straight-line code in that scalar."""


@dataclass(frozen=True)
class Param:
    """An opaque argument of the generated function (e.g. a workspace), passed to calls of
    the tape it belongs to."""

    name: str
    tape: object = field(default=None, compare=False, repr=False)


@dataclass
class _Op:
    code: str
    args: tuple
    effect: bool = False  # calls and guards are always kept, in program order
    extra: object = None  # call: (binding name, output count); guard: (error name, message)


@dataclass
class Tape:
    """The instructions recorded while tracing one function (see the module docstring)."""

    name: str
    ops: list = field(default_factory=list)
    params: list = field(default_factory=list)  # (name, size or None for a Param)
    bindings: dict = field(default_factory=dict)  # global name -> object
    vectors: list = field(default_factory=list)  # (name, size): bound vectors (BoundVector)
    _memo: dict = field(default_factory=dict)

    # ---- inputs ------------------------------------------------------------------------
    def Input(self, name: str, size: int) -> list:
        """``size`` Vars for a vector argument ``name`` of the generated function."""
        _CheckName(name)
        self.params.append((name, int(size)))
        return [self._Add("in", (name, i)) for i in range(int(size))]

    def BoundVector(self, name: str, values: Sequence[float]) -> list:
        """Vars for a vector ``name`` the generated function is bound to: a global of its code
        (bound to ``values``), not an argument, and never folded into the code, so the same
        code serves other values (:func:`mm_drake.codegen.Rebind`): run-time numbers such as
        a control law's gains."""
        values = tuple(float(v) for v in values)
        self.Bind(name, values)
        self.vectors.append((name, len(values)))
        return [self._Add("in", (name, i)) for i in range(len(values))]

    def Opaque(self, name: str) -> Param:
        """An opaque argument ``name`` (passed through to :meth:`Call`s unchanged)."""
        _CheckName(name)
        self.params.append((name, None))
        return Param(name, self)

    def Bind(self, name: str, value: object) -> str:
        """Makes ``value`` a global ``name`` of the generated function; returns the name."""
        _CheckName(name)
        if name in self.bindings and self.bindings[name] is not value:
            raise ValueError(f"the generated function {self.name!r} binds {name!r} twice")
        self.bindings[name] = value
        return name

    # ---- instructions --------------------------------------------------------------------
    def _Add(self, code, args, effect=False, extra=None):
        if not effect:
            key = (code, args)
            hit = self._memo.get(key)
            if hit is not None:
                return hit
        self.ops.append(_Op(code, args, effect, extra))
        var = (Cond if code in _COMPARISONS else Var)(self, len(self.ops) - 1)
        if not effect:
            self._memo[key] = var
        return var

    def Call(self, binding: str, args: Iterable[Param | Sequence[float | Var]], num_outputs: int,
             rows: Iterable[int] | None = None) -> list:
        """Records ``binding(*args)`` (args: Params, or sequences of scalars passed as tuples),
        which must return a sequence of ``num_outputs`` floats — or, with ``rows`` (a list of
        lengths adding up to ``num_outputs``), a sequence of that many sequences of those
        lengths (e.g. a matrix's ``tolist()``); returns the Vars of the outputs, flat. Calls are
        kept even when their outputs are unused (they may act on a workspace)."""
        if binding not in self.bindings:
            raise ValueError(f"call of {binding!r}, which is not bound (use Tape.Bind)")
        if rows is not None:
            rows = tuple(int(r) for r in rows)
            if sum(rows) != int(num_outputs):
                raise ValueError(f"rows {rows} do not add up to {num_outputs} outputs")
        packed = []
        for a in args:
            if isinstance(a, Param):
                packed.append(a)
            else:
                packed.append(tuple(self._Operand(v) for v in a))
        call = self._Add("call", tuple(packed), effect=True,
                         extra=(binding, int(num_outputs), rows))
        return [self._Add("item", (call.index, j), effect=True) for j in range(int(num_outputs))]

    def Guard(self, cond: bool | Cond, error: str, message: str,
              values: Iterable[float | Var] = ()) -> None:
        """Records ``if not cond: raise error(message + repr of values)``."""
        if isinstance(cond, bool):
            if not cond:
                raise TracingError(f"a guard of {self.name!r} fails for every input: {message}")
            return
        if not isinstance(cond, Cond) or cond.tape is not self:
            raise TracingError(f"Guard needs a comparison of traced values; got {cond!r}")
        if error not in self.bindings:
            raise ValueError(f"guard error {error!r} is not bound (use Tape.Bind)")
        self._Add("guard", (cond.index, *(self._Operand(v) for v in values)), effect=True,
                  extra=(error, str(message)))

    def Select(self, cond: bool | Cond, a: float | Var, b: float | Var) -> float | Var:
        """``a if cond else b`` (both are evaluated)."""
        if isinstance(cond, bool):
            return a if cond else b
        if not isinstance(cond, Cond) or cond.tape is not self:
            raise TracingError(f"Select needs a comparison of traced values; got {cond!r}")
        oa, ob = self._Operand(a), self._Operand(b)
        if oa == ob:
            return a
        return self._Add("select", (cond.index, oa, ob))

    def _Operand(self, v):
        """A Var's index (int) or a constant (('c', float))."""
        if isinstance(v, Var):
            if v.tape is not self:
                raise TracingError("a Var of another tape was used")
            return v.index
        if isinstance(v, bool) or not isinstance(v, Real):
            raise TracingError(f"cannot trace an operand of type {type(v).__name__}: {v!r}")
        return ("c", float(v))

    def Value(self, operand: int | tuple[str, float]) -> float | Var:
        """A Var or float for an operand (inverse of _Operand)."""
        if isinstance(operand, tuple):
            return operand[1]
        return (Cond if self.ops[operand].code in _COMPARISONS else Var)(self, operand)

    # ---- folding arithmetic ----------------------------------------------------------------
    def Binary(self, code: str, a: float | Var, b: float | Var) -> float | Var:
        a_const = not isinstance(a, Var)
        b_const = not isinstance(b, Var)
        if a_const and b_const:
            return _FOLD[code](float(a), float(b))
        if code == "add":
            if a_const and a == 0.0:
                return b
            if b_const and b == 0.0:
                return a
        elif code == "sub":
            if b_const and b == 0.0:
                return a
            if a_const and a == 0.0:
                return self.Unary("neg", b)
            if a is b:
                return 0.0
        elif code == "mul":
            for c, other in ((a, b), (b, a)):
                if not isinstance(c, Var):
                    if c == 0.0:
                        return 0.0
                    if c == 1.0:
                        return other
                    if c == -1.0:
                        return self.Unary("neg", other)
        elif code == "div":
            if b_const:
                if b == 1.0:
                    return a
                if b == -1.0:
                    return self.Unary("neg", a)
            if a_const and a == 0.0:
                return 0.0
        elif code == "pow":
            if b_const:
                if b == 1.0:
                    return a
                if b == 2.0:
                    return self.Binary("mul", a, a)
                if b == 0.0:
                    return 1.0
                if b == -1.0:
                    return self.Binary("div", 1.0, a)
        # Negations move outward until an addition or subtraction absorbs them (each rule is
        # exact in IEEE arithmetic: the generated code computes the same bits).
        na, nb = self._Negated(a), self._Negated(b)
        if na is not None or nb is not None:
            if code == "add":
                if nb is not None:
                    return self.Binary("sub", a, nb)  # a + (-b) = a - b
                return self.Binary("sub", b, na)  # (-a) + b = b - a
            if code == "sub":
                if nb is not None:
                    return self.Binary("add", a, nb)  # a - (-b) = a + b
                return self.Unary("neg", self.Binary("add", na, b))  # -a - b = -(a + b)
            if code in ("mul", "div"):
                inner = self.Binary(code, a if na is None else na, b if nb is None else nb)
                return inner if (na is not None and nb is not None) else self.Unary("neg",
                                                                                    inner)
        oa, ob = self._Operand(a), self._Operand(b)
        if code in ("add", "mul") and _Key(ob) < _Key(oa):
            oa, ob = ob, oa
        return self._Add(code, (oa, ob))

    def _Negated(self, v):
        """x if v is the instruction -x, else None."""
        if isinstance(v, Var):
            op = self.ops[v.index]
            if op.code == "neg":
                return self.Value(op.args[0])
        return None

    def Unary(self, code: str, a: float | Var) -> float | Var:
        if not isinstance(a, Var):
            return _FOLD[code](float(a))
        if code == "neg":
            op = self.ops[a.index]
            if op.code == "neg":
                return self.Value(op.args[0])
        return self._Add(code, (a.index,))

    def Compare(self, code: str, a: float | Var, b: float | Var) -> bool | Cond:
        if not isinstance(a, Var) and not isinstance(b, Var):
            return _FOLD[code](float(a), float(b))
        return self._Add(code, (self._Operand(a), self._Operand(b)))


def _Key(operand):
    return (1, operand[1]) if isinstance(operand, tuple) else (0, operand)


def _CheckName(name):
    if not (isinstance(name, str) and name.isidentifier() and not name.startswith("t_")):
        raise ValueError(f"not a usable name in generated code: {name!r}")


_COMPARISONS = frozenset({"lt", "le", "gt", "ge"})

_FOLD = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b,
    "pow": lambda a, b: a**b,
    "atan2": math.atan2,
    "lt": lambda a, b: a < b,
    "le": lambda a, b: a <= b,
    "gt": lambda a, b: a > b,
    "ge": lambda a, b: a >= b,
    "neg": lambda a: -a,
    "abs": abs,
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "asin": math.asin,
    "acos": math.acos,
    "atan": math.atan,
    "sqrt": math.sqrt,
    "exp": math.exp,
    "log": math.log,
    "sinh": math.sinh,
    "cosh": math.cosh,
    "tanh": math.tanh,
    "wrap": lambda a: math.remainder(a, 2.0 * math.pi),
}

#: The unary functions a traced implementation may call (through :data:`TRACE_MATH`).
UNARY_FUNCTIONS = ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt", "exp", "log", "sinh",
                   "cosh", "tanh", "wrap")


class Var:
    """A traced scalar: one value of the generated function, as an index into its tape."""

    __slots__ = ("tape", "index")
    # numpy: do not try to make arrays of Vars in binary operations with numpy scalars; let
    # Var's own reflected operators run.
    __array_ufunc__ = None

    def __init__(self, tape: Tape, index: int) -> None:
        self.tape = tape
        self.index = index

    def __add__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("add", self, o)

    def __radd__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("add", o, self)

    def __sub__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("sub", self, o)

    def __rsub__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("sub", o, self)

    def __mul__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("mul", self, o)

    def __rmul__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("mul", o, self)

    def __truediv__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("div", self, o)

    def __rtruediv__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("div", o, self)

    def __pow__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("pow", self, o)

    def __rpow__(self, o: float | Var) -> float | Var:
        return self.tape.Binary("pow", o, self)

    def __neg__(self) -> Var:
        return self.tape.Unary("neg", self)

    def __pos__(self) -> Var:
        return self

    def __abs__(self) -> Var:
        return self.tape.Unary("abs", self)

    def __lt__(self, o: float | Var) -> Cond:
        return self.tape.Compare("lt", self, o)

    def __le__(self, o: float | Var) -> Cond:
        return self.tape.Compare("le", self, o)

    def __gt__(self, o: float | Var) -> Cond:
        return self.tape.Compare("gt", self, o)

    def __ge__(self, o: float | Var) -> Cond:
        return self.tape.Compare("ge", self, o)

    # The methods numpy's object-array ufuncs call (np.sin(array_of_vars) etc.).
    def sin(self) -> Var:
        return self.tape.Unary("sin", self)

    def cos(self) -> Var:
        return self.tape.Unary("cos", self)

    def sqrt(self) -> Var:
        return self.tape.Unary("sqrt", self)

    def __bool__(self) -> NoReturn:
        raise TracingError(
            "a traced value has no truth value: generated code cannot branch on it (the "
            "implementation must decide through mm_drake.kinematics.scalar.Select/Require)")

    def __float__(self) -> NoReturn:
        raise TracingError("a traced value has no float value while tracing")

    __index__ = __float__

    def __repr__(self) -> str:
        return f"Var(t{self.index})"


class Cond(Var):
    """A traced comparison: only :meth:`Tape.Select` and :meth:`Tape.Guard` take it."""

    __slots__ = ()


def _Atan2(y: float | Var, x: float | Var) -> float | Var:
    tape = y.tape if isinstance(y, Var) else x.tape if isinstance(x, Var) else None
    if tape is None:
        return math.atan2(float(y), float(x))
    return tape._Add("atan2", (tape._Operand(y), tape._Operand(x)))


def _UnaryFn(code: str) -> Callable[[float | Var], float | Var]:
    def fn(a: float | Var) -> float | Var:
        if isinstance(a, Var):
            return a.tape.Unary(code, a)
        return _FOLD[code](float(a))

    fn.__name__ = code
    return fn


#: The math functions of the tracing scalar type (floats fold to their values).
TRACE_MATH = SimpleNamespace(
    **{code: _UnaryFn(code) for code in UNARY_FUNCTIONS}, atan2=_Atan2)
