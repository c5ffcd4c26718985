"""The rigid-body terms of eq. 7, D(q) and b = D(q) v̇ + C(q, v) v + g(q), by recursive algorithms
on lists of scalars of any kind, from a tree extracted from the robot's own MultibodyPlant.

Why. The reduced dynamics (eq. 8), eq. 9 and the QP's step data need D and b at every
evaluation. Drake computes them (``CalcMassMatrix``, ``CalcInverseDynamics``), but called from
generated code each call crosses into Python, writes a Context and converts arrays. Written once
here on scalars, the same two algorithms run on floats, AutoDiffXd, symbolic Expressions and the
tracing scalar, so that :mod:`mm_drake.codegen` inlines them into the generated (and compiled)
functions of the equations: one straight-line function, no crossing.

One description. :meth:`RigidBodyTree.FromPlant` reads the tree off a finalized float
``MultibodyPlant`` (the one :class:`~mm_drake.dynamics.multibody.MultibodyDynamics` already
built from the robot's URDF): per mobilizer its parent, the fixed pose of its joint frame F in
the parent's frame, its joint kind and axis, and the spatial inertia it moves, each body's
``SpatialInertia`` as Drake holds it, bodies welded together summed into one composite (with
Drake's own ``ReExpress``/``Shift``); and the plant's gravity. Drake's plant stays the
independent reference: :meth:`FromPlant` checks the tree against ``CalcMassMatrix`` and
``CalcInverseDynamics`` at random states before returning it, and the tests compare both on
every robot preset.

Frames (monogram notation). Each mobilizer k moves its body's frame M_k (the joint's frame on
its child, Drake's M) relative to the joint's frame F_k on the parent, which is fixed in the
parent mobilizer's frame M_λ (or in the world W): ``X_PF`` is F's pose in that parent frame P.
A revolute joint turns M about the unit axis a (the same vector in F and in M) by q, a prismatic
one slides M along a by q. A Drake ``PlanarJoint`` (x, y, θ) is three mobilizers on massless
intermediate frames: prismatic along F's x, prismatic along y, revolute about z (Drake's
X_FM = [R_z(θ), (x, y, 0)], v = (ẋ, ẏ, θ̇)). Every quantity of mobilizer k is expressed in M_k
and taken about its origin Mo_k: its composite mass m, first moment h = m p_MoMcm and rotational
inertia I_Mo.

The algorithms (Featherstone's, in 3-vectors):

- inverse dynamics by the recursive Newton-Euler algorithm: an outward pass of angular velocity
  ω, angular acceleration α and the linear acceleration of each origin (with gravity entering as
  the world's acceleration −g, as if the robot stood in an elevator going up at g), an inward
  pass of the force f and moment n each body's subtree needs, projected on the joint axes:
  b = D v̇ + C v + g, Drake's ``CalcInverseDynamics`` with gravity as an applied force;
- the mass matrix by the composite-rigid-body algorithm: the inertia of each subtree, the
  momentum it gets from a unit joint rate, carried inward to every ancestor's axis.

Drake's joint damping is not part of eq. 7 and not here (the workspaces that give Drake's b zero
it); a joint actuator's reflected inertia (rotor inertia times the gear ratio squared) is, as in
Drake's ``CalcMassMatrix`` and ``CalcInverseDynamics``: D_kk + J_r and b_k + J_r v̇_k. A mass
scale s (model-error studies, :meth:`MultibodyDynamics.ScaleMassesAndInertias`) multiplies the
bodies' terms, as Drake's ``RigidBody.SetMass`` scales a body's whole spatial inertia.

Scalars and generated code. Constants (the fixed poses, axes, inertias) are Python floats, with
entries within 1e-15 of 0 or ±1 made exact (cos(π/2) is 6.1e-17 in floating point): the
arithmetic skips exact zeros and unit factors (:func:`~mm_drake.kinematics.kinematic_chain.Ops`)
for every kind but float, so a joint about a coordinate axis, a massless frame or a zero offset
costs nothing in generated code. On floats the results equal Drake's to rounding (the tests:
~1e-15 relative), not bit for bit: the operations differ.

Units: SI (m, rad, kg, kg m², N, N m).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, JointIndex, MultibodyForces_

from mm_drake.codegen import Generated
from mm_drake.dynamics.multibody_plant import PositionNames
from mm_drake.kinematics.joint_chain import (
    AxisConsts,
    CoordinateAxis,
    Rodrigues,
    TimesRotK,
)
from mm_drake.kinematics.kinematic_chain import PRISMATIC, REVOLUTE, Ops, SnapConstant
from mm_drake.kinematics.scalar import FLOAT, TRACE

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant

    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = [
    "CHECK_RELATIVE_TOLERANCE",
    "Mobilizer",
    "RigidBodyTree",
]

#: :meth:`RigidBodyTree.FromPlant` refuses a tree whose D or b differs from Drake's by more than
#: this fraction of their largest entry at a random state: far above rounding (~1e-15), far
#: below any modelling difference (a missed inertia, a wrong frame or axis: ~1e-2).
CHECK_RELATIVE_TOLERANCE = 1e-9

# Entries of an inertia within this fraction of the largest moment of the composite (or of a
# first moment within this fraction of its mass times a metre) are Drake's re-expression
# round-off of a structural zero, made exact.
_INERTIA_SNAP = 1e-15

_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_ZERO3 = (0.0, 0.0, 0.0)
_PLANAR_AXES = ((PRISMATIC, (1.0, 0.0, 0.0)), (PRISMATIC, (0.0, 1.0, 0.0)),
                (REVOLUTE, (0.0, 0.0, 1.0)))


@dataclass(frozen=True)
class Mobilizer:
    """One single-DOF mobilizer of a :class:`RigidBodyTree` (see the module docstring for the
    frames).

    Attributes:
        name: its coordinate's name (the plant's position name, e.g. ``arm_1_joint`` or
            ``planar_base_x``).
        kind: ``"revolute"`` or ``"prismatic"``.
        parent: the index of the parent mobilizer in the tree (always smaller), -1 for the world.
        coordinate: the index of its coordinate in q (and v, v̇) of the tree's callers.
        R_PF: the rotation of the joint frame F in the parent frame P, 9 floats row-major.
        p_PF: the position of F's origin in P, expressed in P (m).
        axis: the unit joint axis, in F (and M).
        mass: the mass it moves rigidly (kg): its body and every body welded to it.
        h: that composite's first moment about Mo, m p_MoMcm, expressed in M (kg m).
        I: its rotational inertia about Mo, expressed in M, 9 floats row-major (kg m²).
        reflected_inertia: its actuator's rotor inertia times the gear ratio squared (kg m² or
            kg; 0 without an actuator).
        bodies: the names of the plant's bodies it moves rigidly (empty for a planar joint's
            massless intermediate frames).
    """

    name: str
    kind: str
    parent: int
    coordinate: int
    R_PF: tuple[float, ...]
    p_PF: tuple[float, float, float]
    axis: tuple[float, float, float]
    mass: float
    h: tuple[float, float, float]
    I: tuple[float, ...]  # noqa: E741 - the inertia's usual name
    reflected_inertia: float = 0.0
    bodies: tuple[str, ...] = ()

    def Values(self) -> tuple:
        """Every number that defines it, in a fixed order (for the tree's fingerprint)."""
        return (self.kind, self.parent, self.coordinate, *self.R_PF, *self.p_PF, *self.axis,
                self.mass, *self.h, *self.I, self.reflected_inertia)


class _Prepared:
    """A mobilizer's constants in the form the algorithms use: the rotation R_PF (None for the
    identity), the joint's rotation (a coordinate axis (k, ±1) or Rodrigues' constants), the
    prismatic axis in P (u = R_PF a) and whether it carries inertia."""

    __slots__ = ("parent", "coordinate", "revolute", "R", "p", "axis", "coordinate_axis",
                 "rodrigues", "u", "mass", "h", "I", "reflected", "massive")

    def __init__(self, mob: Mobilizer):
        self.parent = mob.parent
        self.coordinate = mob.coordinate
        self.revolute = mob.kind == REVOLUTE
        self.R = None if mob.R_PF == _IDENTITY else list(mob.R_PF)
        self.p = list(mob.p_PF)
        self.axis = list(mob.axis)
        self.coordinate_axis = CoordinateAxis(mob.axis)
        self.rodrigues = None if self.coordinate_axis is not None else AxisConsts(mob.axis)
        R = mob.R_PF
        self.u = [SnapConstant(R[3 * r] * mob.axis[0] + R[3 * r + 1] * mob.axis[1]
                               + R[3 * r + 2] * mob.axis[2]) for r in range(3)]
        self.mass = mob.mass
        self.h = list(mob.h)
        self.I = list(mob.I)
        self.reflected = mob.reflected_inertia
        self.massive = mob.mass != 0.0 or any(v != 0.0 for v in mob.I)


# ---- small 3-vector helpers on top of the chains' operations --------------------------------
def _TMatVec(ops, A, v):
    """Aᵀ v for a row-major 3 × 3 A."""
    add, mul = ops.add, ops.mul
    return [add(add(mul(A[0], v[0]), mul(A[3], v[1])), mul(A[6], v[2])),
            add(add(mul(A[1], v[0]), mul(A[4], v[1])), mul(A[7], v[2])),
            add(add(mul(A[2], v[0]), mul(A[5], v[1])), mul(A[8], v[2]))]


def _Congruence(ops, E, I):
    """E I Eᵀ of a symmetric row-major I (only its upper triangle computed; symmetric out)."""
    EI = ops.MatMul(E, I)
    add, mul = ops.add, ops.mul
    out = [0.0] * 9
    for r in range(3):
        a0, a1, a2 = EI[3 * r], EI[3 * r + 1], EI[3 * r + 2]
        for c in range(r, 3):
            v = add(add(mul(a0, E[3 * c]), mul(a1, E[3 * c + 1])), mul(a2, E[3 * c + 2]))
            out[3 * r + c] = out[3 * c + r] = v
    return out


def _ShiftedInertia(ops, I, m, h, r):
    """The rotational inertia about a point P of a body whose inertia about Q is I, with mass m
    and first moment h about Q, where r = p_PQ (all in one frame):
    I + (2 r·h + m |r|²) 1 − (r hᵀ + h rᵀ) − m r rᵀ (the parallel-axis theorem twice)."""
    add, sub, mul = ops.add, ops.sub, ops.mul
    diag = add(mul(2.0, ops.Dot3(r, h)), mul(m, ops.Dot3(r, r)))
    out = [0.0] * 9
    for i in range(3):
        for j in range(i, 3):
            v = sub(I[3 * i + j], add(add(mul(r[i], h[j]), mul(h[i], r[j])),
                                      mul(m, mul(r[i], r[j]))))
            if i == j:
                v = add(v, diag)
            out[3 * i + j] = out[3 * j + i] = v
    return out


class RigidBodyTree:
    """The rigid-body tree of a robot: its single-DOF mobilizers (parents before children) and
    gravity, with D(q) and b(q, v, v̇) = D v̇ + C v + g on lists of scalars of any kind.

    Build one with :meth:`FromPlant` (the usual way: from the robot's MultibodyPlant), or from
    :class:`Mobilizer` values (checked: parents before children, each coordinate once, unit
    axes, rotations, non-negative masses).

    Args:
        mobilizers: the mobilizers, each parent before its children.
        gravity_vector: the acceleration of gravity in the world, m/s² (Drake's
            ``gravity_field().gravity_vector()``).

    Raises:
        ValueError: naming the mobilizer and what is wrong with it.
    """

    def __init__(self, mobilizers: Sequence[Mobilizer],
                 gravity_vector: Sequence[float] = (0.0, 0.0, -9.81)) -> None:
        mobilizers = tuple(mobilizers)
        n = len(mobilizers)
        if n == 0:
            raise ValueError("a RigidBodyTree needs at least one mobilizer; got none")
        coordinates = sorted(m.coordinate for m in mobilizers if isinstance(m, Mobilizer))
        for k, mob in enumerate(mobilizers):
            if not isinstance(mob, Mobilizer):
                raise ValueError(f"mobilizer {k} must be a Mobilizer; got {type(mob).__name__}")
            _CheckMobilizer(mob, k)
        if coordinates != list(range(n)):
            raise ValueError(
                f"the mobilizers' coordinates must be 0..{n - 1}, each once; got "
                f"{[m.coordinate for m in mobilizers]}")
        g = np.asarray(gravity_vector, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity_vector must be 3 finite numbers (m/s²); got "
                             f"{gravity_vector!r}")
        self._mobilizers = mobilizers
        self._n = n
        self._gravity = tuple(float(v) for v in g)
        self._prepared = tuple(_Prepared(m) for m in mobilizers)
        self._children = [[] for _ in range(n)]
        for k, mob in enumerate(mobilizers):
            if mob.parent >= 0:
                self._children[mob.parent].append(k)
        digest = hashlib.sha256(repr((self._gravity, [m.Values() for m in mobilizers]))
                                .encode()).hexdigest()
        self._fingerprint = digest[:20]

    # ---- description ------------------------------------------------------------------
    @property
    def mobilizers(self) -> tuple[Mobilizer, ...]:
        """The mobilizers, each parent before its children."""
        return self._mobilizers

    def num_positions(self) -> int:
        """n, the size of q, v and v̇ (one coordinate per mobilizer)."""
        return self._n

    @property
    def gravity_vector(self) -> tuple[float, float, float]:
        """The acceleration of gravity in the world (m/s²)."""
        return self._gravity

    @property
    def fingerprint(self) -> str:
        """A hash of every number of the tree: what code generated from it depends on."""
        return self._fingerprint

    def __repr__(self) -> str:
        return (f"RigidBodyTree(n={self._n}, mass={sum(m.mass for m in self._mobilizers):.6g} "
                f"kg, fingerprint={self._fingerprint!r})")

    # ---- from Drake --------------------------------------------------------------------
    @classmethod
    def FromPlant(cls, plant: MultibodyPlant, position_order: Sequence[int] | None = None, *,
                  check: bool = True) -> RigidBodyTree:
        """The tree of a finalized float ``MultibodyPlant`` whose joints are welds, single-DOF
        revolute or prismatic joints and planar joints, at its default parameters.

        Args:
            plant: the plant (``MultibodyDynamics.plant``).
            position_order: for each coordinate of the callers' q, the index of the plant
                position it is (default: the plant's order), as ``MultibodyDynamics`` takes it.
            check: compare D and b with Drake's ``CalcMassMatrix`` and ``CalcInverseDynamics``
                (gravity as an applied force) at 4 random states and refuse a difference above
                :data:`CHECK_RELATIVE_TOLERANCE` of their largest entry.

        Raises:
            ValueError: a plant that is not a finalized float plant, a joint of another type,
                a body on no path from the world, or a tree that disagrees with Drake (the
                state and both values).
        """
        tree = cls(*_ExtractTree(plant, position_order))
        if check:
            _CheckAgainstPlant(tree, plant, position_order)
        return tree

    # ---- the algorithms ----------------------------------------------------------------
    def _Kinematics(self, q, kind, ops):
        """For each mobilizer, E = R_PM(q) (row-major) and r = p_PM(q) in P."""
        sin, cos = kind.sin, kind.cos
        Es, rs = [], []
        for jc in self._prepared:
            qk = q[jc.coordinate]
            if jc.revolute:
                if jc.coordinate_axis is not None:
                    axis_index, sign = jc.coordinate_axis
                    c, s = cos(qk), sin(qk)
                    if sign < 0.0:
                        s = ops.neg(s)
                    R = list(_IDENTITY) if jc.R is None else jc.R
                    E = TimesRotK(R, axis_index, c, s, ops)
                else:
                    E = Rodrigues(jc.rodrigues, qk, ops, sin, cos)
                    if jc.R is not None:
                        E = ops.MatMul(jc.R, E)
                r = jc.p
            else:
                E = list(_IDENTITY) if jc.R is None else jc.R
                r = ops.Add3(jc.p, ops.Scale3(qk, jc.u))
            Es.append(E)
            rs.append(r)
        return Es, rs

    def _Rnea(self, Es, rs, v, vdot, ops, gravity):
        """b = D v̇ + C v (+ g) of the bodies, per mobilizer in tree order (unscaled)."""
        Add3, Cross, Scale3 = ops.Add3, ops.Cross, ops.Scale3
        zero = [0.0, 0.0, 0.0]
        a_world = [ops.neg(g) for g in self._gravity] if gravity else zero
        n = self._n
        w, wd, a = [None] * n, [None] * n, [None] * n
        f, m = [None] * n, [None] * n
        for k, jc in enumerate(self._prepared):
            E, r = Es[k], rs[k]
            if jc.parent < 0:
                w_p, wd_p, a_p = zero, zero, a_world
            else:
                w_p, wd_p, a_p = w[jc.parent], wd[jc.parent], a[jc.parent]
            # The acceleration of Mo_k (fixed on the parent at r) in P, then everything in M_k.
            a_o = Add3(a_p, Add3(Cross(wd_p, r), Cross(w_p, Cross(w_p, r))))
            w_k = _TMatVec(ops, E, w_p)
            wd_k = _TMatVec(ops, E, wd_p)
            a_k = _TMatVec(ops, E, a_o)
            rate = Scale3(v[jc.coordinate], jc.axis)
            accel = Scale3(vdot[jc.coordinate], jc.axis)
            if jc.revolute:
                wd_k = Add3(wd_k, Add3(accel, Cross(w_k, rate)))
                w_k = Add3(w_k, rate)
            else:
                a_k = Add3(a_k, Add3(accel, Scale3(2.0, Cross(w_k, rate))))
            w[k], wd[k], a[k] = w_k, wd_k, a_k
            if jc.massive:
                h, I_o = jc.h, jc.I
                f[k] = Add3(Scale3(jc.mass, a_k), Add3(Cross(wd_k, h), Cross(w_k, Cross(w_k, h))))
                m[k] = Add3(Add3(ops.MatVec(I_o, wd_k), Cross(w_k, ops.MatVec(I_o, w_k))),
                            Cross(h, a_k))
            else:
                f[k], m[k] = zero, zero
        tau = [0.0] * n
        for k in reversed(range(n)):
            jc = self._prepared[k]
            f_k, m_k = f[k], m[k]
            tau[k] = ops.Dot3(jc.axis, m_k if jc.revolute else f_k)
            if jc.parent >= 0:
                E, r = Es[k], rs[k]
                f_p = ops.MatVec(E, f_k)
                m_p = Add3(ops.MatVec(E, m_k), Cross(r, f_p))
                f[jc.parent] = Add3(f[jc.parent], f_p)
                m[jc.parent] = Add3(m[jc.parent], m_p)
        return tau

    def _Crba(self, Es, rs, ops):
        """D of the bodies (rows, tree order, unscaled) by composite rigid bodies."""
        add = ops.add
        Add3, Cross = ops.Add3, ops.Cross
        n = self._n
        prepared = self._prepared
        mass = [jc.mass for jc in prepared]
        h = [list(jc.h) for jc in prepared]
        inertia = [list(jc.I) for jc in prepared]
        for k in reversed(range(n)):
            jc = prepared[k]
            if jc.parent < 0 or not (mass[k] != 0.0 or any(
                    not (isinstance(x, float) and x == 0.0) for x in inertia[k])):
                continue
            E, r = Es[k], rs[k]
            h_e = ops.MatVec(E, h[k])
            moved = _ShiftedInertia(ops, _Congruence(ops, E, inertia[k]), mass[k], h_e, r)
            p = jc.parent
            mass[p] = mass[p] + mass[k]
            h[p] = Add3(h[p], Add3(h_e, ops.Scale3(mass[k], r)))
            inertia[p] = [add(x, y) for x, y in zip(inertia[p], moved)]
        D = [[0.0] * n for _ in range(n)]
        for k in range(n):
            jc = prepared[k]
            s = jc.axis
            if jc.revolute:
                m_k, f_k = ops.MatVec(inertia[k], s), Cross(s, h[k])
            else:
                m_k, f_k = Cross(h[k], s), ops.Scale3(mass[k], s)
            D[k][k] = ops.Dot3(s, m_k if jc.revolute else f_k)
            j = k
            while prepared[j].parent >= 0:
                E, r = Es[j], rs[j]
                f_k = ops.MatVec(E, f_k)
                m_k = Add3(ops.MatVec(E, m_k), Cross(r, f_k))
                j = prepared[j].parent
                pj = prepared[j]
                D[j][k] = D[k][j] = ops.Dot3(pj.axis, m_k if pj.revolute else f_k)
        return D

    def _Scaled(self, values, mass_scale, ops):
        if isinstance(mass_scale, float) and mass_scale == 1.0:
            return values
        return [ops.mul(mass_scale, x) for x in values]

    def _ToCallers(self, tau_tree, vdot, ops):
        """The tree's per-mobilizer values in the callers' coordinate order, with the
        reflected inertias' J_r v̇."""
        out = [0.0] * self._n
        for k, jc in enumerate(self._prepared):
            value = tau_tree[k]
            if jc.reflected != 0.0:
                value = ops.add(value, ops.mul(jc.reflected, vdot[jc.coordinate]))
            out[jc.coordinate] = value
        return out

    def InverseDynamics(self, q: Sequence[Scalar], v: Sequence[Scalar], vdot: Sequence[Scalar],
                        kind: ScalarKind, *, gravity: bool = True,
                        mass_scale: Scalar = 1.0) -> list[Scalar]:
        """b = D(q) v̇ + C(q, v) v + g(q) (n scalars, the callers' order): the generalized
        force that gives the acceleration v̇ at (q, v), Drake's ``CalcInverseDynamics`` with
        gravity as an applied force (``gravity=False``: without it, Drake's with no applied
        force). ``mass_scale`` (a scalar) multiplies the bodies' terms."""
        ops = Ops(kind)
        Es, rs = self._Kinematics(q, kind, ops)
        tau = self._Scaled(self._Rnea(Es, rs, v, vdot, ops, gravity), mass_scale, ops)
        return self._ToCallers(tau, vdot, ops)

    def MassMatrix(self, q: Sequence[Scalar], kind: ScalarKind, *,
                   mass_scale: Scalar = 1.0) -> list[list[Scalar]]:
        """D(q) (n rows of n scalars, the callers' order), Drake's ``CalcMassMatrix``."""
        ops = Ops(kind)
        Es, rs = self._Kinematics(q, kind, ops)
        return self._MassMatrixRows(self._Crba(Es, rs, ops), mass_scale, ops)

    def _MassMatrixRows(self, D_tree, mass_scale, ops):
        n = self._n
        order = [jc.coordinate for jc in self._prepared]
        D = [[0.0] * n for _ in range(n)]
        for a in range(n):
            row = self._Scaled(D_tree[a], mass_scale, ops)
            for b in range(n):
                D[order[a]][order[b]] = row[b]
        for jc in self._prepared:
            if jc.reflected != 0.0:
                i = jc.coordinate
                D[i][i] = ops.add(D[i][i], jc.reflected)
        return D

    def MassMatrixAndInverseDynamics(self, q: Sequence[Scalar], v: Sequence[Scalar],
                                     vdot: Sequence[Scalar], kind: ScalarKind, *,
                                     gravity: bool = True, mass_scale: Scalar = 1.0
                                     ) -> tuple[list[list[Scalar]], list[Scalar]]:
        """(D rows, b) of :meth:`MassMatrix` and :meth:`InverseDynamics` from one kinematics
        pass."""
        ops = Ops(kind)
        Es, rs = self._Kinematics(q, kind, ops)
        tau = self._Scaled(self._Rnea(Es, rs, v, vdot, ops, gravity), mass_scale, ops)
        D = self._MassMatrixRows(self._Crba(Es, rs, ops), mass_scale, ops)
        return D, self._ToCallers(tau, vdot, ops)

    # ---- generated float code ----------------------------------------------------------
    def MassMatrixAndInverseDynamicsFunction(self, gravity: bool = True) -> Callable[..., tuple]:
        """``f(x, vdot, mass_scale) -> D's n² entries (row by row), then b's n`` as one flat
        tuple of floats, generated from :meth:`MassMatrixAndInverseDynamics` (x = [q; v],
        ``mass_scale`` a sequence of one float; inputs not checked). Generated once per tree."""
        gravity = bool(gravity)

        def Implementation(tape, x, vdot, mass_scale):
            n = self._n
            D, b = self.MassMatrixAndInverseDynamics(x[:n], x[n:], vdot, TRACE, gravity=gravity,
                                                     mass_scale=mass_scale[0])
            return [value for row in D for value in row] + list(b)

        return Generated(self, "mass_matrix_and_inverse_dynamics", Implementation,
                         {"x": 2 * self._n, "vdot": self._n, "mass_scale": 1}, given=(gravity,),
                         doc=("D rows then b = D vdot + C v" + (" + g" if gravity else "")
                              + ", generated from rigid_body.RigidBodyTree"))

    def InverseDynamicsFunction(self, gravity: bool = True) -> Callable[..., tuple]:
        """``f(x, vdot, mass_scale) -> b`` (n floats), generated from :meth:`InverseDynamics`."""
        gravity = bool(gravity)

        def Implementation(tape, x, vdot, mass_scale):
            n = self._n
            return self.InverseDynamics(x[:n], x[n:], vdot, TRACE, gravity=gravity,
                                        mass_scale=mass_scale[0])

        return Generated(self, "inverse_dynamics", Implementation,
                         {"x": 2 * self._n, "vdot": self._n, "mass_scale": 1}, given=(gravity,),
                         doc=("b = D vdot + C v" + (" + g" if gravity else "")
                              + ", generated from rigid_body.RigidBodyTree"))


def _CheckMobilizer(mob: Mobilizer, k: int) -> None:
    what = f"mobilizer {k} ({mob.name!r})"
    if mob.kind not in (REVOLUTE, PRISMATIC):
        raise ValueError(f"{what}: kind must be 'revolute' or 'prismatic'; got {mob.kind!r}")
    if not (isinstance(mob.parent, int) and -1 <= mob.parent < k):
        raise ValueError(f"{what}: parent must be -1 (the world) or an earlier mobilizer's "
                         f"index (< {k}); got {mob.parent!r}")
    numbers = {"R_PF": (mob.R_PF, 9), "p_PF": (mob.p_PF, 3), "axis": (mob.axis, 3),
               "h": (mob.h, 3), "I": (mob.I, 9)}
    for name, (values, size) in numbers.items():
        if len(values) != size or not all(isinstance(x, float) and math.isfinite(x)
                                          for x in values):
            raise ValueError(f"{what}: {name} must be {size} finite floats; got {values!r}")
    R = np.array(mob.R_PF).reshape(3, 3)
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-9 or np.linalg.det(R) < 0.0:
        raise ValueError(f"{what}: R_PF is not a rotation matrix: {R.tolist()}")
    if abs(math.hypot(*mob.axis) - 1.0) > 1e-9:
        raise ValueError(f"{what}: axis must be a unit vector; got {mob.axis}")
    if not (isinstance(mob.mass, float) and math.isfinite(mob.mass) and mob.mass >= 0.0):
        raise ValueError(f"{what}: mass must be a finite float >= 0 (kg); got {mob.mass!r}")
    if not (math.isfinite(mob.reflected_inertia) and mob.reflected_inertia >= 0.0):
        raise ValueError(f"{what}: reflected_inertia must be finite and >= 0; got "
                         f"{mob.reflected_inertia!r}")


# ---- extraction from a MultibodyPlant ---------------------------------------------------------
def _ExtractTree(plant, position_order):
    if not isinstance(plant, MultibodyPlant_[float]):
        raise ValueError(f"a RigidBodyTree is read from a MultibodyPlant_[float]; got "
                         f"{type(plant).__name__}")
    if not plant.is_finalized():
        raise ValueError("the MultibodyPlant must be finalized (call plant.Finalize()) first")
    num = plant.num_positions()
    if plant.num_velocities() != num:
        raise ValueError(f"the plant has {num} positions but {plant.num_velocities()} "
                         "velocities; a RigidBodyTree needs q̇ = v")
    order = list(range(num)) if position_order is None else [int(i) for i in position_order]
    if sorted(order) != list(range(num)):
        raise ValueError(f"position_order must be a permutation of the plant's {num} positions; "
                         f"got {list(position_order)}")
    coordinate_of_position = {p: i for i, p in enumerate(order)}
    names = PositionNames(plant)
    context = plant.CreateDefaultContext()
    world = plant.world_body().index()
    inboard = {}
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        child = joint.child_body().index()
        if child in inboard:
            raise ValueError(f"body {joint.child_body().name()!r} is the child of two joints "
                             f"({inboard[child].name()!r}, {joint.name()!r}): not a tree")
        inboard[child] = joint
    for i in range(1, plant.num_bodies()):
        if BodyIndex(i) not in inboard:
            raise ValueError(f"body {plant.get_body(BodyIndex(i)).name()!r} has no joint to a "
                             "parent")

    def WeldTransform(joint):
        """X_PC of a weld: parent body P to child body C."""
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        return X_PF @ joint.X_FM() @ X_CM.inverse()

    roots = {}  # body index -> (the mobilized body it is welded to or the world, X_RootBody)

    def Root(body_index, depth=0):
        if body_index in roots:
            return roots[body_index]
        if body_index == world:
            out = (world, RigidTransform())
        else:
            joint = inboard[body_index]
            if joint.num_velocities() > 0:
                out = (body_index, RigidTransform())
            else:
                if depth > plant.num_bodies():
                    raise ValueError("the plant's joints form a loop")
                parent_root, X_RP = Root(joint.parent_body().index(), depth + 1)
                out = (parent_root, X_RP @ WeldTransform(joint))
        roots[body_index] = out
        return out

    for i in range(plant.num_bodies()):
        Root(BodyIndex(i))

    # Each mobilized body's frame is its inboard joint's M frame: X_MB for every body of it.
    mobile_joints = sorted((inboard[b] for b in inboard if inboard[b].num_velocities() > 0),
                           key=lambda j: j.velocity_start())
    reflected = {}
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        joint = actuator.joint()
        value = float(actuator.default_reflected_inertia())
        if value != 0.0:
            if joint.num_velocities() != 1:
                raise ValueError(f"actuator {actuator.name()!r} with a reflected inertia on the "
                                 f"{joint.type_name()} joint {joint.name()!r} is not supported")
            reflected[joint.velocity_start()] = reflected.get(joint.velocity_start(), 0.0) + value

    def X_MBody(body_index):
        """The pose of a body in its root's M frame (its root's inboard joint's frame on the
        child), or in the world."""
        root, X_RB = roots[body_index]
        if root == world:
            return root, X_RB
        X_RM = inboard[root].frame_on_child().GetFixedPoseInBodyFrame()
        return root, X_RM.inverse() @ X_RB

    members = {}
    for i in range(plant.num_bodies()):
        root = roots[BodyIndex(i)][0]
        members.setdefault(root, []).append(BodyIndex(i))

    # The index, in the tree, of the last mobilizer of each mobilized body (its M frame).
    last_of_body = {}
    mobilizers = []
    visit = _TopologicalJoints(mobile_joints, roots, world)
    for joint in visit:
        child = joint.child_body().index()
        parent_root, X_MpF = X_MBody(joint.parent_body().index())
        X_MpF = X_MpF @ joint.frame_on_parent().GetFixedPoseInBodyFrame()
        parent = -1 if parent_root == world else last_of_body[parent_root]
        mass, h, inertia, bodies = _Composite(plant, context, members[child], X_MBody)
        start = joint.position_start()
        R_PF = tuple(SnapConstant(x) for x in X_MpF.rotation().matrix().reshape(-1))
        p_PF = tuple(SnapConstant(x) for x in X_MpF.translation())
        type_name = joint.type_name()
        if type_name == "planar":
            for offset, (kind, axis) in enumerate(_PLANAR_AXES):
                last = offset == 2
                mobilizers.append(Mobilizer(
                    name=names[start + offset], kind=kind,
                    parent=parent if offset == 0 else len(mobilizers) - 1,
                    coordinate=coordinate_of_position[start + offset],
                    R_PF=R_PF if offset == 0 else _IDENTITY,
                    p_PF=p_PF if offset == 0 else _ZERO3, axis=axis,
                    mass=mass if last else 0.0, h=h if last else _ZERO3,
                    I=inertia if last else (0.0,) * 9,
                    reflected_inertia=reflected.get(start + offset, 0.0),
                    bodies=bodies if last else ()))
        elif type_name in (REVOLUTE, PRISMATIC):
            axis = joint.revolute_axis() if type_name == REVOLUTE else joint.translation_axis()
            axis = np.asarray(axis, dtype=float)
            axis = tuple(SnapConstant(x) for x in axis / np.linalg.norm(axis))
            mobilizers.append(Mobilizer(
                name=names[start], kind=type_name, parent=parent,
                coordinate=coordinate_of_position[start], R_PF=R_PF, p_PF=p_PF, axis=axis,
                mass=mass, h=h, I=inertia, reflected_inertia=reflected.get(start, 0.0),
                bodies=bodies))
        else:
            raise ValueError(
                f"joint {joint.name()!r} is of type {type_name!r}; a RigidBodyTree supports "
                "welds, revolute, prismatic and planar joints")
        last_of_body[child] = len(mobilizers) - 1
    return mobilizers, tuple(float(x) for x in plant.gravity_field().gravity_vector())


def _TopologicalJoints(mobile_joints, roots, world):
    """The mobile joints, each after the joint that mobilizes its parent's root (plant order
    otherwise)."""
    by_child = {j.child_body().index(): j for j in mobile_joints}
    done, out = set(), []

    def Visit(joint, depth=0):
        if joint.index() in done:
            return
        if depth > len(mobile_joints):
            raise ValueError("the plant's joints form a loop")
        parent_root = roots[joint.parent_body().index()][0]
        if parent_root != world:
            Visit(by_child[parent_root], depth + 1)
        done.add(joint.index())
        out.append(joint)

    for joint in mobile_joints:
        Visit(joint)
    return out


def _Composite(plant, context, body_indexes, X_MBody):
    """(mass, h = m p_MoMcm_M, I_Mo_M row-major, body names) of the bodies welded into one
    mobilized body, each body's Drake SpatialInertia re-expressed in M and shifted to Mo."""
    mass, h, inertia, names = 0.0, np.zeros(3), np.zeros((3, 3)), []
    for index in body_indexes:
        body = plant.get_body(index)
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        _, X_MB = X_MBody(index)
        M_BMo_M = M_BBo_B.ReExpress(X_MB.rotation()).Shift(-X_MB.translation())
        m = float(M_BMo_M.get_mass())
        if m == 0.0 and not np.any(M_BMo_M.CalcRotationalInertia().CopyToFullMatrix3()):
            continue
        names.append(body.name())
        mass += m
        h += m * np.asarray(M_BMo_M.get_com(), dtype=float)
        inertia += M_BMo_M.CalcRotationalInertia().CopyToFullMatrix3()
    scale = max(float(np.max(np.abs(np.diag(inertia)))), 0.0)
    inertia = 0.5 * (inertia + inertia.T)
    inertia = np.where(np.abs(inertia) <= _INERTIA_SNAP * scale, 0.0, inertia)
    h = np.where(np.abs(h) <= _INERTIA_SNAP * mass, 0.0, h)
    return (float(mass), tuple(float(x) for x in h),
            tuple(float(x) for x in inertia.reshape(-1)), tuple(names))


def _CheckAgainstPlant(tree: RigidBodyTree, plant, position_order, samples: int = 4) -> None:
    """Refuses a tree whose D or b differs from Drake's beyond CHECK_RELATIVE_TOLERANCE: b
    against Drake's inverse dynamics with no applied force minus its gravity generalized
    forces τ_g (no other force element, no joint damping: eq. 7 has none)."""
    n = tree.num_positions()
    order = np.arange(n) if position_order is None else np.asarray(position_order)
    to_plant = np.argsort(order)
    context = plant.CreateDefaultContext()
    forces = MultibodyForces_[float](plant)
    rng = np.random.default_rng(20240611)
    for _ in range(samples):
        q, v, vdot = rng.uniform(-1.0, 1.0, (3, n))
        plant.SetPositionsAndVelocities(context, np.concatenate([q[to_plant], v[to_plant]]))
        b_drake = (plant.CalcInverseDynamics(context, vdot[to_plant], forces)
                   - plant.CalcGravityGeneralizedForces(context))[order]
        D_drake = plant.CalcMassMatrix(context)[np.ix_(order, order)]
        D, b = tree.MassMatrixAndInverseDynamics(q.tolist(), v.tolist(), vdot.tolist(), FLOAT)
        for name, ours, theirs in (("D", np.array(D), D_drake), ("b", np.array(b), b_drake)):
            error = float(np.max(np.abs(ours - theirs)))
            scale = max(float(np.max(np.abs(theirs))), 1e-300)
            if not error <= CHECK_RELATIVE_TOLERANCE * scale:
                raise ValueError(
                    f"the rigid-body tree read from the plant disagrees with Drake's "
                    f"{'CalcMassMatrix' if name == 'D' else 'CalcInverseDynamics'}: max "
                    f"|{name} - Drake's| = {error:.3g} (largest entry {scale:.3g}) at q = "
                    f"{np.round(q, 6).tolist()}, v = {np.round(v, 6).tolist()}, vdot = "
                    f"{np.round(vdot, 6).tolist()}; the plant has a feature the tree does not "
                    "model")
