"""What the whole-body QP needs at one control step, in one scalar-generic implementation: the
analytic law's command (eqs. 9-11), the reduced dynamics of eq. 8 as a linear equality in
(η̇, τ), the task Jacobian B, and the constraint force λ of eq. 7 as an affine function of
(η̇, τ).

- Reduced dynamics: ``M η̇ + m = Sᵀ E τ``, with ``M = Sᵀ D S`` and ``m = Sᵀ b``,
  ``b = D Ṡη + C q̇ + g`` (one Drake call: ``MultibodyDynamics.MassMatrixAndInverseDynamics``),
  solved for τ as eq. 9 solves it: ``τ = T η̇ + t0``, ``T = (Sᵀ E)⁻¹ M``, ``t0 = (Sᵀ E)⁻¹ m``.
  Every (η̇, τ) the QP can choose lies on this affine set, so the QP's variable is η̇ and τ is
  eq. 9 at η̇ = the QP's acceleration: the dynamics hold exactly, not to a solver's tolerance.
- The constraint force: along eq. 8, ``D (S η̇ + Ṡη) + C q̇ + g − E τ = A λ``, so

      λ = (AᵀA)⁻¹ Aᵀ (D S η̇ + b − E τ) = L η̇ + l0     (τ = T η̇ + t0),

  the equation :func:`mm_drake.dynamics.reduced.ConstraintForce` evaluates at the η̇ of eq. 8;
  here its coefficients are returned (tested equal to it).
- The kinematics the barriers need: q̇ = S η, Ṡη and the rows of S (joint positions obey
  ``q̈ = S η̇ + Ṡη``).

For floats the controller runs the function generated from :func:`QpStepTerms`
(:func:`QpStepTermsFunction`), as the analytic controller runs the one generated from
:func:`~mm_drake.systems.controller.TaskSpaceControl`.

Units: SI.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from mm_drake.codegen import Cached, Trace
from mm_drake.control.task_space import SingularTaskJacobianError, TaskSpaceLaw
from mm_drake.dynamics.reduced import (
    InverseDynamicsTorque,
    NotPositiveDefiniteError,
    ReducedDynamics,
    SingularInputMatrixError,
)
from mm_drake.kinematics.algebra import Dot, FactorLDLT, MatVec, SolveLDLT, Transpose
from mm_drake.kinematics.scalar import TRACE

if TYPE_CHECKING:
    from mm_drake.codegen import Param
    from mm_drake.dynamics.multibody import MultibodyWorkspace
    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = ["QP_TERMS", "QpStepTerms", "QpStepTermsFunction"]

#: The outputs of :func:`QpStepTerms`, in order.
QP_TERMS = ("tau_law", "a_law", "e", "edot", "w", "T", "t0", "B", "Bdot_eta", "L", "l0", "S",
            "qdot", "Sdot_eta")


def _SolveInputMatrix(StE, E_is_S, columns, what):
    """(Sᵀ E)⁻¹ applied to each of ``columns``, as eq. 9 solves it
    (:func:`~mm_drake.dynamics.reduced.InverseDynamicsTorque`): by LDLᵀ of Sᵀ S for E = S, by
    the normal equations otherwise."""
    if E_is_S:
        factors = FactorLDLT(StE, SingularInputMatrixError, what)
        return [SolveLDLT(factors, col) for col in columns]
    StEt = Transpose(StE)
    G = [[Dot(ci, cj) for cj in StEt] for ci in StEt]
    factors = FactorLDLT(G, SingularInputMatrixError, what)
    return [SolveLDLT(factors, MatVec(StEt, col)) for col in columns]


def QpStepTerms(law: TaskSpaceLaw, dynamics: ReducedDynamics, workspace: MultibodyWorkspace | Param,
                q: Sequence[Scalar], eta: Sequence[Scalar], r_d: Sequence[Scalar],
                rdot_d: Sequence[Scalar], rddot_d: Sequence[Scalar], kind: ScalarKind,
                holding: bool = False) -> list:
    """The step's data (see the module docstring), as the lists named in :data:`QP_TERMS`:

    - ``tau_law`` (m), ``a_law`` (m): eq. 9's torque and eq. 11's acceleration (the analytic
      law, unlimited), ``e``, ``edot`` (p): the task error and its rate, ``w``: √det(B Bᵀ);
    - ``T`` (m × m), ``t0`` (m): eq. 8 solved for τ, ``τ = T η̇ + t0`` with
      ``T = (Sᵀ E)⁻¹ M`` and ``t0 = (Sᵀ E)⁻¹ m`` (eq. 9 is this at η̇ = a);
    - ``B`` (p × m), ``Bdot_eta`` (p): the task Jacobian of the robot's own η and Ḃη;
    - ``L`` (k × m), ``l0`` (k): the constraint force along eq. 8, ``λ = L η̇ + l0``;
    - ``S`` (n × m), ``qdot`` (n) = S η and ``Sdot_eta`` (n) = Ṡη;
    - with ``holding``, also ``tau_hold`` (m): the effort that holds q at rest against gravity
      (eq. 9 at η = 0, η̇ = 0), what a passive counterbalance carries for its joints."""
    from mm_drake.systems.controller import TaskSpaceControl

    model = dynamics.model
    multibody = dynamics.multibody_dynamics
    tau_law, e, ed, w, _, a_law, _ = TaskSpaceControl(law, dynamics, workspace, q, eta, r_d,
                                                      rdot_d, rddot_d, kind)
    S, Sd_eta = model.SAndSdotEta(q, eta, kind)
    qdot = MatVec(S, eta)
    D, b = multibody.MassMatrixAndInverseDynamics(workspace, list(q) + qdot, Sd_eta)
    St = Transpose(S)
    DS_cols = [MatVec(D, col) for col in St]  # columns of D S (n each)
    M_cols = [MatVec(St, col) for col in DS_cols]  # columns of M = Sᵀ D S
    m_vec = MatVec(St, b)
    E = dynamics.E.Rows(q, S, kind)
    Et = Transpose(E)
    StE = [[Dot(si, ej) for ej in Et] for si in St]
    what = ("Sᵀ E: the inputs τ cannot produce every actuator acceleration η̇, so eq. 9 has no "
            "solution (use an input matrix E whose columns are independent of A(q))")
    solved = _SolveInputMatrix(StE, dynamics.E.mode == "S", M_cols + [m_vec], what)
    T = Transpose(solved[:-1])
    t0 = solved[-1]
    _, B, Bde = model.TaskTerms(q, eta, kind)
    k = model.num_constraints()
    L, l0 = [], []
    if k:
        # λ = (AᵀA)⁻¹ Aᵀ (D S η̇ + b − E τ) with τ = T η̇ + t0.
        A = model.ARows(q, kind)
        At = Transpose(A)
        AtA = [[Dot(ci, cj) for cj in At] for ci in At]
        factors = FactorLDLT(AtA, NotPositiveDefiniteError, "AᵀA (the constraint directions A(q))")
        E_T_cols = [MatVec(E, col) for col in Transpose(T)]  # columns of E T
        E_t0 = MatVec(E, t0)
        L_cols = [SolveLDLT(factors, MatVec(At, [x - y for x, y in zip(ds, et)]))
                  for ds, et in zip(DS_cols, E_T_cols)]
        L = Transpose(L_cols)
        l0 = SolveLDLT(factors, MatVec(At, [x - y for x, y in zip(b, E_t0)]))
    out = [tau_law, a_law, e, ed, w, T, t0, B, Bde, L, l0, S, qdot, Sd_eta]
    if holding:
        rest = [0.0 * x for x in eta]
        out.append(InverseDynamicsTorque(model, multibody, dynamics.E, workspace, q, rest, rest,
                                         kind))
    return out


def QpStepTermsFunction(law: TaskSpaceLaw, dynamics: ReducedDynamics,
                        holding: bool = False) -> Callable[..., tuple]:
    """The float function generated from :func:`QpStepTerms` for ``law`` and ``dynamics``:
    ``f(workspace, q, eta, r_d, rdot_d, rddot_d)`` returning the tuple of :data:`QP_TERMS`
    (and ``tau_hold`` with ``holding``; nested tuples of floats; inputs not checked). Cached per
    model, law and dynamics."""
    model = dynamics.model
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()

    def Build():
        def Implementation(tape, ws, q, eta, r_d, rdot_d, rddot_d):
            return QpStepTerms(law, dynamics, ws, q, eta, r_d, rdot_d, rddot_d, TRACE, holding)

        errors = {cls.__name__: cls for cls in (NotPositiveDefiniteError,
                                                SingularInputMatrixError,
                                                SingularTaskJacobianError)}
        return Trace("qp_step_terms", Implementation,
                     {"ws": None, "q": n, "eta": m, "r_d": p, "rdot_d": p, "rddot_d": p},
                     bindings=errors,
                     doc=f"the QP's step data {QP_TERMS} for {model.name}, generated from "
                         "control.qp_terms.QpStepTerms")

    key = ("qp_terms", law.Key(), dynamics.E.key, dynamics.multibody_dynamics.generated_code_key,
           holding)
    return Cached(model, key, Build)
