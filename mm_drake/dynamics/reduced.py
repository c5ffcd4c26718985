"""The dynamics of a wheeled mobile manipulator: eq. 7 with its constraints, the reduced,
constraint-free form of eq. 8, the inverse dynamics of eq. 9 and the constraint force λ.

The paper's dynamics with k nonholonomic constraints (eq. 7):

    D(q) q̈ + C(q, q̇) q̇ + g(q) = A(q) λ + E(q) τ,        A(q)ᵀ q̇ = 0,

with D, C q̇ and g from Drake's MultibodyPlant (:class:`~mm_drake.dynamics.multibody.
MultibodyDynamics`, in the paper's signs) and A(q), S(q) from the kinematic model. With q̇ = S η
and Aᵀ S = 0 (eqs. 2-3), multiplying eq. 7 by Sᵀ removes λ and gives the reduced form (eq. 8,
De Luca and Oriolo):

    q̇ = S η,    η̇ = M⁻¹ (Sᵀ E τ − m),    M = Sᵀ D S,    m = Sᵀ ((D Ṡ + C S) η + g).

``m`` comes from ONE inverse-dynamics pass: with the known acceleration Ṡη it returns
``D Ṡη + C q̇ + g`` at (q, q̇ = S η). Eq. 9, τ = (Sᵀ E)⁻¹ (m + M a), is likewise one pass with the
known acceleration Ṡη + S a: (Sᵀ E)⁻¹ Sᵀ (D (Ṡη + S a) + C q̇ + g), no mass matrix. (The pass
and D are the rigid-body tree's recursive algorithms in the generated float code, Drake's
``CalcInverseDynamics`` and ``CalcMassMatrix`` otherwise: see
:meth:`~mm_drake.dynamics.multibody.MultibodyDynamics.MassMatrixAndInverseDynamics`.)

The input matrix E (n × m) defaults to S, so τ = (F, τ_φ, arm torques) for a differential drive:
a force along the heading, a torque about the base's vertical axis, the arm's joint torques.

Constraint force λ (k entries): ``A(q) λ`` is the generalized force by which the floor enforces
the constraints. For a differential drive A = [sin φ, −cos φ, 0, …]ᵀ (eq. 12), so λ is the
floor's lateral force on the wheels in newtons, at the axle midpoint, positive toward the
base's RIGHT; in a left turn (v > 0, φ̇ > 0) the centripetal force points left, so λ < 0.

One implementation per equation. Each equation is ONE function below (:func:`EtaDot`,
:func:`InverseDynamicsTorque`, :func:`ConstraintForce`, :func:`ConstrainedDynamics`, ...),
written on lists of scalars of any kind: ``ReducedDynamics`` runs it on AutoDiffXd and
Expression, and for floats runs the function :mod:`mm_drake.codegen` generates from it (traced
once; the rigid-body terms inlined). The tests compare the generated functions with the generic ones
run on floats.

Evaluation state. A ``ReducedDynamics`` owns none: every evaluation writes into a
:class:`~mm_drake.dynamics.multibody.MultibodyWorkspace` (a plant context of its own). Systems
keep theirs in their Drake Context; the methods below take ``workspace=`` and otherwise use one
per calling thread.

Units are SI: m, rad, kg, s, N, N m.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TypeAlias

import numpy as np
import numpy.typing as npt
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from mm_drake.codegen import Generated, TracingError, Var
from mm_drake.dynamics.multibody import MultibodyDynamics, MultibodyWorkspace
from mm_drake.kinematics.algebra import (
    Dot,
    FactorLDLT,
    MatVec,
    NotPositiveDefiniteError,
    SolveLDLT,
    SolveSPD,
    Transpose,
)
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.scalar import (
    AUTODIFF,
    FLOAT,
    SYMBOLIC,
    TRACE,
    AsVector,
    Dual,
    DualOf,
    ScalarKind,
    Tangent,
)

if TYPE_CHECKING:
    from mm_drake.codegen import Param
    from mm_drake.kinematics.scalar import DrakeScalar, Scalar

__all__ = [
    "INPUT_MATRIX_S",
    "ConstrainedDynamics",
    "InputMatrixSpec",
    "ConstraintForce",
    "ConstraintRate",
    "EtaDot",
    "InputMatrix",
    "InverseDynamicsTorque",
    "NotPositiveDefiniteError",
    "ReducedDynamics",
    "ReducedMassAndBias",
    "SingularInputMatrixError",
    "StateDerivative",
]

#: The name of the default input matrix E = S(q) (the paper's choice, eq. 8).
INPUT_MATRIX_S = "S"

#: An input matrix E of eq. 7 as given: "S" (E = S(q)), a constant n × m matrix, or a function
#: of q giving one.
InputMatrixSpec: TypeAlias = str | npt.ArrayLike | Callable[[np.ndarray], npt.ArrayLike]

# Configurations at which Sᵀ E is checked to be invertible, and the condition number above
# which it counts as singular.
_INPUT_MATRIX_SAMPLES = 16
_COND_MAX = 1e12

_KIND_OF_TYPE = {float: FLOAT, AutoDiffXd: AUTODIFF, Expression: SYMBOLIC}


class SingularInputMatrixError(ValueError):
    """Sᵀ E is singular: the inputs τ cannot produce every actuator acceleration (eq. 9)."""


class InputMatrix:
    """E(q) (n × m) of eq. 7: ``"S"`` (E = S(q), the paper's choice), a constant n × m array,
    or a callable ``q -> E(q)`` (taking q as a numpy array of the dynamics' scalar type).

    A callable that also runs on traced scalars is inlined in generated code; any other is
    called with float q from it."""

    def __init__(self, spec: InputMatrixSpec | None,
                 model: MobileManipulatorModel) -> None:
        n, m = model.num_positions(), model.num_actuators()
        self._n, self._m = n, m
        self.spec = INPUT_MATRIX_S if spec is None else spec
        self._traceable = True
        if isinstance(self.spec, str):
            if self.spec != INPUT_MATRIX_S:
                raise ValueError(
                    f"unknown input_matrix {spec!r}; expected 'S' (E = S(q), the paper's "
                    f"choice), a constant {n} x {m} array, or a callable q -> E(q) of shape "
                    f"({n}, {m})"
                )
            self.mode = "S"
            self.key = "S"
            return
        if callable(self.spec):
            self.mode = "callable"
            self.key = ("callable", self.spec)
            self._Check(self.spec(np.zeros(n)), "input_matrix(q = 0)")
            return
        self.mode = "constant"
        try:
            E = np.array(self.spec, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(
                f"input_matrix must be 'S', a callable q -> E, or a {n} x {m} array of numbers; "
                f"got {spec!r}"
            ) from e
        self._Check(E, "input_matrix")
        self._rows = E.tolist()
        self.key = ("constant", E.tobytes())

    def _Check(self, E, what):
        n, m = self._n, self._m
        shape = np.shape(E)
        if shape != (n, m):
            raise ValueError(
                f"{what} has shape {shape}; the input matrix E must be n x m = ({n}, {m}) "
                "(rows: one per coordinate of q, columns: one per actuator)"
            )
        E = np.asarray(E)
        if E.dtype != object and not np.isfinite(E).all():
            raise ValueError(f"{what} must be finite (no NaN or inf); got {E.tolist()}")
        return E

    def Rows(self, q: Sequence[Scalar], S: list[list[Scalar]],
             kind: ScalarKind) -> list[list[Scalar]]:
        """E(q) as n rows of m scalars (``S``: the rows of S(q), already computed)."""
        if self.mode == "S":
            return S
        if self.mode == "constant":
            return self._rows
        if kind is TRACE:
            return self._TracedRows(q)
        dtype = float if kind is FLOAT else object
        E = self._Check(self.spec(np.array(q, dtype=dtype)), "input_matrix(q)")
        return [list(row) for row in np.asarray(E)]

    def _TracedRows(self, q):
        if self._traceable:
            try:
                E = np.asarray(self.spec(np.array(q, dtype=object)), dtype=object)
                if E.shape == (self._n, self._m) and all(
                        isinstance(e, (Var, float, int)) for e in E.flat):
                    return [[e if isinstance(e, Var) else float(e) for e in row] for row in E]
            except (TracingError, TypeError, ValueError, AttributeError):
                pass
            self._traceable = False
        tape = next(v.tape for v in q if isinstance(v, Var))
        fn, check = self.spec, self._Check

        def FloatRows(q_values):
            return check(np.asarray(fn(np.array(q_values)), dtype=float),
                         "input_matrix(q)").ravel().tolist()

        tape.Bind("_input_matrix", FloatRows)
        flat = tape.Call("_input_matrix", [q], self._n * self._m)
        return [flat[i * self._m:(i + 1) * self._m] for i in range(self._n)]


# ---- the equations: ONE scalar-generic implementation each -----------------------------------
def _StE(S, E_rows, E_is_S):
    """Sᵀ E (m × m) and whether it is Sᵀ S."""
    St = Transpose(S)
    if E_is_S:
        return [[Dot(a, b) for b in St] for a in St]
    Et = Transpose(E_rows)
    return [[Dot(a, b) for b in Et] for a in St]


def _ReducedTerms(model, multibody, ws, q, eta, kind):
    """S rows, q̇ = S η, D rows and b = D Ṡη + C q̇ + g (one kinematics pass: the rigid-body
    tree's, or one write of Drake's state and two calls)."""
    S, Sd_eta = model.SAndSdotEta(q, eta, kind)
    qdot = MatVec(S, eta)
    D, b = multibody.MassMatrixAndInverseDynamics(ws, list(q) + qdot, Sd_eta)
    return S, qdot, D, b


def _ReducedMass(S, D):
    """M = Sᵀ D S (m × m)."""
    DS = [MatVec(D, col) for col in Transpose(S)]  # columns of D S
    St = Transpose(S)
    return [[Dot(St[i], DS[j]) for j in range(len(DS))] for i in range(len(St))]


def ReducedMassAndBias(model: MobileManipulatorModel, multibody: MultibodyDynamics,
                       ws: MultibodyWorkspace | Param, q: Sequence[Scalar], eta: Sequence[Scalar],
                       kind: ScalarKind) -> tuple[list[list[Scalar]], list[Scalar]]:
    """(M, m) of eq. 8: M = Sᵀ D S (m × m rows), m = Sᵀ (D Ṡη + C q̇ + g) (m,)."""
    S, _, D, b = _ReducedTerms(model, multibody, ws, q, eta, kind)
    return _ReducedMass(S, D), MatVec(Transpose(S), b)


def EtaDot(model: MobileManipulatorModel, multibody: MultibodyDynamics, E: InputMatrix,
           ws: MultibodyWorkspace | Param, q: Sequence[Scalar], eta: Sequence[Scalar],
           tau: Sequence[Scalar], kind: ScalarKind) -> tuple[list[Scalar], list[Scalar], tuple]:
    """η̇ = M⁻¹ (Sᵀ E τ − m) of eq. 8, with q̇ = S η; returns (q̇, η̇, (S, D, b)), the last for
    :func:`ConstraintForce`. M not positive definite raises NotPositiveDefiniteError."""
    S, qdot, D, b = _ReducedTerms(model, multibody, ws, q, eta, kind)
    M = _ReducedMass(S, D)
    St = Transpose(S)
    E_tau = MatVec(E.Rows(q, S, kind), tau)
    rhs = [Dot(row, E_tau) - Dot(row, b) for row in St]
    etadot = SolveSPD(M, rhs, NotPositiveDefiniteError,
                      "the reduced inertia matrix M = Sᵀ D S")
    return qdot, etadot, (S, D, b, E_tau)


def InverseDynamicsTorque(model: MobileManipulatorModel, multibody: MultibodyDynamics,
                          E: InputMatrix, ws: MultibodyWorkspace | Param, q: Sequence[Scalar],
                          eta: Sequence[Scalar], a: Sequence[Scalar],
                          kind: ScalarKind) -> list[Scalar]:
    """τ = (Sᵀ E)⁻¹ (m + M a) of eq. 9, the input that makes η̇ = a, computed as
    (Sᵀ E)⁻¹ Sᵀ (D (Ṡη + S a) + C q̇ + g): ONE inverse-dynamics call, no mass matrix. Sᵀ E is
    solved by LDLᵀ (E = S: Sᵀ S is symmetric positive definite; any other E: the normal
    equations); singular raises SingularInputMatrixError."""
    S, Sd_eta = model.SAndSdotEta(q, eta, kind)
    qdot = MatVec(S, eta)
    vdot = [x + y for x, y in zip(Sd_eta, MatVec(S, a))]
    b = multibody.InverseDynamics(ws, list(q) + qdot, vdot)
    Stb = MatVec(Transpose(S), b)
    E_is_S = E.mode == "S"
    StE = _StE(S, E.Rows(q, S, kind), E_is_S)
    what = ("Sᵀ E: the inputs τ cannot produce every actuator acceleration η̇, so eq. 9 has no "
            "solution (use an input matrix E whose columns are independent of A(q))")
    if E_is_S:
        return SolveSPD(StE, Stb, SingularInputMatrixError, what)
    G = [[Dot(ci, cj) for cj in Transpose(StE)] for ci in Transpose(StE)]
    return SolveSPD(G, MatVec(Transpose(StE), Stb), SingularInputMatrixError, what)


def ConstraintForce(model: MobileManipulatorModel, multibody: MultibodyDynamics, E: InputMatrix,
                    ws: MultibodyWorkspace | Param, q: Sequence[Scalar], eta: Sequence[Scalar],
                    tau: Sequence[Scalar], kind: ScalarKind) -> list[Scalar]:
    """λ (k,) of eq. 7 along the reduced dynamics: with q̈ = S η̇ + Ṡη from eq. 8 the residual
    D q̈ + C q̇ + g − E τ = D S η̇ + b − E τ lies in the range of A, and λ = (AᵀA)⁻¹ Aᵀ (that
    residual). No second inverse-dynamics pass."""
    if model.num_constraints() == 0:
        return []
    _, etadot, (S, D, b, E_tau) = EtaDot(model, multibody, E, ws, q, eta, tau, kind)
    S_etadot = MatVec(S, etadot)
    residual = [Dot(D[i], S_etadot) + b[i] - E_tau[i] for i in range(len(b))]
    A = model.ARows(q, kind)
    At = Transpose(A)
    AtA = [[Dot(ci, cj) for cj in At] for ci in At]
    return SolveSPD(AtA, MatVec(At, residual), NotPositiveDefiniteError,
                    "AᵀA (the constraint directions A(q))")


def ConstraintRate(model: MobileManipulatorModel, q: Sequence[Scalar], qdot: Sequence[Scalar],
                   kind: ScalarKind) -> list[Scalar]:
    """Ȧ(q, q̇)ᵀ q̇ (k,): A differentiated along q̇ with dual numbers (the KKT system's
    second row)."""
    if model.num_constraints() == 0:
        return []
    dual = DualOf(kind)
    A = model.ARows([Dual(v, d) for v, d in zip(q, qdot)], dual)
    k = model.num_constraints()
    return [Dot([Tangent(A[i][c]) for i in range(len(A))], qdot) for c in range(k)]


def ConstrainedDynamics(model: MobileManipulatorModel, multibody: MultibodyDynamics, E: InputMatrix,
                        ws: MultibodyWorkspace | Param, q: Sequence[Scalar], qdot: Sequence[Scalar],
                        tau: Sequence[Scalar],
                        kind: ScalarKind) -> tuple[list[Scalar], list[Scalar]]:
    """(q̈, λ) of eq. 7 with its constraints, the KKT system

        [[D, −A], [Aᵀ, 0]] [q̈; λ] = [E τ − C q̇ − g; −Ȧᵀ q̇],

    solved by its Schur complement: D y = E τ − C q̇ − g and D Z = A, then
    (Aᵀ Z) λ = −Ȧᵀq̇ − Aᵀ y and q̈ = y + Z λ. q̇ need not satisfy Aᵀ q̇ = 0 (the constraint then
    holds in the acceleration)."""
    n = model.num_positions()
    D, bias = multibody.MassMatrixAndInverseDynamics(ws, list(q) + list(qdot), [0.0] * n)
    S = model.SRows(q, kind)
    E_tau = MatVec(E.Rows(q, S, kind), tau)
    f = [x - y for x, y in zip(E_tau, bias)]
    factors = FactorLDLT(D, NotPositiveDefiniteError, "the inertia matrix D")
    y = SolveLDLT(factors, f)
    if model.num_constraints() == 0:
        return y, []
    A = model.ARows(q, kind)
    At = Transpose(A)
    Z = [SolveLDLT(factors, col) for col in At]  # columns of D⁻¹ A
    schur = [[Dot(ci, zj) for zj in Z] for ci in At]
    rate = ConstraintRate(model, q, qdot, kind)
    rhs = [-r - Dot(ci, y) for r, ci in zip(rate, At)]
    lam = SolveSPD(schur, rhs, NotPositiveDefiniteError,
                   "Aᵀ D⁻¹ A (are the constraint directions A(q) dependent?)")
    qddot = [y[i] + sum((Z[c][i] * lam[c] for c in range(len(lam))), 0.0) for i in range(n)]
    return qddot, lam


# ---- the object users and systems hold ---------------------------------------------------------
class ReducedDynamics:
    """The reduced dynamics of eq. 8, the inverse dynamics of eq. 9 and the constrained form of
    eq. 7 of a wheeled mobile manipulator, from its kinematic model and Drake's multibody
    dynamics of the SAME robot.

    Args:
        model: the ``MobileManipulatorModel`` (A, S, Ṡ; n positions, m actuator velocities).
        dynamics: the ``MultibodyDynamics`` (D, C q̇, g) of the same robot; float, AutoDiffXd
            or symbolic. It must name its end-effector frame: the two are checked to describe
            the same robot (same n, and the end effector's pose from both agrees to 1e-9 m and
            rad at 8 random configurations).
        input_matrix: E(q) of eq. 7 (see :class:`InputMatrix`; default ``"S"``).

    Raises:
        ValueError: a model or dynamics of the wrong type; a model and dynamics of different
            robots (the message gives the configuration and both poses); an unknown or
            misshaped input matrix; Sᵀ E singular at one of 16 random configurations.

    Every method takes and returns numpy arrays of the dynamics' scalar type (floats are
    promoted) and accepts ``workspace=`` (default: one per calling thread).
    """

    def __init__(
        self, model: MobileManipulatorModel, dynamics: MultibodyDynamics,
        input_matrix: InputMatrixSpec | None = INPUT_MATRIX_S,
        *, _checked: bool = False,
    ) -> None:
        if not isinstance(model, MobileManipulatorModel):
            raise ValueError(f"model must be a MobileManipulatorModel; got {type(model).__name__}")
        if not isinstance(dynamics, MultibodyDynamics):
            raise ValueError(
                f"dynamics must be a MultibodyDynamics; got {type(dynamics).__name__}")
        if dynamics.num_positions() != model.num_positions():
            raise ValueError(
                f"the model has n = {model.num_positions()} positions "
                f"{list(model.position_names())} but the MultibodyPlant has "
                f"{dynamics.num_positions()} {list(dynamics.joint_names)}; use the dynamics of "
                "the same robot"
            )
        self._model = model
        self._dynamics = dynamics
        self._n = model.num_positions()
        self._m = model.num_actuators()
        self._k = model.num_constraints()
        self._kind = _KIND_OF_TYPE[dynamics.scalar_type]
        self._E = InputMatrix(input_matrix, model)
        if not _checked:
            if dynamics.scalar_type is not float:
                raise ValueError(
                    "build a ReducedDynamics on float MultibodyDynamics and convert it with "
                    "ToAutoDiffXd() / ToSymbolic() (the robot check runs on floats)")
            _CheckSameRobot(model, dynamics)
            self._CheckInputMatrixInvertible()

    # ---- description -------------------------------------------------------------------
    @property
    def model(self) -> MobileManipulatorModel:
        return self._model

    @property
    def multibody_dynamics(self) -> MultibodyDynamics:
        return self._dynamics

    @property
    def scalar_type(self) -> type:
        """``float``, ``AutoDiffXd`` or ``Expression`` (that of the MultibodyDynamics)."""
        return self._dynamics.scalar_type

    @property
    def input_matrix(self) -> InputMatrixSpec:
        """The ``input_matrix`` argument as given (``"S"``, an array or a callable)."""
        return self._E.spec

    @property
    def E(self) -> InputMatrix:
        """The input matrix E(q) of eq. 7 as used by the equations (``E.Rows(q, S, kind)``)."""
        return self._E

    def num_positions(self) -> int:
        """n: the size of q."""
        return self._n

    def num_actuators(self) -> int:
        """m: the size of η and of τ."""
        return self._m

    def num_constraints(self) -> int:
        """k: the size of λ."""
        return self._k

    def CreateWorkspace(self) -> MultibodyWorkspace:
        """A new workspace for these dynamics (a plant context of its own)."""
        return self._dynamics.CreateWorkspace()

    def ToAutoDiffXd(self) -> ReducedDynamics:
        """The same dynamics on ``MultibodyDynamics.ToAutoDiffXd()`` (same E, same mass
        scale)."""
        return ReducedDynamics(self._model, self._dynamics.ToAutoDiffXd(), self._E.spec,
                               _checked=True)

    def ToSymbolic(self) -> ReducedDynamics:
        """The same dynamics on ``MultibodyDynamics.ToSymbolic()`` (same E, same mass scale)."""
        return ReducedDynamics(self._model, self._dynamics.ToSymbolic(), self._E.spec,
                               _checked=True)

    def WithMassScale(self, factor: float) -> ReducedDynamics:
        """These dynamics with every mass and inertia ``factor`` times the description's (a
        new object; for model-error studies)."""
        return ReducedDynamics(self._model, self._dynamics.ScaleMassesAndInertias(factor),
                               self._E.spec, _checked=True)

    def __repr__(self):
        E = self._E.spec if isinstance(self._E.spec, str) else type(self._E.spec).__name__
        return (f"ReducedDynamics({self._model.name!r}, T={self.scalar_type.__name__}, "
                f"E={E}, mass_scale={self._dynamics.mass_scale:g})")

    def _CheckInputMatrixInvertible(self):
        rng = np.random.default_rng(12345)
        model = self._model
        for _ in range(_INPUT_MATRIX_SAMPLES):
            q = rng.uniform(-np.pi, np.pi, self._n)
            S = model.SRows(q.tolist(), FLOAT)
            StE = np.array(_StE(S, self._E.Rows(q.tolist(), S, FLOAT), self._E.mode == "S"),
                           dtype=float)
            if np.linalg.cond(StE) > _COND_MAX:
                raise ValueError(
                    f"SᵀE must be invertible for eq. 9's τ = (SᵀE)⁻¹ (m + M a); at q = "
                    f"{q.tolist()} SᵀE = {np.round(StE, 9).tolist()} is singular (E does not "
                    "actuate every actuator velocity)"
                )

    # ---- generated float functions (the hot paths) -------------------------------------------
    @property
    def code_structure(self) -> tuple:
        """What code generated on these dynamics is keyed by beyond the model
        (``mm_drake.codegen.CodeStructure``): E and ``MultibodyDynamics.generated_code_key``
        (not the plant instance or its masses: those come with the workspace)."""
        return (self._E.key, self._dynamics.generated_code_key)

    def _Function(self, name):
        """``f(workspace, q, eta, x)`` of the equation ``name`` (:data:`_EQUATIONS`) on this
        dynamics' scalar type, one interface for every type: for floats the function generated
        from the equation's implementation (shared by every ReducedDynamics of the model with
        the same E and q order: the plant instance and its masses come with the workspace),
        for the other types that implementation itself."""
        implementation, third, what = _EQUATIONS[name]
        if self._kind is not FLOAT:
            model, multibody, E, kind = self._model, self._dynamics, self._E, self._kind
            return lambda ws, q, eta, x: implementation(model, multibody, E, ws, q, eta, x, kind)
        reduced = self
        n, m = self._n, self._m

        def Implementation(tape, ws, q, eta, x):
            return implementation(reduced.model, reduced.multibody_dynamics, reduced.E, ws, q,
                                  eta, x, TRACE)

        return Generated(self._model, name, Implementation,
                         {"ws": None, "q": n, "eta": m, third: m}, given=(self,),
                         bindings=_ERRORS, doc=f"{what} for {self._model.name}, generated from "
                                                f"reduced.{implementation.__name__}")

    def StateDerivativeFunction(self) -> Callable[..., tuple]:
        """``f(workspace, q, eta, tau) -> (q̇, η̇)`` as one flat sequence of n + m scalars
        (:func:`StateDerivative`; for floats generated from it; inputs: sequences of the
        dynamics' scalars, not checked)."""
        return self._Function("state_derivative")

    def InverseDynamicsTorqueFunction(self) -> Callable[..., tuple]:
        """``f(workspace, q, eta, a) -> τ`` (:func:`InverseDynamicsTorque`)."""
        return self._Function("inverse_dynamics_torque")

    def ConstraintForceFunction(self) -> Callable[..., tuple]:
        """``f(workspace, q, eta, tau) -> λ`` (:func:`ConstraintForce`)."""
        return self._Function("constraint_force")

    # ---- input checks --------------------------------------------------------------------
    def _Vector(self, x, size, name):
        """x as a list of the dynamics' scalar type (floats promoted), shape and NaN checked."""
        arr, kind = AsVector(x, size, name)
        if kind is not self._kind:
            if kind is not FLOAT:
                raise ValueError(
                    f"{name} holds {kind} scalars but this ReducedDynamics is on a "
                    f"MultibodyPlant_[{self.scalar_type.__name__}]; use ToAutoDiffXd() / "
                    "ToSymbolic() for other scalar types"
                )
            cls = AutoDiffXd if self._kind is AUTODIFF else Expression
            return [cls(float(v)) for v in arr]
        return arr.tolist() if kind is FLOAT else list(arr)

    def _WorkspaceOf(self, workspace):
        return self._dynamics.Workspace(workspace)

    def _Out(self, values):
        dtype = float if self._kind is FLOAT else object
        return np.array(values, dtype=dtype)

    def _NamingQ(self, q, fn):
        """fn(), its non-positive-definite or singular-input error re-raised naming q."""
        try:
            return fn()
        except NotPositiveDefiniteError as e:
            raise NotPositiveDefiniteError(f"{e} at q = {list(map(float, _Values(q)))}") from None
        except SingularInputMatrixError as e:
            raise SingularInputMatrixError(
                f"{e} at q = {list(map(float, _Values(q)))}") from None

    # ---- eq. 8 ------------------------------------------------------------------------
    def CalcMandm(self, q: npt.ArrayLike, eta: npt.ArrayLike, *,
                  workspace: MultibodyWorkspace | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), m(q, η)) of eq. 8: M = Sᵀ D S (m × m), m = Sᵀ (D Ṡη + C q̇ + g) (m,)."""
        q = self._Vector(q, self._n, "q")
        eta = self._Vector(eta, self._m, "eta")
        M, m = ReducedMassAndBias(self._model, self._dynamics, self._WorkspaceOf(workspace), q, eta,
                                  self._kind)
        return self._Out(M), self._Out(m)

    def CalcMassMatrixReduced(self, q: npt.ArrayLike, *,
                              workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """M(q) = S(q)ᵀ D(q) S(q) (m × m), the reduced inertia matrix of eq. 8."""
        return self.CalcMandm(q, np.zeros(self._m), workspace=workspace)[0]

    def CalcReducedBias(self, q: npt.ArrayLike, eta: npt.ArrayLike, *,
                        workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """m(q, η) = Sᵀ ((D Ṡ + C S) η + g) (m,), the reduced bias of eq. 8."""
        return self.CalcMandm(q, eta, workspace=workspace)[1]

    def CalcKineticEnergy(self, q: npt.ArrayLike, eta: npt.ArrayLike, *,
                          workspace: MultibodyWorkspace | None = None) -> DrakeScalar:
        """The kinetic energy ½ ηᵀ M(q) η (= ½ q̇ᵀ D q̇ with q̇ = S η)."""
        M, _ = self.CalcMandm(q, eta, workspace=workspace)
        eta = self._Out(self._Vector(eta, self._m, "eta"))
        return 0.5 * eta.dot(M.dot(eta))

    def CalcInputMatrix(self, q: npt.ArrayLike) -> np.ndarray:
        """E(q) (n × m), the input matrix of eq. 7 (S(q) by default)."""
        q = self._Vector(q, self._n, "q")
        S = self._model.SRows(q, self._kind)
        return self._Out(self._E.Rows(q, S, self._kind))

    def CalcInputPower(self, q: npt.ArrayLike, eta: npt.ArrayLike,
                       tau: npt.ArrayLike) -> DrakeScalar:
        """The power of the inputs, q̇ᵀ E τ = ηᵀ Sᵀ E τ (W): the rate of change of the kinetic
        energy when g = 0 (the constraint force does no work: q̇ᵀ A λ = 0)."""
        q = self._Vector(q, self._n, "q")
        eta = self._Vector(eta, self._m, "eta")
        tau = self._Vector(tau, self._m, "tau")
        S = self._model.SRows(q, self._kind)
        return Dot(MatVec(S, eta), MatVec(self._E.Rows(q, S, self._kind), tau))

    def CalcStateDerivative(self, q: npt.ArrayLike, eta: npt.ArrayLike, tau: npt.ArrayLike, *,
                            workspace: MultibodyWorkspace | None = None
                            ) -> tuple[np.ndarray, np.ndarray]:
        """(q̇, η̇) of eq. 8: q̇ = S η and η̇ = M⁻¹ (Sᵀ E τ − m).

        Raises:
            ValueError: a wrong shape or NaN/inf in q, eta or tau (named);
                NotPositiveDefiniteError if M(q) is not positive definite.
        """
        q = self._Vector(q, self._n, "q")
        eta = self._Vector(eta, self._m, "eta")
        tau = self._Vector(tau, self._m, "tau")
        ws = self._WorkspaceOf(workspace)
        x = self._NamingQ(q, lambda: self.StateDerivativeFunction()(ws, q, eta, tau))
        return self._Out(x[: self._n]), self._Out(x[self._n:])

    def CalcEtaDot(self, q: npt.ArrayLike, eta: npt.ArrayLike, tau: npt.ArrayLike, *,
                   workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """η̇ = M(q)⁻¹ (Sᵀ E τ − m(q, η)) (eq. 8); see :meth:`CalcStateDerivative`."""
        return self.CalcStateDerivative(q, eta, tau, workspace=workspace)[1]

    # ---- eq. 9 ----------------------------------------------------------------------------
    def CalcInverseDynamicsTorque(self, q: npt.ArrayLike, eta: npt.ArrayLike, a: npt.ArrayLike, *,
                                  workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """τ = (Sᵀ E)⁻¹ (m(q, η) + M(q) a) (eq. 9), the input that makes η̇ = a.

        Raises:
            ValueError: a wrong shape or NaN/inf in q, eta or a (named);
                SingularInputMatrixError if Sᵀ E is singular at q.
        """
        q = self._Vector(q, self._n, "q")
        eta = self._Vector(eta, self._m, "eta")
        a = self._Vector(a, self._m, "a")
        ws = self._WorkspaceOf(workspace)
        return self._Out(self._NamingQ(q, lambda: self.InverseDynamicsTorqueFunction()(
            ws, q, eta, a)))

    # ---- eq. 7 with its constraints -------------------------------------------------------
    def CalcConstrainedDynamics(self, q: npt.ArrayLike, qdot: npt.ArrayLike, tau: npt.ArrayLike,
                                *, workspace: MultibodyWorkspace | None = None
                                ) -> tuple[np.ndarray, np.ndarray]:
        """(q̈, λ) of eq. 7 with its constraints (the KKT system; see
        :func:`ConstrainedDynamics`). λ (k,) is the constraint force (see the module
        docstring for its sign)."""
        q = self._Vector(q, self._n, "q")
        qdot = self._Vector(qdot, self._n, "qdot")
        tau = self._Vector(tau, self._m, "tau")
        qddot, lam = self._NamingQ(q, lambda: ConstrainedDynamics(
            self._model, self._dynamics, self._E, self._WorkspaceOf(workspace), q, qdot, tau,
            self._kind))
        return self._Out(qddot), self._Out(lam)

    def CalcConstraintForce(self, q: npt.ArrayLike, eta: npt.ArrayLike, tau: npt.ArrayLike, *,
                            workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """λ (k,) of eq. 7 along the reduced dynamics (see :func:`ConstraintForce`); equal to
        the KKT λ of :meth:`CalcConstrainedDynamics` at q̇ = S η (tested)."""
        q = self._Vector(q, self._n, "q")
        eta = self._Vector(eta, self._m, "eta")
        tau = self._Vector(tau, self._m, "tau")
        ws = self._WorkspaceOf(workspace)
        return self._Out(self._NamingQ(q, lambda: self.ConstraintForceFunction()(
            ws, q, eta, tau)))

    def CalcConstraintVelocityRate(self, q: npt.ArrayLike, qdot: npt.ArrayLike) -> np.ndarray:
        """Ȧ(q, q̇)ᵀ q̇ (k,), the term of the KKT system's second row."""
        q = self._Vector(q, self._n, "q")
        qdot = self._Vector(qdot, self._n, "qdot")
        return self._Out(ConstraintRate(self._model, q, qdot, self._kind))


