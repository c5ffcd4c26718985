"""What the whole-body QP needs at one control step, in one scalar-generic implementation: the
analytic law's command (eqs. 9-11), the reduced dynamics of eq. 8 as a linear equality in
(η̇, τ), the task Jacobian B, and the constraint force λ of eq. 7 as an affine function of
(η̇, τ).

- Reduced dynamics: ``M η̇ + m = Sᵀ E τ``, with ``M = Sᵀ D S`` and ``m = Sᵀ b``,
  ``b = D Ṡη + C q̇ + g`` (from ``MultibodyDynamics.MassMatrixAndInverseDynamics``),
  solved for τ as eq. 9 solves it: ``τ = T η̇ + t0``, ``T = (Sᵀ E)⁻¹ M``, ``t0 = (Sᵀ E)⁻¹ m``.
  Every (η̇, τ) the QP can choose lies on this affine set, so the QP's variable is η̇ and τ is
  eq. 9 at η̇ = the QP's acceleration: the dynamics hold exactly, not to a solver's tolerance.
- The constraint force: along eq. 8, ``D (S η̇ + Ṡη) + C q̇ + g − E τ = A λ``, so

      λ = (AᵀA)⁻¹ Aᵀ (D S η̇ + b − E τ) = L η̇ + l0     (τ = T η̇ + t0),

  the equation :func:`mm_drake.dynamics.reduced.ConstraintForce` evaluates at the η̇ of eq. 8;
  here its coefficients are returned (tested equal to it).
- The kinematics the barriers need: q̇ = S η, Ṡη and the rows of S (joint positions obey
  ``q̈ = S η̇ + Ṡη``).

:func:`QpProblem` turns these into the QP's rows and cost as one flat vector; for floats the
controller runs the function generated from it (:func:`QpProblemFunction`), as the analytic
controller runs the one generated from :func:`~mm_drake.systems.controller.TaskSpaceControl`.

Units: SI.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from mm_drake.codegen import Generated
from mm_drake.control.control_model import LawAcceleration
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

__all__ = ["QP_TERMS", "QpLayout", "QpNumbers", "QpProblem", "QpProblemFunction", "QpStepTerms"]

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
    model = dynamics.model
    multibody = dynamics.multibody_dynamics
    a_law, e, ed, w, _ = LawAcceleration(law, q, eta, r_d, rdot_d, rddot_d, kind)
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
    # Eq. 9 at a_law, τ = (Sᵀ E)⁻¹ (M a + m): from the same M and m as the QP's τ (no second
    # inverse-dynamics call; equal to InverseDynamicsTorque's to round-off, tested).
    tau_law = [Dot(row, a_law) + c for row, c in zip(T, t0)]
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


class QpLayout:
    """What :func:`QpProblem` assembles for one QP (fixed at the QP's construction): the
    actuators with an effort limit, those a counterbalance carries, those with a speed limit,
    the coordinates with joint limits, whether the friction rows and the distance rows need
    their data. :meth:`Params` packs the run-time numbers (weights, limits, barrier gains) into
    the parameter vector the generated function takes, so that these are not folded into it.

    The flat output: ``(name, size)`` in :attr:`fields`, in order."""

    def __init__(self, m: int, n: int, p: int, k: int, *, effort_index: Sequence[int],
                 compensated: Sequence[int], speed_index: Sequence[int],
                 joint_index: Sequence[int], friction: bool, distances: bool) -> None:
        self.m, self.n, self.p, self.k = m, n, p, k
        self.effort_index = tuple(int(j) for j in effort_index)
        self.compensated = tuple(int(j) for j in compensated)
        self.speed_index = tuple(int(j) for j in speed_index)
        self.joint_index = tuple(int(i) for i in joint_index)
        self.friction = bool(friction and k)
        self.distances = bool(distances)
        ne, nv, nj = len(self.effort_index), len(self.speed_index), len(self.joint_index)
        fields = [("tau_law", m), ("a_law", m), ("e", p), ("edot", p), ("w", 1), ("T", m * m),
                  ("t0", m), ("H", m * m), ("f", m), ("effort_lo", ne), ("effort_hi", ne),
                  ("speed_lo", nv), ("speed_hi", nv), ("joint_rows", nj * m),
                  ("joint_lo", nj), ("joint_hi", nj)]
        if self.friction:
            fields += [("L", k * m), ("l0", k)]
        if self.distances:
            fields += [("S", n * m), ("qdot", n), ("Sdot_eta", n)]
        self.fields = tuple(fields)
        self.slices = {}
        start = 0
        for name, size in fields:
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start
        # The parameter vector: w_n, w_t (p), effort (ne), speed (nv), speed horizon, the joint
        # barrier's k1 and k2, the joints' lower and upper limits (nj each).
        self.num_params = 1 + p + ne + nv + 1 + 2 + 2 * nj

    def Key(self) -> tuple:
        return (self.m, self.n, self.p, self.k, self.effort_index, self.compensated,
                self.speed_index, self.joint_index, self.friction, self.distances)

    @property
    def code_structure(self) -> tuple:
        """What the generated QP data is keyed by (``mm_drake.codegen.CodeStructure``)."""
        return self.Key()

    def Params(self, *, posture_weight: float, task_weight: Sequence[float],
               effort: Sequence[float], speed: Sequence[float], speed_horizon: float, k1: float,
               k2: float, lower: Sequence[float], upper: Sequence[float]) -> list[float]:
        """The parameter vector (see the class docstring): ``effort``, ``speed`` (already
        with its margin) for the layout's actuators, ``lower``/``upper`` (already with the
        margin) for its joints."""
        out = [float(posture_weight), *map(float, task_weight), *map(float, effort),
               *map(float, speed), float(speed_horizon), float(k1), float(k2),
               *map(float, lower), *map(float, upper)]
        if len(out) != self.num_params:
            raise ValueError(f"QpLayout.Params: {len(out)} numbers for {self.num_params}")
        return out


class QpNumbers:
    """The QP's run-time numbers (:meth:`QpLayout.Params`) as a parametrized object of generated
    code (``mm_drake.codegen.Generated``), as the law's gains are: a bound vector of the
    generated function, so one function serves every weight and limit."""

    def __init__(self, layout: QpLayout, values: Sequence[Scalar]) -> None:
        values = tuple(values)
        if len(values) != layout.num_params:
            raise ValueError(f"QpNumbers: {len(values)} numbers for {layout.num_params}")
        self.layout = layout
        self.parameters = values

    @property
    def code_structure(self) -> tuple:
        return self.layout.code_structure

    def WithParameters(self, values: Sequence[Scalar]) -> QpNumbers:
        return QpNumbers(self.layout, values)


def QpProblem(law: TaskSpaceLaw, dynamics: ReducedDynamics, layout: QpLayout,
              workspace: MultibodyWorkspace | Param, q: Sequence[Scalar], eta: Sequence[Scalar],
              r_d: Sequence[Scalar], rdot_d: Sequence[Scalar], rddot_d: Sequence[Scalar],
              numbers: QpNumbers, kind: ScalarKind) -> list:
    """The QP's data at one step as ONE flat list (``layout.fields``), from
    :func:`QpStepTerms`: the law's command, τ = T η̇ + t0, the cost (``H = Bᵀ W B + w_n I``,
    ``f = −H a_law``), the effort bounds on T η̇ (``−effort − t0 + τ_hold`` to
    ``effort − t0 + τ_hold``, τ_hold for a counterbalanced joint, else 0), the speed barrier's
    bounds on η̇ (``(±v − η)/T_v``), the joint barrier's rows (S's rows) and bounds
    (``−Ṡη − k₁ q̇ − k₂ (q − lower)`` and ``−Ṡη − k₁ q̇ + k₂ (upper − q)``), and, as the layout asks,
    the constraint force's map (L, l0) and the kinematics the distance rows need (S, q̇, Ṡη)."""
    L_ = layout
    m, p = L_.m, L_.p
    params = numbers.parameters
    terms = QpStepTerms(law, dynamics, workspace, q, eta, r_d, rdot_d, rddot_d, kind,
                        holding=bool(L_.compensated))
    tau_law, a_law, e, ed, w, T, t0, B, _, Lmat, l0, S, qdot, Sd_eta = terms[:14]
    ne, nv, nj = len(L_.effort_index), len(L_.speed_index), len(L_.joint_index)
    i = 0
    w_n = params[i]
    i += 1
    w_t = params[i:i + p]
    i += p
    effort = params[i:i + ne]
    i += ne
    speed = params[i:i + nv]
    i += nv
    horizon, k1, k2 = params[i], params[i + 1], params[i + 2]
    i += 3
    lower, upper = params[i:i + nj], params[i + nj:i + 2 * nj]
    WB = [[w_t[a] * x for x in B[a]] for a in range(p)]
    H = [[Dot([B[a][r] for a in range(p)], [WB[a][c] for a in range(p)])
          + (w_n if r == c else 0.0) for c in range(m)] for r in range(m)]
    f = [-Dot(row, a_law) for row in H]
    hold = [0.0] * m
    if L_.compensated:
        for j in L_.compensated:
            hold[j] = terms[14][j]
    effort_lo = [-effort[k] - t0[j] + hold[j] for k, j in enumerate(L_.effort_index)]
    effort_hi = [effort[k] - t0[j] + hold[j] for k, j in enumerate(L_.effort_index)]
    inv_h = 1.0 / horizon
    speed_lo = [(-speed[k] - eta[j]) * inv_h for k, j in enumerate(L_.speed_index)]
    speed_hi = [(speed[k] - eta[j]) * inv_h for k, j in enumerate(L_.speed_index)]
    joint_rows, joint_lo, joint_hi = [], [], []
    for k, c in enumerate(L_.joint_index):
        joint_rows += list(S[c])
        base = -Sd_eta[c] - k1 * qdot[c]
        joint_lo.append(base - k2 * (q[c] - lower[k]))
        joint_hi.append(base + k2 * (upper[k] - q[c]))
    out = [*tau_law, *a_law, *e, *ed, w, *[x for row in T for x in row], *t0,
           *[x for row in H for x in row], *f, *effort_lo, *effort_hi, *speed_lo, *speed_hi,
           *joint_rows, *joint_lo, *joint_hi]
    if L_.friction:
        out += [x for row in Lmat for x in row] + list(l0)
    if L_.distances:
        out += [x for row in S for x in row] + list(qdot) + list(Sd_eta)
    return out


