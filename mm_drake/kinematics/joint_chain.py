"""Serial chains of general fixed transforms and joint axes, the URDF way: forward kinematics
of every frame, the geometric Jacobian and its time derivative, for float, AutoDiffXd and
symbolic Expression (and any scalar type with ``+ - *`` and the kind's sin/cos).

Frames (monogram notation, as in ``chain.py``): W the world; {0} fixed in W by ``X_W0``; for
joint i, J_i its joint frame, fixed on the previous moving frame {i-1} by the constant
``X_PJ`` (URDF's ``<origin>``), and {i} its child frame, which the joint moves relative to
J_i along or about the unit axis ``a`` (URDF's ``<axis>``, expressed in J_i):

- revolute:  X_{i-1,i} = X_PJ · Rot(a, q_i)      (Rodrigues' formula)
- prismatic: X_{i-1,i} = X_PJ · Trans(a q_i)

E is the tool frame, fixed on {n} by ``X_nE``. A DH chain is the special case where every
X_PJ is made of DH rotations and translations and every axis is z (``JointChain.FromDH``).

Clean output. Constants (X_W0, X_PJ, axes, X_nE) have entries within 1e-15 of 0 or ±1 made
exact, and products with exact constants 0 and ±1 are skipped for every scalar type but float.
Rotations are carried as ``P · Rot_k(Θ)`` for a coordinate axis k: consecutive rotations
about the same coordinate axis (a joint about z after an X_PJ that turns about z, say) only
add to the angle Θ, so the symbolic model holds ``cos(φ + q1 - π/2)`` instead of a product of
sums, and a joint about a coordinate axis (x, y, z or their negatives) needs no Rodrigues
term. None of this looks at a scalar's value: the branches depend on the chain's constants
only, so the same code traces to straight-line code.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from mm_drake.kinematics.chain import MODIFIED, STANDARD, SerialChain
from mm_drake.kinematics.kinematic_chain import (
    PRISMATIC,
    REVOLUTE,
    CheckRigidTransform,
    KinematicChain,
    Ops,
    SnapConstant,
    SnappedRotationAndTranslation,
)
from mm_drake.kinematics.scalar import SinCosFor, SnapTrig

if TYPE_CHECKING:
    from types import SimpleNamespace

    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar

__all__ = ["AxisConsts", "ChainJoint", "CoordinateAxis", "JointChain", "PlanarBaseJoints",
           "Rodrigues", "TimesRotK"]

_KIND_ALIASES = {"revolute": REVOLUTE, "r": REVOLUTE, "prismatic": PRISMATIC, "p": PRISMATIC}

#: An axis whose norm is this close to 1 is normalized; any other is refused (URDF axes are
#: written as unit vectors; a longer or shorter one is a typo, not a scaled joint).
AXIS_NORM_TOLERANCE = 1e-9


class ChainJoint:
    """One joint of a ``JointChain``: its name, kind, joint-frame pose in the previous moving
    frame (``X_PJ``) and unit axis in the joint frame.

    Args:
        name: a non-empty name.
        kind: ``"revolute"`` or ``"prismatic"`` (or ``"R"`` / ``"P"``).
        X_PJ: a RigidTransform or 4 x 4 homogeneous matrix (default identity), checked rigid.
        axis: a 3-vector of norm 1 (to 1e-9, then normalized); default z.

    Immutable: ``X_PJ`` returns a copy.
    """

    __slots__ = ("_name", "_kind", "_X_PJ", "_axis")

    def __init__(self, name: str, kind: str, X_PJ: RigidTransform | npt.ArrayLike | None = None,
                 axis: npt.ArrayLike = (0.0, 0.0, 1.0)) -> None:
        if not isinstance(name, str) or not name:
            raise ValueError(f"a joint name must be a non-empty string; got {name!r}")
        if not isinstance(kind, str) or kind.lower() not in _KIND_ALIASES:
            raise ValueError(
                f"unknown joint kind {kind!r} of joint {name!r}; expected 'revolute' or "
                "'prismatic' (or 'R'/'P')"
            )
        self._name = name
        self._kind = _KIND_ALIASES[kind.lower()]
        self._X_PJ = CheckRigidTransform(X_PJ, f"X_PJ of joint {name!r}")
        self._axis = _CheckAxis(axis, name)

    @property
    def name(self) -> str:
        return self._name

    @property
    def kind(self) -> str:
        return self._kind

    @property
    def is_revolute(self) -> bool:
        return self._kind == REVOLUTE

    @property
    def X_PJ(self) -> RigidTransform:
        """Pose of the joint frame J in the previous moving frame (a copy)."""
        return RigidTransform(self._X_PJ)

    @property
    def axis(self) -> tuple[float, float, float]:
        """Unit axis in the joint frame J."""
        return self._axis

    def __eq__(self, other):
        if not isinstance(other, ChainJoint):
            return NotImplemented
        return (self._name == other._name and self._kind == other._kind
                and self._axis == other._axis
                and np.array_equal(self._X_PJ.GetAsMatrix4(), other._X_PJ.GetAsMatrix4()))

    def __hash__(self):
        return hash((self._name, self._kind, self._axis))

    def __repr__(self):
        p = np.round(self._X_PJ.translation(), 6).tolist()
        return f"ChainJoint({self._name!r}, {self._kind!r}, p_PJ={p}, axis={self._axis})"


def _CheckAxis(axis, name: str) -> tuple[float, float, float]:
    try:
        a = np.asarray(axis, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"axis of joint {name!r} must be 3 real numbers: {err}") from err
    if a.shape != (3,):
        raise ValueError(f"axis of joint {name!r} must be a 3-vector; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"axis of joint {name!r} must be finite; got {a.tolist()}")
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > AXIS_NORM_TOLERANCE:
        raise ValueError(
            f"axis of joint {name!r} must be a unit vector (norm 1 within "
            f"{AXIS_NORM_TOLERANCE:g}); got {a.tolist()} of norm {norm:.12g}"
        )
    return tuple(float(v) for v in a / norm)


def _AsChainJoint(joint, index: int) -> ChainJoint:
    if isinstance(joint, ChainJoint):
        return joint
    if isinstance(joint, dict):
        try:
            return ChainJoint(**joint)
        except TypeError as err:
            raise ValueError(f"joint {index + 1} {joint!r} is malformed: {err}") from err
    try:
        values = tuple(joint)
    except TypeError:
        raise ValueError(
            f"joint {index + 1} must be a ChainJoint, a dict or a tuple (name, kind, X_PJ, "
            f"axis); got {joint!r}"
        ) from None
    if not 2 <= len(values) <= 4:
        raise ValueError(
            f"joint {index + 1} must be a tuple (name, kind[, X_PJ[, axis]]); got {len(values)} "
            f"entries: {joint!r}"
        )
    return ChainJoint(*values)


def PlanarBaseJoints(names: Iterable[str] = ("x", "y", "phi")
                     ) -> tuple[ChainJoint, ChainJoint, ChainJoint]:
    """The three joints of a planar base pose (x, y, φ) in the world, as a mobile manipulator
    model needs them first: prismatic along the world's X, prismatic along Y, revolute about
    the vertical Z, all with identity X_PJ (use with X_W0 = identity)."""
    names = tuple(names)
    if len(names) != 3:
        raise ValueError(f"a planar base has 3 joints (x, y, φ); got names {names!r}")
    return (ChainJoint(names[0], PRISMATIC, axis=(1.0, 0.0, 0.0)),
            ChainJoint(names[1], PRISMATIC, axis=(0.0, 1.0, 0.0)),
            ChainJoint(names[2], REVOLUTE, axis=(0.0, 0.0, 1.0)))


class _Fixed:
    """A constant transform, prepared: rotation (None if identity; else row-major floats),
    its coordinate-axis form (k, β) if it is Rot_k(β), translation (None if zero)."""

    __slots__ = ("R", "rot", "p")

    def __init__(self, X: RigidTransform):
        R, p = SnappedRotationAndTranslation(X)
        self.R = None if R == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] else R
        self.rot = None if self.R is None else _CoordinateRotation(self.R)
        self.p = None if p == [0.0, 0.0, 0.0] else p


def _CoordinateRotation(R):
    """(k, β) if the row-major rotation R is exactly Rot_k(β) about coordinate axis k."""
    for k in range(3):
        others = [j for j in range(3) if j != k]
        if R[4 * k] == 1.0 and all(R[3 * k + j] == 0.0 and R[3 * j + k] == 0.0 for j in others):
            i, j = (k + 1) % 3, (k + 2) % 3
            return k, math.atan2(R[3 * j + i], R[3 * i + i])
    return None


def CoordinateAxis(axis: Sequence[float]) -> tuple[int, float] | None:
    """(m, ±1.0) if the unit axis is exactly ±e_m after snapping, else None (a joint about it
    needs no Rodrigues term: :func:`TimesRotK`; also used by the rigid-body tree)."""
    snapped = [SnapConstant(v) for v in axis]
    nonzero = [m for m in range(3) if snapped[m] != 0.0]
    if len(nonzero) == 1 and abs(snapped[nonzero[0]]) == 1.0:
        m = nonzero[0]
        return m, snapped[m]
    return None


class _Rotation:
    """The running rotation R = P · Rot_k(Θ) of a forward-kinematics pass.

    P is a row-major list (entries floats or scalars); k is None (R = P) or a coordinate axis
    index; Θ a Python float while it holds only constants (``theta_const``), else a scalar.
    """

    __slots__ = ("P", "k", "theta", "theta_const", "_cs", "ops", "sin", "cos")

    def __init__(self, P, ops, sin, cos):
        self.P = P
        self.k = None
        self.theta = 0.0
        self.theta_const = True
        self._cs = None
        self.ops, self.sin, self.cos = ops, sin, cos

    def _CosSin(self):
        if self._cs is None:
            if self.theta_const:
                s, c = SnapTrig(self.theta)
            else:
                c, s = self.cos(self.theta), self.sin(self.theta)
            self._cs = (c, s)
        return self._cs

    def _IsPlainP(self) -> bool:
        return self.k is None or (self.theta_const and self.theta == 0.0)

    def Matrix(self):
        """R as a row-major list."""
        if self._IsPlainP():
            return self.P
        c, s = self._CosSin()
        return TimesRotK(self.P, self.k, c, s, self.ops)

    def Flush(self):
        """Multiplies Rot_k(Θ) into P."""
        if self.k is not None:
            self.P = self.Matrix()
        self.k, self.theta, self.theta_const, self._cs = None, 0.0, True, None

    def _AddAngle(self, k, angle, is_const):
        """R ← R · Rot_k(angle), k the current axis or any axis when P is plain."""
        if self.k is None:
            self.k = k
        if self.theta_const and self.theta == 0.0:
            self.theta = angle
        elif is_const and angle == 0.0:
            return
        else:
            self.theta = self.ops.add(self.theta, angle)
        self.theta_const = self.theta_const and is_const
        self._cs = None

    def Times(self, v):
        """R v for a constant 3-vector v (Python floats)."""
        if not self._IsPlainP():
            k = self.k
            i, j = (k + 1) % 3, (k + 2) % 3
            if v[i] != 0.0 or v[j] != 0.0:
                c, s = self._CosSin()
                mul, add, sub = self.ops.mul, self.ops.add, self.ops.sub
                w = [0.0, 0.0, 0.0]
                w[k] = v[k]
                w[i] = sub(mul(c, v[i]), mul(s, v[j]))
                w[j] = add(mul(s, v[i]), mul(c, v[j]))
                v = w
        return self.ops.MatVec(self.P, v)

    def Column(self, m, sign):
        """sign · R e_m where R = P (the caller made sure Rot_k(Θ) leaves e_m alone)."""
        P = self.P
        col = [P[m], P[3 + m], P[6 + m]]
        return col if sign == 1.0 else [self.ops.neg(x) for x in col]

    def ApplyConstant(self, fixed: _Fixed):
        """R ← R · R_fixed."""
        if fixed.R is None:
            return
        if fixed.rot is not None:
            k, beta = fixed.rot
            if self.k is not None and self.k != k:
                self.Flush()
            self._AddAngle(k, beta, True)
            return
        self.Flush()
        self.P = self.ops.MatMul(self.P, fixed.R)

    def RotateAbout(self, coord, axis_consts, angle):
        """R ← R · Rot(a, angle); returns u = R a (before the rotation, which leaves it)."""
        if coord is not None:
            m, sign = coord
            if self.k is not None and self.k != m:
                self.Flush()
            u = self.Column(m, sign)
            self._AddAngle(m, angle if sign == 1.0 else self.ops.neg(angle), False)
            return u
        self.Flush()
        u = self.ops.MatVec(self.P, axis_consts.axis)
        self.P = self.ops.MatMul(self.P, Rodrigues(axis_consts, angle, self.ops, self.sin,
                                                    self.cos))
        return u

    def Axis(self, coord, axis):
        """R a for a constant unit axis a (prismatic joints: R does not change)."""
        if coord is not None:
            m, sign = coord
            if self.k is None or self.k == m or self._IsPlainP():
                return self.Column(m, sign)
        return self.Times(axis)


def TimesRotK(P: Sequence[Scalar], k: int, c: Scalar, s: Scalar,
              ops: SimpleNamespace) -> list[Scalar]:
    """P · Rot_k with cos c and sin s (row-major lists; ``ops`` the chains' scalar operations):
    columns i, j = k+1, k+2 mix, column k stays."""
    i, j = (k + 1) % 3, (k + 2) % 3
    mul, add, sub = ops.mul, ops.add, ops.sub
    out = list(P)
    for r in (0, 3, 6):
        pi, pj = P[r + i], P[r + j]
        out[r + i] = add(mul(c, pi), mul(s, pj))
        out[r + j] = sub(mul(c, pj), mul(s, pi))
    return out


class AxisConsts:
    """A general unit axis a and the products a_i a_j Rodrigues' formula needs (snapped), for
    :func:`Rodrigues`."""

    __slots__ = ("axis", "aa")

    def __init__(self, axis: Sequence[float]) -> None:
        self.axis = [SnapConstant(v) for v in axis]
        a = self.axis
        self.aa = [[SnapConstant(a[r] * a[c]) for c in range(3)] for r in range(3)]


def Rodrigues(ax: AxisConsts, angle: Scalar, ops: SimpleNamespace,
              sin: Callable[[Scalar], Scalar], cos: Callable[[Scalar], Scalar]) -> list[Scalar]:
    """Rot(a, angle) = c I + s [a]× + (1 - c) a aᵀ, row-major, skipping zero constants."""
    c, s = cos(angle), sin(angle)
    t = ops.sub(1.0, c)
    a, aa = ax.axis, ax.aa
    mul, add, sub = ops.mul, ops.add, ops.sub
    sa = [mul(s, a[0]), mul(s, a[1]), mul(s, a[2])]
    R = []
    for r in range(3):
        for col in range(3):
            v = mul(t, aa[r][col])
            if r == col:
                v = add(c, v)
            else:
                # [a]× has +a_k at (1,0), (2,1), (0,2) and -a_k at (0,1), (1,2), (2,0),
                # k the third index.
                k = 3 - r - col
                v = add(v, sa[k]) if (col - r) % 3 == 2 else sub(v, sa[k])
            R.append(v)
    return R


class _JointConsts:
    __slots__ = ("fixed", "coord", "axis", "revolute")

    def __init__(self, joint: ChainJoint):
        self.fixed = _Fixed(joint.X_PJ)
        self.coord = CoordinateAxis(joint.axis)
        self.axis = AxisConsts(joint.axis)
        self.revolute = joint.is_revolute


class JointChain(KinematicChain):
    """A serial chain of revolute and prismatic joints given by fixed transforms and axes.

    Args:
        joints: the joints in order, as ``ChainJoint`` objects, dicts of its arguments or
            tuples ``(name, kind, X_PJ, axis)``.
        X_W0: pose of frame {0} in the world (RigidTransform or 4 x 4), default identity.
        X_nE: pose of the tool frame E in frame {n}, default identity.

    Frame {i} is the child frame of joint i. Offers the ``KinematicChain`` interface (the same
    as ``SerialChain``): every method taking ``q`` accepts float, AutoDiffXd or symbolic
    arrays of shape (n,) and returns results of the same scalar type.
    """

    def __init__(self, joints: Iterable[ChainJoint | Sequence[Any] | Mapping[str, Any]],
                 X_W0: RigidTransform | npt.ArrayLike | None = None,
                 X_nE: RigidTransform | npt.ArrayLike | None = None) -> None:
        if isinstance(joints, (ChainJoint, str, dict)):
            raise ValueError("joints must be a sequence of joints; got a single "
                             f"{type(joints).__name__}")
        try:
            rows = list(joints)
        except TypeError:
            raise ValueError(f"joints must be a sequence of joints; got {joints!r}") from None
        if not rows:
            raise ValueError("a joint chain needs at least one joint; got none")
        self._joints = tuple(_AsChainJoint(j, i) for i, j in enumerate(rows))
        seen = set()
        for j in self._joints:
            if j.name in seen:
                raise ValueError(
                    f"joint name {j.name!r} appears twice in the chain; joint names must be "
                    f"distinct: {[k.name for k in self._joints]}"
                )
            seen.add(j.name)
        self._joint_names = tuple(j.name for j in self._joints)
        self._joint_kinds = tuple(j.kind for j in self._joints)
        self._X_W0 = CheckRigidTransform(X_W0, "X_W0 (the base transform, world -> frame {0})")
        self._X_nE = CheckRigidTransform(X_nE, "X_nE (the tool transform, frame {n} -> E)")
        self._R_W0, self._p_W0 = SnappedRotationAndTranslation(self._X_W0)
        self._tool = _Fixed(self._X_nE)
        self._consts = tuple(_JointConsts(j) for j in self._joints)

    @property
    def joints(self) -> tuple[ChainJoint, ...]:
        return self._joints

    @classmethod
    def FromDH(cls, serial_chain: SerialChain) -> JointChain:
        """The same robot as a DH ``SerialChain``, standard or modified.

        Modified DH: joint i's X_PJ is Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i) (θ_i, d_i the
        constant parts), axis z; every frame {i} is the DH frame {i}.

        Standard DH: joint i moves about/along z_{i-1}, so its joint frame is DH frame {i-1}
        moved by Rz(θ_i) Tz(d_i), and the row's Tx(a_i) Rx(α_i) is folded into the next
        joint's X_PJ (the last one into X_nE). Frame {0} and E are the DH frames; frame {i}
        (the child of joint i) is DH frame {i} · (Tx(a_i) Rx(α_i))⁻¹: the DH frame {i} sits on
        the same link, a_i along and α_i about its x axis further on.
        """
        if not isinstance(serial_chain, SerialChain):
            raise ValueError(
                f"FromDH needs a SerialChain; got {type(serial_chain).__name__}")
        names = serial_chain.joint_names()
        joints = []
        after = RigidTransform()  # the previous row's Tx(a) Rx(α) (standard convention)
        for name, row in zip(names, serial_chain.joints):
            z_part = RigidTransform(RotationMatrix.MakeZRotation(row.theta), [0.0, 0.0, row.d])
            x_part = RigidTransform(RotationMatrix.MakeXRotation(row.alpha), [row.a, 0.0, 0.0])
            if serial_chain.convention == MODIFIED:
                X_PJ = x_part.multiply(z_part)
            else:
                X_PJ = after.multiply(z_part)
                after = x_part
            joints.append(ChainJoint(name, row.kind, X_PJ, (0.0, 0.0, 1.0)))
        X_nE = serial_chain.X_nE
        if serial_chain.convention == STANDARD:
            X_nE = after.multiply(X_nE)
        return cls(joints, X_W0=serial_chain.X_W0, X_nE=X_nE)

    def FormatJointTable(self) -> str:
        """The joints as text: kind, X_PJ translation [mm] and roll-pitch-yaw [rad], axis."""
        from pydrake.math import RollPitchYaw

        head = ("i", "joint", "kind", "p_PJ [mm]", "rpy_PJ [rad]", "axis")
        lines = ["{:>2}  {:<22} {:<10} {:<26} {:<26} {}".format(*head)]
        for i, j in enumerate(self._joints, start=1):
            X = j.X_PJ
            p = ", ".join(f"{1e3 * v:.1f}" for v in X.translation())
            rpy = ", ".join(f"{round(v, 4) + 0.0:.4f}" for v in RollPitchYaw(X.rotation()).vector())
            axis = ", ".join(f"{v:g}" for v in j.axis)
            lines.append(f"{i:>2}  {j.name:<22} {j.kind:<10} {p:<26} {rpy:<26} ({axis})")
        return "\n".join(lines)

    # ---- kinematics ----------------------------------------------------------------------
    def _Frames(self, q, kind, all_rotations=True):
        ops = Ops(kind)
        sin, cos = SinCosFor(kind)
        Add3, Scale3 = ops.Add3, ops.Scale3
        rot = _Rotation(self._R_W0, ops, sin, cos)
        p = self._p_W0
        Rs, os_, us, cs = [self._R_W0], [p], [], []
        n = len(self._consts)
        for i, jc in enumerate(self._consts):
            c = _ApplyFixed(rot, p, jc.fixed, ops)
            if jc.revolute:
                u = rot.RotateAbout(jc.coord, jc.axis, q[i])
                p = c
            else:
                u = rot.Axis(jc.coord, jc.axis.axis)
                p = Add3(c, Scale3(q[i], u))
            us.append(u)
            cs.append(c)
            os_.append(p)
            Rs.append(rot.Matrix() if all_rotations or i == n - 1 else None)
        if self._tool.R is None and self._tool.p is None:
            Rs.append(Rs[-1])
            os_.append(p)
        else:
            os_.append(_ApplyFixed(rot, p, self._tool, ops))
            Rs.append(rot.Matrix())
        return Rs, os_, us, cs

    def __repr__(self):
        return f"JointChain({list(self._joint_names)})"


def _ApplyFixed(rot: _Rotation, p, fixed: _Fixed, ops):
    """Moves the running frame (rotation ``rot``, origin ``p``) by a constant transform;
    returns the new origin and updates ``rot``."""
    if fixed.p is not None:
        p = ops.Add3(p, rot.Times(fixed.p))
    rot.ApplyConstant(fixed)
    return p