def _Values(q):
    return [v.value() if isinstance(v, AutoDiffXd) else v for v in q
            if not isinstance(v, (Expression, Variable))]


def StateDerivative(model: MobileManipulatorModel, multibody: MultibodyDynamics,
                    E: InputMatrix, ws: MultibodyWorkspace | Param, q: Sequence[Scalar],
                    eta: Sequence[Scalar], tau: Sequence[Scalar],
                    kind: ScalarKind) -> list[Scalar]:
    """(q̇, η̇) of eq. 8 (:func:`EtaDot`) as one flat list of n + m scalars, the plant's
    state derivative."""
    qdot, etadot, _ = EtaDot(model, multibody, E, ws, q, eta, tau, kind)
    return list(qdot) + list(etadot)


#: The equations ReducedDynamics runs as functions of (workspace, q, eta, x): name ->
#: (the implementation, the name of x, what it gives).
_EQUATIONS = {
    "state_derivative": (StateDerivative, "tau", "(qdot, etadot) of eq. 8"),
    "inverse_dynamics_torque": (InverseDynamicsTorque, "a", "tau of eq. 9"),
    "constraint_force": (ConstraintForce, "tau", "lambda of eq. 7"),
}
_ERRORS = {"NotPositiveDefiniteError": NotPositiveDefiniteError,
           "SingularInputMatrixError": SingularInputMatrixError}