def QpProblemFunction(law: TaskSpaceLaw, dynamics: ReducedDynamics, layout: QpLayout,
                      numbers: QpNumbers) -> Callable[..., tuple]:
    """The float function generated from :func:`QpProblem`: ``f(workspace, q, eta, r_d,
    rdot_d, rddot_d)`` returning the flat tuple of ``layout.fields`` (inputs not checked); its
    bound vectors ``law_params`` the law's parameters and ``qp_params`` the QP's ``numbers``.
    The code is generated once per model, law structure, dynamics and layout (not per
    parameter values: neither the QP's nor the law's; ``mm_drake.codegen.Generated``)."""
    model = dynamics.model
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()

    def Implementation(tape, ws, q, eta, r_d, rdot_d, rddot_d, traced_law, traced_numbers):
        return QpProblem(traced_law, dynamics, layout, ws, q, eta, r_d, rdot_d, rddot_d,
                         traced_numbers, TRACE)

    errors = {cls.__name__: cls for cls in (NotPositiveDefiniteError,
                                            SingularInputMatrixError,
                                            SingularTaskJacobianError)}
    return Generated(
        model, "qp_problem", Implementation,
        {"ws": None, "q": n, "eta": m, "r_d": p, "rdot_d": p, "rddot_d": p},
        given=(dynamics, layout), parametrized={"law_params": law, "qp_params": numbers},
        bindings=errors,
        doc=f"the QP's data {[name for name, _ in layout.fields]} for {model.name}, generated "
            "from control.qp_terms.QpProblem")
