"""The kinematic model of a wheeled mobile manipulator: a stationary serial chain whose first
joints carry nonholonomic constraints (the paper's Sections 2-3, eqs. 1-6 and 12).

``q`` (n) are the chain's joint coordinates (base first, then arm); ``η`` (m) the actuator
velocities; the wheels impose k constraints ``A(q)^T q̇ = 0``; ``q̇ = S(q) η`` with
``S = blockdiag(S_b, I)``; the task posture ``r = f(q)`` (p) has ``ṙ = J_r q̇ = B(q) η`` with
``B = J_r S`` (eq. 6).

Names: ``J`` / ``Jq_V_WE`` is the geometric Jacobian w.r.t. q̇; ``J_r`` the task posture's
Jacobian w.r.t. q̇; ``B`` the task Jacobian w.r.t. η. They are never the same matrix here
(q̇ ≠ η), so they never share a name.

Two interfaces. The ``Calc*`` methods take numpy arrays of any scalar type, check them and
return arrays. The scalar-generic methods ``ARows``, ``SRows``, ``SAndSdotEta``, ``BRows`` and
``TaskTerms`` take lists of scalars of a given kind (``mm_drake.kinematics.scalar``) and return
lists of rows, unchecked: they are the one implementation the ``Calc*`` methods, the dynamics,
the control law and the generated float code are built on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from mm_drake.codegen import Cached, Generated
from mm_drake.kinematics.algebra import Det, Dot, GramRootDeterminant, MatMul
from mm_drake.kinematics.bases import WheeledBase
from mm_drake.kinematics.kinematic_chain import REVOLUTE, KinematicChain
from mm_drake.kinematics.scalar import (
    FLOAT,
    TRACE,
    AsVector,
    DrakeScalar,
    Dual,
    DualOf,
    Scalar,
    ScalarKind,
    SinCosFor,
    Tangent,
    ToArray,
)
from mm_drake.kinematics.tasks import MakeTaskPosture, TaskPosture

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.math import RigidTransform_

__all__ = ["MobileManipulatorModel"]

# Samples used to decide whether the robot can move every task coordinate.
_RANK_SAMPLES = 8


class MobileManipulatorModel:
    """A wheeled mobile manipulator as a stationary manipulator with nonholonomic joints.

    Args:
        chain: the whole robot as one ``KinematicChain`` (base joints first): a DH
            ``SerialChain`` or a ``JointChain``.
        base: the ``WheeledBase`` that owns the chain's first ``base.num_positions()``
            coordinates.
        task: the task posture r = f(q): a name (``"planar_pose"``, ``"position_xy"``,
            ``"position"``, ``"pose"``, ``"pose_so3"``) or a ``TaskPosture``.
        name: a name for printing.

    Raises ValueError if the chain's first joints do not match the base (kind and axis: x and
    y must translate along the world's X and Y and φ turn about the vertical, at q = 0), or if
    the robot cannot move some task coordinate (B = J_r S loses rank at every sampled q).
    """

    def __init__(self, chain: KinematicChain, base: WheeledBase,
                 task: str | TaskPosture = "planar_pose", name: str = "") -> None:
        if not isinstance(chain, KinematicChain):
            raise ValueError(
                f"chain must be a KinematicChain (SerialChain or JointChain); got "
                f"{type(chain).__name__}")
        if not isinstance(base, WheeledBase):
            raise ValueError(f"base must be a WheeledBase; got {type(base).__name__}")
        self._chain = chain
        self._base = base
        self._task = MakeTaskPosture(task)
        self.name = name or "mobile manipulator"
        # q = [base coordinates that are chain joints (nbc); arm joints; base coordinates
        # that are not chain joints (e.g. a steering angle), appended at the end].
        self._n_chain = chain.num_joints()
        self._nbc = base.num_chain_positions()
        self._n_extra = base.num_positions() - self._nbc
        self._n = self._n_chain + self._n_extra
        self._nb = base.num_positions()
        self._k = base.num_constraints()
        self._mb = base.num_actuators()
        self._m = self._mb + (self._n_chain - self._nbc)
        self._p = self._task.size()
        self._e_index = self._n_chain + 1
        # Row of q for each base coordinate (in the base's order).
        self._base_rows = list(range(self._nbc)) + list(range(self._n_chain, self._n))
        self._CheckBaseMatchesChain()
        names = list(base.actuator_velocity_names())
        names += [f"{s}dot" for s in chain.joint_names()[self._nbc:]]
        self._eta_names = tuple(names)
        self._CheckTaskIsReachable()

    # ---- description -------------------------------------------------------------------
    @property
    def chain(self) -> KinematicChain:
        return self._chain

    @property
    def base(self) -> WheeledBase:
        return self._base

    @property
    def task(self) -> TaskPosture:
        return self._task

    def num_positions(self) -> int:
        """n: chain coordinates q."""
        return self._n

    def num_constraints(self) -> int:
        """k: nonholonomic constraints."""
        return self._k

    def num_actuators(self) -> int:
        """m = n - k: actuator velocities η."""
        return self._m

    def position_sampling_ranges(self) -> np.ndarray:
        """Half-widths for sampling q in checks: π for revolute joints, 2 m for prismatic
        ones, the base's own ranges for its coordinates outside the chain."""
        return np.array([np.pi if kind == REVOLUTE else 2.0 for kind in self._chain.joint_kinds()]
                        + list(self._base.extra_position_ranges()))

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each of shape (n,): the limits of q. The chain's joints are
        unbounded (a DH table has no limits); the base's coordinates outside the chain have the
        base's own (``WheeledBase.extra_position_limits``, e.g. a car's steering stops)."""
        limits = [(-np.inf, np.inf)] * self._n_chain + list(self._base.extra_position_limits())
        lower, upper = (np.array(v, dtype=float) for v in zip(*limits))
        return lower, upper

    def CheckPositionLimits(self, q: npt.ArrayLike) -> None:
        """Raises ValueError if a float q is outside :meth:`position_limits`, naming the
        coordinate, its value and its limits (e.g. an initial condition with the steering past
        its stop)."""
        q, kind = self._CheckedQ(q)
        if kind != ScalarKind.FLOAT:
            raise ValueError(f"CheckPositionLimits needs a float q; got {kind}")
        lower, upper = self.position_limits()
        for name, value, lo, hi in zip(self.position_names(), q, lower, upper):
            if not lo <= value <= hi:
                raise ValueError(
                    f"q coordinate {name!r} = {value:g} is outside its limits [{lo:g}, {hi:g}]"
                )

    def num_task_coordinates(self) -> int:
        """p: task posture coordinates r."""
        return self._p

    def position_names(self) -> tuple[str, ...]:
        """Names of q: the chain's joints, then the base's coordinates outside the chain."""
        return self._chain.joint_names() + tuple(self._base.extra_position_names())

    def actuator_velocity_names(self) -> tuple[str, ...]:
        return self._eta_names

    def constraint_names(self) -> tuple[str, ...]:
        """Names of the k constraint forces λ (the columns of A(q)): the base's."""
        return tuple(self._base.constraint_names())

    def task_coordinate_names(self) -> tuple[str, ...]:
        return self._task.coordinate_names

    def WrapPostureError(self, r_tilde: npt.ArrayLike) -> np.ndarray:
        """r̃ = r_d - r with angular coordinates wrapped to (-π, π]."""
        return self._task.WrapError(r_tilde)

    # ---- checks at construction ---------------------------------------------------------
    def _CheckBaseMatchesChain(self):
        nb, n = self._nbc, self._n_chain
        if nb > n:
            raise ValueError(f"the base has {nb} chain coordinates but the chain only {n} joints")
        kinds = self._base.joint_kinds()
        for i, (want, got) in enumerate(zip(kinds, self._chain.joint_kinds())):
            if got != want:
                raise ValueError(
                    f"chain joint {i + 1} ({self._chain.joint_names()[i]!r}) is {got} but "
                    f"{self._base.description()} needs a {want} joint there"
                )
        J0 = self._chain.CalcJacobian(np.zeros(n), "E")  # chain joints only
        ix, iy, iphi = self._base.pose_indices()
        expected = {ix: (3, [1, 0, 0], "translate along the world's X"),
                    iy: (3, [0, 1, 0], "translate along the world's Y"),
                    iphi: (0, [0, 0, 1], "turn about the world's vertical Z")}
        for i, (row, axis, what) in expected.items():
            got = J0[row:row + 3, i]
            if np.max(np.abs(got - axis)) > 1e-9:
                raise ValueError(
                    f"chain joint {i + 1} ({self._chain.joint_names()[i]!r}) must {what} for "
                    f"the base pose, but at q = 0 its axis in the world is {np.round(got, 6)}; "
                    "check the base transform X_W0 and the chain's first joints"
                )

    def _CheckTaskIsReachable(self):
        p, m = self._p, self._m
        if p > m:
            raise ValueError(
                f"task {self._task!r} has p = {p} coordinates but the robot only m = {m} actuator "
                f"velocities; choose a task with at most {m} coordinates"
            )
        rng = np.random.default_rng(0)
        lows = -self.position_sampling_ranges()
        moved = np.zeros(p, dtype=bool)
        best_rank = 0
        for _ in range(_RANK_SAMPLES):
            q = rng.uniform(lows, -lows)
            B = self.CalcB(q)
            moved |= np.linalg.norm(B, axis=1) > 1e-9
            best_rank = max(best_rank, np.linalg.matrix_rank(B, tol=1e-9))
        if not moved.all():
            frozen = [self._task.coordinate_names[i] for i in np.flatnonzero(~moved)]
            raise ValueError(
                f"the robot cannot move the task coordinate(s) {frozen} of task {self._task!r}: "
                f"their rows of B(q) = J_r S are zero at every sampled q; choose a task posture "
                f"the robot can move (e.g. 'planar_pose' or 'position_xy' for a planar arm)"
            )
        if best_rank < p:
            raise ValueError(
                f"the task coordinates {list(self._task.coordinate_names)} are not independent "
                f"for this robot: rank B(q) <= {best_rank} < p = {p} at every sampled q"
            )

    # ---- inputs -------------------------------------------------------------------------
    def _CheckedQ(self, q):
        return AsVector(q, self._n, "q")

    def _QEta(self, q, eta):
        q, kind = AsVector(q, self._n, "q")
        eta, kind_e = AsVector(eta, self._m, "eta")
        if kind != kind_e:
            if kind == ScalarKind.FLOAT:
                kind = kind_e
                q = np.array([_Promote(v, kind) for v in q], dtype=object)
            elif kind_e == ScalarKind.FLOAT:
                eta = np.array([_Promote(v, kind) for v in eta], dtype=object)
            else:
                raise ValueError(f"q is {kind} but eta is {kind_e}; use one scalar type")
        return q, eta, kind

    # ---- constraints and the configuration kinematic model (eqs. 2, 3, 12) ------------
    def ARows(self, q: Sequence[Scalar], kind: ScalarKind) -> list[list[Scalar]]:
        """A(q) as n rows of k scalars (any kind; unchecked)."""
        if self._k == 0:
            return [[] for _ in range(self._n)]
        sin, cos = SinCosFor(kind)
        return self._ScatterBaseRows(self._base.CalcA(self._BaseQ(q), sin, cos), self._k)

    def CalcA(self, q: npt.ArrayLike) -> np.ndarray:
        """A(q) (n x k): the constraints A(q)^T q̇ = 0 (eq. 7; eq. 12 for the paper's robot)."""
        q, kind = self._CheckedQ(q)
        sin, cos = SinCosFor(kind)
        if self._k == 0:
            return np.zeros((self._n, 0)) if kind == ScalarKind.FLOAT else np.empty(
                (self._n, 0), dtype=object)
        A_b = self._base.CalcA(self._BaseQ(q), sin, cos)
        return ToArray(self._ScatterBaseRows(A_b, self._k), kind)

    def _BaseQ(self, q):
        """The base's coordinates q_b, in the base's order."""
        if not self._n_extra:
            return q[: self._nbc]
        return [q[i] for i in self._base_rows]

    def _ScatterBaseRows(self, rows_b, width, arm_identity_offset=None):
        """n rows of ``width`` entries: the base's rows at their q indices, the arm's rows zero
        (or, with ``arm_identity_offset``, the identity block starting at that column)."""
        rows = [None] * self._n
        for row_b, i in zip(rows_b, self._base_rows):
            rows[i] = list(row_b) + [0.0] * (width - len(row_b))
        for a, i in enumerate(range(self._nbc, self._n_chain)):
            row = [0.0] * width
            if arm_identity_offset is not None:
                row[arm_identity_offset + a] = 1.0
            rows[i] = row
        return rows

    def SRows(self, q: Sequence[Scalar], kind: ScalarKind) -> list[list[Scalar]]:
        """S(q) as n rows of m scalars (any kind; unchecked)."""
        sin, cos = SinCosFor(kind)
        S_b = self._base.CalcS(self._BaseQ(q), sin, cos)
        return self._ScatterBaseRows(S_b, self._m, self._mb)

    def CalcS(self, q: npt.ArrayLike) -> np.ndarray:
        """S(q) (n x m) = blockdiag(S_b(q), I): q̇ = S(q) η (eqs. 2 and 6)."""
        q, kind = self._CheckedQ(q)
        return ToArray(self.SRows(q, kind), kind)

    def CalcSdot(self, q: npt.ArrayLike, eta: npt.ArrayLike) -> np.ndarray:
        """Ṡ(q, η) (n x m): the time derivative of S along q̇ = S η (used in eq. 8's m)."""
        q, eta, kind = self._QEta(q, eta)
        sin, cos = SinCosFor(kind)
        Sd_b = self._base.CalcSdot(self._BaseQ(q), eta[: self._mb], sin, cos)
        return ToArray(self._ScatterBaseRows(Sd_b, self._m), kind)

    def CalcQdot(self, q: npt.ArrayLike, eta: npt.ArrayLike) -> np.ndarray:
        """q̇ = S(q) η (eq. 2)."""
        q, eta, kind = self._QEta(q, eta)
        S = self.SRows(q, kind)
        return ToArray([Dot(row, eta) for row in S], kind)

    # ---- forward kinematics and the geometric Jacobian ---------------------------------
    def _ChainQ(self, q):
        q, kind = self._CheckedQ(q)
        return q[: self._n_chain], kind

    def CalcFramePoses(self, q: npt.ArrayLike) -> list[RigidTransform_]:
        """X_W0 … X_Wn, X_WE (see ``KinematicChain.CalcFramePoses``)."""
        return self._chain.CalcFramePoses(self._ChainQ(q)[0])

    def CalcFramePose(self, q: npt.ArrayLike, frame: int | str = "E") -> RigidTransform_:
        """X_WF of one frame (0 … n or "E")."""
        return self._chain.CalcFramePose(self._ChainQ(q)[0], frame)

    def CalcEndEffectorPose(self, q: npt.ArrayLike) -> RigidTransform_:
        """X_WE: the end-effector pose in the world (RigidTransform_[T])."""
        return self._chain.CalcFramePose(self._ChainQ(q)[0], "E")

    def CalcJacobian(self, q: npt.ArrayLike, frame: int | str = "E") -> np.ndarray:
        """J = Jq_V_WF (6 x n): geometric Jacobian of a frame, rows [ω; v], in W, w.r.t. q̇
        (eq. 5 by the geometric method). ``frame`` is 0 … n or "E" (default). Columns of base
        coordinates outside the chain (a steering angle) are zero."""
        q_chain, kind = self._ChainQ(q)
        J = self._chain.CalcJacobian(q_chain, frame)
        if self._n_extra:
            J = np.hstack([J, np.zeros((6, self._n_extra), dtype=J.dtype)])
            if kind != ScalarKind.FLOAT:
                J = ToArray(J.tolist(), kind)
        return J

    # ---- posture kinematics (eqs. 4-6) ---------------------------------------------------
    def _Point(self, q, qdot, kind):
        if self._n_extra:
            q = q[: self._n_chain]
            qdot = None if qdot is None else qdot[: self._n_chain]
        return self._chain.EvalPointKinematics(q, qdot, self._e_index, kind)

    def CalcPosture(self, q: npt.ArrayLike) -> np.ndarray:
        """r = f(q) (eq. 4), shape (p,)."""
        q, kind = self._CheckedQ(q)
        d = self._Point(q, None, kind)
        return ToArray(self._task.CalcPosture(d["R"], d["p"], kind.atan2, kind.sqrt), kind)

    def _JrRows(self, d, kind):
        rows = self._task.CalcJacobianRows(d["R"], d["p"], d["Jw"], d["Jv"], kind.atan2,
                                           kind.sqrt)
        if self._n_extra:
            rows = [list(row) + [0.0] * self._n_extra for row in rows]
        return rows

    def CalcPostureJacobian(self, q: npt.ArrayLike) -> np.ndarray:
        """J_r = ∂f/∂q (p x n), the task posture's Jacobian w.r.t. q̇ (eq. 5). For a task with
        rotation rows (``"pose_so3"``) those rows are the angular-velocity rows J_ω of the
        geometric Jacobian (ṙ = J_r q̇ is then E's spatial velocity, not d/dt r)."""
        q, kind = self._CheckedQ(q)
        return ToArray(self._JrRows(self._Point(q, None, kind), kind), kind)

    def BRows(self, q: Sequence[Scalar], kind: ScalarKind) -> list[list[Scalar]]:
        """B(q) = J_r S as p rows of m scalars (any kind; unchecked)."""
        return MatMul(self._JrRows(self._Point(q, None, kind), kind), self.SRows(q, kind))

    def CalcB(self, q: npt.ArrayLike) -> np.ndarray:
        """B(q) = J_r(q) S(q) (p x m): ṙ = B(q) η (eq. 6)."""
        q, kind = self._CheckedQ(q)
        Jr = self._JrRows(self._Point(q, None, kind), kind)
        return ToArray(MatMul(Jr, self.SRows(q, kind)), kind)

    def CalcPostureVelocity(self, q: npt.ArrayLike, eta: npt.ArrayLike) -> np.ndarray:
        """ṙ = B(q) η (eq. 6); for ``"pose_so3"`` E's spatial velocity (v_WE, ω_WE)."""
        q, eta, kind = self._QEta(q, eta)
        B = MatMul(self._JrRows(self._Point(q, None, kind), kind), self.SRows(q, kind))
        return ToArray([Dot(row, eta) for row in B], kind)

    def CalcBdotTimesEta(self, q: npt.ArrayLike, eta: npt.ArrayLike) -> np.ndarray:
        """Ḃ(q, η) η = J̇_r q̇ + J_r Ṡ η along q̇ = S η (the term in eq. 11), shape (p,)."""
        q, eta, kind = self._QEta(q, eta)
        return ToArray(self.TaskTerms(q, eta, kind)[2], kind)

    def CalcTaskKinematics(self, q: npt.ArrayLike,
                           eta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r, B, Ḃη) in one pass: what the controller of eq. 11 needs (hot path)."""
        q, eta, kind = self._QEta(q, eta)
        r, B, Bdot_eta = self.TaskTerms(q, eta, kind)
        return ToArray(r, kind), ToArray(B, kind), ToArray(Bdot_eta, kind)

    def TaskTerms(self, q: Sequence[Scalar], eta: Sequence[Scalar], kind: ScalarKind
                  ) -> tuple[list[Scalar], list[list[Scalar]], list[Scalar]]:
        """(r (p), B rows (p × m), Ḃη (p)) as lists (any kind; unchecked): eqs. 4-6 and the
        term of eq. 11, in one pass."""
        return self.TaskFrameTerms(q, eta, kind)[:3]

    def TaskErrorTerms(self, q: Sequence[Scalar], eta: Sequence[Scalar],
                       r_d: Sequence[Scalar], rdot_d: Sequence[Scalar],
                       rddot_d: Sequence[Scalar] | None, kind: ScalarKind) -> tuple:
        """The task error of the control law and its rates (any kind; unchecked): ``(e, ė, h,
        to_velocity, (r, B, Ḃη))`` with ``ë = h − B̃ η̇`` (see
        ``TaskPosture.CalcErrorTerms``; h is None when ``rddot_d`` is None)."""
        r, B, Bde, frame = self.TaskFrameTerms(q, eta, kind)
        e, ed, h, to_velocity = self._task.CalcErrorTerms(frame, r, B, Bde, eta, r_d, rdot_d,
                                                          rddot_d, kind)
        return e, ed, h, to_velocity, (r, B, Bde)

    def CalcTaskErrors(self, q: npt.ArrayLike, eta: npt.ArrayLike, r_d: npt.ArrayLike,
                       rdot_d: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(e, ė): the task error the control law drives to zero and its time derivative at
        (q, η) for the desired (r_d, ṙ_d): ``r_d − r`` (angles wrapped) and ``ṙ_d − B η`` for
        most tasks; for ``"pose_so3"`` ``(p_d − p_WE, Log(R_d R_WEᵀ))`` and its derivative
        (``PoseSO3``)."""
        q, eta, kind = self._QEta(q, eta)
        p = self._p
        r_d, _ = AsVector(r_d, p, "r_d")
        rdot_d, _ = AsVector(rdot_d, p, "rdot_d")
        e, ed, _, _, _ = self.TaskErrorTerms(q, eta, list(r_d), list(rdot_d), None, kind)
        return ToArray(e, kind), ToArray(ed, kind)

    def TaskFrameTerms(self, q: Sequence[Scalar], eta: Sequence[Scalar],
                       kind: ScalarKind) -> tuple:
        """:meth:`TaskTerms` and the end-effector frame's data (``R`` row-major R_WE, ``p``,
        the Jacobian columns, velocities and bias accelerations: ``EvalPointKinematics``)."""
        sin, cos = SinCosFor(kind)
        atan2, sqrt = kind.atan2, kind.sqrt
        S = self.SRows(q, kind)
        qdot = [Dot(row, eta) for row in S]
        d = self._Point(q, qdot, kind)
        r = self._task.CalcPosture(d["R"], d["p"], atan2, sqrt)
        Jr = self._JrRows(d, kind)
        B = MatMul(Jr, S)
        bias = self._task.CalcBias(d, atan2, sqrt)
        if bias is None:
            bias = self._BiasByDual(q, qdot, kind)
        Sd_b = self._base.CalcSdot(self._BaseQ(q), eta[: self._mb], sin, cos)
        # J_r Ṡ η: Ṡ is zero outside the base's rows.
        Sd_eta = [Dot(row, eta[: self._mb]) for row in Sd_b]
        Bdot_eta = []
        for i in range(self._p):
            total = bias[i]
            for value, row in zip(Sd_eta, self._base_rows):
                total = total + Jr[i][row] * value
            Bdot_eta.append(total)
        return r, B, Bdot_eta, d

    def _BiasByDual(self, q, qdot, kind):
        """J̇_r q̇ by forward-mode differentiation along q̇: J_r at the dual numbers q + ε q̇
        carries (d/dt J_r) in its derivative parts (any scalar kind; for task postures
        without a closed-form bias)."""
        dual = DualOf(kind)
        q_dual = _Duals(q, qdot)
        d = self._Point(q_dual, None, dual)  # chain part only
        Jr = self._JrRows(d, dual)
        out = []
        for row in Jr:
            total = 0.0
            for entry, vi in zip(row, qdot):
                rate = Tangent(entry)
                if not (isinstance(rate, float) and rate == 0.0):
                    total = total + rate * vi
            out.append(total)
        return out

    def BDirectionalDerivatives(self, q: Sequence[Scalar],
                                kind: ScalarKind) -> list[list[list[Scalar]]]:
        """``[D_j B for j < m]``: ``D_j B = Σ_k ∂B/∂q_k S_kj``, the derivative of B(q) along the
        configuration direction S(q) e_j (actuator j), each p rows of m (any kind; unchecked).
        ``D_j B = (D_s J_r) S + J_r D_s S`` with s = S e_j: ``D_s J_r`` in closed form where
        the task has one (``TaskPosture.CalcJacobianRowsDerivative``: every task on the
        geometric Jacobian), else by dual numbers through B = J_r S; ``D_s S = Ṡ(q, e_j)``."""
        sin, cos = SinCosFor(kind)
        S = self.SRows(q, kind)
        d = self._Point(q, None, kind)
        Jr = self._JrRows(d, kind)
        out = []
        for j in range(self._m):
            s = [row[j] for row in S]
            DJr = self._task.CalcJacobianRowsDerivative(d, s[: self._n_chain])
            if DJr is None:
                B_dual = self.BRows([Dual(x, t) for x, t in zip(q, s)], DualOf(kind))
                out.append([[Tangent(b) for b in row] for row in B_dual])
                continue
            if self._n_extra:
                DJr = [list(row) + [0.0] * self._n_extra for row in DJr]
            DB = MatMul(DJr, S)
            if j < self._mb:
                e_j = [1.0 if k == j else 0.0 for k in range(self._mb)]
                DS = self._ScatterBaseRows(self._base.CalcSdot(self._BaseQ(q), e_j, sin, cos),
                                           self._m)
                JrDS = MatMul(Jr, DS)
                DB = [[_AddSkip(a, b) for a, b in zip(ra, rb)] for ra, rb in zip(DB, JrDS)]
            out.append(DB)
        return out

    def CalcManipulability(self, q: npt.ArrayLike) -> DrakeScalar:
        """√det(B Bᵀ): Yoshikawa's manipulability of the task posture w.r.t. η."""
        B = self.CalcB(q)
        if B.dtype != object:
            return float(GramRootDeterminant(B))
        BBt = B.dot(B.T)
        kind = ScalarKind.AUTODIFF if isinstance(B.flat[0], AutoDiffXd) else ScalarKind.SYMBOLIC
        return kind.sqrt(Det(BBt.tolist()))

    # ---- batches of configurations (vectorized) ------------------------------------------
    def CalcBatchKinematics(self, Q: npt.ArrayLike) -> dict[str, np.ndarray]:
        """The end effector's kinematics at N configurations at once, for workspace and
        base-placement maps: ``Q`` (N, n) -> a dict of arrays ``X_WE`` (N, 4, 4), ``J``
        (N, 6, n, the geometric Jacobian Jq_V_WE w.r.t. q̇, rows [ω; v]), ``r`` (N, p), ``B``
        (N, p, m) and ``manipulability`` (N,) = √det(B Bᵀ).

        One call of numpy code generated from the same implementation as ``CalcJacobian``,
        ``CalcPosture`` and ``CalcB`` (each operation on N samples at once), not a loop.

        Raises:
            ValueError: Q is not an (N, n) array of finite numbers (N >= 1).
        """
        Q = np.asarray(Q, dtype=float)
        n, m, p = self._n, self._m, self._p
        if Q.ndim == 1 and Q.shape == (n,):
            Q = Q[None, :]
        if Q.ndim != 2 or Q.shape[1] != n or Q.shape[0] < 1:
            raise ValueError(f"Q must be an (N, {n}) array of configurations "
                             f"{list(self.position_names())}; got shape {Q.shape}")
        if not np.all(np.isfinite(Q)):
            bad = sorted({int(i) for i in np.argwhere(~np.isfinite(Q))[:, 0]})
            raise ValueError(f"Q must be finite; rows {bad[:10]} are not")
        fn = self._BatchKinematicsFunction()
        count = Q.shape[0]
        out = [np.broadcast_to(np.asarray(v, dtype=float), (count,)) for v in fn(Q.T)]
        R = np.stack(out[0:9], axis=-1).reshape(count, 3, 3)
        X = np.zeros((count, 4, 4))
        X[:, :3, :3] = R
        X[:, :3, 3] = np.stack(out[9:12], axis=-1)
        X[:, 3, 3] = 1.0
        k = 12
        J = np.stack(out[k:k + 6 * n], axis=-1).reshape(count, 6, n)
        k += 6 * n
        r = np.stack(out[k:k + p], axis=-1).reshape(count, p)
        k += p
        B = np.stack(out[k:k + p * m], axis=-1).reshape(count, p, m)
        return {"X_WE": X, "J": J, "r": r, "B": B, "manipulability": GramRootDeterminant(B)}

    def _BatchKinematicsFunction(self):
        def Implementation(tape, q):
            n = self._n
            d = self._Point(q, None, TRACE)
            Jw, Jv = d["Jw"], d["Jv"]
            zero = [0.0, 0.0, 0.0]
            cols = [(Jw[i] if i < len(Jw) else zero, Jv[i] if i < len(Jv) else zero)
                    for i in range(n)]
            J = [[cols[i][0][r] for i in range(n)] for r in range(3)] + [
                [cols[i][1][r] for i in range(n)] for r in range(3)]
            r = self._task.CalcPosture(d["R"], d["p"], TRACE.atan2, TRACE.sqrt)
            B = self.BRows(q, TRACE)
            return [*d["R"], *d["p"], *[e for row in J for e in row], *r,
                    *[e for row in B for e in row]]

        return Generated(self, "batch_kinematics", Implementation, {"q": self._n},
                         vectorized=True,
                         doc=f"(R_WE, p_WE, J, r, B) of {self.name} over N configurations, "
                             "generated from the model's kinematics")

    # ---- generated float functions for the hot path ---------------------------------
    def SymbolicVariables(self) -> tuple[list[Variable], list[Variable]]:
        """Symbolic q (named after the joints) and η (named after the actuator velocities)."""
        return Cached(self, "symbolic_variables", lambda: (
            [Variable(s) for s in self.position_names()],
            [Variable(s) for s in self.actuator_velocity_names()]))

    def TaskKinematicsFunction(self) -> Callable[..., tuple]:
        """The float function ``f(q, eta) -> (r, B, Ḃη)`` generated from this model's one
        implementation (:meth:`CalcTaskKinematics` traced, see :mod:`mm_drake.codegen`): the
        same quantities with no input checks, as tuples (r: p, B: p·m row-major, Ḃη: p)."""
        def Implementation(tape, q, eta):
            r, B, Bde = self.TaskTerms(q, eta, TRACE)
            return [r, [e for row in B for e in row], Bde]

        return Generated(self, "task_kinematics", Implementation,
                         {"q": self._n, "eta": self._m},
                         doc=f"(r, B, Bdot eta) of {self.name}, generated from "
                             "MobileManipulatorModel.CalcTaskKinematics")

    def ConfigurationKinematicsFunction(self) -> Callable[..., tuple]:
        """The float function ``f(q, eta) -> (S, Ṡη)`` (S row-major n·m, Ṡη of size n),
        generated from :meth:`CalcS` and :meth:`CalcSdot` (no input checks)."""
        def Implementation(tape, q, eta):
            S, Sd_eta = self.SAndSdotEta(q, eta, TRACE)
            return [[e for row in S for e in row], Sd_eta]

        return Generated(self, "configuration_kinematics", Implementation,
                         {"q": self._n, "eta": self._m},
                         doc=f"(S, Sdot eta) of {self.name}, generated from "
                             "MobileManipulatorModel.CalcS and CalcSdot")

    def PlantOutputs(self, q: Sequence[Scalar], eta: Sequence[Scalar],
                     kind: ScalarKind) -> list[list[Scalar]]:
        """[q̇, r, ṙ] (n, p, p) at (q, η), as lists (any scalar kind; unchecked): the plant's
        outputs of eqs. 2, 4 and 6 in one implementation."""
        S = self.SRows(q, kind)
        qdot = [Dot(row, eta) for row in S]
        r, B, _ = self.TaskTerms(q, eta, kind)  # Ḃη unused: not generated
        return [qdot, r, [Dot(row, eta) for row in B]]

    def PlantOutputsFunction(self, kind: ScalarKind = FLOAT) -> Callable[..., tuple]:
        """``f(q, eta) -> (q̇, r, ṙ)`` (:meth:`PlantOutputs`, no input checks) on scalars of
        ``kind``: for floats the function generated from it, for the other kinds
        :meth:`PlantOutputs` itself."""
        if kind is not FLOAT:
            return lambda q, eta: self.PlantOutputs(q, eta, kind)

        def Implementation(tape, q, eta):
            return self.PlantOutputs(q, eta, TRACE)

        return Generated(self, "plant_outputs", Implementation, {"q": self._n, "eta": self._m},
                         doc=f"(qdot, r, rdot) of {self.name}, generated from "
                             "MobileManipulatorModel.PlantOutputs")

    def SAndSdotEta(self, q: Sequence[Scalar], eta: Sequence[Scalar],
                    kind: ScalarKind) -> tuple[list[list[Scalar]], list[Scalar]]:
        """(S(q) rows, Ṡη (n)) as lists (any scalar kind; unchecked)."""
        sin, cos = SinCosFor(kind)
        S = self.SRows(q, kind)
        Sd_b = self._base.CalcSdot(self._BaseQ(q), eta[: self._mb], sin, cos)
        Sd_eta = [Dot(row, eta[: self._mb]) for row in self._ScatterBaseRows(Sd_b, self._mb)]
        return S, Sd_eta

    def __repr__(self):
        return (f"MobileManipulatorModel({self.name!r}, n={self._n}, k={self._k}, m={self._m}, "
                f"task={self._task!r})")


def _Duals(values, tangents):
    return [Dual(v, t) for v, t in zip(values, tangents)]


def _Promote(v, kind):
    if kind == ScalarKind.AUTODIFF:
        return AutoDiffXd(float(v))
    return Expression(float(v))


def _AddSkip(a, b):
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b