def _CheckSameRobot(model: MobileManipulatorModel, dynamics: MultibodyDynamics,
                    samples: int = 8, tol: float = 1e-9) -> None:
    """Refuses a kinematic model and multibody dynamics of different robots: the end
    effector's pose from both must agree at random configurations."""
    if dynamics.end_effector is None:
        raise ValueError(
            "the MultibodyDynamics names no end_effector frame, so it cannot be checked to "
            "describe the same robot as the kinematic model; build it with "
            "MultibodyDynamics(plant, end_effector=<frame name>) or take it from a robot "
            "(robot.MakeDynamics())")
    rng = np.random.default_rng(2024)
    ranges = model.position_sampling_ranges()
    ws = dynamics.CreateWorkspace()
    for _ in range(samples):
        q = rng.uniform(-ranges, ranges)
        X_model = model.CalcEndEffectorPose(q).GetAsMatrix4()
        X_plant = dynamics.CalcFramePose(q, workspace=ws).GetAsMatrix4()
        err = float(np.max(np.abs(X_model - X_plant)))
        if not err <= tol:
            raise ValueError(
                f"the kinematic model {model.name!r} and the MultibodyPlant's frame "
                f"{dynamics.end_effector!r} describe different robots: at q = "
                f"{np.round(q, 6).tolist()} ({list(model.position_names())}) the end "
                f"effector's pose differs by {err:.3g} (model X_WE translation "
                f"{np.round(X_model[:3, 3], 6).tolist()}, plant "
                f"{np.round(X_plant[:3, 3], 6).tolist()}); pair a model with the dynamics of "
                "its own robot description"
            )

